//! `planner bench` geometry: every fixture problem solved under a check budget, every path
//! passing an independent re-check (own FK with 4×4 DH matrices, sim-bridge's distances),
//! determinism under a check budget, and a crafted problem for each failure reason.
#![allow(clippy::unwrap_used)]

use nalgebra::{Matrix4, Vector3};
use planner::bench::{BenchRun, run_problem};
use planner::bench_geometry::Problem;
use planner::options::{Algorithm, Budget, Failure, PlannerOptions};
use planner::world_space::{Goal, WorldConfig, WorldSpace, plan_to, scenario_world};
use serde_json::Value;
use shm_types::{FailReason, TerminatedBy};
use sim_bridge::SceneFile;
use sim_bridge::collision::AllowedContacts;
use sim_bridge::geometry::{point_segment_dist2, segment_segment_dist2};

const DIR: &str = "../tests/fixtures/planning/problems";

fn load(name: &str) -> (Problem, Value) {
    let text = std::fs::read_to_string(format!("{DIR}/{name}.json")).unwrap();
    (
        Problem::from_json(&text, name).unwrap(),
        serde_json::from_str(&text).unwrap(),
    )
}

fn dh(theta: f64, d: f64, a: f64, alpha: f64) -> Matrix4<f64> {
    let (st, ct) = theta.sin_cos();
    let (sa, ca) = alpha.sin_cos();
    Matrix4::new(
        ct,
        -st * ca,
        st * sa,
        a * ct,
        st,
        ct * ca,
        -ct * sa,
        a * st,
        0.0,
        sa,
        ca,
        d,
        0.0,
        0.0,
        0.0,
        1.0,
    )
}

/// Frame origins o0..o6 from the schema's table, written independently of the planner.
fn origins(arm: &Value, q: &[f64]) -> Vec<Vector3<f64>> {
    let l: Vec<f64> = arm["link_lengths"]
        .as_array()
        .unwrap()
        .iter()
        .map(|v| v.as_f64().unwrap())
        .collect();
    let xyz: Vec<f64> = arm["base"]["xyz"]
        .as_array()
        .unwrap()
        .iter()
        .map(|v| v.as_f64().unwrap())
        .collect();
    let rpy: Vec<f64> = arm["base"]["rpy"]
        .as_array()
        .unwrap()
        .iter()
        .map(|v| v.as_f64().unwrap())
        .collect();
    let rot = nalgebra::Rotation3::from_euler_angles(rpy[0], rpy[1], rpy[2]); // Rz(y) Ry(p) Rx(r)
    let mut t = Matrix4::identity();
    t.fixed_view_mut::<3, 3>(0, 0).copy_from(rot.matrix());
    t[(0, 3)] = xyz[0];
    t[(1, 3)] = xyz[1];
    t[(2, 3)] = xyz[2];
    let h = std::f64::consts::FRAC_PI_2;
    let table = [
        (q[0], -l[0], 0.0, h),
        (-h, l[1], 0.0, std::f64::consts::PI),
        (q[1], 0.0, l[3], h),
        (0.0, l[2], 0.0, h),
        (q[2], 0.0, l[4], -h),
        (0.0, q[3], 0.0, 0.0),
    ];
    let mut out = vec![Vector3::new(t[(0, 3)], t[(1, 3)], t[(2, 3)])];
    for (th, d, a, al) in table {
        t *= dh(th, d, a, al);
        out.push(Vector3::new(t[(0, 3)], t[(1, 3)], t[(2, 3)]));
    }
    out
}

/// The schema's validity, from the raw JSON.
fn valid(p: &Value, state: &[f64]) -> bool {
    let arms = p["arms"].as_array().unwrap();
    let mut k = 0;
    let mut chains = Vec::new();
    for arm in arms {
        let n = arm["joint_limits"].as_array().unwrap().len();
        let q: Vec<f64> = if arm["active"].as_bool().unwrap() {
            let q = state[k..k + n].to_vec();
            for (i, lim) in arm["joint_limits"].as_array().unwrap().iter().enumerate() {
                if q[i] < lim[0].as_f64().unwrap() - 1e-9 || q[i] > lim[1].as_f64().unwrap() + 1e-9
                {
                    return false;
                }
            }
            k += n;
            q
        } else {
            arm["start"]
                .as_array()
                .unwrap()
                .iter()
                .map(|v| v.as_f64().unwrap())
                .collect()
        };
        let r = arm["link_radius"]
            .as_f64()
            .unwrap_or(p["link_radius"].as_f64().unwrap());
        chains.push((origins(arm, &q), r));
    }
    for (o, r) in &chains {
        for s in p["obstacles"].as_array().unwrap() {
            let c: Vec<f64> = s["center"]
                .as_array()
                .unwrap()
                .iter()
                .map(|v| v.as_f64().unwrap())
                .collect();
            let c = Vector3::new(c[0], c[1], c[2]);
            let rs = s["radius"].as_f64().unwrap();
            if (0..6).any(|i| point_segment_dist2(&c, &o[i], &o[i + 1]).sqrt() < rs + r) {
                return false;
            }
        }
    }
    if p["arm_arm_collision"].as_bool().unwrap_or(false) {
        for i in 0..chains.len() {
            for j in i + 1..chains.len() {
                let rsum = chains[i].1 + chains[j].1;
                for a in 0..6 {
                    for b in 0..6 {
                        let (oi, oj) = (&chains[i].0, &chains[j].0);
                        if segment_segment_dist2(&oi[a], &oi[a + 1], &oj[b], &oj[b + 1]).sqrt()
                            < rsum
                        {
                            return false;
                        }
                    }
                }
            }
        }
    }
    true
}

