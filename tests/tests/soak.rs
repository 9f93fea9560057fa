//! Soak: a long run of plant and controller (CRANE_SOAK_SECONDS of wall time, default short for
//! CI). Lockstep loses no state message; real time reports every overrun as it happens.

use crane_controller_sdk::prelude::*;
use crane_hil_tests::{stderr, wait_for_state, Instance};
use std::time::{Duration, Instant};

fn soak_seconds() -> f64 {
    std::env::var("CRANE_SOAK_SECONDS")
        .ok()
        .and_then(|v| v.parse().ok())
        .unwrap_or(3.0)
}

#[test]
fn lockstep_soak_loses_no_state_message() {
    let mut inst = Instance::new("soak-lockstep");
    let report = inst.path("plant.json");
    let plant = inst.spawn_plant(&[
        "--command-timeout-ms",
        "5000",
        "--report-json",
        report.to_str().unwrap(),
    ]);
    // The test itself is the controller: it checks every period index arrives, in order.
    let conn = inst.connect(Role::Controller, Duration::from_secs(30));
    let start = Instant::now();
    let mut expected = None::<u64>;
    let mut answered = 0u64;
    while start.elapsed().as_secs_f64() < soak_seconds() {
        let s = conn.receive(Duration::from_secs(10)).expect("state");
        if let Some(e) = expected {
            assert_eq!(s.period_index, e, "state lost or repeated");
        }
        expected = Some(s.period_index + 1);
        let cmd = ControllerCommand {
            answers_period: s.period_index,
            ..Default::default()
        };
        conn.send(&cmd).unwrap();
        answered += 1;
    }
    drop(conn);
    inst.terminate(plant);
    let out = inst.wait(plant, Duration::from_secs(300));
    assert!(out.status.success(), "{}", stderr(&out));
    let r: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&report).unwrap()).unwrap();
    assert_eq!(
        r["counters"]["commands_on_time"].as_u64().unwrap(),
        answered
    );
    assert_eq!(r["counters"]["stale_commands"], 0);
    eprintln!(
        "lockstep soak: {answered} periods in {:.1} s, none lost",
        soak_seconds()
    );
    assert!(answered > 1000);
}

#[test]
fn realtime_soak_reports_every_overrun_as_it_happens() {
    let mut inst = Instance::new("soak-realtime");
    let report = inst.path("plant.json");
    let d = format!("{}", soak_seconds());
    let plant = inst.spawn_plant(&[
        "--clock",
        "realtime",
        "--duration",
        &d,
        "--report-json",
        report.to_str().unwrap(),
    ]);
    let ctrl = inst.spawn_controller("echo-controller", &[]);
    let obs = inst.observer(Duration::from_secs(30));
    // Watch the published counters: they never decrease, and the final state carries the same
    // totals as the report.
    let mut last = TimingCountersSeen::default();
    let fin = wait_for_state(
        &obs,
        Duration::from_secs(300) + Duration::from_secs_f64(20.0 * soak_seconds()),
        |s| {
            let now = TimingCountersSeen::of(s);
            assert!(
                now.ge(&last),
                "counters went backwards: {last:?} -> {now:?}"
            );
            last = now;
            s.plant_flags & crane_controller_sdk::wire::plant_to_controller::plant_flags::FINAL != 0
        },
    )
    .expect("final state");
    let out = inst.wait(plant, Duration::from_secs(300));
    assert!(out.status.success(), "{}", stderr(&out));
    let _ = inst.wait(ctrl, Duration::from_secs(10));
    let r: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&report).unwrap()).unwrap();
    let c = &r["counters"];
    assert_eq!(
        c["deadline_overruns"].as_u64().unwrap(),
        fin.timing.deadline_overruns
    );
    assert_eq!(
        c["missing_commands"].as_u64().unwrap(),
        fin.timing.missing_commands
    );
    assert_eq!(
        c["late_commands"].as_u64().unwrap(),
        fin.timing.late_commands
    );
    let periods = (soak_seconds() / 1e-4).round() as u64;
    assert_eq!(
        r["steps"].as_u64().unwrap(),
        2 * periods,
        "the plant kept pace to the end"
    );
    eprintln!(
        "realtime soak: {periods} periods, {} overruns, {} missing, {} late",
        fin.timing.deadline_overruns, fin.timing.missing_commands, fin.timing.late_commands
    );
}

#[derive(Debug, Default, Clone, Copy, PartialEq)]
struct TimingCountersSeen {
    overruns: u64,
    missing: u64,
    late: u64,
    on_time: u64,
    period: u64,
}

impl TimingCountersSeen {
    fn of(s: &PlantState) -> Self {
        Self {
            overruns: s.timing.deadline_overruns,
            missing: s.timing.missing_commands,
            late: s.timing.late_commands,
            on_time: s.timing.commands_on_time,
            period: s.period_index,
        }
    }
    fn ge(&self, o: &Self) -> bool {
        self.overruns >= o.overruns
            && self.missing >= o.missing
            && self.late >= o.late
            && self.on_time >= o.on_time
            && self.period >= o.period
    }
}

#[test]
fn shared_memory_of_an_instance_is_private_to_its_user() {
    let mut inst = Instance::new("perms");
    let plant = inst.spawn_plant(&[]);
    let _obs = inst.observer(Duration::from_secs(30));
    let prefix = crane_controller_sdk::wire::instance_prefix(&inst.name);
    let mut checked = 0;
    for e in std::fs::read_dir("/dev/shm").unwrap().flatten() {
        let name = e.file_name().to_string_lossy().into_owned();
        if name.starts_with(&prefix) && !name.ends_with("global_mgmt") {
            use std::os::unix::fs::PermissionsExt;
            let mode = e.metadata().unwrap().permissions().mode() & 0o777;
            assert_eq!(mode & 0o077, 0, "{name} is accessible to others: {mode:o}");
            checked += 1;
        }
    }
    assert!(checked > 0, "no shared memory found for {prefix}");
    inst.kill(plant);
}
