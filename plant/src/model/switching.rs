//! Switching two-level inverter of one drive: symmetric triangular carrier, regular-sampled
//! pulse-width modulation with one duty-cycle update per carrier period (two with double
//! update), dead time with the current-sign dependent leg voltage, the devices' on-state drops
//! and switching energies, and the exact switching instants as breakpoints of the plant step
//! (the plant integrates the smooth motor between them, never across an edge).
//!
//! Carrier. A symmetric triangle c(τ) ∈ [0, 1] over each carrier period [t_s, t_s + T], with its
//! valley (c = 0) at the period start, where the duty cycles are updated and the currents are
//! sampled. Leg k's ideal gate signal is high (upper switch) while c(τ) < d_k, i.e. for
//! τ < d_k·T/2 and τ ≥ T − d_k·T/2: one falling edge at d_k·T/2 and one rising edge at
//! T − d_k·T/2 per period, pulses centred on the valley. With double update the duty cycles are
//! updated again at the peak (τ = T/2): the falling edge follows the valley's duty cycles d_k,
//! the rising edge the peak's d'_k (T − d'_k·T/2).
//!
//! Dead time t_d (on-delay). A switch turns on t_d after its ideal edge, it turns off at the
//! edge: upper gate = s*(t) ∧ s*(t − t_d), lower gate = ¬s*(t) ∧ ¬s*(t − t_d). While both are
//! off the leg follows the freewheeling diode that carries the phase current: current into the
//! motor (i_k > 0) through the lower diode, the leg at −V_f; out of it through the upper diode,
//! the leg at u_dc + V_f. Per period the leg's high time is therefore shortened by t_d for
//! i_k > 0 and lengthened by t_d for i_k < 0: with ideal devices the average leg voltage errs
//! by −sign(i_k)·t_d·f_c·u_dc (the devices' drops: [`Legs`], docs/model.md §7.6).
//!
//! References. Duty cycles are used as sent. An αβ vector or a rotating phasor is limited to
//! u_dc/√3 of the link voltage at the period start and converted by sinusoidal PWM with min-max
//! zero-sequence injection (equivalent to SVPWM with equal zero vectors); the phasor is
//! evaluated at the centre of the time its duty cycles hold, t_s + T/2 (t_s + T/4 and t_s + 3T/4
//! with double update), so that the period's average vector is the continuous phasor's mean
//! over the period (to (ωT)²/24 in amplitude).

use super::motor::Ab;
use super::params::InverterParams;
use super::sensors::phase_currents;

/// Breakpoints one carrier period can have per leg: the two edges, their two delayed ends, and
/// the delayed rising edge of the previous period that spills into this one.
const EDGES_PER_LEG: usize = 5;
/// Fixed capacity of a period's breakpoints (three legs, the peak with double update, and the
/// period end).
pub const MAX_EDGES: usize = 3 * EDGES_PER_LEG + 2;

const S3: f64 = 0.866_025_403_784_438_6;
/// Unit vectors of the phase axes a, b, c in the αβ plane: i_k = A_k · i1.
const AXES: [Ab; 3] = [[1.0, 0.0], [-0.5, S3], [-0.5, -S3]];

/// The legs of a running switching inverter over one sub-interval (between two edges): which
/// rail each leg is connected to and the on-state drop of the device that conducts there.
///
/// Leg k's voltage against the negative rail is v_k = high_k·u_dc + drop_v_k − drop_r_k·i_k:
/// a switch carrying i_k drops V_T0 + r_T·|i_k| against the current, a diode V_f + r_D·|i_k|
/// (upper switch for i_k > 0 on the positive rail, upper diode for i_k < 0; lower diode for
/// i_k > 0 on the negative rail, lower switch for i_k < 0).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Legs {
    /// 1 while the leg is on the positive rail (upper switch or upper diode), else 0.
    pub high: [f64; 3],
    /// Threshold part of the conducting device's drop, signed against the phase current
    /// (−V for i_k > 0, +V for i_k < 0, 0 without current) \[V\].
    pub drop_v: [f64; 3],
    /// Slope resistance of the conducting device \[Ω\].
    pub drop_r: [f64; 3],
    /// Whether the conducting device is a diode (else the switch, or nothing without current).
    pub diode: [bool; 3],
}

