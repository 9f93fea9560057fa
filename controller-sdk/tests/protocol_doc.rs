//! `docs/protocol.md` and the wire contract cannot drift apart: every layout table of the
//! document is checked against the Rust payloads (offsets, sizes, types, field order and
//! completeness, iceoryx2 type names, total sizes and alignments), the type-name table against
//! the payload structs, and every constant table against the Rust constants.
//!
//! Document format parsed here:
//! - a layout section starts with a heading line
//!   `### <Struct> (<iceoryx2 type name>, <size> bytes, align <align>)`, followed (after optional
//!   prose) by a table `| offset | size | type | field | unit | meaning |`;
//! - a constant row is any table row whose first cell is a back-quoted path containing `::`
//!   (e.g. `` `status::OFF` ``) and whose second cell is a decimal integer or a back-quoted
//!   string;
//! - the type-name table is the table with the header `| struct | iceoryx2 type name |
//!   size [bytes] | ... |`: one row per payload struct (back-quoted struct, back-quoted type
//!   name, size).
// The `#[type_name]` of a payload is read through an unsafe trait method.
#![allow(unsafe_code)]

use core::mem::{align_of, offset_of, size_of};
use crane_controller_sdk::wire::control::{
    control_kind, control_status, crane_injected, drive_id, injected,
};
use crane_controller_sdk::wire::controller_to_plant::{command_mode, drive_flags};
use crane_controller_sdk::wire::location;
use crane_controller_sdk::wire::plant_info::inverter_model;
use crane_controller_sdk::wire::plant_to_controller::{
    brake_state, command_flags, fault, plant_flags, status,
};
use crane_controller_sdk::wire::{
    self, clock_mode, qos, service_name, wait_mode, ControlRequest, ControlResponse,
    ControllerCommand, CraneInfo, CraneState, DriveCommand, DriveInfo, DriveState, PlantInfo,
    PlantState, TimingCounters,
};
use iceoryx2::prelude::ZeroCopySend;
use std::collections::BTreeMap;

const DOC_PATH: &str = concat!(env!("CARGO_MANIFEST_DIR"), "/../docs/protocol.md");

/// One field as the code defines it.
#[derive(Debug)]
struct CodeField {
    name: &'static str,
    ty: &'static str,
    offset: usize,
    size: usize,
}

/// One payload struct as the code defines it.
#[derive(Debug)]
struct CodeLayout {
    name: &'static str,
    type_name: &'static str,
    size: usize,
    align: usize,
    fields: Vec<CodeField>,
}

/// The layout of `$s` from the code. The field list is written by hand, but it cannot be
/// incomplete or name a wrong type: the exhaustive destructuring (no `..`) fails to compile
/// when a field is missing or unknown, and each field is bound to the listed type.
macro_rules! layout {
    ($s:ident { $($f:ident : $t:ident),* $(,)? }) => {{
        #[allow(dead_code)]
        fn exhaustive(v: $s) {
            let $s { $($f),* } = v;
            $(let _: $t = $f;)*
        }
        CodeLayout {
            name: stringify!($s),
            // SAFETY: `type_name` only returns the `#[type_name]` string of the payload.
            type_name: unsafe { <$s as ZeroCopySend>::type_name() },
            size: size_of::<$s>(),
            align: align_of::<$s>(),
            fields: vec![$(CodeField {
                name: stringify!($f),
                ty: stringify!($t),
                offset: offset_of!($s, $f),
                size: size_of::<$t>(),
            }),*],
        }
    }};
}

