//! The kinematic plant: measured follows commanded (with lag and seeded noise), injected
//! faults, and the needle's handover between the jaws.
#![allow(clippy::unwrap_used)]

use sim_bridge::plant::{
    Holder, JointState, KinematicPlant, KinematicPlantConfig, Plant, PlantFault,
};
use sim_bridge::{ArmId, Robot, SceneFile};

fn setup() -> (Robot, SceneFile) {
    let scene = SceneFile::default_scene().unwrap();
    let robot = Robot::new(scene.setup("canonical").unwrap());
    (robot, scene)
}

fn start(scene: &SceneFile) -> [[f64; 5]; 2] {
    scene.scenario("free_handoff").unwrap().start_joints()
}

fn at_rest(p: [[f64; 5]; 2]) -> JointState {
    JointState {
        p,
        ..Default::default()
    }
}

#[test]
fn measured_follows_commanded_exactly_without_lag_or_noise() {
    let (robot, scene) = setup();
    let mut plant = KinematicPlant::new(
        &robot,
        start(&scene),
        ArmId::Needle,
        KinematicPlantConfig::default(),
    );
    let mut sp = at_rest(start(&scene));
    sp.p[1][0] += 0.01;
    sp.v[1][0] = 0.5;
    plant.write(&sp, 1e-3);
    let m = plant.read();
    assert_eq!(m.p, sp.p);
    assert_eq!(m.v, sp.v);
}

#[test]
fn first_order_lag_converges_and_noise_repeats_with_its_seed() {
    let (robot, scene) = setup();
    let cfg = KinematicPlantConfig {
        lag_s: 0.01,
        noise_std: [1e-4; 5],
        noise_seed: 7,
    };
    let mut a = KinematicPlant::new(&robot, start(&scene), ArmId::Needle, cfg);
    let mut b = KinematicPlant::new(&robot, start(&scene), ArmId::Needle, cfg);
    let mut sp = at_rest(start(&scene));
    sp.p[1][0] += 0.1;
    let mut after_one_tau = 0.0;
    for k in 0..100 {
        a.write(&sp, 1e-3);
        b.write(&sp, 1e-3);
        let (ma, mb) = (a.read(), b.read());
        assert_eq!(ma.p, mb.p, "same seed, same noise");
        if k == 9 {
            after_one_tau = a.truth().p[1][0] - start(&scene)[1][0];
        }
    }
    // After one time constant a first-order lag covers 1 - 1/e of the step.
    assert!(
        (after_one_tau / 0.1 - (1.0 - (-1.0f64).exp())).abs() < 1e-9,
        "{after_one_tau}"
    );
    assert!((a.truth().p[1][0] - sp.p[1][0]).abs() < 0.1 * (-10.0f64).exp() + 1e-12);
    let other = KinematicPlantConfig {
        noise_seed: 8,
        ..cfg
    };
    let mut c = KinematicPlant::new(&robot, start(&scene), ArmId::Needle, other);
    c.write(&sp, 1e-3);
    a.reset(start(&scene), ArmId::Needle);
    a.write(&sp, 1e-3);
    assert_ne!(a.read().p, c.read().p, "another seed, other noise");
}

#[test]
fn stuck_joints_freeze_and_encoder_jumps_offset_the_reading() {
    let (robot, scene) = setup();
    let mut plant = KinematicPlant::new(
        &robot,
        start(&scene),
        ArmId::Needle,
        KinematicPlantConfig::default(),
    );
    plant.inject(PlantFault::StuckJoint {
        arm: ArmId::Gripper,
        joint: 1,
    });
    plant.inject(PlantFault::EncoderJump {
        arm: ArmId::Gripper,
        joint: 2,
        offset: 0.05,
    });
    let mut sp = at_rest(start(&scene));
    sp.p[1][1] += 0.2;
    sp.p[1][2] += 0.1;
    plant.write(&sp, 1e-3);
    let m = plant.read();
    assert_eq!(m.p[1][1], start(&scene)[1][1], "stuck");
    assert!(
        (m.p[1][2] - (sp.p[1][2] + 0.05)).abs() < 1e-15,
        "offset reading"
    );
    assert_eq!(plant.truth().p[1][2], sp.p[1][2], "the truth is not offset");
}

