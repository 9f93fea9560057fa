//! Induction motor identification from catalog (nameplate) data.
//!
//! Unknowns: R1, R2', X = X1 = X2' (equal leakage split) and Xm of the T-equivalent circuit;
//! the iron-loss conductance G_fe (at the stator terminals) and the friction and windage
//! coefficient k_fw follow from assumed shares of the rated losses L = P_n/η_n − P_n
//! (3·U²·G_fe = share_fe·L, k_fw·ω_n³ = share_fw·L). Four conditions, solved by damped Newton:
//! 1. shaft torque (electromagnetic minus friction and windage) at rated slip equals rated
//!    torque (P_n / ω_n unless given),
//! 2. breakdown torque at the shaft equals M_max = λ·M_n,
//! 3. power factor at the terminals at rated slip equals cos φ_n,
//! 4. efficiency at rated slip (shaft power / terminal power, iron loss included) equals η_n.
//!
//! The rated current I_n = P_n/(3·U·η_n·cos φ_n) then follows; all five catalog quantities are
//! reported with their residuals ([`RatedPoint`]).
//!
//! See `docs/model.md` ("Motor identification") for the reasoning and the default assumptions.

use super::motor::{InductionMachine, MotorParams};
use serde::{Deserialize, Serialize};
use std::f64::consts::PI;

/// Catalog data of an induction motor.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields, rename_all = "kebab-case")]
pub struct CatalogData {
    /// Rated mechanical output power \[W\].
    pub rated_power_w: f64,
    /// Rated speed \[rpm\].
    pub rated_speed_rpm: f64,
    /// Pole pairs (synchronous speed = 60·f/p rpm).
    pub pole_pairs: u32,
    /// Supply frequency \[Hz\].
    pub frequency_hz: f64,
    /// Rated line-to-line voltage, rms \[V\]; the winding is taken as star-connected.
    pub line_voltage_v: f64,
    /// Breakdown torque [N·m]; if zero, `breakdown_ratio` × rated torque is used.
    pub breakdown_torque_nm: f64,
    /// Breakdown ratio λ = M_max / M_n (used when `breakdown_torque_nm` is zero).
    pub breakdown_ratio: f64,
    /// Rated torque [N·m]; if zero, P_n / ω_n is used.
    pub rated_torque_nm: f64,
    /// Rated efficiency η_n (0..1).
    pub efficiency: f64,
    /// Rated power factor cos φ_n (0..1).
    pub power_factor: f64,
    /// Share of the rated losses that is iron loss, 0..1 (modelled by G_fe).
    pub iron_loss_share: f64,
    /// Share of the rated losses that is friction and windage, 0..1 (modelled by k_fw).
    pub friction_windage_share: f64,
    /// Rated current, rms \[A\], only compared with the fit; if zero,
    /// P_n/(3·U·η_n·cos φ_n) is used.
    pub rated_current_a: f64,
}

impl CatalogData {
    /// The MTH 112-6 crane motor of the paper (4.5 kW, 910 rpm, 6 poles, 50 Hz, M_max 120 N·m)
    /// with the assumptions of `docs/model.md`: 380 V star, η = 0.75 and cos φ = 0.70 (from the
    /// published catalog row of the same frame), 20 % of the losses iron loss, 10 % friction
    /// and windage.
    pub fn mth_112_6() -> Self {
        Self {
            rated_power_w: 4500.0,
            rated_speed_rpm: 910.0,
            pole_pairs: 3,
            frequency_hz: 50.0,
            line_voltage_v: 380.0,
            breakdown_torque_nm: 120.0,
            breakdown_ratio: 2.54,
            rated_torque_nm: 0.0,
            efficiency: 0.75,
            power_factor: 0.70,
            iron_loss_share: 0.20,
            friction_windage_share: 0.10,
            rated_current_a: 0.0,
        }
    }

    /// Rated losses L = P_n/η_n − P_n \[W\].
    pub fn rated_losses(&self) -> f64 {
        self.rated_power_w / self.efficiency - self.rated_power_w
    }

    /// Rated current actually compared [A rms].
    pub fn rated_current(&self) -> f64 {
        if self.rated_current_a > 0.0 {
            self.rated_current_a
        } else {
            self.rated_power_w / (3.0 * self.phase_voltage() * self.efficiency * self.power_factor)
        }
    }

    /// Rated mechanical speed ω_n [rad/s].
    pub fn rated_speed(&self) -> f64 {
        self.rated_speed_rpm * PI / 30.0
    }

