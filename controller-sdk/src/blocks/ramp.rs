//! Rate limiter: a setpoint that follows its target at a bounded rate.

/// Follows `target` at no more than `rate` units per second.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Ramp {
    /// Largest rate of change [units/s].
    pub rate: f64,
    value: f64,
}

impl Ramp {
    /// A ramp at `initial` with the given rate.
    pub fn new(rate: f64, initial: f64) -> Self {
        Self {
            rate,
            value: initial,
        }
    }

    /// Advance by `dt` \[s\] toward `target`; returns the new value.
    pub fn step(&mut self, target: f64, dt: f64) -> f64 {
        let max_step = self.rate.abs() * dt;
        self.value += (target - self.value).clamp(-max_step, max_step);
        self.value
    }

    /// Current value.
    pub fn value(&self) -> f64 {
        self.value
    }

    /// Jump to `value`.
    pub fn reset(&mut self, value: f64) {
        self.value = value;
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn ramp_reaches_target_at_the_rate_and_stays() {
        let mut r = Ramp::new(10.0, 0.0);
        let mut t = 0.0f64;
        while r.value() < 50.0 {
            r.step(50.0, 1e-3);
            t += 1e-3;
            assert!(t < 10.0);
        }
        assert!((t - 5.0).abs() < 2e-3, "t = {t}");
        assert_eq!(r.step(50.0, 1e-3), 50.0);
        assert_eq!(r.step(40.0, 0.5), 45.0);
    }
}
