//! Harness of the multi-process tests: real plant and controller processes, each test on its
//! own iceoryx2 instance (prefix + root path), children reaped and shared memory removed.

use crane_controller_sdk::fault_injection::PlantControl;
pub mod netns;
pub mod other_user;

use crane_controller_sdk::prelude::*;
mod os;

use std::path::{Path, PathBuf};
use std::process::{Child, Command, Output, Stdio};
use std::time::{Duration, Instant};

/// Directory of the workspace's release (or debug) binaries, next to the test executable.
pub fn bin_dir() -> PathBuf {
    let exe = std::env::current_exe().expect("test executable path");
    // target/<profile>/deps/<test> → target/<profile>
    exe.parent()
        .and_then(|d| d.parent())
        .expect("target dir")
        .to_path_buf()
}

/// Path of a workspace binary; panics with the build command if it is missing.
pub fn bin(name: &str) -> PathBuf {
    let p = bin_dir().join(name);
    assert!(
        p.exists(),
        "{} is missing: build the workspace first (cargo build --release --workspace)",
        p.display()
    );
    p
}

/// One test's iceoryx2 instance and the processes it started. Dropping it kills and reaps the
/// children and removes the instance's shared memory and files.
pub struct Instance {
    /// Instance name.
    pub name: String,
    // Multi-process tests run one at a time: plant and controller each busy-wait on a core,
    // and this machine has two.
    _serial: std::sync::MutexGuard<'static, ()>,
    children: Vec<(String, Child, PathBuf)>,
    /// Scratch directory for traces and reports.
    pub dir: PathBuf,
}

impl Instance {
    /// A fresh instance named after the test.
    pub fn new(test: &str) -> Self {
        static SERIAL: std::sync::Mutex<()> = std::sync::Mutex::new(());
        let serial = SERIAL
            .lock()
            .unwrap_or_else(|poisoned| poisoned.into_inner());
        // Short: iceoryx2's socket paths hold the name twice (root path and prefix) and must
        // fit in the 107 bytes of a unix socket path (20 characters at most here). A hash of the whole test name keeps truncated names apart.
        let hash = test.bytes().fold(0xcbf2_9ce4_8422_2325u64, |h, b| {
            (h ^ u64::from(b)).wrapping_mul(0x100_0000_01b3)
        });
        let mut short = test.replace('_', "-");
        short.truncate(8);
        let name = format!(
            "t{}-{short}-{:04x}",
            std::process::id() % 100_000,
            hash & 0xffff
        );
        let _ = crane_controller_sdk::wire::remove_instance_files(&name);
        let dir = std::env::temp_dir().join(format!("crane-hil-test-{name}"));
        let _ = std::fs::remove_dir_all(&dir);
        std::fs::create_dir_all(&dir).expect("scratch dir");
        Self {
            name,
            _serial: serial,
            children: Vec::new(),
            dir,
        }
    }

    /// A path in the scratch directory.
    pub fn path(&self, file: &str) -> PathBuf {
        self.dir.join(file)
    }

    /// Start `crane-plant serve --instance NAME ARGS...`.
    pub fn spawn_plant(&mut self, args: &[&str]) -> usize {
        let mut cmd = Command::new(bin("crane-plant"));
        cmd.arg("serve")
            .arg("--instance")
            .arg(&self.name)
            .args(args);
        self.spawn("plant", cmd)
    }

    /// Start a plant that traces every plant step (`--trace-rate 20000`, the default 50 µs
    /// step) into `hil.csv` and writes its report to `hil.json` of the instance's folder, for
    /// `duration_s` \[s\], with `extra` arguments: (the plant, the trace, the report), to compare
    /// with [`simulate_reference`].
    pub fn spawn_traced_plant(
        &mut self,
        duration_s: &str,
        extra: &[&str],
    ) -> (usize, PathBuf, PathBuf) {
        let (trace, report) = (self.path("hil.csv"), self.path("hil.json"));
        let mut args = vec![
            "--duration",
            duration_s,
            "--trace-rate",
            "20000",
            "--trace",
            trace.to_str().expect("UTF-8 path"),
            "--report-json",
            report.to_str().expect("UTF-8 path"),
        ];
        args.extend_from_slice(extra);
        let plant = self.spawn_plant(&args);
        (plant, trace, report)
    }

