//! Average-value inverter stage of one drive: a voltage reference (in one of the command modes
//! of [`super::modulator`]) is taken once per control period, checked, and kept as sent until
//! the next period; optionally one period late. Whether it lies beyond u_dc/√3 of the link
//! voltage at the sampling instant is the command's outcome (`Clamped`); the modulator
//! saturates it onto u_dc/√3 of the actual link voltage at every instant inside the period
//! (`StageOutput::voltage`). Faults latch like a real drive's. With its gates off the stage is
//! a diode bridge (`diode_bridge.rs`).

use super::modulator::{CommandMode, VoltageReference, Waveform};
use super::motor::Ab;
use super::params::InverterParams;
use super::switching::Legs;

/// A stator voltage reference for one drive, as a controller sends it.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct VoltageCommand {
    /// What the modulator is to apply (αβ hold, rotating phasor or duty cycles).
    pub reference: VoltageReference,
    /// Inverter enable; false switches the inverter off and engages the brake.
    pub enable: bool,
    /// Acknowledge a latched fault (taken only while `enable` is false).
    pub fault_reset: bool,
}

/// What the stage did with a command.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum CommandOutcome {
    /// Applied as given.
    Applied,
    /// Magnitude above the inverter's limit: applied clamped to the limit.
    Clamped,
    /// Not finite, a negative amplitude, a duty cycle outside 0..1, or an unknown mode:
    /// ignored, the previous reference is kept.
    Rejected,
}

/// Latched or current fault of a drive.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum Fault {
    /// No fault.
    #[default]
    None,
    /// Peak phase current above the trip level (latched until a fault reset).
    Overcurrent,
    /// No valid command within the command timeout (cleared by the next valid command).
    CommandTimeout,
    /// The trolley ran onto a travel limit switch (latched until a fault reset; afterwards the
    /// drive may move away from the limit, not further onto it).
    LimitSwitch,
    /// DC-link voltage above the over-voltage trip level (latched until a fault reset).
    Overvoltage,
    /// DC-link voltage below the under-voltage trip level while running (latched until a
    /// fault reset).
    Undervoltage,
}

impl Fault {
    /// Whether the fault stays until a fault reset.
    pub fn latched(self) -> bool {
        match self {
            Fault::Overcurrent | Fault::LimitSwitch | Fault::Overvoltage | Fault::Undervoltage => {
                true
            }
            Fault::None | Fault::CommandTimeout => false,
        }
    }
}

/// Operating state of the inverter.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum InverterStatus {
    /// Switched off (disabled, or no controller yet): gates off, brake engaging.
    Off,
    /// Modulating the held voltage; brake releasing or released.
    Running,
    /// Switched off by a fault: gates off, brake engaging.
    Tripped,
}

/// State of one inverter stage.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct InverterStage {
    limit: f64,
    delay: bool,
    trip_current: f64,
    held: VoltageCommand,
    delayed: (VoltageCommand, bool),
    fault: Fault,
    clamped: bool,
    dc_link: f64,
    phase_a_open: bool,
}

impl InverterStage {
    /// A stage that starts switched off.
    pub fn new(p: &InverterParams) -> Self {
        Self {
            limit: p.voltage_limit(),
            delay: p.one_period_delay,
            trip_current: p.overcurrent_trip_a,
            held: VoltageCommand::default(),
            delayed: (VoltageCommand::default(), false),
            fault: Fault::None,
            clamped: false,
            dc_link: p.dc_link_voltage_v,
            phase_a_open: false,
        }
    }

    /// Largest voltage magnitude it applies \[V\].
    pub fn voltage_limit(&self) -> f64 {
        self.limit
    }

    /// DC-link voltage the limit was last set from \[V\].
    pub fn dc_link_voltage(&self) -> f64 {
        self.dc_link
    }

    /// Take the DC-link voltage `v` \[V\] measured at the start of a control period: the
    /// voltage limit u_dc/√3 of the next command follows it. (Within the period the model
    /// limits the applied voltage to the actual link voltage.)
    #[inline(always)]
    pub fn follow_dc_link(&mut self, v: f64) {
        self.dc_link = v;
        self.limit = v.max(0.0) / 3f64.sqrt();
    }

    /// Whether inverter phase a is open (a lost phase).
    pub fn phase_a_open(&self) -> bool {
        self.phase_a_open
    }

    /// Open or restore inverter phase a.
    pub fn set_phase_a_open(&mut self, open: bool) {
        self.phase_a_open = open;
    }

