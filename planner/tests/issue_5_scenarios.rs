//! The five scenarios of the shipped scene are solved on the sim-bridge world model, every
//! returned path passes an independent re-check, and `negative_joint_goal` is the regression
//! test for the paper's "goals must be positive" sampling bug.
#![allow(clippy::unwrap_used)]

use planner::options::{Budget, PlannerOptions};
use planner::space::{Space, distance, edge_steps, interpolate};
use planner::world_space::{WorldConfig, WorldSpace, plan_scenario, scenario_world};
use sim_bridge::SceneFile;
use sim_bridge::collision::World;

fn opts(seed: u64) -> PlannerOptions {
    // A check budget (deterministic) and a generous time cap that a healthy run never hits.
    PlannerOptions {
        budget: Budget {
            max_checks: Some(400_000),
            max_iterations: None,
            time_limit: Some(std::time::Duration::from_secs(20)),
        },
        seed,
        stall_iterations: 2_000,
        ..PlannerOptions::default()
    }
}

/// Re-check a path state by state with sim-bridge's own detailed checker (not the planner's
/// fast path), at `n = ceil(L/res)` equal steps per edge, endpoints included.
fn recheck(world: &World, space: &WorldSpace<'_>, path: &[Vec<f64>]) {
    let mut buf = vec![0.0; space.dim()];
    for (k, e) in path.windows(2).enumerate() {
        let n = edge_steps(distance(space.weights(), &e[0], &e[1]), space.resolution());
        for i in 0..=n {
            interpolate(&e[0], &e[1], i as f64 / n as f64, &mut buf);
            for (j, v) in buf.iter().enumerate() {
                assert!(
                    *v >= space.lower()[j] - 1e-9 && *v <= space.upper()[j] + 1e-9,
                    "edge {k} state {i} outside limits"
                );
            }
            let rep = world.check(&space.joints(&buf), space.request());
            assert!(
                rep.valid,
                "edge {k} state {i}/{n}: {:?}",
                rep.first_collision.map(|c| world.describe(&c))
            );
        }
    }
}

fn solve(name: &str) -> planner::world_space::ScenarioPlan {
    solve_with(name, &WorldConfig::default())
}

fn solve_with(name: &str, cfg: &WorldConfig) -> planner::world_space::ScenarioPlan {
    let scene = SceneFile::default_scene().unwrap();
    let (world, sc) = scenario_world(&scene, name).unwrap();
    let cfg = *cfg;
    let plan = plan_scenario(&world, &sc, &opts(1), &cfg).unwrap();
    for leg in &plan.legs {
        let o = &leg.outcome;
        assert!(
            o.solved(),
            "{name}/{}: {:?}",
            leg.name,
            o.failure.as_ref().map(|f| f.describe())
        );
        let space = WorldSpace::new(
            &world,
            &[leg.arm],
            sc.start_joints(),
            Some(world.initial_needle()),
            leg.allowed,
            leg.resolution,
            cfg.corridor,
        );
        let raw = o.path.as_ref().unwrap();
        assert_eq!(raw.first().unwrap(), &leg.start);
        assert_eq!(raw.last().unwrap(), &leg.goal);
        recheck(&world, &space, raw);
        recheck(&world, &space, &o.simplified.as_ref().unwrap().path);
    }
    assert!(plan.solved());
    plan
}

#[test]
fn free_handoff_is_solved() {
    let p = solve("free_handoff");
    assert_eq!(p.legs.len(), 2, "transit and final approach");
}

#[test]
fn sphere_block_is_solved_around_the_sphere() {
    let p = solve("sphere_block");
    // The direct joint path is blocked (expect_blocked), so the transit is not a straight line.
    assert_ne!(
        p.legs[0].outcome.stats.terminated_by,
        shm_types::TerminatedBy::Direct
    );
}

#[test]
fn narrow_gap_is_solved() {
    solve("narrow_gap");
}

/// The paper's goal leaves 0.93 mm between the gripper's jaw and the needle arm's shaft,
/// less than the corridor inflation (≈ 5 mm), so under the corridor it is reported as a goal
/// in collision, naming the pair; it is planned in the pass-through mode (no inflation: the
/// controller passes through every waypoint, DESIGN.md §4's second option).
#[test]
fn paper_literal_is_solved() {
    let scene = SceneFile::default_scene().unwrap();
    let (world, sc) = scenario_world(&scene, "paper_literal").unwrap();
    let with_corridor = plan_scenario(&world, &sc, &opts(1), &WorldConfig::default()).unwrap();
    let f = with_corridor.legs[0].outcome.failure.as_ref().unwrap();
    assert_eq!(f.reason(), shm_types::FailReason::GoalInCollision);
    assert!(
        f.describe().contains("needle_arm.shaft") && f.describe().contains("gripper_arm.jaw"),
        "{}",
        f.describe()
    );
    let p = solve_with(
        "paper_literal",
        &WorldConfig {
            corridor: false,
            ..WorldConfig::default()
        },
    );
    assert_ne!(
        p.legs[0].outcome.stats.terminated_by,
        shm_types::TerminatedBy::Direct
    );
}

/// Regression for the paper's bug: every joint was sampled from one shared positive range,
/// so goals had to be positive. Here every kinematic joint of the goal is negative.
#[test]
fn issue_5_negative_joint_goal() {
    let p = solve("negative_joint_goal");
    let leg = &p.legs[0];
    assert!(leg.goal[..4].iter().all(|v| *v < 0.0));
    assert_eq!(
        leg.outcome.path.as_ref().unwrap().last().unwrap()[..4],
        leg.goal[..4]
    );
    // The straight path is blocked: the tree had to reach into negative joint values.
    assert_ne!(
        leg.outcome.stats.terminated_by,
        shm_types::TerminatedBy::Direct
    );
}