    /// Start `crane-plant bridge --instance NAME --listen ENDPOINT ARGS...` (a crane-plant
    /// built with the `zenoh` feature).
    pub fn spawn_bridge(&mut self, listen: &str, args: &[&str]) -> usize {
        // A bridge built without Zenoh exits at once, and a test would then wait for states
        // the bridge never forwards until its long timeout: say what to do instead.
        static WITH_ZENOH: std::sync::OnceLock<bool> = std::sync::OnceLock::new();
        let with_zenoh = *WITH_ZENOH.get_or_init(|| {
            let out = Command::new(bin("crane-plant"))
                .arg("--version")
                .output()
                .expect("crane-plant --version");
            String::from_utf8_lossy(&out.stdout).contains("zenoh")
        });
        assert!(
            with_zenoh,
            "{} was built without the zenoh feature: run `cargo build --release -p crane-plant \
             -p crane-examples --features crane-plant/zenoh,crane-examples/zenoh` first",
            bin("crane-plant").display()
        );
        let mut cmd = Command::new(bin("crane-plant"));
        cmd.arg("bridge")
            .arg("--instance")
            .arg(&self.name)
            .arg("--listen")
            .arg(listen)
            .args(args);
        self.spawn("bridge", cmd)
    }

    /// Start an example controller binary with `--instance NAME ARGS...`.
    pub fn spawn_controller(&mut self, binary: &str, args: &[&str]) -> usize {
        let mut cmd = Command::new(bin(binary));
        cmd.arg("--instance").arg(&self.name).args(args);
        self.spawn(binary, cmd)
    }

    /// Start any command as a child of this instance.
    /// Output goes to files in the scratch directory (a pipe nobody reads could block it).
    pub fn spawn(&mut self, label: &str, mut cmd: Command) -> usize {
        let k = self.children.len();
        let base = self.dir.join(format!("{k}-{label}"));
        let file = |ext: &str| std::fs::File::create(base.with_extension(ext)).expect("log file");
        cmd.stdout(Stdio::from(file("out")))
            .stderr(Stdio::from(file("err")))
            .stdin(Stdio::null());
        let child = cmd
            .spawn()
            .unwrap_or_else(|e| panic!("cannot start {label}: {e}"));
        self.children.push((label.to_string(), child, base));
        k
    }

    /// Process id of a child.
    pub fn pid(&self, k: usize) -> u32 {
        self.children[k].1.id()
    }

    /// SIGKILL a child and reap it.
    pub fn kill(&mut self, k: usize) {
        let child = &mut self.children[k].1;
        let _ = child.kill();
        let _ = child.wait();
    }

    /// Send SIGTERM to a child (it should stop cleanly).
    pub fn terminate(&mut self, k: usize) {
        self.signal(k, libc::SIGTERM);
    }

    /// Send any signal to a child (SIGSTOP, SIGCONT, ...).
    pub fn signal(&self, k: usize, sig: libc::c_int) {
        let pid = self.children[k].1.id();
        os::kill(pid, sig).unwrap_or_else(|e| panic!("kill({pid}, {sig}): {e}"));
    }

    /// Wait for a child that must succeed within `timeout`; panics with its output otherwise.
    pub fn wait_success(&mut self, k: usize, timeout: Duration, what: &str) -> Output {
        let out = self.wait(k, timeout);
        assert!(
            out.status.success(),
            "{what} failed:\nstdout:\n{}\nstderr:\n{}",
            stdout(&out),
            stderr(&out)
        );
        out
    }

    /// Wait for a child to end within `timeout` and take its output; kills it on timeout.
    pub fn wait(&mut self, k: usize, timeout: Duration) -> Output {
        let start = Instant::now();
        loop {
            let (label, child, base) = &mut self.children[k];
            match child.try_wait().expect("try_wait") {
                Some(_) => break,
                None if start.elapsed() > timeout => {
                    let _ = child.kill();
                    let out = take_output(child, base);
                    panic!(
                        "{label} did not end within {timeout:?}\nstdout:\n{}\nstderr:\n{}",
                        String::from_utf8_lossy(&out.stdout),
                        String::from_utf8_lossy(&out.stderr)
                    );
                }
                None => std::thread::sleep(Duration::from_millis(5)),
            }
        }
        let (_, child, base) = &mut self.children[k];
        take_output(child, base)
    }

    /// Wait until a child's stdout so far contains `text` (at most `timeout`); false when it
    /// does not, or the child ended first.
    pub fn wait_for_stdout(&mut self, k: usize, text: &str, timeout: Duration) -> bool {
        self.wait_for_output(k, "out", text, timeout)
    }

    /// As [`Instance::wait_for_stdout`], for the child's stderr.
    pub fn wait_for_stderr(&mut self, k: usize, text: &str, timeout: Duration) -> bool {
        self.wait_for_output(k, "err", text, timeout)
    }

