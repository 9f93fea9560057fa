//! DC link of the inverters: capacitor (state u_dc), six-pulse diode rectifier from the supply
//! (average-value model, state i_r), brake chopper with hysteresis and the over-/under-voltage
//! trip levels. One link per drive, or one link shared by both (`dc-link.shared`).
//!
//! ```text
//! C·du_dc/dt    = i_r − Σ i_inv − s_ch·u_dc/R_ch        (i_inv: current each inverter draws)
//! L_d·di_r/dt   = e_r − (R_d + R_c)·i_r − 2·V_f − u_dc    while i_r > 0 or the rhs > 0, else 0
//! L_d = 2·L_s, R_d = 2·R_s (two phases conduct), R_c = 3·ω·L_s/π (commutation overlap,
//! lossless), e_r = U_nom + 2·V_f (no-load link voltage U_nom)
//! p_grid = (e_r − R_c·i_r)·i_r,  p_line = R_d·i_r²,  p_diode = 2·V_f·i_r,  p_ch = s_ch·u_dc²/R_ch
//! ```

use serde::{Deserialize, Serialize};

/// DC-link parameters, the same for each drive's inverter (catalog-class 5.5 kW, 400 V).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields, rename_all = "kebab-case")]
pub struct DcLinkParams {
    /// One DC link shared by both inverters (common DC bus: capacitances add, one rectifier
    /// and one chopper); false: one link per drive.
    pub shared: bool,
    /// Link capacitance of one inverter \[F\].
    pub capacitance_f: f64,
    /// Supply line inductance per phase (grid plus line reactor) \[H\].
    pub line_inductance_h: f64,
    /// Supply line resistance per phase \[Ω\].
    pub line_resistance_ohm: f64,
    /// Forward voltage of one rectifier or freewheeling diode \[V\].
    pub diode_forward_voltage_v: f64,
    /// Brake chopper fitted and active.
    pub chopper_enabled: bool,
    /// Link voltage at which the chopper switches its resistor on \[V\].
    pub chopper_on_v: f64,
    /// Link voltage below which it switches it off again \[V\].
    pub chopper_off_v: f64,
    /// Braking resistor \[Ω\].
    pub chopper_resistance_ohm: f64,
    /// Over-voltage trip level \[V\] (latched fault of every drive on the link).
    pub overvoltage_trip_v: f64,
    /// Under-voltage trip level \[V\] (latched fault of the running drives on the link).
    pub undervoltage_trip_v: f64,
}

impl Default for DcLinkParams {
    fn default() -> Self {
        Self {
            shared: false,
            capacitance_f: 680e-6,
            line_inductance_h: 1e-3,
            line_resistance_ohm: 0.1,
            diode_forward_voltage_v: 1.0,
            chopper_enabled: true,
            chopper_on_v: 750.0,
            chopper_off_v: 720.0,
            chopper_resistance_ohm: 100.0,
            overvoltage_trip_v: 800.0,
            undervoltage_trip_v: 400.0,
        }
    }
}

/// Coefficients of one link (what the derivative needs).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LinkCoefficients {
    /// Capacitance \[F\] (0 for the unused second link of a shared bus).
    pub capacitance: f64,
    /// DC-side inductance L_d = 2·L_s \[H\].
    pub inductance: f64,
    /// DC-side resistance R_d = 2·R_s \[Ω\].
    pub resistance: f64,
    /// Commutation resistance R_c = 3·ω·L_s/π \[Ω\] (lossless).
    pub commutation: f64,
    /// Two diodes' forward drop 2·V_f \[V\].
    pub diode_drop: f64,
    /// 1 / R_ch \[S\] (0 without chopper).
    pub chopper_conductance: f64,
    /// R_d + R_c \[Ω\], precomputed.
    total_resistance: f64,
}

/// Power flows of one link at one instant \[W\] and its state rates.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct LinkRates {
    /// du_dc/dt [V/s].
    pub du: f64,
    /// di_r/dt [A/s].
    pub di: f64,
    /// Power drawn from the supply.
    pub grid: f64,
    /// Line resistance loss.
    pub line: f64,
    /// Rectifier diode loss.
    pub diode: f64,
    /// Chopper (braking resistor) loss.
    pub chopper: f64,
}

impl LinkCoefficients {
    /// Coefficients for a link of `capacitance` \[F\] at supply angular frequency `omega`.
    pub fn new(p: &DcLinkParams, capacitance: f64, omega: f64) -> Self {
        let resistance = 2.0 * p.line_resistance_ohm;
        let commutation = 3.0 * omega * p.line_inductance_h / std::f64::consts::PI;
        Self {
            capacitance,
            inductance: 2.0 * p.line_inductance_h,
            resistance,
            commutation,
            total_resistance: resistance + commutation,
            diode_drop: 2.0 * p.diode_forward_voltage_v,
            chopper_conductance: if p.chopper_enabled {
                1.0 / p.chopper_resistance_ohm
            } else {
                0.0
            },
        }
    }

