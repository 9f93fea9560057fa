//! Fixed-step explicit integrators over a stack-allocated state.

use nalgebra::SVector;

/// One classical Runge–Kutta (RK4) step of `dy/dt = f(y)` with step `h`, in place.
/// The right-hand side is autonomous within a step: the plant's inputs are held over it.
/// Four evaluations of `f`, no heap allocation.
#[inline(always)]
pub fn rk4_step<const N: usize>(
    y: &mut SVector<f64, N>,
    h: f64,
    mut f: impl FnMut(&SVector<f64, N>) -> SVector<f64, N>,
) {
    let k1 = f(y);
    let k2 = f(&(*y + k1 * (0.5 * h)));
    let k3 = f(&(*y + k2 * (0.5 * h)));
    let k4 = f(&(*y + k3 * h));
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
                rk4_step(&mut y, h, |y| SVector::<f64, 2>::new(y[1], -y[0]));
            }
            ((y[0] - 1f64.cos()).powi(2) + (y[1] + 1f64.sin()).powi(2)).sqrt()
        };
        let ratio = err(20) / err(40);
        assert!((ratio - 16.0).abs() < 1.0, "ratio {ratio}");
    }
}
