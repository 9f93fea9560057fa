//! sin and cos of the small angles the model evaluates in every RK4 stage (the load's angle
//! φ − ψ behind the slewing part, a phasor's rotation over a fraction of a step), without a
//! libm call.
//!
//! For |x| ≤ [`SMALL_ANGLE`] the Taylor series truncated after x¹¹ (sin) and x¹² (cos) is
//! exact to better than 10⁻¹⁹ relative (the first omitted terms, x¹³/13! and x¹⁴/14!, are
//! below 3·10⁻²¹ at x = 1/8); evaluated by Horner's rule in x², its rounding error stays
//! within about half an ulp, because the final addition to x (sin) or to 1 (cos) adds a
//! correction of at most 3·10⁻³ relative. So the result is within one ulp of the exact
//! value, as glibc's is, but not always the same bits (`docs/model.md`, "Numerics"). Larger
//! angles go to `f64::sin_cos`.

/// Largest |x| [rad] answered by the polynomials.
pub const SMALL_ANGLE: f64 = 0.125;

const S3: f64 = -1.0 / 6.0;
const S5: f64 = 1.0 / 120.0;
const S7: f64 = -1.0 / 5040.0;
const S9: f64 = 1.0 / 362_880.0;
const S11: f64 = -1.0 / 39_916_800.0;
const C2: f64 = -0.5;
const C4: f64 = 1.0 / 24.0;
const C6: f64 = -1.0 / 720.0;
const C8: f64 = 1.0 / 40_320.0;
const C10: f64 = -1.0 / 3_628_800.0;
const C12: f64 = 1.0 / 479_001_600.0;

/// (sin x, cos x), within one ulp of the exact values for every finite x.
#[inline(always)]
pub fn sin_cos(x: f64) -> (f64, f64) {
    if x.abs() > SMALL_ANGLE {
        // Also ±∞ (NaN fails the comparison and propagates through the polynomials).
        return x.sin_cos();
    }
    let x2 = x * x;
    let s = x + x * x2 * (S3 + x2 * (S5 + x2 * (S7 + x2 * (S9 + x2 * S11))));
    let c = 1.0 + x2 * (C2 + x2 * (C4 + x2 * (C6 + x2 * (C8 + x2 * (C10 + x2 * C12)))));
    (s, c)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Distance in ulps between two finite floats of the same sign.
    fn ulps(a: f64, b: f64) -> u64 {
        if a == b {
            return 0;
        }
        assert_eq!(a.is_sign_negative(), b.is_sign_negative(), "{a} {b}");
        a.to_bits().abs_diff(b.to_bits())
    }

    /// Against glibc (itself within one ulp of the exact value): never more than one ulp apart,
    /// on a dense grid of the polynomial range and across its edge.
    #[test]
    fn within_one_ulp_of_libm() {
        let n = 200_000;
        let mut differing = 0;
        for k in -n..=n {
            let x = 0.13 * f64::from(k) / f64::from(n);
            let (s, c) = sin_cos(x);
            let (ls, lc) = x.sin_cos();
            assert!(
                ulps(s, ls) <= 1 && ulps(c, lc) <= 1,
                "x = {x:e}: {s:e} {ls:e} {c:e} {lc:e}"
            );
            differing += usize::from(s != ls || c != lc);
        }
        // Mostly the same bits; the rest one ulp apart.
        assert!(differing < (n as usize) / 5, "{differing} of {}", 2 * n + 1);
    }

    #[test]
    fn tiny_signed_zero_and_non_finite_arguments() {
        assert_eq!(sin_cos(0.0), (0.0, 1.0));
        // sin(−0) comes out as +0 (the correction term is +0): the same value.
        assert_eq!(sin_cos(-0.0), (0.0, 1.0));
        assert_eq!(sin_cos(1e-300), (1e-300, 1.0));
        assert_eq!(sin_cos(5e-324), (5e-324, 1.0));
        let (s, c) = sin_cos(f64::NAN);
        assert!(s.is_nan() && c.is_nan());
        let (s, c) = sin_cos(f64::INFINITY);
        assert!(s.is_nan() && c.is_nan());
        assert_eq!(sin_cos(2.0), 2f64.sin_cos());
    }
}
