//! The plant survives abuse: fuzzed command payloads, controllers killed at random moments, a
//! plant killed under a live controller and restarted, stale shared memory of crashed runs, and
//! malformed command lines and configuration files. Real processes, one iceoryx2 instance per
//! test (see `tests/src/lib.rs`).

use crane_controller_sdk::prelude::*;
use crane_controller_sdk::wire::controller_to_plant::drive_flags;
use crane_controller_sdk::wire::plant_to_controller::{command_flags, fault, plant_flags, status};
use crane_hil_tests::{instance_files, stderr, stdout, wait_for_state, Instance};
use std::process::Output;
use std::time::{Duration, Instant};

/// Upper bound of any wait on a child: only a hang comes near it (a realtime run on a loaded
/// machine skips missed periods, so its wall time can be many times its simulated time).
const LONG: Duration = Duration::from_secs(300);

// ---------------------------------------------------------------------------------------------
// Helpers
// ---------------------------------------------------------------------------------------------

/// SplitMix64: a tiny deterministic PRNG (no dependency).
struct Rng(u64);

impl Rng {
    fn next(&mut self) -> u64 {
        self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^ (z >> 31)
    }

    fn below(&mut self, n: u64) -> u64 {
        self.next() % n
    }

    /// Uniform in [0, 1).
    fn unit(&mut self) -> f64 {
        (self.next() >> 11) as f64 / (1u64 << 53) as f64
    }

    fn sign(&mut self) -> f64 {
        if self.next() & 1 == 0 {
            1.0
        } else {
            -1.0
        }
    }

    fn millis(&mut self, lo: u64, hi: u64) -> Duration {
        Duration::from_millis(lo + self.below(hi - lo + 1))
    }
}

