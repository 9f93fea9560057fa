//! The paper's Table 1 characteristics, accumulated sample by sample.
//!
//! Definitions (also in `docs/model.md`):
//! - amplitude of a quantity: max |value| over the run (sway along / perpendicular to the boom,
//!   rope elongation rβ − z, tower twist α − φ);
//! - max torque / force: max |value|; RMS: √(mean of squares) over all samples;
//! - max power: the largest electrical input power of the motor (consumption peak).

use serde::{Deserialize, Serialize};

/// One sample of what Table 1 is computed from.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Sample {
    /// Sway along the boom \[rad\].
    pub sway_along_rad: f64,
    /// Sway perpendicular to the boom \[rad\].
    pub sway_perpendicular_rad: f64,
    /// Rope elongation rβ − z \[m\].
    pub rope_elongation_m: f64,
    /// Tower (slewing drive) twist α − φ \[rad\].
    pub tower_twist_rad: f64,
    /// Derricking motor torque [N·m].
    pub derrick_torque_nm: f64,
    /// Slewing motor torque [N·m].
    pub slew_torque_nm: f64,
    /// Rope force \[N\].
    pub rope_force_n: f64,
    /// Tower torque [N·m].
    pub tower_torque_nm: f64,
    /// Derricking motor electrical power \[W\].
    pub derrick_power_w: f64,
    /// Slewing motor electrical power \[W\].
    pub slew_power_w: f64,
}

/// Table 1 of the paper, as this model computes it.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
pub struct Characteristics {
    /// Amplitude of the sway along the boom \[rad\].
    pub sway_along_boom_amplitude_rad: f64,
    /// Amplitude of the sway perpendicular to the boom \[rad\].
    pub sway_perpendicular_amplitude_rad: f64,
    /// Amplitude of the rope's elastic elongation \[m\].
    pub rope_elastic_amplitude_m: f64,
    /// Amplitude of the tower's elastic twist \[rad\].
    pub tower_elastic_amplitude_rad: f64,
    /// Max |torque| of the derricking motor [N·m].
    pub derrick_motor_torque_max_nm: f64,
    /// Max |torque| of the slewing motor [N·m].
    pub slew_motor_torque_max_nm: f64,
    /// RMS torque of the derricking motor [N·m].
    pub derrick_motor_torque_rms_nm: f64,
    /// RMS torque of the slewing motor [N·m].
    pub slew_motor_torque_rms_nm: f64,
    /// Max |rope force| \[N\].
    pub rope_force_max_n: f64,
    /// RMS rope force \[N\].
    pub rope_force_rms_n: f64,
    /// Max |tower torque| [N·m].
    pub tower_torque_max_nm: f64,
    /// RMS tower torque [N·m].
    pub tower_torque_rms_nm: f64,
    /// Max electrical input power of the derricking motor \[W\].
    pub derrick_power_max_w: f64,
    /// Max electrical input power of the slewing motor \[W\].
    pub slew_power_max_w: f64,
}

/// Running maxima and sums of squares.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CharacteristicsAccumulator {
    max: Characteristics,
    sum_sq: [f64; 4],
    count: u64,
}

impl Default for CharacteristicsAccumulator {
    fn default() -> Self {
        let max = Characteristics {
            derrick_power_max_w: f64::NEG_INFINITY,
            slew_power_max_w: f64::NEG_INFINITY,
            ..Characteristics::default()
        };
        Self {
            max,
            sum_sq: [0.0; 4],
            count: 0,
        }
    }
}

fn upd(m: &mut f64, v: f64) {
    *m = m.max(v.abs());
}

impl CharacteristicsAccumulator {
    /// Take one sample.
    #[inline]
    pub fn add(&mut self, s: &Sample) {
        let m = &mut self.max;
        upd(&mut m.sway_along_boom_amplitude_rad, s.sway_along_rad);
        upd(
            &mut m.sway_perpendicular_amplitude_rad,
            s.sway_perpendicular_rad,
        );
        upd(&mut m.rope_elastic_amplitude_m, s.rope_elongation_m);
        upd(&mut m.tower_elastic_amplitude_rad, s.tower_twist_rad);
        upd(&mut m.derrick_motor_torque_max_nm, s.derrick_torque_nm);
        upd(&mut m.slew_motor_torque_max_nm, s.slew_torque_nm);
        upd(&mut m.rope_force_max_n, s.rope_force_n);
        upd(&mut m.tower_torque_max_nm, s.tower_torque_nm);
        m.derrick_power_max_w = m.derrick_power_max_w.max(s.derrick_power_w);
        m.slew_power_max_w = m.slew_power_max_w.max(s.slew_power_w);
        for (acc, v) in self.sum_sq.iter_mut().zip([
            s.derrick_torque_nm,
            s.slew_torque_nm,
            s.rope_force_n,
            s.tower_torque_nm,
        ]) {
            *acc += v * v;
        }
        self.count += 1;
    }

    /// Samples taken.
    pub fn count(&self) -> u64 {
        self.count
    }

    /// The characteristics of the samples so far.
    pub fn finish(&self) -> Characteristics {
        let n = self.count.max(1) as f64;
        let rms = |i: usize| (self.sum_sq[i] / n).sqrt();
        let mut c = self.max;
        if self.count == 0 {
            c.derrick_power_max_w = 0.0;
            c.slew_power_max_w = 0.0;
        }
        c.derrick_motor_torque_rms_nm = rms(0);
        c.slew_motor_torque_rms_nm = rms(1);
        c.rope_force_rms_n = rms(2);
        c.tower_torque_rms_nm = rms(3);
        c
    }
}

/// (label, unit, value) rows of Table 1 for printing beside the paper's values.
pub fn table_rows(c: &Characteristics) -> [(&'static str, &'static str, f64); 14] {
    [
        (
            "sway amplitude along the boom",
            "rad",
            c.sway_along_boom_amplitude_rad,
        ),
        (
            "sway amplitude perpendicular to the boom",
            "rad",
            c.sway_perpendicular_amplitude_rad,
        ),
        (
            "elastic oscillation amplitude of the rope",
            "m",
            c.rope_elastic_amplitude_m,
        ),
        (
            "elastic oscillation amplitude of the tower",
            "rad",
            c.tower_elastic_amplitude_rad,
        ),
        (
            "max torque, derricking motor",
            "N·m",
            c.derrick_motor_torque_max_nm,
        ),
        (
            "max torque, slewing motor",
            "N·m",
            c.slew_motor_torque_max_nm,
        ),
        (
            "RMS torque, derricking motor",
            "N·m",
            c.derrick_motor_torque_rms_nm,
        ),
        (
            "RMS torque, slewing motor",
            "N·m",
            c.slew_motor_torque_rms_nm,
        ),
        (
            "max elastic-viscous force in the rope",
            "N",
            c.rope_force_max_n,
        ),
        (
            "RMS elastic-viscous force in the rope",
            "N",
            c.rope_force_rms_n,
        ),
        (
            "max elastic-viscous torque in the tower",
            "N·m",
            c.tower_torque_max_nm,
        ),
        (
            "RMS elastic-viscous torque in the tower",
            "N·m",
            c.tower_torque_rms_nm,
        ),
        ("max power, derricking motor", "W", c.derrick_power_max_w),
        ("max power, slewing motor", "W", c.slew_power_max_w),
    ]
}
