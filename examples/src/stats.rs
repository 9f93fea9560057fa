//! Peak and final figures of a drive over a run, as the example controllers report them.

use crane_controller_sdk::wire::{DriveState, PlantState};

/// Peaks of one drive (from the plant's published truth and measurements).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct DriveStats {
    /// Largest |i1| (peak phase current) \[A\].
    pub peak_current_a: f64,
    /// Largest |electromagnetic torque| [N·m].
    pub peak_torque_nm: f64,
    /// Largest electrical input power \[W\].
    pub peak_power_w: f64,
    /// Last encoder speed [rad/s].
    pub final_speed_rad_s: f64,
    /// Last status code.
    pub status: u32,
    /// Last fault code.
    pub fault: u32,
    /// Whether the drive ever left RUNNING after first running (a trip).
    pub tripped: bool,
    /// Lowest measured DC-link voltage \[V\] (0 before the first state).
    pub lowest_dc_link_v: f64,
    /// Largest applied stator voltage magnitude over the inverter's limit u_dc/√3 of the same
    /// state (1: on the limit).
    pub peak_voltage_to_limit: f64,
    ran: bool,
    seen: bool,
}

impl DriveStats {
    /// Take one state.
    pub fn update(&mut self, d: &DriveState) {
        self.peak_current_a = self.peak_current_a.max(d.i_alpha_a.hypot(d.i_beta_a));
        self.peak_torque_nm = self.peak_torque_nm.max(d.torque_nm.abs());
        self.peak_power_w = self.peak_power_w.max(d.power_w);
        self.final_speed_rad_s = d.encoder_speed_rad_s;
        self.lowest_dc_link_v = if self.seen {
            self.lowest_dc_link_v.min(d.dc_link_voltage_v)
        } else {
            d.dc_link_voltage_v
        };
        self.seen = true;
        if d.dc_link_voltage_v > 0.0 {
            let to_limit = d.u_alpha_v.hypot(d.u_beta_v) * 3f64.sqrt() / d.dc_link_voltage_v;
            self.peak_voltage_to_limit = self.peak_voltage_to_limit.max(to_limit);
        }
        self.status = d.status;
        self.fault = d.fault;
        let running = d.status == crane_controller_sdk::wire::plant_to_controller::status::RUNNING;
        self.tripped |= self.ran && d.fault != 0;
        self.ran |= running;
    }

    /// As a JSON object.
    pub fn json(&self) -> String {
        format!(
            "{{\"peak_current_a\":{},\"peak_torque_nm\":{},\"peak_power_w\":{},\"final_speed_rad_s\":{},\"status\":{},\"fault\":{},\"tripped\":{},\"lowest_dc_link_v\":{},\"peak_voltage_to_limit\":{}}}",
            self.peak_current_a,
            self.peak_torque_nm,
            self.peak_power_w,
            self.final_speed_rad_s,
            self.status,
            self.fault,
            self.tripped,
            self.lowest_dc_link_v,
            self.peak_voltage_to_limit
        )
    }
}

/// Both drives plus the sway.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct RunStats {
    /// Slewing drive.
    pub slewing: DriveStats,
    /// Derricking drive.
    pub derricking: DriveStats,
    /// Largest total sway angle \[rad\].
    pub peak_sway_rad: f64,
    /// Last state seen.
    pub last: PlantState,
}

impl RunStats {
    /// Take one state.
    pub fn update(&mut self, s: &PlantState) {
        self.slewing.update(&s.slewing);
        self.derricking.update(&s.derricking);
        self.peak_sway_rad = self.peak_sway_rad.max(s.crane.sway_total_rad);
        self.last = *s;
    }

    /// As a JSON object (with `extra` members appended verbatim, e.g. `"a":1`).
    pub fn json(&self, extra: &str) -> String {
        let c = &self.last.crane;
        let sep = if extra.is_empty() { "" } else { "," };
        format!(
            "{{\"sim_time_s\":{},\"slewing\":{},\"derricking\":{},\"peak_sway_rad\":{},\"final_sway_rad\":{},\"z_m\":{},\"phi_rad\":{}{sep}{extra}}}",
            self.last.sim_time_s,
            self.slewing.json(),
            self.derricking.json(),
            self.peak_sway_rad,
            c.sway_total_rad,
            c.z_m,
            c.phi_rad
        )
    }
}
