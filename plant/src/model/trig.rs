//! sin and cos of the small angles the model evaluates in every RK4 stage (the load's angle
//! φ − ψ behind the slewing part, a phasor's rotation over a fraction of a step), without a
//! libm call; and tanh of the friction, brake and gear regularisations ([`tanh`]).
//!
//! For |x| ≤ [`SMALL_ANGLE`] the Taylor series truncated after x¹¹ (sin) and x¹² (cos) is
//! exact to better than 10⁻¹⁹ relative (the first omitted terms, x¹³/13! and x¹⁴/14!, are
//! below 3·10⁻²¹ at x = 1/8); evaluated by Horner's rule in x², its rounding error stays
//! within about half an ulp, because the final addition to x (sin) or to 1 (cos) adds a
//! correction of at most 3·10⁻³ relative. So the result is within one ulp of the exact
//! value, as glibc's is, but not always the same bits (`docs/model.md`, "Numerics"). Larger
//! angles go to `f64::sin_cos`.

/// Largest |x| \[rad\] answered by the polynomials.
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

/// Below this |x|, [`tanh`] sums its series.
const TANH_SERIES: f64 = 0.55;

/// Taylor coefficients of tanh after x: 2^2n·(2^2n − 1)·B_2n/(2n)! for x^3 … x^41 (the
/// first omitted term is below 2·10⁻¹⁸ relative at |x| = 0.55).
const TANH_COEFFS: [f64; 19] = [
    -0.3333333333333333,     // x^3
    0.13333333333333333,     // x^5
    -0.05396825396825397,    // x^7
    0.021869488536155203,    // x^9
    -0.008863235529902197,   // x^11
    0.003592128036572481,    // x^13
    -0.0014558343870513183,  // x^15
    0.000590027440945586,    // x^17
    -0.00023912911424355248, // x^19
    9.691537956929451e-05,   // x^21
    -3.927832388331683e-05,  // x^23
    1.5918905069328964e-05,  // x^25
    -6.451689215655431e-06,  // x^27
    2.6147711512907546e-06,  // x^29
    -1.0597268320104654e-06, // x^31
    4.294911078273806e-07,   // x^33
    -1.7406618963571648e-07, // x^35
    7.054636946400968e-08,   // x^37
    -2.859136662305254e-08,  // x^39
];

/// tanh(x) within two ulps of glibc's (itself within one of the exact value), in fewer than
/// half its instructions (glibc's tanh goes through expm1). For |x| < 0.55 the Taylor series,
/// by Horner in x² (the correction to x is at most a tenth of it, so its rounding adds little
/// to the final addition's half ulp); above, 1 − 2t/(1 + t) with t = e^(−2|x|), where the
/// subtracted quotient is at most 1/2 of a result of at least 1/2. tanh(±0) = +0; NaN stays
/// NaN.
#[inline(always)]
pub fn tanh(x: f64) -> f64 {
    let a = x.abs();
    if a < TANH_SERIES {
        let x2 = x * x;
        // Near zero (a held brake, a gear at rest) the series through x¹⁵ suffices: its first
        // omitted term is below 10⁻¹⁹ relative for |x| < 0.1.
        let p = if a < TANH_SHORT_SERIES {
            horner(&TANH_COEFFS[..TANH_SHORT_TERMS], x2)
        } else {
            horner(&TANH_COEFFS, x2)
        };
        return x + x * x2 * p;
    }
    let t = (-2.0 * a).exp();
    (1.0 - 2.0 * t / (1.0 + t)).copysign(x)
}

/// Below this |x|, [`tanh`] sums only the first [`TANH_SHORT_TERMS`] coefficients.
const TANH_SHORT_SERIES: f64 = 0.1;
const TANH_SHORT_TERMS: usize = 7;

/// c₀ + x2·(c₁ + x2·(c₂ + …)).
#[inline(always)]
fn horner(c: &[f64], x2: f64) -> f64 {
    let (last, rest) = c.split_last().expect("non-empty");
    rest.iter().rev().fold(*last, |p, &ci| ci + x2 * p)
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

    /// Ulp distance that also accepts opposite-signed zeros.
    fn ulps_any(a: f64, b: f64) -> u64 {
        if a == b {
            0
        } else {
            ulps(a, b)
        }
    }

    /// Against glibc's tanh on a log grid from 1e-300 to 30 in both signs and a dense linear
    /// grid across the series' edge: at most two ulps apart.
    #[test]
    fn tanh_within_two_ulps_of_libm() {
        let mut worst = 0;
        let mut xs: Vec<f64> = (0..=30_000)
            .map(|k| 10f64.powf(-300.0 + 301.5 * f64::from(k) / 30_000.0))
            .collect();
        xs.extend((0..=100_000).map(|k| 0.5 + 0.1 * f64::from(k) / 100_000.0));
        xs.extend((0..=100_000).map(|k| 25.0 * f64::from(k) / 100_000.0));
        for x in xs {
            for x in [x, -x] {
                let d = ulps_any(tanh(x), x.tanh());
                assert!(d <= 2, "tanh({x:e}) = {:e}, libm {:e}", tanh(x), x.tanh());
                worst = worst.max(d);
            }
        }
        assert!(
            worst >= 1,
            "some rounding differs (else the test proves nothing)"
        );
    }

    #[test]
    fn tanh_limits_and_special_values() {
        assert_eq!(tanh(0.0), 0.0);
        assert_eq!(tanh(1e-300), 1e-300);
        assert_eq!(tanh(25.0), 1.0);
        assert_eq!(tanh(-25.0), -1.0);
        assert_eq!(tanh(f64::INFINITY), 1.0);
        assert_eq!(tanh(f64::NEG_INFINITY), -1.0);
        assert!(tanh(f64::NAN).is_nan());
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
