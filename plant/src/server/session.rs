//! What both clock modes share: the plant, its sensors, the command handling with its safety
//! rules, counters, trace and report.

use super::ports::{PlantPorts, PortsError};
use super::wire_map::{voltage_command, Sensors};
use super::ServeOptions;
use crate::model::{CommandOutcome, DriveId, Fault, Plant};
use crate::record::{PeriodEntry, RecordError, RecordWriter};
use crate::report::{sample, CharacteristicsAccumulator};
use crate::rt::monotonic_ns;
use crate::trace::{row, TraceRecorder};
use crane_controller_sdk::wire::plant_to_controller::{command_flags, plant_flags};
use crane_controller_sdk::wire::{ControllerCommand, PlantState, TimingCounters};
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;

/// The running server's state.
pub struct Session {
    /// The plant.
    pub plant: Plant,
    /// The ports.
    pub ports: PlantPorts,
    /// Counters published with every state.
    pub counters: TimingCounters,
    /// Table 1 over the run.
    pub table: CharacteristicsAccumulator,
    /// Trace, if recording.
    pub trace: Option<TraceRecorder>,
    /// Command record for replay, if recording.
    pub recorder: Option<RecordWriter>,
    /// Lockstep: time from publishing a state to receiving the command answering it [ns].
    pub round_trip_ns: hdrhistogram::Histogram<u64>,
    sensors: Sensors,
    clock_mode: u32,
    flags: [u32; 2],
    last_valid_ns: [u64; 2],
    controller_seen: bool,
    timeout_ns: u64,
    trace_every: u64,
    trace_blocking: bool,
    stop: Arc<AtomicBool>,
    end_step: Option<u64>,
}

impl Session {
    /// A session around a fresh plant.
    pub fn new(
        plant: Plant,
        ports: PlantPorts,
        opts: &ServeOptions,
        clock_mode: u32,
        trace: Option<TraceRecorder>,
        stop: Arc<AtomicBool>,
    ) -> Self {
        let sensors = Sensors::new(plant.params());
        let end_step = opts
            .duration_s
            .map(|d| crate::offline::steps_for(d, plant.dt()));
        let mut trace = trace;
        if let Some(t) = trace.as_mut() {
            t.push_blocking(row(&plant)); // the initial state, as `simulate` records it
        }
        Self {
            plant,
            ports,
            counters: TimingCounters::default(),
            table: CharacteristicsAccumulator::default(),
            trace,
            recorder: None,
            round_trip_ns: hdrhistogram::Histogram::new_with_bounds(1, 60_000_000_000, 3)
                .expect("valid histogram bounds"),
            sensors,
            clock_mode,
            flags: [0; 2],
            last_valid_ns: [0; 2],
            controller_seen: false,
            timeout_ns: crate::rt::ns(opts.command_timeout),
            trace_every: opts.trace_every.max(1),
            // Lockstep is not paced: wait for the writer rather than lose a row.
            trace_blocking: clock_mode == crane_controller_sdk::wire::clock_mode::LOCKSTEP,
            stop,
            end_step,
        }
    }

    /// Whether Ctrl-C / SIGTERM asked to stop, or the duration is reached.
    #[inline]
    pub fn should_stop(&self) -> bool {
        self.stop.load(Ordering::Relaxed)
            || self.end_step.is_some_and(|n| self.plant.step_index() >= n)
    }

    /// Whether a Ctrl-C / SIGTERM came.
    #[inline]
    pub fn interrupted(&self) -> bool {
        self.stop.load(Ordering::Relaxed)
    }

    /// Whether any controller has sent a command yet.
    pub fn controller_seen(&self) -> bool {
        self.controller_seen
    }

    /// Sample the sensors and publish the state of the current control period.
    pub fn publish_state(&mut self) -> Result<PlantState, PortsError> {
        self.publish_with_flags(0)
    }

    /// Publish the last state, marked final: controllers end their run on it.
    pub fn publish_final(&mut self) -> Result<PlantState, PortsError> {
        self.publish_with_flags(plant_flags::FINAL)
    }

