//! The inverter with its gates off: six freewheeling diodes between the stator terminals and
//! the DC link. A phase conducts only while its current flows (its terminal is then on a rail:
//! current into the motor from the negative rail, out of it into the positive rail); a phase
//! without current blocks until its terminal voltage would leave [−u_dc/2 − V_f, u_dc/2 + V_f].
//! Current therefore flows only while the line-to-line back-EMF exceeds u_dc + 2·V_f, and then
//! charges the link.
//!
//! Which phases conduct is a discrete state, updated before each plant step and held over it
//! (`Conduction`). Within the step the conducting phases see their rail voltage and the
//! blocking ones are a constraint (current held at zero, terminal voltage induced): the stator
//! current moves in the subspace S of currents with the blocking phases at zero.

use super::motor::Ab;

/// Per phase a, b, c: +1 conducting with current into the motor (negative rail), −1 conducting
/// out of it (positive rail), 0 blocking.
pub type Conduction = [i8; 3];

const S3: f64 = 0.866_025_403_784_438_6;
/// Unit vectors of the phase axes a, b, c in the αβ plane: i_k = A_k · i1.
const AXES: [Ab; 3] = [[1.0, 0.0], [-0.5, S3], [-0.5, -S3]];

#[inline(always)]
fn dot(a: Ab, b: Ab) -> f64 {
    a[0] * b[0] + a[1] * b[1]
}

/// The subspace S of stator currents allowed by a conduction state.
#[derive(Debug, Clone, Copy, PartialEq)]
enum Subspace {
    Plane,
    Line(Ab),
    Zero,
}

fn subspace(c: &Conduction) -> Subspace {
    let blocked: u8 = c.iter().map(|s| u8::from(*s == 0)).sum();
    match blocked {
        0 => Subspace::Plane,
        1 => {
            let k = c.iter().position(|s| *s == 0).unwrap_or(0);
            // i_k = 0: the line perpendicular to phase k's axis.
            Subspace::Line([-AXES[k][1], AXES[k][0]])
        }
        _ => Subspace::Zero,
    }
}

#[inline(always)]
fn project(s: Subspace, v: Ab) -> Ab {
    match s {
        Subspace::Plane => v,
        Subspace::Line(d) => {
            let k = dot(v, d);
            [k * d[0], k * d[1]]
        }
        Subspace::Zero => [0.0, 0.0],
    }
}

/// Terminal voltage of the diode bridge (αβ) for the conducting phases at link voltage `u_dc`:
/// each conducting phase on its rail, `v_k = −s_k·(u_dc/2 + V_f)`.
#[inline(always)]
fn rail_voltage(c: &Conduction, u_dc: f64, v_f: f64) -> Ab {
    let h = 0.5 * u_dc + v_f;
    let mut u = [0.0, 0.0];
    for k in 0..3 {
        let v = -f64::from(c[k]) * h;
        u[0] += v * AXES[k][0];
        u[1] += v * AXES[k][1];
    }
    [u[0] * (2.0 / 3.0), u[1] * (2.0 / 3.0)]
}

/// What the bridge applies during a stage: the stator current rate and the terminal voltage,
/// given the voltage `back` = R1·i1 + k_r·dψ2/dt the machine needs for di1/dt = 0 and its
/// transient inductance σL1.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct BridgeOutput {
    /// di1/dt [A/s].
    pub di1: Ab,
    /// Terminal voltage (αβ) \[V\].
    pub voltage: Ab,
    /// Power the diodes dissipate, V_f·Σ s_k·i_k \[W\].
    pub diode_loss: f64,
    /// Current drawn from the DC link, (1/2)·Σ s_k·i_k·(−1) \[A\] (negative: charging it).
    pub link_current: f64,
}

/// Evaluate the bridge at stator current `i1` (in S), link voltage `u_dc`, diode drop `v_f`.
#[inline(always)]
pub fn evaluate(
    c: &Conduction,
    i1: Ab,
    back: Ab,
    sigma_l1: f64,
    u_dc: f64,
    v_f: f64,
) -> BridgeOutput {
    let s = subspace(c);
    let rails = project(s, rail_voltage(c, u_dc, v_f));
    let back_s = project(s, back);
    // Inside S the rails drive the current; across S the terminal voltage is the induced one.
    let voltage = [
        rails[0] + back[0] - back_s[0],
        rails[1] + back[1] - back_s[1],
    ];
    let di1 = [
        (rails[0] - back_s[0]) / sigma_l1,
        (rails[1] - back_s[1]) / sigma_l1,
    ];
    let mut conducted = 0.0;
    for k in 0..3 {
        conducted += f64::from(c[k]) * dot(AXES[k], i1);
    }
    BridgeOutput {
        di1,
        voltage,
        diode_loss: v_f * conducted,
        link_current: -0.5 * conducted,
    }
}

