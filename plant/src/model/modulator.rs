//! The modulator's voltage reference of one drive: what a command asks the inverter to apply,
//! in one of three command modes, and the terminal voltage that follows from it as a function
//! of simulated time inside the RK4 stages.
//!
//! - αβ hold: a vector held over the control period (and beyond, while commands are missing).
//! - Rotating phasor: a vector of constant magnitude rotating at constant speed,
//!   θ(t) = θ₀ + ω·(t − t₀), where θ₀ is its angle at t₀, the start of the period the command
//!   answers. It keeps rotating while commands are missing, like a drive's modulator.
//! - Duty cycles: three leg duty cycles; the average-value inverter applies the average leg
//!   voltages d·U_dc, whose common mode the star-connected motor does not see.

use super::motor::Ab;
use super::trig;

/// Which command mode a reference is in.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum CommandMode {
    /// An αβ vector held over the period.
    #[default]
    AlphaBetaHold,
    /// A vector rotating at constant speed.
    RotatingPhasor,
    /// Phase-leg duty cycles.
    DutyCycles,
}

/// A voltage vector of constant magnitude rotating at constant speed.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Phasor {
    /// Magnitude |u| \[V\] (amplitude-invariant αβ frame: the phase peak voltage).
    pub amplitude_v: f64,
    /// Angle θ₀ at `epoch_s` \[rad\].
    pub angle_rad: f64,
    /// Electrical angular speed ω [rad/s] (positive: α towards β).
    pub speed_rad_s: f64,
    /// t₀: the simulated time at which the angle is θ₀ \[s\] (the start of the answered period).
    pub epoch_s: f64,
}

impl Phasor {
    /// The vector at simulated time `t` \[s\]: |u|·(cos θ, sin θ), θ = θ₀ + ω·(t − t₀). Measured
    /// from t₀, so the angle keeps its resolution in long runs.
    #[inline(always)]
    pub fn at(&self, t: f64) -> Ab {
        let (s, c) = (self.angle_rad + self.speed_rad_s * (t - self.epoch_s)).sin_cos();
        [self.amplitude_v * c, self.amplitude_v * s]
    }

    /// The vector at the RK4 node times t, t + h/2 and t + h: [`Phasor::at`] at t, then rotated
    /// by ω·h/2 (its sin/cos from the small-angle polynomials of `trig.rs`, libm above 1/8 rad)
    /// and by ω·h (the double angle): one libm sin_cos per step instead of three. The rotated
    /// vectors agree with `at(t + h/2)`, `at(t + h)` to a few ulps of the amplitude (checked
    /// against them in the tests), and are the more accurate in long runs, where the angle
    /// θ₀ + ω·(t − t₀) of `at` rounds to the ulp of a large number.
    #[inline(always)]
    pub fn at_nodes(&self, t: f64, h: f64) -> [Ab; 3] {
        let u = self.at(t);
        let rotate = |(s, c): (f64, f64)| [c * u[0] - s * u[1], s * u[0] + c * u[1]];
        let (s, c) = trig::sin_cos(self.speed_rad_s * (0.5 * h));
        // The rotation by ω·h: the double angle of the one by ω·h/2.
        let full = (2.0 * s * c, c * c - s * s);
        [u, rotate((s, c)), rotate(full)]
    }
}

/// A voltage reference as the inverter stage takes it.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum VoltageReference {
    /// u_α, u_β \[V\], held.
    AlphaBetaHold(Ab),
    /// A rotating vector.
    RotatingPhasor(Phasor),
    /// Leg duty cycles [a, b, c], each 0..1 (fraction of the carrier period the upper switch
    /// conducts).
    DutyCycles([f64; 3]),
}

impl Default for VoltageReference {
    fn default() -> Self {
        Self::AlphaBetaHold([0.0, 0.0])
    }
}

/// Why a reference was refused.
#[derive(Debug, Clone, Copy, PartialEq, Eq, thiserror::Error)]
pub enum ReferenceError {
    /// A field is NaN or infinite.
    #[error("a voltage field is not finite")]
    NotFinite,
    /// A phasor amplitude below zero.
    #[error("the phasor amplitude is negative")]
    NegativeAmplitude,
    /// A duty cycle outside 0..1.
    #[error("a duty cycle is outside 0..1")]
    DutyOutOfRange,
}

impl VoltageReference {
    /// Its command mode.
    pub fn mode(&self) -> CommandMode {
        match self {
            Self::AlphaBetaHold(_) => CommandMode::AlphaBetaHold,
            Self::RotatingPhasor(_) => CommandMode::RotatingPhasor,
            Self::DutyCycles(_) => CommandMode::DutyCycles,
        }
    }

