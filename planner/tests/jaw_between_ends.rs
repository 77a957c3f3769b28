//! A move opens or closes each moving jaw only as far as its ends do: no state of a planned
//! path (raw or simplified) has a jaw outside the range of the leg's start and goal jaws.
//! Sampled over the jaw's whole range, an intermediate waypoint once opened the gripper's
//! jaw while it held the needle, and the plant dropped it (the 60 s soak in CI).
#![allow(clippy::unwrap_used)]

use planner::options::{Budget, PlannerOptions};
use planner::world_space::{WorldConfig, plan_scenario, scenario_world};
use sim_bridge::SceneFile;

#[test]
fn every_path_state_keeps_its_jaws_between_the_legs_start_and_goal() {
    let scene = SceneFile::default_scene().unwrap();
    let mut states = 0;
    let mut detours = 0;
    for seed in 1..=3 {
        let opts = PlannerOptions {
            budget: Budget {
                max_checks: Some(100_000),
                ..Budget::default()
            },
            seed,
            ..PlannerOptions::default()
        };
        for sc in &scene.scenarios {
            let (world, scenario) = scenario_world(&scene, &sc.name).unwrap();
            let plan = plan_scenario(&world, &scenario, &opts, &WorldConfig::default()).unwrap();
            for leg in &plan.legs {
                let paths = [
                    leg.outcome.path.as_ref(),
                    leg.outcome.simplified.as_ref().map(|s| &s.path),
                ];
                for path in paths.into_iter().flatten() {
                    if path.len() > 2 {
                        detours += 1;
                    }
                    for q in path {
                        for j in (4..q.len()).step_by(5) {
                            let (a, b) =
                                (leg.start[j].min(leg.goal[j]), leg.start[j].max(leg.goal[j]));
                            states += 1;
                            assert!(
                                q[j] >= a - 1e-12 && q[j] <= b + 1e-12,
                                "{} seed {seed} {}: jaw {} at {} outside [{a}, {b}]",
                                sc.name,
                                leg.name,
                                j,
                                q[j]
                            );
                        }
                    }
                }
            }
        }
    }
    println!("{states} jaw values checked, {detours} paths with intermediate waypoints");
    // The check means something only if some paths go around an obstacle.
    assert!(detours > 0);
}
