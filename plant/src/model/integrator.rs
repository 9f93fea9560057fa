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
    // Element-wise loops over plain slices: the same floating-point operations in the same
    // order as `y + k·h` on the vectors (bit-identical), without nalgebra's per-element
    // iterator bookkeeping.
    let half = 0.5 * h;
    let t_mid = t + half;
    let k1 = f(t, y);
    let k2 = f(t_mid, &axpy(y, &k1, half));
    let k3 = f(t_mid, &axpy(y, &k2, half));
    let k4 = f(t + h, &axpy(y, &k3, h));
    let sixth = h / 6.0;
    let (k1, k2, k3, k4) = (k1.as_slice(), k2.as_slice(), k3.as_slice(), k4.as_slice());
    for (i, yi) in y.as_mut_slice().iter_mut().enumerate() {
        *yi += (k1[i] + (k2[i] + k3[i]) * 2.0 + k4[i]) * sixth;
    }
}

/// `y + k·h`.
#[inline(always)]
fn axpy<const N: usize>(y: &SVector<f64, N>, k: &SVector<f64, N>, h: f64) -> SVector<f64, N> {
    let mut out = *y;
    for (o, ki) in out.as_mut_slice().iter_mut().zip(k.as_slice()) {
        *o += ki * h;
    }
    out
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
