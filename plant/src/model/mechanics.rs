//! The 6-DOF crane mechanics from Lagrange's equations (physics reference §2, exact sin/cos).
//!
//! ```text
//! I1·α̈                 = Q_α − C1(α−φ) − b1(α̇−φ̇)      (I1, I3 include the rotors: drive.rs)
//! I3·β̈                 = Q_β − r·[C3(rβ−z) + b3(rβ̇−ż)]
//! (I2+m3z²)φ̈ + 2m3zżφ̇ = −M2(φ̇) + M_wind − k·xz·sin(φ−ψ) + C1(α−φ) + b1(α̇−φ̇)
//! m x²ψ̈ + 2m xẋψ̇      = k·xz·sin(φ−ψ) + x·F_t
//! m ẍ − m xψ̇²          = −k·(x − z·cos(φ−ψ)) + F_r
//! m3 z̈ − m3 zφ̇²        = −W(ż) − k·(z − x·cos(φ−ψ)) + C3(rβ−z) + b3(rβ̇−ż)
//! ```
//! with k = m·g/H, resistances M2(φ̇) = M2·tanh(φ̇/ω_s), W(ż) = W·tanh(ż/v_s), and wind torque
//! M_wind on the slewing part, wind force (F_r radial, F_t tangential) on the load.

use super::params::{CraneParams, ResistanceParams};
use super::state::{idx, DOF};
use super::trig;

/// tanh(x) of the regularisations of friction, brake and gear ([`trig::tanh`], within two
/// ulps of libm's), with the saturated range answered inline: for |x| ≥ 20, tanh(x) rounds to
/// ±1 in f64 (1 − tanh(20) ≈ 8·10⁻¹⁸ < half an ulp of 1); they run saturated most of the time
/// while moving, and near zero (in the series range) while held.
#[inline(always)]
pub(super) fn saturating_tanh(x: f64) -> f64 {
    if x.abs() >= 20.0 {
        1f64.copysign(x)
    } else {
        trig::tanh(x)
    }
}

/// Precomputed mechanical coefficients.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CraneMechanics {
    /// Load mass m \[kg\].
    pub m: f64,
    /// Trolley mass m3 \[kg\].
    pub m3: f64,
    /// I1 [kg·m²].
    pub i1: f64,
    /// I2 [kg·m²].
    pub i2: f64,
    /// I3 [kg·m²].
    pub i3: f64,
    /// C1 [N·m/rad].
    pub c1: f64,
    /// b1 [N·m·s/rad].
    pub b1: f64,
    /// C3 [N/m].
    pub c3: f64,
    /// b3 [N·s/m].
    pub b3: f64,
    /// Drum radius r \[m\].
    pub r: f64,
    /// Suspension length H \[m\].
    pub h: f64,
    /// Gravity g [m/s²].
    pub g: f64,
    /// Slewing resistance M2 [N·m].
    pub m2: f64,
    /// 1/ω_s of the slewing friction [s/rad].
    pub inv_ws: f64,
    /// Trolley resistance W \[N\].
    pub w: f64,
    /// 1/v_s of the trolley friction [s/m].
    pub inv_vs: f64,
    /// Pendulum stiffness k = m·g/H [N/m], precomputed.
    pub k_pend: f64,
    /// 1/I1, 1/I3, 1/m, 1/m3, precomputed.
    inv_i1: f64,
    inv_i3: f64,
    inv_m: f64,
    inv_m3: f64,
    /// 2·m, 2·m3 (Coriolis terms) and −r, precomputed (the same bits as the expressions).
    two_m: f64,
    two_m3: f64,
    neg_r: f64,
}

/// External loads on the crane (wind), constant over a step.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Disturbance {
    /// Wind torque on the slewing part about the crane axis [N·m].
    pub slewing_torque_nm: f64,
    /// Wind force on the load along the radius (outward positive) \[N\].
    pub load_radial_force_n: f64,
    /// Wind force on the load tangential, in the direction of increasing ψ \[N\].
    pub load_tangential_force_n: f64,
}

/// Generalised coordinates and rates, in the state's order.
pub type Coordinates = [f64; DOF];

/// Power flows of the mechanics at one instant \[W\].
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct MechanicalPowers {
    /// Rayleigh dissipation b1(α̇−φ̇)² + b3(rβ̇−ż)².
    pub damping: f64,
    /// Work rate of the resistances M2, W (≥ 0).
    pub friction: f64,
    /// Power of the disturbances into the crane.
    pub external: f64,
}