fn json(path: &std::path::Path) -> serde_json::Value {
    let text = std::fs::read_to_string(path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
    serde_json::from_str(&text).expect("valid JSON report")
}

/// The energy balance of a JSON report: every figure present and finite.
fn assert_finite_energy(r: &serde_json::Value) {
    for key in [
        "input_j",
        "external_j",
        "stored_change_j",
        "dissipated_j",
        "residual_rel",
    ] {
        let v = r["energy"][key].as_f64();
        assert!(
            v.is_some_and(f64::is_finite),
            "energy.{key} is not a finite number: {}",
            r["energy"]
        );
    }
}

/// Every simulated quantity of a state is finite and the applied voltages within the limit.
fn assert_state_sane(st: &PlantState, limit: f64) {
    let c = &st.crane;
    let crane = [
        ("alpha", c.alpha_rad),
        ("phi", c.phi_rad),
        ("psi", c.psi_rad),
        ("x", c.x_m),
        ("z", c.z_m),
        ("beta", c.beta_rad),
        ("alpha rate", c.alpha_rate_rad_s),
        ("phi rate", c.phi_rate_rad_s),
        ("psi rate", c.psi_rate_rad_s),
        ("x rate", c.x_rate_m_s),
        ("z rate", c.z_rate_m_s),
        ("beta rate", c.beta_rate_rad_s),
        ("sway along", c.sway_along_rad),
        ("sway perpendicular", c.sway_perpendicular_rad),
        ("sway total", c.sway_total_rad),
        ("rope force", c.rope_force_n),
        ("tower torque", c.tower_torque_nm),
        ("sim time", st.sim_time_s),
    ];
    for (name, v) in crane {
        assert!(
            v.is_finite(),
            "period {}: crane {name} = {v}",
            st.period_index
        );
    }
    for (drive, d) in [("slewing", &st.slewing), ("derricking", &st.derricking)] {
        let values = [
            ("i_a", d.i_a_a),
            ("i_b", d.i_b_a),
            ("i_c", d.i_c_a),
            ("i_alpha", d.i_alpha_a),
            ("i_beta", d.i_beta_a),
            ("encoder angle", d.encoder_angle_rad),
            ("encoder speed", d.encoder_speed_rad_s),
            ("flux alpha", d.rotor_flux_alpha_wb),
            ("flux beta", d.rotor_flux_beta_wb),
            ("torque", d.torque_nm),
            ("u_alpha", d.u_alpha_v),
            ("u_beta", d.u_beta_v),
            ("power", d.power_w),
            ("rotor speed", d.rotor_speed_rad_s),
            ("rotor angle", d.rotor_angle_rad),
        ];
        for (name, v) in values {
            assert!(
                v.is_finite(),
                "period {}: {drive} {name} = {v}",
                st.period_index
            );
        }
        // Running, the modulator's limit is u_dc/√3 of the actual link voltage (above the
        // nominal limit while regeneration charges the link, below it in a sag). Off, the
        // terminals are a diode bridge: no line-to-line voltage beyond the link plus two diode
        // drops (1 V each by default), so at most a hexagon vertex, (2/3)·(u_dc + 2 V).
        let u = d.u_alpha_v.hypot(d.u_beta_v);
        let u_dc = d.dc_link_true_voltage_v;
        // (A blocking diode's phase may overshoot its rail by what the induced voltage rises
        // within one plant step: the bridge updates its conduction at step boundaries; 1 %.)
        let bound = if d.status == status::RUNNING {
            u_dc / 3f64.sqrt()
        } else {
            2.0 / 3.0 * (u_dc + 2.0) * 1.01
        };
        assert!(
            u <= bound * (1.0 + 1e-12),
            "period {}: {drive} (status {}) applies {u} V > {bound} V at a {u_dc} V link (nominal limit {limit} V)",
            st.period_index,
            d.status
        );
    }
}

/// A state in which both drives are tripped by the command timeout.
fn both_timed_out(s: &PlantState) -> bool {
    [&s.slewing, &s.derricking]
        .iter()
        .all(|d| d.status == status::TRIPPED && d.fault == fault::COMMAND_TIMEOUT)
}

/// A state in which both drives run without a fault.
fn both_running(s: &PlantState) -> bool {
    [&s.slewing, &s.derricking]
        .iter()
        .all(|d| d.status == status::RUNNING && d.fault == fault::NONE)
}

/// A state in a failure message: period, drive status and fault, the command counters.
fn brief(s: &PlantState) -> String {
    let t = &s.timing;
    format!(
        "period {} (sim {:.4} s), slewing {}/{}, derricking {}/{} (status/fault), commands \
         on time {}, stale {}, missing {}, timeouts {}",
        s.period_index,
        s.sim_time_s,
        s.slewing.status,
        s.slewing.fault,
        s.derricking.status,
        s.derricking.fault,
        t.commands_on_time,
        t.stale_commands,
        t.missing_commands,
        t.command_timeouts
    )
}

/// The iceoryx2 nodes of an instance, for a failure message: alive, dead (whose ports the
/// plant frees) and dead without details (killed while creating the node: iceoryx2 cannot
/// clean these under a custom root, and every dead-node pass of the plant lists them again).
fn nodes_of(instance: &str) -> String {
    use iceoryx2::node::NodeView;
    use iceoryx2::prelude::*;
    let Ok(config) = crane_controller_sdk::wire::instance_config_in(None, instance) else {
        return "?".to_string();
    };
    let (mut alive, mut dead, mut bare, mut other) = (0, 0, 0, 0);
    let _ = Node::<ipc::Service>::list(&config, |state| {
        match &state {
            NodeState::Alive(_) => alive += 1,
            NodeState::Dead(v) if v.details().is_none() => bare += 1,
            NodeState::Dead(_) => dead += 1,
            NodeState::Inaccessible(_) | NodeState::Undefined(_) => other += 1,
        }
        CallbackProgression::Continue
    });
    format!("{alive} alive, {dead} dead, {bare} dead without details, {other} other")
}

/// Output of a child that should still be running, for a failure message.
fn describe(out: &Output) -> String {
    format!(
        "exit {:?}\nstdout:\n{}\nstderr:\n{}",
        out.status,
        stdout(out),
        stderr(out)
    )
}

/// The output of a child, SIGKILLed first if it still runs.
fn output_of(inst: &mut Instance, k: usize) -> Output {
    if inst.running(k) {
        inst.kill(k);
    }
    inst.wait(k, LONG)
}

// ---------------------------------------------------------------------------------------------
// 1. Bad-command fuzz
// ---------------------------------------------------------------------------------------------

const VOLTAGE_KINDS: [&str; 8] = [
    "random bits",
    "NaN",
    "+inf",
    "-inf",
    "huge",
    "-0",
    "subnormal",
    "in range",
];

/// A voltage component of one of the kinds, and its kind.
fn fuzz_voltage(rng: &mut Rng, limit: f64) -> (usize, f64) {
    const MANTISSA: u64 = (1 << 52) - 1;
    const SIGN: u64 = 1 << 63;
    let kind = rng.below(VOLTAGE_KINDS.len() as u64) as usize;
    let v = match kind {
        0 => f64::from_bits(rng.next()),
        1 => match rng.below(3) {
            0 => f64::NAN,
            1 => -f64::NAN,
            // Quiet or signalling NaN with a random payload and sign.
            _ => f64::from_bits(
                0x7ff0_0000_0000_0000 | (rng.next() & MANTISSA).max(1) | (rng.next() & SIGN),
            ),
        },
        2 => f64::INFINITY,
        3 => f64::NEG_INFINITY,
        4 => rng.sign() * [1e300, f64::MAX, 1e20, 1e6][rng.below(4) as usize],
        5 => -0.0,
        6 => rng.sign() * f64::from_bits((rng.next() & MANTISSA).max(1)),
        _ => (2.0 * rng.unit() - 1.0) * 1.1 * limit,
    };
    (kind, v)
}

/// A flag word: the defined combinations or any u32 (unknown bits included).
fn fuzz_flags(rng: &mut Rng) -> u32 {
    match rng.below(6) {
        0 => 0,
        1 => drive_flags::ENABLE,
        2 => drive_flags::FAULT_RESET,
        3 => drive_flags::ENABLE | drive_flags::FAULT_RESET,
        _ => rng.next() as u32,
    }
}

#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Outcome {
    Applied,
    Clamped,
    Rejected,
}

