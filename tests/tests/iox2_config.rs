//! `crane-plant iox2-config`: the file it writes is what iceoryx2's config loader accepts, it
//! is exactly the instance's config, and the services of a running plant are listed with it
//! (what `iox2 service list` does with `config/iceoryx2.toml`).

use crane_controller_sdk::wire::{instance_config, service_name};
use crane_hil_tests::{bin, stderr, Instance};
use iceoryx2::config::Config;
use iceoryx2::prelude::{ipc, CallbackProgression, FilePath, SemanticString};
use iceoryx2::service::Service;
use std::process::Command;
use std::time::{Duration, Instant};

const LONG: Duration = Duration::from_secs(300);

fn iox2_config(args: &[&str]) -> std::process::Output {
    Command::new(bin("crane-plant"))
        .arg("iox2-config")
        .args(args)
        .output()
        .expect("crane-plant runs")
}

fn load(path: &std::path::Path) -> Config {
    let p = FilePath::new(path.to_str().unwrap().as_bytes()).expect("a valid path");
    Config::from_file(&p).expect("iceoryx2 loads the file")
}

#[test]
fn written_config_is_the_instance_config_and_lists_the_plant_services() {
    let mut inst = Instance::new("iox2_config");
    let file = inst.path("config/iceoryx2.toml");
    let out = iox2_config(&["--instance", &inst.name, "--output", file.to_str().unwrap()]);
    assert!(out.status.success(), "{}", stderr(&out));
    let loaded = load(&file);
    assert_eq!(loaded, instance_config(&inst.name).unwrap());

    // An existing file is not replaced without --force.
    std::fs::write(&file, "# mine\n").unwrap();
    let out = iox2_config(&["--instance", &inst.name, "--output", file.to_str().unwrap()]);
    assert!(!out.status.success());
    assert!(stderr(&out).contains("--force"), "{}", stderr(&out));
    assert_eq!(std::fs::read_to_string(&file).unwrap(), "# mine\n");
    let out = iox2_config(&[
        "--instance",
        &inst.name,
        "--output",
        file.to_str().unwrap(),
        "--force",
    ]);
    assert!(out.status.success(), "{}", stderr(&out));
    let loaded = load(&file);

    // With a plant running, the loaded config sees its services.
    let plant = inst.spawn_plant(&[]);
    let want = [
        service_name::STATE,
        service_name::COMMAND,
        service_name::INFO,
        service_name::CONTROL,
    ];
    let start = Instant::now();
    let names = loop {
        let mut names = Vec::new();
        ipc::Service::list(&loaded, |s| {
            names.push(s.static_details.name().as_str().to_string());
            CallbackProgression::Continue
        })
        .expect("services listed");
        if want.iter().all(|w| names.iter().any(|n| n == w)) || start.elapsed() > LONG {
            break names;
        }
        std::thread::sleep(Duration::from_millis(20));
    };
    for w in want {
        assert!(names.iter().any(|n| n == w), "{w} not in {names:?}");
    }
    inst.terminate(plant);
    let p = inst.wait(plant, LONG);
    assert!(p.status.success(), "plant: {}", stderr(&p));
}

#[test]
fn bad_instance_name_is_refused_and_nothing_written() {
    let inst = Instance::new("iox2_config_bad");
    let file = inst.path("config/iceoryx2.toml");
    let out = iox2_config(&["--instance", "a b", "--output", file.to_str().unwrap()]);
    assert!(!out.status.success());
    assert!(
        stderr(&out).contains("instance name \"a b\" is invalid"),
        "{}",
        stderr(&out)
    );
    assert!(!file.exists());
}