impl CraneMechanics {
    /// Coefficients from validated parameters.
    pub fn new(c: &CraneParams, r: &ResistanceParams) -> Self {
        Self {
            m: c.load_mass_kg,
            m3: c.trolley_mass_kg,
            i1: c.slewing_drive_inertia_kgm2,
            i2: c.slewing_part_inertia_kgm2,
            i3: c.derricking_drive_inertia_kgm2,
            c1: c.slewing_stiffness_nm_per_rad,
            b1: c.slewing_damping_nms_per_rad,
            c3: c.rope_stiffness_n_per_m,
            b3: c.rope_damping_ns_per_m,
            r: c.drum_radius_m,
            h: c.suspension_length_m,
            g: c.gravity_m_per_s2,
            m2: r.slewing_torque_nm,
            inv_ws: 1.0 / r.slewing_speed_scale_rad_per_s,
            w: r.trolley_force_n,
            inv_vs: 1.0 / r.trolley_speed_scale_m_per_s,
            k_pend: c.load_mass_kg * c.gravity_m_per_s2 / c.suspension_length_m,
            inv_i1: 1.0 / c.slewing_drive_inertia_kgm2,
            inv_i3: 1.0 / c.derricking_drive_inertia_kgm2,
            inv_m: 1.0 / c.load_mass_kg,
            inv_m3: 1.0 / c.trolley_mass_kg,
            two_m: 2.0 * c.load_mass_kg,
            two_m3: 2.0 * c.trolley_mass_kg,
            neg_r: -c.drum_radius_m,
        }
    }

    /// Change the load mass m \[kg\] (and the coefficients that depend on it).
    pub fn set_load_mass(&mut self, kg: f64) {
        self.m = kg;
        self.k_pend = kg * self.g / self.h;
        self.inv_m = 1.0 / kg;
        self.two_m = 2.0 * kg;
    }

    /// Elastic-viscous torque in the slewing drive ("tower torque") C1(α−φ) + b1(α̇−φ̇) [N·m].
    #[inline(always)]
    pub fn tower_torque(&self, q: &Coordinates, v: &Coordinates) -> f64 {
        self.c1 * (q[idx::ALPHA] - q[idx::PHI]) + self.b1 * (v[idx::ALPHA] - v[idx::PHI])
    }

    /// Elastic-viscous force in the derricking rope C3(rβ−z) + b3(rβ̇−ż) \[N\].
    #[inline(always)]
    pub fn rope_force(&self, q: &Coordinates, v: &Coordinates) -> f64 {
        self.c3 * (self.r * q[idx::BETA] - q[idx::Z])
            + self.b3 * (self.r * v[idx::BETA] - v[idx::Z])
    }

    /// Diagonal of the mass matrix M(q) = ∂²T/∂q̇² of the kinetic energy (the paper's
    /// coordinates give a diagonal one): I1, I2 + m3z², m x², m, m3, I3.
    #[inline(always)]
    pub fn mass_diagonal(&self, q: &Coordinates) -> Coordinates {
        let (x, z) = (q[idx::X], q[idx::Z]);
        let mut m = [0.0; DOF];
        m[idx::ALPHA] = self.i1;
        m[idx::PHI] = self.i2 + self.m3 * z * z;
        m[idx::PSI] = self.m * x * x;
        m[idx::X] = self.m;
        m[idx::Z] = self.m3;
        m[idx::BETA] = self.i3;
        m
    }

    /// Generalised forces f(q, q̇) of everything but the drives, so that
    /// M(q)·q̈ = f + Q_drive: Coriolis/centripetal terms ∂T/∂q − (∂²T/∂q̇∂q)·q̇, elastic and
    /// gravity forces −∂V/∂q, Rayleigh damping −∂D/∂q̇, the resistances and the disturbances.
    /// Also the power flows of these forces.
    #[inline(always)]
    pub fn generalised_forces(
        &self,
        q: &Coordinates,
        v: &Coordinates,
        dist: &Disturbance,
    ) -> (Coordinates, MechanicalPowers) {
        let (x, z) = (q[idx::X], q[idx::Z]);
        let (dphi, dpsi, dx, dz) = (v[idx::PHI], v[idx::PSI], v[idx::X], v[idx::Z]);
        let (s, c) = trig::sin_cos(q[idx::PHI] - q[idx::PSI]);
        let k = self.k_pend;
        let tower = self.tower_torque(q, v);
        let rope = self.rope_force(q, v);
        let m2 = self.m2 * saturating_tanh(dphi * self.inv_ws);
        let w = self.w * saturating_tanh(dz * self.inv_vs);
        let pend_torque = k * x * z * s;

        let mut f = [0.0; DOF];
        f[idx::ALPHA] = -tower;
        f[idx::BETA] = self.neg_r * rope;
        f[idx::PHI] =
            dist.slewing_torque_nm - m2 - pend_torque + tower - self.two_m3 * z * dz * dphi;
        f[idx::PSI] = pend_torque + x * dist.load_tangential_force_n - self.two_m * x * dx * dpsi;
        f[idx::X] = self.m * x * dpsi * dpsi + dist.load_radial_force_n - k * (x - z * c);
        f[idx::Z] = self.m3 * z * dphi * dphi + rope - w - k * (z - x * c);

        let dtw = v[idx::ALPHA] - dphi;
        let drp = self.r * v[idx::BETA] - dz;
        let powers = MechanicalPowers {
            damping: self.b1 * dtw * dtw + self.b3 * drp * drp,
            friction: m2 * dphi + w * dz,
            external: dist.slewing_torque_nm * dphi
                + dist.load_radial_force_n * dx
                + dist.load_tangential_force_n * x * dpsi,
        };
        (f, powers)
    }

