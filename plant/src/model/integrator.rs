//! Fixed-step explicit integrators over a stack-allocated state.

use nalgebra::SVector;

/// One classical Runge–Kutta (RK4) step of `dy/dt = f(t, y)` from time `t` with step `h`, in
/// place. The stages are evaluated at the times t, t + h/2, t + h/2 and t + h (the nodes
/// c = 0, ½, ½, 1), so an input that is a function of time (a rotating voltage phasor, the
/// grid) is continuous inside the step. Four evaluations of `f`, no heap allocation.
#[inline(always)]
pub fn rk4_step<const N: usize>(
    y: &mut SVector<f64, N>,
    t: f64,
    h: f64,
    mut f: impl FnMut(f64, &SVector<f64, N>) -> SVector<f64, N>,
) {
    let t_mid = t + 0.5 * h;
    let k1 = f(t, y);
    let k2 = f(t_mid, &(*y + k1 * (0.5 * h)));
    let k3 = f(t_mid, &(*y + k2 * (0.5 * h)));
    let k4 = f(t + h, &(*y + k3 * h));
    *y += (k1 + (k2 + k3) * 2.0 + k4) * (h / 6.0);
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Harmonic oscillator: global error at t = 1 falls ≈ 16× per halving of h.
    #[test]
    fn rk4_is_fourth_order_on_harmonic_oscillator() {
        let err = |n: u32| {
            let mut y = SVector::<f64, 2>::new(1.0, 0.0);
            let h = 1.0 / f64::from(n);
            for _ in 0..n {
                rk4_step(&mut y, 0.0, h, |_, y| SVector::<f64, 2>::new(y[1], -y[0]));
            }
            ((y[0] - 1f64.cos()).powi(2) + (y[1] + 1f64.sin()).powi(2)).sqrt()
        };
        let ratio = err(20) / err(40);
        assert!((ratio - 16.0).abs() < 1.0, "ratio {ratio}");
    }

    /// A time-dependent right-hand side y' = cos(t): fourth order only if every stage is
    /// evaluated at its own node time (a held t would make it first order).
    #[test]
    fn rk4_evaluates_stages_at_their_node_times() {
        let err = |n: u32| {
            let mut y = SVector::<f64, 1>::new(0.0);
            let h = 1.0 / f64::from(n);
            for k in 0..n {
                rk4_step(&mut y, f64::from(k) * h, h, |t, _| {
                    SVector::<f64, 1>::new(t.cos())
                });
            }
            (y[0] - 1f64.sin()).abs()
        };
        let ratio = err(20) / err(40);
        assert!((ratio - 16.0).abs() < 1.5, "ratio {ratio}");
    }
}
