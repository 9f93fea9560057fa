//! Motion references for positioning with little load sway: a trapezoidal velocity profile and
//! input shapers (ZV, ZVD) tuned to the pendulum's period 2π·√(H/g).

/// A rest-to-rest move of `distance` with bounded velocity and acceleration.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Trapezoid {
    distance: f64,
    v: f64,
    a: f64,
    t_acc: f64,
    t_flat: f64,
}

impl Trapezoid {
    /// A move of `distance` (signed) with speed limit `v_max` > 0 and acceleration `a_max` > 0.
    pub fn new(distance: f64, v_max: f64, a_max: f64) -> Self {
        let d = distance.abs();
        // Triangle if the distance is too short to reach v_max.
        let v = v_max.min((d * a_max).sqrt());
        let t_acc = if a_max > 0.0 { v / a_max } else { 0.0 };
        let t_flat = if v > 0.0 { (d - v * t_acc) / v } else { 0.0 };
        Self {
            distance,
            v,
            a: a_max,
            t_acc,
            t_flat: t_flat.max(0.0),
        }
    }

    /// Duration of the move \[s\].
    pub fn duration(&self) -> f64 {
        2.0 * self.t_acc + self.t_flat
    }

    /// Velocity at time `t` since the start (0 outside the move).
    pub fn velocity(&self, t: f64) -> f64 {
        let s = self.distance.signum();
        let v = if t <= 0.0 || t >= self.duration() {
            0.0
        } else if t < self.t_acc {
            self.a * t
        } else if t < self.t_acc + self.t_flat {
            self.v
        } else {
            self.a * (self.duration() - t)
        };
        s * v
    }
}

/// An input shaper: the reference is the sum of delayed, scaled copies of itself.
#[derive(Debug, Clone, PartialEq)]
pub struct Shaper {
    impulses: Vec<(f64, f64)>,
}

/// Kind of shaper.
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum ShaperKind {
    /// No shaping: the plain profile.
    None,
    /// Zero vibration: two impulses, half a period apart.
    Zv,
    /// Zero vibration and derivative: three impulses; robust to ±20 % frequency error.
    Zvd,
}

impl Shaper {
    /// A shaper for an undamped oscillation of period `period_s`.
    pub fn new(kind: ShaperKind, period_s: f64) -> Self {
        let h = period_s / 2.0;
        let impulses = match kind {
            ShaperKind::None => vec![(0.0, 1.0)],
            ShaperKind::Zv => vec![(0.0, 0.5), (h, 0.5)],
            ShaperKind::Zvd => vec![(0.0, 0.25), (h, 0.5), (2.0 * h, 0.25)],
        };
        Self { impulses }
    }

    /// Extra duration the shaper adds \[s\].
    pub fn delay(&self) -> f64 {
        self.impulses.last().map_or(0.0, |i| i.0)
    }

    /// The shaped value at `t` of a reference given as a function of time.
    pub fn apply(&self, t: f64, reference: impl Fn(f64) -> f64) -> f64 {
        self.impulses
            .iter()
            .map(|&(ti, a)| a * reference(t - ti))
            .sum()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn trapezoid_covers_its_distance() {
        for (d, v, a) in [(10.0, 0.6, 0.3), (-0.5, 0.6, 0.3), (2.0, 1.0, 0.1)] {
            let p = Trapezoid::new(d, v, a);
            let dt = 1e-4;
            let n = (p.duration() / dt).ceil() as usize + 10;
            let s: f64 = (0..n).map(|k| p.velocity((k as f64 + 0.5) * dt) * dt).sum();
            assert!((s - d).abs() < 1e-3 * d.abs().max(1.0), "{s} vs {d}");
        }
    }

    /// An undamped pendulum driven by the trolley acceleration ends the move at rest with ZV
    /// shaping; without it, it keeps swinging.
    #[test]
    fn shaped_move_leaves_no_residual_swing() {
        let w = (9.81f64 / 10.0).sqrt();
        let period = 2.0 * std::f64::consts::PI / w;
        let residual = |kind| {
            let p = Trapezoid::new(10.0, 0.6, 0.3);
            let sh = Shaper::new(kind, period);
            let (dt, mut th, mut om) = (1e-3, 0.0f64, 0.0f64);
            let end = p.duration() + sh.delay();
            let mut t = 0.0;
            let mut v_prev = 0.0;
            while t < end + 2.0 * period {
                let v = sh.apply(t, |s| p.velocity(s));
                let acc = (v - v_prev) / dt;
                v_prev = v;
                // θ'' = −ω²θ − acc/H (small angles)
                om += dt * (-w * w * th - acc / 10.0);
                th += dt * om;
                t += dt;
            }
            (th * th + (om / w).powi(2)).sqrt()
        };
        let plain = residual(ShaperKind::None);
        let zv = residual(ShaperKind::Zv);
        let zvd = residual(ShaperKind::Zvd);
        assert!(
            zv < 0.05 * plain && zvd < 0.05 * plain,
            "{plain} {zv} {zvd}"
        );
    }
}
