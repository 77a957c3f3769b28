//! Scenarios and obstacles: what the robot-description hash does *not* cover.

use crate::ids::ArmId;

/// A spherical obstacle (world frame, m).
#[derive(Debug, Clone, PartialEq)]
pub struct Sphere {
    /// Name used in collision reports (`gripper_arm.shaft hits sphere s1`).
    pub name: String,
    /// Centre in the world.
    pub center: [f64; 3],
    /// Radius before the needle-margin inflation.
    pub radius: f64,
}

/// The obstacles of one scenario.
#[derive(Debug, Clone, PartialEq)]
pub struct Obstacles {
    /// Height of the floor/table plane (world z).
    pub floor_z: f64,
    /// Every sphere is inflated by this margin in collision checks (m).
    pub needle_margin: f64,
    /// Spherical obstacles.
    pub spheres: Vec<Sphere>,
}

impl Obstacles {
    /// Only a floor at `floor_z`, no margin, no spheres.
    pub fn floor_only(floor_z: f64) -> Obstacles {
        Obstacles {
            floor_z,
            needle_margin: 0.0,
            spheres: Vec::new(),
        }
    }
}

/// The goal of a scenario.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum ScenarioGoal {
    /// A joint vector `[t1, t2, t3, d, jaw]` for the moving arm.
    Joints([f64; 5]),
    /// The needle handoff: the moving arm grasps the needle at the handoff grasp point, with
    /// the jaw at `jaw`. `expected` is the file's cross-check of the tool-down IK result.
    Handoff {
        /// Jaw angle at the goal (the hold value).
        jaw: f64,
        /// Expected goal joints, if the file gives them.
        expected: Option<[f64; 5]>,
    },
}

/// One planning scenario.
#[derive(Debug, Clone, PartialEq)]
pub struct Scenario {
    /// Scenario name.
    pub name: String,
    /// Name of the setup it runs on.
    pub setup: String,
    /// The arm that moves; the other stays at `static_joints`.
    pub moving_arm: ArmId,
    /// Joints of the static arm.
    pub static_joints: [f64; 5],
    /// Start joints of the moving arm.
    pub start: [f64; 5],
    /// The goal.
    pub goal: ScenarioGoal,
    /// Whether the straight joint-space path from start to goal is expected to collide.
    pub expect_blocked: bool,
    /// Floor, margin and spheres.
    pub obstacles: Obstacles,
}

impl Scenario {
    /// Joints of both arms at the start, indexed by [`ArmId::index`].
    pub fn start_joints(&self) -> [[f64; 5]; 2] {
        let mut q = [[0.0; 5]; 2];
        q[self.moving_arm.index()] = self.start;
        q[self.moving_arm.other().index()] = self.static_joints;
        q
    }
}
