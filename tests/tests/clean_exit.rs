//! A clean exit leaves nothing of an instance: no lock file, no shared memory (iceoryx2's
//! `global_mgmt` node counter included), no instance directory; whoever leaves last removes
//! them, and nothing is removed while another node still uses the instance. The instance lock,
//! unlinked by its holder, still has exactly one holder at any time.

use crane_controller_sdk::fault_injection::{ControlError, PlantControl};
use crane_controller_sdk::isolation::{self, lock_path, InstanceLock};
use crane_controller_sdk::prelude::*;
use crane_controller_sdk::wire;
use crane_hil_tests::{instance_files, Instance};
use std::path::Path;
use std::sync::atomic::{AtomicUsize, Ordering};
use std::time::Duration;

const BOUND: Duration = Duration::from_secs(30);

fn lock_file(name: &str) -> std::path::PathBuf {
    lock_path(&wire::root_dir(None), name)
}

/// Nothing of instance `name` is left: no shared memory, no instance directory, no lock file.
fn assert_nothing_left(name: &str, what: &str) {
    let (shm, root) = instance_files(name);
    assert!(shm.is_empty(), "{what}: shared memory left: {shm:?}");
    let dir = wire::instance_root(name);
    assert!(
        !Path::new(&dir).exists(),
        "{what}: {dir} left, holding {root:?}"
    );
    let lock = lock_file(name);
    assert!(!lock.exists(), "{what}: {} left", lock.display());
}

fn expect_success(inst: &mut Instance, k: usize, what: &str) {
    inst.wait_success(k, BOUND, what);
}

#[test]
fn a_clean_run_leaves_nothing_whoever_leaves_last() {
    let mut inst = Instance::new("clean_run_leaves_nothing");
    let name = inst.name.clone();

    // The plant ends its run first; the controller sees it gone and is the last one out.
    let plant = inst.spawn_plant(&["--duration", "0.3"]);
    let ctrl = inst.spawn_controller("dol-controller", &["--connect-timeout-ms", "10000"]);
    expect_success(&mut inst, ctrl, "controller (plant ends first)");
    expect_success(&mut inst, plant, "plant (plant ends first)");
    assert_nothing_left(&name, "plant ends first");

    // The controller ends first; the plant, stopped by SIGTERM, is the last one out.
    let plant = inst.spawn_plant(&[]);
    let ctrl = inst.spawn_controller(
        "echo-controller",
        &["--periods", "500", "--connect-timeout-ms", "10000"],
    );
    expect_success(&mut inst, ctrl, "controller (controller ends first)");
    assert!(inst.running(plant), "the plant serves until stopped");
    inst.terminate(plant);
    expect_success(&mut inst, plant, "plant on SIGTERM");
    assert_nothing_left(&name, "controller ends first, plant stopped by SIGTERM");

    // A SIGKILLed run leaves its files (lock file included); the next clean run removes them.
    let plant = inst.spawn_plant(&[]);
    let ctrl = inst.spawn_controller("echo-controller", &["--connect-timeout-ms", "10000"]);
    let obs = inst.observer(BOUND);
    crane_hil_tests::wait_for_state(&obs, BOUND, |s| s.timing.commands_on_time > 100)
        .expect("the controller runs");
    drop(obs);
    inst.kill(plant);
    inst.kill(ctrl);
    let (shm, _) = instance_files(&name);
    assert!(
        shm.len() > 1 && lock_file(&name).exists(),
        "a killed run leaves its files: {shm:?}"
    );
    let plant = inst.spawn_plant(&["--duration", "0.3"]);
    let ctrl = inst.spawn_controller("dol-controller", &["--connect-timeout-ms", "10000"]);
    expect_success(&mut inst, ctrl, "controller after a killed run");
    expect_success(&mut inst, plant, "plant after a killed run");
    assert_nothing_left(&name, "clean run after a killed one");
}