/// What the plant's inverter stage must do with a drive command (`InverterStage::apply`): a
/// non-finite voltage is rejected when ENABLE is set, but taken as a disable (0 V) when ENABLE is
/// clear; a finite magnitude above the limit is clamped, also when disabling.
fn expected_outcome(c: &DriveCommand, limit: f64) -> Outcome {
    let enable = c.flags & drive_flags::ENABLE != 0;
    if !(c.u_alpha_v.is_finite() && c.u_beta_v.is_finite()) {
        return if enable {
            Outcome::Rejected
        } else {
            Outcome::Applied
        };
    }
    if c.u_alpha_v.hypot(c.u_beta_v) > limit {
        Outcome::Clamped
    } else {
        Outcome::Applied
    }
}

fn outcome_flags(o: Outcome) -> u32 {
    match o {
        Outcome::Applied => 0,
        Outcome::Clamped => command_flags::CLAMPED,
        Outcome::Rejected => command_flags::REJECTED,
    }
}

/// What the fuzzer sent.
#[derive(Debug, Default)]
struct Sent {
    payloads: u64,
    answers: u64,
    voltage_kinds: [u64; 8],
    flag_words: u64,
    unknown_flag_bits: u64,
    reserved_nonzero: u64,
    old_period: u64,
    future_period: u64,
    max_period: u64,
    duplicate_answer: u64,
    // Of the answers (the commands the plant applies), per drive:
    rejected: u64,
    clamped: u64,
    non_finite_disable: u64,
}

impl Sent {
    fn stale(&self) -> u64 {
        self.old_period + self.future_period + self.max_period + self.duplicate_answer
    }
}

fn fuzz_drive(rng: &mut Rng, limit: f64, sent: &mut Sent) -> DriveCommand {
    let (ka, ua) = fuzz_voltage(rng, limit);
    let (kb, ub) = fuzz_voltage(rng, limit);
    sent.voltage_kinds[ka] += 1;
    sent.voltage_kinds[kb] += 1;
    let flags = fuzz_flags(rng);
    sent.flag_words += 1;
    if flags & !(drive_flags::ENABLE | drive_flags::FAULT_RESET) != 0 {
        sent.unknown_flag_bits += 1;
    }
    // Garbage in the fields of the modes not selected (αβ hold): they must be ignored.
    let unused = if rng.below(4) == 0 {
        f64::from_bits(rng.next())
    } else {
        0.0
    };
    if unused.to_bits() != 0 {
        sent.reserved_nonzero += 1;
    }
    DriveCommand {
        u_alpha_v: ua,
        u_beta_v: ub,
        flags,
        phasor_amplitude_v: unused,
        phasor_speed_rad_s: unused,
        duty_b: unused,
        ..DriveCommand::default()
    }
}

fn fuzz_command(rng: &mut Rng, limit: f64, answers: u64, sent: &mut Sent) -> ControllerCommand {
    ControllerCommand {
        answers_period: answers,
        // Any stamp: the plant must not use it.
        send_monotonic_ns: rng.next() | 1,
        slewing: fuzz_drive(rng, limit, sent),
        derricking: fuzz_drive(rng, limit, sent),
    }
}

