//! Plant parameters: the paper's crane and the identified motors as defaults, every field
//! overridable from TOML (kebab-case keys with the unit in the name).

pub use super::dc_link::DcLinkParams;
use super::identification::default_motor;
use super::motor::MotorParams;
use serde::{Deserialize, Serialize};

/// Everything that defines a plant run.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields, rename_all = "kebab-case")]
pub struct PlantParams {
    /// Step sizes.
    pub simulation: SimulationParams,
    /// Mechanical parameters of the crane (paper, Fig. 1).
    pub crane: CraneParams,
    /// Slewing resistance M2 and trolley travel resistance W.
    pub resistance: ResistanceParams,
    /// Slewing drive: motor, gear, brake, inverter.
    pub slewing_drive: DriveParams,
    /// Derricking (trolley) drive: motor, gear, brake, inverter.
    pub derricking_drive: DriveParams,
    /// Built-in grid source used by `simulate` (direct-on-line start).
    pub grid: GridParams,
    /// DC links of the inverters: capacitor, rectifier, brake chopper, voltage trips.
    pub dc_link: DcLinkParams,
}

/// Fixed-step settings.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields, rename_all = "kebab-case")]
pub struct SimulationParams {
    /// Plant integration step \[s\] (RK4).
    pub dt_s: f64,
    /// Control period \[s\]: voltage commands are sampled and held (zero-order hold) over it.
    /// Must be an integer multiple of `dt-s`.
    pub control_period_s: f64,
}

impl Default for SimulationParams {
    fn default() -> Self {
        Self {
            dt_s: 50e-6,
            control_period_s: 100e-6,
        }
    }
}

impl SimulationParams {
    /// Plant steps per control period (valid after validation).
    pub fn steps_per_period(&self) -> u32 {
        (self.control_period_s / self.dt_s).round() as u32
    }

    /// Plant steps in a duration \[s\] (rounded to the nearest step).
    pub fn steps_for(&self, duration_s: f64) -> u64 {
        (duration_s / self.dt_s).round() as u64
    }
}

/// Crane mechanics (paper, "Dynamical analysis"; derricking ratio named u3, η3 here).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields, rename_all = "kebab-case")]
pub struct CraneParams {
    /// Load mass m \[kg\].
    pub load_mass_kg: f64,
    /// Trolley mass m3 \[kg\].
    pub trolley_mass_kg: f64,
    /// Slewing drive inertia reduced to the crane axis I1 [kg·m²], the paper's lumped value:
    /// includes the motor rotor (u1²·J_r, see `slewing-drive.rotor-inertia-kgm2`).
    pub slewing_drive_inertia_kgm2: f64,
    /// Slewing part (tower top + jib) inertia I2 [kg·m²].
    pub slewing_part_inertia_kgm2: f64,
    /// Derricking drive inertia reduced to the drum I3 [kg·m²], the paper's lumped value:
    /// includes the motor rotor (u3²·J_r, see `derricking-drive.rotor-inertia-kgm2`).
    pub derricking_drive_inertia_kgm2: f64,
    /// Torsional stiffness of the slewing drive reduced to the crane axis C1 [N·m/rad].
    pub slewing_stiffness_nm_per_rad: f64,
    /// Torsional damping of the slewing drive b1 [N·m·s/rad].
    pub slewing_damping_nms_per_rad: f64,
    /// Derricking rope stiffness C3 [N/m].
    pub rope_stiffness_n_per_m: f64,
    /// Derricking rope damping b3 [N·s/m].
    pub rope_damping_ns_per_m: f64,
    /// Drum radius r \[m\].
    pub drum_radius_m: f64,
    /// Suspension (hoist rope) length H \[m\], constant.
    pub suspension_length_m: f64,
    /// Gravitational acceleration g [m/s²].
    pub gravity_m_per_s2: f64,
    /// Initial outreach x0 = z0 \[m\] (not given by the paper).
    pub initial_outreach_m: f64,
    /// Trolley travel limit switches: innermost outreach \[m\] (the derricking drive trips when
    /// the trolley moves beyond it).
    pub trolley_min_outreach_m: f64,
    /// Outermost outreach \[m\].
    pub trolley_max_outreach_m: f64,
}

