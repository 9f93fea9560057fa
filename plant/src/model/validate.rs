//! Parameter validation: every field in its physical range, and a step size that the explicit
//! RK4 integrator can take stably.

use super::motor::InductionMachine;
use super::params::{DriveParams, InverterModel, PlantParams};
use std::f64::consts::PI;

/// RK4 is stable for h·|λ| below ≈ 2.78 on the real axis and ≈ 2.83 on the imaginary axis; the
/// plant refuses steps above this fraction of the estimated fastest mode.
pub const STABILITY_MARGIN: f64 = 2.5;

/// Why a parameter set is refused.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum ParamError {
    /// A field is outside its physical range (or not finite).
    #[error("{field} = {value} is invalid: expected {expected}")]
    OutOfRange {
        /// Dotted TOML path of the field, e.g. `crane.load-mass-kg`.
        field: String,
        /// The value given.
        value: f64,
        /// What the field must be.
        expected: &'static str,
    },
    /// The control period is not a whole number of plant steps.
    #[error(
        "simulation.control-period-s = {control_period_s} is not an integer multiple of \
         simulation.dt-s = {dt_s}"
    )]
    ControlPeriodNotMultiple {
        /// Control period \[s\].
        control_period_s: f64,
        /// Plant step \[s\].
        dt_s: f64,
    },
    /// The switching inverter's carrier is not synchronous with the control period.
    #[error(
        "{drive}.inverter.carrier-frequency-hz = {carrier_frequency_hz} is not a whole \
         multiple of {multiple_of_hz} Hz: the control rate 1/simulation.control-period-s = \
         {control_rate_hz} Hz, or half of it with {drive}.inverter.double-update = true (the \
         switching inverter updates its duty cycles at the carrier's valleys, with double \
         update also at its peaks, synchronous with the control period)"
    )]
    CarrierNotMultiple {
        /// `slewing-drive` or `derricking-drive`.
        drive: &'static str,
        /// Carrier frequency \[Hz\].
        carrier_frequency_hz: f64,
        /// 1 / control period \[Hz\].
        control_rate_hz: f64,
        /// What the carrier must be a multiple of: the control rate, half of it with double
        /// update \[Hz\].
        multiple_of_hz: f64,
    },
    /// The step is too large for the fastest mode of the model.
    #[error(
        "simulation.dt-s = {dt_s} is above the RK4 stability limit ≈ {max_stable_dt_s:.3e} s \
         set by {limited_by}"
    )]
    StepTooLarge {
        /// Plant step \[s\].
        dt_s: f64,
        /// Largest stable step estimated \[s\].
        max_stable_dt_s: f64,
        /// The mode that limits it.
        limited_by: String,
    },
}

/// Largest magnitude of any parameter: far beyond any physical quantity of these cranes (tests
/// hold a part still with an inertia of 1e16 kg·m²), well below where products of parameters
/// could overflow.
const MAGNITUDE: f64 = 1e20;