fn code_layouts() -> Vec<CodeLayout> {
    vec![
        layout!(PlantState {
            protocol_version: u32,
            clock_mode: u32,
            period_index: u64,
            step_index: u64,
            sim_time_s: f64,
            publish_monotonic_ns: u64,
            plant_flags: u32,
            crane_faults: u32,
            slewing: DriveState,
            derricking: DriveState,
            crane: CraneState,
            timing: TimingCounters,
        }),
        layout!(DriveState {
            i_a_a: f64,
            i_b_a: f64,
            i_c_a: f64,
            i_alpha_a: f64,
            i_beta_a: f64,
            encoder_angle_rad: f64,
            encoder_speed_rad_s: f64,
            dc_link_voltage_v: f64,
            current_sample_time_s: f64,
            chopper_duty: f64,
            status: u32,
            fault: u32,
            command_flags: u32,
            injected_faults: u32,
            brake_state: u32,
            command_mode: u32,
            rotor_flux_alpha_wb: f64,
            rotor_flux_beta_wb: f64,
            torque_nm: f64,
            u_alpha_v: f64,
            u_beta_v: f64,
            power_w: f64,
            rotor_speed_rad_s: f64,
            rotor_angle_rad: f64,
            dc_link_true_voltage_v: f64,
            rectifier_current_a: f64,
        }),
        layout!(CraneState {
            alpha_rad: f64,
            phi_rad: f64,
            psi_rad: f64,
            x_m: f64,
            z_m: f64,
            beta_rad: f64,
            alpha_rate_rad_s: f64,
            phi_rate_rad_s: f64,
            psi_rate_rad_s: f64,
            x_rate_m_s: f64,
            z_rate_m_s: f64,
            beta_rate_rad_s: f64,
            sway_along_rad: f64,
            sway_perpendicular_rad: f64,
            sway_total_rad: f64,
            rope_force_n: f64,
            tower_torque_nm: f64,
        }),
        layout!(TimingCounters {
            commands_received: u64,
            commands_on_time: u64,
            late_commands: u64,
            stale_commands: u64,
            missing_commands: u64,
            rejected_commands: u64,
            clamped_commands: u64,
            deadline_overruns: u64,
            command_timeouts: u64,
            trace_rows_dropped: u64,
            last_wakeup_latency_ns: u64,
            max_wakeup_latency_ns: u64,
            overruns_woken_late: u64,
            overruns_work_too_long: u64,
            overruns_waited_for_command: u64,
            skipped_periods: u64,
        }),
        layout!(ControllerCommand {
            answers_period: u64,
            send_monotonic_ns: u64,
            slewing: DriveCommand,
            derricking: DriveCommand,
        }),
        layout!(DriveCommand {
            mode: u32,
            flags: u32,
            u_alpha_v: f64,
            u_beta_v: f64,
            phasor_amplitude_v: f64,
            phasor_angle_rad: f64,
            phasor_speed_rad_s: f64,
            duty_a: f64,
            duty_b: f64,
            duty_c: f64,
        }),
        layout!(PlantInfo {
            protocol_version: u32,
            clock_mode: u32,
            steps_per_period: u32,
            wait_mode: u32,
            dt_s: f64,
            control_period_s: f64,
            command_timeout_s: f64,
            plant_pid: u64,
            slewing: DriveInfo,
            derricking: DriveInfo,
            crane: CraneInfo,
            slewing_command_delay_periods: u32,
            derricking_command_delay_periods: u32,
            grid_line_voltage_v: f64,
            grid_frequency_hz: f64,
        }),
        layout!(DriveInfo {
            pole_pairs: u32,
            encoder_counts_per_rev: u32,
            inverter_model: u32,
            dc_link_shared: u32,
            stator_resistance_ohm: f64,
            rotor_resistance_ohm: f64,
            stator_leakage_inductance_h: f64,
            rotor_leakage_inductance_h: f64,
            mutual_inductance_h: f64,
            gear_ratio: f64,
            gear_efficiency: f64,
            reduced_inertia_kgm2: f64,
            reduced_resistance_nm: f64,
            brake_torque_nm: f64,
            dc_link_voltage_v: f64,
            voltage_limit_v: f64,
            overcurrent_trip_a: f64,
            encoder_speed_window_s: f64,
            rotor_inertia_kgm2: f64,
            grid_direction: f64,
            carrier_frequency_hz: f64,
            dead_time_s: f64,
            dc_link_capacitance_f: f64,
            overvoltage_trip_v: f64,
            undervoltage_trip_v: f64,
            chopper_on_v: f64,
            chopper_off_v: f64,
            chopper_resistance_ohm: f64,
            brake_engage_delay_s: f64,
            brake_release_delay_s: f64,
        }),
        layout!(CraneInfo {
            load_mass_kg: f64,
            trolley_mass_kg: f64,
            slewing_drive_inertia_kgm2: f64,
            slewing_part_inertia_kgm2: f64,
            derricking_drive_inertia_kgm2: f64,
            slewing_stiffness_nm_per_rad: f64,
            slewing_damping_nms_per_rad: f64,
            rope_stiffness_n_per_m: f64,
            rope_damping_ns_per_m: f64,
            drum_radius_m: f64,
            suspension_length_m: f64,
            gravity_m_per_s2: f64,
            slewing_resistance_nm: f64,
            trolley_resistance_n: f64,
            initial_outreach_m: f64,
        }),
        layout!(ControlRequest {
            kind: u32,
            drive: u32,
            at_sim_time_s: f64,
            value1: f64,
            value2: f64,
            value3: f64,
        }),
        layout!(ControlResponse {
            status: u32,
            request_id: u32,
            sim_time_s: f64,
            period_index: u64,
        }),
    ]
}

