//! Candidate handoff poses of the holder: the scenario's pose and tool-down poses around it.
//!
//! # Behavior
//! Candidate 0 is the given pose (the scenario's `static_joints`, or the holder's current
//! setpoint when it is not the scenario's static arm). The others move its tool tip on a
//! ring of `ring` points at `ring_radius_m` in the plane normal to the down direction, then
//! `height_m` above and below, each solved with the tool-down IK nearest candidate 0 (the
//! holder's jaw kept). A candidate whose IK fails stays in the table with the reason.

use nalgebra::Vector3;
use sim_bridge::handoff::down_direction;
use sim_bridge::{ArmId, Robot};

use crate::handoff::HandoffConfig;

/// One candidate pose.
#[derive(Debug, Clone, PartialEq)]
pub struct Candidate {
    /// Its index.
    pub index: usize,
    /// The tool tip it aims at (world, m).
    pub tip: [f64; 3],
    /// The holder's joints, or why there are none.
    pub q: Result<[f64; 5], String>,
}

/// The candidates, candidate 0 first.
pub fn candidate_poses(
    robot: &Robot,
    holder: ArmId,
    pose0: &[f64; 5],
    cfg: &HandoffConfig,
) -> Vec<Candidate> {
    let kin = robot.arm(holder);
    let tip0 = kin.tool_pose(pose0).pos;
    let down = down_direction(robot, holder);
    // Two unit vectors spanning the plane normal to `down`.
    let helper = if down.x.abs() < 0.9 {
        Vector3::x()
    } else {
        Vector3::y()
    };
    let e1 = down.cross(&helper).normalize();
    let e2 = down.cross(&e1).normalize();
    let mut tips = vec![tip0];
    for k in 0..cfg.ring {
        let a = core::f64::consts::TAU * k as f64 / cfg.ring as f64;
        tips.push(tip0 + (e1 * a.cos() + e2 * a.sin()) * cfg.ring_radius_m);
    }
    if cfg.height_m > 0.0 {
        tips.push(tip0 - down * cfg.height_m);
        tips.push(tip0 + down * cfg.height_m);
    }
    tips.iter()
        .enumerate()
        .map(|(i, t)| Candidate {
            index: i,
            tip: [t.x, t.y, t.z],
            q: if i == 0 {
                Ok(*pose0)
            } else {
                kin.ik_tool_down(t, pose0).map_err(|e| e.to_string())
            },
        })
        .collect()
}
