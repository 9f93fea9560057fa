//! Figures of a run, drawn from its CSV trace as PNG files: the paper's Figs. 2–4 (speeds in the
//! derricking and slewing planes, power of the drives) and the motors' torque and current.
//!
//! Columns are found by name (the constants of [`crate::trace::col`]), so any trace that has the columns
//! of [`FIGURES`] can be plotted. Text is drawn with the DejaVu Sans font compiled into the
//! binary (the `dejavu` crate, rasterised by ab_glyph): no system fonts or fontconfig needed.
//!
//! Long traces are reduced to a min/max envelope per horizontal bucket before drawing, so a
//! trace recorded at every plant step draws as fast as a decimated one and keeps every peak.

use crate::trace::col;
use crate::trace::read::{TraceReadError, TraceReader};
use plotters::prelude::*;
use plotters::style::{FontFamily, FontStyle};
use std::path::{Path, PathBuf};
use std::sync::OnceLock;

/// Width of every figure \[px\].
pub const FIGURE_WIDTH: u32 = 1200;
/// Height of every figure \[px\].
pub const FIGURE_HEIGHT: u32 = 700;
/// Horizontal buckets of the min/max envelope a long series is reduced to.
pub const ENVELOPE_BUCKETS: usize = 2 * FIGURE_WIDTH as usize;
/// The time column.
pub const TIME_COLUMN: &str = col::TIME;

/// Where a curve's values come from.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Source {
    /// One trace column.
    Column(&'static str),
    /// The sum of two columns.
    Sum(&'static str, &'static str),
    /// The magnitude √(a² + b²) of a vector given by two columns.
    Hypot(&'static str, &'static str),
}

impl Source {
    fn columns(&self) -> Vec<&'static str> {
        match *self {
            Source::Column(a) => vec![a],
            Source::Sum(a, b) | Source::Hypot(a, b) => vec![a, b],
        }
    }
}

/// One curve of a figure.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Curve {
    /// Legend text.
    pub label: &'static str,
    /// Values.
    pub source: Source,
    /// Line colour (R, G, B).
    pub rgb: (u8, u8, u8),
    /// Line width \[px\] (drawn as `width`² one-pixel lines shifted by whole pixels).
    pub width: u32,
}

/// One figure: a file, a title, a value axis and its curves over time.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Figure {
    /// File name in the output folder.
    pub file: &'static str,
    /// Title.
    pub title: &'static str,
    /// Value-axis description with its unit.
    pub y_label: &'static str,
    /// Curves, drawn in this order.
    pub curves: &'static [Curve],
}

const BLUE: (u8, u8, u8) = (31, 96, 180);
const RED: (u8, u8, u8) = (200, 40, 40);
const GRAY: (u8, u8, u8) = (140, 140, 140);
const DARK: (u8, u8, u8) = (20, 20, 20);

