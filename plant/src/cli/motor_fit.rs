//! `crane-plant motor-fit`: T-circuit parameters (with iron and friction/windage losses) from
//! catalog data.

use crane_plant::model::identification::{fit_motor, CatalogData, Compared};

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
    /// Rated current, rms [A], compared with the fit; default P/(3·U·η·cos φ).
    #[arg(long)]
    rated_current: Option<f64>,
    /// Rated efficiency (0..1).
    #[arg(long, default_value_t = 0.75)]
    efficiency: f64,
    /// Rated power factor cos φ (0..1).
    #[arg(long, default_value_t = 0.70)]
    power_factor: f64,
    /// Share of the rated losses that is iron loss (0..1).
    #[arg(long, default_value_t = 0.20)]
    iron_loss_share: f64,
    /// Share of the rated losses that is friction and windage (0..1).
    #[arg(long, default_value_t = 0.10)]
    friction_windage_share: f64,
    /// Print the result as TOML for a `[*-drive.motor]` table only.
    #[arg(long, conflicts_with = "json")]
    toml: bool,
    /// Print the fitted parameters and the rated point (catalog, model, residual per quantity)
    /// as JSON.
    #[arg(long)]
    json: bool,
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
        iron_loss_share: a.iron_loss_share,
        friction_windage_share: a.friction_windage_share,
        rated_current_a: a.rated_current.unwrap_or(0.0),
    };
    let fit = fit_motor(&cat)?;
    if a.toml {
        print!("{}", toml::to_string_pretty(&fit.params)?);
        return Ok(());
    }
    if a.json {
        println!("{}", serde_json::to_string_pretty(&fit)?);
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
    println!(
        "  G_fe = {:.6} S   (iron loss at the terminals)",
        p.iron_loss_conductance_s
    );
    println!(
        "  k_fw = {:.4e} N·m·s²/rad²   (friction and windage)",
        p.friction_windage_nms2_per_rad2
    );
    let r = &fit.rated_point;
    let row = |name: &str, unit: &str, c: &Compared| {
        println!(
            "  {name:<18} {:>10.4} {unit:<4} catalog {:>10.4}  residual {:+.2e}",
            c.model, c.catalog, c.residual
        );
    };
    println!("check against the catalog (rated point, shaft quantities):");
    row("torque", "N·m", &r.torque_nm);
    row("current", "A", &r.current_a);
    row("efficiency", "", &r.efficiency);
    row("power factor", "", &r.power_factor);
    row("breakdown torque", "N·m", &r.breakdown_torque_nm);
    row("output power", "W", &r.output_power_w);
    let l = &fit.rated_losses_w;
    println!(
        "rated losses: stator copper {:.0} W, rotor copper {:.0} W, iron {:.0} W, friction and windage {:.0} W; breakdown slip {:.4}",
        l.stator_copper, l.rotor_copper, l.iron, l.friction_windage, fit.breakdown_slip
    );
    println!("TOML for a [slewing-drive.motor] or [derricking-drive.motor] table:");
    print!("{}", toml::to_string_pretty(&fit.params)?);
    Ok(())
}