/// A constant's value.
#[derive(Debug, Clone, PartialEq, Eq)]
enum Value {
    Int(u64),
    Str(String),
}

fn int(v: impl Into<u64>) -> Value {
    Value::Int(v.into())
}

fn text(v: &str) -> Value {
    Value::Str(v.to_string())
}

fn code_constants() -> Vec<(&'static str, Value)> {
    let n = |v: usize| Value::Int(v as u64);
    vec![
        ("wire::PROTOCOL_VERSION", int(wire::PROTOCOL_VERSION)),
        ("wire::DEFAULT_INSTANCE", text(wire::DEFAULT_INSTANCE)),
        ("wire::ROOT_ENV", text(wire::ROOT_ENV)),
        ("location::RUNTIME_DIR_ENV", text(location::RUNTIME_DIR_ENV)),
        ("location::RUNTIME_SUBDIR", text(location::RUNTIME_SUBDIR)),
        ("location::TMP_ROOT_PREFIX", text(location::TMP_ROOT_PREFIX)),
        ("service_name::STATE", text(service_name::STATE)),
        ("service_name::COMMAND", text(service_name::COMMAND)),
        ("service_name::INFO", text(service_name::INFO)),
        ("service_name::CONTROL", text(service_name::CONTROL)),
        ("qos::STATE_MAX_PUBLISHERS", n(qos::STATE_MAX_PUBLISHERS)),
        ("qos::STATE_MAX_SUBSCRIBERS", n(qos::STATE_MAX_SUBSCRIBERS)),
        ("qos::STATE_HISTORY", n(qos::STATE_HISTORY)),
        ("qos::STATE_BUFFER", n(qos::STATE_BUFFER)),
        (
            "qos::COMMAND_MAX_PUBLISHERS",
            n(qos::COMMAND_MAX_PUBLISHERS),
        ),
        (
            "qos::COMMAND_MAX_SUBSCRIBERS",
            n(qos::COMMAND_MAX_SUBSCRIBERS),
        ),
        ("qos::COMMAND_BUFFER", n(qos::COMMAND_BUFFER)),
        ("qos::COMMAND_HISTORY", n(qos::COMMAND_HISTORY)),
        ("qos::INFO_MAX_PUBLISHERS", n(qos::INFO_MAX_PUBLISHERS)),
        ("qos::INFO_MAX_SUBSCRIBERS", n(qos::INFO_MAX_SUBSCRIBERS)),
        ("qos::INFO_HISTORY", n(qos::INFO_HISTORY)),
        ("qos::INFO_BUFFER", n(qos::INFO_BUFFER)),
        ("qos::CONTROL_MAX_SERVERS", n(qos::CONTROL_MAX_SERVERS)),
        ("qos::CONTROL_MAX_CLIENTS", n(qos::CONTROL_MAX_CLIENTS)),
        ("qos::EVENT_MAX_NOTIFIERS", n(qos::EVENT_MAX_NOTIFIERS)),
        ("qos::EVENT_MAX_LISTENERS", n(qos::EVENT_MAX_LISTENERS)),
        ("clock_mode::LOCKSTEP", int(clock_mode::LOCKSTEP)),
        ("clock_mode::REALTIME", int(clock_mode::REALTIME)),
        ("wait_mode::SPIN", int(wait_mode::SPIN)),
        ("wait_mode::EVENT", int(wait_mode::EVENT)),
        ("status::OFF", int(status::OFF)),
        ("status::RUNNING", int(status::RUNNING)),
        ("status::TRIPPED", int(status::TRIPPED)),
        ("fault::NONE", int(fault::NONE)),
        ("fault::OVERCURRENT", int(fault::OVERCURRENT)),
        ("fault::COMMAND_TIMEOUT", int(fault::COMMAND_TIMEOUT)),
        ("fault::LIMIT_SWITCH", int(fault::LIMIT_SWITCH)),
        ("fault::OVERVOLTAGE", int(fault::OVERVOLTAGE)),
        ("fault::UNDERVOLTAGE", int(fault::UNDERVOLTAGE)),
        ("brake_state::ENGAGED", int(brake_state::ENGAGED)),
        ("brake_state::RELEASING", int(brake_state::RELEASING)),
        ("brake_state::RELEASED", int(brake_state::RELEASED)),
        ("brake_state::ENGAGING", int(brake_state::ENGAGING)),
        (
            "command_mode::ALPHA_BETA_HOLD",
            int(command_mode::ALPHA_BETA_HOLD),
        ),
        (
            "command_mode::ROTATING_PHASOR",
            int(command_mode::ROTATING_PHASOR),
        ),
        ("command_mode::DUTY_CYCLES", int(command_mode::DUTY_CYCLES)),
        ("inverter_model::AVERAGE", int(inverter_model::AVERAGE)),
        ("inverter_model::SWITCHING", int(inverter_model::SWITCHING)),
        ("command_flags::CLAMPED", int(command_flags::CLAMPED)),
        ("command_flags::REJECTED", int(command_flags::REJECTED)),
        ("plant_flags::FINAL", int(plant_flags::FINAL)),
        ("plant_flags::PAUSED", int(plant_flags::PAUSED)),
        ("drive_flags::ENABLE", int(drive_flags::ENABLE)),
        ("drive_flags::FAULT_RESET", int(drive_flags::FAULT_RESET)),
        ("control_kind::PAUSE", int(control_kind::PAUSE)),
        ("control_kind::RESUME", int(control_kind::RESUME)),
        ("control_kind::RESET", int(control_kind::RESET)),
        ("control_kind::LOAD_MASS", int(control_kind::LOAD_MASS)),
        ("control_kind::WIND", int(control_kind::WIND)),
        ("control_kind::PHASE_LOSS", int(control_kind::PHASE_LOSS)),
        ("control_kind::DC_LINK", int(control_kind::DC_LINK)),
        ("control_kind::ENCODER", int(control_kind::ENCODER)),
        (
            "control_kind::CURRENT_OFFSET",
            int(control_kind::CURRENT_OFFSET),
        ),
        (
            "control_kind::CLEAR_FAULTS",
            int(control_kind::CLEAR_FAULTS),
        ),
        ("control_kind::CANCEL", int(control_kind::CANCEL)),
        ("drive_id::SLEWING", int(drive_id::SLEWING)),
        ("drive_id::DERRICKING", int(drive_id::DERRICKING)),
        ("control_status::ACCEPTED", int(control_status::ACCEPTED)),
        (
            "control_status::UNKNOWN_KIND",
            int(control_status::UNKNOWN_KIND),
        ),
        ("control_status::BAD_DRIVE", int(control_status::BAD_DRIVE)),
        ("control_status::BAD_VALUE", int(control_status::BAD_VALUE)),
        (
            "control_status::SCHEDULE_FULL",
            int(control_status::SCHEDULE_FULL),
        ),
        (
            "control_status::BEYOND_RUN",
            int(control_status::BEYOND_RUN),
        ),
        ("control_status::BUSY", int(control_status::BUSY)),
        (
            "control_status::UNKNOWN_ID",
            int(control_status::UNKNOWN_ID),
        ),
        ("injected::PHASE_LOSS", int(injected::PHASE_LOSS)),
        ("injected::DC_LINK_SAG", int(injected::DC_LINK_SAG)),
        ("injected::ENCODER_FROZEN", int(injected::ENCODER_FROZEN)),
        ("injected::ENCODER_NOISY", int(injected::ENCODER_NOISY)),
        ("injected::CURRENT_OFFSET", int(injected::CURRENT_OFFSET)),
        ("crane_injected::LOAD_MASS", int(crane_injected::LOAD_MASS)),
        ("crane_injected::WIND", int(crane_injected::WIND)),
    ]
}