impl Legs {
    /// Leg voltages against the negative rail \[V\] with the phase currents `i` \[A\].
    #[inline(always)]
    pub fn leg_voltages(&self, u_dc: f64, i: [f64; 3]) -> [f64; 3] {
        std::array::from_fn(|k| self.high[k] * u_dc + self.drop_v[k] - self.drop_r[k] * i[k])
    }

    /// The stator voltage (amplitude-invariant Clarke of the leg voltages; their common mode
    /// drops out of the isolated star) with the winding currents `i1` through the devices \[V\].
    #[inline(always)]
    pub fn voltage(&self, u_dc: f64, i1: Ab) -> Ab {
        let [a, b, c] = self.leg_voltages(u_dc, phase_currents(i1));
        [(2.0 * a - b - c) / 3.0, (b - c) * (1.0 / 3f64.sqrt())]
    }

    /// Current drawn from the positive rail, Σ high_k·i_k of the terminal (line) currents
    /// `line` (αβ: the winding current plus the iron-loss branch), and the conduction loss of
    /// the devices, Σ_k (high_k·u_dc − v_k)·i_k = Σ_k (r_k·i1_k − drop_v_k)·i_k, with the
    /// winding currents `i1` setting the resistive drops: what the link gives minus what the
    /// motor takes, exactly.
    #[inline(always)]
    pub fn link_current_and_conduction_loss(&self, line: Ab, i1: Ab) -> (f64, f64) {
        let w = phase_currents(i1);
        let (mut link, mut loss) = (0.0, 0.0);
        for (k, axis) in AXES.iter().enumerate() {
            let ik = axis[0] * line[0] + axis[1] * line[1];
            link += self.high[k] * ik;
            loss += (self.drop_r[k] * w[k] - self.drop_v[k]) * ik;
        }
        (link, loss)
    }
}

/// The semiconductors of a switching inverter: on-state drops and switching energies.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Devices {
    /// Switch threshold V_T0 \[V\].
    pub switch_v: f64,
    /// Switch slope resistance r_T \[Ω\].
    pub switch_r: f64,
    /// Diode threshold V_f \[V\].
    pub diode_v: f64,
    /// Diode slope resistance r_D \[Ω\].
    pub diode_r: f64,
    /// Energy of a hard turn-off (E_off) per volt of link and ampere of current [J/(V·A)].
    pub turn_off: f64,
    /// Energy of a hard turn-on with the opposite diode's recovery (E_on + E_rr) per volt and
    /// ampere [J/(V·A)].
    pub turn_on: f64,
}

impl Devices {
    /// The devices of inverter parameters `p`, with the diodes' forward voltage `diode_v` \[V\].
    pub fn new(p: &InverterParams, diode_v: f64) -> Self {
        let per_va = 1.0 / (p.switching_energy_voltage_v * p.switching_energy_current_a);
        Self {
            switch_v: p.switch_threshold_v,
            switch_r: p.switch_resistance_ohm,
            diode_v,
            diode_r: p.diode_resistance_ohm,
            turn_off: p.turn_off_energy_j * per_va,
            turn_on: (p.turn_on_energy_j + p.recovery_energy_j) * per_va,
        }
    }
}

