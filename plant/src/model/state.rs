//! The fixed-size plant state vector and its layout.
//!
//! Mechanical coordinates q = (α, φ, ψ, x, z, β) and their rates, the electrical states of both
//! motors (i1α, i1β, ψ2α, ψ2β), energy accumulators and the DC links (voltage, rectifier
//! current, appended after the accumulators), integrated with the state so that the energy
//! balance is evaluated with the same quadrature as the motion.

use nalgebra::SVector;

/// Number of mechanical degrees of freedom.
pub const DOF: usize = 6;
/// Length of the state vector.
pub const N: usize = 40;

/// The plant state: plain `f64`s on the stack.
pub type StateVector = SVector<f64, N>;

/// Indices into [`StateVector`].
pub mod idx {
    /// α: slewing drive angle reduced to the crane axis \[rad\].
    pub const ALPHA: usize = 0;
    /// φ: slewing part angle \[rad\].
    pub const PHI: usize = 1;
    /// ψ: load angular position about the crane axis \[rad\].
    pub const PSI: usize = 2;
    /// x: load radius \[m\].
    pub const X: usize = 3;
    /// z: trolley radius \[m\].
    pub const Z: usize = 4;
    /// β: derricking drum angle \[rad\].
    pub const BETA: usize = 5;
    /// Offset of the rates: `RATE + ALPHA` is α̇ and so on.
    pub const RATE: usize = 6;
    /// First electrical state of the slewing motor (i1α, i1β, ψ2α, ψ2β follow).
    pub const SLEW_MOTOR: usize = 12;
    /// First electrical state of the derricking motor.
    pub const DERRICK_MOTOR: usize = 16;
    /// Electrical energy into the slewing motor \[J\].
    pub const E_IN_SLEW: usize = 20;
    /// Electrical energy into the derricking motor \[J\].
    pub const E_IN_DERRICK: usize = 21;
    /// Stator copper losses of both motors \[J\] (rotor copper: [`E_ROTOR_COPPER`]).
    pub const E_COPPER: usize = 22;
    /// Rayleigh dissipation in the drive elasticities (b1, b3) \[J\].
    pub const E_DAMPING: usize = 23;
    /// Work of the slewing and trolley resistances \[J\].
    pub const E_FRICTION: usize = 24;
    /// Gear losses of both drives \[J\] (brake: [`E_BRAKE`]).
    pub const E_DRIVE: usize = 25;
    /// Work done on the crane by external disturbances (wind) \[J\].
    pub const E_EXTERNAL: usize = 26;
    /// Holding brake losses of both drives \[J\].
    pub const E_BRAKE: usize = 27;
    /// Rotor copper losses of both motors \[J\].
    pub const E_ROTOR_COPPER: usize = 28;
    /// Iron losses of both motors \[J\].
    pub const E_IRON: usize = 29;
    /// Friction and windage losses of both motors \[J\].
    pub const E_WINDAGE: usize = 30;
    /// DC-link voltage of link 0 (slewing drive, or the shared link) and link 1 (derricking
    /// drive) \[V\].
    pub const U_DC: usize = 31;
    /// Rectifier (DC-side) current of link 0 and link 1 \[A\].
    pub const I_RECT: usize = 33;
    /// Energy drawn from the supply by the rectifiers \[J\].
    pub const E_GRID: usize = 35;
    /// Supply line resistance losses \[J\].
    pub const E_LINE: usize = 36;
    /// Brake chopper (braking resistor) losses \[J\].
    pub const E_CHOPPER: usize = 37;
    /// Diode forward losses: rectifiers and the freewheeling diodes of stopped inverters \[J\].
    pub const E_DIODE: usize = 38;
    /// Conduction losses of running switching inverters: switches and freewheeling diodes
    /// (dead time included) \[J\]. Their switching energies are booked per commutation
    /// (`Plant::switching_loss`).
    pub const E_CONDUCTION: usize = 39;
}

/// Which of the two drives.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum DriveId {
    /// Slewing mechanism (motor on α).
    Slewing,
    /// Derricking (trolley travel) mechanism (motor on β).
    Derricking,
}

impl DriveId {
    /// Both drives, slewing first.
    pub const ALL: [DriveId; 2] = [DriveId::Slewing, DriveId::Derricking];

    /// 0 for slewing, 1 for derricking.
    pub fn index(self) -> usize {
        match self {
            DriveId::Slewing => 0,
            DriveId::Derricking => 1,
        }
    }

    /// First electrical state of this drive's motor.
    pub fn motor_offset(self) -> usize {
        match self {
            DriveId::Slewing => idx::SLEW_MOTOR,
            DriveId::Derricking => idx::DERRICK_MOTOR,
        }
    }

    /// The mechanical coordinate this drive's motor turns (α or β).
    pub fn coordinate(self) -> usize {
        match self {
            DriveId::Slewing => idx::ALPHA,
            DriveId::Derricking => idx::BETA,
        }
    }

    /// Lower-case name used in files and messages.
    pub fn name(self) -> &'static str {
        match self {
            DriveId::Slewing => "slewing",
            DriveId::Derricking => "derricking",
        }
    }
}

/// Stator current (α, β) of a drive's motor \[A\].
#[inline(always)]
pub fn stator_current(y: &StateVector, d: DriveId) -> [f64; 2] {
    let o = d.motor_offset();
    [y[o], y[o + 1]]
}

/// Rotor flux linkage (α, β) of a drive's motor \[Wb\].
#[inline(always)]
pub fn rotor_flux(y: &StateVector, d: DriveId) -> [f64; 2] {
    let o = d.motor_offset();
    [y[o + 2], y[o + 3]]
}
