//! One plant step (full state: 6-DOF crane, two motors, energy accumulators) with both drives
//! direct-on-line, at a state in the middle of the paper's start transient.

use crane_plant::model::{Plant, PlantParams};
use crane_plant::offline::GridSource;
use criterion::{black_box, criterion_group, criterion_main, Criterion};

fn plant_step(c: &mut Criterion) {
    let params = PlantParams::default();
    let mut plant = Plant::new(&params).expect("default parameters are valid");
    let grid = GridSource::new(&params.grid);
    for _ in 0..20_000 {
        if plant.at_control_boundary() {
            plant.apply_commands(grid.commands(plant.time()));
        }
        plant.step();
    }
    c.bench_function("plant_step", |b| {
        b.iter(|| {
            plant.step();
            black_box(plant.state());
        })
    });
    c.bench_function("plant_step_with_command", |b| {
        b.iter(|| {
            plant.apply_commands(grid.commands(black_box(plant.time())));
            plant.step();
            black_box(plant.state());
        })
    });
}

criterion_group!(benches, plant_step);
criterion_main!(benches);