    /// Take the command of a new control period. A disabling command is always taken (its
    /// reference does not matter); an enabling one that fails [`VoltageReference::check`] is
    /// rejected.
    pub fn apply(&mut self, cmd: VoltageCommand) -> CommandOutcome {
        if cmd.reference.check().is_err() {
            if cmd.enable {
                return CommandOutcome::Rejected;
            }
            return self.apply(VoltageCommand {
                reference: VoltageReference::default(),
                ..cmd
            });
        }
        // The reference is kept as sent: the modulator saturates it onto u_dc/√3 of the actual
        // link voltage at every instant (`StageOutput::voltage`), so a phasor whose amplitude
        // the link cannot hold during a sag gets it back when the link recovers. Whether it is
        // beyond the limit at the sampling instant is what the command's outcome reports.
        let clamped = cmd.reference.limited(self.limit).1;
        let checked = cmd;
        let outcome = if clamped {
            CommandOutcome::Clamped
        } else {
            CommandOutcome::Applied
        };
        // The clamp flag travels with the command it belongs to.
        let (effective, effective_clamped) = if self.delay {
            std::mem::replace(&mut self.delayed, (checked, clamped))
        } else {
            (checked, clamped)
        };
        self.take(effective);
        self.clamped = effective_clamped;
        outcome
    }

    fn take(&mut self, cmd: VoltageCommand) {
        match self.fault {
            Fault::Overcurrent | Fault::LimitSwitch | Fault::Overvoltage | Fault::Undervoltage
                if !cmd.enable && cmd.fault_reset =>
            {
                self.fault = Fault::None
            }
            Fault::CommandTimeout => self.fault = Fault::None,
            // Latched until a reset; nothing to clear without a fault.
            Fault::Overcurrent
            | Fault::LimitSwitch
            | Fault::Overvoltage
            | Fault::Undervoltage
            | Fault::None => {}
        }
        self.held = cmd;
    }

    /// Switch off with a fault (e.g. command timeout from the server). A command waiting in
    /// the one-period delay is dropped: it belongs to the time before the trip.
    pub fn trip(&mut self, fault: Fault) {
        if !self.fault.latched() {
            self.fault = fault;
        }
        self.delayed = (VoltageCommand::default(), false);
    }

    /// Trip on over-current if the current vector magnitude |i1| (the peak phase current of
    /// balanced currents) exceeds the trip level. Returns true when
    /// it tripped now.
    pub fn check_current(&mut self, i1: Ab) -> bool {
        if self.fault != Fault::Overcurrent && above(i1, self.trip_current) {
            self.fault = Fault::Overcurrent;
            self.delayed = (VoltageCommand::default(), false);
            return true;
        }
        false
    }

    /// Operating state.
    pub fn status(&self) -> InverterStatus {
        if self.fault != Fault::None {
            InverterStatus::Tripped
        } else if self.held.enable {
            InverterStatus::Running
        } else {
            InverterStatus::Off
        }
    }

    /// Current fault.
    pub fn fault(&self) -> Fault {
        self.fault
    }

    /// Command mode of the command in force.
    pub fn command_mode(&self) -> CommandMode {
        self.held.reference.mode()
    }

    /// Whether the command in force was clamped to the voltage limit.
    pub fn limit_active(&self) -> bool {
        self.clamped
    }

    /// Whether the brake is commanded closed (the inverter is not running); the brake itself
    /// follows after its delay (`Plant::brake_state`).
    pub fn brake_engaged(&self) -> bool {
        self.status() != InverterStatus::Running
    }

    /// What the stage applies over the current step.
    #[inline(always)]
    pub fn output(&self) -> StageOutput {
        if self.status() == InverterStatus::Running {
            StageOutput::Voltage(self.held.reference.waveform())
        } else {
            StageOutput::Off
        }
    }
}

/// What the stage applies to the stator terminals during a step.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum StageOutput {
    /// The modulator's voltage, held, rotating or from duty cycles \[V\].
    Voltage(Waveform),
    /// Switching inverter between two edges: each leg on a rail (or on a diode in dead time).
    Legs(Legs),
    /// Gates off: the freewheeling diodes between the terminals and the DC link.
    Off,
}

impl StageOutput {
    /// Terminal voltage of a running stage at link voltage `u_dc` \[V\] and simulated time `t`
    /// \[s\] (a held vector does not depend on `t`): the held vector, scaled onto the circle
    /// u_dc/√3 if it lies outside (the modulator saturates). `None` while switched off (the
    /// diode bridge decides).
    #[inline(always)]
    pub fn voltage(&self, u_dc: f64, t: f64) -> Option<Ab> {
        match *self {
            StageOutput::Voltage(w) => Some(w.applied(t, u_dc.max(0.0), FRAC_1_SQRT_3)),
            // Without the stator current the resistive device drops are left out.
            StageOutput::Legs(l) => Some(l.voltage(u_dc, [0.0; 2])),
            StageOutput::Off => None,
        }
    }
}

/// `|i| > limit`, the same answer as `i[0].hypot(i[1]) > limit`, without the libm call away from
/// the limit: |i|² = i·i is computed with a relative error of a few ulp, so outside a band of
/// ±10⁻⁶ around limit² the comparison of the squares decides; inside it (and for limits whose
/// square is not a normal float) `hypot` does.
#[inline(always)]
fn above(i: Ab, limit: f64) -> bool {
    let m2 = i[0] * i[0] + i[1] * i[1];
    let l2 = limit * limit;
    if l2.is_normal() {
        if m2 < l2 * (1.0 - 1e-6) {
            return false;
        }
        if m2 > l2 * (1.0 + 1e-6) {
            return true;
        }
    }
    i[0].hypot(i[1]) > limit
}

