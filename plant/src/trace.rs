//! Decimated CSV traces of state and commands. The header names every column with its unit in
//! brackets, e.g. `time[s]`. Rows are fixed-size arrays of numbers, written by a background
//! thread so that recording never stalls a real-time loop: a full queue drops the row and counts
//! it instead of waiting.

pub mod read;

use crate::model::{DriveId, InverterStatus, Plant};
use std::fs::File;
use std::io::{BufWriter, Write};
use std::path::{Path, PathBuf};
use std::sync::mpsc::{sync_channel, SyncSender, TrySendError};
use std::thread::JoinHandle;

/// Column names with units, in row order.
pub const COLUMNS: [&str; 46] = [
    "time[s]",
    "step[-]",
    "alpha[rad]",
    "phi[rad]",
    "psi[rad]",
    "x[m]",
    "z[m]",
    "beta[rad]",
    "alpha_rate[rad/s]",
    "phi_rate[rad/s]",
    "psi_rate[rad/s]",
    "x_rate[m/s]",
    "z_rate[m/s]",
    "beta_rate[rad/s]",
    "sway_along[rad]",
    "sway_perpendicular[rad]",
    "rope_elongation[m]",
    "tower_twist[rad]",
    "rope_force[N]",
    "tower_torque[N*m]",
    "slew_i_alpha[A]",
    "slew_i_beta[A]",
    "slew_u_alpha[V]",
    "slew_u_beta[V]",
    "slew_torque[N*m]",
    "slew_speed[rad/s]",
    "slew_power[W]",
    "slew_status[-]",
    "derrick_i_alpha[A]",
    "derrick_i_beta[A]",
    "derrick_u_alpha[V]",
    "derrick_u_beta[V]",
    "derrick_torque[N*m]",
    "derrick_speed[rad/s]",
    "derrick_power[W]",
    "derrick_status[-]",
    "energy_in[J]",
    "energy_residual[J]",
    "load_mass[kg]",
    "wind_torque[N*m]",
    "wind_radial[N]",
    "wind_tangential[N]",
    "slew_dc_link[V]",
    "derrick_dc_link[V]",
    "slew_injected[-]",
    "derrick_injected[-]",
];

/// One trace row.
pub type TraceRow = [f64; COLUMNS.len()];

fn status_code(s: InverterStatus) -> f64 {
    match s {
        InverterStatus::Off => 0.0,
        InverterStatus::Running => 1.0,
        InverterStatus::Tripped => 2.0,
    }
}

/// The row of the plant's current state.
/// The row of the plant's current state; `sensor_faults` are the injected sensor-fault bits of
/// the two drives (`wire::control::injected`), which the model itself does not know.
pub fn row(plant: &Plant, sensor_faults: [u32; 2]) -> TraceRow {
    let mut r = [0.0; COLUMNS.len()];
    let c = plant.crane_outputs();
    r[0] = plant.time();
    r[1] = plant.step_index() as f64;
    r[2..8].copy_from_slice(&c.q);
    r[8..14].copy_from_slice(&c.v);
    r[14] = c.sway_along_rad;
    r[15] = c.sway_perpendicular_rad;
    r[16] = c.rope_elongation_m;
    r[17] = c.tower_twist_rad;
    r[18] = c.rope_force_n;
    r[19] = c.tower_torque_nm;
    for (k, d) in DriveId::ALL.into_iter().enumerate() {
        let o = plant.drive_outputs(d);
        let b = 20 + 8 * k;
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
    r[36] = e.input_j;
    r[37] = e.residual_j;
    let w = plant.disturbance();
    r[38] = plant.load_mass();
    r[39] = w.slewing_torque_nm;
    r[40] = w.load_radial_force_n;
    r[41] = w.load_tangential_force_n;
    for (k, d) in DriveId::ALL.into_iter().enumerate() {
        let inv = plant.inverter(d);
        r[42 + k] = inv.dc_link_voltage();
        let nominal = match d {
            DriveId::Slewing => plant.params().slewing_drive.inverter.dc_link_voltage_v,
            DriveId::Derricking => plant.params().derricking_drive.inverter.dc_link_voltage_v,
        };
        let mut bits = sensor_faults[k];
        if inv.phase_a_open() {
            bits |= crane_controller_sdk::wire::control::injected::PHASE_LOSS;
        }
        if inv.dc_link_voltage() < nominal {
            bits |= crane_controller_sdk::wire::control::injected::DC_LINK_SAG;
        }
        r[44 + k] = f64::from(bits);
    }
    r
}

/// Why a trace could not be written.
#[derive(Debug, thiserror::Error)]
pub enum TraceError {
    /// Creating or writing the file failed.
    #[error("trace file {path}: {source}")]
    Io {
        /// The trace file.
        path: PathBuf,
        /// The OS error.
        source: std::io::Error,
    },
}

/// A CSV trace written by a background thread.
pub struct TraceRecorder {
    tx: Option<SyncSender<TraceRow>>,
    worker: Option<JoinHandle<Result<u64, TraceError>>>,
    dropped: u64,
    path: PathBuf,
}

/// What a finished trace holds.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct TraceSummary {
    /// Rows written.
    pub rows: u64,
    /// Rows dropped because the queue was full.
    pub dropped: u64,
}

