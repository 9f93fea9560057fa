//! One plant step (full state: 6-DOF crane, two motors, energy accumulators) with both drives
//! direct-on-line (grid voltage applied at every control-period boundary, as in `simulate`),
//! starting 1 s into the paper's start transient.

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

criterion_group!(benches, plant_step);
criterion_main!(benches);