    /// q̈ = M(q)⁻¹·f for the total generalised forces `f` (drives included).
    #[inline(always)]
    pub fn solve_accelerations(&self, q: &Coordinates, f: &Coordinates) -> Coordinates {
        let (x, z) = (q[idx::X], q[idx::Z]);
        let mut a = [0.0; DOF];
        a[idx::ALPHA] = f[idx::ALPHA] * self.inv_i1;
        a[idx::PHI] = f[idx::PHI] / (self.i2 + self.m3 * z * z);
        a[idx::PSI] = f[idx::PSI] / (self.m * x * x);
        a[idx::X] = f[idx::X] * self.inv_m;
        a[idx::Z] = f[idx::Z] * self.inv_m3;
        a[idx::BETA] = f[idx::BETA] * self.inv_i3;
        a
    }

    /// Accelerations for generalised drive forces `q_alpha` [N·m on α] and `q_beta` [N·m on β].
    pub fn accelerations(
        &self,
        q: &Coordinates,
        v: &Coordinates,
        q_alpha: f64,
        q_beta: f64,
        dist: &Disturbance,
    ) -> (Coordinates, MechanicalPowers) {
        let (mut f, powers) = self.generalised_forces(q, v, dist);
        f[idx::ALPHA] += q_alpha;
        f[idx::BETA] += q_beta;
        (self.solve_accelerations(q, &f), powers)
    }

    /// Kinetic energy T \[J\].
    pub fn kinetic_energy(&self, q: &Coordinates, v: &Coordinates) -> f64 {
        let (x, z) = (q[idx::X], q[idx::Z]);
        0.5 * (self.i1 * v[idx::ALPHA].powi(2)
            + (self.i2 + self.m3 * z * z) * v[idx::PHI].powi(2)
            + self.m3 * v[idx::Z].powi(2)
            + self.m * (v[idx::X].powi(2) + x * x * v[idx::PSI].powi(2))
            + self.i3 * v[idx::BETA].powi(2))
    }

    /// Potential energy V \[J\]: drive elasticities and the pendulum (m·g/2H)·d².
    pub fn potential_energy(&self, q: &Coordinates) -> f64 {
        let (x, z) = (q[idx::X], q[idx::Z]);
        let tw = q[idx::ALPHA] - q[idx::PHI];
        let rp = self.r * q[idx::BETA] - z;
        let d2 = z * z + x * x - 2.0 * z * x * (q[idx::PHI] - q[idx::PSI]).cos();
        0.5 * (self.c1 * tw * tw + self.c3 * rp * rp) + 0.5 * self.m * self.g / self.h * d2
    }

    /// Angular momentum about the crane axis I1α̇ + (I2 + m3z²)φ̇ + m x²ψ̇ [kg·m²/s].
    pub fn angular_momentum(&self, q: &Coordinates, v: &Coordinates) -> f64 {
        let (x, z) = (q[idx::X], q[idx::Z]);
        self.i1 * v[idx::ALPHA]
            + (self.i2 + self.m3 * z * z) * v[idx::PHI]
            + self.m * x * x * v[idx::PSI]
    }
}

/// Sway angle along the boom ≈ (z − x)/H \[rad\].
pub fn sway_along_boom(q: &Coordinates, h: f64) -> f64 {
    (q[idx::Z] - q[idx::X]) / h
}

/// Sway angle perpendicular to the boom ≈ x·(φ − ψ)/H \[rad\].
pub fn sway_perpendicular(q: &Coordinates, h: f64) -> f64 {
    q[idx::X] * (q[idx::PHI] - q[idx::PSI]) / h
}

/// Total sway angle ϑ = d/H \[rad\], from the exact horizontal distance d between trolley and
/// load, d² = z² + x² − 2zx·cos(φ − ψ). (The paper's equation (1) is a small-angle expansion of
/// this whose cross term carries a sign typo.)
pub fn sway_total(q: &Coordinates, h: f64) -> f64 {
    let (x, z) = (q[idx::X], q[idx::Z]);
    let d2 = z * z + x * x - 2.0 * z * x * (q[idx::PHI] - q[idx::PSI]).cos();
    d2.max(0.0).sqrt() / h
}
