//! Runs without a transport: the paper's direct-on-line start (`simulate`), any controller
//! in-process ([`fn@closed_loop`]) and the replay of a recorded server run ([`fn@replay`]). All
//! three drive the same per-period core as the server.

mod closed_loop;
mod replay;

pub use closed_loop::{
    closed_loop, closed_loop_with_progress, ClosedLoopError, ClosedLoopOptions, ClosedLoopRun,
};
pub use replay::{replay, ReplayError};

use crate::model::params::GridParams;
use crate::model::{DriveId, Phasor, Plant, PlantParams, VoltageCommand, VoltageReference};
use crate::report::RunReport;
use crate::runtime::Finished;
use crate::trace::TraceSummary;
use crane_controller_sdk::blocks::grid::grid_command;
use crane_controller_sdk::controller::DriveCommands;
use crane_controller_sdk::wire::{DriveCommand, PlantState};
use crane_controller_sdk::Controller;
use std::path::PathBuf;

/// The built-in grid source: both motors direct-on-line, the grid sent once per control
/// period as a rotating phasor ([`grid_command`]) that the inverter stage rotates continuously,
/// so the supply is continuous inside the RK4 stages. As a [`Controller`] it is what
/// `simulate` runs in the closed loop.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct GridSource {
    amplitude: f64,
    omega: f64,
    directions: [f64; 2],
}

impl GridSource {
    /// From the `[grid]` parameters.
    pub fn new(g: &GridParams) -> Self {
        Self {
            amplitude: g.amplitude(),
            omega: g.omega(),
            directions: [g.slewing_direction, g.derricking_direction],
        }
    }

    fn command(&self, t_s: f64, d: DriveId) -> DriveCommand {
        grid_command(t_s, self.amplitude, self.omega, self.directions[d.index()])
    }

    /// Commands for the control period starting at `t_s`, as the inverter stage takes them
    /// (for runs that drive a [`Plant`] directly).
    pub fn commands(&self, t_s: f64) -> [VoltageCommand; 2] {
        DriveId::ALL.map(|d| {
            let c = self.command(t_s, d);
            VoltageCommand {
                reference: VoltageReference::RotatingPhasor(Phasor {
                    amplitude_v: c.phasor_amplitude_v,
                    angle_rad: c.phasor_angle_rad,
                    speed_rad_s: c.phasor_speed_rad_s,
                    epoch_s: t_s,
                }),
                enable: true,
                fault_reset: false,
            }
        })
    }
}

impl Controller for GridSource {
    fn step(&mut self, state: &PlantState) -> DriveCommands {
        let t = state.sim_time_s;
        DriveCommands {
            slewing: self.command(t, DriveId::Slewing),
            derricking: self.command(t, DriveId::Derricking),
        }
    }
}

/// Options of an offline run.
#[derive(Debug, Clone, PartialEq)]
pub struct OfflineOptions {
    /// Simulated duration \[s\].
    pub duration_s: f64,
    /// CSV trace file, if any.
    pub trace: Option<PathBuf>,
    /// Trace every n-th plant step.
    pub trace_every: u64,
}

/// Result of an offline run.
#[derive(Debug, Clone, PartialEq)]
pub struct OfflineResult {
    /// The report.
    pub report: RunReport,
    /// The final plant state.
    pub plant: Plant,
    /// The trace written, if any.
    pub trace: Option<TraceSummary>,
}

impl From<Finished> for OfflineResult {
    fn from(f: Finished) -> Self {
        Self {
            report: f.report,
            plant: f.plant,
            trace: f.trace,
        }
    }
}

impl From<ClosedLoopRun> for OfflineResult {
    fn from(r: ClosedLoopRun) -> Self {
        r.finished.into()
    }
}

/// Run the direct-on-line scenario: the grid source in the closed loop. `progress` is called
/// now and then with the fraction done.
pub fn simulate(
    params: &PlantParams,
    opts: &OfflineOptions,
    progress: impl FnMut(f64),
) -> Result<OfflineResult, ClosedLoopError> {
    let loop_opts = ClosedLoopOptions {
        duration_s: opts.duration_s,
        command_timeout_s: 0.1,
        trace: opts.trace.clone(),
        trace_every: opts.trace_every,
        requests: Vec::new(),
    };
    let mut grid = GridSource::new(&params.grid);
    closed_loop_with_progress(&mut grid, params, &loop_opts, progress).map(OfflineResult::from)
}
