//! What a drive's sensors report: phase currents and an incremental encoder.

use super::motor::Ab;

/// Phase currents (a, b, c) of an αβ current (amplitude-invariant inverse Clarke).
#[inline]
pub fn phase_currents(i: Ab) -> [f64; 3] {
    const S: f64 = 0.866_025_403_784_438_6;
    [i[0], -0.5 * i[0] + S * i[1], -0.5 * i[0] - S * i[1]]
}

/// Longest speed window, in control periods.
pub const MAX_WINDOW: usize = 64;

/// An incremental encoder on the motor shaft: angle quantised to its counts, speed from the
/// difference of quantised angles over a window of control periods.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Encoder {
    counts_per_rev: u32,
    window: usize,
    period_s: f64,
    history: [f64; MAX_WINDOW],
    filled: usize,
    head: usize,
}

impl Encoder {
    /// An encoder with `counts_per_rev` (0 = ideal) and a speed window of `window` control
    /// periods of `period_s` each (clamped to 1..MAX_WINDOW − 1).
    pub fn new(counts_per_rev: u32, window: usize, period_s: f64) -> Self {
        Self {
            counts_per_rev,
            window: window.clamp(1, MAX_WINDOW - 1),
            period_s,
            history: [0.0; MAX_WINDOW],
            filled: 0,
            head: 0,
        }
    }

    /// Quantised angle \[rad\] of a true angle.
    pub fn quantise(&self, angle: f64) -> f64 {
        if self.counts_per_rev == 0 {
            return angle;
        }
        let step = std::f64::consts::TAU / f64::from(self.counts_per_rev);
        (angle / step).floor() * step
    }

    /// Sample the true angle once per control period; returns (angle, speed) as measured.
    pub fn sample(&mut self, true_angle: f64) -> (f64, f64) {
        let q = self.quantise(true_angle);
        self.history[self.head] = q;
        let n = self.filled.min(self.window);
        let speed = if n == 0 {
            0.0
        } else {
            let old = self.history[(self.head + MAX_WINDOW - n) % MAX_WINDOW];
            (q - old) / (n as f64 * self.period_s)
        };
        self.head = (self.head + 1) % MAX_WINDOW;
        self.filled = (self.filled + 1).min(MAX_WINDOW);
        (q, speed)
    }

    /// Forget the history (after a reset of the plant).
    pub fn reset(&mut self) {
        self.filled = 0;
        self.head = 0;
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn encoder_speed_is_exact_for_constant_speed_up_to_one_count() {
        let mut e = Encoder::new(8192, 10, 1e-4);
        let w = 95.0;
        let mut last = (0.0, 0.0);
        for k in 0..100 {
            last = e.sample(w * k as f64 * 1e-4);
        }
        let count = std::f64::consts::TAU / 8192.0;
        assert!(
            (last.1 - w).abs() <= count / (10.0 * 1e-4) + 1e-9,
            "{last:?}"
        );
        assert!((last.0 - w * 99e-4).abs() <= count);
    }

    #[test]
    fn phase_currents_sum_to_zero() {
        let p = phase_currents([3.0, -4.0]);
        assert!((p[0] + p[1] + p[2]).abs() < 1e-12);
    }
}
