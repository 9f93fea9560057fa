//! The plant: crane mechanics, two drives (motor, brake, gear) and their inverter stages,
//! advanced by a fixed-step RK4 `step()` that never allocates.

use super::drive::DriveTrain;
use super::integrator::rk4_step;
use super::inverter::{CommandOutcome, InverterStage, StageOutput, VoltageCommand};
use super::mechanics::{CraneMechanics, Disturbance};
use super::motor::{Ab, InductionMachine};
use super::params::{DriveParams, PlantParams};
use super::state::{idx, rotor_flux, stator_current, DriveId, StateVector, DOF};
use super::validate::{validate, ParamError};

/// One drive's motor and drive train.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Drive {
    /// Motor coefficients.
    pub machine: InductionMachine,
    /// Gear and brake.
    pub train: DriveTrain,
}

impl Drive {
    fn new(p: &DriveParams, total_inertia: f64) -> Self {
        Self {
            machine: InductionMachine::new(&p.motor),
            train: DriveTrain::new(p, total_inertia),
        }
    }
}

/// What each drive sees during one step: the stage output and the brake.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct DriveInput {
    /// Terminal voltage law over the step.
    pub stage: StageOutput,
    /// Holding brake engaged.
    pub brake: bool,
    /// Inverter phase a open: the α current is held at zero and the α terminal voltage is
    /// whatever the machine induces.
    pub phase_a_open: bool,
}

/// Inputs held over one step.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct StepInputs {
    /// Slewing and derricking drive inputs.
    pub drives: [DriveInput; 2],
    /// External loads.
    pub disturbance: Disturbance,
}

/// The pure model: coefficients and the derivative function.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Model {
    /// Crane mechanics.
    pub mech: CraneMechanics,
    /// Slewing and derricking drives.
    pub drives: [Drive; 2],
}

#[inline(always)]
fn split(y: &StateVector) -> ([f64; DOF], [f64; DOF]) {
    let q = std::array::from_fn(|i| y[i]);
    let v = std::array::from_fn(|i| y[idx::RATE + i]);
    (q, v)
}

impl Model {
    /// Coefficients from validated parameters.
    pub fn new(p: &PlantParams) -> Self {
        Self {
            mech: CraneMechanics::new(&p.crane, &p.resistance),
            drives: [
                Drive::new(&p.slewing_drive, p.crane.slewing_drive_inertia_kgm2),
                Drive::new(&p.derricking_drive, p.crane.derricking_drive_inertia_kgm2),
            ],
        }
    }

    /// dy/dt of the whole plant at simulated time `t` [s] (the inverter outputs may depend on
    /// it inside a step).
    #[inline(always)]
    pub fn derivative(&self, t: f64, y: &StateVector, inp: &StepInputs) -> StateVector {
        let (q, v) = split(y);
        let mut dy = StateVector::zeros();
        let (mut f, pw) = self.mech.generalised_forces(&q, &v, &inp.disturbance);
        let mut copper = [0.0; 2];
        let mut gear_loss = 0.0;
        let mut brake_loss = 0.0;
        let mut iron = 0.0;
        let mut windage = 0.0;
        for d in DriveId::ALL {
            let k = d.index();
            let (drive, input) = (&self.drives[k], &inp.drives[k]);
            let (i1, psi2) = (stator_current(y, d), rotor_flux(y, d));
            let c = d.coordinate();
            let omega_m = drive.train.motor_speed(v[c]);
            let mut u = input.stage.voltage(i1, t);
            let mut rates = drive.machine.rates(i1, psi2, u, omega_m);
            if input.phase_a_open {
                // i_a = 0 ⇔ i_α = 0: the α terminal voltage is the induced one, no current.
                u[0] = drive.machine.r1 * i1[0] + drive.machine.kr * rates.dpsi2[0];
                rates.di1[0] = 0.0;
            }
            let o = d.motor_offset();
            dy[o] = rates.di1[0];
            dy[o + 1] = rates.di1[1];
            dy[o + 2] = rates.dpsi2[0];
            dy[o + 3] = rates.dpsi2[1];
            let torque = drive.machine.torque(i1, psi2);
            let m_fw = drive.machine.friction_windage_torque(omega_m);
            windage += m_fw * omega_m;
            let t = drive
                .train
                .transmit(torque - m_fw, omega_m, input.brake, f[c]);
            f[c] += t.load_torque;
            gear_loss += t.gear_loss;
            brake_loss += t.brake_loss;
            let [cs, cr] = drive.machine.copper_losses(i1, psi2);
            copper[0] += cs;
            copper[1] += cr;
            iron += drive.machine.iron_loss(u);
            dy[idx::E_IN_SLEW + k] = drive.machine.input_power(u, i1);
        }
        let a = self.mech.solve_accelerations(&q, &f);
        for i in 0..DOF {
            dy[i] = v[i];
            dy[idx::RATE + i] = a[i];
        }
        dy[idx::E_COPPER] = copper[0];
        dy[idx::E_ROTOR_COPPER] = copper[1];
        dy[idx::E_DAMPING] = pw.damping;
        dy[idx::E_FRICTION] = pw.friction;
        dy[idx::E_DRIVE] = gear_loss;
        dy[idx::E_BRAKE] = brake_loss;
        dy[idx::E_IRON] = iron;
        dy[idx::E_WINDAGE] = windage;
        dy[idx::E_EXTERNAL] = pw.external;
        dy
    }

