//! Control requests (pause, resume, reset, fault injection) and their effect on the plant: the
//! one place that maps a `ControlRequest` onto the model, used by the server and by replay.

use crate::model::{Disturbance, DriveId, Plant};
use crane_controller_sdk::wire::control::{control_kind as kind, control_status as st};
use crane_controller_sdk::wire::ControlRequest;

/// Check a request; `Err` carries the `control_status` code.
pub fn validate(r: &ControlRequest) -> Result<(), u32> {
    let drive_kinds = [
        kind::PHASE_LOSS,
        kind::DC_LINK,
        kind::ENCODER,
        kind::CURRENT_OFFSET,
    ];
    let known = [
        kind::PAUSE,
        kind::RESUME,
        kind::RESET,
        kind::LOAD_MASS,
        kind::WIND,
        kind::CLEAR_FAULTS,
    ];
    if !known.contains(&r.kind) && !drive_kinds.contains(&r.kind) {
        return Err(st::UNKNOWN_KIND);
    }
    if drive_kinds.contains(&r.kind) && r.drive > 1 {
        return Err(st::BAD_DRIVE);
    }
    let finite = |v: f64| v.is_finite();
    // Bounds keep injected values inside what the fixed step integrates and away from
    // overflow: a load up to 100 t, wind up to 10 MN·m / 1 MN, a DC link up to 2 kV.
    let within = |v: f64, max: f64| finite(v) && v.abs() <= max;
    let ok = match r.kind {
        kind::LOAD_MASS => within(r.value1, 1e5) && r.value1 > 0.0,
        kind::WIND => within(r.value1, 1e7) && within(r.value2, 1e6) && within(r.value3, 1e6),
        kind::PHASE_LOSS => finite(r.value1),
        kind::DC_LINK => within(r.value1, 2000.0) && r.value1 > 0.0,
        kind::ENCODER => {
            (r.value1 == 0.0 || r.value1 == 1.0 || r.value1 == 2.0)
                && (r.value1 != 2.0 || (finite(r.value2) && r.value2 >= 0.0))
        }
        kind::CURRENT_OFFSET => finite(r.value1) && finite(r.value2),
        _ => true,
    };
    if ok {
        Ok(())
    } else {
        Err(st::BAD_VALUE)
    }
}

/// Whether a request is due at simulated time `t` (no time, or a time reached).
pub fn is_due(r: &ControlRequest, t: f64) -> bool {
    !(r.at_sim_time_s.is_finite() && r.at_sim_time_s >= 0.0) || r.at_sim_time_s <= t
}

/// The drive a request names.
pub fn drive_of(r: &ControlRequest) -> DriveId {
    if r.drive == 0 {
        DriveId::Slewing
    } else {
        DriveId::Derricking
    }
}

/// Apply what a (validated) request does to the model: reset, load mass, wind, phase loss,
/// DC link, clear. Pause, resume and the sensor faults are the server's (they do not change
/// the trajectory for given commands).
pub fn apply_to_plant(plant: &mut Plant, r: &ControlRequest) {
    match r.kind {
        kind::RESET => plant.reset(),
        kind::LOAD_MASS => {
            plant.set_load_mass(r.value1);
        }
        kind::WIND => plant.set_disturbance(Disturbance {
            slewing_torque_nm: r.value1,
            load_radial_force_n: r.value2,
            load_tangential_force_n: r.value3,
        }),
        kind::PHASE_LOSS => plant.set_phase_loss(drive_of(r), r.value1 != 0.0),
        kind::DC_LINK => {
            plant.set_dc_link_voltage(drive_of(r), r.value1);
        }
        kind::CLEAR_FAULTS => {
            let m = plant.nominal_load_mass();
            plant.set_load_mass(m);
            plant.set_disturbance(Disturbance::default());
            for d in DriveId::ALL {
                plant.set_phase_loss(d, false);
                let v = match d {
                    DriveId::Slewing => plant.params().slewing_drive.inverter.dc_link_voltage_v,
                    DriveId::Derricking => {
                        plant.params().derricking_drive.inverter.dc_link_voltage_v
                    }
                };
                plant.set_dc_link_voltage(d, v);
            }
        }
        _ => {}
    }
}