impl Default for CraneParams {
    fn default() -> Self {
        Self {
            load_mass_kg: 5000.0,
            trolley_mass_kg: 300.0,
            slewing_drive_inertia_kgm2: 168_346.0,
            slewing_part_inertia_kgm2: 5.5e6,
            derricking_drive_inertia_kgm2: 30.0,
            slewing_stiffness_nm_per_rad: 3.28e6,
            slewing_damping_nms_per_rad: 1.25e5,
            rope_stiffness_n_per_m: 1.36e5,
            rope_damping_ns_per_m: 2.5e4,
            drum_radius_m: 0.15,
            suspension_length_m: 10.0,
            gravity_m_per_s2: 9.81,
            initial_outreach_m: 15.0,
            trolley_min_outreach_m: 2.5,
            trolley_max_outreach_m: 60.0,
        }
    }
}

/// Resistances of slewing and trolley travel: Coulomb friction, regularised as
/// `F = F0·tanh(v / v_s)` (see `docs/model.md`).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields, rename_all = "kebab-case")]
pub struct ResistanceParams {
    /// Slewing resistance torque M2 [N·m] at the crane axis.
    pub slewing_torque_nm: f64,
    /// Speed scale of the slewing friction regularisation [rad/s].
    pub slewing_speed_scale_rad_per_s: f64,
    /// Trolley travel resistance W \[N\].
    pub trolley_force_n: f64,
    /// Speed scale of the trolley friction regularisation [m/s].
    pub trolley_speed_scale_m_per_s: f64,
}

impl Default for ResistanceParams {
    fn default() -> Self {
        Self {
            slewing_torque_nm: 20_100.0,
            slewing_speed_scale_rad_per_s: 1e-3,
            trolley_force_n: 5500.0,
            trolley_speed_scale_m_per_s: 2e-3,
        }
    }
}

/// One drive: induction motor, gear, holding brake and inverter.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields, rename_all = "kebab-case")]
pub struct DriveParams {
    /// Gear ratio u (motor speed / load-side speed).
    pub gear_ratio: f64,
    /// Gear efficiency η, applied in the direction of power flow to the torque the gear
    /// transmits (not to the torque that accelerates the rotor).
    pub gear_efficiency: f64,
    /// Motor rotor inertia on the motor shaft, in front of the gear, J_r [kg·m²] (MTH 112-6:
    /// 0.0687, paper). It is part of the crane's lumped drive inertia (I1 or I3); the mechanism
    /// behind the gear has I − u²·J_r. 0 puts all of I behind the gear, as the paper does.
    pub rotor_inertia_kgm2: f64,
    /// Power scale \[W\] over which the efficiency switches between η (motoring) and 1/η
    /// (power flowing back): e = (1 + a·s)/(1 − a·s), a = (η − 1)/(η + 1), s = tanh(P/P_s).
    pub efficiency_power_scale_w: f64,
    /// Holding brake torque capacity at the motor shaft [N·m].
    pub brake_torque_nm: f64,
    /// Speed scale of the brake's friction regularisation, at the motor shaft [rad/s].
    pub brake_speed_scale_rad_per_s: f64,
    /// Delay from the inverter stopping (switched off or tripped) to the brake holding \[s\].
    pub brake_engage_delay_s: f64,
    /// Delay from the inverter running to the brake open \[s\] (the drive runs against the
    /// closed brake meanwhile).
    pub brake_release_delay_s: f64,
    /// Encoder counts per motor revolution after quadrature (0 = ideal, no quantisation).
    pub encoder_counts_per_rev: u32,
    /// Window of the encoder's speed estimate \[s\] (a whole number of control periods).
    pub encoder_speed_window_s: f64,
    /// Induction motor circuit parameters (default: MTH 112-6 fitted from catalog data).
    pub motor: MotorParams,
    /// Inverter stage.
    pub inverter: InverterParams,
}