/// The figures [`plot_trace`] writes.
pub const FIGURES: [Figure; 7] = [
    Figure {
        file: "derricking_speeds.png",
        title: "Derricking plane: trolley and load speed (paper Fig. 2)",
        y_label: "speed [m/s]",
        curves: &[
            Curve {
                label: "trolley dz/dt",
                source: Source::Column(col::Z_RATE),
                rgb: GRAY,
                width: 2,
            },
            Curve {
                label: "load dx/dt (radial)",
                source: Source::Column(col::X_RATE),
                rgb: DARK,
                width: 2,
            },
        ],
    },
    Figure {
        file: "slewing_speeds.png",
        title: "Slewing plane: jib and load angular speed (paper Fig. 3)",
        y_label: "angular speed [rad/s]",
        curves: &[
            Curve {
                label: "jib dφ/dt",
                source: Source::Column(col::PHI_RATE),
                rgb: GRAY,
                width: 2,
            },
            Curve {
                label: "load dψ/dt",
                source: Source::Column(col::PSI_RATE),
                rgb: DARK,
                width: 2,
            },
        ],
    },
    Figure {
        file: "power.png",
        title: "Electrical input power of the drives (paper Fig. 4)",
        y_label: "power [W]",
        curves: &[
            Curve {
                label: "total (both drives)",
                source: Source::Sum(col::SLEW_POWER, col::DERRICK_POWER),
                rgb: GRAY,
                width: 2,
            },
            Curve {
                label: "slewing drive",
                source: Source::Column(col::SLEW_POWER),
                rgb: BLUE,
                width: 2,
            },
            Curve {
                label: "derricking drive",
                source: Source::Column(col::DERRICK_POWER),
                rgb: RED,
                width: 2,
            },
        ],
    },
    Figure {
        file: "motor_torque.png",
        title: "Electromagnetic torque of the motors",
        y_label: "torque [N·m]",
        curves: &[
            Curve {
                label: "slewing motor",
                source: Source::Column(col::SLEW_TORQUE),
                rgb: BLUE,
                width: 2,
            },
            Curve {
                label: "derricking motor",
                source: Source::Column(col::DERRICK_TORQUE),
                rgb: RED,
                width: 2,
            },
        ],
    },
    Figure {
        file: "motor_current.png",
        title: "Stator current magnitude |i| = √(iα² + iβ²) (phase peak)",
        y_label: "current [A]",
        curves: &[
            Curve {
                label: "slewing motor",
                source: Source::Hypot(col::SLEW_I_ALPHA, col::SLEW_I_BETA),
                rgb: BLUE,
                width: 2,
            },
            Curve {
                label: "derricking motor",
                source: Source::Hypot(col::DERRICK_I_ALPHA, col::DERRICK_I_BETA),
                rgb: RED,
                width: 2,
            },
        ],
    },
    Figure {
        file: "sway.png",
        title: "Load sway angles (Table 1 amplitudes)",
        y_label: "sway angle [rad]",
        curves: &[
            Curve {
                label: "along the boom",
                source: Source::Column(col::SWAY_ALONG),
                rgb: BLUE,
                width: 2,
            },
            Curve {
                label: "perpendicular to the boom",
                source: Source::Column(col::SWAY_PERPENDICULAR),
                rgb: RED,
                width: 2,
            },
        ],
    },
    Figure {
        file: "dc_link.png",
        title: "DC-link voltage of the inverters (rectifier, chopper and trips: docs/model.md 7.3)",
        y_label: "voltage [V]",
        curves: &[
            Curve {
                label: "slewing drive",
                source: Source::Column(col::SLEW_DC_LINK),
                rgb: BLUE,
                width: 2,
            },
            Curve {
                label: "derricking drive",
                source: Source::Column(col::DERRICK_DC_LINK),
                rgb: RED,
                width: 2,
            },
        ],
    },
];

/// Why figures could not be drawn.
#[derive(Debug, thiserror::Error)]
pub enum PlotError {
    /// The trace could not be read or lacks a column (the error names file, line and column).
    #[error(transparent)]
    Trace(#[from] TraceReadError),
    /// The output folder could not be created.
    #[error("cannot create figure folder {path}: {source}")]
    Dir {
        /// The folder.
        path: PathBuf,
        /// The OS error.
        source: std::io::Error,
    },
    /// The bundled font could not be loaded.
    #[error("bundled font DejaVu Sans could not be registered")]
    Font,
    /// The time window holds fewer than two samples of the trace.
    #[error("trace {path}: fewer than two samples in the window [{from_s}, {to_s}] s (the trace covers [{first_s}, {last_s}] s)")]
    EmptyWindow {
        /// The trace.
        path: PathBuf,
        /// Window start \[s\].
        from_s: f64,
        /// Window end \[s\].
        to_s: f64,
        /// First time of the trace \[s\].
        first_s: f64,
        /// Last time of the trace \[s\].
        last_s: f64,
    },
    /// Drawing or encoding a figure failed.
    #[error("figure {path}: {message}")]
    Draw {
        /// The PNG file.
        path: PathBuf,
        /// What the drawing backend said.
        message: String,
    },
}

/// Register the bundled font as plotters' `sans-serif` family (once per process).
fn register_fonts() -> Result<(), PlotError> {
    static DONE: OnceLock<bool> = OnceLock::new();
    let ok = *DONE.get_or_init(|| {
        plotters::style::register_font("sans-serif", FontStyle::Normal, dejavu::sans::regular())
            .is_ok()
            && plotters::style::register_font("sans-serif", FontStyle::Bold, dejavu::sans::bold())
                .is_ok()
    });
    if ok {
        Ok(())
    } else {
        Err(PlotError::Font)
    }
}

/// Every trace column the figures need, `time[s]` first, without repeats.
pub fn required_columns() -> Vec<&'static str> {
    let mut out = vec![TIME_COLUMN];
    for f in &FIGURES {
        for c in f.curves {
            for n in c.source.columns() {
                if !out.contains(&n) {
                    out.push(n);
                }
            }
        }
    }
    out
}