/// Duty cycles of min-max zero-sequence sinusoidal PWM for the αβ reference `u` \[V\] (already
/// within u_dc/√3) at link voltage `u_dc` \[V\]: d_k = ½ + (u_k + u_0)/u_dc with
/// u_0 = −(max u_k + min u_k)/2, clipped to [0, 1] (rounding only). A link at or below zero
/// gives the zero vector (all ½).
#[inline(always)]
pub fn svpwm_duties(u: Ab, u_dc: f64) -> [f64; 3] {
    if u_dc <= 0.0 {
        return [0.5; 3];
    }
    let ph: [f64; 3] = std::array::from_fn(|k| AXES[k][0] * u[0] + AXES[k][1] * u[1]);
    let max = ph[0].max(ph[1]).max(ph[2]);
    let min = ph[0].min(ph[1]).min(ph[2]);
    let u0 = -0.5 * (max + min);
    ph.map(|x| (0.5 + (x + u0) / u_dc).clamp(0.0, 1.0))
}

/// The switching modulator of one drive.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SwitchingModulator {
    /// Carrier periods per group N: the smallest whole number of carrier periods that spans a
    /// whole number of control periods (n = f_c·T_ctrl carriers per control period: N = n, or
    /// N = 2n for a half-integer n with double update).
    carriers_per_group: u64,
    /// Plant steps per group (m per control period, times 1 or 2).
    steps_per_group: u64,
    dt: f64,
    /// Carrier period T \[s\].
    period: f64,
    dead_time: f64,
    /// Duty cycles updated at the peak as well as at the valley.
    double_update: bool,
    /// The peak's update of the period in progress is still due.
    peak_pending: bool,
    devices: Devices,
    /// Rails of the legs in the previous sub-interval, if the inverter ran through it.
    prev_high: Option<[f64; 3]>,
    /// A carrier period is in progress (the inverter runs).
    active: bool,
    /// Whether the duties of the previous period are known (continuous running).
    continuing: bool,
    index: u64,
    start: f64,
    end: f64,
    /// Duty cycles from the valley (the falling edges).
    duty: [f64; 3],
    /// Duty cycles from the peak (the rising edges): `duty` without double update.
    duty_rise: [f64; 3],
    /// The previous period's `duty_rise` (its delayed rising edge may spill into this one).
    duty_prev: [f64; 3],
    edges: [f64; MAX_EDGES],
    n_edges: usize,
    cursor: usize,
    acc_leg: [f64; 3],
    acc_dc: f64,
    acc_i: Ab,
    acc_t: f64,
    /// Phase currents at the sub-interval ends of the period in progress: times \[s\] and a, b, c
    /// \[A\].
    sample_t: [f64; MAX_SAMPLES],
    sample_i: [[f64; 3]; MAX_SAMPLES],
    n_samples: usize,
    last: PeriodAverages,
    /// Largest ripple of any phase over the run \[A\].
    max_ripple: f64,
}

/// Averages over the last completed carrier period (diagnostics, tests).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct PeriodAverages {
    /// Start of that carrier period \[s\].
    pub start_s: f64,
    /// Its duty cycles (from the valley: the falling edges).
    pub duty: [f64; 3],
    /// Its duty cycles from the peak (the rising edges; `duty` without double update).
    pub duty_rise: [f64; 3],
    /// Mean leg voltages against the negative rail \[V\].
    pub leg_v: [f64; 3],
    /// Mean link voltage \[V\].
    pub dc_link_v: f64,
    /// Mean stator (winding) current, αβ \[A\] (trapezoid over each sub-interval between edges,
    /// where the current is smooth and nearly linear).
    pub current_a: Ab,
    /// Peak-to-peak current ripple of phases a, b, c \[A\]: the spread of the phase current
    /// about the chord from its value at the period's start to its value at the end (which
    /// takes out the fundamental's slope), sampled at every edge, where the ripple turns.
    pub ripple_pp_a: [f64; 3],
}

/// Phase-current samples kept per carrier period for the ripple (edges and plant-step
/// boundaries; beyond that the last sample is overwritten).
const MAX_SAMPLES: usize = 64;