    /// Energy stored in the plant [J]: kinetic, potential and magnetic.
    pub fn stored_energy(&self, y: &StateVector) -> f64 {
        let (q, v) = split(y);
        let magnetic: f64 = DriveId::ALL
            .iter()
            .map(|&d| {
                self.drives[d.index()]
                    .machine
                    .magnetic_energy(stator_current(y, d), rotor_flux(y, d))
            })
            .sum();
        self.mech.kinetic_energy(&q, &v) + self.mech.potential_energy(&q) + magnetic
    }
}

/// Below this magnitude a state is set to zero. Currents and speeds that decay exponentially
/// (inverter off, brake engaged) would otherwise reach subnormal floats, which make arithmetic
/// 20× slower: fatal for a real-time loop. 1e-100 is far below any physical resolution, and
/// products of up to three such values stay normal.
const FLUSH_TO_ZERO: f64 = 1e-100;

#[inline(always)]
fn flush_tiny(y: &mut StateVector) {
    for v in y.as_mut_slice() {
        if v.abs() < FLUSH_TO_ZERO {
            *v = 0.0;
        }
    }
}

/// The running plant: model, state, inverter stages and the step counter.
#[derive(Debug, Clone, PartialEq)]
pub struct Plant {
    pub(super) params: PlantParams,
    pub(super) model: Model,
    pub(super) y: StateVector,
    pub(super) initial: StateVector,
    pub(super) inverters: [InverterStage; 2],
    pub(super) disturbance: Disturbance,
    step_index: u64,
    dt: f64,
    steps_per_period: u64,
    /// Energy put in by discontinuous changes (a load picked up) [J].
    pub(super) jump_external_j: f64,
    /// Energy lost in discontinuous changes (a phase opened under current) [J].
    pub(super) jump_dissipated_j: f64,
    diverged_at: Option<u64>,
}

impl Plant {
    /// A plant at the paper's initial state (3): at rest, x = z = x0, β = x0/r, currents zero.
    pub fn new(params: &PlantParams) -> Result<Self, ParamError> {
        validate(params)?;
        let mut y = StateVector::zeros();
        let x0 = params.crane.initial_outreach_m;
        y[idx::X] = x0;
        y[idx::Z] = x0;
        y[idx::BETA] = x0 / params.crane.drum_radius_m;
        Ok(Self {
            params: params.clone(),
            model: Model::new(params),
            y,
            initial: y,
            inverters: [
                InverterStage::new(&params.slewing_drive.inverter),
                InverterStage::new(&params.derricking_drive.inverter),
            ],
            disturbance: Disturbance::default(),
            step_index: 0,
            dt: params.simulation.dt_s,
            steps_per_period: u64::from(params.simulation.steps_per_period()),
            jump_external_j: 0.0,
            jump_dissipated_j: 0.0,
            diverged_at: None,
        })
    }

    /// Parameters the plant was built from.
    pub fn params(&self) -> &PlantParams {
        &self.params
    }

    /// The model's coefficients.
    pub fn model(&self) -> &Model {
        &self.model
    }

    /// The state vector.
    pub fn state(&self) -> &StateVector {
        &self.y
    }

    /// The state the plant started from (and returns to on [`Plant::reset`]).
    pub fn initial_state(&self) -> &StateVector {
        &self.initial
    }

    /// Replace the state (tests, initial conditions other than the paper's).
    pub fn set_state(&mut self, y: StateVector) {
        self.y = y;
        self.initial = y;
    }

