//! Decimated CSV traces of state and commands. The header names every column with its unit in
//! brackets, e.g. `time[s]`. Rows are fixed-size arrays of numbers, written by a background
//! thread so that recording never stalls a real-time loop ([`mod@write`]), and read back by name
//! ([`read`]).
//!
//! Every column is declared once, below: its name is a constant in [`col`], its position in
//! [`index`], and [`COLUMNS`] lists the names in row order. Readers (`plot`, `report`) look the
//! columns up by these constants, never by a string literal of their own.

pub mod read;
pub mod write;

pub use write::{TraceRecorder, WriterFailure};

use crate::model::{BrakeState, DriveId, InverterStatus, Plant};
use std::path::PathBuf;
use std::sync::Arc;

/// Declares the columns once: `col::NAME` (header name with unit), `index::NAME` (position in
/// a row) and `COLUMNS` (all names in row order).
macro_rules! columns {
    ($($(#[$doc:meta])* $name:ident = $text:literal,)*) => {
        /// Header names of the trace columns, with their units.
        pub mod col {
            $($(#[$doc])* pub const $name: &str = $text;)*
        }
        #[allow(non_camel_case_types, clippy::upper_case_acronyms, dead_code)]
        #[repr(usize)]
        enum Position { $($name,)* }
        /// Positions of the trace columns in a [`TraceRow`].
        pub mod index {
            $($(#[$doc])* pub const $name: usize = super::Position::$name as usize;)*
        }
        /// Column names with units, in row order.
        pub const COLUMNS: [&str; [$($text),*].len()] = [$(col::$name),*];
    };
}

columns! {
    /// Simulated time.
    TIME = "time[s]",
    /// Plant step index (0 = the initial state).
    STEP = "step[-]",
    /// Slewing angle of the jib.
    ALPHA = "alpha[rad]",
    /// Tower twist coordinate at the slewing ring.
    PHI = "phi[rad]",
    /// Derricking (luffing) angle.
    PSI = "psi[rad]",
    /// Load position along the jib.
    X = "x[m]",
    /// Load height.
    Z = "z[m]",
    /// Hoist drum angle.
    BETA = "beta[rad]",
    /// Rate of `alpha`.
    ALPHA_RATE = "alpha_rate[rad/s]",
    /// Rate of `phi`.
    PHI_RATE = "phi_rate[rad/s]",
    /// Rate of `psi`.
    PSI_RATE = "psi_rate[rad/s]",
    /// Rate of `x`.
    X_RATE = "x_rate[m/s]",
    /// Rate of `z`.
    Z_RATE = "z_rate[m/s]",
    /// Rate of `beta`.
    BETA_RATE = "beta_rate[rad/s]",
    /// Load sway along the jib.
    SWAY_ALONG = "sway_along[rad]",
    /// Load sway perpendicular to the jib.
    SWAY_PERPENDICULAR = "sway_perpendicular[rad]",
    /// Rope elongation.
    ROPE_ELONGATION = "rope_elongation[m]",
    /// Tower twist.
    TOWER_TWIST = "tower_twist[rad]",
    /// Rope force.
    ROPE_FORCE = "rope_force[N]",
    /// Torque in the tower.
    TOWER_TORQUE = "tower_torque[N*m]",
    /// Slewing motor stator current, alpha axis.
    SLEW_I_ALPHA = "slew_i_alpha[A]",
    /// Slewing motor stator current, beta axis.
    SLEW_I_BETA = "slew_i_beta[A]",
    /// Slewing motor stator voltage, alpha axis.
    SLEW_U_ALPHA = "slew_u_alpha[V]",
    /// Slewing motor stator voltage, beta axis.
    SLEW_U_BETA = "slew_u_beta[V]",
    /// Slewing motor torque.
    SLEW_TORQUE = "slew_torque[N*m]",
    /// Slewing motor rotor speed.
    SLEW_SPEED = "slew_speed[rad/s]",
    /// Slewing motor electrical power.
    SLEW_POWER = "slew_power[W]",
    /// Slewing inverter status (0 off, 1 running, 2 tripped).
    SLEW_STATUS = "slew_status[-]",
    /// Derricking motor stator current, alpha axis.
    DERRICK_I_ALPHA = "derrick_i_alpha[A]",
    /// Derricking motor stator current, beta axis.
    DERRICK_I_BETA = "derrick_i_beta[A]",
    /// Derricking motor stator voltage, alpha axis.
    DERRICK_U_ALPHA = "derrick_u_alpha[V]",
    /// Derricking motor stator voltage, beta axis.
    DERRICK_U_BETA = "derrick_u_beta[V]",
    /// Derricking motor torque.
    DERRICK_TORQUE = "derrick_torque[N*m]",
    /// Derricking motor rotor speed.
    DERRICK_SPEED = "derrick_speed[rad/s]",
    /// Derricking motor electrical power.
    DERRICK_POWER = "derrick_power[W]",
    /// Derricking inverter status (0 off, 1 running, 2 tripped).
    DERRICK_STATUS = "derrick_status[-]",
    /// Electrical energy drawn from the supply by the rectifiers.
    ENERGY_IN = "energy_in[J]",
    /// Residual of the energy balance.
    ENERGY_RESIDUAL = "energy_residual[J]",
    /// Load mass.
    LOAD_MASS = "load_mass[kg]",
    /// Wind torque on the slewing axis.
    WIND_TORQUE = "wind_torque[N*m]",
    /// Wind force on the load, radial.
    WIND_RADIAL = "wind_radial[N]",
    /// Wind force on the load, tangential.
    WIND_TANGENTIAL = "wind_tangential[N]",
    /// Slewing inverter DC-link voltage (truth; the measurement is the same).
    SLEW_DC_LINK = "slew_dc_link[V]",
    /// Derricking inverter DC-link voltage (the same as the slewing one on a shared link).
    DERRICK_DC_LINK = "derrick_dc_link[V]",
    /// Injected fault bits of the slewing drive (`wire::control::injected`).
    SLEW_INJECTED = "slew_injected[-]",
    /// Injected fault bits of the derricking drive (`wire::control::injected`).
    DERRICK_INJECTED = "derrick_injected[-]",
    /// Slewing link's brake chopper duty over the last control period.
    SLEW_CHOPPER_DUTY = "slew_chopper_duty[-]",
    /// Derricking link's brake chopper duty over the last control period.
    DERRICK_CHOPPER_DUTY = "derrick_chopper_duty[-]",
    /// Slewing link's rectifier current (DC side).
    SLEW_RECTIFIER = "slew_rectifier[A]",
    /// Derricking link's rectifier current (DC side).
    DERRICK_RECTIFIER = "derrick_rectifier[A]",
    /// Slewing holding brake (`wire::plant_to_controller::brake_state`: 0 engaged, 1 releasing,
    /// 2 released, 3 engaging).
    SLEW_BRAKE = "slew_brake[-]",
    /// Derricking holding brake.
    DERRICK_BRAKE = "derrick_brake[-]",
    /// Brake chopper energy, both links.
    ENERGY_CHOPPER = "energy_chopper[J]",
}

/// One trace row.
pub type TraceRow = [f64; COLUMNS.len()];

// The blocks `row` fills by slices must stay contiguous in the declaration above.
const _: () = {
    assert!(index::BETA == index::ALPHA + 5);
    assert!(index::ALPHA_RATE == index::ALPHA + 6 && index::BETA_RATE == index::ALPHA_RATE + 5);
    assert!(index::SLEW_STATUS == index::SLEW_I_ALPHA + 7);
    assert!(index::DERRICK_I_ALPHA == index::SLEW_I_ALPHA + 8);
    assert!(index::DERRICK_STATUS == index::DERRICK_I_ALPHA + 7);
};

fn status_code(s: InverterStatus) -> f64 {
    match s {
        InverterStatus::Off => 0.0,
        InverterStatus::Running => 1.0,
        InverterStatus::Tripped => 2.0,
    }
}

/// The row of the plant's current state; `sensor_faults` are the injected sensor-fault bits of
/// the two drives (`wire::control::injected`), which the model itself does not know.
pub fn row(plant: &Plant, sensor_faults: [u32; 2]) -> TraceRow {
    use crane_controller_sdk::wire::control::injected;
    let mut r = [0.0; COLUMNS.len()];
    let c = plant.crane_outputs();
    r[index::TIME] = plant.time();
    r[index::STEP] = plant.step_index() as f64;
    r[index::ALPHA..=index::BETA].copy_from_slice(&c.q);
    r[index::ALPHA_RATE..=index::BETA_RATE].copy_from_slice(&c.v);
    r[index::SWAY_ALONG] = c.sway_along_rad;
    r[index::SWAY_PERPENDICULAR] = c.sway_perpendicular_rad;
    r[index::ROPE_ELONGATION] = c.rope_elongation_m;
    r[index::TOWER_TWIST] = c.tower_twist_rad;
    r[index::ROPE_FORCE] = c.rope_force_n;
    r[index::TOWER_TORQUE] = c.tower_torque_nm;
    let blocks = [index::SLEW_I_ALPHA, index::DERRICK_I_ALPHA];
    let dc_links = [index::SLEW_DC_LINK, index::DERRICK_DC_LINK];
    let injected_cols = [index::SLEW_INJECTED, index::DERRICK_INJECTED];
    for (k, d) in DriveId::ALL.into_iter().enumerate() {
        let o = plant.drive_outputs(d);
        let b = blocks[k];
        r[b] = o.stator_current[0];
        r[b + 1] = o.stator_current[1];
        r[b + 2] = o.voltage[0];
        r[b + 3] = o.voltage[1];
        r[b + 4] = o.torque_nm;
        r[b + 5] = o.rotor_speed_rad_s;
        r[b + 6] = o.power_w;
        r[b + 7] = status_code(plant.inverter(d).status());
    }
    let e = plant.energy_balance();
    r[index::ENERGY_IN] = e.input_j;
    r[index::ENERGY_RESIDUAL] = e.residual_j;
    let w = plant.disturbance();
    r[index::LOAD_MASS] = plant.load_mass();
    r[index::WIND_TORQUE] = w.slewing_torque_nm;
    r[index::WIND_RADIAL] = w.load_radial_force_n;
    r[index::WIND_TANGENTIAL] = w.load_tangential_force_n;
    let duties = [index::SLEW_CHOPPER_DUTY, index::DERRICK_CHOPPER_DUTY];
    let rectifiers = [index::SLEW_RECTIFIER, index::DERRICK_RECTIFIER];
    let brakes = [index::SLEW_BRAKE, index::DERRICK_BRAKE];
    for (k, d) in DriveId::ALL.into_iter().enumerate() {
        let inv = plant.inverter(d);
        r[dc_links[k]] = plant.dc_link_voltage(d);
        let mut bits = sensor_faults[k];
        if inv.phase_a_open() {
            bits |= injected::PHASE_LOSS;
        }
        if plant.dc_link_sag_injected(d) {
            bits |= injected::DC_LINK_SAG;
        }
        r[injected_cols[k]] = f64::from(bits);
        r[duties[k]] = plant.chopper_duty(d);
        r[rectifiers[k]] = plant.rectifier_current(d);
        r[brakes[k]] = match plant.brake_state(d) {
            BrakeState::Engaged => 0.0,
            BrakeState::Releasing => 1.0,
            BrakeState::Released => 2.0,
            BrakeState::Engaging => 3.0,
        };
    }
    r[index::ENERGY_CHOPPER] = e.chopper_j;
    r
}

/// Why a trace could not be written. Every variant names the file.
#[derive(Debug, Clone, thiserror::Error)]
pub enum TraceError {
    /// Creating the file, writing its header or starting the writer thread failed.
    #[error("trace file {path}: {source}")]
    Io {
        /// The trace file.
        path: PathBuf,
        /// The OS error.
        source: Arc<std::io::Error>,
    },
    /// The background writer could not write (e.g. the disk is full) and stopped: the file
    /// holds the header and the first `rows_written` rows (perhaps part of the next line).
    #[error(
        "trace file {path}: writing failed after {rows_written} rows, {rows_lost} queued rows lost: {source}"
    )]
    Write {
        /// The trace file.
        path: PathBuf,
        /// Rows handed to the OS before the failure.
        rows_written: u64,
        /// Rows queued so far that will never be written.
        rows_lost: u64,
        /// The OS error of the failed write.
        source: Arc<std::io::Error>,
    },
    /// The background writer panicked: the file holds the header and at least `rows_written`
    /// rows.
    #[error(
        "trace file {path}: the writer thread panicked ({message}) after {rows_written} rows, {rows_lost} queued rows lost"
    )]
    WriterPanicked {
        /// The trace file.
        path: PathBuf,
        /// The panic message.
        message: String,
        /// Rows handed to the OS before the panic.
        rows_written: u64,
        /// Rows queued so far that will never be written.
        rows_lost: u64,
    },
}

impl TraceError {
    /// The trace file the error is about.
    pub fn path(&self) -> &std::path::Path {
        match self {
            TraceError::Io { path, .. }
            | TraceError::Write { path, .. }
            | TraceError::WriterPanicked { path, .. } => path,
        }
    }
}

/// What a finished trace holds.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct TraceSummary {
    /// Rows written.
    pub rows: u64,
    /// Rows dropped because the queue was full.
    pub dropped: u64,
}
