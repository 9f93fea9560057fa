//! The 176-byte entry encoding (see the format in the module above).

use super::{Entry, PeriodEntry, ENTRY_BYTES};
use crane_controller_sdk::wire::{ControlRequest, ControllerCommand, DriveCommand};

/// Bytes of one drive command in an entry: u32 mode, u32 flags, eight f64.
const DRIVE_BYTES: usize = 72;

/// The eight voltage fields of a drive command, in wire order.
fn drive_values(d: &DriveCommand) -> [f64; 8] {
    [
        d.u_alpha_v,
        d.u_beta_v,
        d.phasor_amplitude_v,
        d.phasor_angle_rad,
        d.phasor_speed_rad_s,
        d.duty_a,
        d.duty_b,
        d.duty_c,
    ]
}

fn drive_bytes(out: &mut Vec<u8>, d: &DriveCommand) {
    out.extend_from_slice(&d.mode.to_le_bytes());
    out.extend_from_slice(&d.flags.to_le_bytes());
    for v in drive_values(d) {
        out.extend_from_slice(&v.to_le_bytes());
    }
}

/// Encode a control entry.
pub fn encode_control(period: u64, r: &ControlRequest) -> [u8; ENTRY_BYTES] {
    let mut out = [0u8; ENTRY_BYTES];
    out[0..8].copy_from_slice(&period.to_le_bytes());
    out[8..12].copy_from_slice(&2u32.to_le_bytes());
    out[16..20].copy_from_slice(&r.kind.to_le_bytes());
    out[20..24].copy_from_slice(&r.drive.to_le_bytes());
    for (k, v) in [r.at_sim_time_s, r.value1, r.value2, r.value3]
        .iter()
        .enumerate()
    {
        out[24 + 8 * k..32 + 8 * k].copy_from_slice(&v.to_le_bytes());
    }
    out
}

/// Decode any entry.
pub fn decode_entry(b: &[u8; ENTRY_BYTES]) -> Entry {
    if u32_at(b, 8) == 2 {
        let f = |o: usize| f64::from_bits(u64_at(b, o));
        Entry::Control {
            period: u64_at(b, 0),
            request: ControlRequest {
                kind: u32_at(b, 16),
                drive: u32_at(b, 20),
                at_sim_time_s: f(24),
                value1: f(32),
                value2: f(40),
                value3: f(48),
            },
        }
    } else {
        Entry::Period(decode(b))
    }
}

/// Encode one entry.
pub fn encode(e: &PeriodEntry) -> [u8; ENTRY_BYTES] {
    let mut v = Vec::with_capacity(ENTRY_BYTES);
    v.extend_from_slice(&e.period.to_le_bytes());
    v.extend_from_slice(&u32::from(e.command.is_some()).to_le_bytes());
    let trips = u32::from(e.trips[0]) | (u32::from(e.trips[1]) << 1);
    v.extend_from_slice(&trips.to_le_bytes());
    let c = e.command.unwrap_or_default();
    v.extend_from_slice(&c.answers_period.to_le_bytes());
    v.extend_from_slice(&c.send_monotonic_ns.to_le_bytes());
    drive_bytes(&mut v, &c.slewing);
    drive_bytes(&mut v, &c.derricking);
    let mut out = [0u8; ENTRY_BYTES];
    out.copy_from_slice(&v);
    out
}

pub(super) fn u64_at(b: &[u8], o: usize) -> u64 {
    u64::from_le_bytes(b[o..o + 8].try_into().expect("8 bytes"))
}
pub(super) fn u32_at(b: &[u8], o: usize) -> u32 {
    u32::from_le_bytes(b[o..o + 4].try_into().expect("4 bytes"))
}
fn drive_at(b: &[u8], o: usize) -> DriveCommand {
    let f = |k: usize| f64::from_bits(u64_at(b, o + 8 + 8 * k));
    DriveCommand {
        mode: u32_at(b, o),
        flags: u32_at(b, o + 4),
        u_alpha_v: f(0),
        u_beta_v: f(1),
        phasor_amplitude_v: f(2),
        phasor_angle_rad: f(3),
        phasor_speed_rad_s: f(4),
        duty_a: f(5),
        duty_b: f(6),
        duty_c: f(7),
    }
}

/// Decode one entry.
pub fn decode(b: &[u8; ENTRY_BYTES]) -> PeriodEntry {
    let trips = u32_at(b, 12);
    let command = (u32_at(b, 8) == 1).then(|| ControllerCommand {
        answers_period: u64_at(b, 16),
        send_monotonic_ns: u64_at(b, 24),
        slewing: drive_at(b, 32),
        derricking: drive_at(b, 32 + DRIVE_BYTES),
    });
    PeriodEntry {
        period: u64_at(b, 0),
        command,
        trips: [trips & 1 != 0, trips & 2 != 0],
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn entries_round_trip_bit_exactly() {
        let e = PeriodEntry {
            period: 42,
            command: Some(ControllerCommand {
                answers_period: 42,
                send_monotonic_ns: 7,
                slewing: DriveCommand {
                    mode: 9,
                    flags: 3,
                    u_alpha_v: f64::NAN,
                    u_beta_v: -0.0,
                    phasor_amplitude_v: 1.5,
                    phasor_angle_rad: -2.5,
                    phasor_speed_rad_s: 314.0,
                    duty_a: 0.1,
                    duty_b: 0.2,
                    duty_c: f64::INFINITY,
                },
                derricking: DriveCommand::enabled(1e300, f64::MIN_POSITIVE / 2.0),
            }),
            trips: [false, true],
        };
        let d = decode(&encode(&e));
        assert_eq!(d.period, 42);
        assert_eq!(d.trips, [false, true]);
        let (a, b) = (e.command.unwrap(), d.command.unwrap());
        assert_eq!(
            (a.slewing.mode, a.slewing.flags),
            (b.slewing.mode, b.slewing.flags)
        );
        let bits = |d: &DriveCommand| drive_values(d).map(f64::to_bits);
        assert_eq!(bits(&a.slewing), bits(&b.slewing));
        assert_eq!(a.derricking, b.derricking);
        let none = PeriodEntry {
            period: 1,
            command: None,
            trips: [true, true],
        };
        assert_eq!(decode(&encode(&none)), none);
    }
}