/// 1/√3: the SVPWM linear limit per volt of DC link.
pub const FRAC_1_SQRT_3: f64 = 0.577_350_269_189_625_8;

#[cfg(test)]
mod tests {
    use super::*;

    /// The trip comparison without hypot agrees with hypot's, also next to the limit, for
    /// tiny, huge and non-finite currents.
    #[test]
    fn current_limit_comparison_agrees_with_hypot() {
        let limits = [0.0, 1e-200, 1e-3, 1.0, 25.0, 36.0, 1e200, f64::INFINITY];
        let mut currents = vec![
            [0.0, 0.0],
            [f64::NAN, 0.0],
            [f64::INFINITY, 1.0],
            [-1e300, 1e300],
            [3e-170, 0.0],
        ];
        for k in 0..2000 {
            let a = f64::from(k) * 0.618_033_988_749_895 % 1.0 * std::f64::consts::TAU;
            for r in [1e-3, 0.999_999_9, 1.0, 1.000_000_1, 25.0, 36.0, 1e199] {
                currents.push([r * a.cos(), r * a.sin()]);
            }
        }
        for &l in &limits {
            for &i in &currents {
                for s in [1.0, 25.0, 36.0] {
                    let i = [i[0] * s, i[1] * s];
                    assert_eq!(above(i, l), i[0].hypot(i[1]) > l, "{i:?} {l}");
                }
            }
        }
    }

    fn stage() -> InverterStage {
        InverterStage::new(&InverterParams {
            one_period_delay: false,
            ..Default::default()
        })
    }

    fn on(u: f64) -> VoltageCommand {
        VoltageCommand {
            reference: VoltageReference::AlphaBetaHold([u, 0.0]),
            enable: true,
            fault_reset: false,
        }
    }

    #[test]
    fn oversized_commands_are_clamped_and_nan_rejected() {
        let mut s = stage();
        assert_eq!(s.apply(on(100.0)), CommandOutcome::Applied);
        assert_eq!(s.apply(on(1e6)), CommandOutcome::Clamped);
        let applied = |s: &InverterStage| s.output().voltage(s.dc_link_voltage(), 0.0);
        let limit = s.voltage_limit();
        assert!((applied(&s).unwrap()[0] - limit).abs() < 1e-9 * limit);
        assert_eq!(s.apply(on(f64::NAN)), CommandOutcome::Rejected);
        // The previous (clamped) voltage is held.
        assert!((applied(&s).unwrap()[0] - limit).abs() < 1e-9 * limit);
        // Saturation follows the actual link: at half the link voltage, half the limit.
        assert!(
            (s.output().voltage(0.5 * s.dc_link_voltage(), 0.0).unwrap()[0] - 0.5 * limit).abs()
                < 1e-9 * limit
        );
        // A disabling command is taken whatever its voltage.
        let off = VoltageCommand {
            reference: VoltageReference::AlphaBetaHold([f64::NAN, 0.0]),
            enable: false,
            fault_reset: false,
        };
        assert_eq!(s.apply(off), CommandOutcome::Applied);
        assert_eq!(s.status(), InverterStatus::Off);
        assert!(s.brake_engaged());
    }

    #[test]
    fn overcurrent_latches_until_a_reset_with_enable_clear() {
        let mut s = stage();
        s.apply(on(10.0));
        assert!(s.check_current([200.0, 0.0]));
        assert_eq!(s.status(), InverterStatus::Tripped);
        s.apply(on(10.0));
        assert_eq!(
            s.status(),
            InverterStatus::Tripped,
            "enable alone does not clear it"
        );
        s.apply(VoltageCommand {
            fault_reset: true,
            ..VoltageCommand::default()
        });
        assert_eq!(s.fault(), Fault::None);
        s.apply(on(10.0));
        assert_eq!(s.status(), InverterStatus::Running);
    }

    #[test]
    fn command_timeout_clears_with_the_next_valid_command() {
        let mut s = stage();
        s.apply(on(10.0));
        s.trip(Fault::CommandTimeout);
        assert_eq!(s.status(), InverterStatus::Tripped);
        s.apply(on(f64::NAN));
        assert_eq!(
            s.status(),
            InverterStatus::Tripped,
            "a rejected command does not clear it"
        );
        s.apply(on(10.0));
        assert_eq!(s.status(), InverterStatus::Running);
    }

    #[test]
    fn one_period_delay_applies_the_previous_command() {
        let mut s = InverterStage::new(&InverterParams {
            one_period_delay: true,
            ..Default::default()
        });
        s.apply(on(10.0));
        assert_eq!(s.status(), InverterStatus::Off, "first period: nothing yet");
        s.apply(on(20.0));
        assert_eq!(
            s.output(),
            StageOutput::Voltage(Waveform::Held([10.0, 0.0]))
        );
    }
}
