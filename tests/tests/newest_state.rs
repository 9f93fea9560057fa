//! A reader that falls behind gets the newest state, never an old one: the plant's ports in
//! this process publish states with known period indices, and the SDK's connections (a
//! controller and an observer) read them after they fell behind by a few states.

use crane_controller_sdk::prelude::*;
use crane_controller_sdk::wire::{clock_mode, wait_mode};
use crane_hil_tests::Instance;
use crane_plant::runtime::plant_info;
use crane_plant::server::PlantPorts;
use crane_plant::PlantParams;
use std::sync::mpsc;
use std::time::Duration;

fn state(period: u64) -> PlantState {
    PlantState {
        period_index: period,
        ..PlantState::default()
    }
}

/// The plant's ports on a thread of their own (they deliver the history a connecting reader
/// waits for only when they look for new connections): each request publishes the states of
/// an inclusive range of period indices, then answers.
/// Dropping the sender ends the thread; join it before the instance's files go.
fn plant_ports(
    instance: String,
) -> (
    mpsc::Sender<(u64, u64)>,
    mpsc::Receiver<()>,
    std::thread::JoinHandle<()>,
) {
    let (requests, jobs) = mpsc::channel::<(u64, u64)>();
    let (done, answers) = mpsc::channel();
    let ports = std::thread::spawn(move || {
        let info = plant_info(
            &PlantParams::default(),
            clock_mode::REALTIME,
            wait_mode::SPIN,
            1.0,
        );
        let ports = PlantPorts::open(&instance, &info, false).expect("the plant's ports open");
        loop {
            ports.refresh_connections();
            match jobs.recv_timeout(Duration::from_millis(1)) {
                Ok((first, last)) => {
                    for k in first..=last {
                        ports.publish_state(&state(k)).expect("a state goes out");
                    }
                    let _ = done.send(());
                }
                Err(mpsc::RecvTimeoutError::Timeout) => {}
                Err(mpsc::RecvTimeoutError::Disconnected) => return,
            }
        }
    });
    (requests, answers, ports)
}

#[test]
fn a_reader_that_fell_behind_gets_the_newest_state_and_then_nothing() {
    let mut inst = Instance::new("newest_state");
    let (publish, published, ports) = plant_ports(inst.name.clone());
    let controller = inst.connect(Role::Controller, Duration::from_secs(30));
    let observer = inst.observer(Duration::from_secs(30));
    // Nothing was published yet: no history either.
    for conn in [&controller, &observer] {
        assert!(conn.try_receive().expect("receiving works").is_none());
    }
    for (first, last) in [(1, 6), (7, 7), (8, 20)] {
        publish.send((first, last)).unwrap();
        published.recv().expect("the ports thread runs");
        for (who, conn) in [("controller", &controller), ("observer", &observer)] {
            let got = conn.try_receive().expect("receiving works");
            assert_eq!(
                got.map(|s| s.period_index),
                Some(last),
                "{who}, after states {first}..={last}: the newest"
            );
            assert_eq!(
                conn.try_receive()
                    .expect("receiving works")
                    .map(|s| s.period_index),
                None,
                "{who}: nothing older is left behind the newest"
            );
        }
    }
    drop((controller, observer, publish));
    ports.join().expect("the ports thread ends");
}
