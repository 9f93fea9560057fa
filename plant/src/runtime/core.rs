//! [`Runtime`]: the plant with every per-period rule around it, and nothing of any transport.

use super::commands::{CommandRules, Liveness, Offer, Pacing};
use super::requests::{Request, RequestError, Timed};
use super::schedule::Schedule;
use super::sensors::Sensors;
use super::steplog::StepLog;
use crate::model::{Disturbance, DriveId, Plant};
use crate::record::{PeriodEntry, RecordError, RecordWriter};
use crate::report::RunReport;
use crate::trace::{TraceError, TraceRecorder, TraceSummary};
use crane_controller_sdk::wire::plant_to_controller::plant_flags;
use crane_controller_sdk::wire::{
    clock_mode, ControlRequest, ControlResponse, ControllerCommand, PlantState, TimingCounters,
};

/// How a run is set up.
pub struct RuntimeOptions {
    /// Lockstep or real-time command rules.
    pub pacing: Pacing,
    /// A drive trips after this long without a valid command [s of simulated time; in real
    /// time that is wall time].
    pub command_timeout_s: f64,
    /// Stop after this simulated time \[s\]; `None` runs until the adapter stops.
    pub duration_s: Option<f64>,
    /// Trace of the run.
    pub trace: Option<TraceRecorder>,
    /// Trace every n-th plant step.
    pub trace_every: u64,
    /// Record of the run's inputs, for replay.
    pub record: Option<RecordWriter>,
}

impl RuntimeOptions {
    /// Lockstep, 100 ms command timeout, no end, no trace, no record.
    pub fn lockstep() -> Self {
        Self {
            pacing: Pacing::Lockstep,
            command_timeout_s: 0.1,
            duration_s: None,
            trace: None,
            trace_every: 1,
            record: None,
        }
    }
}

/// Why a period could not be run. The run stops; the adapter publishes the final state and
/// writes the report it has.
#[derive(Debug, thiserror::Error)]
pub enum RuntimeError {
    /// The trace could not be written (lossless runs stop at once).
    #[error(transparent)]
    Trace(#[from] TraceError),
    /// The record could not be written.
    #[error(transparent)]
    Record(#[from] RecordError),
    /// The state stopped being finite.
    #[error(
        "the plant state became non-finite at t = {time_s} s (step {step}); the run was stopped"
    )]
    Diverged {
        /// Simulated time \[s\].
        time_s: f64,
        /// Plant step.
        step: u64,
    },
}

/// What closing a period did.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Closed {
    /// The command applied, if one was taken.
    pub applied: Option<ControllerCommand>,
    /// Drives tripped by the watchdog in this period [slewing, derricking].
    pub trips: [bool; 2],
}

/// The end of a run: its report, counters, trace and plant.
#[derive(Debug, Clone)]
pub struct Finished {
    /// Table 1 and energy.
    pub report: RunReport,
    /// Counters at the end.
    pub counters: TimingCounters,
    /// The trace written, if any.
    pub trace: Option<TraceSummary>,
    /// The final plant.
    pub plant: Plant,
}

/// The per-period core: plant, sensors, command rules and watchdog, counters, control
/// requests and their schedule, step log (Table 1 + trace) and record. A transport adapter
/// (the server), the in-process closed loop, `simulate` and `replay` all drive it through the
/// same calls: [`Runtime::begin_period`], [`Runtime::state`], [`Runtime::offer`],
/// [`Runtime::close_period`].
pub struct Runtime {
    plant: Plant,
    sensors: Sensors,
    rules: CommandRules,
    schedule: Schedule,
    counters: TimingCounters,
    log: StepLog,
    record: Option<RecordWriter>,
    clock_mode: u32,
    paused: bool,
    last_state: Option<PlantState>,
    end_step: Option<u64>,
}

impl Runtime {
    /// A run around `plant` (at its current state).
    pub fn new(plant: Plant, o: RuntimeOptions) -> Result<Self, TraceError> {
        let period_s = plant.params().simulation.control_period_s;
        let timeout_periods = (o.command_timeout_s / period_s).ceil().max(1.0) as u64;
        // Lockstep and offline runs are not paced: wait for the trace writer rather than lose
        // a row. Real time drops and counts.
        let lossless = o.pacing == Pacing::Lockstep;
        let log = StepLog::new(&plant, o.trace, o.trace_every, lossless)?;
        let end_step = o.duration_s.map(|d| plant.params().simulation.steps_for(d));
        Ok(Self {
            sensors: Sensors::new(plant.params()),
            rules: CommandRules::new(o.pacing, timeout_periods),
            schedule: Schedule::default(),
            counters: TimingCounters::default(),
            log,
            record: o.record,
            clock_mode: match o.pacing {
                Pacing::Lockstep => clock_mode::LOCKSTEP,
                Pacing::Realtime => clock_mode::REALTIME,
            },
            paused: false,
            last_state: None,
            end_step,
            plant,
        })
    }