/// Read the trace at `trace` and write every figure of [`FIGURES`] into `out_dir` (created if
/// needed). Returns the files written, in the order of [`FIGURES`].
pub fn plot_trace(trace: &Path, out_dir: &Path) -> Result<Vec<PathBuf>, PlotError> {
    plot_trace_window(trace, out_dir, None)
}

/// [`plot_trace`] over the samples with time in `window` = [from, to] \[s\] only (`None`: all),
/// e.g. a few milliseconds to see the current ripple of a switching inverter in a trace
/// written every plant step at a small `dt-s`.
pub fn plot_trace_window(
    trace: &Path,
    out_dir: &Path,
    window: Option<(f64, f64)>,
) -> Result<Vec<PathBuf>, PlotError> {
    let names = required_columns();
    let mut data = TraceReader::open(trace)?.read_columns(&names)?;
    if let Some((from_s, to_s)) = window {
        let t = &data[0];
        let first = t.iter().position(|&x| x >= from_s).unwrap_or(t.len());
        let end = t.iter().rposition(|&x| x <= to_s).map_or(0, |i| i + 1);
        if end < first + 2 {
            return Err(PlotError::EmptyWindow {
                path: trace.to_path_buf(),
                from_s,
                to_s,
                first_s: t.first().copied().unwrap_or(f64::NAN),
                last_s: t.last().copied().unwrap_or(f64::NAN),
            });
        }
        for c in &mut data {
            c.truncate(end);
            c.drain(..first);
        }
    }
    let col = |n: &str| -> &[f64] {
        let i = names.iter().position(|m| *m == n).expect("required column");
        &data[i]
    };
    std::fs::create_dir_all(out_dir).map_err(|source| PlotError::Dir {
        path: out_dir.to_path_buf(),
        source,
    })?;
    register_fonts()?;
    let t = col(TIME_COLUMN);
    let mut written = Vec::with_capacity(FIGURES.len());
    for fig in &FIGURES {
        let curves: Vec<(Curve, Vec<f64>)> = fig
            .curves
            .iter()
            .map(|c| {
                let v = match c.source {
                    Source::Column(a) => col(a).to_vec(),
                    Source::Sum(a, b) => col(a).iter().zip(col(b)).map(|(x, y)| x + y).collect(),
                    Source::Hypot(a, b) => col(a)
                        .iter()
                        .zip(col(b))
                        .map(|(x, y)| x.hypot(*y))
                        .collect(),
                };
                (*c, v)
            })
            .collect();
        let path = out_dir.join(fig.file);
        draw_figure(&path, fig, t, &curves).map_err(|message| PlotError::Draw {
            path: path.clone(),
            message,
        })?;
        written.push(path);
    }
    Ok(written)
}

/// Min/max envelope of (t, y) in `buckets` equal index ranges, in time order; non-finite values
/// are left out. Series no longer than two points per bucket are returned whole.
pub fn envelope(t: &[f64], y: &[f64], buckets: usize) -> Vec<(f64, f64)> {
    let n = t.len().min(y.len());
    let finite = |i: &usize| t[*i].is_finite() && y[*i].is_finite();
    if n <= 2 * buckets.max(1) {
        return (0..n).filter(finite).map(|i| (t[i], y[i])).collect();
    }
    let mut out = Vec::with_capacity(2 * buckets);
    for b in 0..buckets {
        let (lo, hi) = (b * n / buckets, (b + 1) * n / buckets);
        let mut min: Option<usize> = None;
        let mut max: Option<usize> = None;
        for i in (lo..hi).filter(finite) {
            if min.is_none_or(|m| y[i] < y[m]) {
                min = Some(i);
            }
            if max.is_none_or(|m| y[i] > y[m]) {
                max = Some(i);
            }
        }
        match (min, max) {
            (Some(a), Some(b)) if a == b => out.push((t[a], y[a])),
            (Some(a), Some(b)) => {
                let (p, q) = if a < b { (a, b) } else { (b, a) };
                out.push((t[p], y[p]));
                out.push((t[q], y[q]));
            }
            _ => {}
        }
    }
    out
}