// ---------------------------------------------------------------------------------------------
// Parsing the document
// ---------------------------------------------------------------------------------------------

/// A layout table row of the document.
#[derive(Debug)]
struct DocRow {
    line: usize,
    offset: usize,
    size: usize,
    ty: String,
    field: String,
}

/// A layout section of the document.
#[derive(Debug)]
struct DocLayout {
    line: usize,
    type_name: String,
    size: usize,
    align: usize,
    rows: Vec<DocRow>,
}

fn strip_ticks(s: &str) -> &str {
    let s = s.trim();
    s.strip_prefix('`')
        .and_then(|r| r.strip_suffix('`'))
        .unwrap_or(s)
}

fn is_ticked(s: &str) -> bool {
    let s = s.trim();
    s.len() >= 2 && s.starts_with('`') && s.ends_with('`')
}

/// The cells of a table line (`| a | b |` → `["a", "b"]`), or `None` if it is no table line.
fn cells(line: &str) -> Option<Vec<String>> {
    let t = line.trim();
    let inner = t.strip_prefix('|')?;
    let inner = inner.strip_suffix('|').unwrap_or(inner);
    Some(inner.split('|').map(|c| c.trim().to_string()).collect())
}

fn is_separator(cells: &[String]) -> bool {
    cells
        .iter()
        .all(|c| !c.is_empty() && c.chars().all(|ch| matches!(ch, '-' | ':' | ' ')))
}

