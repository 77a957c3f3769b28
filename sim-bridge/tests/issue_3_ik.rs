//! IK: closed-form round trip on every branch, numerical IK, typed errors, scenario goals.
#![allow(clippy::unwrap_used, clippy::needless_range_loop)]

use nalgebra::Vector3;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use sim_bridge::handoff::{check_success, handoff_goals};
use sim_bridge::ik::NumericIkOptions;
use sim_bridge::needle::NeedleModel;
use sim_bridge::scene::ScenarioGoal;
use sim_bridge::{ArmId, Error, Robot, SceneFile};

#[test]
fn tool_down_round_trip_on_every_branch() {
    let f = SceneFile::default_scene().unwrap();
    let mut rng = ChaCha8Rng::seed_from_u64(7);
    let mut branch_count = [0usize; 4];
    for setup in &f.setups {
        let r = Robot::new(setup);
        for id in ArmId::ALL {
            let arm = r.arm(id);
            let lim = arm.limits;
            let mut n = 0;
            while n < 400 {
                let mut q = [0.0; 5];
                for i in 0..5 {
                    q[i] = rng.random_range(lim.min[i]..=lim.max[i]);
                }
                // Tool down: θ3_dh = θ2_dh + π/2.
                q[2] = q[1] + arm.offsets[1] + std::f64::consts::FRAC_PI_2 - arm.offsets[2];
                if q[2] < lim.min[2] || q[2] > lim.max[2] {
                    continue;
                }
                n += 1;
                let target = arm.tool_pose(&q).pos;
                let sols = arm.ik_tool_down_all(&target, &q, q[4]).unwrap();
                let mut found_original = false;
                for (k, b) in sols.branches.iter().enumerate() {
                    let Some(b) = b else { continue };
                    branch_count[k] += 1;
                    let tool = arm.tool_pose(&b.q);
                    assert!(
                        (tool.pos - target).norm() < 1e-9,
                        "branch {k}: {:e}",
                        (tool.pos - target).norm()
                    );
                    // Every branch is tool down: z6 along +z0.
                    assert!((tool.axis(2) - arm.base.axis(2)).norm() < 1e-9);
                    let dq: f64 = (0..4).map(|i| (b.q[i] - q[i]).abs()).sum();
                    found_original |= dq < 1e-7;
                }
                assert!(
                    found_original,
                    "the original joints are among the branches: {q:?} {sols:?}"
                );
                // The chosen solution is within limits and nearest the seed: here, q itself.
                let best = arm.ik_tool_down(&target, &q).unwrap();
                assert!((0..4).all(|i| (best[i] - q[i]).abs() < 1e-7));
            }
        }
    }
    assert!(
        branch_count.iter().all(|&c| c > 0),
        "all four branches exercised: {branch_count:?}"
    );
}

#[test]
fn numerical_ik_reaches_random_targets() {
    let f = SceneFile::default_scene().unwrap();
    let mut rng = ChaCha8Rng::seed_from_u64(11);
    for setup in &f.setups {
        let r = Robot::new(setup);
        for id in ArmId::ALL {
            let arm = r.arm(id);
            let lim = arm.limits;
            for _ in 0..100 {
                let mut q = [0.0; 5];
                for i in 0..5 {
                    q[i] = rng.random_range(lim.min[i]..=lim.max[i]);
                }
                let target = arm.tool_pose(&q).pos;
                let mut seed = q;
                for (i, s) in seed.iter_mut().enumerate().take(4) {
                    *s = (*s + rng.random_range(-0.15..0.15)).clamp(lim.min[i], lim.max[i]);
                }
                let sol = arm
                    .ik_position(&target, &seed, &NumericIkOptions::default())
                    .unwrap();
                assert!((arm.tool_pose(&sol).pos - target).norm() < 1e-9);
                assert!(lim.contains(&sol));
            }
        }
    }
}

#[test]
fn typed_errors() {
    let f = SceneFile::default_scene().unwrap();
    let r = Robot::new(f.setup("canonical").unwrap());
    let arm = r.arm(ArmId::Gripper);
    let seed = [0.0; 5];
    // Far away: unreachable for both solvers.
    let far = Vector3::new(5.0, 0.0, 0.0);
    assert!(matches!(
        arm.ik_tool_down(&far, &seed),
        Err(Error::Unreachable {
            arm: ArmId::Gripper,
            ..
        })
    ));
    assert!(matches!(
        arm.ik_position(&far, &seed, &NumericIkOptions::default()),
        Err(Error::Unreachable { .. })
    ));
    // Reachable by the geometry but only with d beyond its limit (0.25 m): tool tip 0.6 m
    // below the free-handoff grasp height.
    let base = arm.base.pos;
    let low = Vector3::new(base.x + 0.4, base.y, 0.1 - 0.6);
    match arm.ik_tool_down(&low, &seed) {
        Err(Error::OutsideLimits {
            branches, joint, ..
        }) => {
            assert!(branches > 0);
            assert!(joint < 4);
        }
        other => panic!("{other:?}"),
    }
    // A numerical IK that cannot get there within its iteration budget.
    let opts = NumericIkOptions {
        max_iterations: 2,
        ..NumericIkOptions::default()
    };
    let target = arm.tool_pose(&[1.0, 0.5, 1.0, 0.1, 0.0]).pos;
    match arm.ik_position(&target, &[-1.0, -0.5, -1.0, -0.1, 0.0], &opts) {
        Err(Error::NotConverged {
            residual,
            iterations: 2,
            ..
        }) => assert!(residual > 1e-6),
        other => panic!("{other:?}"),
    }
}

#[test]
fn scenario_expected_goals_are_reproduced() {
    let f = SceneFile::default_scene().unwrap();
    let mut checked = 0;
    for sc in &f.scenarios {
        let ScenarioGoal::Handoff { jaw, expected } = sc.goal else {
            continue;
        };
        let setup = f.setup(&sc.setup).unwrap();
        let r = Robot::new(setup);
        let needle = NeedleModel::new(&setup.needle);
        let placement = needle.initial_placement();
        assert_eq!(placement.holder, sc.moving_arm.other());
        let goals =
            handoff_goals(&r, &needle, &placement, &sc.static_joints, &sc.start, jaw).unwrap();
        let want = expected.unwrap();
        for i in 0..5 {
            assert!(
                (goals.grasp[i] - want[i]).abs() < 1e-4,
                "{}: joint {i}: {} vs {}",
                sc.name,
                goals.grasp[i],
                want[i]
            );
        }
        // The grasp passes the success check; the pre-grasp is 10 mm above.
        let chk = check_success(&r, &needle, &placement, &sc.static_joints, &goals.grasp);
        assert!(chk.success && chk.position_error_mm < 1e-6, "{chk:?}");
        let pre = r.arm(sc.moving_arm).tool_pose(&goals.pregrasp).pos;
        assert!(((pre - goals.target.point).norm() - setup.handoff.pregrasp_offset).abs() < 1e-9);
        assert!(pre.z > goals.target.point.z);
        checked += 1;
    }
    assert_eq!(checked, 3);
}