#[test]
fn a_plant_that_ends_under_an_observer_leaves_the_instance_to_it() {
    let mut inst = Instance::new("plant_ends_under_observer");
    let name = inst.name.clone();
    let plant = inst.spawn_plant(&["--duration", "0.5"]);
    let obs = inst.observer(BOUND);
    let ctrl = inst.spawn_controller("dol-controller", &["--connect-timeout-ms", "10000"]);
    expect_success(&mut inst, ctrl, "controller");
    expect_success(&mut inst, plant, "plant");

    // The observer still works and sees the plant gone.
    while obs
        .try_receive()
        .expect("the observer still receives")
        .is_some()
    {}
    assert!(!obs.plant_alive(), "the observer sees the plant gone");
    assert!(
        matches!(
            obs.receive(Duration::from_millis(100)),
            Err(ReceiveError::PlantGone { .. })
        ),
        "no state after the plant's end"
    );
    // The plant's lock is gone, what the observer's node may use stays.
    assert!(!lock_file(&name).exists(), "the plant unlinked its lock");
    let (shm, root) = instance_files(&name);
    assert!(
        shm.iter().any(|f| f.ends_with(".global_mgmt")),
        "the node counter stays while the observer lives: {shm:?}"
    );
    assert!(
        Path::new(&wire::instance_root(&name)).exists() && !root.is_empty(),
        "the instance directory stays while the observer lives"
    );

    // The observer is the last one out.
    drop(obs);
    assert_nothing_left(&name, "observer left last");
}

#[test]
fn an_observer_leaving_after_the_plant_was_killed_removes_what_the_plant_left() {
    let mut inst = Instance::new("observer_after_killed_plant");
    let name = inst.name.clone();
    let plant = inst.spawn_plant(&[]);
    let obs = inst.observer(BOUND);
    inst.kill(plant);
    let (shm, _) = instance_files(&name);
    assert!(
        shm.len() > 1,
        "the killed plant's services are still there: {shm:?}"
    );
    assert!(
        lock_file(&name).exists(),
        "the killed plant's lock file stays"
    );
    // The observer is the last one out: the dead plant's node must not keep the instance.
    drop(obs);
    assert_nothing_left(&name, "observer left last after the plant was SIGKILLed");
}

/// What a client that created a bare iceoryx2 node leaves: the node counter and the
/// directories (a node of this process, created and dropped).
fn leave_a_bare_node(name: &str) {
    isolation::check_root(None, name, true).expect("the instance's root");
    let config = wire::instance_config(name).expect("instance config");
    drop(isolation::create_node(name, &config).expect("a node"));
    let (shm, root) = instance_files(name);
    assert!(!shm.is_empty() && !root.is_empty(), "{shm:?} {root:?}");
}

#[test]
fn a_client_that_finds_no_plant_removes_an_instance_nobody_uses() {
    let inst = Instance::new("no_plant_leftovers");
    let name = inst.name.clone();
    leave_a_bare_node(&name);
    let opts = ConnectOptions {
        role: Role::Observer,
        connect_timeout: Duration::from_millis(300),
        root_path: None,
    };
    let r = PlantConnection::connect(&name, &opts);
    assert!(
        matches!(r, Err(ConnectError::PlantNotRunning { .. })),
        "no plant: {:?}",
        r.err()
    );
    assert_nothing_left(&name, "a connect that found no plant");
    leave_a_bare_node(&name);
    let r = PlantControl::connect(&name);
    assert!(
        matches!(r, Err(ControlError::PlantNotRunning { .. })),
        "no plant: {:?}",
        r.err()
    );
    assert_nothing_left(&name, "a control client that found no plant");
}

