//! Coupling of a motor to the crane: rotor inertia on the motor shaft, holding brake on the
//! motor shaft and a gear whose loss follows the direction of power flow.
//!
//! ```text
//! rotor (motor side):     J_r·ω̇_m = M_em − M_b − M_g          ω_m = u·ċ
//! mechanism (load side):  I_m·c̈   = u·e·M_g + f_c               I = I_m + u²·J_r
//! ```
//! with c the driven coordinate (α or β), M_g the torque the gear takes from the motor shaft,
//! f_c every other generalised force on c (the drive elasticity) and I the paper's lumped
//! inertia (I1 or I3). The paper writes u·η·M for the whole motor torque; here the efficiency
//! applies only to the torque the gear transmits, not to the torque that accelerates the rotor
//! (`docs/model.md`, "Rotor inertia on the motor shaft").
//!
//! Gear efficiency: e = (1 + a·s)/(1 − a·s), a = (η − 1)/(η + 1), s = tanh(P₀/P_s), where P₀ is
//! the power the gear would pass losslessly. e = η when the motor drives the load (s → 1),
//! 1/η when the load drives the motor (s → −1), smooth in between; the gear loss (1 − e)·M_g·ω_m
//! has the sign of s·P₀ and is never negative. Eliminating the gear torque gives the closed form
//! ```text
//! N = (M_em − M_b)·I_m − J_r·u·f_c,  M_g = N/(I_m + e·u²·J_r),  P₀ = N·ω_m/I
//! Q_c = u·(M_em − M_b) − u·(1 − e)·M_g          (generalised drive force on c, mass I)
//! ```
//! (1 − e)·M_g = −2·a·s·N / (I_m·(1 − a·s) + u²·J_r·(1 + a·s)): one division, no exp.

use super::mechanics::saturating_tanh;
use super::params::DriveParams;

/// Rotor, gear and brake coefficients of one drive.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct DriveTrain {
    /// Gear ratio u.
    pub ratio: f64,
    /// Rotor inertia on the motor shaft J_r [kg·m²].
    pub rotor_inertia: f64,
    /// Rotor inertia reduced to the driven coordinate u²·J_r [kg·m²].
    reduced_rotor: f64,
    /// Mechanism inertia behind the gear I_m = I − u²·J_r [kg·m²].
    mechanism_inertia: f64,
    /// J_r·u [kg·m²], precomputed (the product the expression forms first).
    rotor_inertia_ratio: f64,
    /// 1 / I [1/(kg·m²)].
    inv_total_inertia: f64,
    /// a = (η − 1)/(η + 1) of the efficiency regularisation (≤ 0).
    eff_a: f64,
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
    /// Generalised drive force on the driven coordinate (α or β) [N·m], acting on the lumped
    /// inertia I = I_m + u²·J_r.
    pub load_torque: f64,
    /// Gear loss \[W\] (≥ 0).
    pub gear_loss: f64,
    /// Holding brake loss \[W\] (≥ 0).
    pub brake_loss: f64,
}

