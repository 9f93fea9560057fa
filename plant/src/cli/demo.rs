//! `crane-plant demo`: a plant instance and `vf-controller` as two processes, running the
//! paper's manoeuvre (slewing and trolley travel together) under V/f soft starts, with live
//! progress, then the plant's report.

use anyhow::Context;
use crane_controller_sdk::prelude::*;
use crane_controller_sdk::wire;
use crane_plant::offline::{simulate, OfflineOptions};
use crane_plant::report::paper::format_comparison;
use crane_plant::report::Characteristics;
use indicatif::{ProgressBar, ProgressDrawTarget, ProgressStyle};
use std::io::IsTerminal;
use std::path::PathBuf;
use std::process::{Child, Command, Stdio};
use std::time::{Duration, Instant};

/// Arguments of `demo`.
#[derive(Debug, clap::Args)]
pub struct Args {
    /// Simulated duration [s].
    #[arg(long, default_value_t = 20.0)]
    duration: f64,
    /// Instance name (default: a private one for this run).
    #[arg(long)]
    instance: Option<String>,
    /// Write the plant's CSV trace here.
    #[arg(long)]
    trace: Option<PathBuf>,
    /// Pace the plant on the wall clock (`serve --clock realtime`) instead of lockstep.
    #[arg(long)]
    realtime: bool,
    #[command(flatten)]
    inverter: super::inverter_arg::InverterArg,
    #[command(flatten)]
    root: super::root::RootArgs,
}