    /// Back to the initial state, step 0, inverters off and fault-free, parameters (load mass)
    /// as built.
    pub fn reset(&mut self) {
        self.y = self.initial;
        self.step_index = 0;
        self.disturbance = Disturbance::default();
        self.model = Model::new(&self.params);
        self.inverters = [
            InverterStage::new(&self.params.slewing_drive.inverter),
            InverterStage::new(&self.params.derricking_drive.inverter),
        ];
        self.jump_external_j = 0.0;
        self.jump_dissipated_j = 0.0;
        self.diverged_at = None;
    }

    /// Steps taken.
    pub fn step_index(&self) -> u64 {
        self.step_index
    }

    /// Simulated time [s] = step index × dt (no accumulated rounding).
    pub fn time(&self) -> f64 {
        self.step_index as f64 * self.dt
    }

    /// Simulated time [s] at the start of control period `period` (the same f64 as
    /// [`Plant::time`] at that step).
    pub fn period_start_time(&self, period: u64) -> f64 {
        (period * self.steps_per_period) as f64 * self.dt
    }

    /// Plant step [s].
    pub fn dt(&self) -> f64 {
        self.dt
    }

    /// Plant steps per control period.
    pub fn steps_per_period(&self) -> u64 {
        self.steps_per_period
    }

    /// True at the start of a control period, when a new command is due.
    pub fn at_control_boundary(&self) -> bool {
        self.step_index.is_multiple_of(self.steps_per_period)
    }

    /// Index of the current control period.
    pub fn period_index(&self) -> u64 {
        self.step_index / self.steps_per_period
    }

    /// Hand both drives the commands of a new control period.
    pub fn apply_commands(&mut self, cmds: [VoltageCommand; 2]) -> [CommandOutcome; 2] {
        [
            self.inverters[0].apply(cmds[0]),
            self.inverters[1].apply(cmds[1]),
        ]
    }

    /// Inverter stage of a drive.
    pub fn inverter(&self, d: DriveId) -> &InverterStage {
        &self.inverters[d.index()]
    }

    /// Inverter stage of a drive, mutable (server-side faults such as command timeout).
    pub fn inverter_mut(&mut self, d: DriveId) -> &mut InverterStage {
        &mut self.inverters[d.index()]
    }

    /// Set the external loads (held until changed).
    pub fn set_disturbance(&mut self, dist: Disturbance) {
        self.disturbance = dist;
    }

    /// Current external loads.
    pub fn disturbance(&self) -> Disturbance {
        self.disturbance
    }

    /// The inputs held over the next step.
    pub fn step_inputs(&self) -> StepInputs {
        let input = |s: &InverterStage| DriveInput {
            stage: s.output(),
            brake: s.brake_engaged(),
            phase_a_open: s.phase_a_open(),
        };
        StepInputs {
            drives: [input(&self.inverters[0]), input(&self.inverters[1])],
            disturbance: self.disturbance,
        }
    }

    /// Advance one fixed step dt with the held inputs, then check the over-current trips, the
    /// trolley's travel limit switches and that the state is still finite.
    pub fn step(&mut self) {
        let inputs = self.step_inputs();
        let model = &self.model;
        let t0 = self.time();
        rk4_step(&mut self.y, t0, self.dt, |t, y| {
            model.derivative(t, y, &inputs)
        });
        flush_tiny(&mut self.y);
        self.step_index += 1;
        for d in DriveId::ALL {
            let i1 = stator_current(&self.y, d);
            self.inverters[d.index()].check_current(i1);
        }
        let (z, dz) = (self.y[idx::Z], self.y[idx::RATE + idx::Z]);
        let c = &self.params.crane;
        if (z < c.trolley_min_outreach_m && dz < 0.0) || (z > c.trolley_max_outreach_m && dz > 0.0)
        {
            self.inverters[DriveId::Derricking.index()].trip(super::inverter::Fault::LimitSwitch);
        }
        if self.diverged_at.is_none() && !self.y.as_slice().iter().all(|v| v.is_finite()) {
            self.diverged_at = Some(self.step_index);
        }
    }

    /// The step at which the state stopped being finite, if it did (a fault value or a
    /// parameter set outside what the fixed step can integrate).
    pub fn diverged_at(&self) -> Option<u64> {
        self.diverged_at
    }

    /// Terminal voltage applied to a drive's motor at the current state and time [V].
    pub fn applied_voltage(&self, d: DriveId) -> Ab {
        self.inverters[d.index()]
            .output()
            .voltage(stator_current(&self.y, d), self.time())
    }
}