    fn wait_for_output(&mut self, k: usize, ext: &str, text: &str, timeout: Duration) -> bool {
        let start = Instant::now();
        while start.elapsed() < timeout {
            let out =
                std::fs::read_to_string(self.children[k].2.with_extension(ext)).unwrap_or_default();
            if out.contains(text) {
                return true;
            }
            if !self.running(k) {
                return false;
            }
            std::thread::sleep(Duration::from_millis(10));
        }
        false
    }

    /// Whether a child is still running.
    pub fn running(&mut self, k: usize) -> bool {
        self.children[k].1.try_wait().expect("try_wait").is_none()
    }

    /// Panic with its output if the plant this instance started last has ended (waiting to
    /// connect to it would be waiting for nothing).
    pub fn assert_plant_alive(&mut self) {
        let last = self
            .children
            .iter_mut()
            .rev()
            .find(|(label, ..)| label == "plant");
        if let Some((_, child, base)) = last {
            if child.try_wait().expect("try_wait").is_some() {
                let out = take_output(child, base);
                panic!(
                    "the plant ended before the test could connect ({})\nstderr:\n{}",
                    out.status,
                    String::from_utf8_lossy(&out.stderr)
                );
            }
        }
    }

    /// A control-service client of this instance, retrying until the plant is up (at most
    /// `timeout`).
    pub fn control(&mut self, timeout: Duration) -> PlantControl {
        let start = Instant::now();
        loop {
            self.assert_plant_alive();
            match PlantControl::connect(&self.name) {
                Ok(c) => return c,
                Err(e) if start.elapsed() > timeout => {
                    panic!("cannot connect the control client: {e}")
                }
                Err(_) => std::thread::sleep(Duration::from_millis(20)),
            }
        }
    }

    /// Connect as an observer, retrying until the plant is up (at most `timeout`).
    pub fn observer(&mut self, timeout: Duration) -> PlantConnection {
        self.connect(Role::Observer, timeout)
    }

    /// Connect from the test process, retrying until the plant is up.
    pub fn connect(&mut self, role: Role, timeout: Duration) -> PlantConnection {
        let start = Instant::now();
        loop {
            let opts = ConnectOptions {
                role,
                connect_timeout: Duration::from_millis(500),
                root_path: None,
            };
            self.assert_plant_alive();
            match PlantConnection::connect(&self.name, &opts) {
                Ok(c) => return c,
                Err(e) if start.elapsed() > timeout => panic!("cannot connect: {e}"),
                Err(_) => std::thread::sleep(Duration::from_millis(20)),
            }
        }
    }
}

fn take_output(child: &mut Child, base: &std::path::Path) -> Output {
    let status = child.wait().expect("wait");
    let read = |ext: &str| std::fs::read(base.with_extension(ext)).unwrap_or_default();
    Output {
        status,
        stdout: read("out"),
        stderr: read("err"),
    }
}

impl Drop for Instance {
    fn drop(&mut self) {
        for (_, child, _) in &mut self.children {
            let _ = child.kill();
            let _ = child.wait();
        }
        let _ = crane_controller_sdk::wire::remove_instance_files(&self.name);
        // A killed plant's lock file too, unless a plant (of this process) still holds it:
        // taken and dropped, it is unlinked.
        let lock = crane_controller_sdk::isolation::lock_path(
            &crane_controller_sdk::wire::root_dir(None),
            &self.name,
        );
        drop(crane_controller_sdk::isolation::InstanceLock::try_take(
            &lock,
        ));
        let _ = std::fs::remove_dir_all(&self.dir);
    }
}

/// Receive states until `pred` holds or `timeout` passes; returns the matching state.
pub fn wait_for_state(
    conn: &PlantConnection,
    timeout: Duration,
    mut pred: impl FnMut(&PlantState) -> bool,
) -> Option<PlantState> {
    let start = Instant::now();
    while start.elapsed() < timeout {
        if let Ok(Some(s)) = conn.try_receive() {
            if pred(&s) {
                return Some(s);
            }
        }
        std::thread::sleep(Duration::from_micros(200));
    }
    None
}

/// A Zenoh TCP endpoint on loopback with a port that was free a moment ago.
pub fn loopback_endpoint() -> String {
    let port = std::net::TcpListener::bind("127.0.0.1:0")
        .and_then(|l| l.local_addr())
        .expect("a free loopback port")
        .port();
    format!("tcp/127.0.0.1:{port}")
}

/// The counters a bridge printed at exit (`{"bridge_counters": {...}}` on stdout).
pub fn bridge_counters(o: &Output) -> serde_json::Value {
    let out = stdout(o);
    let line = out
        .lines()
        .rev()
        .find(|l| l.starts_with("{\"bridge_counters\""))
        .unwrap_or_else(|| panic!("no counters in the bridge's output:\n{out}\n{}", stderr(o)));
    serde_json::from_str::<serde_json::Value>(line).expect("counters are JSON")["bridge_counters"]
        .clone()
}

