//! What both clock modes share: the plant, its sensors, the command handling with its safety
//! rules, counters, trace and report.

use super::ports::{PlantPorts, PortsError};
use super::sensors::Sensors;
use super::wire_map::voltage_command;
use super::ServeOptions;
use crate::model::{CommandOutcome, DriveId, Fault, Plant};
use crate::record::{PeriodEntry, RecordError, RecordWriter};
use crate::rt::monotonic_ns;
use crate::steplog::StepLog;
use crate::trace::TraceRecorder;
use crane_controller_sdk::wire::control::{control_kind, control_status};
use crane_controller_sdk::wire::plant_to_controller::{command_flags, plant_flags};
use crane_controller_sdk::wire::{
    ControlRequest, ControlResponse, ControllerCommand, PlantState, TimingCounters,
};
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
    /// Table 1 and the trace of the run.
    pub log: StepLog,
    /// Command record for replay, if recording.
    pub recorder: Option<RecordWriter>,
    /// Lockstep: time from publishing a state to receiving the command answering it [ns].
    pub round_trip_ns: hdrhistogram::Histogram<u64>,
    /// The drives' sensors, with their injected faults.
    pub sensors: Sensors,
    clock_mode: u32,
    flags: [u32; 2],
    last_valid_ns: [u64; 2],
    controller_seen: bool,
    timeout_ns: u64,
    stop: Arc<AtomicBool>,
    end_step: Option<u64>,
    schedule: Vec<ControlRequest>,
    paused: bool,
    last_published: Option<PlantState>,
}

/// Most control requests waiting for their time at once.
pub const SCHEDULE_CAPACITY: usize = 64;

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
        // Lockstep is not paced: wait for the trace writer rather than lose a row.
        let lossless = clock_mode == crane_controller_sdk::wire::clock_mode::LOCKSTEP;
        let log = StepLog::new(&plant, trace, opts.trace_every, lossless);
        Self {
            plant,
            ports,
            counters: TimingCounters::default(),
            log,
            recorder: None,
            round_trip_ns: hdrhistogram::Histogram::new_with_bounds(1, 60_000_000_000, 3)
                .expect("valid histogram bounds"),
            sensors,
            clock_mode,
            flags: [0; 2],
            last_valid_ns: [0; 2],
            controller_seen: false,
            timeout_ns: crate::rt::ns(opts.command_timeout),
            stop,
            end_step,
            schedule: Vec::with_capacity(SCHEDULE_CAPACITY),
            paused: false,
            last_published: None,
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
        self.counters.trace_rows_dropped = self.log.dropped();
        let mut st = self
            .sensors
            .state(&self.plant, self.clock_mode, self.flags, &self.counters);
        st.plant_flags = plant_flags;
        st.publish_monotonic_ns = self.ports.publish_state(&st)?;
        self.last_published = Some(st);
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

    /// Whether the simulation is paused.
    pub fn paused(&self) -> bool {
        self.paused
    }

    /// Answer pending control requests: validated ones are queued (applied at the next
    /// control-period boundary at or after their time), the others refused with a status.
    pub fn poll_control(&mut self) -> Result<(), PortsError> {
        let (t, k) = (self.plant.time(), self.plant.period_index());
        let schedule = &mut self.schedule;
        self.ports.serve_control(|r| {
            let status = match crate::control::validate(r) {
                Err(code) => code,
                Ok(()) if schedule.len() >= SCHEDULE_CAPACITY => control_status::SCHEDULE_FULL,
                Ok(()) => {
                    schedule.push(*r);
                    control_status::ACCEPTED
                }
            };
            ControlResponse {
                status,
                _reserved: 0,
                sim_time_s: t,
                period_index: k,
            }
        })?;
        Ok(())
    }

    /// Apply the queued control requests that are due, in the order they came, and record
    /// them. Call at a control-period boundary, before the period's command.
    pub fn apply_due_controls(&mut self, now_ns: u64) -> Result<(), RecordError> {
        let t = self.plant.time();
        let mut k = 0;
        while k < self.schedule.len() {
            if !crate::control::is_due(&self.schedule[k], t) {
                k += 1;
                continue;
            }
            let r = self.schedule.remove(k);
            if let Some(rec) = self.recorder.as_mut() {
                rec.push_control(self.plant.period_index(), &r)?;
            }
            self.apply_control(&r, now_ns);
        }
        Ok(())
    }

    fn apply_control(&mut self, r: &ControlRequest, now_ns: u64) {
        match r.kind {
            control_kind::PAUSE => self.paused = true,
            control_kind::RESUME if self.paused => {
                self.paused = false;
                // The pause does not count against the controller's command timeout.
                self.last_valid_ns = [now_ns; 2];
            }
            control_kind::RESUME => {}
            _ => {
                crate::control::apply_to_plant(&mut self.plant, r);
                super::sensors::apply_sensor_request(&mut self.sensors.faults, r);
                if r.kind == control_kind::RESET {
                    self.sensors.reset();
                    self.flags = [0; 2];
                }
            }
        }
    }

    /// Publish the current state flagged PAUSED (the period does not advance).
    /// The sensors are not sampled again: the last state is re-published with the flag (and
    /// the current counters), so that how long a pause lasts in wall time changes nothing a
    /// controller measures afterwards.
    pub fn publish_paused(&mut self) -> Result<PlantState, PortsError> {
        let Some(mut st) = self.last_published else {
            return self.publish_with_flags(plant_flags::PAUSED);
        };
        if st.period_index != self.plant.period_index() || st.step_index != self.plant.step_index()
        {
            // A reset (or another jump) since: sample once at the new state.
            return self.publish_with_flags(plant_flags::PAUSED);
        }
        self.counters.trace_rows_dropped = self.log.dropped();
        st.timing = self.counters;
        st.plant_flags = plant_flags::PAUSED;
        st.publish_monotonic_ns = self.ports.publish_state(&st)?;
        self.last_published = Some(st);
        Ok(st)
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
    pub fn advance_period(&mut self) -> Result<(), super::ServeError> {
        let bits = self.sensors.fault_bits();
        for _ in 0..self.plant.steps_per_period() {
            self.plant.step();
            self.log.after_step(&self.plant, bits);
        }
        match self.plant.diverged_at() {
            None => Ok(()),
            Some(step) => {
                let _ = self.publish_final();
                Err(super::ServeError::Diverged {
                    time_s: step as f64 * self.plant.dt(),
                    step,
                })
            }
        }
    }

    /// Stamp for now [ns].
    #[inline]
    pub fn now(&self) -> u64 {
        monotonic_ns()
    }
}
