use crane_plant::model::{Plant, PlantParams};
use crane_plant::runtime::{Liveness, Runtime, RuntimeOptions};
use crane_controller_sdk::wire::ControllerCommand;
fn main() {
    let params = PlantParams::default();
    let plant = Plant::new(&params).unwrap();
    let mut rt = Runtime::new(plant, RuntimeOptions::lockstep()).unwrap();
    let mut h = hdrhistogram::Histogram::<u64>::new_with_bounds(1, 1_000_000_000, 3).unwrap();
    let mut hs = hdrhistogram::Histogram::<u64>::new_with_bounds(1, 1_000_000_000, 3).unwrap();
    let mut worst: Vec<(u64, u64)> = Vec::new();
    let n = 300_000u64;
    for k in 0..n {
        let t0 = crane_plant::rt::monotonic_ns();
        rt.begin_period().unwrap();
        let st = rt.state();
        let t1 = crane_plant::rt::monotonic_ns();
        let cmd = ControllerCommand { answers_period: st.period_index, ..Default::default() };
        rt.offer(&cmd);
        rt.close_period(Liveness::Alive).unwrap();
        let t2 = crane_plant::rt::monotonic_ns();
        if k > 1000 { h.record(t2 - t0).unwrap(); hs.record(t1-t0).unwrap(); if t2 - t0 > 20_000 { worst.push((k, t2 - t0)); } }
    }
    let q = |h: &hdrhistogram::Histogram<u64>, p| h.value_at_quantile(p);
    println!("period: p50 {} p99 {} p99.9 {} p99.99 {} max {}", q(&h,0.5), q(&h,0.99), q(&h,0.999), q(&h,0.9999), h.max());
    println!("state: p50 {} p99 {} p99.9 {} max {}", q(&hs,0.5), q(&hs,0.99), q(&hs,0.999), hs.max());
    println!("{} periods > 20 us: {:?}", worst.len(), &worst[..worst.len().min(30)]);
}