impl DriveParams {
    /// The slewing drive of the paper (u1 = 1429, η1 = 0.8).
    pub fn slewing() -> Self {
        Self {
            gear_ratio: 1429.0,
            gear_efficiency: 0.8,
            ..Self::derricking()
        }
    }

    /// The derricking drive of the paper (u3 = 17, η3 = 0.71).
    pub fn derricking() -> Self {
        Self {
            gear_ratio: 17.0,
            gear_efficiency: 0.71,
            rotor_inertia_kgm2: 0.0687,
            efficiency_power_scale_w: 45.0,
            brake_torque_nm: 95.0,
            brake_speed_scale_rad_per_s: 0.1,
            brake_engage_delay_s: 0.2,
            brake_release_delay_s: 0.1,
            encoder_counts_per_rev: 8192,
            encoder_speed_window_s: 1e-3,
            motor: default_motor(),
            inverter: InverterParams::default(),
        }
    }
}

impl Default for DriveParams {
    fn default() -> Self {
        Self::derricking()
    }
}

/// Which inverter model a drive has.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum InverterModel {
    /// Average-value model: the commanded voltage, limited, is applied continuously.
    #[default]
    Average,
    /// Switching two-level inverter: symmetric triangular carrier, dead time, exact edges.
    Switching,
}

/// Inverter stage (average-value or switching, `model`).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields, rename_all = "kebab-case")]
pub struct InverterParams {
    /// Inverter model: "average" (the commanded voltage, limited, applied continuously) or
    /// "switching" (two-level PWM with a symmetric triangular carrier and dead time).
    pub model: InverterModel,
    /// Switching model: carrier frequency f_c \[Hz\]; a whole multiple of the control rate
    /// 1/control-period-s (one duty-cycle update per carrier period, the first at the control
    /// boundary). Unused by the average model.
    pub carrier_frequency_hz: f64,
    /// Switching model: dead time t_d per switching edge \[s\] (on-delay of the switch turning on;
    /// the leg follows the freewheeling diode of the phase current meanwhile). 0..T_c/4.
    pub dead_time_s: f64,
    /// Switching model: update the duty cycles at the carrier's peak as well as at its valley
    /// (the reference is sampled twice per carrier period, the currents too). The carrier
    /// may then also be a whole multiple of half the control rate (a carrier period of two
    /// control periods: one update per control period, alternately at valley and peak).
    pub double_update: bool,
    /// Nominal DC-link voltage \[V\]: the rectifier's no-load output and the link's initial
    /// voltage. The stator voltage vector is limited to |u| ≤ u_dc/√3 of the actual link
    /// voltage (linear space-vector modulation).
    pub dc_link_voltage_v: f64,
    /// Apply each command one control period late (models a controller's computation delay).
    pub one_period_delay: bool,
    /// Over-current trip level: peak phase current |i1| \[A\] (latched fault). The default lets
    /// the paper's direct-on-line inrush through.
    pub overcurrent_trip_a: f64,
    /// Switching model: on-state threshold voltage V_T0 of a conducting switch (IGBT) \[V\]; its
    /// drop is V_T0 + r_T·|i|. The freewheeling diodes drop `dc-link.diode-forward-voltage-v`
    /// + r_D·|i| whenever they conduct (dead time or reverse current). 0 for an ideal switch.
    pub switch_threshold_v: f64,
    /// Switching model: on-state slope resistance r_T of a conducting switch \[Ω\].
    pub switch_resistance_ohm: f64,
    /// Switching model: slope resistance r_D of a conducting freewheeling diode \[Ω\].
    pub diode_resistance_ohm: f64,
    /// Switching model: turn-on energy E_on of a switch \[J\] at `switching-energy-voltage-v` and
    /// `switching-energy-current-a` (scaled linearly in link voltage and current), booked at
    /// every hard turn-on and taken from the DC link.
    pub turn_on_energy_j: f64,
    /// Switching model: turn-off energy E_off of a switch \[J\] at the reference point.
    pub turn_off_energy_j: f64,
    /// Switching model: reverse-recovery energy E_rr of the diode a turning-on switch takes the
    /// current from \[J\] at the reference point.
    pub recovery_energy_j: f64,
    /// Reference link voltage of the switching energies \[V\] (the datasheet's test voltage).
    pub switching_energy_voltage_v: f64,
    /// Reference current of the switching energies \[A\] (the datasheet's test current).
    pub switching_energy_current_a: f64,
}