#[test]
fn fuzzed_commands_are_counted_exactly_and_never_corrupt_the_plant() {
    let mut inst = Instance::new("fuzz");
    let report = inst.path("fuzz.json");
    const DURATION_S: f64 = 10.0;
    let plant = inst.spawn_plant(&[
        "--duration",
        "10",
        // Generous: the fuzzer always answers, no period may be given up.
        "--command-timeout-ms",
        "5000",
        "--report-json",
        report.to_str().unwrap(),
    ]);
    let conn = inst.connect(Role::Controller, LONG);
    let info = *conn.info();
    assert_eq!(
        info.clock_mode,
        crane_controller_sdk::wire::clock_mode::LOCKSTEP
    );
    let limits = [
        info.slewing.voltage_limit_v,
        info.derricking.voltage_limit_v,
    ];
    let limit = limits[0].max(limits[1]);
    let steps = (DURATION_S / info.dt_s).round() as u64;
    let periods = steps.div_ceil(u64::from(info.steps_per_period));

    let mut rng = Rng(0xC0FF_EE00_2024_0001);
    let mut sent = Sent::default();
    let mut expected_flags = [0u32; 2];
    let mut states = 0u64;
    let started = Instant::now();
    let send = |c: &ControllerCommand, sent: &mut Sent| {
        conn.send(c).expect("send");
        sent.payloads += 1;
    };
    let last = loop {
        let st = conn
            .receive(Duration::from_secs(10))
            .unwrap_or_else(|e| panic!("after {} states: {e}", states));
        states += 1;
        let k = st.period_index;
        // Lockstep: every state is seen, in order.
        assert_eq!(k, states - 1, "period index sequence");
        assert_state_sane(&st, limit);
        // The state of period k reports what the plant did with the answer of period k - 1.
        assert_eq!(
            [st.slewing.command_flags, st.derricking.command_flags],
            expected_flags,
            "period {k}: command flags of the previous answer"
        );
        let t = &st.timing;
        assert_eq!(t.commands_on_time, k, "period {k}: on time");
        assert_eq!(t.rejected_commands, sent.rejected, "period {k}: rejected");
        assert_eq!(t.clamped_commands, sent.clamped, "period {k}: clamped");
        assert_eq!(t.missing_commands, 0, "period {k}: missing");
        assert_eq!(t.command_timeouts, 0, "period {k}: timeouts");
        if st.plant_flags & plant_flags::FINAL != 0 {
            break st;
        }
        assert!(k < periods, "no FINAL state after {periods} periods");

        // Wrong answers first (discarded, counted stale), then the answer, sometimes a
        // duplicate of it afterwards (stale in the next period).
        let wrong = [0, 0, 0, 1, 1, 1, 2, 2, 3, 3][rng.below(10) as usize];
        for _ in 0..wrong {
            let answers = match rng.below(3) {
                0 => {
                    sent.old_period += 1;
                    k.wrapping_sub(1 + rng.below(1000))
                }
                1 => {
                    sent.future_period += 1;
                    k + 1 + rng.below(1000)
                }
                _ => {
                    sent.max_period += 1;
                    u64::MAX
                }
            };
            let c = fuzz_command(&mut rng, limit, answers, &mut sent);
            send(&c, &mut sent);
        }
        let c = fuzz_command(&mut rng, limit, k, &mut sent);
        // The answer is checked against u_dc/√3 of each link's voltage at the instant it is
        // applied: in lockstep, the instant of this state (the links move with the load).
        let applied_limits = [
            st.slewing.dc_link_true_voltage_v / 3f64.sqrt(),
            st.derricking.dc_link_true_voltage_v / 3f64.sqrt(),
        ];
        for (i, d) in [&c.slewing, &c.derricking].into_iter().enumerate() {
            let o = expected_outcome(d, applied_limits[i]);
            match o {
                Outcome::Rejected => sent.rejected += 1,
                Outcome::Clamped => sent.clamped += 1,
                Outcome::Applied => {}
            }
            if d.flags & drive_flags::ENABLE == 0
                && !(d.u_alpha_v.is_finite() && d.u_beta_v.is_finite())
            {
                sent.non_finite_disable += 1;
            }
            expected_flags[i] = outcome_flags(o);
        }
        send(&c, &mut sent);
        sent.answers += 1;
        // Not after the last answer: the plant ends without reading the queue.
        if k + 1 < periods && rng.below(10) == 0 {
            let d = fuzz_command(&mut rng, limit, k, &mut sent);
            sent.duplicate_answer += 1;
            send(&d, &mut sent);
        }
    };
    let wall = started.elapsed();
    drop(conn);
    let out = inst.wait(plant, LONG);
    assert!(out.status.success(), "plant: {}", describe(&out));

    eprintln!(
        "fuzz: {} payloads in {wall:?}: {} answers, stale {} (old {}, future {}, u64::MAX {}, \
         duplicate {}); voltage components {:?}; {} flag words ({} with unknown bits), {} \
         garbage in unused mode fields; expected per drive: {} rejected, {} clamped, {} non-finite \
         disables",
        sent.payloads,
        sent.answers,
        sent.stale(),
        sent.old_period,
        sent.future_period,
        sent.max_period,
        sent.duplicate_answer,
        VOLTAGE_KINDS
            .iter()
            .zip(sent.voltage_kinds)
            .map(|(n, c)| format!("{n}: {c}"))
            .collect::<Vec<_>>(),
        sent.flag_words,
        sent.unknown_flag_bits,
        sent.reserved_nonzero,
        sent.rejected,
        sent.clamped,
        sent.non_finite_disable,
    );
    assert!(sent.payloads >= 100_000, "{} payloads", sent.payloads);
    for (n, c) in VOLTAGE_KINDS.iter().zip(sent.voltage_kinds) {
        assert!(c > 1000, "too few {n} voltages: {c}");
    }
    assert!(sent.non_finite_disable > 1000 && sent.unknown_flag_bits > 1000);

    // The final state and the JSON report carry exactly our bookkeeping.
    assert_eq!(last.period_index, periods, "final period index");
    let t = &last.timing;
    assert_eq!(t.commands_received, sent.payloads, "commands received");
    assert_eq!(t.commands_on_time, sent.answers, "on time");
    assert_eq!(t.stale_commands, sent.stale(), "stale");
    assert_eq!(t.rejected_commands, sent.rejected, "rejected");
    assert_eq!(t.clamped_commands, sent.clamped, "clamped");
    assert_eq!(t.missing_commands, 0);
    assert_eq!(t.command_timeouts, 0);
    let r = json(&report);
    let c = &r["counters"];
    assert_eq!(c["commands_received"], sent.payloads, "{c}");
    assert_eq!(c["commands_on_time"], sent.answers, "{c}");
    assert_eq!(c["stale_commands"], sent.stale(), "{c}");
    assert_eq!(c["rejected_commands"], sent.rejected, "{c}");
    assert_eq!(c["clamped_commands"], sent.clamped, "{c}");
    assert_eq!(c["missing_commands"], 0, "{c}");
    assert_eq!(r["steps"], steps);
    assert_finite_energy(&r);
    let text = stdout(&out);
    assert!(
        text.contains(&format!("{} stale", sent.stale()))
            && text.contains(&format!("{} rejected", sent.rejected)),
        "{text}"
    );
}

