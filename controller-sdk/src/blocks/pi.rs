//! PI controller with output limits and anti-windup (conditional integration), discrete
//! with the control period.

/// A PI controller `u = kp·e + ki·∫e`, limited to `[min, max]`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Pi {
    /// Proportional gain.
    pub kp: f64,
    /// Integral gain [1/s].
    pub ki: f64,
    /// Lower output limit.
    pub min: f64,
    /// Upper output limit.
    pub max: f64,
    integral: f64,
}

impl Pi {
    /// A PI with gains and symmetric limit ±`limit`.
    pub fn new(kp: f64, ki: f64, limit: f64) -> Self {
        Self {
            kp,
            ki,
            min: -limit,
            max: limit,
            integral: 0.0,
        }
    }

    /// Set the output limits (e.g. a voltage limit that depends on the other axis).
    pub fn set_limits(&mut self, min: f64, max: f64) {
        self.min = min;
        self.max = max;
    }

    /// One step with error `e` over `dt` \[s\]; `feedforward` is added before limiting.
    /// Anti-windup by conditional integration: while the output is limited the integrator
    /// only moves in the direction that leaves the limit.
    pub fn step(&mut self, e: f64, dt: f64, feedforward: f64) -> f64 {
        let candidate = self.integral + self.ki * e * dt;
        let unlimited = self.kp * e + candidate + feedforward;
        let out = unlimited.clamp(self.min, self.max);
        let leaves_limit = (unlimited > self.max && e < 0.0) || (unlimited < self.min && e > 0.0);
        if unlimited == out || leaves_limit {
            self.integral = candidate;
        }
        out
    }

    /// The integrator's state.
    pub fn integral(&self) -> f64 {
        self.integral
    }

    /// Reset the integrator to `value`.
    pub fn reset(&mut self, value: f64) {
        self.integral = value;
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn integral_action_removes_steady_state_error() {
        // First-order plant y' = (u − y)/τ, setpoint 1.
        let mut pi = Pi::new(2.0, 20.0, 10.0);
        let (mut y, dt, tau) = (0.0, 1e-3, 0.1);
        for _ in 0..5000 {
            let u = pi.step(1.0 - y, dt, 0.0);
            y += dt * (u - y) / tau;
        }
        assert!((y - 1.0).abs() < 1e-6, "y = {y}");
    }

    #[test]
    fn output_is_limited_and_does_not_wind_up() {
        let mut pi = Pi::new(1.0, 100.0, 1.0);
        for _ in 0..10_000 {
            assert!(pi.step(5.0, 1e-3, 0.0) <= 1.0);
        }
        assert!(
            pi.integral() <= 1.0 + 1e-12,
            "integrator bounded: {}",
            pi.integral()
        );
        // After the error reverses, the output leaves the limit at once (no wound-up delay).
        let out = pi.step(-0.5, 1e-3, 0.0);
        assert!(out < 1.0, "out {out}");
    }
}