#[test]
fn nodes_created_while_the_last_one_out_cleans_up_get_unique_ids_and_never_hang() {
    const NODES: usize = 2000;
    let inst = Instance::new("leave_vs_create");
    let name = inst.name.clone();
    let config = wire::instance_config(&name).expect("instance config");
    leave_a_bare_node(&name);
    let done = std::sync::atomic::AtomicBool::new(false);
    let (mut failed, mut twice, mut ids) = (0, 0, std::collections::HashSet::new());
    // The node counter's value in each id (iceoryx2 0.10's UniqueSystemId: seconds,
    // nanoseconds, process id and counter, 32 bits each from the low end): it starts from 0
    // again each time the cleanup removed the counter segment between two creations.
    let (mut last_counter, mut restarts) = (None::<u32>, 0);
    std::thread::scope(|s| {
        s.spawn(|| {
            // Thousands of last-one-out cleanups during the run (a real one happens once per
            // process exit), each a millisecond after the previous one.
            while !done.load(Ordering::SeqCst) {
                isolation::leave(None, &name, None);
                std::thread::sleep(std::time::Duration::from_millis(1));
            }
        });
        // Counted, not asserted, in here: the cleaning thread stops only when `done` is set.
        for _ in 0..NODES {
            // The instance directory may just have been removed: the node recreates it.
            match isolation::create_node(&name, &config) {
                Ok(node) => {
                    let id = node.id().value();
                    if !ids.insert(id) {
                        twice += 1;
                    }
                    let counter = (id >> 96) as u32;
                    if last_counter.is_some_and(|c| counter <= c) {
                        restarts += 1;
                    }
                    last_counter = Some(counter);
                }
                // iceoryx2 creating a directory the cleanup removed at that instant, three
                // times over (create_node tries an InternalError again).
                Err(_) => failed += 1,
            }
        }
        done.store(true, Ordering::SeqCst);
    });
    eprintln!(
        "{} nodes created, {failed} failed while the instance was cleaned; the node counter \
         started again {restarts} times",
        ids.len()
    );
    // The cleanup removed the counter under the creations (else the ids' uniqueness below
    // would be the counter's, not what the cleanup leaves).
    assert!(restarts > 0, "the node counter never started again");
    // Unique although the counter repeats: the ids carry the process id and the creation time.
    assert_eq!(twice, 0, "node ids that came twice");
    assert!(
        failed <= NODES / 100,
        "{failed} of {NODES} node creations failed"
    );
    isolation::leave(None, &name, None);
    assert_nothing_left(&name, "after the last node");
}

#[test]
fn a_plant_waits_for_a_leaving_client_and_a_second_plant_is_still_refused() {
    let mut inst = Instance::new("plant_waits_for_lock");
    let name = inst.name.clone();
    // The test process holds the lock as a last client out does while it cleans up.
    isolation::check_root(None, &name, true).expect("the instance's root");
    let lock = InstanceLock::try_take(&lock_file(&name))
        .expect("lock")
        .expect("free");
    let plant = inst.spawn_plant(&["--duration", "0.5"]);
    // Held until the plant has found it taken (however slowly the plant starts), then given up
    // well within the plant's wait.
    assert!(
        inst.wait_for_stderr(plant, "waiting up to 500 ms for the instance lock", BOUND),
        "the plant never waited for the lock"
    );
    drop(lock);
    let obs = inst.observer(BOUND);
    // A second plant while the first serves: refused, naming the instance.
    let second = inst.spawn_plant(&["--duration", "0.5"]);
    let out = inst.wait(second, BOUND);
    let err = crane_hil_tests::stderr(&out);
    assert!(
        !out.status.success() && err.contains("already served by another running plant"),
        "the second plant: {err}"
    );
    drop(obs);
    let ctrl = inst.spawn_controller("dol-controller", &["--connect-timeout-ms", "10000"]);
    expect_success(&mut inst, ctrl, "controller");
    expect_success(&mut inst, plant, "the plant that waited for the lock");
    assert_nothing_left(&name, "after the plant that waited");
}

#[test]
fn the_instance_lock_has_one_holder_at_any_time_while_holders_unlink_it() {
    const THREADS: usize = 8;
    const ROUNDS: usize = 20_000;
    let inst = Instance::new("lock_race");
    let path = inst.path("race.lock");
    let holders = AtomicUsize::new(0);
    let most = AtomicUsize::new(0);
    let taken = AtomicUsize::new(0);
    std::thread::scope(|s| {
        for _ in 0..THREADS {
            s.spawn(|| {
                for _ in 0..ROUNDS {
                    let Some(lock) = InstanceLock::try_take(&path).expect("lock") else {
                        continue;
                    };
                    let now = holders.fetch_add(1, Ordering::SeqCst) + 1;
                    most.fetch_max(now, Ordering::SeqCst);
                    taken.fetch_add(1, Ordering::SeqCst);
                    std::thread::yield_now();
                    holders.fetch_sub(1, Ordering::SeqCst);
                    drop(lock);
                }
            });
        }
    });
    let taken = taken.into_inner();
    assert_eq!(
        most.into_inner(),
        1,
        "two holders at once ({taken} takes of {} attempts)",
        THREADS * ROUNDS
    );
    assert!(taken > 0, "the lock was never taken");
    assert!(!path.exists(), "the last holder unlinked the lock file");
    // Nothing is left locked: the next one takes it at once.
    let lock = InstanceLock::try_take(&path).expect("lock");
    assert!(lock.is_some(), "free after the race");
    drop(lock);
    assert!(!path.exists(), "unlinked again");
}