impl TraceRecorder {
    /// Create the file, write the header and start the writer thread with a queue of
    /// `queue_rows` rows.
    pub fn create(path: &Path, queue_rows: usize) -> Result<Self, TraceError> {
        let io = |source| TraceError::Io {
            path: path.to_path_buf(),
            source,
        };
        let file = File::create(path).map_err(io)?;
        let mut out = BufWriter::with_capacity(1 << 20, file);
        writeln!(out, "{}", COLUMNS.join(",")).map_err(io)?;
        let (tx, rx) = sync_channel::<TraceRow>(queue_rows.max(1));
        let owned = path.to_path_buf();
        let worker = std::thread::Builder::new()
            .name("trace-writer".into())
            .spawn(move || {
                let io = |source| TraceError::Io {
                    path: owned.clone(),
                    source,
                };
                let mut rows = 0u64;
                let mut line = String::with_capacity(1024);
                for r in rx {
                    line.clear();
                    for (i, v) in r.iter().enumerate() {
                        if i > 0 {
                            line.push(',');
                        }
                        // `{}` on f64 prints the shortest representation that round-trips.
                        use std::fmt::Write as _;
                        let _ = write!(line, "{v}");
                    }
                    line.push('\n');
                    out.write_all(line.as_bytes()).map_err(io)?;
                    rows += 1;
                }
                out.flush().map_err(io)?;
                Ok(rows)
            })
            .map_err(io)?;
        Ok(Self {
            tx: Some(tx),
            worker: Some(worker),
            dropped: 0,
            path: path.to_path_buf(),
        })
    }

    /// Queue a row; never blocks. A full queue drops the row and counts it.
    pub fn push(&mut self, row: TraceRow) {
        if let Some(tx) = &self.tx {
            match tx.try_send(row) {
                Ok(()) => {}
                Err(TrySendError::Full(_)) | Err(TrySendError::Disconnected(_)) => {
                    self.dropped += 1
                }
            }
        }
    }

    /// Queue a row, waiting for room: for offline and lockstep runs, where nothing may be
    /// lost. Fails once the writer has stopped (a write error).
    pub fn push_blocking(&mut self, row: TraceRow) -> Result<(), TraceError> {
        if let Some(tx) = &self.tx {
            if tx.send(row).is_err() {
                self.dropped += 1;
                return Err(TraceError::Io {
                    path: self.path.clone(),
                    source: std::io::Error::other("the trace writer stopped"),
                });
            }
        }
        Ok(())
    }

    /// Rows dropped so far.
    pub fn dropped(&self) -> u64 {
        self.dropped
    }

    /// Path of the trace file.
    pub fn path(&self) -> &Path {
        &self.path
    }

    /// Flush and close the file.
    pub fn finish(mut self) -> Result<TraceSummary, TraceError> {
        self.tx = None;
        let rows = match self.worker.take() {
            Some(w) => w.join().unwrap_or(Ok(0))?,
            None => 0,
        };
        Ok(TraceSummary {
            rows,
            dropped: self.dropped,
        })
    }
}

impl Drop for TraceRecorder {
    fn drop(&mut self) {
        self.tx = None;
        if let Some(w) = self.worker.take() {
            let _ = w.join();
        }
    }
}
