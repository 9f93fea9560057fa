//! One plant step (full state: 6-DOF crane, two motors, energy accumulators) with both drives
//! direct-on-line (grid voltage applied at every control-period boundary, as in `simulate`),
//! starting 1 s into the paper's start transient; and one whole control period (100 µs, two
//! plant steps) of the same run with the average-value and with the switching inverter.

use crane_plant::model::params::InverterModel;
use crane_plant::model::{Plant, PlantParams};
use crane_plant::offline::GridSource;
use criterion::{black_box, criterion_group, criterion_main, Criterion};

fn plant_step(c: &mut Criterion) {
    let params = PlantParams::default();
    let mut plant = Plant::new(&params).expect("default parameters are valid");
    let grid = GridSource::new(&params.grid);
    let mut advance = move || {
        if plant.at_control_boundary() {
            plant.apply_commands(grid.commands(plant.time()));
        }
        plant.step();
        black_box(plant.state()[0])
    };
    for _ in 0..20_000 {
        advance();
    }
    c.bench_function("plant_step_dol", |b| b.iter(&mut advance));
}

/// One control period (commands, then `steps_per_period` steps) with inverter `model` on both
/// drives (switching: 10 kHz carrier, 2 µs dead time, the defaults).
fn control_period(c: &mut Criterion, name: &str, model: InverterModel) {
    let mut params = PlantParams::default();
    params.slewing_drive.inverter.model = model;
    params.derricking_drive.inverter.model = model;
    let mut plant = Plant::new(&params).expect("valid parameters");
    let grid = GridSource::new(&params.grid);
    let mut period = move || {
        plant.apply_commands(grid.commands(plant.time()));
        for _ in 0..plant.steps_per_period() {
            plant.step();
        }
        black_box(plant.state()[0])
    };
    for _ in 0..10_000 {
        period();
    }
    c.bench_function(name, |b| b.iter(&mut period));
}

fn plant_period(c: &mut Criterion) {
    control_period(c, "plant_period_dol_average", InverterModel::Average);
    control_period(c, "plant_period_dol_switching", InverterModel::Switching);
}

criterion_group!(benches, plant_step, plant_period);
criterion_main!(benches);
