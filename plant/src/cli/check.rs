//! `crane-plant check`: run scenario files (see docs/scenarios.md) against real controller
//! processes, each on its own instance, several at a time; one line per expectation with the
//! measured value (and per `[bench]` figure), JUnit XML for CI, the files of failed runs kept
//! for replay.

use crane_plant::check::junit::junit_xml;
use crane_plant::check::{run_scenario, Clock, RunSetup, Scenario, ScenarioOutcome};
use std::path::{Path, PathBuf};
use std::sync::mpsc;
use std::sync::Mutex;

/// Exit status when a scenario failed (an expectation, a controller crash, a timeout).
pub const EXIT_FAILED: i32 = 1;

/// Arguments of `check`.
#[derive(Debug, clap::Args)]
#[command(
    after_help = "Exit status: 0 every scenario passed; 1 a scenario failed (an \
    expectation does not hold, the controller crashed, the plant failed, a timeout); 2 bad \
    input (a scenario file refused: the message names the file and the key)."
)]
pub struct Args {
    /// Scenario files, or directories whose *.toml files are scenarios (not recursive: keep
    /// parameter overlays in a subdirectory).
    #[arg(required = true, value_name = "FILE_OR_DIR")]
    paths: Vec<PathBuf>,
    /// Scenarios run at a time (default: one per core for lockstep; realtime scenarios never
    /// share a core with each other: at most max(1, cores / 2) at a time, after the lockstep
    /// ones). `[bench]` tables run one at a time, but next to other scenarios when N > 1.
    #[arg(long, short = 'j')]
    jobs: Option<usize>,
    /// Write JUnit XML here (one test case per scenario).
    #[arg(long, value_name = "FILE")]
    junit: Option<PathBuf>,
    /// Keep the trace, record and report of each failed scenario in DIR/<file stem>/ (replay
    /// it with `crane-plant replay DIR/<stem>/run.rec`).
    #[arg(long, value_name = "DIR")]
    keep_failed: Option<PathBuf>,
    #[command(flatten)]
    root: super::root::RootArgs,
}

/// Scenario files named by `paths`, in order (a directory's *.toml sorted by name).
fn scenario_files(paths: &[PathBuf]) -> anyhow::Result<Vec<PathBuf>> {
    let mut out = Vec::new();
    for p in paths {
        if p.is_dir() {
            let mut files: Vec<PathBuf> = std::fs::read_dir(p)
                .map_err(|e| anyhow::anyhow!("cannot list {}: {e}", p.display()))?
                .flatten()
                .map(|e| e.path())
                .filter(|f| f.is_file() && f.extension().is_some_and(|x| x == "toml"))
                .collect();
            files.sort();
            anyhow::ensure!(
                !files.is_empty(),
                "{}: no *.toml scenario files",
                p.display()
            );
            out.extend(files);
        } else if p.is_file() {
            out.push(p.clone());
        } else {
            anyhow::bail!("{}: no such scenario file or directory", p.display());
        }
    }
    Ok(out)
}

fn cores() -> usize {
    std::thread::available_parallelism().map_or(1, |n| n.get())
}

/// Run the scenarios `idx` of `all` with `jobs` at a time; each outcome goes to `tx`.
fn run_batch(
    all: &[Scenario],
    idx: &[usize],
    jobs: usize,
    setup: &(dyn Fn(usize) -> RunSetup + Sync),
    tx: &mpsc::Sender<(usize, ScenarioOutcome)>,
) {
    let queue = Mutex::new(idx.iter().copied());
    std::thread::scope(|scope| {
        for _ in 0..jobs.min(idx.len()) {
            let tx = tx.clone();
            let queue = &queue;
            scope.spawn(move || loop {
                let next = queue.lock().unwrap_or_else(|p| p.into_inner()).next();
                let Some(k) = next else { break };
                let s = setup(k);
                let outcome = run_scenario(&all[k], &s);
                let _ = tx.send((k, outcome));
            });
        }
    });
}

