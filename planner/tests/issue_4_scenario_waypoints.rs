//! Issue #4 on the planner's own output: the waypoint generator (`otg::waypoints`) run on the
//! simplified paths the planner finds for every scenario of the default scene, with the
//! setup's limits, corridor δ and weights. Checked independently of the generator's own
//! bookkeeping: the deviation from the polyline by dense sampling, v, a and finite-difference
//! jerk at 1 kHz, and the exact final state. The duration against stopping at every waypoint
//! (the executor's `motion::Line` per segment) is printed, and on every leg that turns it is
//! held to the 0.8× (measured 0.683, 0.772 and 0.740; docs/otg.md). A straight leg
//! takes exactly as long as one `Line`.
#![allow(clippy::unwrap_used)]

use controller::motion::{JointLimits as LineLimits, Line};
use controller::otg::{
    KinState, Limits, MAX_DOFS, WaypointInput, WaypointTrajectory, polyline_distance,
};
use planner::options::{Budget, PlannerOptions};
use planner::world_space::{WorldConfig, plan_scenario, scenario_world};
use sim_bridge::SceneFile;

const DT: f64 = 1e-3;

fn pad(x: &[f64]) -> [f64; MAX_DOFS] {
    let mut o = [0.0; MAX_DOFS];
    o[..x.len()].copy_from_slice(x);
    o
}

#[test]
fn scenario_paths_blend_inside_the_corridor_and_the_limits() {
    let scene = SceneFile::default_scene().unwrap();
    let opts = PlannerOptions {
        budget: Budget {
            max_checks: Some(300_000),
            ..Budget::default()
        },
        seed: 1,
        ..PlannerOptions::default()
    };
    let mut legs = 0;
    let mut corners = 0;
    for sc in &scene.scenarios {
        let setup = scene.setup(&sc.setup).unwrap();
        let (world, scenario) = scenario_world(&scene, &sc.name).unwrap();
        let plan = plan_scenario(&world, &scenario, &opts, &WorldConfig::default()).unwrap();
        for leg in &plan.legs {
            // paper_literal's goal lies inside the corridor of the needle arm's shaft: it is
            // planned in pass-through mode (δ = 0, straight lines) by the daemon instead.
            let Some(s) = &leg.outcome.simplified else {
                println!("{} {}: no path with the corridor", sc.name, leg.name);
                continue;
            };
            let path = &s.path;
            let dofs = path[0].len();
            let lim = setup.arm(leg.arm).limits;
            let mut inp = WaypointInput {
                dofs,
                count: path.len(),
                limits: Limits {
                    max_velocity: pad(&lim.vmax[..dofs]),
                    max_acceleration: pad(&lim.amax[..dofs]),
                    max_jerk: pad(&lim.jmax[..dofs]),
                },
                delta: setup.corridor.delta,
                weights: pad(&setup.corridor.joint_weights[..dofs]),
                ..WaypointInput::default()
            };
            for (i, q) in path.iter().enumerate() {
                inp.waypoints[i] = pad(q);
            }
            let mut traj = Box::<WaypointTrajectory>::default();
            WaypointTrajectory::plan(&inp, &mut traj).unwrap();

            let line_limits = LineLimits {
                vmax: inp.limits.max_velocity,
                amax: inp.limits.max_acceleration,
                jmax: inp.limits.max_jerk,
            };
            let stop_go: f64 = (0..inp.count - 1)
                .map(|i| {
                    Line::new(dofs, &inp.waypoints[i], &inp.waypoints[i + 1], &line_limits)
                        .unwrap()
                        .nominal_duration()
                })
                .sum();

            // Deviation at 0.2 ms, limits at 1 kHz.
            let mut st = KinState::default();
            let mut worst_dev: f64 = 0.0;
            let m = (traj.duration() / 2e-4).ceil() as usize;
            for i in 0..=m {
                traj.at_time((i as f64 * 2e-4).min(traj.duration()), &mut st);
                let d = polyline_distance(
                    dofs,
                    &inp.weights,
                    &inp.waypoints[..inp.count],
                    &st.position,
                );
                worst_dev = worst_dev.max(d);
            }
            let mut prev: Option<KinState> = None;
            let mut worst_lim: f64 = 0.0;
            let n = (traj.duration() / DT).ceil() as usize;
            for i in 0..=n {
                traj.at_time((i as f64 * DT).min(traj.duration()), &mut st);
                for k in 0..dofs {
                    worst_lim = worst_lim
                        .max(st.velocity[k].abs() / lim.vmax[k])
                        .max(st.acceleration[k].abs() / lim.amax[k]);
                    if let Some(p) = &prev {
                        let j = (st.acceleration[k] - p.acceleration[k]) / DT;
                        worst_lim = worst_lim.max(j.abs() / lim.jmax[k]);
                    }
                }
                prev = Some(st);
            }
            traj.at_time(traj.duration(), &mut st);
            let (c, stops) = traj.corner_counts();
            println!(
                "{} {} ({} waypoints, {c} corners, {stops} stops): duration {:.3} s, \
                 stop-at-every-waypoint {:.3} s, ratio {:.3}; deviation / δ {:.3}; limits {:.6}",
                sc.name,
                leg.name,
                inp.count,
                traj.duration(),
                stop_go,
                traj.duration() / stop_go,
                worst_dev / inp.delta,
                worst_lim
            );
            assert!(
                worst_dev <= inp.delta * (1.0 + 1e-9),
                "{} {}: deviation {worst_dev} > δ {}",
                sc.name,
                leg.name,
                inp.delta
            );
            assert!(
                worst_lim <= 1.0 + 1e-9,
                "{} {}: limits {worst_lim}",
                sc.name,
                leg.name
            );
            let ratio = traj.duration() / stop_go;
            assert!(
                if c > 0 {
                    ratio <= 0.8
                } else {
                    (ratio - 1.0).abs() <= 1e-9
                },
                "{} {}: {ratio} of stopping at every waypoint",
                sc.name,
                leg.name
            );
            for k in 0..dofs {
                assert_eq!(st.position[k], inp.waypoints[inp.count - 1][k]);
                assert!(st.velocity[k].abs() <= 1e-8 && st.acceleration[k].abs() <= 1e-8);
            }
            legs += 1;
            corners += c;
        }
    }
    println!("{legs} legs, {corners} corners");
    assert!(legs >= 5, "only {legs} legs planned");
}