impl SwitchingModulator {
    /// A modulator for an inverter with parameters `p` (validated: the carrier is a whole
    /// multiple of the control rate, or of half of it with double update), plant step `dt`
    /// \[s\], `steps_per_period` plant steps per control period and freewheeling diode forward
    /// voltage `diode_v` \[V\].
    pub fn new(p: &InverterParams, dt: f64, steps_per_period: u64, diode_v: f64) -> Self {
        let control_period = steps_per_period as f64 * dt;
        let half_periods = (2.0 * p.carrier_frequency_hz * control_period)
            .round()
            .max(1.0) as u64;
        let (carriers, control_periods) = if half_periods.is_multiple_of(2) {
            (half_periods / 2, 1)
        } else {
            (half_periods, 2)
        };
        Self {
            carriers_per_group: carriers,
            steps_per_group: control_periods * steps_per_period,
            dt,
            period: (control_periods * steps_per_period) as f64 * dt / carriers as f64,
            dead_time: p.dead_time_s,
            double_update: p.double_update,
            peak_pending: false,
            devices: Devices::new(p, diode_v),
            prev_high: None,
            active: false,
            continuing: false,
            index: 0,
            start: 0.0,
            end: 0.0,
            duty: [0.5; 3],
            duty_rise: [0.5; 3],
            duty_prev: [0.5; 3],
            edges: [0.0; MAX_EDGES],
            n_edges: 0,
            cursor: 0,
            acc_leg: [0.0; 3],
            acc_dc: 0.0,
            acc_i: [0.0; 2],
            acc_t: 0.0,
            sample_t: [0.0; MAX_SAMPLES],
            sample_i: [[0.0; 3]; MAX_SAMPLES],
            n_samples: 0,
            last: PeriodAverages::default(),
            max_ripple: 0.0,
        }
    }

    /// The largest peak-to-peak phase-current ripple of any carrier period so far \[A\].
    pub fn max_ripple(&self) -> f64 {
        self.max_ripple
    }

    fn sample(&mut self, t: f64, i: Ab) {
        let k = self.n_samples.min(MAX_SAMPLES - 1);
        self.sample_t[k] = t;
        self.sample_i[k] = phase_currents(i);
        self.n_samples = k + 1;
    }

    /// The ripple of the samples of the period just closed.
    fn ripple(&self) -> [f64; 3] {
        let n = self.n_samples;
        if n < 3 {
            return [0.0; 3];
        }
        let (t0, tn) = (self.sample_t[0], self.sample_t[n - 1]);
        let span = tn - t0;
        let mut out = [0.0; 3];
        for (p, r) in out.iter_mut().enumerate() {
            let (i0, i_n) = (self.sample_i[0][p], self.sample_i[n - 1][p]);
            let (mut hi, mut lo) = (0.0f64, 0.0f64);
            for j in 1..n - 1 {
                let chord = i0 + (i_n - i0) * (self.sample_t[j] - t0) / span;
                let dev = self.sample_i[j][p] - chord;
                hi = hi.max(dev);
                lo = lo.min(dev);
            }
            *r = hi - lo;
        }
        out
    }

    /// Carrier period T \[s\].
    pub fn carrier_period(&self) -> f64 {
        self.period
    }

    /// Start time of carrier period `k` \[s\]: bit-identical to the plant's step time where it
    /// coincides with a control-period boundary.
    #[inline(always)]
    pub fn carrier_start(&self, k: u64) -> f64 {
        let (n, m) = (self.carriers_per_group, self.steps_per_group);
        let base = ((k / n) * m) as f64 * self.dt;
        let j = k % n;
        if j == 0 {
            base
        } else {
            base + j as f64 * self.period
        }
    }

    /// The carrier period that contains plant step `step` (its start).
    #[inline(always)]
    pub fn carrier_index_at_step(&self, step: u64) -> u64 {
        step * self.carriers_per_group / self.steps_per_group
    }

    /// Whether the duty cycles are updated at the peak as well.
    pub fn double_update(&self) -> bool {
        self.double_update
    }

