//! Criterion benchmarks of the trajectory generator: `calculate()` on the fixture cases
//! (4/5 and 10 joints) and the per-cycle evaluation; a 40-waypoint plan, its per-cycle
//! evaluation, the path timer's tick (advance + rest point), and one transfer against the
//! staged stop of a time-scaled brake (`otg::scale`) under that plan's peaks.
#![allow(clippy::unwrap_used)]

use std::hint::black_box;

use controller::otg::eval::Case;
use controller::otg::scale::{RUNNING, staged_stop};
use controller::otg::transfer::transfer;
use controller::otg::{
    Input, KinState, MAX_DOFS, PathTimer, Trajectory, WaypointInput, WaypointTrajectory, calculate,
};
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

fn waypoint_input() -> WaypointInput {
    let mut inp = WaypointInput {
        dofs: 5,
        count: 40,
        delta: 0.002,
        ..WaypointInput::default()
    };
    inp.weights[..5].copy_from_slice(&[1.0, 1.0, 1.0, 2.0, 0.1]);
    for k in 0..5 {
        inp.limits.max_velocity[k] = [0.8, 0.8, 1.5, 0.1, 2.0][k];
        inp.limits.max_acceleration[k] = [1.5, 1.5, 3.0, 0.2, 8.0][k];
        inp.limits.max_jerk[k] = [10.0, 10.0, 20.0, 2.0, 50.0][k];
    }
    for i in 0..40 {
        let x = i as f64;
        for k in 0..5 {
            inp.waypoints[i][k] =
                0.1 * x * (k as f64 * 0.3 + 0.2) + 0.08 * (x * 1.7 + k as f64).sin();
        }
        inp.waypoints[i][3] *= 0.1;
    }
    inp
}

fn bench_waypoints(c: &mut Criterion) {
    let inp = waypoint_input();
    let mut traj = Box::<WaypointTrajectory>::default();
    c.bench_function("waypoints_plan_40", |b| {
        b.iter(|| black_box(WaypointTrajectory::plan(black_box(&inp), &mut traj).is_ok()))
    });
    WaypointTrajectory::plan(&inp, &mut traj).unwrap();
    let dur = traj.duration();
    let mut s = KinState::default();
    let mut t = 0.0;
    c.bench_function("waypoints_evaluate_per_cycle", |b| {
        b.iter(|| {
            t += 0.001;
            if t > dur {
                t = 0.0;
            }
            traj.at_time(black_box(t), &mut s);
            black_box(s.position[0])
        })
    });
    let mut timer = PathTimer::new(&traj);
    let mut rest = [0.0; MAX_DOFS];
    c.bench_function("path_timer_tick_advance_and_rest_point", |b| {
        b.iter(|| {
            if timer.is_finished() {
                timer = PathTimer::new(&traj);
            }
            let st = timer.advance(&traj, 0.001);
            timer.rest_point(&traj, &mut rest);
            black_box(st.position[0] + rest[0])
        })
    });
    // What a time-scaled brake adds to its limits' fit: the one transfer it replaces, and
    // the staged stop under the same peaks.
    let (d, e) = PathTimer::new(&traj).scale_limits();
    c.bench_function("scale_one_transfer", |b| {
        b.iter(|| black_box(transfer(1.0, 0.0, 0.0, black_box(e), black_box(d)).dur))
    });
    c.bench_function("scale_staged_stop", |b| {
        b.iter(|| {
            let peaks = |k: usize| traj.scaled_peaks(k);
            let sc = staged_stop(traj.limits(), traj.dofs(), peaks, black_box(RUNNING));
            black_box(sc.map(|(s, _)| s.duration()))
        })
    });
}

criterion_group! {
    name = benches;
    config = Criterion::default()
        .warm_up_time(std::time::Duration::from_millis(300))
        .measurement_time(std::time::Duration::from_secs(2))
        .sample_size(20);
    targets = bench, bench_waypoints
}
criterion_main!(benches);