/// (low, high, low excluded, what to say).
type Range = (f64, f64, bool, &'static str);

/// Physical ranges of the parameters whose extremes would break the fixed-step loop or the
/// drive: a plant step of 0.1 µs .. 10 ms, a control period of 1 µs .. 1 s and at most 10 000
/// steps per period, low-voltage drives.
mod ranges {
    use super::Range;
    pub const DT: Range = (1e-7, 1e-2, false, "a step from 1e-7 s to 1e-2 s");
    pub const CONTROL_PERIOD: Range = (1e-6, 1.0, false, "a period from 1e-6 s to 1 s");
    pub const STEPS_PER_PERIOD: f64 = 10_000.0;
    pub const DC_LINK_V: Range = (0.0, 2000.0, true, "a voltage in (0, 2000] V");
    pub const DIODE_V: Range = (0.0, 10.0, false, "a forward voltage in [0, 10] V");
    pub const TRIP_A: Range = (0.0, 1e4, true, "a current in (0, 1e4] A");
    pub const LINE_V: Range = (0.0, 1000.0, false, "a line voltage in [0, 1000] V");
    pub const GRID_HZ: Range = (0.0, 400.0, true, "a frequency in (0, 400] Hz");
    pub const CARRIER_HZ: f64 = 1e6;
    pub const MASS_KG: Range = (0.0, 1e5, true, "a mass in (0, 1e5] kg");
}

struct Check {
    first: Option<ParamError>,
}

impl Check {
    fn field(&mut self, field: String, value: f64, ok: bool, expected: &'static str) {
        if self.first.is_none() && !(value.is_finite() && ok) {
            self.first = Some(ParamError::OutOfRange {
                field,
                value,
                expected,
            });
        }
    }
    fn positive(&mut self, prefix: &str, name: &str, value: f64) {
        self.field(
            format!("{prefix}{name}"),
            value,
            value > 0.0 && value <= MAGNITUDE,
            "a finite number in (0, 1e20]",
        );
    }
    fn non_negative(&mut self, prefix: &str, name: &str, value: f64) {
        self.field(
            format!("{prefix}{name}"),
            value,
            (0.0..=MAGNITUDE).contains(&value),
            "a finite number in [0, 1e20]",
        );
    }
    /// A value in a physical range `lo..=hi` (`lo` excluded when `open_low`).
    fn within(&mut self, prefix: &str, name: &str, value: f64, range: Range) {
        let (lo, hi, open_low, expected) = range;
        let above = if open_low { value > lo } else { value >= lo };
        self.field(
            format!("{prefix}{name}"),
            value,
            above && value <= hi,
            expected,
        );
    }
}

fn check_drive(c: &mut Check, prefix: &str, d: &DriveParams) {
    c.positive(prefix, "gear-ratio", d.gear_ratio);
    let eta = d.gear_efficiency;
    c.field(
        format!("{prefix}gear-efficiency"),
        eta,
        eta > 0.0 && eta <= 1.0,
        "in (0, 1]",
    );
    c.positive(
        prefix,
        "efficiency-power-scale-w",
        d.efficiency_power_scale_w,
    );
    c.non_negative(prefix, "rotor-inertia-kgm2", d.rotor_inertia_kgm2);
    c.non_negative(prefix, "brake-torque-nm", d.brake_torque_nm);
    c.positive(
        prefix,
        "brake-speed-scale-rad-per-s",
        d.brake_speed_scale_rad_per_s,
    );
    c.positive(prefix, "encoder-speed-window-s", d.encoder_speed_window_s);
    let m = &d.motor;
    let mp = format!("{prefix}motor.");
    c.field(
        format!("{mp}pole-pairs"),
        f64::from(m.pole_pairs),
        m.pole_pairs >= 1,
        "an integer >= 1",
    );
    c.positive(&mp, "stator-resistance-ohm", m.stator_resistance_ohm);
    c.non_negative(&mp, "iron-loss-conductance-s", m.iron_loss_conductance_s);
    c.non_negative(
        &mp,
        "friction-windage-nms2-per-rad2",
        m.friction_windage_nms2_per_rad2,
    );
    c.positive(&mp, "rotor-resistance-ohm", m.rotor_resistance_ohm);
    c.positive(
        &mp,
        "stator-leakage-inductance-h",
        m.stator_leakage_inductance_h,
    );
    c.positive(
        &mp,
        "rotor-leakage-inductance-h",
        m.rotor_leakage_inductance_h,
    );
    c.positive(&mp, "mutual-inductance-h", m.mutual_inductance_h);
    let ip = format!("{prefix}inverter.");
    c.within(
        &ip,
        "dc-link-voltage-v",
        d.inverter.dc_link_voltage_v,
        ranges::DC_LINK_V,
    );
    c.within(
        &ip,
        "overcurrent-trip-a",
        d.inverter.overcurrent_trip_a,
        ranges::TRIP_A,
    );
    // The semiconductors of the switching model: on-state drops and switching energies.
    for (name, v) in [
        ("switch-threshold-v", d.inverter.switch_threshold_v),
        ("switch-resistance-ohm", d.inverter.switch_resistance_ohm),
        ("diode-resistance-ohm", d.inverter.diode_resistance_ohm),
        ("turn-on-energy-j", d.inverter.turn_on_energy_j),
        ("turn-off-energy-j", d.inverter.turn_off_energy_j),
        ("recovery-energy-j", d.inverter.recovery_energy_j),
    ] {
        c.field(
            format!("{ip}{name}"),
            v,
            (0.0..=10.0).contains(&v),
            "a device value in [0, 10] (V, Ω or J)",
        );
    }
    c.positive(
        &ip,
        "switching-energy-voltage-v",
        d.inverter.switching_energy_voltage_v,
    );
    c.positive(
        &ip,
        "switching-energy-current-a",
        d.inverter.switching_energy_current_a,
    );
    c.non_negative(prefix, "brake-engage-delay-s", d.brake_engage_delay_s);
    c.non_negative(prefix, "brake-release-delay-s", d.brake_release_delay_s);
    for (name, v) in [
        ("brake-engage-delay-s", d.brake_engage_delay_s),
        ("brake-release-delay-s", d.brake_release_delay_s),
    ] {
        c.field(
            format!("{prefix}{name}"),
            v,
            v <= 60.0,
            "a delay in [0, 60] s",
        );
    }
}

/// The switching inverter's carrier: in range, a whole multiple of the control rate, and a dead
/// time below a quarter of its period (the average model ignores both fields).
fn check_carrier(
    drive: &'static str,
    d: &DriveParams,
    control_period_s: f64,
) -> Result<(), ParamError> {
    let inv = &d.inverter;
    if inv.model != InverterModel::Switching {
        return Ok(());
    }
    let f = inv.carrier_frequency_hz;
    if !(f.is_finite() && f > 0.0 && f <= ranges::CARRIER_HZ) {
        return Err(ParamError::OutOfRange {
            field: format!("{drive}.inverter.carrier-frequency-hz"),
            value: f,
            expected: "a carrier frequency in (0, 1e6] Hz",
        });
    }
    // Update instants per control period: valleys (and peaks with double update).
    let updates = if inv.double_update { 2.0 } else { 1.0 };
    let n = updates * f * control_period_s;
    if n.round() < 1.0 || (n - n.round()).abs() > 1e-9 * n {
        return Err(ParamError::CarrierNotMultiple {
            drive,
            carrier_frequency_hz: f,
            control_rate_hz: 1.0 / control_period_s,
            multiple_of_hz: 1.0 / (updates * control_period_s),
        });
    }
    let td = inv.dead_time_s;
    let quarter = 0.25 / f;
    if !(td.is_finite() && td >= 0.0 && td <= quarter) {
        return Err(ParamError::OutOfRange {
            field: format!("{drive}.inverter.dead-time-s"),
            value: td,
            expected:
                "a dead time from 0 to a quarter of the carrier period (1/carrier-frequency-hz)",
        });
    }
    Ok(())
}

/// The DC link: positive components, and trip and chopper levels in the order
/// under-voltage < nominal < chopper off ≤ chopper on < over-voltage.
fn check_dc_link(c: &mut Check, p: &PlantParams) {
    let l = &p.dc_link;
    let lp = "dc-link.";
    c.positive(lp, "capacitance-f", l.capacitance_f);
    c.positive(lp, "line-inductance-h", l.line_inductance_h);
    c.non_negative(lp, "line-resistance-ohm", l.line_resistance_ohm);
    c.within(
        lp,
        "diode-forward-voltage-v",
        l.diode_forward_voltage_v,
        ranges::DIODE_V,
    );
    c.positive(lp, "chopper-resistance-ohm", l.chopper_resistance_ohm);
    let nominal = p
        .slewing_drive
        .inverter
        .dc_link_voltage_v
        .max(p.derricking_drive.inverter.dc_link_voltage_v);
    let lowest = p
        .slewing_drive
        .inverter
        .dc_link_voltage_v
        .min(p.derricking_drive.inverter.dc_link_voltage_v);
    let uv = l.undervoltage_trip_v;
    c.field(
        format!("{lp}undervoltage-trip-v"),
        uv,
        uv >= 0.0 && uv < lowest,
        "at least 0 and below the inverters' dc-link-voltage-v",
    );
    c.field(
        format!("{lp}chopper-off-v"),
        l.chopper_off_v,
        l.chopper_off_v > nominal,
        "above the inverters' dc-link-voltage-v",
    );
    c.field(
        format!("{lp}chopper-on-v"),
        l.chopper_on_v,
        l.chopper_on_v >= l.chopper_off_v,
        "at least chopper-off-v (the hysteresis band)",
    );
    c.field(
        format!("{lp}overvoltage-trip-v"),
        l.overvoltage_trip_v,
        l.overvoltage_trip_v > l.chopper_on_v && l.overvoltage_trip_v <= ranges::DC_LINK_V.1,
        "above chopper-on-v and at most 2000 V",
    );
}

/// Check ranges, the control period and the step's stability.
pub fn validate(p: &PlantParams) -> Result<(), ParamError> {
    let mut c = Check { first: None };
    let s = &p.simulation;
    c.within("simulation.", "dt-s", s.dt_s, ranges::DT);
    c.within(
        "simulation.",
        "control-period-s",
        s.control_period_s,
        ranges::CONTROL_PERIOD,
    );
    let k = &p.crane;
    let cp = "crane.";
    c.within(cp, "load-mass-kg", k.load_mass_kg, ranges::MASS_KG);
    c.positive(cp, "trolley-mass-kg", k.trolley_mass_kg);
    c.positive(
        cp,
        "slewing-drive-inertia-kgm2",
        k.slewing_drive_inertia_kgm2,
    );
    c.positive(cp, "slewing-part-inertia-kgm2", k.slewing_part_inertia_kgm2);
    c.positive(
        cp,
        "derricking-drive-inertia-kgm2",
        k.derricking_drive_inertia_kgm2,
    );
    c.non_negative(
        cp,
        "slewing-stiffness-nm-per-rad",
        k.slewing_stiffness_nm_per_rad,
    );
    c.non_negative(
        cp,
        "slewing-damping-nms-per-rad",
        k.slewing_damping_nms_per_rad,
    );
    c.non_negative(cp, "rope-stiffness-n-per-m", k.rope_stiffness_n_per_m);
    c.non_negative(cp, "rope-damping-ns-per-m", k.rope_damping_ns_per_m);
    c.positive(cp, "drum-radius-m", k.drum_radius_m);
    c.positive(cp, "suspension-length-m", k.suspension_length_m);
    c.non_negative(cp, "gravity-m-per-s2", k.gravity_m_per_s2);
    c.positive(cp, "initial-outreach-m", k.initial_outreach_m);
    c.positive(cp, "trolley-min-outreach-m", k.trolley_min_outreach_m);
    c.field(
        format!("{cp}trolley-max-outreach-m"),
        k.trolley_max_outreach_m,
        k.trolley_max_outreach_m > k.trolley_min_outreach_m,
        "above trolley-min-outreach-m",
    );
    c.field(
        format!("{cp}initial-outreach-m"),
        k.initial_outreach_m,
        (k.trolley_min_outreach_m..=k.trolley_max_outreach_m).contains(&k.initial_outreach_m),
        "between the trolley's travel limits",
    );
    let r = &p.resistance;
    c.non_negative("resistance.", "slewing-torque-nm", r.slewing_torque_nm);
    c.positive(
        "resistance.",
        "slewing-speed-scale-rad-per-s",
        r.slewing_speed_scale_rad_per_s,
    );
    c.non_negative("resistance.", "trolley-force-n", r.trolley_force_n);
    c.positive(
        "resistance.",
        "trolley-speed-scale-m-per-s",
        r.trolley_speed_scale_m_per_s,
    );
    check_drive(&mut c, "slewing-drive.", &p.slewing_drive);
    check_drive(&mut c, "derricking-drive.", &p.derricking_drive);
    for (name, d, total) in [
        (
            "slewing-drive.",
            &p.slewing_drive,
            k.slewing_drive_inertia_kgm2,
        ),
        (
            "derricking-drive.",
            &p.derricking_drive,
            k.derricking_drive_inertia_kgm2,
        ),
    ] {
        // The rotor is part of the lumped drive inertia: the mechanism keeps a positive share.
        let reduced = d.gear_ratio * d.gear_ratio * d.rotor_inertia_kgm2;
        c.field(
            format!("{name}rotor-inertia-kgm2"),
            d.rotor_inertia_kgm2,
            reduced < total,
            "u²·J_r below the crane's drive inertia I1 (slewing) or I3 (derricking)",
        );
    }
    check_dc_link(&mut c, p);
    let g = &p.grid;
    c.within("grid.", "line-voltage-v", g.line_voltage_v, ranges::LINE_V);
    c.within("grid.", "frequency-hz", g.frequency_hz, ranges::GRID_HZ);
    for (name, v) in [
        ("grid.slewing-direction", g.slewing_direction),
        ("grid.derricking-direction", g.derricking_direction),
    ] {
        c.field(name.into(), v, v == 1.0 || v == -1.0, "+1 or -1");
    }
    if let Some(e) = c.first {
        return Err(e);
    }
    let n = s.control_period_s / s.dt_s;
    if n.round() > ranges::STEPS_PER_PERIOD {
        return Err(ParamError::OutOfRange {
            field: "simulation.control-period-s".into(),
            value: s.control_period_s,
            expected: "at most 10 000 plant steps (simulation.dt-s) per control period",
        });
    }
    if (n - n.round()).abs() > 1e-9 * n || n.round() < 1.0 {
        return Err(ParamError::ControlPeriodNotMultiple {
            control_period_s: s.control_period_s,
            dt_s: s.dt_s,
        });
    }
    for (name, d) in [
        ("slewing-drive", &p.slewing_drive),
        ("derricking-drive", &p.derricking_drive),
    ] {
        check_carrier(name, d, s.control_period_s)?;
        let periods = d.encoder_speed_window_s / s.control_period_s;
        if (periods - periods.round()).abs() > 1e-6 * periods
            || !(1.0..=(super::sensors::MAX_WINDOW - 1) as f64).contains(&periods.round())
        {
            return Err(ParamError::OutOfRange {
                field: format!("{name}.encoder-speed-window-s"),
                value: d.encoder_speed_window_s,
                expected: "1 to 63 whole control periods",
            });
        }
    }
    let (rate, limited_by) = fastest_mode(p);
    let max_stable_dt_s = STABILITY_MARGIN / rate;
    if s.dt_s > max_stable_dt_s {
        return Err(ParamError::StepTooLarge {
            dt_s: s.dt_s,
            max_stable_dt_s,
            limited_by,
        });
    }
    Ok(())
}

/// Estimated magnitude [1/s] of the fastest eigenvalue of the linearised model and its name.
/// A conservative bound per subsystem, not an exact eigen-analysis.
pub fn fastest_mode(p: &PlantParams) -> (f64, String) {
    let k = &p.crane;
    let r = &p.resistance;
    let mut modes: Vec<(f64, String)> = Vec::new();
    for (name, d, inertia) in [
        ("slewing", &p.slewing_drive, k.slewing_drive_inertia_kgm2),
        (
            "derricking",
            &p.derricking_drive,
            k.derricking_drive_inertia_kgm2,
        ),
    ] {
        let m = InductionMachine::new(&d.motor);
        let electrical = (m.r1 + m.kr * m.kr * m.r2) / m.sigma_l1
            + m.r2 / m.l2
            + m.p * 2.0 * PI * p.grid.frequency_hz.max(100.0);
        modes.push((electrical, format!("the {name} motor's stator transient")));
        // Peak torque at standstill for the gear-efficiency and brake regularisations.
        let (breakdown, _) = m.breakdown(p.grid.amplitude() / 2f64.sqrt(), p.grid.omega());
        let m_peak = 3.0 * breakdown.max(d.brake_torque_nm);
        let eta = d.gear_efficiency;
        let u2 = d.gear_ratio * d.gear_ratio;
        let gear = u2 * m_peak * m_peak * (-eta.ln()) / (eta * d.efficiency_power_scale_w);
        let brake = u2 * d.brake_torque_nm / (eta * d.brake_speed_scale_rad_per_s);
        modes.push((
            gear / inertia,
            format!("the {name} gear efficiency regularisation"),
        ));
        modes.push((brake / inertia, format!("the {name} brake regularisation")));
    }
    let l = &p.dc_link;
    let (l_d, c_link) = (2.0 * l.line_inductance_h, l.capacitance_f);
    let r_d = 2.0 * l.line_resistance_ohm + 3.0 * p.grid.omega() * l.line_inductance_h / PI;
    modes.push((
        (1.0 / (l_d * c_link)).sqrt() + r_d / l_d,
        "the DC link's rectifier inductance and capacitor".into(),
    ));
    modes.push((
        1.0 / (l.chopper_resistance_ohm * c_link),
        "the DC link's chopper resistor and capacitor".into(),
    ));
    let m3 = k.trolley_mass_kg;
    let rr = k.drum_radius_m * k.drum_radius_m;
    let trolley = (r.trolley_force_n / r.trolley_speed_scale_m_per_s + k.rope_damping_ns_per_m)
        / m3
        + k.rope_damping_ns_per_m * rr / k.derricking_drive_inertia_kgm2;
    modes.push((trolley, "the trolley resistance and rope damping".into()));
    let slew = (r.slewing_torque_nm / r.slewing_speed_scale_rad_per_s
        + k.slewing_damping_nms_per_rad)
        / k.slewing_part_inertia_kgm2
        + k.slewing_damping_nms_per_rad / k.slewing_drive_inertia_kgm2;
    modes.push((slew, "the slewing resistance and drive damping".into()));
    let rope =
        (k.rope_stiffness_n_per_m * (1.0 / m3 + rr / k.derricking_drive_inertia_kgm2)).sqrt();
    modes.push((rope, "the rope elasticity".into()));
    let tower = (k.slewing_stiffness_nm_per_rad
        * (1.0 / k.slewing_drive_inertia_kgm2 + 1.0 / k.slewing_part_inertia_kgm2))
        .sqrt();
    modes.push((tower, "the slewing drive elasticity".into()));
    let pendulum =
        (k.gravity_m_per_s2 / k.suspension_length_m * (1.0 + k.load_mass_kg / m3)).sqrt();
    modes.push((pendulum, "the load pendulum".into()));
    modes
        .into_iter()
        .max_by(|a, b| a.0.total_cmp(&b.0))
        .expect("modes is not empty")
}