    /// Rated torque actually used by the fit [N·m].
    pub fn rated_torque(&self) -> f64 {
        if self.rated_torque_nm > 0.0 {
            self.rated_torque_nm
        } else {
            self.rated_power_w / self.rated_speed()
        }
    }

    /// Breakdown torque actually used by the fit [N·m].
    pub fn breakdown_torque(&self) -> f64 {
        if self.breakdown_torque_nm > 0.0 {
            self.breakdown_torque_nm
        } else {
            self.breakdown_ratio * self.rated_torque()
        }
    }

    /// Supply angular frequency ω1 [rad/s].
    pub fn omega1(&self) -> f64 {
        2.0 * PI * self.frequency_hz
    }

    /// Phase voltage, rms \[V\].
    pub fn phase_voltage(&self) -> f64 {
        self.line_voltage_v / 3f64.sqrt()
    }

    /// Rated slip.
    pub fn rated_slip(&self) -> f64 {
        let n0 = 60.0 * self.frequency_hz / f64::from(self.pole_pairs);
        1.0 - self.rated_speed_rpm / n0
    }
}

impl Default for CatalogData {
    fn default() -> Self {
        Self::mth_112_6()
    }
}

/// Why a catalog data set could not be fitted.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum FitError {
    /// An input is out of its physical range.
    #[error("catalog data: {field} = {value} is out of range ({expected})")]
    InvalidInput {
        /// Field name as in the TOML/CLI.
        field: &'static str,
        /// The offending value.
        value: f64,
        /// What was expected.
        expected: &'static str,
    },
    /// Newton did not converge: the data are inconsistent for a T-circuit.
    #[error(
        "no T-circuit matches this catalog data (Newton stopped after {iterations} iterations \
         with residual {residual:.3e}); check breakdown torque, efficiency and power factor"
    )]
    NoConvergence {
        /// Iterations done.
        iterations: usize,
        /// Max-norm of the relative residual at the end.
        residual: f64,
    },
}

/// One catalog quantity beside the fitted model's value.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Compared {
    /// The catalog's value (or the value derived from it, see [`CatalogData`]).
    pub catalog: f64,
    /// The fitted model's value.
    pub model: f64,
    /// (model − catalog) / catalog.
    pub residual: f64,
}

impl Compared {
    fn new(catalog: f64, model: f64) -> Self {
        Self {
            catalog,
            model,
            residual: (model - catalog) / catalog,
        }
    }
}

/// The fitted model at the catalog's rated point (and at breakdown).
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct RatedPoint {
    /// Shaft torque at rated speed [N·m].
    pub torque_nm: Compared,
    /// Terminal current at rated speed, rms \[A\].
    pub current_a: Compared,
    /// Efficiency at rated speed (shaft power / electrical input power).
    pub efficiency: Compared,
    /// Power factor of the terminals at rated speed.
    pub power_factor: Compared,
    /// Breakdown (pull-out) torque at the shaft [N·m].
    pub breakdown_torque_nm: Compared,
    /// Shaft power at rated speed \[W\].
    pub output_power_w: Compared,
}

/// Result of a fit: circuit parameters and how well they reproduce the catalog.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct MotorFit {
    /// The fitted parameters.
    pub params: MotorParams,
    /// Leakage reactance at rated frequency X1 (= X2') \[Ω\].
    pub leakage_reactance_ohm: f64,
    /// Magnetising reactance \[Ω\].
    pub magnetising_reactance_ohm: f64,
    /// Slip at breakdown.
    pub breakdown_slip: f64,
    /// Losses at the rated point \[W\]: stator copper, rotor copper, iron, friction and windage.
    pub rated_losses_w: RatedLosses,
    /// Each catalog quantity against the fitted model.
    pub rated_point: RatedPoint,
}

/// Loss split of the fitted model at the rated point \[W\].
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct RatedLosses {
    /// Stator copper (3·I1²·R1).
    pub stator_copper: f64,
    /// Rotor copper (slip × air-gap power).
    pub rotor_copper: f64,
    /// Iron (3·U²·G_fe).
    pub iron: f64,
    /// Friction and windage (k_fw·ω_n³).
    pub friction_windage: f64,
}

fn params_from(x: [f64; 4], cat: &CatalogData) -> MotorParams {
    let w1 = cat.omega1();
    let losses = cat.rated_losses();
    let u = cat.phase_voltage();
    MotorParams {
        pole_pairs: cat.pole_pairs,
        stator_resistance_ohm: x[0],
        rotor_resistance_ohm: x[1],
        stator_leakage_inductance_h: x[2] / w1,
        rotor_leakage_inductance_h: x[2] / w1,
        mutual_inductance_h: x[3] / w1,
        iron_loss_conductance_s: cat.iron_loss_share * losses / (3.0 * u * u),
        friction_windage_nms2_per_rad2: cat.friction_windage_share * losses
            / cat.rated_speed().powi(3),
    }
}