fn recheck(p: &Value, path: &[Vec<f64>]) -> bool {
    let res = p["motion_resolution"].as_f64().unwrap();
    path.windows(2).all(|e| {
        let l: f64 = e[0]
            .iter()
            .zip(&e[1])
            .map(|(a, b)| (a - b) * (a - b))
            .sum::<f64>()
            .sqrt();
        let n = ((l / res).ceil() as usize).max(1);
        (0..=n).all(|i| {
            let t = i as f64 / n as f64;
            let q: Vec<f64> = e[0]
                .iter()
                .zip(&e[1])
                .map(|(a, b)| a + t * (b - a))
                .collect();
            valid(p, &q)
        })
    })
}

fn budget_run(checks: u64, seed: u64) -> BenchRun {
    BenchRun {
        algorithm: Algorithm::ConnectStar,
        time_limit: Some(60.0),
        check_budget: Some(checks),
        iteration_budget: None,
        seed: Some(seed),
    }
}

#[test]
fn every_fixture_solved_and_independently_valid() {
    let suite: Value =
        serde_json::from_str(&std::fs::read_to_string(format!("{DIR}/suite.json")).unwrap())
            .unwrap();
    for e in suite["problems"].as_array().unwrap() {
        let name = e["name"].as_str().unwrap();
        let (problem, raw) = load(name);
        let r = run_problem(&problem, &budget_run(30_000, 0)).unwrap();
        let path = r
            .outcome
            .path
            .as_ref()
            .unwrap_or_else(|| panic!("{name} unsolved"));
        assert_eq!(path.first().unwrap(), &problem.start_state(), "{name}");
        assert_eq!(path.last().unwrap(), &problem.goal_state(), "{name}");
        assert!(recheck(&raw, path), "{name}: raw path fails the re-check");
        assert!(
            recheck(&raw, &r.outcome.simplified.as_ref().unwrap().path),
            "{name}: simplified path fails"
        );
        assert!(r.json["path_valid"].as_bool().unwrap());
        let s = r.outcome.simplified.as_ref().unwrap().cost;
        assert!(
            s <= r.outcome.cost.unwrap() + 1e-9,
            "{name}: simplification made it longer"
        );
    }
}

#[test]
fn deterministic_under_a_check_budget() {
    let (problem, _) = load("narrow_passage_0");
    let a = run_problem(&problem, &budget_run(40_000, 7)).unwrap();
    let b = run_problem(&problem, &budget_run(40_000, 7)).unwrap();
    assert_eq!(a.outcome.stats.terminated_by, TerminatedBy::Checks);
    assert_eq!(a.outcome.stats.validity_checks, 40_000);
    let pa = serde_json::to_string(&a.json["path"]).unwrap();
    assert_eq!(pa, serde_json::to_string(&b.json["path"]).unwrap());
    assert_eq!(
        a.json["simplified"]["path"].to_string(),
        b.json["simplified"]["path"].to_string()
    );
    assert_eq!(
        a.outcome.stats.checks_to_first_solution,
        b.outcome.stats.checks_to_first_solution
    );
    let c = run_problem(&problem, &budget_run(40_000, 8)).unwrap();
    assert_ne!(
        pa,
        serde_json::to_string(&c.json["path"]).unwrap(),
        "the seed matters"
    );
}

fn with(name: &str, edit: impl Fn(&mut Value)) -> Problem {
    let (_, mut raw) = load(name);
    edit(&mut raw);
    Problem::from_json(&raw.to_string(), name).unwrap()
}

fn failure(p: &Problem, run: &BenchRun) -> Failure {
    run_problem(p, run).unwrap().outcome.failure.unwrap()
}

#[test]
fn start_in_collision_names_the_pair() {
    let (_, raw) = load("easy_0");
    let o = origins(
        &raw["arms"][0],
        &[
            0.43027783071234316,
            -0.7232363687981893,
            -1.4420742050052617,
            -0.29504170934144125,
        ],
    );
    let p = with(
        "easy_0",
        |v| {
            v["obstacles"] =
                serde_json::json!([{"center": [o[6].x, o[6].y, o[6].z], "radius": 0.02}])
        },
    );
    let f = failure(&p, &budget_run(10_000, 0));
    assert_eq!(f.reason(), FailReason::StartInCollision);
    assert!(
        f.describe().contains("needle.link5 hits sphere 0"),
        "{}",
        f.describe()
    );
}