/// Range of the finite values, padded by 5 % (a flat or empty series gets a unit-wide range).
fn padded_range(values: impl Iterator<Item = f64>) -> (f64, f64) {
    let (mut lo, mut hi) = (f64::INFINITY, f64::NEG_INFINITY);
    for v in values.filter(|v| v.is_finite()) {
        lo = lo.min(v);
        hi = hi.max(v);
    }
    if lo > hi {
        return (-1.0, 1.0);
    }
    let span = hi - lo;
    if span <= f64::EPSILON * hi.abs().max(lo.abs()).max(1e-300) {
        let d = (hi.abs() * 0.1).max(1e-9);
        return (lo - d, hi + d);
    }
    (lo - 0.05 * span, hi + 0.05 * span)
}

fn font(size: f64, style: FontStyle) -> TextStyle<'static> {
    FontDesc::new(FontFamily::SansSerif, size, style).into()
}

fn draw_figure(
    path: &Path,
    fig: &Figure,
    t: &[f64],
    curves: &[(Curve, Vec<f64>)],
) -> Result<(), String> {
    let e = |e: &dyn std::fmt::Display| e.to_string();
    let series: Vec<(Curve, Vec<(f64, f64)>)> = curves
        .iter()
        .map(|(c, v)| (*c, envelope(t, v, ENVELOPE_BUCKETS)))
        .collect();
    let (t0, t1) = padded_time(t);
    let (y0, y1) = padded_range(series.iter().flat_map(|(_, p)| p.iter().map(|q| q.1)));

    let root = BitMapBackend::new(path, (FIGURE_WIDTH, FIGURE_HEIGHT)).into_drawing_area();
    root.fill(&WHITE).map_err(|x| e(&x))?;
    let mut chart = ChartBuilder::on(&root)
        .caption(fig.title, font(30.0, FontStyle::Bold))
        .margin(24)
        .x_label_area_size(64)
        .y_label_area_size(110)
        .build_cartesian_2d(t0..t1, y0..y1)
        .map_err(|x| e(&x))?;
    let y_fmt = tick_format(y1 - y0, 10);
    let x_fmt = tick_format(t1 - t0, 12);
    chart
        .configure_mesh()
        .x_desc("time [s]")
        .x_label_formatter(&|v| x_fmt(*v))
        .y_label_formatter(&|v| y_fmt(*v))
        .y_desc(fig.y_label)
        .x_labels(12)
        .y_labels(10)
        .label_style(font(18.0, FontStyle::Normal))
        .axis_desc_style(font(22.0, FontStyle::Normal))
        .bold_line_style(RGBColor(200, 200, 200).stroke_width(1))
        .light_line_style(RGBColor(238, 238, 238).stroke_width(1))
        .draw()
        .map_err(|x| e(&x))?;
    if y0 < 0.0 && y1 > 0.0 {
        chart
            .draw_series(LineSeries::new(
                [(t0, 0.0), (t1, 0.0)],
                RGBColor(90, 90, 90).stroke_width(1),
            ))
            .map_err(|x| e(&x))?;
    }
    // Thick lines are drawn as one-pixel polylines shifted by whole pixels: plotters fills a
    // polygon for a stroke wider than 1 px, whose joins spike out of the plot where a dense
    // series turns back on itself (or repeats a pixel).
    let (w_px, h_px) = chart.plotting_area().dim_in_pixel();
    let (px, py) = (
        (t1 - t0) / f64::from(w_px.max(1)),
        (y1 - y0) / f64::from(h_px.max(1)),
    );
    for (c, points) in &series {
        let color = RGBColor(c.rgb.0, c.rgb.1, c.rgb.2);
        let n = c.width.max(1);
        for k in 0..n * n {
            let (dx, dy) = (f64::from(k % n) * px, f64::from(k / n) * py);
            let drawn = chart
                .draw_series(LineSeries::new(
                    points.iter().map(|&(t, y)| (t + dx, y + dy)),
                    color.stroke_width(1),
                ))
                .map_err(|x| e(&x))?;
            if k == 0 {
                drawn.label(c.label).legend(move |(x, y)| {
                    PathElement::new(vec![(x, y), (x + 26, y)], color.stroke_width(4))
                });
            }
        }
    }
    chart
        .configure_series_labels()
        .position(legend_corner(&series, (t0, t1), (y0, y1)))
        .label_font(font(20.0, FontStyle::Normal))
        .legend_area_size(40)
        .background_style(WHITE.mix(0.9))
        .border_style(BLACK)
        .margin(12)
        .draw()
        .map_err(|x| e(&x))?;
    root.present().map_err(|x| e(&x))?;
    Ok(())
}

