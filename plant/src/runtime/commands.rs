//! The command rules of a control period: which offered command is taken (on time, late, or
//! stale and dropped), what the inverter makes of it (applied, clamped, rejected), and the
//! watchdog that trips a drive without valid commands. Time here is simulated time, counted
//! in control periods, so that the rules are deterministic; wall-clock facts (a dead or
//! stalled controller) come in from the transport adapter as [`Liveness`].

use super::wire_map::{voltage_command, UnknownMode};
use crate::model::{CommandOutcome, DriveId, Fault, Plant};
use crane_controller_sdk::wire::plant_to_controller::command_flags;
use crane_controller_sdk::wire::{ControllerCommand, TimingCounters};

/// How the plant takes commands.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Pacing {
    /// Only the command answering the current period is taken; the adapter waits for it.
    Lockstep,
    /// The newest command answering the current or the previous period is taken; older ones
    /// are stale and never applied.
    Realtime,
}

/// What the rules did with an offered command.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Offer {
    /// It answers the current period: taken.
    OnTime,
    /// Realtime: it answers the previous period and is the newest so far: taken unless an
    /// on-time one follows.
    Late,
    /// Not taken (an older period, a future one, superseded, or while paused): counted stale.
    Stale,
}

/// What the adapter knows of the controller at the end of a period.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Liveness {
    /// Alive (or not known to be gone).
    Alive,
    /// Gone: its node died or its command port closed, or (lockstep, when asked for) it took
    /// longer than the stall limit to answer. Every running drive trips.
    Lost,
}

/// The command side of the per-period rules.
#[derive(Debug, Clone, PartialEq)]
pub struct CommandRules {
    pacing: Pacing,
    taken: Option<(ControllerCommand, Offer)>,
    flags: [u32; 2],
    last_valid_period: [u64; 2],
    controller_seen: bool,
    timeout_periods: u64,
}

impl CommandRules {
    /// Rules tripping a drive after `timeout_periods` control periods without a valid command.
    pub fn new(pacing: Pacing, timeout_periods: u64) -> Self {
        Self {
            pacing,
            taken: None,
            flags: [0; 2],
            last_valid_period: [0; 2],
            controller_seen: false,
            timeout_periods: timeout_periods.max(1),
        }
    }

    /// Whether any controller has sent a command yet.
    pub fn controller_seen(&self) -> bool {
        self.controller_seen
    }

    /// The command flags of each drive's last command (`command_flags`).
    pub fn flags(&self) -> [u32; 2] {
        self.flags
    }

    /// Whether the command answering the current period has been taken.
    pub fn has_on_time(&self) -> bool {
        matches!(self.taken, Some((_, Offer::OnTime)))
    }

    /// Offer a received command for `period`.
    pub fn offer(
        &mut self,
        cmd: &ControllerCommand,
        period: u64,
        counters: &mut TimingCounters,
    ) -> Offer {
        counters.commands_received += 1;
        let answers = cmd.answers_period;
        let offer = match self.pacing {
            Pacing::Lockstep if answers == period && !self.has_on_time() => Offer::OnTime,
            Pacing::Lockstep => Offer::Stale,
            Pacing::Realtime if answers == period => Offer::OnTime,
            Pacing::Realtime if answers.checked_add(1) == Some(period) && !self.has_on_time() => {
                Offer::Late
            }
            Pacing::Realtime => Offer::Stale,
        };
        if offer == Offer::Stale {
            counters.stale_commands += 1;
            return offer;
        }
        if self.taken.is_some() {
            counters.stale_commands += 1; // superseded before it was applied
        }
        self.taken = Some((*cmd, offer));
        offer
    }

    /// Count a command received while paused: it answers a held state and is never applied.
    pub fn discard(counters: &mut TimingCounters) {
        counters.commands_received += 1;
        counters.stale_commands += 1;
    }

    /// Close `period`: apply the taken command (if any) with the inverter's rules, then the
    /// watchdog. Returns the command applied and the drives tripped now.
    pub fn close(
        &mut self,
        plant: &mut Plant,
        period: u64,
        liveness: Liveness,
        counters: &mut TimingCounters,
    ) -> (Option<ControllerCommand>, [bool; 2]) {
        let taken = self.taken.take();
        match taken {
            Some((_, Offer::OnTime)) => counters.commands_on_time += 1,
            Some((_, Offer::Late)) => {
                counters.late_commands += 1;
                counters.missing_commands += 1;
            }
            Some((_, Offer::Stale)) => unreachable!("stale commands are never taken"),
            None if self.controller_seen => counters.missing_commands += 1,
            None => {}
        }
        let applied = taken.map(|(cmd, _)| cmd);
        if let Some(cmd) = &applied {
            self.apply(plant, cmd, period, counters);
        }
        let mut trips = [false; 2];
        if self.controller_seen {
            for d in DriveId::ALL {
                let k = d.index();
                let starved =
                    period.saturating_sub(self.last_valid_period[k]) >= self.timeout_periods;
                trips[k] = liveness == Liveness::Lost || starved;
            }
        }
        (applied, self.trip(plant, trips, counters))
    }

    /// Trip the drives marked in `trips` that have no fault yet; returns which tripped.
    pub fn trip(
        &mut self,
        plant: &mut Plant,
        trips: [bool; 2],
        counters: &mut TimingCounters,
    ) -> [bool; 2] {
        let mut tripped = [false; 2];
        for d in DriveId::ALL {
            let inv = plant.inverter_mut(d);
            if trips[d.index()] && inv.fault() == Fault::None {
                inv.trip(Fault::CommandTimeout);
                counters.command_timeouts += 1;
                tripped[d.index()] = true;
            }
        }
        tripped
    }

    /// Hand a command to the inverters: unknown modes, non-finite values, negative phasor
    /// amplitudes and duty cycles outside 0..1 rejected (previous reference kept), oversized
    /// voltages clamped, both counted and flagged.
    pub fn apply(
        &mut self,
        plant: &mut Plant,
        cmd: &ControllerCommand,
        period: u64,
        counters: &mut TimingCounters,
    ) {
        if !self.controller_seen {
            // The watchdog counts from the first command, valid or not.
            self.last_valid_period = [period; 2];
            self.controller_seen = true;
        }
        let epoch = plant.period_start_time(cmd.answers_period);
        let outcomes = [
            (DriveId::Slewing, &cmd.slewing),
            (DriveId::Derricking, &cmd.derricking),
        ]
        .map(|(d, c)| match voltage_command(c, epoch) {
            Ok(v) => plant.inverter_mut(d).apply(v),
            Err(UnknownMode(_)) => CommandOutcome::Rejected,
        });
        for (k, o) in outcomes.iter().enumerate() {
            self.flags[k] = match o {
                CommandOutcome::Applied => 0,
                CommandOutcome::Clamped => {
                    counters.clamped_commands += 1;
                    command_flags::CLAMPED
                }
                CommandOutcome::Rejected => {
                    counters.rejected_commands += 1;
                    command_flags::REJECTED
                }
            };
            if *o != CommandOutcome::Rejected {
                self.last_valid_period[k] = period;
            }
        }
    }

    /// After a plant reset: the flags of the last command are forgotten.
    pub fn reset_flags(&mut self) {
        self.flags = [0; 2];
    }

    /// Realign the watchdog after the period index jumped back (a reset) to `period`. (A pause
    /// needs nothing: the watchdog counts simulated periods, which a pause does not advance,
    /// so pausing and resuming can neither trip a live controller nor mask a dead one.)
    pub fn realign(&mut self, period: u64) {
        if self.controller_seen {
            self.last_valid_period = [period; 2];
        }
    }
}