    /// Rates of a link at voltage `u` \[V\] and rectifier current `i_r` \[A\], fed by a rectifier
    /// of source `e_r` \[V\], loaded by the inverters with the current `i_load` \[A\] (negative:
    /// regeneration) and the chopper when `chopper_on`.
    #[inline(always)]
    pub fn rates(&self, u: f64, i_r: f64, e_r: f64, i_load: f64, chopper_on: bool) -> LinkRates {
        if self.capacitance == 0.0 {
            return LinkRates::default();
        }
        let drive = e_r - self.total_resistance * i_r - self.diode_drop - u;
        let (di, i) = if i_r > 0.0 || drive > 0.0 {
            (drive / self.inductance, i_r)
        } else {
            (0.0, 0.0)
        };
        let i_ch = if chopper_on {
            u * self.chopper_conductance
        } else {
            0.0
        };
        LinkRates {
            du: (i - i_load - i_ch) / self.capacitance,
            di,
            grid: (e_r - self.commutation * i) * i,
            line: self.resistance * i * i,
            diode: self.diode_drop * i,
            chopper: u * i_ch,
        }
    }

    /// Energy stored in the capacitor and the line inductance \[J\].
    pub fn stored_energy(&self, u: f64, i_r: f64) -> f64 {
        if self.capacitance == 0.0 {
            return 0.0;
        }
        0.5 * self.capacitance * u * u + 0.5 * self.inductance * i_r * i_r
    }
}

/// Discrete state of one link: the chopper's hysteresis, its duty and the rectifier source.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LinkSwitches {
    /// Chopper resistor switched on over the next step.
    pub chopper_on: bool,
    steps_on: u32,
    steps: u32,
    duty: f64,
    current_sum: f64,
    current_mean: f64,
    /// Rectifier source e_r \[V\] (lowered by an injected supply sag).
    pub source_v: f64,
}

impl LinkSwitches {
    /// Chopper off, rectifier source `source_v`.
    pub fn new(source_v: f64) -> Self {
        Self {
            chopper_on: false,
            steps_on: 0,
            steps: 0,
            duty: 0.0,
            current_sum: 0.0,
            current_mean: 0.0,
            source_v,
        }
    }

    /// After a step that ended at link voltage `u` and rectifier current `i_r`: count the step
    /// for the duty and the mean current, then switch the chopper with hysteresis (on above
    /// `on_v`, off below `off_v`).
    #[inline(always)]
    pub fn after_step(&mut self, u: f64, i_r: f64, p: &DcLinkParams) {
        self.steps += 1;
        self.current_sum += i_r;
        self.steps_on += u32::from(self.chopper_on);
        if !p.chopper_enabled {
            self.chopper_on = false;
        } else if u > p.chopper_on_v {
            self.chopper_on = true;
        } else if u < p.chopper_off_v {
            self.chopper_on = false;
        }
    }

    /// At a control-period boundary: the duty of the period that ended becomes the reported
    /// one.
    pub fn close_period(&mut self) {
        if self.steps > 0 {
            self.duty = f64::from(self.steps_on) / f64::from(self.steps);
            self.current_mean = self.current_sum / f64::from(self.steps);
        }
        self.steps = 0;
        self.steps_on = 0;
        self.current_sum = 0.0;
    }

    /// Mean rectifier current over the last control period (at the ends of its steps) \[A\].
    pub fn mean_current(&self) -> f64 {
        self.current_mean
    }

    /// Fraction of the last control period the chopper was on.
    pub fn duty(&self) -> f64 {
        self.duty
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn rectifier_settles_at_the_no_load_voltage_and_only_conducts_forward() {
        let p = DcLinkParams::default();
        let c = LinkCoefficients::new(&p, p.capacitance_f, 2.0 * std::f64::consts::PI * 50.0);
        let e_r = 560.0 + 2.0 * p.diode_forward_voltage_v;
        // At the no-load voltage nothing flows.
        let r = c.rates(560.0, 0.0, e_r, 0.0, false);
        assert_eq!((r.di, r.du, r.grid), (0.0, 0.0, 0.0));
        // Above it the diodes block: no negative current.
        let r = c.rates(600.0, 0.0, e_r, 0.0, false);
        assert_eq!(r.di, 0.0);
        // Below it the current rises with (e_r − 2V_f − u)/L_d.
        let r = c.rates(500.0, 0.0, e_r, 0.0, false);
        assert!((r.di - 60.0 / (2.0 * p.line_inductance_h)).abs() < 1e-9);
        // Power balance at a conducting point: grid = line + diode + link + d/dt(½L i²).
        let (u, i) = (540.0, 20.0);
        let r = c.rates(u, i, e_r, 10.0, true);
        let stored = c.inductance * i * r.di;
        let to_link = u * i;
        assert!((r.grid - r.line - r.diode - to_link - stored).abs() < 1e-9 * r.grid);
    }

    #[test]
    fn chopper_switches_with_hysteresis_and_reports_its_duty() {
        let p = DcLinkParams::default();
        let mut s = LinkSwitches::new(562.0);
        for u in [700.0, 760.0, 740.0, 730.0] {
            s.after_step(u, 0.0, &p);
        }
        assert!(s.chopper_on, "stays on inside the band");
        s.after_step(710.0, 0.0, &p);
        assert!(!s.chopper_on);
        s.close_period();
        // On over the steps after 760 V, 740 V and 730 V: 3 of 5.
        assert!((s.duty() - 0.6).abs() < 1e-12, "{}", s.duty());
    }
}
