//! `crane-plant motor-fit`: T-circuit parameters from catalog data.

use crane_plant::model::identification::{fit_motor, CatalogData};

/// Catalog data (defaults: MTH 112-6 of the paper, with the assumptions of docs/model.md).
#[derive(Debug, clap::Args)]
pub struct Args {
    /// Rated output power [W].
    #[arg(long, default_value_t = 4500.0)]
    rated_power: f64,
    /// Rated speed [rpm].
    #[arg(long, default_value_t = 910.0)]
    rated_speed: f64,
    /// Pole pairs; alternatively give --sync-speed.
    #[arg(long, conflicts_with = "sync_speed")]
    pole_pairs: Option<u32>,
    /// Synchronous speed [rpm] (sets the pole pairs from the frequency).
    #[arg(long)]
    sync_speed: Option<f64>,
    /// Supply frequency [Hz].
    #[arg(long, default_value_t = 50.0)]
    frequency: f64,
    /// Rated line voltage, rms [V] (star winding).
    #[arg(long, default_value_t = 380.0)]
    voltage: f64,
    /// Breakdown torque [N·m] (or give --lambda).
    #[arg(long, conflicts_with = "lambda")]
    breakdown_torque: Option<f64>,
    /// Breakdown ratio λ = M_max / M_n.
    #[arg(long)]
    lambda: Option<f64>,
    /// Rated torque [N·m]; default P / ω_n.
    #[arg(long)]
    rated_torque: Option<f64>,
    /// Rated efficiency (0..1).
    #[arg(long, default_value_t = 0.75)]
    efficiency: f64,
    /// Rated power factor cos φ (0..1).
    #[arg(long, default_value_t = 0.70)]
    power_factor: f64,
    /// Share of the rated losses that is not copper loss (0..1).
    #[arg(long, default_value_t = 0.30)]
    non_copper_loss_share: f64,
    /// Print the result as TOML for a `[*-drive.motor]` table only.
    #[arg(long)]
    toml: bool,
}

pub fn run(a: Args) -> anyhow::Result<()> {
    let pole_pairs = match (a.pole_pairs, a.sync_speed) {
        (Some(p), _) => p,
        (None, Some(n0)) => {
            let p = 60.0 * a.frequency / n0;
            anyhow::ensure!(
                (p - p.round()).abs() < 1e-6 && p.round() >= 1.0,
                "--sync-speed {n0} rpm at {} Hz gives {p} pole pairs, not a whole number",
                a.frequency
            );
            p.round() as u32
        }
        (None, None) => 3,
    };
    let (breakdown_torque_nm, breakdown_ratio) = match (a.breakdown_torque, a.lambda) {
        (Some(m), _) => (m, 0.0),
        (None, Some(l)) => (0.0, l),
        (None, None) => (120.0, 0.0),
    };
    let cat = CatalogData {
        rated_power_w: a.rated_power,
        rated_speed_rpm: a.rated_speed,
        pole_pairs,
        frequency_hz: a.frequency,
        line_voltage_v: a.voltage,
        breakdown_torque_nm,
        breakdown_ratio,
        rated_torque_nm: a.rated_torque.unwrap_or(0.0),
        efficiency: a.efficiency,
        power_factor: a.power_factor,
        non_copper_loss_share: a.non_copper_loss_share,
    };
    let fit = fit_motor(&cat)?;
    if a.toml {
        print!("{}", toml::to_string_pretty(&fit.params)?);
        return Ok(());
    }
    let p = &fit.params;
    println!("T-circuit fit (X1 = X2', rotor referred to the stator)");
    println!("  R1   = {:.4} Ω", p.stator_resistance_ohm);
    println!("  R2'  = {:.4} Ω", p.rotor_resistance_ohm);
    println!(
        "  L1σ  = {:.5} H   (X1  = {:.4} Ω)",
        p.stator_leakage_inductance_h, fit.leakage_reactance_ohm
    );
    println!(
        "  L2σ' = {:.5} H   (X2' = {:.4} Ω)",
        p.rotor_leakage_inductance_h, fit.leakage_reactance_ohm
    );
    println!(
        "  L12  = {:.5} H   (Xm  = {:.4} Ω)",
        p.mutual_inductance_h, fit.magnetising_reactance_ohm
    );
    println!("check against the catalog:");
    println!(
        "  rated torque   {:8.3} N·m  (catalog {:.3})",
        fit.rated_torque_nm,
        cat.rated_torque()
    );
    println!(
        "  breakdown      {:8.3} N·m  (catalog {:.3}) at slip {:.4}",
        fit.breakdown_torque_nm,
        cat.breakdown_torque(),
        fit.breakdown_slip
    );
    println!(
        "  power factor   {:8.4}      (catalog {:.4})",
        fit.rated_power_factor, cat.power_factor
    );
    println!("  rated current  {:8.3} A rms", fit.rated_current_rms_a);
    println!("TOML for a [slewing-drive.motor] or [derricking-drive.motor] table:");
    print!("{}", toml::to_string_pretty(&fit.params)?);
    Ok(())
}