impl Default for InverterParams {
    fn default() -> Self {
        Self {
            model: InverterModel::Average,
            carrier_frequency_hz: 10e3,
            dead_time_s: 2e-6,
            double_update: false,
            dc_link_voltage_v: 560.0,
            one_period_delay: false,
            overcurrent_trip_a: 120.0,
            // Magnitudes of a 1200 V, 25 A class IGBT module hot (125–150 °C; no particular
            // part): V_CE = 2.25 V and a diode 1.75 V at 25 A; docs/model.md §7.6.
            switch_threshold_v: 0.75,
            switch_resistance_ohm: 0.06,
            diode_resistance_ohm: 0.03,
            turn_on_energy_j: 2.2e-3,
            turn_off_energy_j: 2.2e-3,
            recovery_energy_j: 1.4e-3,
            switching_energy_voltage_v: 600.0,
            switching_energy_current_a: 25.0,
        }
    }
}

impl InverterParams {
    /// Largest stator voltage vector magnitude the inverter can apply at the nominal link
    /// voltage \[V\].
    pub fn voltage_limit(&self) -> f64 {
        self.dc_link_voltage_v / 3f64.sqrt()
    }
}

/// The grid source of the direct-on-line start: u_α = U_m cos ωt, u_β = ±U_m sin ωt.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields, rename_all = "kebab-case")]
pub struct GridParams {
    /// Line-to-line voltage, rms \[V\] (star winding: U_m = √2·U_line/√3).
    pub line_voltage_v: f64,
    /// Frequency \[Hz\].
    pub frequency_hz: f64,
    /// Phase sequence of the slewing motor: +1 or −1 (−1 reverses the motor).
    pub slewing_direction: f64,
    /// Phase sequence of the derricking motor: +1 (trolley outward) or −1 (inward).
    pub derricking_direction: f64,
}

impl Default for GridParams {
    fn default() -> Self {
        Self {
            line_voltage_v: 380.0,
            frequency_hz: 50.0,
            slewing_direction: 1.0,
            derricking_direction: 1.0,
        }
    }
}

impl GridParams {
    /// Phase voltage amplitude U_m \[V\].
    pub fn amplitude(&self) -> f64 {
        // √(2/3)·U_LL: the same f64 expression as the SDK's `blocks::grid::phase_amplitude`.
        self.line_voltage_v * (2.0f64 / 3.0).sqrt()
    }

    /// Angular frequency ω1 [rad/s].
    pub fn omega(&self) -> f64 {
        2.0 * std::f64::consts::PI * self.frequency_hz
    }
}

impl PlantParams {
    /// The parameters of one drive.
    pub fn drive(&self, d: super::state::DriveId) -> &DriveParams {
        match d {
            super::state::DriveId::Slewing => &self.slewing_drive,
            super::state::DriveId::Derricking => &self.derricking_drive,
        }
    }
}

impl Default for PlantParams {
    /// The paper's crane with the identified MTH 112-6 motors (the built-in defaults).
    fn default() -> Self {
        Self {
            simulation: SimulationParams::default(),
            crane: CraneParams::default(),
            resistance: ResistanceParams::default(),
            slewing_drive: DriveParams::slewing(),
            derricking_drive: DriveParams::derricking(),
            grid: GridParams::default(),
            dc_link: DcLinkParams::default(),
        }
    }
}