    /// Refuse what no inverter can apply: non-finite fields, a negative amplitude, duty
    /// cycles outside 0..1.
    pub fn check(&self) -> Result<(), ReferenceError> {
        let finite = |v: &[f64]| v.iter().all(|x| x.is_finite());
        match self {
            Self::AlphaBetaHold(u) if !finite(u) => Err(ReferenceError::NotFinite),
            Self::AlphaBetaHold(_) => Ok(()),
            Self::RotatingPhasor(p)
                if !finite(&[p.amplitude_v, p.angle_rad, p.speed_rad_s, p.epoch_s]) =>
            {
                Err(ReferenceError::NotFinite)
            }
            Self::RotatingPhasor(p) if p.amplitude_v < 0.0 => {
                Err(ReferenceError::NegativeAmplitude)
            }
            Self::RotatingPhasor(_) => Ok(()),
            Self::DutyCycles(d) if !finite(d) => Err(ReferenceError::NotFinite),
            Self::DutyCycles(d) if d.iter().any(|x| !(0.0..=1.0).contains(x)) => {
                Err(ReferenceError::DutyOutOfRange)
            }
            Self::DutyCycles(_) => Ok(()),
        }
    }

    /// The reference limited to a voltage magnitude `limit` \[V\], and whether it was limited.
    /// αβ vectors and phasor amplitudes are scaled down to the limit (the direction kept);
    /// duty cycles in 0..1 are within what the DC link can apply by construction (the
    /// hexagon), so they are never limited.
    pub fn limited(self, limit: f64) -> (Self, bool) {
        match self {
            Self::AlphaBetaHold([ua, ub]) => {
                let mag = ua.hypot(ub);
                if mag > limit {
                    let k = limit / mag;
                    (Self::AlphaBetaHold([ua * k, ub * k]), true)
                } else {
                    (self, false)
                }
            }
            Self::RotatingPhasor(p) if p.amplitude_v > limit => (
                Self::RotatingPhasor(Phasor {
                    amplitude_v: limit,
                    ..p
                }),
                true,
            ),
            Self::RotatingPhasor(_) | Self::DutyCycles(_) => (self, false),
        }
    }

    /// What the modulator applies over a step.
    #[inline(always)]
    pub fn waveform(&self) -> Waveform {
        match *self {
            Self::AlphaBetaHold(u) => Waveform::Held(u),
            Self::RotatingPhasor(p) => Waveform::Rotating(p),
            Self::DutyCycles(d) => Waveform::Duty(d),
        }
    }
}

/// The αβ voltage (amplitude-invariant Clarke transform) of leg voltages d·U_dc: the common
/// mode (d_a + d_b + d_c)/3·U_dc drops out, u_α = U_dc·(2d_a − d_b − d_c)/3,
/// u_β = U_dc·(d_b − d_c)/√3.
#[inline(always)]
pub fn duty_to_alpha_beta(d: [f64; 3], dc_link_v: f64) -> Ab {
    let [a, b, c] = d;
    [
        dc_link_v * (2.0 * a - b - c) / 3.0,
        dc_link_v * (b - c) / 3f64.sqrt(),
    ]
}

/// The terminal voltage law of a running inverter over a step.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Waveform {
    /// Constant over the step \[V\].
    Held(Ab),
    /// Rotating continuously.
    Rotating(Phasor),
    /// Leg duty cycles: the average leg voltages d·u_dc at the actual link voltage.
    Duty([f64; 3]),
}

impl Waveform {
    /// The same law with its time dependence evaluated at `t` \[s\]: a rotating vector becomes the
    /// held vector it is at `t` (its angle's sin/cos computed once here, not in each RK4 stage
    /// at that time); held vectors and duty cycles do not depend on time. `frozen_at(t)` applies
    /// bit-identically what `self` applies at `t`.
    #[inline(always)]
    pub fn frozen_at(&self, t: f64) -> Waveform {
        match self {
            Self::Rotating(p) => Self::Held(p.at(t)),
            Self::Held(_) | Self::Duty(_) => *self,
        }
    }

    /// [`Waveform::frozen_at`] at the RK4 node times t, t + h/2 and t + h, a rotating vector
    /// through [`Phasor::at_nodes`] (not bit-identical to `frozen_at` at each node: a few ulps).
    #[inline(always)]
    pub fn frozen_at_nodes(&self, t: f64, h: f64) -> [Waveform; 3] {
        match self {
            Self::Rotating(p) => p.at_nodes(t, h).map(Self::Held),
            Self::Held(_) | Self::Duty(_) => [*self; 3],
        }
    }

    /// The voltage at simulated time `t` \[s\] and actual DC-link voltage `u_dc` \[V\], where a
    /// vector reference (held or rotating) saturates onto the circle `limit_per_volt`·u_dc
    /// (the modulator's linear range, 1/√3 for SVPWM). Duty cycles need no limit: their
    /// average voltage lies in the hexagon the link can apply and follows the link voltage.
    #[inline(always)]
    pub fn applied(&self, t: f64, u_dc: f64, limit_per_volt: f64) -> Ab {
        match self {
            Self::Held(u) => limit_to(*u, u_dc * limit_per_volt),
            Self::Rotating(p) => limit_to(p.at(t), u_dc * limit_per_volt),
            Self::Duty(d) => duty_to_alpha_beta(*d, u_dc),
        }
    }
}

