//! The Python package (`python/crane_hil`, iceoryx2 Python bindings) against the real plant:
//! the wire contract seen from another language.
//!
//! - `python/crane_hil/_wire.py` is generated from `crane-plant wire-schema --json`; a test
//!   fails when it is stale (any field's offset, size or type, any constant).
//! - The package's pytest suite (`python/tests`, with the `crane_plant` fixture) runs here.
//! - The V/f example (`examples/python/vf_controller.py`, on the package) starts the
//!   derricking drive softly to its slip speed.
//!
//! Needs python3 with `iceoryx2==0.10.0` and pytest 9: `pip install ./python 'pytest>=9,<10'`
//! (CI installs them). The package is imported from the source tree (`PYTHONPATH=python`),
//! so the tests always see the checked-in code. Without python3, iceoryx2 or pytest a test
//! prints why and skips; under CI (`CI=true`) it fails instead, so CI never passes without
//! running them. `CRANE_HIL_PYTHON` selects another interpreter.

use crane_controller_sdk::wire::plant_to_controller::{fault, status};
use crane_controller_sdk::wire::DriveInfo;
use crane_hil_tests::{bin, stderr, stdout, Instance};
use std::path::{Path, PathBuf};
use std::process::Command;
use std::time::Duration;

const WORKSPACE: &str = concat!(env!("CARGO_MANIFEST_DIR"), "/..");
/// Lockstep runs are not paced, but this machine is shared with builds: be generous.
const LONG: Duration = Duration::from_secs(300);

const INSTALL: &str = "pip install ./python 'pytest>=9,<10'";

fn script() -> PathBuf {
    Path::new(WORKSPACE).join("examples/python/vf_controller.py")
}

fn python_dir() -> PathBuf {
    Path::new(WORKSPACE).join("python")
}

/// A Python command with the source tree's package first on the path and the plant binary.
fn python_command(py: &str) -> Command {
    let mut cmd = Command::new(py);
    cmd.env("PYTHONPATH", python_dir())
        .env("PYTHONDONTWRITEBYTECODE", "1")
        .env("CRANE_PLANT", bin("crane-plant"));
    cmd
}

/// Skip (print why, return None) on a developer machine; fail under CI.
fn missing(what: String) -> Option<String> {
    if std::env::var("CI").is_ok_and(|v| !v.is_empty() && v != "false") {
        panic!("{what}");
    }
    eprintln!("SKIPPED: {what}");
    None
}

/// The Python interpreter, if it runs `probe` successfully (`None`: skipped, said why).
fn python_with(probe: &str, need: &str) -> Option<String> {
    let py = std::env::var("CRANE_HIL_PYTHON").unwrap_or_else(|_| "python3".to_string());
    let out = match python_command(&py).args(["-c", probe]).output() {
        Ok(o) => o,
        Err(e) => {
            return missing(format!(
                "cannot run the Python interpreter {py:?} ({e}): this test needs {need}: \
                 {INSTALL}"
            ))
        }
    };
    if !out.status.success() {
        return missing(format!("{py:?} lacks {need}: {INSTALL}\n{}", stderr(&out)));
    }
    Some(py)
}

/// The interpreter with the iceoryx2 bindings of the version the Rust side uses (a different
/// version fails at connect with VersionMismatch).
fn python() -> Option<String> {
    let probe = "import importlib.metadata as m, iceoryx2; \
                 v = m.version('iceoryx2'); assert v == '0.10.0', f'iceoryx2 {v}, not 0.10.0'";
    python_with(probe, "the iceoryx2 0.10.0 bindings")
}