    /// The last update instant (valley, or peak with double update) at or before plant step
    /// `step`'s start time `t` \[s\]: where the currents are sampled.
    pub fn sample_time(&self, step: u64, t: f64) -> f64 {
        let valley = self.carrier_start(self.carrier_index_at_step(step));
        let peak = valley + 0.5 * self.period;
        let eps = 1e-9 * self.dt;
        if !self.double_update || t < peak - eps {
            valley
        } else if t <= peak + eps {
            // A peak on a control boundary: the boundary's own time, bit for bit.
            t
        } else {
            peak
        }
    }

    /// Duty cycles in force (of the half period in progress with double update).
    pub fn duty(&self) -> [f64; 3] {
        // Before the peak's update the valley's; after it (double update) the peak's.
        if self.peak_pending {
            self.duty
        } else {
            self.duty_rise
        }
    }

    /// Averages over the last completed carrier period.
    pub fn last_period(&self) -> PeriodAverages {
        self.last
    }

    /// The inverter stopped (gates off): the next start has no pulse history.
    pub fn stop(&mut self) {
        self.active = false;
        self.continuing = false;
        self.prev_high = None;
    }

    /// The switching energy of the commutations into the sub-interval with `legs` \[J\]: every
    /// leg whose rail changed since the previous sub-interval commutated its phase current
    /// `i1` (winding currents, αβ) at link voltage `u_dc`. A commutation onto a diode is a hard
    /// turn-off of the switch that carried the current (E_off); onto a switch, a hard turn-on
    /// with the recovery of the diode it takes the current from (E_on + E_rr). Each scales
    /// linearly with u_dc and |i_k| from the datasheet reference point. The first sub-interval
    /// after a start has none (the gates come on from off).
    pub fn commutation_energy(&mut self, legs: &Legs, i1: Ab, u_dc: f64) -> f64 {
        let Some(prev) = self.prev_high.replace(legs.high) else {
            return 0.0;
        };
        let i = phase_currents(i1);
        let mut e = 0.0;
        for k in 0..3 {
            if legs.high[k] != prev[k] {
                let per_va = if legs.diode[k] {
                    self.devices.turn_off
                } else {
                    self.devices.turn_on
                };
                e += per_va * u_dc.max(0.0) * i[k].abs();
            }
        }
        e
    }

    /// Whether a carrier period must begin at time `t` (none in progress, or the current one
    /// ends within `eps`).
    #[inline(always)]
    pub fn needs_period(&self, t: f64, eps: f64) -> bool {
        !self.active || t >= self.end - eps
    }

    /// Index of the carrier period to begin at time `t` during plant step `step`: the next one
    /// when the current one ends at `t` (within `eps`), else the one containing `t`.
    #[inline(always)]
    pub fn period_at(&self, t: f64, step: u64, eps: f64) -> u64 {
        if self.active && t >= self.end - eps {
            return self.index + 1;
        }
        let mut k = self.carrier_index_at_step(step);
        while self.carrier_start(k + 1) <= t + eps {
            k += 1;
        }
        k
    }

    /// Begin carrier period `k` with duty cycles `duty` (computed at its start): its edges and
    /// their dead-time ends become the breakpoints of the plant step (with double update the
    /// rising edges provisionally, until the peak's duty cycles come).
    pub fn begin(&mut self, k: u64, duty: [f64; 3]) {
        self.duty_prev = if self.continuing {
            self.duty_rise
        } else {
            duty
        };
        self.duty = duty;
        self.duty_rise = duty;
        self.index = k;
        self.start = self.carrier_start(k);
        self.end = self.carrier_start(k + 1);
        self.active = true;
        self.continuing = true;
        self.peak_pending = self.double_update;
        self.acc_leg = [0.0; 3];
        self.acc_dc = 0.0;
        self.acc_i = [0.0; 2];
        self.acc_t = 0.0;
        self.n_samples = 0;
        self.list_edges();
    }

    /// Whether the peak's duty-cycle update is due at time `t` (double update only).
    #[inline(always)]
    pub fn needs_peak(&self, t: f64, eps: f64) -> bool {
        self.peak_pending && t >= self.start + 0.5 * self.period - eps
    }

