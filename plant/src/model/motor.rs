//! Induction machine in the stationary αβ frame (amplitude-invariant Clarke transform, rotor
//! quantities referred to the stator).
//!
//! States are the stator current `i1` and the rotor flux linkage `ψ2` (equivalent to the paper's
//! current form, see `docs/model.md`):
//!
//! ```text
//! ψ1 = L1·i1 + L12·i2,  ψ2 = L12·i1 + L2·i2
//! u1 = R1·i1 + dψ1/dt
//! 0  = R2·i2 + dψ2/dt − p·ω_m·J·ψ2
//! M  = (3/2)·p·(L12/L2)·(ψ2α·i1β − ψ2β·i1α)
//! ```

use serde::{Deserialize, Serialize};

/// A 2-vector in the stationary αβ frame.
pub type Ab = [f64; 2];

/// Electrical parameters of one induction machine (T-equivalent circuit, per phase, rotor
/// referred to the stator). Inductances are `X / (2π·f_rated)` of the fitted reactances.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, rename_all = "kebab-case")]
pub struct MotorParams {
    /// Pole pairs p (MTH 112-6: 6 poles, p = 3).
    pub pole_pairs: u32,
    /// Stator resistance R1 \[Ω\].
    pub stator_resistance_ohm: f64,
    /// Rotor resistance referred to the stator R2' \[Ω\].
    pub rotor_resistance_ohm: f64,
    /// Stator leakage inductance L1σ \[H\].
    pub stator_leakage_inductance_h: f64,
    /// Rotor leakage inductance referred to the stator L2σ' \[H\].
    pub rotor_leakage_inductance_h: f64,
    /// Magnetising (mutual) inductance L12 \[H\].
    pub mutual_inductance_h: f64,
    /// Iron-loss conductance G_fe per phase, at the stator terminals \[S\] (0: no iron loss):
    /// iron loss (3/2)·G_fe·|u|², drawn from the supply in addition to the winding current.
    #[serde(default)]
    pub iron_loss_conductance_s: f64,
    /// Friction and windage coefficient k_fw [N·m·s²/rad²] (0: none): a torque
    /// k_fw·ω_m·|ω_m| against the rotor's motion, loss k_fw·|ω_m|³ (fan law).
    #[serde(default)]
    pub friction_windage_nms2_per_rad2: f64,
}

/// Precomputed coefficients of one machine: what the derivative function needs, nothing else.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct InductionMachine {
    /// Pole pairs as a float.
    pub p: f64,
    /// R1 \[Ω\].
    pub r1: f64,
    /// R2' \[Ω\].
    pub r2: f64,
    /// L1 = L1σ + L12 \[H\].
    pub l1: f64,
    /// L2 = L2σ + L12 \[H\].
    pub l2: f64,
    /// L12 \[H\].
    pub l12: f64,
    /// σ·L1 = L1 − L12²/L2, the transient stator inductance \[H\].
    pub sigma_l1: f64,
    /// Rotor coupling factor k_r = L12 / L2.
    pub kr: f64,
    /// Iron-loss conductance G_fe \[S\].
    pub g_fe: f64,
    /// Friction and windage coefficient k_fw [N·m·s²/rad²].
    pub k_fw: f64,
    /// 1 / L2 [1/H], precomputed.
    inv_l2: f64,
    /// 1 / (σ·L1) [1/H], precomputed.
    inv_sigma_l1: f64,
    /// −R2, (3/2)·p·k_r, (3/2)·R1, (3/2)·R2, (3/2)·G_fe: the constant factors of the rates,
    /// the torque and the losses, precomputed (the same products the expressions form first,
    /// so the same bits).
    neg_r2: f64,
    torque_coeff: f64,
    stator_copper_coeff: f64,
    rotor_copper_coeff: f64,
    iron_coeff: f64,
}

/// Time derivatives of one machine's electrical states.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct MotorRates {
    /// d i1 / dt [A/s].
    pub di1: Ab,
    /// d ψ2 / dt [Wb/s].
    pub dpsi2: Ab,
}

/// `J·v`: rotation by +90° in the αβ plane.
#[inline(always)]
fn rot90(v: Ab) -> Ab {
    [-v[1], v[0]]
}

#[inline(always)]
fn dot(a: Ab, b: Ab) -> f64 {
    a[0] * b[0] + a[1] * b[1]
}