/// `### Name (type.name, 123 bytes, align 8)` → (Name, type.name, 123, 8).
fn parse_layout_heading(line: &str) -> Option<Result<(String, String, usize, usize), String>> {
    let rest = line.strip_prefix("### ")?;
    let (name, paren) = rest.split_once(" (")?;
    let inner = paren.trim_end().strip_suffix(')')?;
    if !inner.contains(" bytes") {
        return None;
    }
    let parts: Vec<&str> = inner.split(',').map(str::trim).collect();
    let bad = || format!("malformed layout heading {line:?}");
    if parts.len() != 3 {
        return Some(Err(bad()));
    }
    let size = parts[1].strip_suffix(" bytes").and_then(|n| n.parse().ok());
    let align = parts[2].strip_prefix("align ").and_then(|n| n.parse().ok());
    Some(match (size, align) {
        (Some(size), Some(align)) => {
            Ok((name.trim().to_string(), parts[0].to_string(), size, align))
        }
        _ => Err(bad()),
    })
}

const LAYOUT_HEADER: [&str; 6] = ["offset", "size", "type", "field", "unit", "meaning"];

/// All layout sections by struct name; format errors go to `errors`.
fn parse_layouts(doc: &str, errors: &mut Vec<String>) -> BTreeMap<String, DocLayout> {
    let lines: Vec<&str> = doc.lines().collect();
    let mut out = BTreeMap::new();
    let mut i = 0;
    while i < lines.len() {
        let heading = match parse_layout_heading(lines[i]) {
            None => {
                i += 1;
                continue;
            }
            Some(Err(e)) => {
                errors.push(format!("line {}: {e}", i + 1));
                i += 1;
                continue;
            }
            Some(Ok(h)) => h,
        };
        let (name, type_name, size, align) = heading;
        let heading_line = i + 1;
        i += 1;
        // Skip prose up to the table; the table must come before the next heading.
        while i < lines.len() && !lines[i].trim_start().starts_with('|') {
            if lines[i].starts_with('#') {
                break;
            }
            i += 1;
        }
        let mut table = Vec::new();
        while i < lines.len() {
            match cells(lines[i]) {
                Some(c) => table.push((i + 1, c)),
                None => break,
            }
            i += 1;
        }
        if table.len() < 2 {
            errors.push(format!("line {heading_line}: layout {name} has no table"));
            continue;
        }
        let header: Vec<String> = table[0].1.iter().map(|c| c.to_lowercase()).collect();
        if header != LAYOUT_HEADER {
            errors.push(format!(
                "line {}: layout {name}: table header {:?}, expected {:?}",
                table[0].0, table[0].1, LAYOUT_HEADER
            ));
        }
        if !is_separator(&table[1].1) {
            errors.push(format!(
                "line {}: layout {name}: second table line is no separator",
                table[1].0
            ));
        }
        let mut rows = Vec::new();
        for (line, c) in &table[2..] {
            if c.len() != LAYOUT_HEADER.len() {
                errors.push(format!(
                    "line {line}: layout {name}: {} cells, expected {}",
                    c.len(),
                    LAYOUT_HEADER.len()
                ));
                continue;
            }
            let num = |s: &str, what: &str, errors: &mut Vec<String>| {
                strip_ticks(s).parse::<usize>().unwrap_or_else(|_| {
                    errors.push(format!(
                        "line {line}: layout {name}: {what} {s:?} is no number"
                    ));
                    usize::MAX
                })
            };
            let offset = num(&c[0], "offset", errors);
            let size = num(&c[1], "size", errors);
            rows.push(DocRow {
                line: *line,
                offset,
                size,
                ty: strip_ticks(&c[2]).to_string(),
                field: strip_ticks(&c[3]).to_string(),
            });
        }
        let layout = DocLayout {
            line: heading_line,
            type_name,
            size,
            align,
            rows,
        };
        if let Some(prev) = out.insert(name.clone(), layout) {
            errors.push(format!(
                "line {heading_line}: layout {name} documented twice (also line {})",
                prev.line
            ));
        }
    }
    out
}