// ---------------------------------------------------------------------------------------------
// 2. Controllers SIGKILLed at random moments
// ---------------------------------------------------------------------------------------------

#[test]
fn controllers_killed_at_random_moments_never_take_the_plant_down() {
    const KILLS: usize = 24;
    let mut inst = Instance::new("kill-loop");
    let report = inst.path("plant.json");
    // 24 direct-on-line runs drive the trolley outward for a minute in all: move its outer
    // limit switch out of the way, this test is about command timeouts.
    let config = inst.path("wide.toml");
    std::fs::write(&config, "[crane]\ntrolley-max-outreach-m = 1000.0\n").unwrap();
    let plant = inst.spawn_plant(&[
        "--command-timeout-ms",
        "50",
        "--config",
        config.to_str().unwrap(),
        "--report-json",
        report.to_str().unwrap(),
    ]);
    let obs = inst.observer(LONG);
    let limit = obs.info().slewing.voltage_limit_v;
    let mut rng = Rng(0x0B5E_55ED_0000_0002);
    let started = Instant::now();
    let (mut commanding, mut before_commanding) = (0, 0);
    // A first controller, so that the plant has seen one and trips when commands stop.
    let first = inst.spawn_controller("echo-controller", &["--enable"]);
    served(&mut inst, &obs, first, 100, "first controller");
    inst.terminate(first);
    let out = inst.wait(first, Duration::from_secs(10));
    assert!(out.status.success(), "first controller: {}", describe(&out));
    let mut last_on_time = 0;
    for i in 0..KILLS {
        // The plant without a controller: its drives tripped by the timeout.
        let idle = wait_for_state(&obs, Duration::from_secs(10), both_timed_out)
            .unwrap_or_else(|| panic!("round {i}: drives not tripped without a controller"));
        // A victim, SIGKILLed after a random life: while starting, connecting, waiting for a
        // state, computing or sending.
        let victim = inst.spawn_controller("dol-controller", &[]);
        let life = rng.millis(2, 200);
        std::thread::sleep(life);
        if !inst.running(victim) {
            let out = inst.wait(victim, LONG);
            panic!(
                "round {i}: the controller ended on its own within {life:?}: {}",
                describe(&out)
            );
        }
        inst.kill(victim);
        assert!(inst.running(plant), "round {i}: plant died");
        let mut newest = None;
        let tripped = wait_for_state(&obs, Duration::from_secs(10), |s| {
            newest = Some(*s);
            both_timed_out(s)
        })
        .unwrap_or_else(|| {
            panic!(
                "round {i}: drives not tripped after the kill (victim killed after {life:?}); \
                 newest state: {}; before the victim: {}; nodes: {}",
                newest.as_ref().map_or("none".to_string(), brief),
                brief(&idle),
                nodes_of(&inst.name)
            )
        });
        assert_state_sane(&tripped, limit);
        if tripped.timing.commands_on_time > idle.timing.commands_on_time {
            commanding += 1;
        } else {
            before_commanding += 1;
        }

        // A new controller connects and commands the plant: both drives RUNNING again, with
        // commands that cannot be the killed one's.
        let checker = inst.spawn_controller("echo-controller", &["--enable"]);
        let min = tripped.timing.commands_on_time + 100;
        let resumed = wait_for_state(&obs, Duration::from_secs(10), |s| {
            s.timing.commands_on_time > min && both_running(s)
        });
        let Some(resumed) = resumed else {
            let out = output_of(&mut inst, checker);
            panic!(
                "round {i} (victim killed after {life:?}): no takeover by a new controller \
                 (newest state: {}; nodes: {}); controller: {}",
                obs.try_receive()
                    .ok()
                    .flatten()
                    .as_ref()
                    .map_or("none".to_string(), brief),
                nodes_of(&inst.name),
                describe(&out)
            );
        };
        assert_state_sane(&resumed, limit);
        assert!(inst.running(plant), "round {i}: plant died");
        last_on_time = resumed.timing.commands_on_time;
        // The checker stops cleanly on SIGTERM (it disables the drives and exits 0).
        inst.terminate(checker);
        let out = inst.wait(checker, Duration::from_secs(10));
        assert!(
            out.status.success(),
            "round {i}: checker: {}",
            describe(&out)
        );
    }
    let wall = started.elapsed();
    eprintln!(
        "kill loop: {KILLS} controllers SIGKILLed in {wall:?} ({commanding} while commanding, \
         {before_commanding} before their first command applied), {KILLS} takeovers, plant alive"
    );
    assert!(inst.running(plant));
    drop(obs);
    inst.terminate(plant);
    let out = inst.wait(plant, LONG);
    assert!(out.status.success(), "plant on SIGTERM: {}", describe(&out));
    let text = stdout(&out);
    assert!(
        text.contains("served") && text.contains("commands:"),
        "report printed: {text}"
    );
    let r = json(&report);
    let c = &r["counters"];
    // Every round ended with the drives tripped by the timeout at least once (2 drives).
    assert!(
        c["command_timeouts"].as_u64().unwrap() >= 2 * KILLS as u64,
        "{c}"
    );
    assert!(
        c["commands_on_time"].as_u64().unwrap() >= last_on_time,
        "{c}"
    );
    assert_finite_energy(&r);
}