/// Conduction of a current that was being driven by the inverter: every phase with current
/// conducts in its direction.
pub fn from_currents(i1: Ab) -> Conduction {
    std::array::from_fn(|k| {
        let i = dot(AXES[k], i1);
        if i > 0.0 {
            1
        } else if i < 0.0 {
            -1
        } else {
            0
        }
    })
}

/// Before a step: phases whose current has reached or crossed zero block (a single conducting
/// phase cannot carry current), `force_open` (a lost phase a) blocks phase a; then the blocking
/// phases whose terminal voltage, with `back` as in [`evaluate`], would leave the rails start
/// conducting. Returns the stator current projected onto the new subspace (the caller books the
/// magnetic energy this removes as diode loss).
pub fn update(c: &mut Conduction, i1: Ab, back: Ab, u_dc: f64, v_f: f64, force_open: bool) -> Ab {
    for k in 0..3 {
        if f64::from(c[k]) * dot(AXES[k], i1) <= 0.0 {
            c[k] = 0;
        }
    }
    if force_open {
        c[0] = 0;
    }
    if c.iter().filter(|s| **s != 0).count() < 2 {
        *c = [0; 3];
    }
    let i1 = project(subspace(c), i1);
    // Phase voltages (star point reference) the machine would see with the present state.
    let s = subspace(c);
    let rails = project(s, rail_voltage(c, u_dc, v_f));
    let back_s = project(s, back);
    let u = [
        rails[0] + back[0] - back_s[0],
        rails[1] + back[1] - back_s[1],
    ];
    let phase: [f64; 3] = std::array::from_fn(|k| dot(AXES[k], u));
    let h = 0.5 * u_dc + v_f;
    let first = (0..3).find(|k| c[*k] != 0);
    match first {
        Some(j) => {
            // Star point from a conducting phase: v_j = −s_j·h = v_n + u_j.
            let v_n = -f64::from(c[j]) * h - phase[j];
            for k in 0..3 {
                if c[k] == 0 && !(force_open && k == 0) {
                    let v = v_n + phase[k];
                    if v > h {
                        c[k] = -1;
                    } else if v < -h {
                        c[k] = 1;
                    }
                }
            }
        }
        None => {
            // All blocked: the star point floats; the largest line-to-line voltage decides.
            let candidates: &[usize] = if force_open { &[1, 2] } else { &[0, 1, 2] };
            let (mut hi, mut lo) = (candidates[0], candidates[0]);
            for &k in candidates {
                if phase[k] > phase[hi] {
                    hi = k;
                }
                if phase[k] < phase[lo] {
                    lo = k;
                }
            }
            if phase[hi] - phase[lo] > 2.0 * h {
                c[hi] = -1;
                c[lo] = 1;
            }
        }
    }
    i1
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn conducting_bridge_opposes_the_current_and_returns_power_to_the_link() {
        // Phase a into the motor, b and c out: the six-step vertex −(4/3)(u_dc/2 + V_f) on α.
        let c = [1, -1, -1];
        let out = evaluate(&c, [10.0, 0.0], [0.0, 0.0], 0.01, 560.0, 1.0);
        assert!((out.voltage[0] + 4.0 / 3.0 * 281.0).abs() < 1e-9);
        assert!(out.voltage[1].abs() < 1e-12);
        // Power into the motor (3/2)u·i = −(u_dc/2 + V_f)·Σ|i_k| = −281·20 W.
        let p = 1.5 * dot(out.voltage, [10.0, 0.0]);
        assert!((p + 281.0 * 20.0).abs() < 1e-9, "{p}");
        assert!((out.diode_loss - 20.0).abs() < 1e-12);
    }

    #[test]
    fn an_open_circuit_starts_conducting_only_above_the_link_voltage() {
        // Back-EMF vector of magnitude E along α: phase voltages E, −E/2, −E/2; line-to-line
        // peak 1.5·E. Conducts when 1.5·E > u_dc + 2·V_f.
        for (e, conducts) in [(370.0, false), (376.0, true)] {
            let mut c = [0; 3];
            update(&mut c, [0.0, 0.0], [e, 0.0], 560.0, 1.0, false);
            assert_eq!(c != [0; 3], conducts, "E = {e}: {c:?}");
        }
        // A phase whose current crossed zero blocks; with one phase left all block.
        let mut c = [1, -1, 0];
        let i = update(&mut c, [-1.0, 0.0], [0.0, 0.0], 560.0, 1.0, false);
        assert_eq!((c, i), ([0; 3], [0.0, 0.0]));
    }
}