/// All constant rows: (line, name, value).
fn parse_constants(doc: &str, errors: &mut Vec<String>) -> Vec<(usize, String, Value)> {
    let mut out = Vec::new();
    for (i, line) in doc.lines().enumerate() {
        let Some(c) = cells(line) else { continue };
        if c.len() < 2 || !is_ticked(&c[0]) || !strip_ticks(&c[0]).contains("::") {
            continue;
        }
        let name = strip_ticks(&c[0]).to_string();
        let value = if is_ticked(&c[1]) {
            Value::Str(strip_ticks(&c[1]).to_string())
        } else if let Ok(v) = c[1].parse::<u64>() {
            Value::Int(v)
        } else {
            errors.push(format!(
                "line {}: constant {name}: value {:?} is neither a number nor `text`",
                i + 1,
                c[1]
            ));
            continue;
        };
        out.push((i + 1, name, value));
    }
    out
}

// ---------------------------------------------------------------------------------------------
// Checks
// ---------------------------------------------------------------------------------------------

fn read_doc() -> String {
    std::fs::read_to_string(DOC_PATH).unwrap_or_else(|e| panic!("cannot read {DOC_PATH}: {e}"))
}

fn check_layout(code: &CodeLayout, doc: &DocLayout, errors: &mut Vec<String>) {
    let name = code.name;
    let mut err = |line: usize, msg: String| errors.push(format!("line {line}: {name}: {msg}"));
    if doc.type_name != code.type_name {
        err(
            doc.line,
            format!(
                "type name {:?} in the doc, {:?} in the code",
                doc.type_name, code.type_name
            ),
        );
    }
    if doc.size != code.size {
        err(
            doc.line,
            format!("{} bytes in the doc, size_of is {}", doc.size, code.size),
        );
    }
    if doc.align != code.align {
        err(
            doc.line,
            format!("align {} in the doc, align_of is {}", doc.align, code.align),
        );
    }
    // Every row against the code's field of that name.
    for row in &doc.rows {
        match code.fields.iter().find(|f| f.name == row.field) {
            None => err(row.line, format!("field {:?} does not exist", row.field)),
            Some(f) => {
                if row.offset != f.offset {
                    err(
                        row.line,
                        format!(
                            "{}: offset {} in the doc, offset_of is {}",
                            f.name, row.offset, f.offset
                        ),
                    );
                }
                if row.size != f.size {
                    err(
                        row.line,
                        format!(
                            "{}: size {} in the doc, size_of is {}",
                            f.name, row.size, f.size
                        ),
                    );
                }
                if row.ty != f.ty {
                    err(
                        row.line,
                        format!(
                            "{}: type {:?} in the doc, {:?} in the code",
                            f.name, row.ty, f.ty
                        ),
                    );
                }
            }
        }
    }
    // Every field of the code in the table, once, in declaration order.
    for f in &code.fields {
        let n = doc.rows.iter().filter(|r| r.field == f.name).count();
        if n != 1 {
            err(
                doc.line,
                format!("field {} appears {n} times in the table", f.name),
            );
        }
    }
    let doc_order: Vec<&str> = doc.rows.iter().map(|r| r.field.as_str()).collect();
    let code_order: Vec<&str> = code.fields.iter().map(|f| f.name).collect();
    if doc_order != code_order {
        err(
            doc.line,
            format!("field order {doc_order:?} in the doc, {code_order:?} in the code"),
        );
    }
    // The table itself: contiguous from 0 to the total size (no padding, nothing left out).
    let mut end = 0;
    for row in &doc.rows {
        if row.offset != end {
            err(
                row.line,
                format!(
                    "{} starts at {} but the previous field ends at {end}",
                    row.field, row.offset
                ),
            );
        }
        end = row.offset.saturating_add(row.size);
    }
    if end != doc.size {
        err(
            doc.line,
            format!(
                "the fields end at {end}, the heading says {} bytes",
                doc.size
            ),
        );
    }
}