impl DriveTrain {
    /// Coefficients from validated drive parameters and the lumped inertia `total_inertia` of
    /// the driven coordinate (I1 or I3, rotor included) [kg·m²].
    pub fn new(p: &DriveParams, total_inertia: f64) -> Self {
        let eta = p.gear_efficiency;
        let reduced_rotor = p.gear_ratio * p.gear_ratio * p.rotor_inertia_kgm2;
        Self {
            ratio: p.gear_ratio,
            rotor_inertia: p.rotor_inertia_kgm2,
            reduced_rotor,
            mechanism_inertia: total_inertia - reduced_rotor,
            rotor_inertia_ratio: p.rotor_inertia_kgm2 * p.gear_ratio,
            inv_total_inertia: 1.0 / total_inertia,
            eff_a: (eta - 1.0) / (eta + 1.0),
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
    /// brake (if engaged) and the gear, with `f_c` the other generalised forces on the driven
    /// coordinate [N·m].
    #[inline(always)]
    pub fn transmit(&self, m_em: f64, omega_m: f64, brake_engaged: bool, f_c: f64) -> Transmitted {
        let (m_shaft, brake_loss) = if brake_engaged {
            let mb = self.brake_torque * saturating_tanh(omega_m * self.inv_brake_speed);
            (m_em - mb, mb * omega_m)
        } else {
            (m_em, 0.0)
        };
        let n = m_shaft * self.mechanism_inertia - self.rotor_inertia_ratio * f_c;
        let s = saturating_tanh(n * omega_m * self.inv_total_inertia * self.inv_power_scale);
        let as_ = self.eff_a * s;
        let den = self.mechanism_inertia * (1.0 - as_) + self.reduced_rotor * (1.0 + as_);
        // (1 − e)·M_g: the share of the gear torque lost in the gear [N·m at the motor shaft].
        let lost = -2.0 * as_ * n / den;
        Transmitted {
            load_torque: self.ratio * (m_shaft - lost),
            gear_loss: lost * omega_m,
            brake_loss,
        }
    }

    /// Gear efficiency e for a gear power P₀ \[W\] (η motoring, 1/η back-driven).
    pub fn efficiency(&self, power_w: f64) -> f64 {
        let as_ = self.eff_a * (power_w * self.inv_power_scale).tanh();
        (1.0 + as_) / (1.0 - as_)
    }

    /// Mechanism inertia behind the gear I_m [kg·m²].
    pub fn mechanism_inertia(&self) -> f64 {
        self.mechanism_inertia
    }
}

#[cfg(test)]
mod tests {
    //! The gear's holding band, from the equations of a single drive: motor torque M held
    //! constant, a load torque T opposing it on the mechanism. Analytically the drive holds for
    //! u·η·M < T < u·M/η; below it is driven forward with c̈ = (u·η·M − T)/(I_m + η·u²·J_r),
    //! above it is back-driven with c̈ = (u·M/η − T)/(I_m + u²·J_r/η).
    use super::*;

    fn train() -> DriveTrain {
        let p = DriveParams::slewing(); // u = 1429, η = 0.8, J_r = 0.0687
        DriveTrain::new(&p, 168_346.0)
    }

    /// Coordinate rate after `t` seconds from rest under motor torque `m` and load torque
    /// `t_load` (RK4 on the one-DOF drive), and the mean acceleration over the last second.
    fn run(m: f64, t_load: f64, t: f64) -> (f64, f64) {
        let d = train();
        let inertia = d.mechanism_inertia + d.reduced_rotor;
        let acc = |v: f64| {
            let f_c = -t_load;
            let q = d.transmit(m, d.motor_speed(v), false, f_c).load_torque;
            (q + f_c) / inertia
        };
        let h = 1e-3;
        let (mut v, mut v_1s) = (0.0, 0.0);
        let n = (t / h) as usize;
        for k in 0..n {
            if k + 1000 == n {
                v_1s = v;
            }
            let k1 = acc(v);
            let k2 = acc(v + 0.5 * h * k1);
            let k3 = acc(v + 0.5 * h * k2);
            let k4 = acc(v + h * k3);
            v += h / 6.0 * (k1 + 2.0 * (k2 + k3) + k4);
        }
        (v, v - v_1s)
    }

    #[test]
    fn gear_holds_inside_the_band_and_moves_outside_it() {
        let d = train();
        let (u, eta, m) = (1429.0, 0.8, 40.0);
        let (lo, hi) = (u * eta * m, u * m / eta);
        let i_m = d.mechanism_inertia;
        let jr = d.reduced_rotor;
        // Creep bound: the regularisation lets the drive creep at |P₀| ≲ P_s·atanh(…), i.e.
        // motor speeds of the order P_s/M = 45/40 rad/s; a slewing speed is 95 rad/s.
        let creep = 3.0 * 45.0 / m / u;
        for frac in [0.02, 0.5, 0.98] {
            let t = lo + frac * (hi - lo);
            let (v, _) = run(m, t, 5.0);
            assert!(v.abs() < creep, "T = {t:.0} inside the band: rate {v:e}");
        }
        // Below the band: driven forward at efficiency η (rotor accelerated without gear loss).
        let t = 0.9 * lo;
        let (_, a) = run(m, t, 3.0);
        let analytic = (u * eta * m - t) / (i_m + eta * jr);
        assert!((a / analytic - 1.0).abs() < 1e-3, "{a} vs {analytic}");
        // Above the band: back-driven at efficiency η (1/η on the load side).
        let t = 1.1 * hi;
        let (v, a) = run(m, t, 3.0);
        assert!(v < 0.0);
        let analytic = (u * m / eta - t) / (i_m + jr / eta);
        assert!((a / analytic - 1.0).abs() < 1e-3, "{a} vs {analytic}");
    }

    #[test]
    fn gear_loss_is_never_negative_and_the_power_balance_closes() {
        let d = train();
        for &m in &[-80.0, -5.0, 0.0, 3.0, 60.0] {
            for &w in &[-100.0, -0.3, 0.0, 0.2, 97.0] {
                for &f in &[-2e5, -1e3, 0.0, 5e4, 3e5] {
                    for brake in [false, true] {
                        let t = d.transmit(m, w, brake, f);
                        assert!(t.gear_loss >= 0.0 && t.brake_loss >= 0.0, "{m} {w} {f}");
                        // Motor power = rotor kinetic power + power into the mechanism + losses.
                        let a = (t.load_torque + f) * d.inv_total_inertia;
                        let rotor = d.rotor_inertia * d.ratio * a * w;
                        let mech = (d.mechanism_inertia * a - f) * (w / d.ratio);
                        let bal = m * w - rotor - mech - t.gear_loss - t.brake_loss;
                        let scale = (m * w).abs() + (f * w / d.ratio).abs() + 1.0;
                        assert!(bal.abs() < 1e-9 * scale, "balance {bal} at {m} {w} {f}");
                    }
                }
            }
        }
        assert!((d.efficiency(1e9) - 0.8).abs() < 1e-12);
        assert!((d.efficiency(-1e9) - 1.25).abs() < 1e-12);
    }
}
