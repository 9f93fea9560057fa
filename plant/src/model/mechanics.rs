//! The 6-DOF crane mechanics from Lagrange's equations (physics reference §2, exact sin/cos).
//!
//! ```text
//! I1·α̈                 = Q_α − C1(α−φ) − b1(α̇−φ̇)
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

/// Precomputed mechanical coefficients.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CraneMechanics {
    /// Load mass m [kg].
    pub m: f64,
    /// Trolley mass m3 [kg].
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
    /// Drum radius r [m].
    pub r: f64,
    /// Suspension length H [m].
    pub h: f64,
    /// Gravity g [m/s²].
    pub g: f64,
    /// Slewing resistance M2 [N·m].
    pub m2: f64,
    /// 1/ω_s of the slewing friction [s/rad].
    pub inv_ws: f64,
    /// Trolley resistance W [N].
    pub w: f64,
    /// 1/v_s of the trolley friction [s/m].
    pub inv_vs: f64,
    /// Pendulum stiffness k = m·g/H [N/m], precomputed.
    pub k_pend: f64,
}

/// External loads on the crane (wind), constant over a step.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Disturbance {
    /// Wind torque on the slewing part about the crane axis [N·m].
    pub slewing_torque_nm: f64,
    /// Wind force on the load along the radius (outward positive) [N].
    pub load_radial_force_n: f64,
    /// Wind force on the load tangential, in the direction of increasing ψ [N].
    pub load_tangential_force_n: f64,
}

/// Generalised coordinates and rates, in the state's order.
pub type Coordinates = [f64; DOF];

/// Power flows of the mechanics at one instant [W].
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
        }
    }

    /// Change the load mass m [kg] (and the coefficients that depend on it).
    pub fn set_load_mass(&mut self, kg: f64) {
        self.m = kg;
        self.k_pend = kg * self.g / self.h;
    }

    /// Elastic-viscous torque in the slewing drive ("tower torque") C1(α−φ) + b1(α̇−φ̇) [N·m].
    #[inline(always)]
    pub fn tower_torque(&self, q: &Coordinates, v: &Coordinates) -> f64 {
        self.c1 * (q[idx::ALPHA] - q[idx::PHI]) + self.b1 * (v[idx::ALPHA] - v[idx::PHI])
    }

    /// Elastic-viscous force in the derricking rope C3(rβ−z) + b3(rβ̇−ż) [N].
    #[inline(always)]
    pub fn rope_force(&self, q: &Coordinates, v: &Coordinates) -> f64 {
        self.c3 * (self.r * q[idx::BETA] - q[idx::Z])
            + self.b3 * (self.r * v[idx::BETA] - v[idx::Z])
    }

    /// Accelerations for generalised drive forces `q_alpha` [N·m on α] and `q_beta` [N·m on β].
    #[inline(always)]
    pub fn accelerations(
        &self,
        q: &Coordinates,
        v: &Coordinates,
        q_alpha: f64,
        q_beta: f64,
        dist: &Disturbance,
    ) -> (Coordinates, MechanicalPowers) {
        let (x, z) = (q[idx::X], q[idx::Z]);
        let (dphi, dpsi, dx, dz) = (v[idx::PHI], v[idx::PSI], v[idx::X], v[idx::Z]);
        let (s, c) = (q[idx::PHI] - q[idx::PSI]).sin_cos();
        let k = self.k_pend;
        let tower = self.tower_torque(q, v);
        let rope = self.rope_force(q, v);
        let m2 = self.m2 * (dphi * self.inv_ws).tanh();
        let w = self.w * (dz * self.inv_vs).tanh();
        let pend_torque = k * x * z * s;

        let mut a = [0.0; DOF];
        a[idx::ALPHA] = (q_alpha - tower) / self.i1;
        a[idx::BETA] = (q_beta - self.r * rope) / self.i3;
        a[idx::PHI] = (dist.slewing_torque_nm - m2 - pend_torque + tower
            - 2.0 * self.m3 * z * dz * dphi)
            / (self.i2 + self.m3 * z * z);
        a[idx::PSI] = (pend_torque + x * dist.load_tangential_force_n
            - 2.0 * self.m * x * dx * dpsi)
            / (self.m * x * x);
        a[idx::X] = x * dpsi * dpsi + (dist.load_radial_force_n - k * (x - z * c)) / self.m;
        a[idx::Z] = z * dphi * dphi + (rope - w - k * (z - x * c)) / self.m3;

        let dtw = v[idx::ALPHA] - dphi;
        let drp = self.r * v[idx::BETA] - dz;
        let powers = MechanicalPowers {
            damping: self.b1 * dtw * dtw + self.b3 * drp * drp,
            friction: m2 * dphi + w * dz,
            external: dist.slewing_torque_nm * dphi
                + dist.load_radial_force_n * dx
                + dist.load_tangential_force_n * x * dpsi,
        };
        (a, powers)
    }

    /// Kinetic energy T [J].
    pub fn kinetic_energy(&self, q: &Coordinates, v: &Coordinates) -> f64 {
        let (x, z) = (q[idx::X], q[idx::Z]);
        0.5 * (self.i1 * v[idx::ALPHA].powi(2)
            + (self.i2 + self.m3 * z * z) * v[idx::PHI].powi(2)
            + self.m3 * v[idx::Z].powi(2)
            + self.m * (v[idx::X].powi(2) + x * x * v[idx::PSI].powi(2))
            + self.i3 * v[idx::BETA].powi(2))
    }

    /// Potential energy V [J]: drive elasticities and the pendulum (m·g/2H)·d².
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

/// Sway angle along the boom ≈ (z − x)/H [rad].
pub fn sway_along_boom(q: &Coordinates, h: f64) -> f64 {
    (q[idx::Z] - q[idx::X]) / h
}

/// Sway angle perpendicular to the boom ≈ x·(φ − ψ)/H [rad].
pub fn sway_perpendicular(q: &Coordinates, h: f64) -> f64 {
    q[idx::X] * (q[idx::PHI] - q[idx::PSI]) / h
}

/// Total sway angle ϑ = d/H [rad], from the exact horizontal distance d between trolley and
/// load, d² = z² + x² − 2zx·cos(φ − ψ). (The paper's equation (1) is a small-angle expansion of
/// this whose cross term carries a sign typo.)
pub fn sway_total(q: &Coordinates, h: f64) -> f64 {
    let (x, z) = (q[idx::X], q[idx::Z]);
    let d2 = z * z + x * x - 2.0 * z * x * (q[idx::PHI] - q[idx::PSI]).cos();
    d2.max(0.0).sqrt() / h
}