    /// The plant.
    pub fn plant(&self) -> &Plant {
        &self.plant
    }

    /// Counters (as published in each state).
    pub fn counters(&self) -> &TimingCounters {
        &self.counters
    }

    /// Counters, for what only the adapter measures (wake-up latency, overruns).
    pub fn counters_mut(&mut self) -> &mut TimingCounters {
        &mut self.counters
    }

    /// Whether the run's duration is reached.
    pub fn at_end(&self) -> bool {
        self.end_step.is_some_and(|n| self.plant.step_index() >= n)
    }

    /// Whether the simulation is paused.
    pub fn paused(&self) -> bool {
        self.paused
    }

    /// Whether any controller has sent a command yet.
    pub fn controller_seen(&self) -> bool {
        self.rules.controller_seen()
    }

    /// Answer a control request: decoded and bounded, then queued for the next control-period
    /// boundary (or its time), or refused with a status. A cancel acts at once.
    pub fn submit(&mut self, raw: &ControlRequest) -> ControlResponse {
        let now_s = self.plant.time();
        let last_s = self.end_step.map(|n| n as f64 * self.plant.dt());
        let queued = Timed::decode(raw, now_s, last_s).and_then(|t| match t.request {
            Request::Cancel(target) => self.schedule.cancel(target).map(|_| 0),
            request => self.schedule.push(request, t.when),
        });
        let (status, request_id) = match queued {
            Ok(id) => (
                crane_controller_sdk::wire::control::control_status::ACCEPTED,
                id,
            ),
            Err(e) => (RequestError::status(&e), 0),
        };
        ControlResponse {
            status,
            request_id,
            sim_time_s: now_s,
            period_index: self.plant.period_index(),
        }
    }

    /// Start a control period: apply the requests that are due, in the order they came, and
    /// record them.
    pub fn begin_period(&mut self) -> Result<(), RuntimeError> {
        while let Some(r) = self.schedule.next_due(self.plant.time()) {
            if let Some(rec) = self.record.as_mut() {
                rec.push_control(
                    self.plant.period_index(),
                    &super::wire_map::request_to_wire(&r),
                )?;
            }
            self.apply_request(r);
        }
        Ok(())
    }

    /// Apply a decoded request now (replay applies recorded ones through this).
    pub fn apply_request(&mut self, r: Request) {
        let p = &mut self.plant;
        match r {
            Request::Pause => self.paused = true,
            Request::Resume => self.paused = false,
            Request::Reset => {
                p.reset();
                self.sensors.reset();
                self.rules.reset_flags();
                self.rules.realign(0);
                self.last_state = None;
            }
            Request::LoadMass(kg) => {
                p.set_load_mass(kg);
            }
            Request::Wind(w) => p.set_disturbance(w),
            Request::PhaseLoss(d, open) => p.set_phase_loss(d, open),
            Request::DcLink(d, v) => {
                p.set_dc_link_voltage(d, v);
            }
            Request::Encoder(d, health) => self.sensors.set_encoder(d, health),
            Request::CurrentOffset(d, amps) => self.sensors.set_current_offset(d, amps),
            Request::ClearFaults => {
                let m = p.nominal_load_mass();
                p.set_load_mass(m);
                p.set_disturbance(Disturbance::default());
                for d in DriveId::ALL {
                    p.set_phase_loss(d, false);
                    let v = p.params().drive(d).inverter.dc_link_voltage_v;
                    p.set_dc_link_voltage(d, v);
                }
                self.sensors.clear_faults();
            }
            Request::Cancel(target) => {
                let _ = self.schedule.cancel(target);
            }
        }
    }

    /// The state of the current control period: the sensors sampled once (call once per
    /// period, before its command).
    pub fn state(&mut self) -> PlantState {
        self.sample(0)
    }

