//! `crane-plant fault ...`: pause, resume, reset, and fault injection on a running plant
//! through its control service (now, or at a simulated time with `--at`).

use crane_controller_sdk::fault_injection::PlantControl;

/// Arguments of `fault`.
#[derive(Debug, clap::Args)]
pub struct Args {
    /// Plant instance.
    #[arg(long, default_value = crane_controller_sdk::wire::DEFAULT_INSTANCE, global = true)]
    instance: String,
    #[command(flatten)]
    root: super::root::RootArgs,
    /// Apply at this simulated time [s] (default: at the next control period).
    #[arg(long, global = true)]
    at: Option<f64>,
    #[command(subcommand)]
    what: What,
}

/// Which drive.
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
enum Drive {
    Slewing,
    Derricking,
}

impl Drive {
    fn id(self) -> u32 {
        match self {
            Drive::Slewing => 0,
            Drive::Derricking => 1,
        }
    }
}

/// Encoder health.
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
enum EncoderMode {
    Ok,
    Frozen,
    Noisy,
}

#[derive(Debug, clap::Subcommand)]
enum What {
    /// Stop advancing simulated time.
    Pause,
    /// Advance again.
    Resume,
    /// Back to the initial state.
    Reset,
    /// Load picked up or dropped: the new load mass [kg].
    LoadMass {
        /// New mass [kg].
        kg: f64,
    },
    /// Wind on the slewing part and on the load (zeros end it).
    Wind {
        /// Torque on the slewing part [N·m].
        #[arg(long, default_value_t = 0.0, allow_hyphen_values = true)]
        torque: f64,
        /// Radial force on the load, outward positive [N].
        #[arg(long, default_value_t = 0.0, allow_hyphen_values = true)]
        radial: f64,
        /// Tangential force on the load [N].
        #[arg(long, default_value_t = 0.0, allow_hyphen_values = true)]
        tangential: f64,
    },
    /// Loss of inverter phase a of a drive.
    PhaseLoss {
        /// Drive.
        #[arg(long, value_enum)]
        drive: Drive,
        /// Restore the phase instead.
        #[arg(long)]
        restore: bool,
    },
    /// DC-link voltage of a drive [V] (a sag, or its recovery).
    DcLink {
        /// Drive.
        #[arg(long, value_enum)]
        drive: Drive,
        /// DC-link voltage [V].
        volts: f64,
    },
    /// Encoder fault of a drive.
    Encoder {
        /// Drive.
        #[arg(long, value_enum)]
        drive: Drive,
        /// Health.
        #[arg(long, value_enum)]
        mode: EncoderMode,
        /// Noise standard deviation [rad] (mode noisy).
        #[arg(long, default_value_t = 0.01)]
        sigma: f64,
    },
    /// Current-sensor offsets of a drive [A].
    CurrentOffset {
        /// Drive.
        #[arg(long, value_enum)]
        drive: Drive,
        /// Offset on phase a [A].
        #[arg(allow_hyphen_values = true)]
        phase_a: f64,
        /// Offset on phase b [A].
        #[arg(allow_hyphen_values = true, default_value_t = 0.0)]
        phase_b: f64,
    },
    /// Clear every injected fault.
    Clear,
    /// Cancel a scheduled request (the id `fault ... --at` printed), or all with `--all`.
    Cancel {
        /// Id of the scheduled request.
        #[arg(required_unless_present = "all", conflicts_with = "all")]
        id: Option<u32>,
        /// Cancel every scheduled request.
        #[arg(long)]
        all: bool,
    },
}

pub fn run(a: Args) -> anyhow::Result<()> {
    let c = PlantControl::connect_in(a.root.get(), &a.instance)?;
    let at = a.at;
    let r = match a.what {
        What::Pause => c.pause()?,
        What::Resume => c.resume()?,
        What::Reset => c.reset()?,
        What::LoadMass { kg } => c.load_mass(at, kg)?,
        What::Wind {
            torque,
            radial,
            tangential,
        } => c.wind(at, torque, radial, tangential)?,
        What::PhaseLoss { drive, restore } => c.phase_loss(drive.id(), at, !restore)?,
        What::DcLink { drive, volts } => c.dc_link(drive.id(), at, volts)?,
        What::Encoder { drive, mode, sigma } => {
            let m = match mode {
                EncoderMode::Ok => 0,
                EncoderMode::Frozen => 1,
                EncoderMode::Noisy => 2,
            };
            c.encoder(drive.id(), at, m, sigma)?
        }
        What::CurrentOffset {
            drive,
            phase_a,
            phase_b,
        } => c.current_offset(drive.id(), at, phase_a, phase_b)?,
        What::Clear => c.clear_faults(at)?,
        What::Cancel { id, all: _ } => c.cancel(id)?,
    };
    if r.request_id == 0 {
        println!(
            "accepted by instance {:?} at simulated time {:.4} s (period {})",
            a.instance, r.sim_time_s, r.period_index
        );
    } else {
        println!(
            "scheduled on instance {:?} as request {} (now at simulated time {:.4} s, period {}); \
             `crane-plant fault cancel {}` cancels it",
            a.instance, r.request_id, r.sim_time_s, r.period_index, r.request_id
        );
    }
    Ok(())
}