// ---------------------------------------------------------------------------------------------
// 3. Plant SIGKILLed under a live controller and restarted
// ---------------------------------------------------------------------------------------------

/// How the controller of the killed plant is left while the new plant starts.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Survivor {
    /// It has a short state timeout: it reports the plant gone and exits before the restart.
    None,
    /// It has a long state timeout: alive, blocked waiting for states, during the restart.
    Waiting,
    /// It has a long state timeout and is SIGSTOPped during the restart.
    Stopped,
}

const SHORT_STATE_TIMEOUT_MS: u64 = 300;

fn spawn_dol(inst: &mut Instance, next: Survivor) -> usize {
    let timeout = match next {
        Survivor::None => SHORT_STATE_TIMEOUT_MS.to_string(),
        _ => "60000".to_string(),
    };
    inst.spawn_controller("dol-controller", &["--state-timeout-ms", &timeout])
}

/// An observer connected to the plant with process id `pid`, once it publishes states.
fn observe_plant(inst: &mut Instance, pid: u32) -> PlantConnection {
    let start = Instant::now();
    loop {
        let obs = inst.observer(LONG);
        if obs.info().plant_pid == u64::from(pid) {
            return obs;
        }
        assert!(
            start.elapsed() < Duration::from_secs(20),
            "plant info of pid {} instead of {pid}",
            obs.info().plant_pid
        );
        std::thread::sleep(Duration::from_millis(20));
    }
}

/// Wait until the plant has applied more than `n` commands (of a controller that commands it).
fn served(inst: &mut Instance, obs: &PlantConnection, ctrl: usize, n: u64, what: &str) {
    if wait_for_state(obs, Duration::from_secs(20), |s| {
        s.timing.commands_on_time > n
    })
    .is_none()
    {
        let out = output_of(inst, ctrl);
        panic!(
            "{what}: the plant was not served; controller: {}",
            describe(&out)
        );
    }
}