/// Shaft breakdown torque: the electromagnetic one (Thevenin) minus friction and windage at the
/// breakdown slip.
fn shaft_breakdown(m: &InductionMachine, cat: &CatalogData) -> (f64, f64) {
    let (mmax, sk) = m.breakdown(cat.phase_voltage(), cat.omega1());
    let w = (1.0 - sk) * cat.omega1() / m.p;
    (mmax - m.friction_windage_torque(w), sk)
}

/// Relative residuals of the four fit conditions.
fn residuals(x: [f64; 4], cat: &CatalogData) -> [f64; 4] {
    let m = InductionMachine::new(&params_from(x, cat));
    let ss = m.steady_state(cat.phase_voltage(), cat.omega1(), cat.rated_slip());
    let (mmax, _) = shaft_breakdown(&m, cat);
    [
        ss.shaft_torque_nm / cat.rated_torque() - 1.0,
        mmax / cat.breakdown_torque() - 1.0,
        ss.power_factor - cat.power_factor,
        ss.efficiency - cat.efficiency,
    ]
}

fn check(cat: &CatalogData) -> Result<(), FitError> {
    let bad = |field, value, expected| {
        Err(FitError::InvalidInput {
            field,
            value,
            expected,
        })
    };
    let positive = [
        ("rated-power-w", cat.rated_power_w),
        ("rated-speed-rpm", cat.rated_speed_rpm),
        ("frequency-hz", cat.frequency_hz),
        ("line-voltage-v", cat.line_voltage_v),
    ];
    for (field, value) in positive {
        if !(value.is_finite() && value > 0.0) {
            return bad(field, value, "a positive number");
        }
    }
    if cat.pole_pairs == 0 {
        return bad("pole-pairs", 0.0, "at least 1");
    }
    let s = cat.rated_slip();
    if !(s > 0.0 && s < 0.5) {
        return bad(
            "rated-speed-rpm",
            cat.rated_speed_rpm,
            "below synchronous speed, slip < 0.5",
        );
    }
    for (field, value) in [
        ("efficiency", cat.efficiency),
        ("power-factor", cat.power_factor),
    ] {
        if !(value > 0.0 && value < 1.0) {
            return bad(field, value, "strictly between 0 and 1");
        }
    }
    for (field, value) in [
        ("iron-loss-share", cat.iron_loss_share),
        ("friction-windage-share", cat.friction_windage_share),
    ] {
        if !(0.0..1.0).contains(&value) {
            return bad(field, value, "in [0, 1)");
        }
    }
    let shares = cat.iron_loss_share + cat.friction_windage_share;
    // Also refuses NaN.
    if shares.partial_cmp(&0.9) != Some(std::cmp::Ordering::Less) {
        return bad(
            "iron-loss-share",
            shares,
            "iron plus friction-windage share below 0.9 (the rest is copper loss)",
        );
    }
    if !(cat.rated_current_a.is_finite() && cat.rated_current_a >= 0.0) {
        return bad(
            "rated-current-a",
            cat.rated_current_a,
            "0 (derived) or a current",
        );
    }
    // NaN-safe: refused unless the comparison holds.
    let breakdown_above_rated = cat.breakdown_torque() > 1.05 * cat.rated_torque();
    if !breakdown_above_rated {
        return bad(
            "breakdown-torque-nm",
            cat.breakdown_torque(),
            "more than 1.05 x rated torque",
        );
    }
    Ok(())
}