pub fn run(a: Args) -> anyhow::Result<()> {
    let files = scenario_files(&a.paths)?;
    let scenarios = files
        .iter()
        .map(|f| {
            let s = Scenario::load(f)?;
            anyhow::ensure!(
                s.controller.is_some(),
                "scenario {}: `controller`: no [controller] table (command or python): \
                 `crane-plant check` runs the controller as a process",
                f.display()
            );
            Ok(s)
        })
        .collect::<anyhow::Result<Vec<_>>>()?;
    anyhow::ensure!(
        a.jobs != Some(0),
        "--jobs 0 is invalid: expected at least 1"
    );
    let plant_exe = std::env::current_exe()
        .map_err(|e| anyhow::anyhow!("cannot find the crane-plant executable: {e}"))?;
    let pid = std::process::id();
    let scratch = std::env::temp_dir().join(format!("crane-check-{pid}"));
    let root = a.root.root_path.clone();
    let setup = |k: usize| RunSetup {
        plant_exe: plant_exe.clone(),
        instance: format!("ck{pid}-{k}"),
        root: root.clone(),
        dir: scratch.join(k.to_string()),
    };
    let (lockstep, realtime): (Vec<usize>, Vec<usize>) =
        (0..scenarios.len()).partition(|&k| scenarios[k].clock == Clock::Lockstep);
    let lockstep_jobs = a.jobs.unwrap_or_else(cores);
    let realtime_jobs = lockstep_jobs.min((cores() / 2).max(1));
    println!(
        "check: {} scenarios ({} lockstep, {} at a time; {} realtime, {} at a time)",
        scenarios.len(),
        lockstep.len(),
        lockstep_jobs,
        realtime.len(),
        realtime_jobs
    );
    let (tx, rx) = mpsc::channel();
    let mut outcomes: Vec<Option<ScenarioOutcome>> = vec![None; scenarios.len()];
    let mut printed = 0;
    let mut failed = Vec::new();
    std::thread::scope(|scope| {
        let (all, setup) = (&scenarios, &setup);
        scope.spawn(move || {
            run_batch(all, &lockstep, lockstep_jobs, setup, &tx);
            run_batch(all, &realtime, realtime_jobs, setup, &tx);
        });
        for (k, o) in rx.iter() {
            outcomes[k] = Some(o);
            // Print in file order, each scenario as one block.
            while let Some(Some(o)) = outcomes.get(printed) {
                let s = &scenarios[printed];
                let kept = if o.passed() {
                    None
                } else {
                    failed.push(printed);
                    a.keep_failed
                        .as_deref()
                        .map(|dir| keep(dir, s, o, printed, &scenarios))
                };
                print_block(s, o, kept);
                let _ = std::fs::remove_dir_all(scratch.join(printed.to_string()));
                printed += 1;
            }
        }
    });
    let _ = std::fs::remove_dir_all(&scratch);
    let done: Vec<(&Scenario, &ScenarioOutcome)> = scenarios
        .iter()
        .zip(&outcomes)
        .filter_map(|(s, o)| o.as_ref().map(|o| (s, o)))
        .collect();
    if let Some(p) = &a.junit {
        let xml = junit_xml(&done)?;
        if let Some(dir) = p.parent().filter(|d| !d.as_os_str().is_empty()) {
            std::fs::create_dir_all(dir)
                .map_err(|e| anyhow::anyhow!("cannot create {}: {e}", dir.display()))?;
        }
        std::fs::write(p, xml).map_err(|e| anyhow::anyhow!("cannot write {}: {e}", p.display()))?;
        println!("junit: {}", p.display());
    }
    println!(
        "check: {} passed, {} failed of {} scenarios",
        done.len() - failed.len(),
        failed.len(),
        scenarios.len()
    );
    if !failed.is_empty() {
        for k in &failed {
            println!(
                "failed: {} ({})",
                scenarios[*k].name,
                scenarios[*k].path.display()
            );
        }
        std::process::exit(EXIT_FAILED);
    }
    Ok(())
}

fn print_block(s: &Scenario, o: &ScenarioOutcome, kept: Option<Result<PathBuf, String>>) {
    let clock = match s.clock {
        Clock::Lockstep => "lockstep",
        Clock::Realtime => "realtime",
    };
    println!(
        "== {} ({}; {clock}, {} s simulated)",
        s.name,
        s.path.display(),
        s.duration_s
    );
    for line in o.lines() {
        println!("   {line}");
    }
    for e in &o.errors {
        println!("   ERROR {e}");
    }
    for n in &o.notes {
        println!("   NOTE {n}");
    }
    let verdict = if o.passed() { "passed" } else { "FAILED" };
    println!("   -> {verdict} in {:.1} s wall", o.wall_s);
    match kept {
        Some(Ok(dir)) => {
            println!("   kept: {}", dir.display());
            if dir.join("run.rec").exists() {
                println!(
                    "   replay: crane-plant replay {} --trace-rate {} --trace replay.csv",
                    dir.join("run.rec").display(),
                    s.trace_rate_hz
                );
            }
        }
        Some(Err(e)) => println!("   keep-failed: {e}"),
        None => {}
    }
}

/// Copy a failed run's files into `dir/<file stem>/` (`-<k>` added when two scenarios share a
/// stem); returns that directory.
fn keep(
    dir: &Path,
    s: &Scenario,
    o: &ScenarioOutcome,
    k: usize,
    all: &[Scenario],
) -> Result<PathBuf, String> {
    let stem = |p: &Path| p.file_stem().map(|x| x.to_string_lossy().into_owned());
    let name = stem(&s.path).unwrap_or_else(|| format!("scenario-{k}"));
    let shared = all
        .iter()
        .filter(|x| stem(&x.path).as_deref() == Some(&name))
        .count()
        > 1;
    let target = dir.join(if shared { format!("{name}-{k}") } else { name });
    std::fs::create_dir_all(&target)
        .map_err(|e| format!("cannot create {}: {e}", target.display()))?;
    let Some(art) = &o.artifacts else {
        return Ok(target);
    };
    let files = [Some(&art.trace), art.record.as_ref(), Some(&art.report)];
    for f in files.into_iter().flatten().chain(&art.logs) {
        if let Some(name) = f.file_name().filter(|_| f.exists()) {
            std::fs::copy(f, target.join(name))
                .map_err(|e| format!("cannot copy {} to {}: {e}", f.display(), target.display()))?;
        }
    }
    Ok(target)
}
