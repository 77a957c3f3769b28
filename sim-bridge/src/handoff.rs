//! The handoff geometry: grasp point and tangent, pre-grasp and grasp goals, success check.

use nalgebra::Vector3;

use crate::error::Result;
use crate::fk::Pose;
use crate::ids::ArmId;
use crate::needle::{NeedleModel, NeedlePlacement};
use crate::robot::Robot;

/// The needle's grasp point for the receiver, in the world.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct GraspTarget {
    /// Arc point at `handoff.grasp_s`.
    pub point: Vector3<f64>,
    /// Unit needle tangent there (increasing arc fraction).
    pub tangent: Vector3<f64>,
    /// The needle frame in the world.
    pub needle_pose: Pose,
}

/// The receiver's goals, from tool-down IK.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct HandoffGoals {
    /// The arm that takes the needle.
    pub receiver: ArmId,
    /// Pre-grasp joints: `pregrasp_offset` above the grasp point, jaw open.
    pub pregrasp: [f64; 5],
    /// Grasp joints: tool tip at the grasp point, jaw at the requested value.
    pub grasp: [f64; 5],
    /// The grasp target they were computed for.
    pub target: GraspTarget,
}

/// The success check of DESIGN.md §3 and its measured errors.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct HandoffCheck {
    /// Distance from the receiver's jaw centre (tool tip) to the grasp point (mm).
    pub position_error_mm: f64,
    /// Angle between the receiver's tool direction and straight down (deg).
    pub axis_error_deg: f64,
    /// Angle between the needle tangent and the receiver's x6 axis, as lines (deg).
    pub tangent_error_deg: f64,
    /// Whether the position error is within `pos_tol`.
    pub position_ok: bool,
    /// Whether the axis error is within `axis_tol_deg`.
    pub axis_ok: bool,
    /// Whether the tangent error is within `tangent_tol_deg`.
    pub tangent_ok: bool,
    /// Overall: position, plus both angles when the setup checks orientation.
    pub success: bool,
}

/// Where on the arc the receiver grasps: `handoff.grasp_s`, unless the holder itself holds
/// the needle nearer there (after an earlier handoff), in which case the receiver takes the
/// needle back at `needle.hold_s`. Either way the two jaws grasp different thirds of the arc.
pub fn receiver_grasp_s(robot: &Robot, needle: &NeedleModel, placement: &NeedlePlacement) -> f64 {
    let h = &robot.setup.handoff;
    // The holder's jaw centre (its tool-tip frame origin) in the needle frame.
    let jaw = placement.tool_from_needle.inverse().pos;
    let held = (jaw.y.atan2(jaw.x) / needle.desc.arc).clamp(0.0, 1.0);
    let hold_s = needle.desc.hold_s;
    if (held - h.grasp_s).abs() < (held - hold_s).abs() {
        hold_s
    } else {
        h.grasp_s
    }
}

/// The grasp point and tangent from the holder's joints.
pub fn grasp_target(
    robot: &Robot,
    needle: &NeedleModel,
    placement: &NeedlePlacement,
    holder_q: &[f64; 5],
) -> GraspTarget {
    let tool = robot.arm(placement.holder).tool_pose(holder_q);
    let pose = needle.world_pose(placement, &tool);
    let s = receiver_grasp_s(robot, needle, placement);
    GraspTarget {
        point: pose.point(&needle.point_local(s)),
        tangent: pose.vector(&needle.tangent_local(s)),
        needle_pose: pose,
    }
}

/// "Straight down" for an arm: its base's `-z0`, which is what the tool-down IK produces
/// (and world `-z` for the upright bases of `canonical`).
pub fn down_direction(robot: &Robot, arm: ArmId) -> Vector3<f64> {
    -robot.arm(arm).base.axis(2)
}

/// The receiver's pre-grasp and grasp joints for the current needle placement.
///
/// # Behavior
/// The pre-grasp tool tip is `pregrasp_offset` above the grasp point along the receiver's
/// tool axis, solved with tool-down IK nearest `receiver_seed` with the jaw `open`; the
/// grasp is solved nearest the pre-grasp (same branch in practice) with jaw `grasp_jaw`.
///
/// # Returns
/// The IK errors (unreachable, outside limits) of either goal.
pub fn handoff_goals(
    robot: &Robot,
    needle: &NeedleModel,
    placement: &NeedlePlacement,
    holder_q: &[f64; 5],
    receiver_seed: &[f64; 5],
    grasp_jaw: f64,
) -> Result<HandoffGoals> {
    let receiver = placement.holder.other();
    let target = grasp_target(robot, needle, placement, holder_q);
    let arm = robot.arm(receiver);
    let up = -down_direction(robot, receiver);
    let pre_point = target.point + up * robot.setup.handoff.pregrasp_offset;
    let mut seed = *receiver_seed;
    seed[4] = robot.setup.jaw.open;
    let pregrasp = arm.ik_tool_down(&pre_point, &seed)?;
    let mut gseed = pregrasp;
    gseed[4] = grasp_jaw;
    let grasp = arm.ik_tool_down(&target.point, &gseed)?;
    Ok(HandoffGoals {
        receiver,
        pregrasp,
        grasp,
        target,
    })
}

/// Judge a grasp: the receiver's jaw centre against the grasp point, its tool direction
/// against straight down, and the needle tangent against its x6 (DESIGN.md §3 tolerances).
pub fn check_success(
    robot: &Robot,
    needle: &NeedleModel,
    placement: &NeedlePlacement,
    holder_q: &[f64; 5],
    receiver_q: &[f64; 5],
) -> HandoffCheck {
    let receiver = placement.holder.other();
    let target = grasp_target(robot, needle, placement, holder_q);
    let tool = robot.arm(receiver).tool_pose(receiver_q);
    let h = &robot.setup.handoff;
    let position_error = (tool.pos - target.point).norm();
    // The tool body points from o6 to the tool tip: -z6 for the shipped tools.
    let tool_dir = tool.vector(&robot.arm(receiver).tool_axis);
    let down = down_direction(robot, receiver);
    let axis_error_deg = tool_dir.dot(&down).clamp(-1.0, 1.0).acos().to_degrees();
    // The wire crosses the jaws: compare lines, not directions.
    let tangent_error_deg = tool
        .axis(0)
        .dot(&target.tangent)
        .abs()
        .clamp(0.0, 1.0)
        .acos()
        .to_degrees();
    let position_ok = position_error <= h.pos_tol;
    let axis_ok = axis_error_deg <= h.axis_tol_deg;
    let tangent_ok = tangent_error_deg <= h.tangent_tol_deg;
    HandoffCheck {
        position_error_mm: position_error * 1e3,
        axis_error_deg,
        tangent_error_deg,
        position_ok,
        axis_ok,
        tangent_ok,
        success: position_ok && (!h.check_orientation || (axis_ok && tangent_ok)),
    }
}
