//! The grid as a voltage source: what a direct-on-line start applies to a motor.

use crate::wire::DriveCommand;

/// Stator voltage (α, β) \[V\] of a symmetric three-phase grid at time `t_s` \[s\], amplitude
/// `amplitude_v` (phase peak, U_m = √2·U_line/√3), angular frequency `omega_rad_s` [rad/s] and
/// phase sequence `direction` (+1 positive sequence, −1 reversed).
///
/// Sampled once per control period and held, this is a staircase approximation of the grid;
/// [`grid_command`] sends the continuous supply.
#[inline]
pub fn grid_voltage(t_s: f64, amplitude_v: f64, omega_rad_s: f64, direction: f64) -> [f64; 2] {
    let (s, c) = (omega_rad_s * t_s).sin_cos();
    [amplitude_v * c, direction * amplitude_v * s]
}

/// The grid of [`grid_voltage`] as a rotating-phasor command at the start `t_s` \[s\] of the
/// answered control period: amplitude `amplitude_v`, angle `direction`·ω·t_s, speed
/// `direction`·ω. The plant rotates it continuously inside the period (in every RK4 stage), so
/// a direct-on-line start through a controller sees the same continuous supply as the
/// physical grid, not a sample held for the period.
///
/// The plant's built-in grid source (`crane-plant simulate`) and the `dol-controller` example
/// both call this function, so that a lockstep HIL run reproduces `simulate` bit for bit.
#[inline]
pub fn grid_command(t_s: f64, amplitude_v: f64, omega_rad_s: f64, direction: f64) -> DriveCommand {
    let speed = direction * omega_rad_s;
    DriveCommand::rotating_phasor(amplitude_v, speed * t_s, speed)
}

/// Phase peak amplitude \[V\] of a star-connected winding on a grid of `line_voltage_v` rms.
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
    fn grid_command_rotates_with_the_phase_sequence() {
        use crate::wire::controller_to_plant::command_mode;
        let (t, a, w) = (0.0123, 311.0, 314.0);
        for dir in [1.0, -1.0] {
            let c = grid_command(t, a, w, dir);
            assert_eq!(c.mode, command_mode::ROTATING_PHASOR);
            assert!(c.is_enabled());
            let u = [
                c.phasor_amplitude_v * c.phasor_angle_rad.cos(),
                c.phasor_amplitude_v * c.phasor_angle_rad.sin(),
            ];
            let g = grid_voltage(t, a, w, dir);
            assert!((u[0] - g[0]).abs() < 1e-9 && (u[1] - g[1]).abs() < 1e-9);
            assert_eq!(c.phasor_speed_rad_s, dir * w);
        }
    }

    #[test]
    fn reversed_sequence_mirrors_beta() {
        let a = grid_voltage(0.003, 311.0, 314.0, 1.0);
        let b = grid_voltage(0.003, 311.0, 314.0, -1.0);
        assert_eq!(a[0], b[0]);
        assert_eq!(a[1], -b[1]);
    }
}