/// `u` scaled onto the circle of radius `limit` if it lies outside.
#[inline(always)]
fn limit_to(u: Ab, limit: f64) -> Ab {
    let mag2 = u[0] * u[0] + u[1] * u[1];
    if mag2 > limit * limit {
        let k = limit / mag2.sqrt();
        [u[0] * k, u[1] * k]
    } else {
        u
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::f64::consts::PI;

    #[test]
    fn phasor_rotates_from_its_epoch() {
        let p = Phasor {
            amplitude_v: 100.0,
            angle_rad: 0.5,
            speed_rad_s: 2.0 * PI * 50.0,
            epoch_s: 3.0,
        };
        let [a, b] = p.at(3.0 + 0.005); // a quarter period later
        assert!((a - 100.0 * (0.5 + PI / 2.0).cos()).abs() < 1e-9);
        assert!((b - 100.0 * (0.5 + PI / 2.0).sin()).abs() < 1e-9);
    }

    /// The node vectors of one step against the phasor evaluated at each node time, early and
    /// late in a run, both directions, a slow and a fast phasor (2.5 kHz: rotation by more
    /// than 1/8 rad per step goes through libm).
    #[test]
    fn node_vectors_agree_with_the_phasor_at_the_node_times() {
        for speed in [2.0 * PI * 50.0, -2.0 * PI * 50.0, 3.0, 2.0 * PI * 2500.0] {
            for t in [0.0, 0.012_345, 987.654_321] {
                let p = Phasor {
                    amplitude_v: 310.0,
                    angle_rad: speed * (t - 1e-4),
                    speed_rad_s: speed,
                    epoch_s: t - 1e-4,
                };
                let h = 50e-6;
                let nodes = p.at_nodes(t, h);
                assert_eq!(nodes[0], p.at(t));
                // Late in a run the angle of `at` itself rounds at ~1e-13 rad.
                let tol = 310.0 * (1e-14 + 2e-16 * (speed * t).abs());
                for (u, tn) in nodes.iter().zip([t, t + 0.5 * h, t + h]) {
                    let d = p.at(tn);
                    assert!(
                        (u[0] - d[0]).abs() < tol && (u[1] - d[1]).abs() < tol,
                        "speed {speed} t {t}: {u:?} vs {d:?}"
                    );
                }
            }
        }
        let w = Waveform::Rotating(Phasor {
            amplitude_v: 1.0,
            angle_rad: 0.0,
            speed_rad_s: 1.0,
            epoch_s: 0.0,
        });
        assert!(matches!(w.frozen_at_nodes(0.0, 1e-4)[2], Waveform::Held(_)));
        let held = Waveform::Held([1.0, 2.0]);
        assert_eq!(held.frozen_at_nodes(0.3, 1e-4), [held; 3]);
    }

    #[test]
    fn duty_cycles_map_to_the_clarke_transform_of_the_leg_voltages() {
        let u_dc = 560.0;
        let d = [0.9, 0.3, 0.2];
        let [ua, ub, uc] = d.map(|x| x * u_dc);
        let [al, be] = duty_to_alpha_beta(d, u_dc);
        // Clarke (amplitude invariant) written from the phase voltages of an isolated star:
        // the phase voltage is the leg voltage minus the neutral's (the mean).
        let n = (ua + ub + uc) / 3.0;
        let (pa, pb, pc) = (ua - n, ub - n, uc - n);
        assert!((al - pa).abs() < 1e-9, "α is the phase a voltage");
        assert!((be - (pb - pc) / 3f64.sqrt()).abs() < 1e-9);
        // Adding a common mode changes nothing.
        let shifted = duty_to_alpha_beta(d.map(|x| x - 0.1), u_dc);
        assert!((shifted[0] - al).abs() < 1e-9 && (shifted[1] - be).abs() < 1e-9);
    }

    #[test]
    fn invalid_references_are_refused_and_oversized_ones_limited() {
        let phasor = |a: f64| {
            VoltageReference::RotatingPhasor(Phasor {
                amplitude_v: a,
                angle_rad: 0.0,
                speed_rad_s: 1.0,
                epoch_s: 0.0,
            })
        };
        assert_eq!(phasor(-1.0).check(), Err(ReferenceError::NegativeAmplitude));
        assert_eq!(phasor(f64::NAN).check(), Err(ReferenceError::NotFinite));
        assert_eq!(
            VoltageReference::DutyCycles([0.5, 1.01, 0.5]).check(),
            Err(ReferenceError::DutyOutOfRange)
        );
        assert_eq!(
            VoltageReference::DutyCycles([0.0, 1.0, 0.5]).check(),
            Ok(())
        );
        let (p, limited) = phasor(500.0).limited(300.0);
        assert!(limited);
        assert_eq!(p, phasor(300.0));
        assert_eq!(phasor(200.0).limited(300.0), (phasor(200.0), false));
    }
}
