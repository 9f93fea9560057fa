//! The plant: crane mechanics, two drives (motor, brake, gear) and their inverter stages,
//! advanced by a fixed-step RK4 `step()` that never allocates.

use super::brake::{BrakeState, BrakeTimer};
use super::dc_link::{LinkCoefficients, LinkSwitches};
use super::diode_bridge::{self, Conduction};
use super::drive::DriveTrain;
use super::integrator::{rk4_step, rk4_step_nodes};
use super::inverter::{
    CommandOutcome, Fault, InverterStage, InverterStatus, StageOutput, VoltageCommand,
    FRAC_1_SQRT_3,
};
use super::mechanics::{CraneMechanics, Disturbance};
use super::modulator::Waveform;
use super::motor::{Ab, InductionMachine};
use super::params::{DriveParams, InverterModel, PlantParams};
use super::state::{idx, rotor_flux, stator_current, DriveId, StateVector, DOF};
use super::switching::{svpwm_duties, Legs, PeriodAverages, SwitchingModulator};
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
    /// Which freewheeling diodes conduct (used while the stage is off).
    pub conduction: Conduction,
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
    /// Per DC link: rectifier source e_r \[V\] and chopper on.
    pub links: [(f64, bool); 2],
    /// External loads.
    pub disturbance: Disturbance,
}

impl StepInputs {
    /// The inputs with every time-dependent voltage law evaluated at `t` \[s\]
    /// ([`Waveform::frozen_at`]): what the derivative sees at `t`, bit for bit.
    #[inline(always)]
    pub fn frozen_at(&self, t: f64) -> StepInputs {
        let mut out = *self;
        for d in &mut out.drives {
            if let StageOutput::Voltage(w) = &d.stage {
                d.stage = StageOutput::Voltage(w.frozen_at(t));
            }
        }
        out
    }

    /// The inputs at the RK4 node times t, t + h/2 and t + h ([`Waveform::frozen_at_nodes`]).
    #[inline(always)]
    pub fn frozen_at_nodes(&self, t: f64, h: f64) -> [StepInputs; 3] {
        let mut out = [*self; 3];
        for k in 0..2 {
            if let StageOutput::Voltage(w) = &self.drives[k].stage {
                let w = w.frozen_at_nodes(t, h);
                for (node, w) in out.iter_mut().zip(w) {
                    node.drives[k].stage = StageOutput::Voltage(w);
                }
            }
        }
        out
    }
}

/// The pure model: coefficients and the derivative function.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Model {
    /// Crane mechanics.
    pub mech: CraneMechanics,
    /// Slewing and derricking drives.
    pub drives: [Drive; 2],
    /// DC link 0 and 1 (link 1 unused, capacitance 0, when the link is shared).
    pub links: [LinkCoefficients; 2],
    /// Link of each drive.
    pub link_of: [usize; 2],
    /// Forward voltage of one diode \[V\].
    pub diode_forward_v: f64,
}