    /// The peak's duty cycles (double update): they set the rising edges of the second half.
    pub fn update_at_peak(&mut self, duty: [f64; 3]) {
        self.duty_rise = duty;
        self.peak_pending = false;
        self.list_edges();
    }

    /// The breakpoints of the period in progress, sorted.
    fn list_edges(&mut self) {
        let (tp, td, start) = (self.period, self.dead_time, self.start);
        let mut edges = [0.0; MAX_EDGES];
        let mut n = 0;
        let mut push = |tau: f64| {
            if tau > 0.0 && tau < tp {
                edges[n] = start + tau;
                n += 1;
            }
        };
        for k in 0..3 {
            let fall = 0.5 * self.duty[k] * tp;
            let rise = tp - 0.5 * self.duty_rise[k] * tp;
            push(fall);
            push(rise);
            if td > 0.0 {
                push(fall + td);
                push(rise + td);
                // The previous period's delayed rising edge, if it lies in this one.
                push(td - 0.5 * self.duty_prev[k] * tp);
            }
        }
        if self.peak_pending {
            push(0.5 * tp);
        }
        edges[n] = self.end;
        n += 1;
        // Insertion sort of at most 17 values (no allocation).
        for i in 1..n {
            let mut j = i;
            while j > 0 && edges[j - 1] > edges[j] {
                edges.swap(j - 1, j);
                j -= 1;
            }
        }
        self.edges = edges;
        self.n_edges = n;
        self.cursor = 0;
    }

    /// Start of the carrier period in progress \[s\].
    pub fn period_start(&self) -> f64 {
        self.start
    }

    /// The first breakpoint after `t` + `eps` (at most the period end).
    #[inline(always)]
    pub fn next_edge(&mut self, t: f64, eps: f64) -> f64 {
        while self.cursor + 1 < self.n_edges && self.edges[self.cursor] <= t + eps {
            self.cursor += 1;
        }
        self.edges[self.cursor]
    }

    /// Ideal gate signal of a leg with duty `d` at local time `tau` ∈ [0, T).
    #[inline(always)]
    fn ideal(&self, d: f64, tau: f64) -> bool {
        let half = 0.5 * d * self.period;
        tau < half || tau >= self.period - half
    }

    /// Ideal gate signal of leg `k` in the period in progress at local time `tau` ∈ [0, T): the
    /// valley's duty cycle before the peak, the peak's after it.
    #[inline(always)]
    fn gate(&self, k: usize, tau: f64) -> bool {
        if tau < 0.5 * self.period {
            self.ideal(self.duty[k], tau)
        } else {
            self.ideal(self.duty_rise[k], tau)
        }
    }

    /// The legs over the sub-interval whose midpoint is `mid` \[s\], with the winding currents
    /// `i1` at its start choosing the conducting device of each leg: the diode of the phase
    /// current in dead time, else the gated switch or, for a current against it, its diode (a
    /// phase without current takes its ideal state and no drop).
    #[inline(always)]
    pub fn legs(&self, mid: f64, i1: Ab) -> Legs {
        let tau = mid - self.start;
        let dev = &self.devices;
        let mut legs = Legs::default();
        for (k, axis) in AXES.iter().enumerate() {
            let now = self.gate(k, tau);
            let delayed = if tau >= self.dead_time {
                self.gate(k, tau - self.dead_time)
            } else {
                self.ideal(self.duty_prev[k], tau - self.dead_time + self.period)
            };
            let ik = axis[0] * i1[0] + axis[1] * i1[1];
            let high = if now == delayed || ik == 0.0 {
                now
            } else {
                ik < 0.0
            };
            let diode = (high && ik < 0.0) || (!high && ik > 0.0);
            let (v0, r) = if diode {
                (dev.diode_v, dev.diode_r)
            } else {
                (dev.switch_v, dev.switch_r)
            };
            legs.high[k] = f64::from(u8::from(high));
            legs.diode[k] = diode;
            legs.drop_r[k] = r;
            legs.drop_v[k] = if ik > 0.0 {
                -v0
            } else if ik < 0.0 {
                v0
            } else {
                0.0
            };
        }
        legs
    }

