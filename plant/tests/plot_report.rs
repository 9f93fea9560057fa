//! Figures and Table 1 from a trace: a short offline run traced at every plant step is plotted
//! into valid PNGs of the documented size, and its trace gives exactly the run's own Table 1.

use crane_plant::model::PlantParams;
use crane_plant::offline::{simulate, OfflineOptions, OfflineResult};
use crane_plant::plot::{
    envelope, plot_trace, plot_trace_window, FIGURES, FIGURE_HEIGHT, FIGURE_WIDTH,
};
use crane_plant::report::from_trace::{characteristics_from_trace, FromTraceError, TraceSamples};
use crane_plant::trace::read::TraceReadError;
use std::path::{Path, PathBuf};
use std::sync::OnceLock;

/// A fresh folder under the system temp dir, unique to this process and `name`.
fn temp_dir(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("crane-plot-report-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

struct Run {
    trace: PathBuf,
    result: OfflineResult,
}

/// One 0.5 s run of the paper's scenario, traced at every plant step, shared by the tests.
fn run() -> &'static Run {
    static RUN: OnceLock<Run> = OnceLock::new();
    RUN.get_or_init(|| {
        let trace = temp_dir("run").join("trace.csv");
        let opts = OfflineOptions {
            duration_s: 0.5,
            trace: Some(trace.clone()),
            trace_every: 1,
        };
        let result = simulate(&PlantParams::default(), &opts, |_| {}).expect("simulate");
        let t = result.trace.expect("trace summary");
        assert_eq!(t.dropped, 0);
        assert_eq!(
            t.rows,
            result.report.steps + 1,
            "initial row + one per step"
        );
        Run { trace, result }
    })
}

fn be_u32(b: &[u8]) -> u32 {
    u32::from_be_bytes(b.try_into().unwrap())
}

#[test]
fn plot_writes_every_figure_as_a_png_of_the_documented_size() {
    let r = run();
    let out = temp_dir("figures");
    let files = plot_trace(&r.trace, &out).expect("plot");
    let names: Vec<String> = files
        .iter()
        .map(|f| f.file_name().unwrap().to_string_lossy().into_owned())
        .collect();
    for want in [
        "derricking_speeds.png",
        "slewing_speeds.png",
        "power.png",
        "motor_torque.png",
        "motor_current.png",
        "dc_link.png",
    ] {
        assert!(names.iter().any(|n| n == want), "{want} missing: {names:?}");
    }
    assert_eq!(files.len(), FIGURES.len());
    for f in &files {
        let bytes = std::fs::read(f).unwrap();
        assert!(
            bytes.len() > 20_000,
            "{}: only {} bytes",
            f.display(),
            bytes.len()
        );
        assert_eq!(
            &bytes[..8],
            b"\x89PNG\r\n\x1a\n",
            "{}: signature",
            f.display()
        );
        assert_eq!(&bytes[12..16], b"IHDR", "{}: first chunk", f.display());
        assert_eq!(be_u32(&bytes[16..20]), FIGURE_WIDTH, "{}", f.display());
        assert_eq!(be_u32(&bytes[20..24]), FIGURE_HEIGHT, "{}", f.display());

        // Decodes, and is not a blank canvas: white background plus many drawn pixels.
        let decoder = png::Decoder::new(std::fs::File::open(f).unwrap());
        let mut reader = decoder.read_info().unwrap();
        let mut buf = vec![0; reader.output_buffer_size()];
        let info = reader.next_frame(&mut buf).unwrap();
        assert_eq!((info.width, info.height), (FIGURE_WIDTH, FIGURE_HEIGHT));
        let px = info.color_type.samples();
        let pixels = &buf[..info.buffer_size()];
        let non_white = pixels
            .chunks(px)
            .filter(|p| p.iter().take(3).any(|&c| c < 200))
            .count();
        let total = (FIGURE_WIDTH * FIGURE_HEIGHT) as usize;
        assert!(
            non_white > total / 100 && non_white < total / 2,
            "{}: {non_white} of {total} pixels drawn",
            f.display()
        );
    }
}

#[test]
fn table_1_from_a_trace_of_every_step_is_the_runs_own() {
    let r = run();
    let t = characteristics_from_trace(&r.trace).expect("report from trace");
    assert_eq!(t.samples, r.result.report.steps, "step-0 row skipped");
    assert_eq!(t.every_step, Some(true));
    assert_eq!(t.last_step, Some(r.result.report.steps as f64));
    assert_eq!(t.characteristics, r.result.report.characteristics);
}

#[test]
fn a_decimated_trace_is_reported_as_such() {
    let r = run();
    let dir = temp_dir("decimated");
    let text = std::fs::read_to_string(&r.trace).unwrap();
    let mut lines = text.lines();
    let mut out = String::new();
    out.push_str(lines.next().unwrap());
    out.push('\n');
    for (k, l) in lines.enumerate() {
        if k % 10 == 0 {
            out.push_str(l);
            out.push('\n');
        }
    }
    let p = dir.join("decimated.csv");
    std::fs::write(&p, out).unwrap();
    let t = characteristics_from_trace(&p).unwrap();
    assert_eq!(t.every_step, Some(false));
    assert_eq!(t.samples, r.result.report.steps / 10);
    let full = r.result.report.characteristics;
    assert!(t.characteristics.rope_force_max_n <= full.rope_force_max_n);
}

/// The trace with column `name` renamed, cut to a few rows.
fn with_column_renamed(dir: &Path, name: &str) -> PathBuf {
    let text = std::fs::read_to_string(&run().trace).unwrap();
    let mut lines = text.lines();
    let header = lines.next().unwrap().replace(name, "renamed[-]");
    let body: Vec<&str> = lines.take(5).collect();
    let p = dir.join("missing.csv");
    std::fs::write(&p, format!("{header}\n{}\n", body.join("\n"))).unwrap();
    p
}

#[test]
fn a_missing_column_is_refused_by_name() {
    let dir = temp_dir("missing");
    let p = with_column_renamed(&dir, "slew_power[W]");
    let e = characteristics_from_trace(&p).unwrap_err();
    assert!(
        matches!(
            &e,
            FromTraceError::Read(TraceReadError::MissingColumn { column, .. }) if column == "slew_power[W]"
        ),
        "{e:?}"
    );
    let m = e.to_string();
    assert!(
        m.contains("slew_power[W]") && m.contains("missing.csv"),
        "{m}"
    );

    let p = with_column_renamed(&dir, "z_rate[m/s]");
    let m = plot_trace(&p, &dir.join("figs")).unwrap_err().to_string();
    assert!(
        m.contains("z_rate[m/s]") && m.contains("missing.csv"),
        "{m}"
    );
    assert!(
        !dir.join("figs").exists(),
        "nothing written for a bad trace"
    );
}

#[test]
fn malformed_and_empty_traces_are_refused_with_file_and_line() {
    let dir = temp_dir("malformed");
    let text = std::fs::read_to_string(&run().trace).unwrap();
    let lines: Vec<&str> = text.lines().take(4).collect();

    let mut bad: Vec<String> = lines.iter().map(|l| l.to_string()).collect();
    let mut fields: Vec<&str> = lines[2].split(',').collect();
    fields[5] = "x1.5";
    bad[2] = fields.join(",");
    let p = dir.join("bad.csv");
    std::fs::write(&p, bad.join("\n")).unwrap();
    let m = characteristics_from_trace(&p).unwrap_err().to_string();
    assert!(m.contains("bad.csv") && m.contains("line 3"), "{m}");
    assert!(m.contains("column 6 `x[m]`") && m.contains("x1.5"), "{m}");

    let short = format!("{}\n{}\n1,2,3\n", lines[0], lines[1]);
    let p = dir.join("short.csv");
    std::fs::write(&p, short).unwrap();
    let m = plot_trace(&p, &dir).unwrap_err().to_string();
    assert!(m.contains("short.csv") && m.contains("line 3"), "{m}");

    let p = dir.join("empty.csv");
    std::fs::write(&p, "").unwrap();
    let m = characteristics_from_trace(&p).unwrap_err().to_string();
    assert!(m.contains("empty.csv") && m.contains("empty"), "{m}");

    let p = dir.join("header_only.csv");
    std::fs::write(&p, format!("{}\n", lines[0])).unwrap();
    let m = plot_trace(&p, &dir).unwrap_err().to_string();
    assert!(
        m.contains("header_only.csv") && m.contains("no data rows"),
        "{m}"
    );

    let p = dir.join("initial_only.csv");
    std::fs::write(&p, format!("{}\n{}\n", lines[0], lines[1])).unwrap();
    let e = characteristics_from_trace(&p).unwrap_err();
    assert!(matches!(e, FromTraceError::NoSamples { .. }), "{e:?}");
}

#[test]
fn samples_are_read_back_from_the_trace_columns() {
    let r = run();
    let mut n = 0u64;
    for s in TraceSamples::open(&r.trace).unwrap() {
        let s = s.unwrap();
        assert!(s.rope_force_n.is_finite());
        n += 1;
    }
    assert_eq!(n, r.result.report.steps);
}

#[test]
fn the_envelope_keeps_every_extreme_of_a_long_series() {
    let n = 100_000;
    let t: Vec<f64> = (0..n).map(|i| i as f64 * 1e-3).collect();
    let mut y: Vec<f64> = (0..n).map(|i| (i as f64 * 0.37).sin()).collect();
    y[54_321] = 7.0;
    y[77_777] = -9.0;
    y[100] = f64::NAN;
    let e = envelope(&t, &y, 1000);
    assert!(e.len() <= 2000);
    assert!(e.iter().any(|p| p == &(t[54_321], 7.0)));
    assert!(e.iter().any(|p| p == &(t[77_777], -9.0)));
    assert!(e.iter().all(|p| p.1.is_finite()));
    assert!(e.windows(2).all(|w| w[0].0 < w[1].0), "time order");
    let short = envelope(&t[..50], &y[..50], 1000);
    assert_eq!(short.len(), 50);
}

#[test]
fn a_time_window_plots_only_its_samples_and_an_empty_one_is_refused() {
    let r = run();
    let out = temp_dir("window");
    let t_end = r.result.report.duration_s;
    let files = plot_trace_window(&r.trace, &out, Some((0.25 * t_end, 0.5 * t_end))).expect("plot");
    assert_eq!(files.len(), FIGURES.len());
    let full = temp_dir("window-full");
    plot_trace(&r.trace, &full).expect("plot");
    // The zoomed figure differs from the whole-run figure.
    let name = "motor_current.png";
    assert_ne!(
        std::fs::read(out.join(name)).unwrap(),
        std::fs::read(full.join(name)).unwrap()
    );
    let m = plot_trace_window(&r.trace, &out, Some((2.0 * t_end, 3.0 * t_end)))
        .unwrap_err()
        .to_string();
    assert!(
        m.contains("fewer than two samples") && m.contains("covers"),
        "{m}"
    );
}
