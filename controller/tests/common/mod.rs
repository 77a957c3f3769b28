//! Shared set-up for the in-process controller tests: the canonical setup, a core on the
//! free_handoff start, and paths built like the planner builds them.
#![allow(dead_code, clippy::unwrap_used, clippy::expect_used)]

use controller::core::{ControllerCore, CoreConfig, ResetTarget, tracking_tolerance};
use controller::executor::{Program, Timing};
use shm_types::{ArmMask, Path, PathBuilder, Text, validate_path};
use sim_bridge::collision::World;
use sim_bridge::handoff::handoff_goals;
use sim_bridge::metric::joint_limits;
use sim_bridge::plant::{Joints2, KinematicPlant, KinematicPlantConfig};
use sim_bridge::{ArmId, Robot, SceneFile};

#[derive(Debug)]
pub struct Rig {
    pub scene: SceneFile,
    pub robot: Robot,
    pub world: World,
    pub start: Joints2,
}

pub fn rig() -> Rig {
    let scene = SceneFile::default_scene().unwrap();
    let setup = scene.setup("canonical").unwrap().clone();
    let sc = scene.scenario("free_handoff").unwrap();
    let world = World::new(&setup, &sc.obstacles);
    Rig {
        robot: Robot::new(&setup),
        start: sc.start_joints(),
        world,
        scene,
    }
}

pub fn core(r: &Rig, plant_cfg: KinematicPlantConfig) -> ControllerCore {
    let limits = joint_limits(&r.robot.setup);
    let cfg = CoreConfig {
        limits,
        tracking_tol: tracking_tolerance(&limits, plant_cfg.lag_s, plant_cfg.noise_std),
        jaw_hold: r.robot.setup.jaw.hold,
    };
    let plant = KinematicPlant::new(&r.robot, r.start, ArmId::Needle, plant_cfg);
    let resets: Vec<ResetTarget> = r
        .scene
        .scenarios
        .iter()
        .filter(|s| s.setup == "canonical")
        .map(|s| ResetTarget {
            name: Text::from_str_truncated(&s.name),
            start: s.start_joints(),
        })
        .collect();
    ControllerCore::new(cfg, plant, &resets)
}

/// A path under construction (the wire contract's builder) and its timing.
#[derive(Debug)]
pub struct TestPath {
    pub path: Path,
}

impl TestPath {
    pub fn program(&self, r: &Rig, start: &Joints2) -> Box<Program> {
        let vp = validate_path(&self.path, None).unwrap();
        let setup = &r.robot.setup;
        let timing = Timing::uniform(
            joint_limits(setup),
            setup.corridor.joint_weights,
            setup.corridor.delta,
        );
        Program::new(&self.path, &vp, &timing, start).unwrap()
    }
}

/// A one-arm move through `waypoints`.
pub fn single_move(path_id: u64, arms: ArmMask, waypoints: &[Vec<f64>]) -> TestPath {
    let mut b = PathBuilder::new(path_id, 100 + path_id, "free_handoff");
    b.moves(arms, waypoints.iter().map(|w| w.as_slice()), 0)
        .unwrap();
    TestPath { path: b.build() }
}

/// The handoff from the free_handoff start: gripper to pre-grasp (opening its jaw), final
/// approach, close, needle arm releases, gripper retracts.
pub fn handoff_path(r: &Rig, path_id: u64) -> TestPath {
    let needle = sim_bridge::needle::NeedleModel::new(&r.robot.setup.needle);
    let placement = needle.initial_placement();
    let jaw = r.robot.setup.jaw;
    let g = handoff_goals(
        &r.robot,
        &needle,
        &placement,
        &r.start[0],
        &r.start[1],
        jaw.hold,
    )
    .unwrap();
    let s = r.start[1];
    let mut mid = s;
    for j in 0..4 {
        mid[j] = 0.5 * (s[j] + g.pregrasp[j]);
    }
    mid[4] = jaw.open;
    let mut pre = g.pregrasp;
    pre[4] = jaw.open;
    let mut grasp = g.grasp;
    grasp[4] = jaw.open;
    let mut retract = g.grasp;
    retract[4] = jaw.hold;
    // Swing away about the base axis: straight up would drag the needle into the
    // needle arm's open jaw.
    retract[0] -= 0.15;
    let mut at_grasp = g.grasp;
    at_grasp[4] = jaw.hold;
    use shm_types::msg::path::{CONTACT_HOLDER_JAW_NEEDLE as H, CONTACT_RECEIVER_JAW_NEEDLE as R};
    let mut b = PathBuilder::new(path_id, 100 + path_id, "free_handoff");
    b.moves(ArmMask::GRIPPER, [&s[..], &mid[..], &pre[..]], 0)
        .and_then(|b| b.moves(ArmMask::GRIPPER, [&pre[..], &grasp[..]], R))
        .and_then(|b| b.jaw(ArmId::Gripper, jaw.hold, jaw.dwell_after_close, R | H))
        .and_then(|b| b.jaw(ArmId::Needle, jaw.open, 0.0, R | H))
        .and_then(|b| b.moves(ArmMask::GRIPPER, [&at_grasp[..], &retract[..]], R | H))
        .unwrap();
    TestPath { path: b.build() }
}