    /// Book a sub-interval of length `h` \[s\] with `legs` at the mean link voltage `u_dc` \[V\]
    /// and the mean winding current `i1` \[A\]; when it reaches the period end (within `eps`),
    /// close the period's averages.
    #[inline(always)]
    pub fn record(
        &mut self,
        legs: &Legs,
        u_dc: f64,
        (i_start, i_end): (Ab, Ab),
        h: f64,
        t_end: f64,
        eps: f64,
    ) {
        if self.n_samples == 0 {
            self.sample(t_end - h, i_start);
        }
        self.sample(t_end, i_end);
        let i1 = [0.5 * (i_start[0] + i_end[0]), 0.5 * (i_start[1] + i_end[1])];
        for (acc, v) in self
            .acc_leg
            .iter_mut()
            .zip(legs.leg_voltages(u_dc, phase_currents(i1)))
        {
            *acc += v * h;
        }
        self.acc_dc += u_dc * h;
        self.acc_i[0] += i1[0] * h;
        self.acc_i[1] += i1[1] * h;
        self.acc_t += h;
        if t_end >= self.end - eps && self.acc_t > 0.0 {
            let inv = 1.0 / self.acc_t;
            self.last = PeriodAverages {
                start_s: self.start,
                duty: self.duty,
                duty_rise: self.duty_rise,
                leg_v: self.acc_leg.map(|x| x * inv),
                dc_link_v: self.acc_dc * inv,
                current_a: self.acc_i.map(|x| x * inv),
                ripple_pp_a: self.ripple(),
            };
            let worst = self.last.ripple_pp_a.iter().copied().fold(0.0, f64::max);
            self.max_ripple = self.max_ripple.max(worst);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn modulator(dead_time_s: f64) -> SwitchingModulator {
        let p = InverterParams {
            dead_time_s,
            ..Default::default()
        };
        SwitchingModulator::new(&p, 50e-6, 2, 1.0)
    }

    #[test]
    fn svpwm_duties_reproduce_the_reference_and_centre_the_zero_vectors() {
        let u_dc = 560.0;
        for (a, m) in [(0.3, 0.5), (1.9, 1.0), (-2.5, 0.8)] {
            let r = m * u_dc / 3f64.sqrt();
            let u = [r * f64::cos(a), r * f64::sin(a)];
            let d = svpwm_duties(u, u_dc);
            let back = super::super::modulator::duty_to_alpha_beta(d, u_dc);
            assert!((back[0] - u[0]).abs() < 1e-9 && (back[1] - u[1]).abs() < 1e-9);
            let max = d[0].max(d[1]).max(d[2]);
            let min = d[0].min(d[1]).min(d[2]);
            assert!((max + min - 1.0).abs() < 1e-12, "equal zero vectors");
            assert!(d.iter().all(|x| (0.0..=1.0).contains(x)));
        }
    }

    #[test]
    fn edges_are_sorted_and_the_legs_follow_the_carrier() {
        let mut m = modulator(0.0);
        m.begin(0, [0.8, 0.5, 0.2]);
        let e = &m.edges[..m.n_edges];
        assert!(e.windows(2).all(|w| w[0] <= w[1]));
        assert_eq!(e.len(), 7);
        // Leg a high for τ < 40 µs and τ ≥ 60 µs.
        assert_eq!(m.legs(39e-6, [0.0; 2]).high[0], 1.0);
        assert_eq!(m.legs(41e-6, [0.0; 2]).high[0], 0.0);
        assert_eq!(m.legs(61e-6, [0.0; 2]).high[0], 1.0);
    }

    #[test]
    fn dead_time_follows_the_diode_of_the_phase_current() {
        let mut m = modulator(2e-6);
        m.begin(0, [0.5; 3]);
        // Falling edge of every leg at 25 µs, dead until 27 µs.
        let positive_a = [10.0, 0.0]; // i_a > 0, i_b = i_c < 0
        let l = m.legs(26e-6, positive_a);
        assert_eq!(
            (l.high[0], l.drop_v[0], l.diode[0]),
            (0.0, -1.0, true),
            "lower diode"
        );
        assert_eq!(
            (l.high[1], l.drop_v[1], l.diode[1]),
            (1.0, 1.0, true),
            "upper diode"
        );
        // After the dead time: phase a stays on its lower diode, b and c (current out of the
        // motor) are on the lower switches, which drop V_T0 = 0.75 V against their current.
        let l = m.legs(28e-6, positive_a);
        assert_eq!(l.high, [0.0; 3]);
        assert_eq!(l.drop_v, [-1.0, 0.75, 0.75]);
        assert_eq!(l.diode, [true, false, false]);
        assert_eq!(l.drop_r, [0.03, 0.06, 0.06]);
    }

    /// Each rail change books the energy of the device that commutates: onto a diode the
    /// switch's turn-off E_off, onto a switch its turn-on with the diode's recovery E_on + E_rr,
    /// for either sign of the phase current, scaled by u_dc/U_ref·|i|/I_ref; nothing at a soft
    /// transition (the gate of a switch the current does not flow through) or on the first
    /// sub-interval after a start.
    #[test]
    fn commutation_energy_books_turn_off_onto_a_diode_and_turn_on_onto_a_switch() {
        let p = InverterParams {
            dead_time_s: 2e-6,
            turn_on_energy_j: 1e-3,
            turn_off_energy_j: 10e-3,
            recovery_energy_j: 100e-3,
            switching_energy_voltage_v: 500.0,
            switching_energy_current_a: 10.0,
            ..Default::default()
        };
        let (u, scale) = (500.0, 1.0 / 500.0 / 10.0);
        // Phase a modulates at duty ½, b and c are clamped high (duty 1: no edges, no energy,
        // though they carry −i_a/2 each). Phase a's falling edge at 25 µs (dead until 27 µs), the rising edge at 75 µs (dead until 77 µs).
        // i_a > 0: the upper switch turns off onto the lower diode at 25 µs (E_off); the lower
        // switch's gating is soft; the upper switch turns on at 77 µs (E_on + E_rr).
        // i_a < 0: the upper diode conducts until the lower switch turns on at 27 µs
        // (E_on + E_rr); it turns off onto the upper diode at 75 µs (E_off).
        let (e_off, e_on) = (10e-3, 1e-3 + 100e-3);
        for (i_a, expected) in [
            (10.0, [(26e-6, e_off), (90e-6, e_on)]),
            (-10.0, [(50e-6, e_on), (75.5e-6, e_off)]),
        ] {
            let mut m = SwitchingModulator::new(&p, 50e-6, 2, 1.0);
            m.begin(0, [0.5, 1.0, 1.0]);
            let i = [i_a, 0.0];
            // The first sub-interval after the start books nothing.
            assert_eq!(m.commutation_energy(&m.legs(1e-6, i), i, u), 0.0);
            let mut booked = Vec::new();
            for mid in [26e-6, 50e-6, 75.5e-6, 76e-6, 90e-6] {
                let e = m.commutation_energy(&m.legs(mid, i), i, u);
                if e > 0.0 {
                    booked.push((mid, e / (u * f64::abs(i_a) * scale)));
                }
            }
            assert_eq!(booked.len(), 2, "i_a = {i_a}: {booked:?}");
            for ((t, e), (t_want, e_want)) in booked.iter().zip(expected) {
                assert_eq!(*t, t_want, "i_a = {i_a}");
                assert!(
                    (e / e_want - 1.0).abs() < 1e-12,
                    "i_a = {i_a}: {e} J against {e_want} J"
                );
            }
        }
    }
}
