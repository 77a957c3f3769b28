//! Criterion benchmarks: one validity check, and whole plans under a fixed check budget
//! (deterministic work per iteration) on fixture problems and the paper scenario.
#![allow(clippy::unwrap_used)]

use std::hint::black_box;

use criterion::{Criterion, criterion_group, criterion_main};
use planner::bench::{BenchRun, run_problem};
use planner::bench_geometry::{BenchSpace, Problem};
use planner::options::{Algorithm, Budget, PlannerOptions};
use planner::space::Space;
use planner::world_space::{WorldConfig, plan_scenario, scenario_world};
use sim_bridge::SceneFile;

fn problem(name: &str) -> Problem {
    let dir = concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/../tests/fixtures/planning/problems"
    );
    Problem::from_path(&std::path::Path::new(dir).join(format!("{name}.json"))).unwrap()
}

fn benches(c: &mut Criterion) {
    let p = problem("narrow_passage_0");
    let s = BenchSpace::new(&p);
    let q = p.start_state();
    c.bench_function("bench_space_is_valid_narrow_passage", |b| {
        b.iter(|| black_box(s.is_valid(black_box(&q))))
    });
    for name in ["one_sphere_0", "narrow_passage_0", "handoff_dual_0"] {
        let p = problem(name);
        let run = BenchRun {
            algorithm: Algorithm::Connect,
            time_limit: Some(10.0),
            check_budget: None,
            iteration_budget: None,
            seed: Some(1),
        };
        c.bench_function(&format!("first_solution_{name}"), |b| {
            b.iter(|| black_box(run_problem(&p, &run).unwrap()))
        });
    }
    let scene = SceneFile::default_scene().unwrap();
    let (world, sc) = scenario_world(&scene, "paper_literal").unwrap();
    let cfg = WorldConfig {
        corridor: false,
        ..WorldConfig::default()
    };
    let opts = PlannerOptions {
        algorithm: Algorithm::Connect,
        budget: Budget {
            max_checks: Some(1_000_000),
            ..Default::default()
        },
        seed: 1,
        ..Default::default()
    };
    c.bench_function("paper_literal_first_solution", |b| {
        b.iter(|| black_box(plan_scenario(&world, &sc, &opts, &cfg).unwrap()))
    });
}

criterion_group! {
    name = planning;
    config = Criterion::default().sample_size(20).measurement_time(std::time::Duration::from_secs(2)).warm_up_time(std::time::Duration::from_millis(500));
    targets = benches
}
criterion_main!(planning);