/// stdout of an output as text.
pub fn stdout(o: &Output) -> String {
    String::from_utf8_lossy(&o.stdout).into_owned()
}

/// stderr of an output as text.
pub fn stderr(o: &Output) -> String {
    String::from_utf8_lossy(&o.stderr).into_owned()
}

/// A JSON file (a run's report) parsed.
pub fn read_json(path: &Path) -> serde_json::Value {
    let text = std::fs::read_to_string(path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
    serde_json::from_str(&text).unwrap_or_else(|e| panic!("{}: {e}", path.display()))
}

/// Run `crane-plant replay RECORD` tracing every plant step into `trace` and reporting into
/// `report`; returns its stdout.
pub fn replay(record: &Path, trace: &Path, report: &Path) -> String {
    let out = Command::new(bin("crane-plant"))
        .arg("replay")
        .arg(record)
        .args(["--trace-rate", "20000", "--trace"])
        .arg(trace)
        .arg("--report-json")
        .arg(report)
        .output()
        .expect("crane-plant replay runs");
    assert!(
        out.status.success(),
        "replay: {}",
        String::from_utf8_lossy(&out.stderr)
    );
    String::from_utf8_lossy(&out.stdout).into_owned()
}

/// Two CSV traces are identical byte for byte; on failure, the first differing line is named.
/// Returns the text of the first.
pub fn assert_identical_traces(a: &Path, b: &Path) -> String {
    let ta = std::fs::read_to_string(a).unwrap_or_else(|e| panic!("{}: {e}", a.display()));
    let tb = std::fs::read_to_string(b).unwrap_or_else(|e| panic!("{}: {e}", b.display()));
    if ta != tb {
        let first = ta.lines().zip(tb.lines()).position(|(x, y)| x != y);
        panic!(
            "{} and {} differ, first at line {first:?} ({} vs {} lines)",
            a.display(),
            b.display(),
            ta.lines().count(),
            tb.lines().count()
        );
    }
    ta
}

/// The instance's shared-memory files and the entries below its root path.
pub fn instance_files(name: &str) -> (Vec<String>, Vec<String>) {
    let prefix = crane_controller_sdk::wire::instance_prefix(name);
    let shm = std::fs::read_dir("/dev/shm")
        .map(|d| {
            d.flatten()
                .map(|e| e.file_name().to_string_lossy().into_owned())
                .filter(|n| n.starts_with(&prefix))
                .collect()
        })
        .unwrap_or_default();
    fn walk(dir: &std::path::Path, out: &mut Vec<String>) {
        if let Ok(d) = std::fs::read_dir(dir) {
            for e in d.flatten() {
                let p = e.path();
                out.push(p.display().to_string());
                if p.is_dir() {
                    walk(&p, out);
                }
            }
        }
    }
    let mut root = Vec::new();
    walk(
        std::path::Path::new(&crane_controller_sdk::wire::instance_root(name)),
        &mut root,
    );
    (shm, root)
}

/// Busy-looping processes that load every core while they live (killed and reaped on drop):
/// a CI runner under load, for tests of what must not depend on timing.
pub struct BusyLoad(Vec<Child>);

impl BusyLoad {
    /// Start `n` busy loops.
    pub fn start(n: usize) -> Self {
        let spawn = |_| {
            Command::new("sh")
                .args(["-c", "while :; do :; done"])
                .stdin(Stdio::null())
                .stdout(Stdio::null())
                .stderr(Stdio::null())
                .spawn()
                .expect("sh starts a busy loop")
        };
        Self((0..n).map(spawn).collect())
    }
}

impl Drop for BusyLoad {
    fn drop(&mut self) {
        for c in &mut self.0 {
            let _ = c.kill();
            let _ = c.wait();
        }
    }
}

/// The reference run: `crane-plant simulate` (the paper's direct-on-line start) for
/// `duration_s`, traced at every plant step, into the instance's scratch directory. Returns
/// the trace and the report files.
pub fn simulate_reference(inst: &Instance, duration_s: f64) -> (PathBuf, PathBuf) {
    let (trace, report) = (inst.path("sim.csv"), inst.path("sim.json"));
    let out = Command::new(bin("crane-plant"))
        .args([
            "simulate",
            "--duration",
            &duration_s.to_string(),
            "--trace-rate",
            "20000",
        ])
        .arg("--trace")
        .arg(&trace)
        .arg("--report-json")
        .arg(&report)
        .output()
        .expect("simulate runs");
    assert!(out.status.success(), "simulate: {}", stderr(&out));
    (trace, report)
}