/// The corner of the plot where the legend covers the fewest curve points (upper right when
/// that is free).
fn legend_corner(
    series: &[(Curve, Vec<(f64, f64)>)],
    (t0, t1): (f64, f64),
    (y0, y1): (f64, f64),
) -> SeriesLabelPosition {
    // Fraction of the plot the legend takes, roughly, for up to three entries.
    let (w, h) = (0.26, 0.08 + 0.05 * series.len() as f64);
    let corners = [
        (SeriesLabelPosition::UpperRight, true, true),
        (SeriesLabelPosition::UpperLeft, false, true),
        (SeriesLabelPosition::LowerRight, true, false),
        (SeriesLabelPosition::LowerLeft, false, false),
    ];
    let covered = |right: bool, upper: bool| {
        series
            .iter()
            .flat_map(|(_, p)| p.iter())
            .filter(|(t, y)| {
                let fx = (t - t0) / (t1 - t0);
                let fy = (y - y0) / (y1 - y0);
                (if right { fx > 1.0 - w } else { fx < w })
                    && (if upper { fy > 1.0 - h } else { fy < h })
            })
            .count()
    };
    corners
        .into_iter()
        .min_by_key(|&(_, r, u)| covered(r, u))
        .map(|c| c.0)
        .unwrap_or(SeriesLabelPosition::UpperRight)
}

/// Tick label formatter for an axis of `span` with about `ticks` labels: as many decimals as
/// the tick spacing needs, scientific notation for very small or very large spacings.
fn tick_format(span: f64, ticks: u32) -> impl Fn(f64) -> String {
    // plotters puts ticks at multiples of 1, 2 or 5 × 10^k, at most `ticks` of them.
    let raw = (span / ticks.saturating_sub(1).max(1) as f64).abs();
    let mag = if raw > 0.0 && raw.is_finite() {
        let p = raw.log10().floor();
        let nice = [1.0, 2.0, 5.0, 10.0]
            .into_iter()
            .map(|m| m * 10f64.powf(p))
            .find(|s| *s >= raw * (1.0 - 1e-9))
            .unwrap_or(10f64.powf(p + 1.0));
        nice.log10().floor() as i32
    } else {
        0
    };
    move |v: f64| {
        if !(-4..=6).contains(&mag) {
            format!("{v:.1e}")
        } else {
            let decimals = (-mag).max(0) as usize;
            let s = format!("{v:.decimals$}");
            // No "-0" or "-0.00" at the zero tick.
            if s.trim_start_matches('-')
                .chars()
                .all(|c| c == '0' || c == '.')
            {
                s.trim_start_matches('-').to_string()
            } else {
                s
            }
        }
    }
}

/// Time range of the trace (a single row gets a unit-wide range).
fn padded_time(t: &[f64]) -> (f64, f64) {
    let finite = || t.iter().copied().filter(|v| v.is_finite());
    let lo = finite().fold(f64::INFINITY, f64::min);
    let hi = finite().fold(f64::NEG_INFINITY, f64::max);
    if lo >= hi {
        let c = if lo.is_finite() { lo } else { 0.0 };
        return (c, c + 1.0);
    }
    (lo, hi)
}