impl InductionMachine {
    /// Coefficients from circuit parameters (assumed validated).
    pub fn new(m: &MotorParams) -> Self {
        let l12 = m.mutual_inductance_h;
        let l1 = m.stator_leakage_inductance_h + l12;
        let l2 = m.rotor_leakage_inductance_h + l12;
        let sigma_l1 = l1 - l12 * l12 / l2;
        Self {
            p: f64::from(m.pole_pairs),
            r1: m.stator_resistance_ohm,
            r2: m.rotor_resistance_ohm,
            l1,
            l2,
            l12,
            sigma_l1,
            kr: l12 / l2,
            g_fe: m.iron_loss_conductance_s,
            k_fw: m.friction_windage_nms2_per_rad2,
            inv_l2: 1.0 / l2,
            inv_sigma_l1: 1.0 / sigma_l1,
            neg_r2: -m.rotor_resistance_ohm,
            torque_coeff: 1.5 * f64::from(m.pole_pairs) * (l12 / l2),
            stator_copper_coeff: 1.5 * m.stator_resistance_ohm,
            rotor_copper_coeff: 1.5 * m.rotor_resistance_ohm,
            iron_coeff: 1.5 * m.iron_loss_conductance_s,
        }
    }

    /// Rotor current i2' from the states.
    #[inline(always)]
    pub fn rotor_current(&self, i1: Ab, psi2: Ab) -> Ab {
        [
            (psi2[0] - self.l12 * i1[0]) * self.inv_l2,
            (psi2[1] - self.l12 * i1[1]) * self.inv_l2,
        ]
    }

    /// Electrical state derivatives for stator voltage `u` \[V\] and mechanical speed `omega_m`
    /// [rad/s] of the rotor.
    #[inline(always)]
    pub fn rates(&self, i1: Ab, psi2: Ab, u: Ab, omega_m: f64) -> MotorRates {
        let i2 = self.rotor_current(i1, psi2);
        let w = self.p * omega_m;
        let jpsi = rot90(psi2);
        let dpsi2 = [
            self.neg_r2 * i2[0] + w * jpsi[0],
            self.neg_r2 * i2[1] + w * jpsi[1],
        ];
        let di1 = [
            (u[0] - self.r1 * i1[0] - self.kr * dpsi2[0]) * self.inv_sigma_l1,
            (u[1] - self.r1 * i1[1] - self.kr * dpsi2[1]) * self.inv_sigma_l1,
        ];
        MotorRates { di1, dpsi2 }
    }

    /// Electromagnetic torque [N·m] on the rotor, positive in the positive phase sequence.
    #[inline(always)]
    pub fn torque(&self, i1: Ab, psi2: Ab) -> f64 {
        self.torque_coeff * (psi2[0] * i1[1] - psi2[1] * i1[0])
    }

    /// Electrical input power \[W\] of the three phases: (3/2)·u·(i1 + G_fe·u), winding plus
    /// iron-loss current.
    #[inline(always)]
    pub fn input_power(&self, u: Ab, i1: Ab) -> f64 {
        1.5 * dot(u, i1) + self.iron_loss(u)
    }

    /// Iron loss \[W\]: (3/2)·G_fe·|u|².
    #[inline(always)]
    pub fn iron_loss(&self, u: Ab) -> f64 {
        self.iron_coeff * dot(u, u)
    }

    /// Friction and windage torque against the rotor [N·m]: k_fw·ω_m·|ω_m|.
    #[inline(always)]
    pub fn friction_windage_torque(&self, omega_m: f64) -> f64 {
        self.k_fw * omega_m * omega_m.abs()
    }

    /// Copper losses \[W\] of stator and rotor: (3/2)·R1|i1|² and (3/2)·R2|i2|².
    #[inline(always)]
    pub fn copper_losses(&self, i1: Ab, psi2: Ab) -> [f64; 2] {
        let i2 = self.rotor_current(i1, psi2);
        [
            self.stator_copper_coeff * dot(i1, i1),
            self.rotor_copper_coeff * dot(i2, i2),
        ]
    }

    /// Stored magnetic energy \[J\]: (3/4)(ψ1·i1 + ψ2·i2).
    pub fn magnetic_energy(&self, i1: Ab, psi2: Ab) -> f64 {
        let i2 = self.rotor_current(i1, psi2);
        let psi1 = [
            self.l1 * i1[0] + self.l12 * i2[0],
            self.l1 * i1[1] + self.l12 * i2[1],
        ];
        0.75 * (dot(psi1, i1) + dot(psi2, i2))
    }
}

