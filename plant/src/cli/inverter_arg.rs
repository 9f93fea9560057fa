//! `--inverter average|switching`: the inverter model of both drives, for `simulate`, `serve`
//! and `demo`, laid over the config file.

use crane_plant::model::{InverterModel, PlantParams};

/// The inverter model a run uses.
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum InverterChoice {
    /// Average-value inverter: the commanded voltage, limited to u_dc/√3 (docs/model.md §7.1).
    Average,
    /// Switching two-level inverter: carrier-based PWM with dead time, exact edges
    /// (`[*-drive.inverter]` carrier-frequency-hz, dead-time-s; docs/model.md §7.6).
    Switching,
}

/// The option itself, flattened into the subcommands' arguments.
#[derive(Debug, Clone, clap::Args)]
pub struct InverterArg {
    /// Inverter model of both drives, overriding `[slewing-drive.inverter]` and
    /// `[derricking-drive.inverter]` `model` of the config file.
    #[arg(long, value_enum, value_name = "MODEL")]
    pub inverter: Option<InverterChoice>,
}

impl InverterArg {
    /// Lay the choice over `params` and validate the result (a switching inverter needs a
    /// carrier that is a whole multiple of the control rate).
    pub fn apply(&self, params: &mut PlantParams) -> anyhow::Result<()> {
        let Some(choice) = self.inverter else {
            return Ok(());
        };
        let model = match choice {
            InverterChoice::Average => InverterModel::Average,
            InverterChoice::Switching => InverterModel::Switching,
        };
        params.slewing_drive.inverter.model = model;
        params.derricking_drive.inverter.model = model;
        crane_plant::model::validate(params)?;
        Ok(())
    }

    /// The arguments that pass the choice on to a `crane-plant serve` child.
    pub fn child_args(&self) -> Vec<&'static str> {
        match self.inverter {
            None => vec![],
            Some(InverterChoice::Average) => vec!["--inverter", "average"],
            Some(InverterChoice::Switching) => vec!["--inverter", "switching"],
        }
    }
}
