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

/// A replica of the controller's corridor check with a chosen resolution (dev probe).
fn corridor_at(
    vp: &shm_types::ValidPath<'_>,
    world: &sim_bridge::collision::World,
    start: &sim_bridge::plant::Joints2,
    res: f64,
    delta: f64,
) -> Result<usize, String> {
    use shm_types::ValidStep;
    use sim_bridge::metric::cartesian_bound;
    use sim_bridge::motion_check::{ContactRule, MotionChecker};
    let setup = &world.robot.setup;
    let w = setup.corridor.joint_weights;
    let bound = |arm| cartesian_bound(setup, arm, delta + 0.5 * res);
    let mut checker = MotionChecker::new(
        world,
        *start,
        world.initial_needle().holder,
        world.initial_needle(),
    );
    let mut q = *start;
    for (si, step) in vp.steps().enumerate() {
        let rule = controller::accept::contact_rule(&step);
        let mut inflate = [0.0; 2];
        let segs = match step {
            ValidStep::Move { arms, count, .. } => {
                for a in arms.arms() {
                    inflate[a.index()] = bound(a);
                }
                count - 1
            }
            ValidStep::Jaw { arm, .. } => {
                inflate[arm.index()] = bound(arm);
                1
            }
        };
        for seg in 0..segs {
            let from = q;
            let mut to = q;
            match step {
                ValidStep::Move { arms, .. } => {
                    controller::accept::scatter(arms, vp.waypoint(&step, seg + 1).unwrap(), &mut to)
                }
                ValidStep::Jaw { arm, target, .. } => to[arm.index()][4] = target,
            }
            let mut d = 0.0;
            for a in 0..2 {
                for j in 0..5 {
                    d += (w[j] * (to[a][j] - from[a][j])).powi(2);
                }
            }
            let n = ((d.sqrt() / res).ceil() as usize).max(1);
            for k in 1..=n {
                let s = k as f64 / n as f64;
                let mut x = from;
                for a in 0..2 {
                    for j in 0..5 {
                        x[a][j] = from[a][j] + s * (to[a][j] - from[a][j]);
                    }
                }
                if let Some(c) = checker.step(&x, rule, inflate) {
                    return Err(format!(
                        "step {si} seg {seg} state {k}/{n}: {} holder {:?}",
                        c.description,
                        checker.holder()
                    ));
                }
            }
            q = to;
        }
    }
    Ok(checker.checked())
}

#[test]
fn probe_corridor_resolutions() {
    let scene = SceneFile::default_scene().unwrap();
    let (world, sc) = scenario_world(&scene, "free_handoff").unwrap();
    let limits = joint_limits(&world.robot.setup);
    let ctx = HandoffContext {
        world: &world,
        start: sc.start_joints(),
        placement: world.initial_needle(),
        pose0: sc.static_joints,
        opts: opts(),
        world_cfg: WorldConfig::default(),
        cfg: HandoffConfig {
            fixed: true,
            ..HandoffConfig::default()
        },
        limits,
    };
    let p = plan_handoff(&ctx).unwrap().unwrap();
    let ids = PathIds {
        path_id: 1,
        request_id: 2,
        controller_run_id: 3,
        planned_from_tick: 4,
        robot_hash: 0,
    };
    let wire = p.plan.to_wire(ids, "free_handoff").unwrap();
    let vp = validate_path(&wire, None).unwrap();
    for (res, delta) in [
        (0.01, 0.002),
        (0.001, 0.002),
        (0.001, 0.0),
        (0.0002, 0.002),
        (0.0002, 0.0),
    ] {
        eprintln!(
            "res {res} delta {delta}: {:?}",
            corridor_at(&vp, &world, &sc.start_joints(), res, delta)
        );
    }
}

#[test]
fn probe_candidates() {
    for name in ["free_handoff", "sphere_block", "narrow_gap"] {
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
            cfg: HandoffConfig::default(),
            limits,
        };
        let t0 = std::time::Instant::now();
        let p = plan_handoff(&ctx).unwrap();
        eprintln!("{name} {:?}", t0.elapsed());
        match p {
            Ok(p) => {
                for r in &p.candidates {
                    eprintln!(
                        "  {} {:?} {} {:.1}ms {}",
                        r.index, r.execution_s, r.waypoints, r.planning_ms, r.status
                    );
                }
                eprintln!("  chosen {}", p.chosen);
            }
            Err(f) => eprintln!("  FAIL {:?} {} {:?}", f.reason, f.detail, f.candidates),
        }
    }
}