/// Steady state of the T-equivalent circuit at one slip, for phase voltage `u_phase_rms` \[V\]
/// at supply angular frequency `omega1` [rad/s] (reactances X = ω1·L).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SteadyState {
    /// Electromagnetic torque [N·m].
    pub torque_nm: f64,
    /// Shaft torque: electromagnetic minus friction and windage [N·m].
    pub shaft_torque_nm: f64,
    /// Terminal (line) current, winding plus iron-loss branch, rms \[A\].
    pub stator_current_rms_a: f64,
    /// Power factor cos φ of the stator terminals.
    pub power_factor: f64,
    /// Electrical input power \[W\] of the three phases (iron loss included).
    pub input_power_w: f64,
    /// Shaft power / input power.
    pub efficiency: f64,
}

/// Complex numbers for the circuit calculations (no external dependency needed for this much).
#[derive(Debug, Clone, Copy)]
struct C(f64, f64);

impl C {
    fn add(self, o: C) -> C {
        C(self.0 + o.0, self.1 + o.1)
    }
    fn mul(self, o: C) -> C {
        C(self.0 * o.0 - self.1 * o.1, self.0 * o.1 + self.1 * o.0)
    }
    fn div(self, o: C) -> C {
        let d = o.0 * o.0 + o.1 * o.1;
        C(
            (self.0 * o.0 + self.1 * o.1) / d,
            (self.1 * o.0 - self.0 * o.1) / d,
        )
    }
    fn abs(self) -> f64 {
        self.0.hypot(self.1)
    }
}

impl InductionMachine {
    /// The analytic T-circuit steady state at slip `s` (s ≠ 0).
    pub fn steady_state(&self, u_phase_rms: f64, omega1: f64, s: f64) -> SteadyState {
        let x1 = omega1 * (self.l1 - self.l12);
        let x2 = omega1 * (self.l2 - self.l12);
        let xm = omega1 * self.l12;
        let z2 = C(self.r2 / s, x2);
        let zm = C(0.0, xm);
        let zpar = z2.mul(zm).div(z2.add(zm));
        let z = C(self.r1, x1).add(zpar);
        let i1 = C(u_phase_rms, 0.0).div(z);
        let i2 = i1.mul(zm).div(z2.add(zm));
        let omega0 = omega1 / self.p;
        let i2a = i2.abs();
        // Iron-loss branch at the terminals, in phase with the voltage.
        let line = i1.add(C(self.g_fe * u_phase_rms, 0.0));
        let power_factor = line.0 / line.abs();
        let torque_nm = 3.0 * i2a * i2a * self.r2 / (s * omega0);
        let omega_m = (1.0 - s) * omega0;
        let shaft_torque_nm = torque_nm - self.friction_windage_torque(omega_m);
        let input_power_w = 3.0 * u_phase_rms * line.0;
        SteadyState {
            torque_nm,
            shaft_torque_nm,
            stator_current_rms_a: line.abs(),
            power_factor,
            input_power_w,
            efficiency: shaft_torque_nm * omega_m / input_power_w,
        }
    }

    /// Winding (not line) current of the T-circuit steady state, rms \[A\].
    pub fn steady_state_winding_current(&self, u_phase_rms: f64, omega1: f64, s: f64) -> f64 {
        let x1 = omega1 * (self.l1 - self.l12);
        let x2 = omega1 * (self.l2 - self.l12);
        let z2 = C(self.r2 / s, x2);
        let zm = C(0.0, omega1 * self.l12);
        let z = C(self.r1, x1).add(z2.mul(zm).div(z2.add(zm)));
        C(u_phase_rms, 0.0).div(z).abs()
    }

    /// Breakdown (pull-out) torque [N·m] and the slip at which it occurs, from the Thevenin
    /// equivalent of the stator side.
    pub fn breakdown(&self, u_phase_rms: f64, omega1: f64) -> (f64, f64) {
        let x1 = omega1 * (self.l1 - self.l12);
        let x2 = omega1 * (self.l2 - self.l12);
        let xm = omega1 * self.l12;
        let zs = C(self.r1, x1 + xm);
        let vth = C(0.0, xm).mul(C(u_phase_rms, 0.0)).div(zs);
        let zth = C(0.0, xm).mul(C(self.r1, x1)).div(zs);
        let xt = zth.1 + x2;
        let root = zth.0.hypot(xt);
        let omega0 = omega1 / self.p;
        let v = vth.abs();
        (
            3.0 * v * v / (2.0 * omega0 * (zth.0 + root)),
            self.r2 / root,
        )
    }
}
