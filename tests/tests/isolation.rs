//! Isolation: one plant and one controller per instance whoever created the services first,
//! no hang on corrupt shared memory, a private root path per user, and other users can neither
//! get in nor block an instance. Every wait on a child is bounded (the harness kills it and
//! fails on a timeout). The tests with a second unix user need root and print SKIP otherwise.

use crane_controller_sdk::prelude::*;
use crane_hil_tests::other_user::OtherUser;
use crane_hil_tests::{bin, stderr, stdout, Instance};
use std::os::unix::fs::PermissionsExt;
use std::path::{Path, PathBuf};
use std::process::Command;
use std::time::Duration;

const BOUND: Duration = Duration::from_secs(30);

/// A directory under `/tmp` removed on drop, pass or fail (short: the event socket lives below
/// a root path, and unix socket paths are short).
struct TmpDir(PathBuf);

impl TmpDir {
    fn new(tag: &str) -> Self {
        let p = PathBuf::from(format!("/tmp/crane-{tag}{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&p);
        Self(p)
    }

    fn arg(&self) -> String {
        self.0.to_str().expect("UTF-8 path").to_string()
    }
}

impl Drop for TmpDir {
    fn drop(&mut self) {
        let _ = std::fs::remove_dir_all(&self.0);
    }
}

/// Wait for a child that must fail; its stderr must contain every one of `expect`.
fn expect_refused(inst: &mut Instance, k: usize, what: &str, expect: &[&str]) -> String {
    let out = inst.wait(k, BOUND);
    let err = stderr(&out);
    assert!(!out.status.success(), "{what} was not refused:\n{err}");
    assert!(!err.contains("panicked"), "{what} panicked:\n{err}");
    for e in expect {
        assert!(err.contains(e), "{what}: message lacks {e:?}:\n{err}");
    }
    err
}

/// Wait for a child that must succeed.
fn expect_success(inst: &mut Instance, k: usize, what: &str) -> std::process::Output {
    inst.wait_success(k, BOUND, what)
}

/// A lockstep plant of 0.3 s and a direct-on-line controller both run to their end.
fn plant_and_controller_run(inst: &mut Instance, what: &str) {
    let plant = inst.spawn_plant(&["--duration", "0.3"]);
    let ctrl = inst.spawn_controller("dol-controller", &["--connect-timeout-ms", "10000"]);
    expect_success(inst, ctrl, &format!("{what}: controller"));
    let out = expect_success(inst, plant, &format!("{what}: plant"));
    assert!(stdout(&out).contains("served"), "{what}: {}", stdout(&out));
}

fn shm_files(name: &str, suffix: &str) -> Vec<PathBuf> {
    crane_controller_sdk::wire::instance_shm_files(name)
        .into_iter()
        .filter(|f| f.ends_with(suffix))
        .map(|f| Path::new("/dev/shm").join(f))
        .collect()
}

/// The instance's node counter (`*global_mgmt`) and directories as a client that created a
/// bare node leaves them (a clean run of plant and SDK clients removes both): a node created
/// and dropped in this process.
fn node_counter(name: &str) -> PathBuf {
    let config = crane_controller_sdk::wire::instance_config(name).expect("instance config");
    drop(crane_controller_sdk::isolation::create_node(name, &config).expect("a node"));
    let global = shm_files(name, ".global_mgmt");
    assert_eq!(global.len(), 1, "one node-counter segment");
    global[0].clone()
}

fn garble(path: &Path) {
    let len = std::fs::metadata(path).map(|m| m.len()).unwrap_or(16) as usize;
    // Deterministic garbage with no valid iceoryx2 version number in it.
    let junk: Vec<u8> = (0..len)
        .map(|i| (i as u8).wrapping_mul(37) ^ 0xa5)
        .collect();
    std::fs::write(path, junk).expect("garble a segment");
}

fn fault(inst: &mut Instance, extra: &[&str]) -> usize {
    let mut cmd = Command::new(bin("crane-plant"));
    cmd.args(["fault", "--instance", &inst.name])
        .args(extra)
        .arg("pause");
    inst.spawn("fault", cmd)
}

fn squatter(inst: &mut Instance, publishers: &str) -> usize {
    let mut cmd = Command::new(bin("crane-squatter"));
    cmd.args(["--instance", &inst.name, "--publishers", publishers]);
    let k = inst.spawn("squatter", cmd);
    assert!(
        inst.wait_for_stdout(k, "ready", BOUND),
        "the squatter did not start"
    );
    k
}

#[test]
fn a_squatter_with_loose_qos_gets_no_plant_and_no_second_controller() {
    let mut inst = Instance::new("iso-squatter");
    let name = inst.name.clone();
    // A same-user client that creates the services itself, with four command publishers.
    let sq = squatter(&mut inst, "4");
    let plant = inst.spawn_plant(&["--duration", "0.3"]);
    expect_refused(
        &mut inst,
        plant,
        "plant on squatted services",
        &[&name, "max_publishers = 4", "requires 1", "crane-squatter"],
    );
    let ctrl = inst.spawn_controller("dol-controller", &["--connect-timeout-ms", "1000"]);
    expect_refused(
        &mut inst,
        ctrl,
        "controller on squatted services",
        &[&name, "max_publishers = 4"],
    );
    // The squatter gone, the plant starts cleanly and still takes one controller only.
    inst.kill(sq);
    let plant = inst.spawn_plant(&["--clock", "realtime"]);
    let first = inst.connect(Role::Controller, BOUND);
    let second = inst.spawn_controller("dol-controller", &["--connect-timeout-ms", "2000"]);
    expect_refused(
        &mut inst,
        second,
        "second controller",
        &[&name, "already controlled"],
    );
    drop(first);
    inst.terminate(plant);
    inst.wait(plant, BOUND);
}

#[test]
fn empty_and_garbled_segments_never_hang() {
    let mut inst = Instance::new("iso-segments");
    plant_and_controller_run(&mut inst, "first run");
    let global = &node_counter(&inst.name);

    // An empty node-counter segment (a crash while creating it, or another user truncating
    // it: it is world-writable) made every node creation wait forever.
    let empty = || std::fs::File::create(global).map(drop).expect("truncate");
    empty();
    let k = fault(&mut inst, &[]);
    expect_refused(&mut inst, k, "fault", &["no plant is running"]);
    empty();
    let k = inst.spawn_controller("dol-controller", &["--connect-timeout-ms", "500"]);
    expect_refused(&mut inst, k, "controller", &["no plant is running"]);
    empty();
    plant_and_controller_run(&mut inst, "empty node counter");

    // A garbled node-counter segment.
    garble(&node_counter(&inst.name));
    plant_and_controller_run(&mut inst, "garbled node counter");

    // Empty, then garbled, service segments left by a killed plant.
    for (what, spoil) in [
        (
            "empty service segments",
            (|p: &Path| std::fs::write(p, b"").unwrap()) as fn(&Path),
        ),
        ("garbled service segments", garble),
    ] {
        let plant = inst.spawn_plant(&[]);
        drop(inst.observer(BOUND));
        inst.kill(plant);
        let dynamic = shm_files(&inst.name, ".dynamic");
        assert!(
            !dynamic.is_empty(),
            "{what}: the plant left service segments"
        );
        dynamic.iter().for_each(|p| spoil(p));
        plant_and_controller_run(&mut inst, what);
    }
}

#[test]
fn a_corrupt_instance_held_by_a_live_process_is_reported_not_hung() {
    let mut inst = Instance::new("iso-corrupt-held");
    let name = inst.name.clone();
    // Services with the contract's QoS, held by a live process, then garbled.
    let _sq = squatter(&mut inst, "1");
    for p in shm_files(&name, ".dynamic") {
        garble(&p);
    }
    let plant = inst.spawn_plant(&["--duration", "0.3"]);
    expect_refused(
        &mut inst,
        plant,
        "plant on corrupt held services",
        &[&name, "corrupt", "crane-squatter"],
    );
}

#[test]
fn the_root_path_follows_flag_and_environment_and_must_be_private() {
    let mut inst = Instance::new("iso-root-path");
    let root_dir = TmpDir::new("rp");
    let root = root_dir.0.clone();
    let mut cmd = Command::new(bin("crane-plant"));
    cmd.args(["serve", "--instance", &inst.name, "--duration", "0.3"])
        .env(crane_controller_sdk::wire::ROOT_ENV, &root);
    let plant = inst.spawn("plant", cmd);
    // Under the default root there is no plant.
    let k = inst.spawn_controller("dol-controller", &["--connect-timeout-ms", "500"]);
    expect_refused(
        &mut inst,
        k,
        "controller elsewhere",
        &["no plant is running"],
    );
    let root_arg = root_dir.arg();
    let k = inst.spawn_controller(
        "dol-controller",
        &["--connect-timeout-ms", "10000", "--root-path", &root_arg],
    );
    expect_success(&mut inst, k, "controller with --root-path");
    expect_success(&mut inst, plant, "plant with CRANE_HIL_ROOT");
    let mode = std::fs::metadata(&root).unwrap().permissions().mode() & 0o777;
    assert_eq!(mode, 0o700, "the plant creates its root private");

    let open_dir = TmpDir::new("o");
    let open = open_dir.0.clone();
    std::fs::create_dir(&open).unwrap();
    std::fs::set_permissions(&open, std::fs::Permissions::from_mode(0o777)).unwrap();
    let open_arg = open_dir.arg();
    let k = inst.spawn_plant(&["--root-path", &open_arg, "--duration", "0.3"]);
    expect_refused(
        &mut inst,
        k,
        "plant",
        &[&open_arg, "writable by group or others"],
    );
    let k = inst.spawn_plant(&["--root-path", "relative/root", "--duration", "0.3"]);
    expect_refused(&mut inst, k, "plant", &["relative/root", "absolute"]);
    let long = inst.path(&"long".repeat(10));
    let long_arg = long.to_str().unwrap().to_string();
    let k = inst.spawn_plant(&["--root-path", &long_arg, "--duration", "0.3"]);
    expect_refused(&mut inst, k, "plant", &["too long", "shorter --root-path"]);
}

#[test]
fn a_controller_stopped_past_its_state_timeout_carries_on() {
    let mut inst = Instance::new("iso-sigstop");
    let plant = inst.spawn_plant(&["--clock", "realtime", "--duration", "6"]);
    let ctrl = inst.spawn_controller(
        "dol-controller",
        &["--connect-timeout-ms", "10000", "--state-timeout-ms", "200"],
    );
    let obs = inst.observer(BOUND);
    assert!(
        crane_hil_tests::wait_for_state(&obs, BOUND, |s| s.sim_time_s > 0.5).is_some(),
        "the plant runs"
    );
    for round in 0..8 {
        inst.signal(ctrl, libc::SIGSTOP);
        std::thread::sleep(Duration::from_millis(400));
        inst.signal(ctrl, libc::SIGCONT);
        std::thread::sleep(Duration::from_millis(100));
        assert!(
            inst.running(ctrl),
            "round {round}: the controller gave up: {}",
            stderr(&inst.wait(ctrl, BOUND))
        );
    }
    drop(obs);
    expect_success(&mut inst, ctrl, "stopped and continued controller");
    inst.wait(plant, BOUND);
}

#[test]
fn another_users_root_path_and_shared_memory_are_refused() {
    let Some(user) = OtherUser::create("another_users_root_path_and_shared_memory_are_refused")
    else {
        return;
    };
    let mut inst = Instance::new("iso-foreign-root");
    let name = inst.name.clone();
    // The other user prepares a root path (as if it had squatted our default one).
    let foreign_dir = TmpDir::new("f");
    let foreign = foreign_dir.0.clone();
    let mut mkdir = user.program("mkdir");
    mkdir.arg("-m").arg("0755").arg(&foreign);
    let k = inst.spawn("mkdir", mkdir);
    expect_success(&mut inst, k, "mkdir as the other user");
    let foreign_arg = foreign_dir.arg();
    let uid = format!("uid {}", user.uid);
    let mut cmd = Command::new(bin("crane-plant"));
    cmd.args(["serve", "--instance", &name, "--duration", "0.3"])
        .env(crane_controller_sdk::wire::ROOT_ENV, &foreign);
    let k = inst.spawn("plant", cmd);
    expect_refused(
        &mut inst,
        k,
        "plant in a foreign root",
        &[&foreign_arg, &uid],
    );
    let k = inst.spawn_controller(
        "dol-controller",
        &["--connect-timeout-ms", "500", "--root-path", &foreign_arg],
    );
    expect_refused(
        &mut inst,
        k,
        "controller in a foreign root",
        &[&foreign_arg, &uid],
    );
    drop(foreign_dir);

    // The other user truncates our world-writable node counter: we still start.
    plant_and_controller_run(&mut inst, "first run");
    let global = node_counter(&name);
    let mut truncate = user.program("truncate");
    truncate.args(["-s", "0"]).arg(&global);
    let k = inst.spawn("truncate", truncate);
    expect_success(&mut inst, k, "truncate as the other user");
    plant_and_controller_run(&mut inst, "node counter truncated by another user");

    // A segment of another user under our prefix is refused, with its name and owner.
    let planted = format!(
        "/dev/shm/{}planted.dynamic",
        crane_controller_sdk::wire::instance_prefix(&name)
    );
    let mut touch = user.program("touch");
    touch.arg(&planted);
    let k = inst.spawn("touch", touch);
    expect_success(&mut inst, k, "touch as the other user");
    let k = inst.spawn_plant(&["--duration", "0.3"]);
    expect_refused(
        &mut inst,
        k,
        "plant with a planted segment",
        &[&planted, &uid],
    );
    let _ = std::fs::remove_file(&planted);
}

#[test]
fn another_user_is_blocked_neither_by_the_old_shared_root_nor_by_us() {
    let Some(user) =
        OtherUser::create("another_user_is_blocked_neither_by_the_old_shared_root_nor_by_us")
    else {
        return;
    };
    let mut inst = Instance::new("iso-other-user");
    let name = inst.name.clone();
    // The old shared root, created by someone else (root) 0755, blocked every other user.
    let old = Path::new("/tmp/crane-hil");
    let created_old = std::fs::create_dir(old).is_ok();
    let run_as_user = |inst: &mut Instance, what: &str| {
        let mut plant = user.command("crane-plant");
        plant.args(["serve", "--instance", &name, "--duration", "0.3"]);
        let p = inst.spawn("user-plant", plant);
        let mut ctrl = user.command("dol-controller");
        ctrl.args(["--instance", &name, "--connect-timeout-ms", "10000"]);
        let c = inst.spawn("user-controller", ctrl);
        (p, c, what.to_string())
    };
    let (p, c, what) = run_as_user(&mut inst, "other user with /tmp/crane-hil taken");
    expect_success(&mut inst, c, &format!("{what}: controller"));
    expect_success(&mut inst, p, &format!("{what}: plant"));
    if created_old {
        let _ = std::fs::remove_dir(old);
    }
    // Its per-user default squatted by us (root): refused, not used.
    user.remove_files();
    std::fs::create_dir(user.default_root()).unwrap();
    let mut plant = user.command("crane-plant");
    plant.args(["serve", "--instance", &name, "--duration", "0.3"]);
    let k = inst.spawn("user-plant", plant);
    let squatted = user.default_root().to_str().unwrap().to_string();
    expect_refused(&mut inst, k, "other user's plant", &[&squatted, "uid 0"]);
    user.remove_files();
}

#[test]
fn two_users_run_instance_default_at_once() {
    let Some(user) = OtherUser::create("two_users_run_instance_default_at_once") else {
        return;
    };
    let mut inst = Instance::new("iso-two-users");
    let _ = crane_controller_sdk::wire::remove_instance_files("default");
    let spawn_pair = |inst: &mut Instance, as_user: bool| {
        let mut plant = if as_user {
            user.command("crane-plant")
        } else {
            Command::new(bin("crane-plant"))
        };
        // Event wait (the controller follows the plant's mode): two busy-polling pairs, four
        // spinning processes, beside the other tests on a 2-core runner starve each other's
        // hand-offs for seconds (seen in CI: a controller not done within 30 s); this test is
        // about the two users' isolation, not about polling.
        plant.args([
            "serve",
            "--instance",
            "default",
            "--wait",
            "event",
            "--duration",
            "1",
        ]);
        let mut ctrl = if as_user {
            user.command("dol-controller")
        } else {
            Command::new(bin("dol-controller"))
        };
        ctrl.args(["--instance", "default", "--connect-timeout-ms", "10000"]);
        (inst.spawn("plant", plant), inst.spawn("controller", ctrl))
    };
    let ours = spawn_pair(&mut inst, false);
    let theirs = spawn_pair(&mut inst, true);
    for (who, (p, c)) in [("root", ours), ("other user", theirs)] {
        expect_success(&mut inst, c, &format!("{who}: controller"));
        let out = expect_success(&mut inst, p, &format!("{who}: plant"));
        assert!(
            stdout(&out).contains("served 1.000 s"),
            "{who}: {}",
            stdout(&out)
        );
    }
    let _ = crane_controller_sdk::wire::remove_instance_files("default");
    assert!(user.prefix("default") != crane_controller_sdk::wire::instance_prefix("default"));
}
