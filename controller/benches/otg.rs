//! Criterion benchmarks of the trajectory generator: `calculate()` on the fixture cases
//! (4/5 and 10 joints) and the per-cycle evaluation.
#![allow(clippy::unwrap_used)]

use std::hint::black_box;

use controller::otg::eval::Case;
use controller::otg::{Input, KinState, Trajectory, calculate};
use criterion::{Criterion, criterion_group, criterion_main};

fn inputs(dofs: &[usize]) -> Vec<Input> {
    let p = format!(
        "{}/../tests/fixtures/otg/cases.jsonl",
        env!("CARGO_MANIFEST_DIR")
    );
    std::fs::read_to_string(p)
        .unwrap()
        .lines()
        .map(|l| serde_json::from_str::<Case>(l).unwrap())
        .filter(|c| dofs.contains(&c.dofs) && c.kind != "all_static")
        .map(|c| c.input().unwrap())
        .collect()
}

fn bench(c: &mut Criterion) {
    let mut traj = Trajectory::default();
    for (name, dofs) in [
        ("calculate_4_5dof", vec![4, 5]),
        ("calculate_10dof", vec![10]),
    ] {
        let ins = inputs(&dofs);
        let mut i = 0;
        c.bench_function(name, |b| {
            b.iter(|| {
                i = (i + 1) % ins.len();
                let r = calculate(black_box(&ins[i]), &mut traj);
                black_box(r.is_ok())
            })
        });
    }
    let ins = inputs(&[10]);
    calculate(&ins[0], &mut traj).unwrap();
    let mut s = KinState::default();
    let mut t = 0.0;
    let dur = traj.duration();
    c.bench_function("evaluate_10dof_per_cycle", |b| {
        b.iter(|| {
            t += 0.001;
            if t > dur {
                t = 0.0;
            }
            traj.at_time(black_box(t), &mut s);
            black_box(s.position[0])
        })
    });
}

criterion_group! {
    name = benches;
    config = Criterion::default()
        .warm_up_time(std::time::Duration::from_millis(300))
        .measurement_time(std::time::Duration::from_secs(2))
        .sample_size(20);
    targets = bench
}
criterion_main!(benches);
