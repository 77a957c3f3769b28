//! Criterion benchmarks of the planner's inner loop: FK, geometry, IK and the full two-arm
//! validity check (two arms, the needle, five spheres).

use std::hint::black_box;

use criterion::{Criterion, criterion_group, criterion_main};
use sim_bridge::collision::{AllowedContacts, CheckRequest, HandoffStep, World};
use sim_bridge::handoff::grasp_target;
use sim_bridge::ik::NumericIkOptions;
use sim_bridge::scene::{Obstacles, Sphere};
use sim_bridge::{ArmId, SceneFile};

fn bench(c: &mut Criterion) {
    let Ok(f) = SceneFile::default_scene() else {
        return;
    };
    let Ok(sc) = f.scenario("narrow_gap") else {
        return;
    };
    let Ok(setup) = f.setup(&sc.setup) else {
        return;
    };
    // Five spheres: the three of narrow_gap plus those of sphere_block and
    // negative_joint_goal.
    let mut obs = sc.obstacles.clone();
    obs.spheres.push(Sphere {
        name: "s1".into(),
        center: [0.067, -0.177, 0.20],
        radius: 0.030,
    });
    obs.spheres.push(Sphere {
        name: "s2".into(),
        center: [0.134, -0.078, 0.25],
        radius: 0.030,
    });
    let world = World::new(setup, &obs);
    let transit = world.transit_request();
    let approach = CheckRequest {
        allowed: AllowedContacts::for_step(HandoffStep::FinalApproach, ArmId::Needle),
        ..transit
    };
    let q_start = sc.start_joints();
    let target = grasp_target(
        &world.robot,
        &world.needle,
        &world.initial_needle(),
        &sc.static_joints,
    );
    let mut q_goal = q_start;
    if let Ok(g) = world
        .robot
        .arm(ArmId::Gripper)
        .ik_tool_down(&target.point, &sc.start)
    {
        q_goal[1] = g;
    }
    // States along the straight path start -> grasp: far, near the spheres, at the needle.
    let path: Vec<[[f64; 5]; 2]> = (0..64)
        .map(|k| {
            let t = k as f64 / 63.0;
            let mut q = q_start;
            for i in 0..5 {
                q[1][i] = q_start[1][i] + t * (q_goal[1][i] - q_start[1][i]);
            }
            q
        })
        .collect();
    let arm = world.robot.arm(ArmId::Gripper);

    c.bench_function("fk_frames", |b| {
        b.iter(|| arm.frames(black_box(&q_start[1])))
    });
    c.bench_function("fk_geometry", |b| {
        b.iter(|| arm.geometry(black_box(&q_start[1]), 0.0))
    });
    c.bench_function("ik_tool_down", |b| {
        b.iter(|| arm.ik_tool_down(black_box(&target.point), &sc.start))
    });
    let opts = NumericIkOptions::default();
    c.bench_function("ik_numerical", |b| {
        b.iter(|| arm.ik_position(black_box(&target.point), &sc.start, &opts))
    });
    let mut k = 0usize;
    c.bench_function("is_valid_two_arms_needle_5_spheres", |b| {
        b.iter(|| {
            k = (k + 1) % path.len();
            world.is_valid(black_box(&path[k]), &approach)
        })
    });
    c.bench_function("is_valid_at_grasp", |b| {
        b.iter(|| world.is_valid(black_box(&q_goal), &approach))
    });
    c.bench_function("check_report_two_arms_needle_5_spheres", |b| {
        b.iter(|| {
            k = (k + 1) % path.len();
            world.check(black_box(&path[k]), &approach)
        })
    });
    let empty = World::new(setup, &Obstacles::floor_only(0.0));
    c.bench_function("is_valid_no_spheres", |b| {
        b.iter(|| empty.is_valid(black_box(&q_goal), &approach))
    });
}

criterion_group! {
    name = benches;
    // Short runs: the machine is shared.
    config = Criterion::default().sample_size(20).warm_up_time(std::time::Duration::from_millis(300)).measurement_time(std::time::Duration::from_secs(1));
    targets = bench
}
criterion_main!(benches);
