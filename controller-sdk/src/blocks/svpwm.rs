//! Space-vector PWM as carrier-based PWM with min-max zero-sequence injection: an αβ voltage
//! reference and the DC-link voltage → the three leg duty cycles of a two-level inverter
//! (`DriveCommand::duty_cycles`).
//!
//! The phase references of the inverse Clarke transform are shifted by the common mode
//! −(max + min)/2, which centres them in the DC link and stretches the linear range from
//! U_dc/2 (sinusoidal PWM) to U_dc/√3, the circle inscribed in the voltage hexagon. The motor
//! does not see the common mode, so the average αβ voltage of the duty cycles is the reference.
//! A reference outside the circle is scaled onto it, keeping its direction.

use super::transforms::inverse_clarke;

/// Duty cycles of one modulation.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Modulation {
    /// Leg duty cycles [a, b, c], each in 0..1.
    pub duty: [f64; 3],
    /// Whether the reference was outside the linear range and scaled onto its edge.
    pub saturated: bool,
}

/// Duty cycles for the αβ reference `u` \[V\] (amplitude-invariant frame) at DC-link voltage
/// `u_dc` \[V\]. A non-positive or non-finite `u_dc`, or a non-finite reference, gives the zero
/// vector (all legs at 0.5), flagged saturated.
pub fn svpwm(u: [f64; 2], u_dc: f64) -> Modulation {
    let zero = Modulation {
        duty: [0.5; 3],
        saturated: true,
    };
    if !(u_dc.is_finite() && u_dc > 0.0 && u[0].is_finite() && u[1].is_finite()) {
        return zero;
    }
    let limit = u_dc / 3f64.sqrt();
    let mag = u[0].hypot(u[1]);
    let (u, saturated) = if mag > limit {
        ([u[0] * limit / mag, u[1] * limit / mag], true)
    } else {
        (u, false)
    };
    let phase = inverse_clarke(u);
    let hi = phase[0].max(phase[1]).max(phase[2]);
    let lo = phase[0].min(phase[1]).min(phase[2]);
    let common = -0.5 * (hi + lo);
    Modulation {
        duty: phase.map(|v| (0.5 + (v + common) / u_dc).clamp(0.0, 1.0)),
        saturated,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The average αβ voltage of leg voltages duty·U_dc, written out independently of the
    /// SDK's transforms: phase voltage = leg voltage − star-point voltage (the mean).
    fn average_ab(d: [f64; 3], u_dc: f64) -> [f64; 2] {
        let leg = d.map(|x| x * u_dc);
        let n = (leg[0] + leg[1] + leg[2]) / 3.0;
        let (a, b, c) = (leg[0] - n, leg[1] - n, leg[2] - n);
        [a, (b - c) / 3f64.sqrt()]
    }

    fn references() -> impl Iterator<Item = (f64, f64)> {
        // Magnitude fractions of U_dc/√3 and angles all round, including the hexagon's
        // sector edges.
        (0..=20).flat_map(|m| {
            (0..72).map(move |k| {
                (
                    m as f64 / 20.0 * (1.0 - 1e-12),
                    k as f64 * 5f64.to_radians(),
                )
            })
        })
    }

    #[test]
    fn average_voltage_equals_the_reference_inside_the_inscribed_circle() {
        let u_dc = 560.0;
        let limit = u_dc / 3f64.sqrt();
        for (m, th) in references() {
            let u = [m * limit * th.cos(), m * limit * th.sin()];
            let out = svpwm(u, u_dc);
            assert!(!out.saturated, "{m} {th}");
            assert!(out.duty.iter().all(|d| (0.0..=1.0).contains(d)));
            let avg = average_ab(out.duty, u_dc);
            assert!(
                (avg[0] - u[0]).abs() < 1e-9 && (avg[1] - u[1]).abs() < 1e-9,
                "{u:?} → {avg:?}"
            );
        }
        // On the circle, where a line-to-line voltage peaks (30°), one leg is at each rail: the
        // range is fully used, so the circle is the edge of the linear range.
        let th = std::f64::consts::FRAC_PI_6;
        let full = svpwm([limit * th.cos(), limit * th.sin()], u_dc);
        let hi = full.duty.iter().copied().fold(0.0, f64::max);
        let lo = full.duty.iter().copied().fold(1.0, f64::min);
        assert!((hi - 1.0).abs() < 1e-12 && lo.abs() < 1e-12, "{full:?}");
    }

    #[test]
    fn saturates_onto_the_circle_outside_it() {
        let u_dc = 560.0;
        let limit = u_dc / 3f64.sqrt();
        for k in 0..72 {
            let th = k as f64 * 5f64.to_radians();
            let u = [1.5 * limit * th.cos(), 1.5 * limit * th.sin()];
            let out = svpwm(u, u_dc);
            assert!(out.saturated);
            let avg = average_ab(out.duty, u_dc);
            assert!((avg[0].hypot(avg[1]) - limit).abs() < 1e-9, "{avg:?}");
            assert!((avg[1].atan2(avg[0]) - u[1].atan2(u[0])).abs() < 1e-9);
        }
        // Sinusoidal PWM without injection would already clip at U_dc/2 = 280 V: 300 V is
        // linear here.
        assert!(!svpwm([300.0, 0.0], u_dc).saturated);
    }

    #[test]
    fn nonsense_inputs_give_the_zero_vector() {
        assert_eq!(svpwm([1.0, 0.0], 0.0).duty, [0.5; 3]);
        assert_eq!(svpwm([f64::NAN, 0.0], 560.0).duty, [0.5; 3]);
    }
}