/// Fit the T-circuit to catalog data.
pub fn fit_motor(cat: &CatalogData) -> Result<MotorFit, FitError> {
    check(cat)?;
    // Initial guess from the rated impedance U/I_n: typical per-unit values of small motors.
    let i_n = cat.rated_power_w / (cat.efficiency * 3.0 * cat.phase_voltage() * cat.power_factor);
    let z_n = cat.phase_voltage() / i_n;
    let mut x = [0.09 * z_n, 0.12 * z_n, 0.1 * z_n, 1.5 * z_n];
    let mut r = residuals(x, cat);
    let norm = |r: &[f64; 4]| r.iter().fold(0.0f64, |a, v| a.max(v.abs()));
    const MAX_ITER: usize = 100;
    for iter in 0..MAX_ITER {
        if norm(&r) < 1e-13 {
            return Ok(summarise(x, cat));
        }
        // Numerical Jacobian (relative perturbation).
        let mut jac = [[0.0; 4]; 4];
        for j in 0..4 {
            let mut xp = x;
            let h = 1e-7 * x[j].abs().max(1e-9);
            xp[j] += h;
            let rp = residuals(xp, cat);
            for i in 0..4 {
                jac[i][j] = (rp[i] - r[i]) / h;
            }
        }
        let Some(dx) = solve4(jac, r.map(|v| -v)) else {
            return Err(FitError::NoConvergence {
                iterations: iter,
                residual: norm(&r),
            });
        };
        // Backtracking: keep all unknowns positive and reduce the residual.
        let mut lambda = 1.0;
        loop {
            let trial: [f64; 4] = std::array::from_fn(|i| x[i] + lambda * dx[i]);
            if trial.iter().all(|v| *v > 0.0) {
                let rt = residuals(trial, cat);
                if norm(&rt) < norm(&r) || lambda < 1e-4 {
                    x = trial;
                    r = rt;
                    break;
                }
            }
            lambda *= 0.5;
            if lambda < 1e-6 {
                return Err(FitError::NoConvergence {
                    iterations: iter,
                    residual: norm(&r),
                });
            }
        }
    }
    if norm(&r) < 1e-9 {
        Ok(summarise(x, cat))
    } else {
        Err(FitError::NoConvergence {
            iterations: MAX_ITER,
            residual: norm(&r),
        })
    }
}

fn summarise(x: [f64; 4], cat: &CatalogData) -> MotorFit {
    let params = params_from(x, cat);
    let m = InductionMachine::new(&params);
    let (u, w1, s) = (cat.phase_voltage(), cat.omega1(), cat.rated_slip());
    let ss = m.steady_state(u, w1, s);
    let (mmax, sk) = shaft_breakdown(&m, cat);
    let wn = (1.0 - s) * w1 / m.p;
    let i_winding = m.steady_state_winding_current(u, w1, s);
    MotorFit {
        params,
        leakage_reactance_ohm: x[2],
        magnetising_reactance_ohm: x[3],
        breakdown_slip: sk,
        rated_losses_w: RatedLosses {
            stator_copper: 3.0 * i_winding * i_winding * m.r1,
            rotor_copper: s * ss.torque_nm * w1 / m.p,
            iron: 3.0 * u * u * params.iron_loss_conductance_s,
            friction_windage: m.friction_windage_torque(wn) * wn,
        },
        rated_point: RatedPoint {
            torque_nm: Compared::new(cat.rated_torque(), ss.shaft_torque_nm),
            current_a: Compared::new(cat.rated_current(), ss.stator_current_rms_a),
            efficiency: Compared::new(cat.efficiency, ss.efficiency),
            power_factor: Compared::new(cat.power_factor, ss.power_factor),
            breakdown_torque_nm: Compared::new(cat.breakdown_torque(), mmax),
            output_power_w: Compared::new(cat.rated_power_w, ss.shaft_torque_nm * wn),
        },
    }
}

/// Gaussian elimination with partial pivoting for the 4×4 Newton system.
fn solve4(mut a: [[f64; 4]; 4], mut b: [f64; 4]) -> Option<[f64; 4]> {
    for c in 0..4 {
        let piv = (c..4).max_by(|&i, &j| a[i][c].abs().total_cmp(&a[j][c].abs()))?;
        if a[piv][c].abs() < 1e-300 {
            return None;
        }
        a.swap(c, piv);
        b.swap(c, piv);
        let pivot_row = a[c];
        for r in c + 1..4 {
            let f = a[r][c] / pivot_row[c];
            for (x, p) in a[r].iter_mut().zip(pivot_row).skip(c) {
                *x -= f * p;
            }
            b[r] -= f * b[c];
        }
    }
    let mut x = [0.0; 4];
    for r in (0..4).rev() {
        let s: f64 = (r + 1..4).map(|k| a[r][k] * x[k]).sum();
        x[r] = (b[r] - s) / a[r][r];
    }
    Some(x)
}

/// The default motor of both drives: MTH 112-6 fitted from its catalog data.
pub fn default_motor() -> MotorParams {
    static FIT: std::sync::OnceLock<MotorParams> = std::sync::OnceLock::new();
    *FIT.get_or_init(|| {
        fit_motor(&CatalogData::mth_112_6())
            .expect("the built-in MTH 112-6 catalog data fit (covered by tests)")
            .params
    })
}
