//! Coupling of a motor to the crane: holding brake on the motor shaft and a gear whose loss
//! follows the direction of power flow.
//!
//! The paper writes the load-side torque as u·η·M. That is right while the motor drives the
//! load; when power flows back (generator mode) a constant η would create energy. Here
//! η_eff = η^tanh(P/P_s) with P = M_shaft·ω_m: η when motoring, 1/η when the load drives the
//! motor, smooth in between, and the gear loss (1 − η_eff)·P is never negative.

use super::params::DriveParams;

/// Gear and brake coefficients of one drive.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct DriveTrain {
    /// Gear ratio u.
    pub ratio: f64,
    /// ln η (negative).
    ln_eta: f64,
    /// 1 / P_s [1/W].
    inv_power_scale: f64,
    /// Brake capacity at the motor shaft [N·m].
    brake_torque: f64,
    /// 1 / ω_b of the brake regularisation [s/rad].
    inv_brake_speed: f64,
}

/// What the drive train passes on at one instant.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Transmitted {
    /// Generalised force on the driven coordinate (α or β) [N·m].
    pub load_torque: f64,
    /// Gear plus brake losses [W] (≥ 0).
    pub loss: f64,
}

impl DriveTrain {
    /// Coefficients from validated drive parameters.
    pub fn new(p: &DriveParams) -> Self {
        Self {
            ratio: p.gear_ratio,
            ln_eta: p.gear_efficiency.ln(),
            inv_power_scale: 1.0 / p.efficiency_power_scale_w,
            brake_torque: p.brake_torque_nm,
            inv_brake_speed: 1.0 / p.brake_speed_scale_rad_per_s,
        }
    }

    /// Motor shaft speed [rad/s] for the driven coordinate's rate.
    #[inline(always)]
    pub fn motor_speed(&self, coordinate_rate: f64) -> f64 {
        self.ratio * coordinate_rate
    }

    /// Pass the motor's electromagnetic torque `m_em` [N·m] at shaft speed `omega_m` through the
    /// brake (if engaged) and the gear.
    #[inline(always)]
    pub fn transmit(&self, m_em: f64, omega_m: f64, brake_engaged: bool) -> Transmitted {
        let (m_shaft, brake_loss) = if brake_engaged {
            let mb = self.brake_torque * (omega_m * self.inv_brake_speed).tanh();
            (m_em - mb, mb * omega_m)
        } else {
            (m_em, 0.0)
        };
        let p = m_shaft * omega_m;
        let eta_eff = (self.ln_eta * (p * self.inv_power_scale).tanh()).exp();
        Transmitted {
            load_torque: self.ratio * eta_eff * m_shaft,
            loss: brake_loss + (1.0 - eta_eff) * p,
        }
    }
}
