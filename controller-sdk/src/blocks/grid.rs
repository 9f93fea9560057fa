//! The grid as a voltage source: what a direct-on-line start applies to a motor.

/// Stator voltage (α, β) [V] of a symmetric three-phase grid at time `t_s` [s], amplitude
/// `amplitude_v` (phase peak, U_m = √2·U_line/√3), angular frequency `omega_rad_s` [rad/s] and
/// phase sequence `direction` (+1 positive sequence, −1 reversed).
///
/// The plant's built-in grid source and the SDK's direct-on-line controller both call this
/// function, so that the HIL path reproduces `crane-plant simulate` bit for bit.
#[inline]
pub fn grid_voltage(t_s: f64, amplitude_v: f64, omega_rad_s: f64, direction: f64) -> [f64; 2] {
    let (s, c) = (omega_rad_s * t_s).sin_cos();
    [amplitude_v * c, direction * amplitude_v * s]
}

/// Phase peak amplitude [V] of a star-connected winding on a grid of `line_voltage_v` rms.
#[inline]
pub fn phase_amplitude(line_voltage_v: f64) -> f64 {
    line_voltage_v * (2.0f64 / 3.0).sqrt()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn amplitude_of_380_v_grid_is_310_v() {
        // 380 V line = 219.4 V phase rms (the paper rounds to 220 V): 310.3 V peak.
        assert!((phase_amplitude(380.0) - 380.0 / 3f64.sqrt() * 2f64.sqrt()).abs() < 1e-12);
        assert!((phase_amplitude(380.0) - 220.0 * 2f64.sqrt()).abs() < 1.0);
        let u = grid_voltage(0.0123, 311.0, 314.0, 1.0);
        assert!((u[0].hypot(u[1]) - 311.0).abs() < 1e-9);
    }

    #[test]
    fn reversed_sequence_mirrors_beta() {
        let a = grid_voltage(0.003, 311.0, 314.0, 1.0);
        let b = grid_voltage(0.003, 311.0, 314.0, -1.0);
        assert_eq!(a[0], b[0]);
        assert_eq!(a[1], -b[1]);
    }
}