/// Voltage, stator current rate and rotor flux rate of one drive's machine at one stage.
struct Terminal {
    u: Ab,
    di1: Ab,
    dpsi2: Ab,
    diode_loss: f64,
    /// Conduction loss of a running switching inverter's devices \[W\].
    conduction_loss: f64,
    /// Iron loss \[W\] (the iron conductance sits behind the inverter: none while it is off).
    iron_loss: f64,
    /// Current drawn from the DC link \[A\].
    link_current: f64,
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
        let l = &p.dc_link;
        let omega = p.grid.omega();
        let (links, link_of) = if l.shared {
            (
                [
                    LinkCoefficients::new(l, 2.0 * l.capacitance_f, omega),
                    LinkCoefficients::new(l, 0.0, omega),
                ],
                [0, 0],
            )
        } else {
            let c = LinkCoefficients::new(l, l.capacitance_f, omega);
            ([c, c], [0, 1])
        };
        Self {
            mech: CraneMechanics::new(&p.crane, &p.resistance),
            drives: [
                Drive::new(&p.slewing_drive, p.crane.slewing_drive_inertia_kgm2),
                Drive::new(&p.derricking_drive, p.crane.derricking_drive_inertia_kgm2),
            ],
            links,
            link_of,
            diode_forward_v: l.diode_forward_voltage_v,
        }
    }

    /// The voltage R1·i1 + k_r·dψ2/dt the machine needs for di1/dt = 0, and dψ2/dt.
    #[inline(always)]
    fn back_voltage(drive: &Drive, i1: Ab, psi2: Ab, omega_m: f64) -> (Ab, Ab) {
        let r0 = drive.machine.rates(i1, psi2, [0.0, 0.0], omega_m);
        let s = drive.machine.sigma_l1;
        ([-s * r0.di1[0], -s * r0.di1[1]], r0.dpsi2)
    }

    /// Terminal voltage and machine rates of one drive at a state.
    #[inline(always)]
    fn terminal(&self, t: f64, y: &StateVector, d: DriveId, input: &DriveInput) -> Terminal {
        let k = d.index();
        let drive = &self.drives[k];
        let (i1, psi2) = (stator_current(y, d), rotor_flux(y, d));
        let omega_m = drive.train.motor_speed(y[idx::RATE + d.coordinate()]);
        let u_dc = y[idx::U_DC + self.link_of[k]];
        if let StageOutput::Legs(legs) = &input.stage {
            return Self::switching_terminal(drive, legs, i1, psi2, omega_m, u_dc, input);
        }
        match input.stage.voltage(u_dc, t) {
            Some(mut u) => {
                let mut rates = drive.machine.rates(i1, psi2, u, omega_m);
                if input.phase_a_open {
                    // i_a = 0 ⇔ i_α = 0: the α terminal voltage is the induced one.
                    u[0] = drive.machine.r1 * i1[0] + drive.machine.kr * rates.dpsi2[0];
                    rates.di1[0] = 0.0;
                }
                // |u| ≤ u_dc/√3 keeps the current p/u_dc bounded as u_dc → 0.
                let p = drive.machine.input_power(u, i1);
                Terminal {
                    u,
                    di1: rates.di1,
                    dpsi2: rates.dpsi2,
                    diode_loss: 0.0,
                    conduction_loss: 0.0,
                    iron_loss: drive.machine.iron_loss(u),
                    link_current: if u_dc > 0.0 { p / u_dc } else { 0.0 },
                }
            }
            None => {
                let (back, dpsi2) = Self::back_voltage(drive, i1, psi2, omega_m);
                let b = diode_bridge::evaluate(
                    &input.conduction,
                    i1,
                    back,
                    drive.machine.sigma_l1,
                    u_dc,
                    self.diode_forward_v,
                );
                Terminal {
                    u: b.voltage,
                    di1: b.di1,
                    dpsi2,
                    diode_loss: b.diode_loss,
                    conduction_loss: 0.0,
                    iron_loss: 0.0,
                    link_current: b.link_current,
                }
            }
        }
    }

    /// Terminal of a running switching inverter between two edges: the leg voltages (rails and
    /// the drops of the conducting devices) applied to the motor; the link supplies
    /// Σ_k high_k·i_k of the terminal currents (winding plus iron branch), the devices
    /// dissipate Σ_k (high_k·u_dc − v_k)·i_k, so that
    /// u_dc·i_link = (3/2)·u·i1 + iron loss + conduction loss holds at every instant.
    #[inline(always)]
    fn switching_terminal(
        drive: &Drive,
        legs: &Legs,
        i1: Ab,
        psi2: Ab,
        omega_m: f64,
        u_dc: f64,
        input: &DriveInput,
    ) -> Terminal {
        let m = &drive.machine;
        let mut u = legs.voltage(u_dc, i1);
        let mut rates = m.rates(i1, psi2, u, omega_m);
        if input.phase_a_open {
            u[0] = m.r1 * i1[0] + m.kr * rates.dpsi2[0];
            rates.di1[0] = 0.0;
        }
        let line = [i1[0] + m.g_fe * u[0], i1[1] + m.g_fe * u[1]];
        let (link, conduction_loss) = legs.link_current_and_conduction_loss(line, i1);
        let link_current = if input.phase_a_open {
            // The open leg carries no current: the link supplies what the motor and the
            // devices take.
            if u_dc > 0.0 {
                (m.input_power(u, i1) + conduction_loss) / u_dc
            } else {
                0.0
            }
        } else {
            link
        };
        Terminal {
            u,
            di1: rates.di1,
            dpsi2: rates.dpsi2,
            diode_loss: 0.0,
            conduction_loss,
            iron_loss: m.iron_loss(u),
            link_current,
        }
    }

    /// dy/dt of the whole plant at simulated time `t` \[s\] (the inverter outputs may depend on
    /// it inside a step).
    #[inline(always)]
    pub fn derivative(&self, t: f64, y: &StateVector, inp: &StepInputs) -> StateVector {
        let mut dy = StateVector::zeros();
        self.derivative_into(t, y, inp, &mut dy);
        dy
    }

    /// [`Model::derivative`] written into `dy` (every element is written).
    #[inline(always)]
    pub fn derivative_into(&self, t: f64, y: &StateVector, inp: &StepInputs, dy: &mut StateVector) {
        let (q, v) = split(y);
        let (mut f, pw) = self.mech.generalised_forces(&q, &v, &inp.disturbance);
        let mut copper = [0.0; 2];
        let mut gear_loss = 0.0;
        let mut brake_loss = 0.0;
        let mut iron = 0.0;
        let mut windage = 0.0;
        let mut diode = 0.0;
        let mut conduction = 0.0;
        let mut link_load = [0.0; 2];
        for d in DriveId::ALL {
            let k = d.index();
            let (drive, input) = (&self.drives[k], &inp.drives[k]);
            let (i1, psi2) = (stator_current(y, d), rotor_flux(y, d));
            let c = d.coordinate();
            let omega_m = drive.train.motor_speed(v[c]);
            let term = self.terminal(t, y, d, input);
            let o = d.motor_offset();
            dy[o] = term.di1[0];
            dy[o + 1] = term.di1[1];
            dy[o + 2] = term.dpsi2[0];
            dy[o + 3] = term.dpsi2[1];
            let torque = drive.machine.torque(i1, psi2);
            let m_fw = drive.machine.friction_windage_torque(omega_m);
            windage += m_fw * omega_m;
            let tr = drive
                .train
                .transmit(torque - m_fw, omega_m, input.brake, f[c]);
            f[c] += tr.load_torque;
            gear_loss += tr.gear_loss;
            brake_loss += tr.brake_loss;
            let [cs, cr] = drive.machine.copper_losses(i1, psi2);
            copper[0] += cs;
            copper[1] += cr;
            iron += term.iron_loss;
            dy[idx::E_IN_SLEW + k] = 1.5 * (term.u[0] * i1[0] + term.u[1] * i1[1]) + term.iron_loss;
            diode += term.diode_loss;
            conduction += term.conduction_loss;
            link_load[self.link_of[k]] += term.link_current;
        }
        let (mut grid, mut line, mut chopper) = (0.0, 0.0, 0.0);
        for j in 0..2 {
            let (e_r, chopper_on) = inp.links[j];
            let r = self.links[j].rates(
                y[idx::U_DC + j],
                y[idx::I_RECT + j],
                e_r,
                link_load[j],
                chopper_on,
            );
            dy[idx::U_DC + j] = r.du;
            dy[idx::I_RECT + j] = r.di;
            grid += r.grid;
            line += r.line;
            diode += r.diode;
            chopper += r.chopper;
        }
        dy[idx::E_GRID] = grid;
        dy[idx::E_LINE] = line;
        dy[idx::E_CHOPPER] = chopper;
        dy[idx::E_DIODE] = diode;
        dy[idx::E_CONDUCTION] = conduction;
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
    }

    /// Energy stored in the plant \[J\]: kinetic, potential, magnetic, and in the DC links
    /// (capacitors and supply line inductances).
    pub fn stored_energy(&self, y: &StateVector) -> f64 {
        let links: f64 = (0..2)
            .map(|j| self.links[j].stored_energy(y[idx::U_DC + j], y[idx::I_RECT + j]))
            .sum();
        self.machine_and_crane_energy(y) + links
    }

    /// Kinetic, potential and magnetic energy \[J\].
    fn machine_and_crane_energy(&self, y: &StateVector) -> f64 {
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

/// Flush the state's tiny values to zero and tell whether every value is finite, in one
/// branch-free pass that vectorises: the flush is a select (not a conditional store); the
/// finiteness is the same answer as `is_finite` on each value, from the exponent bits (all
/// ones for ±∞ and NaN; adding 1 at the exponent's lowest bit then carries into the sign bit)
/// OR-ed over the vector. Flushing changes no value's finiteness.
#[inline(always)]
fn flush_tiny_all_finite(y: &mut StateVector) -> bool {
    const EXPONENT: u64 = 0x7ff0_0000_0000_0000;
    const EXPONENT_LSB: u64 = 1 << 52;
    let mut carry = 0u64;
    for v in y.as_mut_slice() {
        let x = *v;
        carry |= (x.to_bits() & EXPONENT) + EXPONENT_LSB;
        *v = if x.abs() < FLUSH_TO_ZERO { 0.0 } else { x };
    }
    carry & (1 << 63) == 0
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
    /// Energy put in by discontinuous changes (a load picked up) \[J\].
    pub(super) jump_external_j: f64,
    /// Energy lost in discontinuous changes (a phase opened under current) \[J\].
    pub(super) jump_dissipated_j: f64,
    /// Energy lost when a diode stops conducting within a step (a current set to zero at its
    /// crossing: a freewheeling phase, the rectifier) \[J\].
    pub(super) jump_diode_j: f64,
    /// Switching energy of the switching inverters' commutations, taken from the DC links \[J\].
    pub(super) switching_loss_j: f64,
    /// Freewheeling-diode conduction of each drive (used while its inverter is off).
    conduction: [Conduction; 2],
    /// Whether each inverter was running in the previous step.
    was_running: [bool; 2],
    /// Holding brakes.
    brakes: [BrakeTimer; 2],
    /// Chopper, duty and rectifier source of each DC link.
    pub(super) links: [LinkSwitches; 2],
    diverged_at: Option<u64>,
    /// The switching modulator of each drive with `inverter.model = "switching"`.
    switching: [Option<SwitchingModulator>; 2],
}

fn switching(p: &PlantParams) -> [Option<SwitchingModulator>; 2] {
    let m = |d: &DriveParams| {
        (d.inverter.model == InverterModel::Switching).then(|| {
            SwitchingModulator::new(
                &d.inverter,
                p.simulation.dt_s,
                u64::from(p.simulation.steps_per_period()),
                p.dc_link.diode_forward_voltage_v,
            )
        })
    };
    [m(&p.slewing_drive), m(&p.derricking_drive)]
}

fn brakes(p: &PlantParams) -> [BrakeTimer; 2] {
    let b = |d: &DriveParams| {
        BrakeTimer::new(
            d.brake_engage_delay_s,
            d.brake_release_delay_s,
            p.simulation.dt_s,
        )
    };
    [b(&p.slewing_drive), b(&p.derricking_drive)]
}

/// The rectifier source e_r \[V\] of a link whose no-load voltage is `u_nominal` \[V\].
fn rectifier_source(p: &PlantParams, u_nominal: f64) -> f64 {
    u_nominal + 2.0 * p.dc_link.diode_forward_voltage_v
}

fn link_switches(p: &PlantParams) -> [LinkSwitches; 2] {
    [
        LinkSwitches::new(rectifier_source(
            p,
            p.slewing_drive.inverter.dc_link_voltage_v,
        )),
        LinkSwitches::new(rectifier_source(
            p,
            p.derricking_drive.inverter.dc_link_voltage_v,
        )),
    ]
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
        y[idx::U_DC] = params.slewing_drive.inverter.dc_link_voltage_v;
        y[idx::U_DC + 1] = params.derricking_drive.inverter.dc_link_voltage_v;
        if params.dc_link.shared {
            y[idx::U_DC + 1] = y[idx::U_DC];
        }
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
            jump_diode_j: 0.0,
            switching_loss_j: 0.0,
            conduction: [[0; 3]; 2],
            was_running: [false; 2],
            brakes: brakes(params),
            links: link_switches(params),
            diverged_at: None,
            switching: switching(params),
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
        self.jump_diode_j = 0.0;
        self.switching_loss_j = 0.0;
        self.conduction = [[0; 3]; 2];
        self.was_running = [false; 2];
        self.brakes = brakes(&self.params);
        self.links = link_switches(&self.params);
        self.diverged_at = None;
        self.switching = switching(&self.params);
    }

    /// Steps taken.
    pub fn step_index(&self) -> u64 {
        self.step_index
    }

    /// Simulated time \[s\] = step index × dt (no accumulated rounding).
    pub fn time(&self) -> f64 {
        self.step_index as f64 * self.dt
    }

    /// Simulated time \[s\] at the start of control period `period` (the same f64 as
    /// [`Plant::time`] at that step).
    pub fn period_start_time(&self, period: u64) -> f64 {
        (period * self.steps_per_period) as f64 * self.dt
    }

    /// Plant step \[s\].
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

    /// At a control-period boundary, before any command of the new period: closes the
    /// chopper-duty and rectifier-current windows of the period that ended and sets each
    /// inverter's voltage limit (the clamp of the period's command) to u_dc/√3 of its link's
    /// voltage now. Call it at every boundary, also when no command comes.
    pub fn begin_control_period(&mut self) {
        for j in 0..2 {
            self.links[j].close_period();
        }
        for d in DriveId::ALL {
            let u = self.dc_link_voltage(d);
            self.inverters[d.index()].follow_dc_link(u);
        }
    }

    /// Begin a control period ([`Plant::begin_control_period`]) and hand both drives its
    /// commands.
    pub fn apply_commands(&mut self, cmds: [VoltageCommand; 2]) -> [CommandOutcome; 2] {
        self.begin_control_period();
        [
            self.inverters[0].apply(cmds[0]),
            self.inverters[1].apply(cmds[1]),
        ]
    }

    /// The DC-link voltage of a drive's link \[V\] (truth).
    pub fn dc_link_voltage(&self, d: DriveId) -> f64 {
        self.y[idx::U_DC + self.model.link_of[d.index()]]
    }

    /// The rectifier (DC-side) current of a drive's link \[A\] (truth).
    pub fn rectifier_current(&self, d: DriveId) -> f64 {
        self.y[idx::I_RECT + self.model.link_of[d.index()]]
    }

    /// The rectifier current of a drive's link, mean over the last control period \[A\].
    pub fn rectifier_mean_current(&self, d: DriveId) -> f64 {
        self.links[self.model.link_of[d.index()]].mean_current()
    }

    /// Chopper duty of a drive's link over the last control period [0, 1].
    pub fn chopper_duty(&self, d: DriveId) -> f64 {
        self.links[self.model.link_of[d.index()]].duty()
    }

    /// Whether a supply sag is injected on a drive's link (rectifier source below nominal).
    pub fn dc_link_sag_injected(&self, d: DriveId) -> bool {
        let nominal = rectifier_source(
            &self.params,
            self.params.drive(d).inverter.dc_link_voltage_v,
        );
        self.links[self.model.link_of[d.index()]].source_v < nominal
    }

    /// Whether the drives share one DC link.
    pub fn dc_link_shared(&self) -> bool {
        self.params.dc_link.shared
    }

    /// The holding brake of a drive over the next step.
    pub fn brake_state(&self, d: DriveId) -> BrakeState {
        self.brakes[d.index()].state()
    }

    /// Force a drive's DC link to `v` \[V\] with the rectifier source set to hold it at no load
    /// (a supply sag, or its recovery); the change of the capacitor's energy is booked as
    /// external work.
    pub(super) fn force_dc_link(&mut self, d: DriveId, v: f64) {
        let j = self.model.link_of[d.index()];
        let before = self.model.stored_energy(&self.y);
        self.y[idx::U_DC + j] = v;
        if self.params.dc_link.shared {
            self.y[idx::U_DC + 1] = v;
        }
        self.jump_external_j += self.model.stored_energy(&self.y) - before;
        self.links[j].source_v = rectifier_source(&self.params, v);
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
        StepInputs {
            drives: [self.drive_input(0), self.drive_input(1)],
            links: [
                (self.links[0].source_v, self.links[0].chopper_on),
                (self.links[1].source_v, self.links[1].chopper_on),
            ],
            disturbance: self.disturbance,
        }
    }

    /// The input of drive `k` held over the next step.
    fn drive_input(&self, k: usize) -> DriveInput {
        DriveInput {
            stage: match (&self.switching[k], self.inverters[k].output()) {
                // The period-average voltage of the carrier period in force (the step replaces
                // it by the legs between the edges).
                (Some(m), StageOutput::Voltage(_)) => {
                    StageOutput::Voltage(Waveform::Duty(m.duty()))
                }
                (_, out) => out,
            },
            conduction: self.conduction[k],
            brake: self.brakes[k].state().holds(),
            phase_a_open: self.inverters[k].phase_a_open(),
        }
    }

    /// Before a step: the brakes follow their inverters, and a stopped inverter's diodes
    /// update their conduction (the magnetic energy of a current stopped by a blocking diode
    /// is booked as diode loss).
    fn update_switches(&mut self) {
        for d in DriveId::ALL {
            let k = d.index();
            let running = self.inverters[k].status() == InverterStatus::Running;
            self.brakes[k].advance(running);
            if running {
                self.was_running[k] = true;
                continue;
            }
            let (i1, psi2) = (stator_current(&self.y, d), rotor_flux(&self.y, d));
            if self.was_running[k] {
                self.conduction[k] = diode_bridge::from_currents(i1);
                self.was_running[k] = false;
            }
            let drive = &self.model.drives[k];
            let omega_m = drive.train.motor_speed(self.y[idx::RATE + d.coordinate()]);
            let (back, _) = Model::back_voltage(drive, i1, psi2, omega_m);
            let u_dc = self.dc_link_voltage(d);
            let projected = diode_bridge::update(
                &mut self.conduction[k],
                i1,
                back,
                u_dc,
                self.model.diode_forward_v,
                self.inverters[k].phase_a_open(),
            );
            if projected != i1 {
                let before = self.model.stored_energy(&self.y);
                let o = d.motor_offset();
                self.y[o] = projected[0];
                self.y[o + 1] = projected[1];
                self.jump_diode_j += before - self.model.stored_energy(&self.y);
            }
        }
    }

    /// After a step: a rectifier current below zero (its diodes block) is set to zero, the
    /// choppers switch, and the links' over- and under-voltage trips act.
    fn check_links(&mut self) {
        for j in 0..2 {
            if self.model.links[j].capacitance == 0.0 {
                continue;
            }
            if self.y[idx::I_RECT + j] < 0.0 {
                let before = self.model.stored_energy(&self.y);
                self.y[idx::I_RECT + j] = 0.0;
                self.jump_diode_j += before - self.model.stored_energy(&self.y);
            }
            let u = self.y[idx::U_DC + j];
            self.links[j].after_step(u, self.y[idx::I_RECT + j], &self.params.dc_link);
            for d in DriveId::ALL {
                if self.model.link_of[d.index()] != j {
                    continue;
                }
                let inv = &mut self.inverters[d.index()];
                if u > self.params.dc_link.overvoltage_trip_v {
                    inv.trip(Fault::Overvoltage);
                } else if u < self.params.dc_link.undervoltage_trip_v
                    && inv.status() == InverterStatus::Running
                {
                    inv.trip(Fault::Undervoltage);
                }
            }
        }
        if self.params.dc_link.shared {
            self.y[idx::U_DC + 1] = self.y[idx::U_DC];
        }
    }

    /// Advance one fixed step dt with the held inputs, then check the over-current trips, the
    /// DC links, the trolley's travel limit switches and that the state is still finite.
    pub fn step(&mut self) {
        self.update_switches();
        let inputs = self.step_inputs();
        let t0 = self.time();
        let mut switching = [false; 2];
        for ((on, m), inv) in switching
            .iter_mut()
            .zip(self.switching.iter_mut())
            .zip(self.inverters.iter())
        {
            if let Some(m) = m.as_mut() {
                *on = inv.status() == InverterStatus::Running;
                if !*on {
                    m.stop();
                }
            }
        }
        if switching == [false; 2] {
            let model = &self.model;
            // The voltage laws at the three node times of the step (a rotating phasor's sin/cos
            // once per step, rotated to the other two nodes), the times rk4_step_nodes reports.
            let h = self.dt;
            let nodes = inputs.frozen_at_nodes(t0, h);
            rk4_step_nodes(&mut self.y, t0, h, |node, t, y, dy| {
                model.derivative_into(t, y, &nodes[node], dy)
            });
        } else {
            self.integrate_between_edges(inputs, t0, switching);
        }
        // Checked before the links' switching below, which sets only finite values (a
        // rectifier current below zero to zero; a shared bus's unused second voltage, whose
        // rate is zero, to the first).
        let finite = flush_tiny_all_finite(&mut self.y);
        self.step_index += 1;
        for d in DriveId::ALL {
            let i1 = stator_current(&self.y, d);
            self.inverters[d.index()].check_current(i1);
        }
        self.check_links();
        let (z, dz) = (self.y[idx::Z], self.y[idx::RATE + idx::Z]);
        let c = &self.params.crane;
        if (z < c.trolley_min_outreach_m && dz < 0.0) || (z > c.trolley_max_outreach_m && dz > 0.0)
        {
            self.inverters[DriveId::Derricking.index()].trip(Fault::LimitSwitch);
        }
        if self.diverged_at.is_none() && !finite {
            self.diverged_at = Some(self.step_index);
        }
    }

    /// One plant step with switching inverters: split at every switching edge (and carrier
    /// period boundary) of the running switching drives, so that each RK4 step integrates a
    /// smooth right-hand side; the legs of a sub-interval are those at its midpoint, a leg in
    /// dead time takes the diode of its phase current at the sub-interval's start. Breakpoints
    /// closer than 1e-9·dt to each other or to the step end are merged. No allocation.
    fn integrate_between_edges(&mut self, mut inputs: StepInputs, t0: f64, switching: [bool; 2]) {
        let t1 = (self.step_index + 1) as f64 * self.dt;
        let eps = 1e-9 * self.dt;
        let mut t = t0;
        loop {
            let mut next = t1;
            for (k, &on) in switching.iter().enumerate() {
                let Some(m) = self.switching[k].as_mut().filter(|_| on) else {
                    continue;
                };
                let u_dc = self.y[idx::U_DC + self.model.link_of[k]];
                // A phasor is evaluated at the centre of the time its duty cycles hold: the
                // carrier period, or its half with double update.
                let hold = if m.double_update() { 0.5 } else { 1.0 } * m.carrier_period();
                if m.needs_period(t, eps) {
                    let period = m.period_at(t, self.step_index, eps);
                    let centre = m.carrier_start(period) + 0.5 * hold;
                    m.begin(
                        period,
                        reference_duty(self.inverters[k].output(), centre, u_dc),
                    );
                }
                if m.needs_peak(t, eps) {
                    let centre = m.period_start() + 0.75 * m.carrier_period();
                    m.update_at_peak(reference_duty(self.inverters[k].output(), centre, u_dc));
                }
                next = next.min(m.next_edge(t, eps));
            }
            if t1 - next <= eps {
                next = t1;
            }
            let mid = 0.5 * (t + next);
            let mut legs = [Legs::default(); 2];
            let mut before = [(0.0, [0.0; 2]); 2];
            for d in DriveId::ALL {
                let k = d.index();
                if let Some(m) = self.switching[k].as_mut().filter(|_| switching[k]) {
                    let i1 = stator_current(&self.y, d);
                    legs[k] = m.legs(mid, i1);
                    inputs.drives[k].stage = StageOutput::Legs(legs[k]);
                    let j = self.model.link_of[k];
                    let e = m.commutation_energy(&legs[k], i1, self.y[idx::U_DC + j]);
                    if e > 0.0 {
                        self.switching_loss_j += take_from_link(&mut self.y, &self.model, j, e);
                    }
                    before[k] = (self.y[idx::U_DC + j], i1);
                }
            }
            let model = &self.model;
            rk4_step(&mut self.y, t, next - t, |t, y| {
                model.derivative(t, y, &inputs)
            });
            for d in DriveId::ALL {
                let k = d.index();
                if let Some(m) = self.switching[k].as_mut().filter(|_| switching[k]) {
                    let u = 0.5 * (before[k].0 + self.y[idx::U_DC + self.model.link_of[k]]);
                    let (i0, i1) = (before[k].1, stator_current(&self.y, d));
                    m.record(&legs[k], u, (i0, i1), next - t, next, eps);
                }
            }
            if next >= t1 {
                break;
            }
            t = next;
        }
    }

    /// Whether a drive has the switching inverter.
    pub fn is_switching(&self, d: DriveId) -> bool {
        self.switching[d.index()].is_some()
    }

    /// Averages over the last completed carrier period of a switching drive (leg voltages,
    /// link voltage, duty cycles); `None` for the average model.
    pub fn switching_period(&self, d: DriveId) -> Option<PeriodAverages> {
        self.switching[d.index()].as_ref().map(|m| m.last_period())
    }

    /// The largest peak-to-peak phase-current ripple within a carrier period since the start
    /// \[A\]; 0 for the average-value inverter (it has none).
    pub fn max_current_ripple(&self, d: DriveId) -> f64 {
        self.switching[d.index()]
            .as_ref()
            .map_or(0.0, |m| m.max_ripple())
    }

    /// When the phase currents the state reports were sampled \[s\]: the current time for the
    /// average model; the last update instant of the switching model (the carrier valley that
    /// starts the carrier period containing the current time, or its peak with double update),
    /// where it samples. At a control boundary both are the current time.
    pub fn current_sample_time(&self, d: DriveId) -> f64 {
        match &self.switching[d.index()] {
            Some(m) => m.sample_time(self.step_index, self.time()),
            None => self.time(),
        }
    }

    /// The step at which the state stopped being finite, if it did (a fault value or a
    /// parameter set outside what the fixed step can integrate).
    pub fn diverged_at(&self) -> Option<u64> {
        self.diverged_at
    }

    /// Terminal voltage applied to a drive's motor at the current state and time \[V\]; for a
    /// running switching inverter the average over the carrier period in force (its duty cycles
    /// at the actual link voltage), not the instantaneous PWM vector.
    pub fn applied_voltage(&self, d: DriveId) -> Ab {
        self.terminal_now(d).0
    }

    /// Terminal voltage \[V\] and electrical input power \[W\] of a drive's motor now, as the
    /// derivative books them: (3/2)·u·i1 plus the iron loss while the inverter runs (none
    /// while it is off).
    pub fn terminal_now(&self, d: DriveId) -> (Ab, f64) {
        let input = self.drive_input(d.index());
        let term = self.model.terminal(self.time(), &self.y, d, &input);
        let i1 = stator_current(&self.y, d);
        let p = 1.5 * (term.u[0] * i1[0] + term.u[1] * i1[1]) + term.iron_loss;
        (term.u, p)
    }

    /// Energy the freewheeling and rectifier diodes lost in conduction stops \[J\].
    pub fn diode_jump_loss(&self) -> f64 {
        self.jump_diode_j
    }

    /// Switching energy of the switching inverters' commutations since the start \[J\] (their
    /// conduction losses are the accumulator `idx::E_CONDUCTION`).
    pub fn switching_loss(&self) -> f64 {
        self.switching_loss_j
    }
}

