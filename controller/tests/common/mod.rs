//! Shared set-up for the in-process controller tests: the canonical setup, a core on the
//! free_handoff start, and paths built like the planner builds them.
#![allow(dead_code, clippy::unwrap_used, clippy::expect_used)]

use controller::core::{ControllerCore, CoreConfig, ResetTarget, tracking_tolerance};
use controller::executor::Program;
use shm_types::{ArmMask, Path, Step, StepKind, Text, validate_path, zeroed};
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

/// A path builder.
#[derive(Debug)]
pub struct PathBuilder {
    pub path: Path,
}

impl PathBuilder {
    pub fn new(path_id: u64) -> Self {
        let mut path: Path = zeroed();
        path.path_id = path_id;
        path.request_id = 100 + path_id;
        path.scenario = Text::from_str_truncated("free_handoff");
        Self { path }
    }

    pub fn moves(mut self, arms: ArmMask, waypoints: &[Vec<f64>], contacts: u32) -> Self {
        let p = &mut self.path;
        let first = p.n_waypoints as usize;
        for (i, w) in waypoints.iter().enumerate() {
            p.waypoints[first + i][..w.len()].copy_from_slice(w);
        }
        p.steps[p.n_steps as usize] = Step {
            kind: StepKind::Move.tag(),
            arm_mask: arms.bits(),
            first: first as u32,
            count: waypoints.len() as u32,
            contacts,
            ..Default::default()
        };
        p.n_steps += 1;
        p.n_waypoints += waypoints.len() as u32;
        self
    }

    pub fn jaw(mut self, arm: ArmId, target: f64, dwell_s: f64, contacts: u32) -> Self {
        let p = &mut self.path;
        p.steps[p.n_steps as usize] = Step {
            kind: StepKind::Jaw.tag(),
            jaw_arm: u32::from(arm.tag()),
            jaw_target: target,
            dwell_s,
            contacts,
            ..Default::default()
        };
        p.n_steps += 1;
        self
    }

    pub fn program(&self, r: &Rig, start: &Joints2) -> Box<Program> {
        let vp = validate_path(&self.path, None).unwrap();
        Program::new(&self.path, &vp, &joint_limits(&r.robot.setup), start).unwrap()
    }
}

/// The handoff from the free_handoff start: gripper to pre-grasp (opening its jaw), final
/// approach, close, needle arm releases, gripper retracts.
pub fn handoff_path(r: &Rig, path_id: u64) -> PathBuilder {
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
    PathBuilder::new(path_id)
        .moves(
            ArmMask::GRIPPER,
            &[s.to_vec(), mid.to_vec(), pre.to_vec()],
            0,
        )
        .moves(ArmMask::GRIPPER, &[pre.to_vec(), grasp.to_vec()], R)
        .jaw(ArmId::Gripper, jaw.hold, jaw.dwell_after_close, R | H)
        .jaw(ArmId::Needle, jaw.open, 0.0, R | H)
        .moves(
            ArmMask::GRIPPER,
            &[at_grasp.to_vec(), retract.to_vec()],
            R | H,
        )
}
