//! `include/crane_hil.h` is cbindgen's output for this crate and the SDK's wire structs, plus
//! the SDK's constants with their values read from the SDK: a test fails when the checked-in
//! header differs, and `CRANE_BLESS=1` rewrites it:
//!
//! ```text
//! CRANE_BLESS=1 cargo test --release -p crane-controller-ffi --test header
//! ```
//!
//! The header compiles as C99 and C++17 with `-Wall -Wextra -Werror -pedantic`, and the C
//! compiler agrees with Rust on the size and alignment of every payload.

use crane_controller_sdk::wire::{
    self, control, controller_to_plant, plant_info, plant_to_controller,
};
use std::fmt::Write as _;
use std::path::{Path, PathBuf};
use std::process::Command;

const CRATE: &str = env!("CARGO_MANIFEST_DIR");
const REGENERATE: &str = "CRANE_BLESS=1 cargo test --release -p crane-controller-ffi --test header";

fn header_path() -> PathBuf {
    Path::new(CRATE).join("include/crane_hil.h")
}

/// One exported constant: C name, Rust path (for the comment), value.
struct Constant {
    c_name: String,
    rust: String,
    value: u32,
}

macro_rules! constants {
    ($out:ident, $group:literal, $parent:ident :: $module:ident : $($name:ident),+ $(,)?) => {
        $(
            $out.push(Constant {
                c_name: format!("CRANE_{}_{}", $group, stringify!($name)),
                rust: concat!(stringify!($parent), "::", stringify!($module), "::", stringify!($name))
                    .to_string(),
                value: $parent::$module::$name,
            });
        )+
    };
}

/// The SDK constants a C controller uses, under module-qualified C names.
fn sdk_constants() -> Vec<Constant> {
    let mut c = Vec::new();
    c.push(Constant {
        c_name: "CRANE_PROTOCOL_VERSION".into(),
        rust: "wire::PROTOCOL_VERSION".into(),
        value: wire::PROTOCOL_VERSION,
    });
    constants!(c, "CLOCK_MODE", wire::clock_mode: LOCKSTEP, REALTIME);
    constants!(c, "WAIT_MODE", wire::wait_mode: SPIN, EVENT);
    constants!(c, "STATUS", plant_to_controller::status: OFF, RUNNING, TRIPPED);
    constants!(c, "FAULT", plant_to_controller::fault: NONE, OVERCURRENT, COMMAND_TIMEOUT, LIMIT_SWITCH,
        OVERVOLTAGE, UNDERVOLTAGE);
    constants!(c, "BRAKE_STATE", plant_to_controller::brake_state: ENGAGED, RELEASING, RELEASED,
        ENGAGING);
    constants!(c, "COMMAND_FLAGS", plant_to_controller::command_flags: CLAMPED, REJECTED);
    constants!(c, "PLANT_FLAGS", plant_to_controller::plant_flags: FINAL, PAUSED);
    constants!(c, "DRIVE_FLAGS", controller_to_plant::drive_flags: ENABLE, FAULT_RESET);
    constants!(c, "COMMAND_MODE", controller_to_plant::command_mode: ALPHA_BETA_HOLD,
        ROTATING_PHASOR, DUTY_CYCLES);
    constants!(c, "INVERTER_MODEL", plant_info::inverter_model: AVERAGE, SWITCHING);
    constants!(c, "CONTROL_KIND", control::control_kind: PAUSE, RESUME, RESET, LOAD_MASS, WIND,
        PHASE_LOSS, DC_LINK, ENCODER, CURRENT_OFFSET, CLEAR_FAULTS, CANCEL);
    constants!(c, "DRIVE_ID", control::drive_id: SLEWING, DERRICKING);
    constants!(c, "INJECTED", control::injected: PHASE_LOSS, DC_LINK_SAG, ENCODER_FROZEN,
        ENCODER_NOISY, CURRENT_OFFSET);
    constants!(c, "CRANE_INJECTED", control::crane_injected: LOAD_MASS, WIND);
    constants!(c, "CONTROL_STATUS", control::control_status: ACCEPTED, UNKNOWN_KIND, BAD_DRIVE,
        BAD_VALUE, SCHEDULE_FULL, BEYOND_RUN, BUSY, UNKNOWN_ID);
    c
}