#[test]
fn every_layout_table_matches_the_code() {
    let doc = read_doc();
    let mut errors = Vec::new();
    let doc_layouts = parse_layouts(&doc, &mut errors);
    let code = code_layouts();
    for c in &code {
        match doc_layouts.get(c.name) {
            Some(d) => check_layout(c, d, &mut errors),
            None => errors.push(format!(
                "{}: no layout section `### {} ({}, {} bytes, align {})`",
                c.name, c.name, c.type_name, c.size, c.align
            )),
        }
    }
    for (name, d) in &doc_layouts {
        if !code.iter().any(|c| c.name == name) {
            errors.push(format!("line {}: layout of unknown struct {name}", d.line));
        }
    }
    assert!(
        errors.is_empty(),
        "{DOC_PATH} disagrees with the code:\n  {}",
        errors.join("\n  ")
    );
}

#[test]
fn every_constant_table_matches_the_code() {
    let doc = read_doc();
    let mut errors = Vec::new();
    let documented = parse_constants(&doc, &mut errors);
    let code = code_constants();
    for (name, value) in &code {
        let hits: Vec<_> = documented.iter().filter(|(_, n, _)| n == name).collect();
        match hits.as_slice() {
            [] => errors.push(format!("constant {name} = {value:?} is not documented")),
            [(line, _, v)] => {
                if v != value {
                    errors.push(format!(
                        "line {line}: constant {name}: {v:?} in the doc, {value:?} in the code"
                    ));
                }
            }
            more => errors.push(format!(
                "constant {name} documented {} times (lines {:?})",
                more.len(),
                more.iter().map(|(l, _, _)| *l).collect::<Vec<_>>()
            )),
        }
    }
    for (line, name, _) in &documented {
        if !code.iter().any(|(n, _)| n == name) {
            errors.push(format!(
                "line {line}: constant {name} is not known to this test"
            ));
        }
    }
    assert!(
        errors.is_empty(),
        "{DOC_PATH} disagrees with the code:\n  {}",
        errors.join("\n  ")
    );
}

