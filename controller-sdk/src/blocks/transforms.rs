//! Clarke and Park transforms (amplitude-invariant, as the plant's αβ frame).

use std::f64::consts::FRAC_1_SQRT_2;

const SQRT3_2: f64 = 0.866_025_403_784_438_6;
const INV_SQRT3: f64 = 0.577_350_269_189_625_8;

/// Phase quantities (a, b, c) → (α, β), amplitude-invariant: α = a, β = (b − c)/√3
/// (a + b + c = 0 assumed).
#[inline]
pub fn clarke(a: f64, b: f64, c: f64) -> [f64; 2] {
    [(2.0 * a - b - c) / 3.0, (b - c) * INV_SQRT3]
}

/// (α, β) → phase quantities (a, b, c).
#[inline]
pub fn inverse_clarke(ab: [f64; 2]) -> [f64; 3] {
    let [al, be] = ab;
    [al, -0.5 * al + SQRT3_2 * be, -0.5 * al - SQRT3_2 * be]
}

/// (α, β) → (d, q) in a frame at angle `theta` \[rad\].
#[inline]
pub fn park(ab: [f64; 2], theta: f64) -> [f64; 2] {
    let (s, c) = theta.sin_cos();
    [c * ab[0] + s * ab[1], -s * ab[0] + c * ab[1]]
}

/// (d, q) at angle `theta` → (α, β).
#[inline]
pub fn inverse_park(dq: [f64; 2], theta: f64) -> [f64; 2] {
    let (s, c) = theta.sin_cos();
    [c * dq[0] - s * dq[1], s * dq[0] + c * dq[1]]
}

/// RMS of a balanced phase quantity of amplitude |(α, β)|.
#[inline]
pub fn rms_of_amplitude(amplitude: f64) -> f64 {
    amplitude * FRAC_1_SQRT_2
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn clarke_round_trips_and_keeps_amplitude() {
        let theta: f64 = 0.7;
        let amp = 10.0;
        let abc = [
            amp * theta.cos(),
            amp * (theta - 2.0 * std::f64::consts::PI / 3.0).cos(),
            amp * (theta + 2.0 * std::f64::consts::PI / 3.0).cos(),
        ];
        let ab = clarke(abc[0], abc[1], abc[2]);
        assert!((ab[0].hypot(ab[1]) - amp).abs() < 1e-12);
        assert!((ab[1].atan2(ab[0]) - theta).abs() < 1e-12);
        let back = inverse_clarke(ab);
        for k in 0..3 {
            assert!((back[k] - abc[k]).abs() < 1e-12);
        }
    }

    #[test]
    fn park_aligns_a_vector_with_d() {
        let ab = inverse_park([3.0, 4.0], 1.1);
        let dq = park(ab, 1.1);
        assert!((dq[0] - 3.0).abs() < 1e-12 && (dq[1] - 4.0).abs() < 1e-12);
        let rotating = [5.0 * 0.3f64.cos(), 5.0 * 0.3f64.sin()];
        let d = park(rotating, 0.3);
        assert!((d[0] - 5.0).abs() < 1e-12 && d[1].abs() < 1e-12);
    }
}