    fn publish_with_flags(&mut self, plant_flags: u32) -> Result<PlantState, PortsError> {
        if let Some(t) = &self.trace {
            self.counters.trace_rows_dropped = t.dropped();
        }
        let mut st = self
            .sensors
            .state(&self.plant, self.clock_mode, self.flags, &self.counters);
        st.plant_flags = plant_flags;
        st.publish_monotonic_ns = self.ports.publish_state(&st)?;
        Ok(st)
    }

    /// Hand a command to the inverter stages, with the safety rules: non-finite voltages are
    /// rejected (previous voltage held), oversized ones clamped, both counted and flagged.
    pub fn apply(&mut self, cmd: &ControllerCommand, now_ns: u64) {
        if !self.controller_seen {
            // The timeout counts from the first command, valid or not.
            self.last_valid_ns = [now_ns; 2];
        }
        let cmds = [
            voltage_command(&cmd.slewing),
            voltage_command(&cmd.derricking),
        ];
        let outcomes = self.plant.apply_commands(cmds);
        for (k, o) in outcomes.iter().enumerate() {
            self.flags[k] = match o {
                CommandOutcome::Applied => 0,
                CommandOutcome::Clamped => {
                    self.counters.clamped_commands += 1;
                    command_flags::CLAMPED
                }
                CommandOutcome::Rejected => {
                    self.counters.rejected_commands += 1;
                    command_flags::REJECTED
                }
            };
            if *o != CommandOutcome::Rejected {
                self.last_valid_ns[k] = now_ns;
            }
        }
        self.controller_seen = true;
    }

    /// Trip every drive that had no valid command within the timeout (once a controller has
    /// been seen). Returns which drives tripped now, [slewing, derricking].
    pub fn check_timeouts(&mut self, now_ns: u64) -> [bool; 2] {
        let mut tripped = [false; 2];
        if !self.controller_seen {
            return tripped;
        }
        for d in DriveId::ALL {
            let k = d.index();
            let inv = self.plant.inverter_mut(d);
            if now_ns.saturating_sub(self.last_valid_ns[k]) > self.timeout_ns
                && inv.fault() == Fault::None
            {
                inv.trip(Fault::CommandTimeout);
                self.counters.command_timeouts += 1;
                tripped[k] = true;
            }
        }
        tripped
    }

    /// Close the current period's input: the command applied (if any) and the trips, for the
    /// record. Call after `apply`/`check_timeouts` and before `advance_period`.
    pub fn record(
        &mut self,
        command: Option<&ControllerCommand>,
        trips: [bool; 2],
    ) -> Result<(), RecordError> {
        if let Some(r) = self.recorder.as_mut() {
            r.push(&PeriodEntry {
                period: self.plant.period_index(),
                command: command.copied(),
                trips,
            })?;
        }
        Ok(())
    }

    /// Flush and close the record, if recording.
    pub fn finish_record(&mut self) -> Result<(), RecordError> {
        match self.recorder.take() {
            Some(r) => r.finish(),
            None => Ok(()),
        }
    }

    /// Wall time of the oldest valid command of the two drives [ns].
    pub fn oldest_valid_ns(&self) -> u64 {
        self.last_valid_ns[0].min(self.last_valid_ns[1])
    }

    /// Command timeout [ns].
    pub fn timeout_ns(&self) -> u64 {
        self.timeout_ns
    }

    /// Advance one control period (its plant steps), accumulating the report and the trace.
    #[inline]
    pub fn advance_period(&mut self) {
        for _ in 0..self.plant.steps_per_period() {
            self.plant.step();
            self.table.add(&sample(&self.plant));
            if let Some(t) = self.trace.as_mut() {
                if self.plant.step_index() % self.trace_every == 0 {
                    if self.trace_blocking {
                        t.push_blocking(row(&self.plant));
                    } else {
                        t.push(row(&self.plant));
                    }
                }
            }
        }
    }

    /// Stamp for now [ns].
    #[inline]
    pub fn now(&self) -> u64 {
        monotonic_ns()
    }
}