#[test]
fn a_plant_killed_under_a_live_controller_restarts_and_serves_again() {
    const RESTARTS: usize = 6;
    let cases = [Survivor::None, Survivor::Waiting, Survivor::Stopped];
    let mut inst = Instance::new("plant-restart");
    let mut plant = inst.spawn_plant(&[]);
    let mut ctrl = spawn_dol(&mut inst, cases[0]);
    let obs = {
        let pid = inst.pid(plant);
        observe_plant(&mut inst, pid)
    };
    served(&mut inst, &obs, ctrl, 100, "first plant");
    drop(obs);
    let started = Instant::now();
    let mut gone_after = Vec::new();
    for i in 0..RESTARTS {
        let case = cases[i % cases.len()];
        let next = cases[(i + 1) % cases.len()];
        inst.kill(plant);
        let killed_at = Instant::now();
        match case {
            Survivor::None => {
                let out = inst.wait(ctrl, Duration::from_secs(20));
                let waited = killed_at.elapsed();
                assert!(!out.status.success(), "restart {i}: {}", describe(&out));
                let msg = stderr(&out);
                assert!(msg.contains("gone"), "restart {i}: {msg}");
                assert!(!msg.contains("panicked"), "restart {i}: {msg}");
                assert!(
                    waited < Duration::from_millis(SHORT_STATE_TIMEOUT_MS + 1500),
                    "restart {i}: plant reported gone after {waited:?}"
                );
                gone_after.push(waited);
            }
            Survivor::Waiting | Survivor::Stopped => {
                std::thread::sleep(Duration::from_millis(SHORT_STATE_TIMEOUT_MS));
                assert!(
                    inst.running(ctrl),
                    "restart {i}: controller with a long state timeout ended"
                );
                if case == Survivor::Stopped {
                    inst.signal(ctrl, libc::SIGSTOP);
                }
            }
        }

        // The new plant starts on the same instance: the killed plant's resources (and the
        // old controller, alive or stopped) do not block it.
        plant = inst.spawn_plant(&[]);
        let obs = {
            let pid = inst.pid(plant);
            observe_plant(&mut inst, pid)
        };
        let first = wait_for_state(&obs, Duration::from_secs(10), |_| true)
            .unwrap_or_else(|| panic!("restart {i}: the new plant publishes no state"));
        assert_eq!(
            first.protocol_version,
            crane_controller_sdk::wire::PROTOCOL_VERSION
        );
        assert!(inst.running(plant), "restart {i}: new plant died");

        match case {
            Survivor::None => {}
            Survivor::Waiting => {
                // The controller from before picks up the new plant's states and commands it.
                served(
                    &mut inst,
                    &obs,
                    ctrl,
                    100,
                    &format!("restart {i}: old controller"),
                );
                inst.terminate(ctrl);
                let out = inst.wait(ctrl, Duration::from_secs(10));
                assert!(
                    out.status.success(),
                    "restart {i}: old controller on SIGTERM: {}",
                    describe(&out)
                );
            }
            Survivor::Stopped => {
                // The stopped controller still holds the command slot: a new one is refused
                // cleanly, naming the instance.
                let refused = inst.spawn_controller("dol-controller", &[]);
                let out = inst.wait(refused, Duration::from_secs(20));
                assert!(!out.status.success(), "restart {i}: {}", describe(&out));
                let msg = stderr(&out);
                assert!(
                    msg.contains("already controlled") && msg.contains(&inst.name),
                    "restart {i}: {msg}"
                );
                assert!(inst.running(plant), "restart {i}: new plant died");
                // Once the stopped controller is killed, a new one takes over.
                inst.kill(ctrl);
            }
        }
        // A new controller is served by the restarted plant.
        let before = obs
            .try_receive()
            .ok()
            .flatten()
            .map_or(0, |s| s.timing.commands_on_time);
        ctrl = spawn_dol(&mut inst, next);
        served(
            &mut inst,
            &obs,
            ctrl,
            before + 100,
            &format!("restart {i} ({case:?}): new controller"),
        );
        let st = obs.try_receive().ok().flatten();
        if let Some(st) = st {
            assert_state_sane(&st, obs.info().slewing.voltage_limit_v);
        }
        assert!(inst.running(plant), "restart {i}: new plant died");
    }
    eprintln!(
        "plant restarts: {RESTARTS} SIGKILLs and restarts in {:?} (cases {:?}); controllers \
         reported the plant gone after {gone_after:?} (state timeout {SHORT_STATE_TIMEOUT_MS} ms)",
        started.elapsed(),
        cases
    );
    inst.terminate(plant);
    let out = inst.wait(plant, LONG);
    assert!(
        out.status.success(),
        "last plant on SIGTERM: {}",
        describe(&out)
    );
    assert!(stdout(&out).contains("served"), "{}", stdout(&out));
    // The last controller ends on the plant's FINAL state.
    let c = inst.wait(ctrl, Duration::from_secs(20));
    assert!(c.status.success(), "last controller: {}", describe(&c));
}