/// The duty cycles of the stage output `out` for a carrier period (or half period) whose
/// phasor is evaluated at `centre` \[s\], at link voltage `u_dc` \[V\] (duty cycles as sent; the
/// zero vector while off).
fn reference_duty(out: StageOutput, centre: f64, u_dc: f64) -> [f64; 3] {
    match out {
        StageOutput::Voltage(Waveform::Duty(d)) => d,
        StageOutput::Voltage(w) => {
            svpwm_duties(w.applied(centre, u_dc.max(0.0), FRAC_1_SQRT_3), u_dc)
        }
        StageOutput::Legs(_) | StageOutput::Off => [0.5; 3],
    }
}

/// Take the energy `e` \[J\] of a commutation from DC link `j`'s capacitor:
/// ½C·(u'² − u²) = −e, at most down to 0 V (a shared link's mirror follows). Returns the energy
/// taken.
fn take_from_link(y: &mut StateVector, model: &Model, j: usize, e: f64) -> f64 {
    let c = model.links[j].capacitance;
    if c <= 0.0 {
        return 0.0;
    }
    let u = y[idx::U_DC + j];
    let after = (u * u - 2.0 * e / c).max(0.0).sqrt();
    y[idx::U_DC + j] = after;
    if model.link_of == [0, 0] {
        y[idx::U_DC + 1] = after;
    }
    0.5 * c * (u * u - after * after)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The branch-free finiteness test agrees with `is_finite` on every kind of value, in
    /// every position of the state.
    #[test]
    fn all_finite_agrees_with_is_finite() {
        let values = [
            0.0,
            -0.0,
            1.0,
            -3.5e300,
            f64::MAX,
            f64::MIN_POSITIVE,
            5e-324,
            f64::INFINITY,
            f64::NEG_INFINITY,
            f64::NAN,
            -f64::NAN,
        ];
        for &v in &values {
            for i in 0..crate::model::N {
                let mut y = StateVector::from_element(1.0);
                y[i] = v;
                let flushed = if v.abs() < FLUSH_TO_ZERO { 0.0 } else { v };
                assert_eq!(flush_tiny_all_finite(&mut y), v.is_finite(), "{v} at {i}");
                assert!(y[i] == flushed || (v.is_nan() && y[i].is_nan()));
            }
        }
    }

    /// Flushing sets exactly the magnitudes below 1e-100 to zero.
    #[test]
    fn flush_tiny_zeroes_only_tiny_values() {
        let mut y = StateVector::from_element(2e-100);
        y[0] = 9.9e-101;
        y[1] = -9.9e-101;
        y[2] = 5e-324;
        y[3] = -1e-100;
        assert!(flush_tiny_all_finite(&mut y));
        assert_eq!(&y.as_slice()[..4], &[0.0, 0.0, 0.0, -1e-100]);
        assert!(y.as_slice()[4..].iter().all(|&v| v == 2e-100));
    }
}