    /// The last state again, flagged PAUSED with the current counters. The sensors are not
    /// sampled again, so how long a pause lasts in wall time changes nothing a controller
    /// measures afterwards.
    pub fn paused_state(&mut self) -> PlantState {
        match self.last_state {
            Some(mut st)
                if st.period_index == self.plant.period_index()
                    && st.step_index == self.plant.step_index() =>
            {
                self.counters.trace_rows_dropped = self.log.dropped();
                st.timing = self.counters;
                st.plant_flags = plant_flags::PAUSED;
                self.last_state = Some(st);
                st
            }
            // No state yet at this step (a reset since): sample once.
            _ => self.sample(plant_flags::PAUSED),
        }
    }

    /// The state marked final: controllers end their run on it.
    pub fn final_state(&mut self) -> PlantState {
        self.sample(plant_flags::FINAL)
    }

    fn sample(&mut self, flags: u32) -> PlantState {
        self.counters.trace_rows_dropped = self.log.dropped();
        let mut st = self.sensors.state(
            &self.plant,
            self.clock_mode,
            self.rules.flags(),
            &self.counters,
        );
        st.plant_flags = flags;
        self.last_state = Some(st);
        st
    }

    /// Offer a command received for the current period.
    pub fn offer(&mut self, cmd: &ControllerCommand) -> Offer {
        if self.paused {
            CommandRules::discard(&mut self.counters);
            return Offer::Stale;
        }
        self.rules
            .offer(cmd, self.plant.period_index(), &mut self.counters)
    }

    /// Whether the command answering the current period has been taken.
    pub fn has_on_time(&self) -> bool {
        self.rules.has_on_time()
    }

    /// Close the current period: apply the command taken (if any) with the safety rules, run
    /// the watchdog, record the period, and advance its plant steps (Table 1, trace).
    pub fn close_period(&mut self, liveness: Liveness) -> Result<Closed, RuntimeError> {
        let period = self.plant.period_index();
        self.plant.begin_control_period();
        let (applied, trips) =
            self.rules
                .close(&mut self.plant, period, liveness, &mut self.counters);
        self.finish_period(Closed { applied, trips })
    }

    /// Close the current period with recorded inputs (replay): the command applied and the
    /// drives tripped, exactly as the recorded run did.
    pub fn close_recorded(
        &mut self,
        command: Option<&ControllerCommand>,
        trips: [bool; 2],
    ) -> Result<Closed, RuntimeError> {
        let period = self.plant.period_index();
        self.plant.begin_control_period();
        if let Some(cmd) = command {
            self.rules
                .apply(&mut self.plant, cmd, period, &mut self.counters);
        }
        let trips = self.rules.trip(&mut self.plant, trips, &mut self.counters);
        self.finish_period(Closed {
            applied: command.copied(),
            trips,
        })
    }

    fn finish_period(&mut self, closed: Closed) -> Result<Closed, RuntimeError> {
        if let Some(r) = self.record.as_mut() {
            r.push(&PeriodEntry {
                period: self.plant.period_index(),
                command: closed.applied,
                trips: closed.trips,
            })?;
        }
        let bits = self.sensors.fault_bits();
        for _ in 0..self.plant.steps_per_period() {
            self.plant.step();
            self.log.after_step(&self.plant, bits)?;
        }
        match self.plant.diverged_at() {
            None => Ok(closed),
            Some(step) => Err(RuntimeError::Diverged {
                time_s: step as f64 * self.plant.dt(),
                step,
            }),
        }
    }

    /// End the run: close the record and the trace, and report. `wall_s` is the run's wall
    /// time. A failure to close the record or the trace comes with the report, which is whole
    /// either way.
    pub fn finish(mut self, wall_s: f64) -> (Finished, Result<(), RuntimeError>) {
        let record = self.record.take().map_or(Ok(()), RecordWriter::finish);
        let (characteristics, trace) = self.log.finish();
        let (trace, trace_error) = match trace {
            Ok(t) => (t, None),
            Err(e) => (None, Some(e)),
        };
        if let Some(t) = &trace {
            self.counters.trace_rows_dropped = t.dropped;
        }
        let outcome = match (record, trace_error) {
            (Err(e), _) => Err(e.into()),
            (Ok(()), Some(e)) => Err(e.into()),
            (Ok(()), None) => Ok(()),
        };
        let finished = Finished {
            report: RunReport::of(&self.plant, wall_s, characteristics),
            counters: self.counters,
            trace,
            plant: self.plant,
        };
        (finished, outcome)
    }
}
