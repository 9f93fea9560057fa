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

/// [`rk4_step`] with the derivative written into buffers of the integrator instead of returned,
/// and told which of the three distinct node times a stage is at: `f(node, t, y, dy)` with
/// node 0 at t, node 1 at t + h/2 (stages 2 and 3) and node 2 at t + h, so that an input that
/// depends only on time (a rotating phasor) can be evaluated once per node by the caller. The
/// same floating-point operations in the same order as [`rk4_step`] (bit-identical results),
/// without moving 4 stage vectors and 3 intermediate states through return values.
#[inline(always)]
pub fn rk4_step_nodes<const N: usize>(
    y: &mut SVector<f64, N>,
    t: f64,
    h: f64,
    mut f: impl FnMut(usize, f64, &SVector<f64, N>, &mut SVector<f64, N>),
) {
    let half = 0.5 * h;
    let t_mid = t + half;
    // The four stages and the intermediate state, zeroed in one go.
    let mut buffers = [SVector::<f64, N>::zeros(); 5];
    let [k1, k2, k3, k4, tmp] = &mut buffers;
    f(0, t, y, k1);
    axpy_into(tmp, y, k1, half);
    f(1, t_mid, tmp, k2);
    axpy_into(tmp, y, k2, half);
    f(1, t_mid, tmp, k3);
    axpy_into(tmp, y, k3, h);
    f(2, t + h, tmp, k4);
    let sixth = h / 6.0;
    let (k1, k2, k3, k4) = (k1.as_slice(), k2.as_slice(), k3.as_slice(), k4.as_slice());
    for (i, yi) in y.as_mut_slice().iter_mut().enumerate() {
        *yi += (k1[i] + (k2[i] + k3[i]) * 2.0 + k4[i]) * sixth;
    }
}

/// `out = y + k·h` (the same operation as [`axpy`]).
#[inline(always)]
fn axpy_into<const N: usize>(
    out: &mut SVector<f64, N>,
    y: &SVector<f64, N>,
    k: &SVector<f64, N>,
    h: f64,
) {
    for ((o, yi), ki) in out
        .as_mut_slice()
        .iter_mut()
        .zip(y.as_slice())
        .zip(k.as_slice())
    {
        *o = yi + ki * h;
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

    /// The node form gives the same bits as the closure form, and reports nodes 0, 1, 1, 2 at
    /// the times t, t + h/2, t + h/2, t + h.
    #[test]
    fn node_form_is_bit_identical_to_the_closure_form() {
        let f = |t: f64, y: &SVector<f64, 3>| {
            SVector::<f64, 3>::new(y[1], -y[0] * (1.0 + 0.1 * t.sin()), (y[0] * y[2]).cos())
        };
        let mut a = SVector::<f64, 3>::new(1.0, 0.2, -0.3);
        let mut b = a;
        let h = 0.013;
        let mut seen = Vec::new();
        for k in 0..500 {
            let t = f64::from(k) * h;
            rk4_step(&mut a, t, h, f);
            rk4_step_nodes(&mut b, t, h, |node, ts, y, dy| {
                if k == 0 {
                    seen.push((node, ts));
                }
                *dy = f(ts, y);
            });
        }
        assert_eq!(a, b);
        assert_eq!(seen, [(0, 0.0), (1, 0.5 * h), (1, 0.5 * h), (2, h)]);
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