struct Reaped(Child, &'static str);

impl Drop for Reaped {
    fn drop(&mut self) {
        let _ = self.0.kill();
        let _ = self.0.wait();
    }
}

fn sibling(name: &str) -> anyhow::Result<PathBuf> {
    let p = std::env::current_exe()?.with_file_name(name);
    anyhow::ensure!(
        p.exists(),
        "{} not found: build the whole workspace first (cargo build --release --workspace)",
        p.display()
    );
    Ok(p)
}

pub fn run(a: Args) -> anyhow::Result<()> {
    anyhow::ensure!(
        a.duration.is_finite() && a.duration > 0.0,
        "--duration {} is invalid: expected seconds > 0",
        a.duration
    );
    let instance = a
        .instance
        .clone()
        .unwrap_or_else(|| format!("demo-{}", std::process::id()));
    wire::check_instance_name(&instance)?;
    let controller = sibling("vf-controller")?;
    let report = std::env::temp_dir().join(format!("crane-demo-{instance}.json"));
    let mut plant_cmd = Command::new(std::env::current_exe()?);
    plant_cmd
        .args(["serve", "--instance", &instance, "--duration"])
        .arg(a.duration.to_string())
        .arg("--report-json")
        .arg(&report)
        .stdout(Stdio::piped())
        .stderr(Stdio::null());
    if let Some(t) = &a.trace {
        plant_cmd.arg("--trace").arg(t);
    }
    if a.realtime {
        plant_cmd.args(["--clock", "realtime"]);
    }
    plant_cmd.args(a.inverter.child_args());
    let mut ctrl_cmd = Command::new(&controller);
    ctrl_cmd.args(["--instance", &instance]);
    if let Some(root) = a.root.get() {
        plant_cmd.arg("--root-path").arg(root);
        ctrl_cmd.arg("--root-path").arg(root);
    }
    println!(
        "demo: plant on instance {instance:?} + vf-controller, {} s of slewing and trolley travel",
        a.duration
    );
    let mut plant = Reaped(plant_cmd.spawn()?, "plant");
    let mut ctrl = Reaped(
        ctrl_cmd
            .stdout(Stdio::null())
            .stderr(Stdio::piped())
            .spawn()?,
        "vf-controller",
    );

    let obs = PlantConnection::connect(
        &instance,
        &ConnectOptions {
            role: Role::Observer,
            connect_timeout: Duration::from_secs(10),
            root_path: a.root.root_path.clone(),
        },
    )?;
    let bar = ProgressBar::with_draw_target(
        Some((a.duration * 10.0) as u64),
        if std::io::stderr().is_terminal() {
            ProgressDrawTarget::stderr()
        } else {
            ProgressDrawTarget::hidden()
        },
    );
    bar.set_style(
        ProgressStyle::with_template("{bar:30} {msg}")
            .unwrap_or_else(|_| ProgressStyle::default_bar()),
    );
    let start = Instant::now();
    let mut last_print = 0.0;
    loop {
        if let Some(s) = obs.try_receive()? {
            bar.set_position((s.sim_time_s * 10.0) as u64);
            bar.set_message(format!(
                "t {:5.1} s | slew motor {:5.1} rad/s | trolley {:4.2} m/s at {:5.2} m | sway {:5.3} rad | {:.1}x real time",
                s.sim_time_s,
                s.slewing.rotor_speed_rad_s,
                s.crane.z_rate_m_s,
                s.crane.z_m,
                s.crane.sway_total_rad,
                s.sim_time_s / start.elapsed().as_secs_f64().max(1e-9)
            ));
            if bar.is_hidden() && s.sim_time_s >= last_print + 5.0 {
                last_print = s.sim_time_s;
                println!(
                    "t {:5.1} s: slew motor {:5.1} rad/s, trolley {:4.2} m/s, sway {:5.3} rad",
                    s.sim_time_s,
                    s.slewing.rotor_speed_rad_s,
                    s.crane.z_rate_m_s,
                    s.crane.sway_total_rad
                );
            }
        }
        if plant.0.try_wait()?.is_some() {
            break;
        }
        std::thread::sleep(Duration::from_millis(50));
    }
    bar.finish_and_clear();
    drop(obs);
    let status = plant.0.wait()?;
    let mut out = String::new();
    if let Some(mut o) = plant.0.stdout.take() {
        use std::io::Read;
        o.read_to_string(&mut out)?;
    }
    let cstatus = wait_for(&mut ctrl, Duration::from_secs(10))?;
    let _ = wire::remove_instance_files_in(a.root.get(), &instance);
    let vf = read_characteristics(&report);
    let _ = std::fs::remove_file(&report);
    // The plant's summary; its Table 1 follows below, beside the direct-on-line start.
    for line in out
        .lines()
        .take_while(|l| !l.starts_with("Table 1 characteristic"))
    {
        println!("{line}");
    }
    anyhow::ensure!(status.success(), "the plant failed: {status}");
    anyhow::ensure!(cstatus.success(), "vf-controller failed: {cstatus}");
    let vf = vf?;
    let dol = dol_characteristics(a.duration, &a.inverter)?;
    println!(
        "direct-on-line start (crane-plant simulate, {} s) beside this V/f run: the soft start \
         limits torques, currents and the elastic loads",
        a.duration
    );
    print!(
        "{}",
        format_comparison(&[("DOL (simulate)", &dol), ("V/f (this demo)", &vf)], true)
    );
    println!("demo: done in {:.1} s wall", start.elapsed().as_secs_f64());
    Ok(())
}

/// Table 1 of the plant's JSON report.
fn read_characteristics(path: &std::path::Path) -> anyhow::Result<Characteristics> {
    let text = std::fs::read_to_string(path)
        .with_context(|| format!("cannot read the plant's report {}", path.display()))?;
    let v: serde_json::Value = serde_json::from_str(&text)
        .with_context(|| format!("the plant's report {} is no JSON", path.display()))?;
    serde_json::from_value(v["characteristics"].clone())
        .with_context(|| format!("no Table 1 in the plant's report {}", path.display()))
}

/// Table 1 of the paper's direct-on-line start over `duration_s`, offline (as `simulate`).
fn dol_characteristics(
    duration_s: f64,
    inverter: &super::inverter_arg::InverterArg,
) -> anyhow::Result<Characteristics> {
    let mut params = crane_plant::config::load(None)?;
    inverter.apply(&mut params)?;
    let opts = OfflineOptions {
        duration_s,
        trace: None,
        trace_every: 1,
    };
    let r = simulate(&params, &opts, |_| {}).context("the direct-on-line reference run")?;
    Ok(r.report.characteristics)
}

fn wait_for(c: &mut Reaped, timeout: Duration) -> anyhow::Result<std::process::ExitStatus> {
    let start = Instant::now();
    loop {
        if let Some(s) = c.0.try_wait()? {
            return Ok(s);
        }
        anyhow::ensure!(
            start.elapsed() < timeout,
            "{} did not end within {timeout:?}",
            c.1
        );
        std::thread::sleep(Duration::from_millis(20));
    }
}