/// SDK constants a C program has no use for: the C API hides iceoryx2 (service names, QoS)
/// and the location rules (the SDK applies them).
const NOT_EXPORTED: &[&str] = &[
    "STATE",
    "COMMAND",
    "INFO",
    "CONTROL", // service_name
    "STATE_MAX_PUBLISHERS",
    "STATE_MAX_SUBSCRIBERS",
    "STATE_HISTORY",
    "STATE_BUFFER",
    "COMMAND_MAX_PUBLISHERS",
    "COMMAND_MAX_SUBSCRIBERS",
    "COMMAND_BUFFER",
    "COMMAND_HISTORY",
    "INFO_MAX_PUBLISHERS",
    "INFO_MAX_SUBSCRIBERS",
    "INFO_HISTORY",
    "INFO_BUFFER",
    "CONTROL_MAX_SERVERS",
    "CONTROL_MAX_CLIENTS",
    "EVENT_MAX_NOTIFIERS",
    "EVENT_MAX_LISTENERS",
    "DEFAULT_INSTANCE",
    "ROOT_ENV",
    "RUNTIME_DIR_ENV",
    "RUNTIME_SUBDIR",
    "TMP_ROOT_PREFIX",
    "MAX_SOCKET_PATH",
];

fn constants_block() -> String {
    let mut s = String::from(
        "/* Constants of the wire contract; values generated from controller-sdk/src/wire/. */\n",
    );
    for c in sdk_constants() {
        writeln!(s, "#define {} {}u /* {} */", c.c_name, c.value, c.rust).unwrap();
    }
    s
}

fn config(item_types_constants_only: bool) -> cbindgen::Config {
    let mut cfg = cbindgen::Config::from_file(Path::new(CRATE).join("cbindgen.toml"))
        .expect("controller-sdk/ffi/cbindgen.toml parses");
    if item_types_constants_only {
        cfg.export.item_types = vec![cbindgen::ItemType::Constants];
    } else {
        cfg.after_includes = Some(constants_block());
    }
    cfg.header = Some(format!(
        "/* crane_hil.h: C API of the crane-hil controller SDK (libcrane_hil). Generated by \
         cbindgen from controller-sdk/ffi/src and controller-sdk/src/wire; do not edit.\n   \
         Regenerate: {REGENERATE} */"
    ));
    cfg
}

fn generate_with(cfg: cbindgen::Config) -> String {
    let sdk_wire = Path::new(CRATE).join("../src/wire/mod.rs");
    let bindings = cbindgen::Builder::new()
        .with_config(cfg)
        .with_src(Path::new(CRATE).join("src/lib.rs"))
        .with_src(sdk_wire)
        .generate()
        .expect("cbindgen generates the header");
    let mut out = Vec::new();
    bindings.write(&mut out);
    // The doc comments write units as `\[V\]` so that rustdoc does not take them for links; C
    // readers get the plain `[V]` (the header has no other backslashes).
    String::from_utf8(out)
        .expect("UTF-8 header")
        .replace("\\[", "[")
        .replace("\\]", "]")
}

/// The header as the sources say it should be.
fn generate() -> String {
    generate_with(config(false))
}

#[test]
fn checked_in_header_is_the_generated_one() {
    let fresh = generate();
    let path = header_path();
    if std::env::var_os("CRANE_BLESS").is_some_and(|v| v == "1") {
        std::fs::write(&path, &fresh).expect("write the header");
        eprintln!("wrote {}", path.display());
        return;
    }
    let current = std::fs::read_to_string(&path).unwrap_or_default();
    if current != fresh {
        let line = current
            .lines()
            .zip(fresh.lines())
            .position(|(a, b)| a != b)
            .map_or_else(
                || "one is a prefix of the other".to_string(),
                |i| format!("first difference at line {}", i + 1),
            );
        panic!(
            "{} is stale ({line}): the Rust sources changed. Regenerate it with\n    {REGENERATE}\nand commit it.",
            path.display()
        );
    }
}

#[test]
fn every_sdk_constant_is_exported_or_deliberately_left_out() {
    // cbindgen lists every `pub const` of the parsed sources by its bare name.
    let all = generate_with(config(true));
    let exported: Vec<String> = sdk_constants()
        .into_iter()
        .map(|c| c.rust.rsplit("::").next().unwrap().to_string())
        .collect();
    let missing: Vec<&str> = all
        .lines()
        .filter_map(|l| l.strip_prefix("#define "))
        .filter_map(|l| l.split_whitespace().next())
        .filter(|n| *n != "CRANE_HIL_H")
        .filter(|n| !exported.iter().any(|e| e == n) && !NOT_EXPORTED.contains(n))
        .collect();
    assert!(
        missing.is_empty(),
        "SDK constants neither exported to C nor listed in NOT_EXPORTED: {missing:?} (add them to \
         sdk_constants() in {}, then {REGENERATE})",
        file!()
    );
    let header = std::fs::read_to_string(header_path()).unwrap_or_default();
    assert!(
        !header.contains("typedef struct Plant") && !header.contains("typedef struct Drive"),
        "every wire struct is renamed crane_* in cbindgen.toml"
    );
}

