//! The handoff task on the sim-bridge world: every scenario's handoff is planned, packed into
//! a wire `Path` that passes the controller's own acceptance checks (continuity, corridor),
//! and the plan is deterministic.
#![allow(clippy::unwrap_used)]

use std::time::Duration;

use planner::daemon_path::PathIds;
use planner::handoff::{HandoffConfig, HandoffContext, plan_handoff};
use planner::options::{Budget, PlannerOptions};
use planner::world_space::{WorldConfig, scenario_world};
use shm_types::{RobotLimits, validate_path};
use sim_bridge::SceneFile;
use sim_bridge::metric::joint_limits;

fn opts() -> PlannerOptions {
    PlannerOptions {
        budget: Budget {
            max_checks: Some(200_000),
            max_iterations: None,
            time_limit: Some(Duration::from_secs(20)),
        },
        seed: 1,
        stall_iterations: 2_000,
        ..PlannerOptions::default()
    }
}

fn run(name: &str, fixed: bool) -> (planner::handoff::HandoffPlan, Box<shm_types::Path>) {
    let scene = SceneFile::default_scene().unwrap();
    let (world, sc) = scenario_world(&scene, name).unwrap();
    let limits = joint_limits(&world.robot.setup);
    let ctx = HandoffContext {
        world: &world,
        start: sc.start_joints(),
        placement: world.initial_needle(),
        pose0: sc.static_joints,
        opts: opts(),
        world_cfg: WorldConfig::default(),
        cfg: HandoffConfig {
            fixed,
            ..HandoffConfig::default()
        },
        limits,
    };
    let t0 = std::time::Instant::now();
    let p = plan_handoff(&ctx).unwrap();
    let p = match p {
        Ok(p) => p,
        Err(f) => panic!("{name}: {:?} {} {:#?}", f.reason, f.detail, f.candidates),
    };
    eprintln!("{name}: planned in {:?}", t0.elapsed());
    for r in &p.candidates {
        eprintln!("  {r:?}");
    }
    let ids = PathIds {
        path_id: 1,
        request_id: 2,
        controller_run_id: 3,
        planned_from_tick: 4,
        robot_hash: world.robot.hash(),
    };
    let wire = p.plan.to_wire(ids, name).unwrap();
    let wl = RobotLimits {
        min: [limits[0].min, limits[1].min],
        max: [limits[0].max, limits[1].max],
    };
    let vp = validate_path(&wire, Some(&wl)).unwrap();
    controller::accept::check_continuity(&vp, &sc.start_joints()).unwrap();
    let checked =
        controller::accept::check_corridor(&vp, &world, &sc.start_joints(), world.initial_needle());
    eprintln!("corridor: {checked:?}");
    checked.unwrap();
    (p, wire)
}

#[test]
fn free_handoff_fixed_passes_the_controller_checks() {
    let (p, _) = run("free_handoff", true);
    assert_eq!(p.chosen, 0);
}

/// Same context, same plan: byte-identical wire paths (determinism).
#[test]
fn handoff_plan_is_deterministic() {
    let (a, wa) = run("sphere_block", false);
    let (b, wb) = run("sphere_block", false);
    assert_eq!(a.chosen, b.chosen);
    assert_eq!(a.candidates.len(), 9, "at least 8 candidates");
    let bytes = |p: &shm_types::Path| {
        // SAFETY: Path is plain #[repr(C)] data; reading its bytes is defined.
        unsafe {
            core::slice::from_raw_parts(
                (p as *const shm_types::Path).cast::<u8>(),
                core::mem::size_of::<shm_types::Path>(),
            )
        }
        .to_vec()
    };
    assert_eq!(bytes(&wa), bytes(&wb));
    // The chosen candidate is the fastest one planned.
    let best = a
        .candidates
        .iter()
        .filter_map(|r| r.execution_s)
        .fold(f64::INFINITY, f64::min);
    assert_eq!(a.execution_s, best);
}