/// The rows of the type-name table (section 4): (line, struct, type name, size).
fn parse_type_name_table(
    doc: &str,
    errors: &mut Vec<String>,
) -> Vec<(usize, String, String, usize)> {
    let mut out = Vec::new();
    let mut in_table = false;
    for (i, line) in doc.lines().enumerate() {
        let Some(c) = cells(line) else {
            in_table = false;
            continue;
        };
        if c.len() >= 3 && c[0] == "struct" && c[1] == "iceoryx2 type name" {
            in_table = true;
            continue;
        }
        if !in_table || is_separator(&c) {
            continue;
        }
        match strip_ticks(&c[2]).parse::<usize>() {
            Ok(size) => out.push((
                i + 1,
                strip_ticks(&c[0]).to_string(),
                strip_ticks(&c[1]).to_string(),
                size,
            )),
            Err(_) => errors.push(format!(
                "line {}: type-name table: size {:?} is no number",
                i + 1,
                c[2]
            )),
        }
    }
    out
}

#[test]
fn the_type_name_table_lists_every_payload_struct() {
    let doc = read_doc();
    let mut errors = Vec::new();
    let rows = parse_type_name_table(&doc, &mut errors);
    let code = code_layouts();
    for c in &code {
        let hits: Vec<_> = rows.iter().filter(|r| r.1 == c.name).collect();
        match hits.as_slice() {
            [] => errors.push(format!("{} is missing from the type-name table", c.name)),
            [(line, _, type_name, size)] => {
                if type_name != c.type_name || *size != c.size {
                    errors.push(format!(
                        "line {line}: {}: {type_name:?}, {size} bytes in the type-name table; \
                         {:?}, {} bytes in the code",
                        c.name, c.type_name, c.size
                    ));
                }
            }
            more => errors.push(format!(
                "{} listed {} times in the type-name table",
                c.name,
                more.len()
            )),
        }
    }
    for (line, name, _, _) in &rows {
        if !code.iter().any(|c| c.name == name) {
            errors.push(format!(
                "line {line}: type-name table lists unknown struct {name}"
            ));
        }
    }
    assert!(
        errors.is_empty(),
        "{DOC_PATH} disagrees with the code:\n  {}",
        errors.join("\n  ")
    );
}

#[test]
fn the_parser_sees_what_it_should() {
    // Guard against a parser that silently finds nothing.
    let doc = read_doc();
    let mut errors = Vec::new();
    let layouts = parse_layouts(&doc, &mut errors);
    assert!(errors.is_empty(), "{errors:?}");
    assert_eq!(layouts.len(), code_layouts().len());
    let rows: usize = layouts.values().map(|l| l.rows.len()).sum();
    let fields: usize = code_layouts().iter().map(|l| l.fields.len()).sum();
    assert_eq!(rows, fields);
    let constants = parse_constants(&doc, &mut errors);
    assert!(errors.is_empty(), "{errors:?}");
    assert_eq!(constants.len(), code_constants().len());
    let type_names = parse_type_name_table(&doc, &mut errors);
    assert!(errors.is_empty(), "{errors:?}");
    assert_eq!(type_names.len(), code_layouts().len());
}