/// A C/C++ translation unit that includes the header and checks, at compile time, that the
/// compiler lays out each payload with Rust's size and alignment.
fn layout_checks() -> String {
    use std::mem::{align_of, size_of};
    let mut s = String::from("#include \"crane_hil.h\"\n#include <stddef.h>\n");
    let types: [(&str, usize, usize); 11] = [
        (
            "crane_plant_state",
            size_of::<wire::PlantState>(),
            align_of::<wire::PlantState>(),
        ),
        (
            "crane_drive_state",
            size_of::<wire::DriveState>(),
            align_of::<wire::DriveState>(),
        ),
        (
            "crane_crane_state",
            size_of::<wire::CraneState>(),
            align_of::<wire::CraneState>(),
        ),
        (
            "crane_timing_counters",
            size_of::<wire::TimingCounters>(),
            align_of::<wire::TimingCounters>(),
        ),
        (
            "crane_controller_command",
            size_of::<wire::ControllerCommand>(),
            align_of::<wire::ControllerCommand>(),
        ),
        (
            "crane_drive_command",
            size_of::<wire::DriveCommand>(),
            align_of::<wire::DriveCommand>(),
        ),
        (
            "crane_plant_info",
            size_of::<wire::PlantInfo>(),
            align_of::<wire::PlantInfo>(),
        ),
        (
            "crane_drive_info",
            size_of::<wire::DriveInfo>(),
            align_of::<wire::DriveInfo>(),
        ),
        (
            "crane_crane_info",
            size_of::<wire::CraneInfo>(),
            align_of::<wire::CraneInfo>(),
        ),
        (
            "crane_control_request",
            size_of::<wire::ControlRequest>(),
            align_of::<wire::ControlRequest>(),
        ),
        (
            "crane_control_response",
            size_of::<wire::ControlResponse>(),
            align_of::<wire::ControlResponse>(),
        ),
    ];
    for (name, size, align) in types {
        // C99 has no static_assert: a negative array size fails the compile.
        writeln!(
            s,
            "typedef char size_of_{name}[sizeof({name}) == {size} ? 1 : -1];\n\
             struct align_{name} {{ char c; {name} x; }};\n\
             typedef char align_of_{name}[offsetof(struct align_{name}, x) == {align} ? 1 : -1];"
        )
        .unwrap();
    }
    s.push_str("int main(void) { return CRANE_STATUS_OK; }\n");
    s
}

fn compile(compiler: &str, args: &[&str], source: &Path) -> Option<std::process::Output> {
    let out = Command::new(compiler)
        .args(args)
        .arg("-I")
        .arg(Path::new(CRATE).join("include"))
        .args(["-Wall", "-Wextra", "-Werror", "-pedantic", "-fsyntax-only"])
        .arg(source)
        .output();
    match out {
        Ok(o) => Some(o),
        Err(e) => {
            eprintln!(
                "SKIPPED: {compiler} is not available ({e}): the header compile check needs it"
            );
            None
        }
    }
}

#[test]
fn header_compiles_as_c99_and_cpp17_with_rust_layouts() {
    let dir = std::env::temp_dir().join(format!("crane-hil-header-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let c = dir.join("layout.c");
    let cpp = dir.join("layout.cpp");
    std::fs::write(&c, layout_checks()).unwrap();
    std::fs::write(&cpp, layout_checks()).unwrap();
    let runs = [
        ("cc", vec!["-std=c99", "-x", "c"], &c),
        ("c++", vec!["-std=c++17", "-x", "c++"], &cpp),
    ];
    for (compiler, args, src) in runs {
        if let Some(o) = compile(compiler, &args, src) {
            assert!(
                o.status.success(),
                "{compiler} {args:?} rejects crane_hil.h:\n{}",
                String::from_utf8_lossy(&o.stderr)
            );
        }
    }
    let _ = std::fs::remove_dir_all(&dir);
}