#[test]
fn goal_in_collision_names_the_pair() {
    let (problem, raw) = load("easy_0");
    let g = problem.goal_state();
    let o = origins(&raw["arms"][0], &g);
    let p = with(
        "easy_0",
        |v| {
            v["obstacles"] =
                serde_json::json!([{"center": [o[6].x, o[6].y, o[6].z], "radius": 0.02}])
        },
    );
    let f = failure(&p, &budget_run(10_000, 0));
    assert_eq!(f.reason(), FailReason::GoalInCollision);
    assert!(f.describe().contains("hits sphere 0"), "{}", f.describe());
}

#[test]
fn goal_outside_limits() {
    let p = with("easy_0", |v| {
        v["arms"][0]["goal"][1] = serde_json::json!(2.0)
    });
    match failure(&p, &budget_run(10_000, 0)) {
        Failure::GoalOutsideLimits { joint, value, .. } => assert_eq!((joint, value), (1, 2.0)),
        f => panic!("{f:?}"),
    }
}

#[test]
fn start_outside_limits_is_an_invalid_request() {
    let p = with("easy_0", |v| {
        v["arms"][0]["start"][3] = serde_json::json!(0.5)
    });
    assert_eq!(
        failure(&p, &budget_run(10_000, 0)).reason(),
        FailReason::InvalidRequest
    );
}

#[test]
fn no_solution_within_the_budget_reports_tree_and_closest_approach() {
    let (problem, _) = load("narrow_passage_0");
    let r = run_problem(&problem, &budget_run(300, 0)).unwrap();
    assert_eq!(r.outcome.stats.terminated_by, TerminatedBy::Checks);
    match r.outcome.failure.unwrap() {
        Failure::NoSolution {
            tree_size,
            closest_approach,
        } => {
            assert!(tree_size >= 2);
            assert!(closest_approach > 0.0 && closest_approach.is_finite());
        }
        f => panic!("{f:?}"),
    }
}

#[test]
fn goal_unreachable_by_ik() {
    let scene = SceneFile::default_scene().unwrap();
    let (world, sc) = scenario_world(&scene, "free_handoff").unwrap();
    let cfg = WorldConfig::default();
    let space = WorldSpace::new(
        &world,
        &[sc.moving_arm],
        sc.start_joints(),
        Some(world.initial_needle()),
        AllowedContacts::holder_only(sim_bridge::ArmId::Needle),
        cfg.resolution,
        true,
    );
    let opts = PlannerOptions {
        budget: Budget {
            max_checks: Some(10_000),
            ..Default::default()
        },
        ..Default::default()
    };
    for any_orientation in [false, true] {
        let goal = Goal::ToolTip {
            arm: sc.moving_arm,
            xyz: [5.0, 5.0, 5.0],
            any_orientation,
            jaw: None,
        };
        let o = plan_to(&space, &sc.start, &goal, &opts).unwrap();
        assert_eq!(
            o.fail_reason(),
            FailReason::GoalUnreachable,
            "{:?}",
            o.failure
        );
    }
    // A reachable tool-tip goal (the expected handoff grasp point, lifted 5 cm) is planned.
    let mut q = [0.1068, 0.1870, 1.7578, 0.0370, 0.0];
    q[3] += 0.05;
    let tip = world.robot.arm(sc.moving_arm).tool_pose(&q).pos;
    let goal = Goal::ToolTip {
        arm: sc.moving_arm,
        xyz: [tip.x, tip.y, tip.z],
        any_orientation: false,
        jaw: Some(0.0),
    };
    let o = plan_to(&space, &sc.start, &goal, &opts).unwrap();
    assert!(o.solved(), "{:?}", o.failure.map(|f| f.describe()));
    let end = o.path.unwrap().last().unwrap().clone();
    let reached = world
        .robot
        .arm(sc.moving_arm)
        .tool_pose(&[end[0], end[1], end[2], end[3], end[4]])
        .pos;
    assert!((reached - tip).norm() < 1e-9);
}

/// Validity checks to the first solution, median per category over the five problems and
/// seeds 0..11 (a check budget makes every run deterministic, so this is a machine-independent
/// count), against OMPL 2.0.1 RRTConnect's median at 1 s (tests/fixtures/planning/ompl-results.md).
#[test]
fn checks_to_first_solution_at_most_ompl_rrtconnect() {
    let ompl = [
        ("easy", 176),
        ("one_sphere", 224),
        ("several_spheres", 523),
        ("narrow_passage", 691),
        ("handoff", 184),
        ("handoff_dual", 491),
    ];
    for (category, limit) in ompl {
        let mut checks = Vec::new();
        for i in 0..5 {
            let (problem, _) = load(&format!("{category}_{i}"));
            for seed in 0..11 {
                let run = BenchRun {
                    algorithm: Algorithm::Connect,
                    ..budget_run(200_000, seed)
                };
                let r = run_problem(&problem, &run).unwrap();
                checks.push(r.outcome.stats.checks_to_first_solution.unwrap());
            }
        }
        checks.sort_unstable();
        let median = checks[checks.len() / 2];
        println!("{category}: median {median} (OMPL RRTConnect {limit})");
        assert!(
            median <= limit,
            "{category}: median checks to the first solution {median} > OMPL RRTConnect's {limit}"
        );
    }
}