// ---------------------------------------------------------------------------------------------
// 4. Stale shared memory
// ---------------------------------------------------------------------------------------------

/// Run a plant and a controller, then SIGKILL both (plant first), leaving their files.
fn crash_a_run(inst: &mut Instance) -> (Vec<String>, Vec<String>) {
    let plant = inst.spawn_plant(&[]);
    let ctrl = inst.spawn_controller("dol-controller", &["--state-timeout-ms", "60000"]);
    let obs = inst.observer(LONG);
    wait_for_state(&obs, LONG, |s| s.timing.commands_on_time > 1000).expect("crashed run ran");
    drop(obs);
    inst.kill(plant);
    inst.kill(ctrl);
    instance_files(&inst.name)
}

#[test]
fn stale_shared_memory_of_a_crashed_run_never_blocks_the_next_start() {
    let mut inst = Instance::new("stale-shm");
    for round in ["plant first", "controller first"] {
        let (shm, root) = crash_a_run(&mut inst);
        // The crashed processes left their files behind.
        assert!(
            shm.iter().any(|f| !f.ends_with("global_mgmt")),
            "{round}: no stale shared memory left: {shm:?}"
        );
        assert!(
            root.iter()
                .any(|f| f.ends_with(".service") || f.contains("node")),
            "{round}: no stale static files left: {root:?}"
        );
        let report = inst.path(&format!("{}.json", round.replace(' ', "-")));
        let start_plant = |inst: &mut Instance| {
            inst.spawn_plant(&[
                "--duration",
                "0.5",
                "--report-json",
                report.to_str().unwrap(),
            ])
        };
        let (plant, ctrl) = if round == "plant first" {
            let p = start_plant(&mut inst);
            (p, inst.spawn_controller("dol-controller", &[]))
        } else {
            // The controller starts among the stale files and waits for the plant.
            let c = inst.spawn_controller("dol-controller", &[]);
            std::thread::sleep(Duration::from_millis(100));
            assert!(
                inst.running(c),
                "{round}: controller gave up before the plant started"
            );
            (start_plant(&mut inst), c)
        };
        let c = inst.wait(ctrl, LONG);
        assert!(c.status.success(), "{round}: controller: {}", describe(&c));
        let p = inst.wait(plant, LONG);
        assert!(p.status.success(), "{round}: plant: {}", describe(&p));
        let text = stdout(&p);
        assert!(
            text.contains("5000 on time") && text.contains("0 stale") && text.contains("0 missing"),
            "{round}: {text}"
        );
        let r = json(&report);
        assert_eq!(r["steps"], 10_000, "{round}");
        assert_eq!(r["counters"]["commands_on_time"], 5000, "{round}");
        assert_finite_energy(&r);
        // Nothing of the crashed run (nor of the clean one) is left: the last one out of the
        // clean run removed the node counter and the instance directory too, unless an
        // orphaned event socket (below) keeps the directory, and with it the counter.
        let (shm_after, root_after) = instance_files(&inst.name);
        let dir = crane_controller_sdk::wire::instance_root(&inst.name);
        assert!(
            shm_after.iter().all(|f| f.ends_with("global_mgmt")),
            "{round}: shared memory left: {shm_after:?}"
        );
        let orphan = |f: &String| f.ends_with(".event") && !std::path::Path::new(f).is_dir();
        assert!(
            root_after
                .iter()
                .all(|f| std::path::Path::new(f).is_dir() || orphan(f)),
            "{round}: static files left: {root_after:?}"
        );
        if !root_after.iter().any(orphan) {
            assert!(
                shm_after.is_empty() && !std::path::Path::new(&dir).exists(),
                "{round}: left after the clean run: {shm_after:?} {root_after:?}"
            );
        }
        if root_after.iter().any(orphan) {
            // On a loaded machine a process can die between creating an event socket and
            // registering it; no dead-node cleanup sees such a socket. The next plant start
            // removes it.
            let p = inst.spawn_plant(&[]);
            drop(inst.observer(LONG));
            let (_, root_next) = instance_files(&inst.name);
            let left: Vec<&String> = root_after.iter().filter(|f| orphan(f)).collect();
            assert!(
                left.iter().all(|f| !root_next.contains(f)),
                "{round}: the next start left the orphaned sockets {left:?}"
            );
            inst.terminate(p);
            let out = inst.wait(p, LONG);
            assert!(out.status.success(), "{round}: {}", describe(&out));
        }
        eprintln!(
            "stale shm ({round}): ran to completion over {} stale shm files and {} static \
             entries",
            shm.len(),
            root.len()
        );
    }
}
