//! The paper's Table 1, row by row with what it can be compared with, and the text tables that
//! put runs beside it. The paper's scenario is the direct-on-line start of both motors from rest
//! (`crane-plant simulate`); some of its entries are evident copy errors
//! (`/work/shared/reference/physics.md` section 4 derives them): they are marked, never shown
//! as if comparable.

use super::characteristics::{table_rows, Characteristics};
use super::fmt_num;

/// One entry of the paper's Table 1 and whether a model can be compared with it.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum PaperValue {
    /// The paper's value for its direct-on-line start.
    Comparable(f64),
    /// What the paper prints is evidently another entry's value or inconsistent with its own
    /// other entries.
    CopyError {
        /// What the paper prints.
        printed: f64,
        /// Why it cannot be the value of this row.
        why: &'static str,
    },
    /// Not a copy error, but the paper leaves out under which conditions it was obtained.
    Unclear {
        /// What the paper prints.
        printed: f64,
        /// What is unknown.
        why: &'static str,
    },
}

/// The paper's Table 1, in the order of [`table_rows`].
pub const PAPER_TABLE_1: [PaperValue; 14] = [
    PaperValue::Unclear {
        printed: 0.42,
        why: "the paper's load path and initial state are unknown",
    },
    PaperValue::Unclear {
        printed: 0.0294,
        why: "the paper's load path and initial state are unknown",
    },
    PaperValue::CopyError {
        printed: 0.168,
        why: "disagrees with the paper's own max rope force: 7575 N / C3 = 0.056 m",
    },
    PaperValue::CopyError {
        printed: 0.1176,
        why: "disagrees with the paper's own max tower torque: 150483 N·m / C1 = 0.046 rad",
    },
    PaperValue::CopyError {
        printed: 150_483.0,
        why: "repeats the max tower torque; not a 5 kW motor's torque",
    },
    PaperValue::Unclear {
        printed: 1136.0,
        why: "not a 5 kW motor's torque at the motor shaft; reference point unknown",
    },
    PaperValue::CopyError {
        printed: 85_861.0,
        why: "≈ the RMS tower torque (85859); not a 5 kW motor's torque",
    },
    PaperValue::CopyError {
        printed: 85_859.0,
        why: "repeats the RMS tower torque; not a 5 kW motor's torque",
    },
    PaperValue::Comparable(7575.0),
    PaperValue::Comparable(5615.0),
    PaperValue::Comparable(150_483.0),
    PaperValue::Comparable(85_859.0),
    PaperValue::Comparable(23_889.0),
    PaperValue::Comparable(24_808.0),
];

impl PaperValue {
    /// The table cell: the value where comparable, "—" elsewhere.
    fn cell(&self) -> String {
        match self {
            Self::Comparable(v) => fmt_num(*v),
            Self::CopyError { .. } | Self::Unclear { .. } => "—".to_string(),
        }
    }

    /// The note beside the cell.
    fn note(&self) -> String {
        match self {
            Self::Comparable(_) => String::new(),
            Self::CopyError { printed, why } => {
                format!("paper prints {} (copy error: {why})", fmt_num(*printed))
            }
            Self::Unclear { printed, why } => {
                format!("paper prints {} ({why})", fmt_num(*printed))
            }
        }
    }
}

/// Table 1 of one or more runs side by side (`columns`: title and characteristics), with the
/// paper's values where comparable when `paper` is set (runs of the paper's direct-on-line
/// scenario, or a comparison that includes one).
pub fn format_comparison(columns: &[(&str, &Characteristics)], paper: bool) -> String {
    let mut out = format!("{:<44} {:>5}", "Table 1 characteristic", "unit");
    for (title, _) in columns {
        out.push_str(&format!(" {title:>16}"));
    }
    if paper {
        out.push_str(&format!(" {:>10}", "paper"));
    }
    out.push('\n');
    let rows: Vec<_> = columns.iter().map(|(_, c)| table_rows(c)).collect();
    for i in 0..PAPER_TABLE_1.len() {
        let (label, unit, _) = table_rows(columns[0].1)[i];
        out.push_str(&format!("{label:<44} {unit:>5}"));
        for r in &rows {
            out.push_str(&format!(" {:>16}", fmt_num(r[i].2)));
        }
        if paper {
            let p = PAPER_TABLE_1[i];
            out.push_str(&format!(" {:>10}", p.cell()));
            let note = p.note();
            if !note.is_empty() {
                out.push_str(&format!("  {note}"));
            }
        }
        out.push('\n');
    }
    if paper {
        out.push_str(
            "paper: its Table 1, for the direct-on-line start of both motors from rest; \
             \"—\" where its value is a copy error or its conditions are unknown\n",
        );
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn copy_errors_are_never_shown_as_comparable_values() {
        let c = Characteristics::default();
        let t = format_comparison(&[("this model", &c)], true);
        let row = t
            .lines()
            .find(|l| l.starts_with("max torque, derricking motor"))
            .unwrap();
        assert!(row.contains("—") && row.contains("copy error"), "{row}");
        let row = t
            .lines()
            .find(|l| l.starts_with("max elastic-viscous torque in the tower"))
            .unwrap();
        assert!(row.trim_end().ends_with("150483"), "{row}");
        let without = format_comparison(&[("a", &c), ("b", &c)], false);
        assert!(!without.contains("paper"), "{without}");
        assert_eq!(without.lines().count(), 15);
    }
}
