//! `PlanRequest`: a client asks the planner for a motion.

use iceoryx2::prelude::ZeroCopySend;

use crate::check::{self, wire_enum};
use crate::error::{Result, ShmError};
use crate::field::{Field, Text};
use crate::header::Header;
use crate::ids::{ArmId, ArmJoints, ArmMask, N_ARMS, RobotLimits};
use crate::msg::{Qos, message};

/// The longest planning wall-clock cap a request may ask for, in ms.
pub const MAX_WALL_MS: u32 = 600_000;
/// Flag bit: solve a Cartesian goal with the numerical IK, without the tool-down constraint.
pub const FLAG_ANY_ORIENTATION: u32 = 1;
/// Flag bit: for a handoff, keep candidate 0 (the scenario's static joints) as the pose.
pub const FLAG_FIXED_HANDOFF: u32 = 2;
const KNOWN_FLAGS: u32 = FLAG_ANY_ORIENTATION | FLAG_FIXED_HANDOFF;

wire_enum! {
    /// What the client asks for.
    TaskKind {
        /// Move the arms of `arm_mask` to `joint_goal`.
        JointGoal = 1,
        /// Move the single arm of `arm_mask` so its tool tip reaches `tip_goal`.
        TipGoal = 2,
        /// The needle handoff from the arm that holds the needle to the other one.
        Handoff = 3,
        /// Move both arms to the scenario's start.
        ScenarioStart = 4,
    }
}

/// The planning budget. Zero in a field means "the planner's default".
#[repr(C)]
#[derive(Debug, Clone, Copy, Default, PartialEq, ZeroCopySend)]
pub struct Budget {
    /// Iteration budget (deterministic).
    pub iterations: u64,
    /// Validity-check budget (deterministic).
    pub checks: u64,
    /// Wall-clock cap in ms; a run cut short by it says so.
    pub wall_ms: u32,
    /// Padding, kept zero.
    pub reserved: u32,
}

/// A request to the planner.
#[repr(C)]
#[derive(Debug, Clone, Copy, ZeroCopySend)]
#[type_name("davinci.PlanRequest.v1")]
pub struct PlanRequest {
    /// Sender header.
    pub header: Header,
    /// The client's id for this request; echoed in the result, path and events.
    pub request_id: u64,
    /// The client, so that several clients can share the result service.
    pub client_id: u64,
    /// The planner's random seed.
    pub seed: u64,
    /// The budget.
    pub budget: Budget,
    /// A [`TaskKind`] tag.
    pub task: u32,
    /// Arms the task moves (joint goal) or the arm (tip goal); bit i = arm tag i.
    pub arm_mask: u32,
    /// `FLAG_*` bits.
    pub flags: u32,
    /// Padding, kept zero.
    pub reserved: u32,
    /// The scenario the task belongs to (its setup must match the planner's).
    pub scenario: Text<32>,
    /// Joint goals per arm; only the arms in `arm_mask` are read.
    pub joint_goal: [ArmJoints; N_ARMS],
    /// Tool-tip goal in the world frame, in m.
    pub tip_goal: [f64; 3],
}

message!(
    PlanRequest,
    "planner/request",
    Qos {
        history: 0,
        max_subscriber_buffer: 64,
        max_borrowed: 2,
        max_publishers: 8,
        max_subscribers: 4,
        max_nodes: 24,
    }
);

/// The task of a validated request.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum PlanTask {
    /// Move `arms` to `goal` (only the masked arms' rows are meaningful).
    JointGoal {
        /// The arms to move.
        arms: ArmMask,
        /// The goal per arm.
        goal: [ArmJoints; N_ARMS],
    },
    /// Move `arm`'s tool tip to `xyz`.
    TipGoal {
        /// The arm.
        arm: ArmId,
        /// The target in the world frame.
        xyz: [f64; 3],
        /// Solve without the tool-down constraint.
        any_orientation: bool,
    },
    /// The needle handoff.
    Handoff {
        /// Keep the scenario's handoff pose instead of optimizing it.
        fixed_pose: bool,
    },
    /// Both arms to the scenario's start.
    ScenarioStart,
}

/// A request that passed validation, with its tags converted.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ValidPlanRequest<'a> {
    /// The request id.
    pub request_id: u64,
    /// The client id.
    pub client_id: u64,
    /// The seed.
    pub seed: u64,
    /// The budget.
    pub budget: Budget,
    /// The scenario name.
    pub scenario: &'a str,
    /// The task.
    pub task: PlanTask,
}

/// Validates a request: tags, flags, the scenario name, finite goals and, with `limits`,
/// joint goals within the robot's limits.
pub fn validate_plan_request<'a>(
    m: &'a PlanRequest,
    limits: Option<&RobotLimits>,
) -> Result<ValidPlanRequest<'a>> {
    let kind = TaskKind::from_tag(Field::new("task"), m.task)?;
    if m.flags & !KNOWN_FLAGS != 0 {
        return Err(ShmError::BadTag {
            field: Field::new("flags"),
            value: u64::from(m.flags),
        });
    }
    if m.budget.wall_ms > MAX_WALL_MS {
        return Err(ShmError::Length {
            field: Field::new("budget.wall_ms"),
            len: u64::from(m.budget.wall_ms),
            max: u64::from(MAX_WALL_MS),
        });
    }
    let scenario = check::text(Field::new("scenario"), &m.scenario)?;
    if scenario.is_empty() {
        return Err(ShmError::Invalid {
            field: Field::new("scenario"),
            reason: "is empty",
        });
    }
    let task = match kind {
        TaskKind::JointGoal => {
            let arms = ArmMask::from_bits(Field::new("arm_mask"), m.arm_mask)?;
            for arm in arms.arms() {
                let field = Field::at("joint_goal[][]", [u32::from(arm.tag()), 0, 0]);
                check::all_finite(field, &m.joint_goal[arm.index()], 1)?;
                if let Some(l) = limits {
                    l.check_arm(arm, &m.joint_goal[arm.index()], field, 1)?;
                }
            }
            PlanTask::JointGoal {
                arms,
                goal: m.joint_goal,
            }
        }
        TaskKind::TipGoal => {
            let mask = ArmMask::from_bits(Field::new("arm_mask"), m.arm_mask)?;
            let arm = match mask.arms().next() {
                Some(a) if mask.count() == 1 => a,
                _ => {
                    return Err(ShmError::Invalid {
                        field: Field::new("arm_mask"),
                        reason: "a tool-tip goal names exactly one arm",
                    });
                }
            };
            check::all_finite(Field::at("tip_goal[]", [0; 3]), &m.tip_goal, 0)?;
            PlanTask::TipGoal {
                arm,
                xyz: m.tip_goal,
                any_orientation: m.flags & FLAG_ANY_ORIENTATION != 0,
            }
        }
        TaskKind::Handoff => PlanTask::Handoff {
            fixed_pose: m.flags & FLAG_FIXED_HANDOFF != 0,
        },
        TaskKind::ScenarioStart => PlanTask::ScenarioStart,
    };
    Ok(ValidPlanRequest {
        request_id: m.request_id,
        client_id: m.client_id,
        seed: m.seed,
        budget: m.budget,
        scenario,
        task,
    })
}