/// Drives the receiver onto the grasp, closes its jaw, then opens the holder's jaw.
#[test]
fn the_needle_changes_hands_only_on_a_real_grasp_then_release() {
    let (robot, scene) = setup();
    let sc = scene.scenario("free_handoff").unwrap();
    let mut q = start(&scene);
    let mut plant = KinematicPlant::new(&robot, q, ArmId::Needle, KinematicPlantConfig::default());
    let goals = sim_bridge::handoff::handoff_goals(
        &robot,
        plant.needle_model(),
        plant.placement(),
        &q[0],
        &q[1],
        robot.setup.jaw.hold,
    )
    .unwrap();
    let first =
        sim_bridge::handoff::receiver_grasp_s(&robot, plant.needle_model(), plant.placement());
    assert!((first - robot.setup.handoff.grasp_s).abs() < 1e-12);
    // Closing the receiver's jaw far from the needle changes nothing.
    q[1][4] = robot.setup.jaw.hold;
    plant.write(&at_rest(q), 1e-3);
    assert_eq!(plant.holder(), Holder::Arm(ArmId::Needle));
    // Open, move onto the grasp, close: both hold.
    q[1] = goals.grasp;
    q[1][4] = robot.setup.jaw.open;
    plant.write(&at_rest(q), 1e-3);
    assert_eq!(plant.holder(), Holder::Arm(ArmId::Needle));
    q[1][4] = robot.setup.jaw.hold;
    plant.write(&at_rest(q), 1e-3);
    assert_eq!(
        plant.holder(),
        Holder::Both {
            from: ArmId::Needle,
            to: ArmId::Gripper
        }
    );
    let before = plant.needle_world();
    // The holder releases: the gripper carries the needle, which has not moved.
    q[0][4] = robot.setup.jaw.open;
    plant.write(&at_rest(q), 1e-3);
    assert_eq!(plant.holder(), Holder::Arm(ArmId::Gripper));
    // The way back: the needle arm takes it at the third the gripper does not hold.
    let back =
        sim_bridge::handoff::receiver_grasp_s(&robot, plant.needle_model(), plant.placement());
    assert!((back - robot.setup.needle.hold_s).abs() < 1e-12, "{back}");
    let after = plant.needle_world();
    assert!((before.pos - after.pos).norm() < 1e-12);
    // Retract: the needle goes with the gripper.
    q[1][3] += 0.05;
    plant.write(&at_rest(q), 1e-3);
    assert!((plant.needle_world().pos - after.pos).norm() > 0.01);
    let _ = sc;
}

#[test]
fn a_slipped_needle_fails_the_grasp_and_an_early_release_drops_it() {
    let (robot, scene) = setup();
    let mut q = start(&scene);
    let mut plant = KinematicPlant::new(&robot, q, ArmId::Needle, KinematicPlantConfig::default());
    let goals = sim_bridge::handoff::handoff_goals(
        &robot,
        plant.needle_model(),
        plant.placement(),
        &q[0],
        &q[1],
        0.3,
    )
    .unwrap();
    // 5 mm slip after planning: the planned grasp no longer meets the needle.
    plant.inject(PlantFault::NeedleSlip {
        offset: [0.005, 0.0, 0.0],
    });
    q[1] = goals.grasp;
    q[1][4] = robot.setup.jaw.hold;
    plant.write(&at_rest(q), 1e-3);
    assert_eq!(plant.holder(), Holder::Arm(ArmId::Needle));
    q[0][4] = robot.setup.jaw.open;
    plant.write(&at_rest(q), 1e-3);
    assert_eq!(plant.holder(), Holder::Free, "released with nobody holding");
}
