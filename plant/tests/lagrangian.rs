//! Independent check of the equations of motion: the Rust model's mass matrix and generalised
//! forces at 1000 random states against a symbolic derivation from the Lagrangian (sympy,
//! `tests/python/lagrangian_check.py`), to 1e-10 relative. Skipped with a message when
//! python3 or sympy is missing (`.ci/run` installs them).

use crane_plant::model::{Disturbance, Plant, PlantParams};
use serde_json::json;
use std::path::Path;
use std::process::Command;

/// Deterministic xorshift64* numbers in [lo, hi).
struct Rng(u64);

impl Rng {
    fn uniform(&mut self, lo: f64, hi: f64) -> f64 {
        self.0 ^= self.0 >> 12;
        self.0 ^= self.0 << 25;
        self.0 ^= self.0 >> 27;
        let r = self.0.wrapping_mul(0x2545_F491_4F6C_DD1D) >> 11;
        lo + (hi - lo) * (r as f64 / (1u64 << 53) as f64)
    }
}

fn sympy_available() -> bool {
    Command::new("python3")
        .args(["-c", "import sympy"])
        .output()
        .map(|o| o.status.success())
        .unwrap_or(false)
}

#[test]
fn mass_matrix_and_forces_match_the_lagrangian_at_random_states() {
    if !sympy_available() {
        eprintln!("SKIPPED: python3 with sympy not found (pip install sympy); the Lagrangian check did not run");
        return;
    }
    let p = PlantParams::default();
    let plant = Plant::new(&p).unwrap();
    let mech = &plant.model().mech;
    let mut rng = Rng(0x9E37_79B9_7F4A_7C15);
    let states: Vec<_> = (0..1000)
        .map(|_| {
            // Coordinates over the crane's range, rates beyond what the drives reach, speeds
            // through the resistances' regularisation band as well as outside it.
            let q = [
                rng.uniform(-7.0, 7.0),
                rng.uniform(-7.0, 7.0),
                rng.uniform(-7.0, 7.0),
                rng.uniform(2.0, 60.0),
                rng.uniform(2.0, 60.0),
                rng.uniform(0.0, 400.0),
            ];
            let band = rng.uniform(0.0, 1.0) < 0.3;
            let (sw, sz) = if band { (3e-3, 6e-3) } else { (0.2, 2.0) };
            let v = [
                rng.uniform(-0.2, 0.2),
                rng.uniform(-sw, sw),
                rng.uniform(-0.3, 0.3),
                rng.uniform(-3.0, 3.0),
                rng.uniform(-sz, sz),
                rng.uniform(-15.0, 15.0),
            ];
            let dist = Disturbance {
                slewing_torque_nm: rng.uniform(-1e5, 1e5),
                load_radial_force_n: rng.uniform(-2e3, 2e3),
                load_tangential_force_n: rng.uniform(-2e3, 2e3),
            };
            let (force, _) = mech.generalised_forces(&q, &v, &dist);
            json!({
                "q": q, "v": v,
                "wind_torque": dist.slewing_torque_nm,
                "wind_radial": dist.load_radial_force_n,
                "wind_tangential": dist.load_tangential_force_n,
                "mass": mech.mass_diagonal(&q),
                "force": force,
            })
        })
        .collect();
    let (c, r) = (&p.crane, &p.resistance);
    let doc = json!({
        "tolerance": 1e-10,
        "params": {
            "I1": c.slewing_drive_inertia_kgm2, "I2": c.slewing_part_inertia_kgm2,
            "I3": c.derricking_drive_inertia_kgm2, "m": c.load_mass_kg, "m3": c.trolley_mass_kg,
            "C1": c.slewing_stiffness_nm_per_rad, "b1": c.slewing_damping_nms_per_rad,
            "C3": c.rope_stiffness_n_per_m, "b3": c.rope_damping_ns_per_m, "r": c.drum_radius_m,
            "H": c.suspension_length_m, "g": c.gravity_m_per_s2,
            "M2": r.slewing_torque_nm, "ws": r.slewing_speed_scale_rad_per_s,
            "W": r.trolley_force_n, "vs": r.trolley_speed_scale_m_per_s,
        },
        "states": states,
    });
    let file = std::env::temp_dir().join(format!("crane-lagrangian-{}.json", std::process::id()));
    std::fs::write(&file, serde_json::to_vec(&doc).unwrap()).unwrap();
    let script = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/python/lagrangian_check.py");
    let out = Command::new("python3")
        .arg(&script)
        .arg(&file)
        .output()
        .unwrap();
    let _ = std::fs::remove_file(&file);
    let text = String::from_utf8_lossy(&out.stdout);
    eprintln!("{text}{}", String::from_utf8_lossy(&out.stderr));
    assert!(out.status.success(), "Lagrangian check failed: {text}");
}