fn json_file(path: &Path) -> serde_json::Value {
    let text = std::fs::read_to_string(path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
    serde_json::from_str(&text).expect("valid JSON report")
}

fn f(v: &serde_json::Value, key: &str) -> f64 {
    v[key]
        .as_f64()
        .unwrap_or_else(|| panic!("{key} missing in {v}"))
}

fn u(v: &serde_json::Value, key: &str) -> u64 {
    v[key]
        .as_u64()
        .unwrap_or_else(|| panic!("{key} missing in {v}"))
}

/// Peak |i_αβ| of the derricking motor in the offline direct-on-line start (every plant step).
fn dol_peak_current(inst: &Instance) -> f64 {
    let trace = inst.path("dol.csv");
    let out = Command::new(bin("crane-plant"))
        .args(["simulate", "--duration", "0.5", "--trace-rate", "20000"])
        .arg("--trace")
        .arg(&trace)
        .output()
        .expect("simulate runs");
    assert!(out.status.success(), "simulate: {}", stderr(&out));
    let text = std::fs::read_to_string(&trace).expect("DOL trace");
    let mut lines = text.lines();
    let header: Vec<&str> = lines.next().expect("header").split(',').collect();
    let col = |name: &str| {
        header
            .iter()
            .position(|h| *h == name)
            .unwrap_or_else(|| panic!("no column {name} in {header:?}"))
    };
    let (ia, ib) = (col("derrick_i_alpha[A]"), col("derrick_i_beta[A]"));
    lines
        .map(|l| {
            let v: Vec<f64> = l.split(',').map(|x| x.parse().unwrap()).collect();
            v[ia].hypot(v[ib])
        })
        .fold(0.0, f64::max)
}

/// Minimal complex arithmetic for the T-circuit.
#[derive(Clone, Copy)]
struct C(f64, f64);
impl C {
    fn add(self, o: C) -> C {
        C(self.0 + o.0, self.1 + o.1)
    }
    fn mul(self, o: C) -> C {
        C(self.0 * o.0 - self.1 * o.1, self.0 * o.1 + self.1 * o.0)
    }
    fn div(self, o: C) -> C {
        let d = o.0 * o.0 + o.1 * o.1;
        C(
            (self.0 * o.0 + self.1 * o.1) / d,
            (self.1 * o.0 - self.0 * o.1) / d,
        )
    }
    fn abs(self) -> f64 {
        self.0.hypot(self.1)
    }
}

/// Steady-state electromagnetic torque [N·m] of the T-circuit fed with a symmetric voltage of
/// phase peak `u_v` at `f_hz`, rotor at mechanical speed `w_m` [rad/s].
fn steady_torque(d: &DriveInfo, u_v: f64, f_hz: f64, w_m: f64) -> f64 {
    let p = f64::from(d.pole_pairs);
    let we = 2.0 * std::f64::consts::PI * f_hz;
    let s = (we - p * w_m) / we;
    let z2 = C(
        d.rotor_resistance_ohm / s,
        we * d.rotor_leakage_inductance_h,
    );
    let zm = C(0.0, we * d.mutual_inductance_h);
    let z = C(d.stator_resistance_ohm, we * d.stator_leakage_inductance_h)
        .add(zm.mul(z2).div(zm.add(z2)));
    let i1 = C(u_v / 2f64.sqrt(), 0.0).div(z); // per-phase rms
    let i2 = i1.mul(zm).div(zm.add(z2)).abs();
    3.0 * p / we * i2 * i2 * d.rotor_resistance_ohm / s
}

/// Steady-state speed [rad/s] of the V/f drive at `f_hz`, `u_v` under `load_nm`: the speed on
/// the stable branch (between breakdown and synchronous speed) where motor torque = load.
fn steady_speed(d: &DriveInfo, u_v: f64, f_hz: f64, load_nm: f64) -> f64 {
    let sync = 2.0 * std::f64::consts::PI * f_hz / f64::from(d.pole_pairs);
    let (mut lo, mut hi) = (0.6 * sync, sync * (1.0 - 1e-9));
    assert!(
        steady_torque(d, u_v, f_hz, lo) > load_nm,
        "load above the torque at 40 % slip: no stable operating point"
    );
    for _ in 0..100 {
        let m = 0.5 * (lo + hi);
        if steady_torque(d, u_v, f_hz, m) > load_nm {
            lo = m;
        } else {
            hi = m;
        }
    }
    0.5 * (lo + hi)
}

#[test]
fn python_vf_controller_starts_the_derricking_drive_softly_to_its_slip_speed() {
    let Some(py) = python() else { return };
    let mut inst = Instance::new("python-vf");
    let dol_peak = dol_peak_current(&inst);

    // 12 s: the 3 s ramp, the catch-up to the slip speed (done by ~4.5 s) and one full load
    // sway period for the average. The command timeout is raised to 10 s: lockstep results do
    // not depend on timing, and a descheduled Python process on a busy 2-core machine must not
    // trip the drive (a trip would still be caught below).
    const DURATION_S: f64 = 12.0;
    const TARGET: f64 = 90.0;
    const RAMP_S: f64 = 3.0;
    const BOOST_V: f64 = 25.0;
    let report = inst.path("plant.json");
    let plant = inst.spawn_plant(&[
        "--duration",
        &DURATION_S.to_string(),
        "--command-timeout-ms",
        "10000",
        "--report-json",
        report.to_str().unwrap(),
    ]);
    // The plant's parameters as the Rust SDK reads them (to check what Python computed).
    let info = *inst.observer(LONG).info();
    let crane = &info.crane;
    // The load hangs from the trolley: its sway (period 2π√(H/g) ≈ 6.3 s) swings the
    // trolley's load torque by ±15 N·m, the speed by about ±5 rad/s. The mean over one
    // sway period removes it.
    let sway_period_s =
        2.0 * std::f64::consts::PI * (crane.suspension_length_m / crane.gravity_m_per_s2).sqrt();

    let mut cmd = python_command(&py);
    cmd.arg(script())
        .args(["--instance", &inst.name, "--json"])
        .args(["--target-speed", &TARGET.to_string()])
        .args(["--ramp-time", &RAMP_S.to_string()])
        .args(["--boost-voltage", &BOOST_V.to_string()])
        .args(["--mean-window", &format!("{sway_period_s:.6}")])
        // Lockstep does not depend on timing: wait as long as a loaded machine needs.
        .args(["--connect-timeout", "300", "--state-timeout", "300"]);
    let ctrl = inst.spawn("vf_controller.py", cmd);
    let c = inst.wait(ctrl, LONG);
    assert!(c.status.success(), "Python controller: {}", stderr(&c));
    let p = inst.wait(plant, LONG);
    assert!(p.status.success(), "plant: {}", stderr(&p));
    let s: serde_json::Value = serde_json::from_str(stdout(&c).trim())
        .unwrap_or_else(|e| panic!("controller JSON ({e}): {}", stdout(&c)));
    let r = json_file(&report);
    let d = &s["derricking"];

    // --- the run: every period answered in lockstep, ended by the plant's FINAL state ---
    let periods = (DURATION_S / info.control_period_s).round() as u64;
    assert_eq!(s["stop_reason"], "plant-stopped", "{s}");
    assert_eq!(u(&s, "periods"), periods, "{s}");
    assert_eq!(u(&s, "last_period"), periods);
    assert!((f(&s, "sim_time_s") - DURATION_S).abs() < 1e-9, "{s}");
    let k = &r["counters"];
    assert_eq!(u(k, "commands_on_time"), periods, "{k}");
    for key in [
        "stale_commands",
        "missing_commands",
        "rejected_commands",
        "clamped_commands",
        "command_timeouts",
    ] {
        assert_eq!(u(k, key), 0, "{key}: {k}");
    }

    // --- Python read PlantInfo with the layout Rust wrote ---
    let p_pairs = f64::from(info.derricking.pole_pairs);
    let f_target = p_pairs * TARGET / (2.0 * std::f64::consts::PI);
    assert!((f(&s, "f_target_hz") - f_target).abs() < 1e-12, "{s}");

    // --- never tripped; the slewing drive stayed off ---
    assert_eq!(u(&s, "status"), u64::from(status::RUNNING), "{s}");
    assert_eq!(u(&s, "fault"), u64::from(fault::NONE), "{s}");
    assert_eq!(u(d, "tripped_states"), 0, "{d}");
    assert_eq!(u(&s["slewing"], "status"), u64::from(status::OFF));
    assert_eq!(f(&s["slewing"], "max_current_a"), 0.0);

    // --- speed: an open-loop V/f drive runs at synchronous speed minus the slip of its load ---
    // Steady state of the T-circuit at f_target with U(f_target), loaded with the trolley
    // resistance reduced to the motor (W·r/(u·η) = 68.4 N·m with the default parameters):
    // about 75.8 rad/s (measured 75.5), a slip of about 14 rad/s below the 90 rad/s target; the rotor
    // resistance is high (2 Ω), dT/dω ≈ −3.3 N·m per rad/s there.
    let u_rated = 2f64.sqrt() * 380.0 / 3f64.sqrt();
    let u_target = (BOOST_V + (u_rated - BOOST_V) * f_target / 50.0).min(u_rated);
    let load = info.derricking.reduced_resistance_nm;
    let predicted = steady_speed(&info.derricking, u_target, f_target, load);
    let slip = TARGET - predicted;
    let mean = f(&s, "mean_derricking_encoder_speed_rad_s");
    let last = f(&s, "final_derricking_encoder_speed_rad_s");
    let i_max = f(&s, "max_derricking_current_a");
    let tq_max = f(&s, "max_derricking_torque_nm");
    let tq_plant = f(&r["characteristics"], "derrick_motor_torque_max_nm");
    eprintln!(
        "V/f {TARGET} rad/s ({f_target:.2} Hz, {u_target:.1} V) under {load:.2} N·m: predicted \
         {predicted:.2} rad/s (slip {slip:.2} rad/s = {:.1} %); measured mean over the last \
         {sway_period_s:.3} s {mean:.2} rad/s, final {last:.2} rad/s; max |i| {i_max:.2} A vs \
         DOL {dol_peak:.2} A (ratio {:.3}); max |torque| {tq_max:.2} N·m (plant {tq_plant:.2}); \
         {} periods in {:.2} s wall, publish->send p50 {:.1} µs p99 {:.1} µs",
        100.0 * slip / TARGET,
        i_max / dol_peak,
        u(&s, "periods"),
        f(&s, "wall_s"),
        f(&s, "response_p50_ns") / 1e3,
        f(&s, "response_p99_ns") / 1e3,
    );
    assert!(
        slip > 0.1 * TARGET && slip < 0.25 * TARGET,
        "the predicted slip {slip} rad/s is not what this motor and load give: parameters changed?"
    );
    // Tolerance 1 rad/s (7 % of the slip, 1.1 % of the target): what is left of the decaying
    // sway after averaging over one sway period, which is not exactly 2π√(H/g) because the
    // trolley is not a fixed pivot (measured residuals 0.05..0.6 rad/s for 11..15 s runs);
    // the encoder's quantisation (0.77 rad/s per count per 1 ms window) averages out. A load
    // error of ±3.3 N·m (5 %) would already move the speed by 1 rad/s.
    assert!(
        (mean - predicted).abs() <= 1.0,
        "mean speed {mean} rad/s, predicted {predicted} ± 1.0 rad/s"
    );
    // The instantaneous speed still swings with the sway: ±5.4 rad/s at most (±15 N·m).
    assert!(
        (last - predicted).abs() <= 6.0,
        "final speed {last} rad/s, predicted {predicted} ± 6.0 rad/s"
    );

    // --- soft start: peak current well below the direct-on-line inrush ---
    assert!(
        (60.0..90.0).contains(&dol_peak),
        "DOL reference peak {dol_peak} A"
    );
    // Measured 33.4 A (at the end of the ramp, where the acceleration torque adds to the load)
    // against 74.7 A: ratio 0.45.
    assert!(
        i_max < 0.6 * dol_peak,
        "V/f peak {i_max} A is not well below the DOL peak {dol_peak} A"
    );
    assert!(i_max < info.derricking.overcurrent_trip_a);
    // The plant's maximum over every step is at least the controller's over period starts.
    assert!(
        tq_plant >= tq_max * (1.0 - 1e-12) && tq_plant <= tq_max * 1.02,
        "plant max torque {tq_plant}, controller saw {tq_max}"
    );
}

#[test]
fn generated_python_wire_module_matches_the_rust_structs() {
    let Some(py) = python_with("import sys", "python3") else {
        return;
    };
    let inst = Instance::new("python-gen");
    let schema = inst.path("schema.json");
    let out = Command::new(bin("crane-plant"))
        .args(["wire-schema", "--json"])
        .output()
        .expect("crane-plant runs");
    assert!(out.status.success(), "wire-schema: {}", stderr(&out));
    std::fs::write(&schema, &out.stdout).expect("schema written");
    let check = python_command(&py)
        .arg(python_dir().join("tools/gen_wire.py"))
        .arg("--schema")
        .arg(&schema)
        .arg("--check")
        .output()
        .expect("gen_wire.py runs");
    assert!(
        check.status.success(),
        "python/crane_hil/_wire.py is not what the Rust wire structs generate:\n{}",
        stderr(&check)
    );
}

#[test]
fn python_package_pytest_suite_passes_against_the_plant() {
    let probe = "import iceoryx2, pytest; \
                 assert pytest.version_tuple[0] == 9, f'pytest {pytest.__version__}, not 9'";
    let Some(py) = python_with(probe, "iceoryx2 0.10.0 and pytest 9") else {
        return;
    };
    let out = python_command(&py)
        .args(["-m", "pytest", "-q", "-rs", "-p", "no:cacheprovider"])
        .arg(python_dir().join("tests"))
        .current_dir(python_dir())
        .output()
        .expect("pytest runs");
    let text = stdout(&out);
    eprintln!("{text}");
    assert!(
        out.status.success(),
        "pytest failed:\n{text}\n{}",
        stderr(&out)
    );
    let summary = text.lines().last().unwrap_or_default();
    assert!(
        summary.contains("passed") && !summary.contains("skipped"),
        "pytest ran no test or skipped some: {summary}"
    );
}
