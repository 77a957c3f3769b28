//! `sim-bridge fk`: frames 0..6 in the world, the tool tip and the capsules of one arm.

use anyhow::Result;
use clap::Args;
use serde_json::{Value, json};

use sim_bridge::hash::robot_hash_hex;
use sim_bridge::{Link, Robot};

use super::{Common, capsule_json, parse_arm, parse_q, pose_json};

/// Arguments of `fk`.
#[derive(Debug, Args)]
pub struct FkArgs {
    /// Shared flags.
    #[command(flatten)]
    pub common: Common,
    /// Arm name (`needle_arm` or `gripper_arm`).
    #[arg(long, value_name = "NAME")]
    pub arm: String,
    /// Joints `t1,t2,t3,d[,jaw]` (rad, m; jaw defaults to 0).
    #[arg(long, value_name = "Q", allow_hyphen_values = true)]
    pub q: String,
}

/// Run `fk`.
pub fn run(a: &FkArgs) -> Result<Value> {
    let (_, setup) = a.common.load()?;
    let arm = parse_arm(&a.arm)?;
    let q = parse_q(&a.q, 0.0)?;
    let robot = Robot::new(&setup);
    let k = robot.arm(arm);
    let fr = k.frames(&q);
    let g = k.geometry_from_frames(&fr, q[4], 0.0);
    let within = k.limits.contains(&q);
    Ok(json!({
        "setup": setup.name,
        "robot_hash": robot_hash_hex(&setup),
        "arm": arm.name(),
        "q": q,
        "within_limits": within,
        "frames": fr.frames.iter().map(pose_json).collect::<Vec<_>>(),
        "tool_tip": pose_json(&fr.tool),
        "capsules": Link::ALL.iter().map(|l| capsule_json(l.name(), &g.capsules[l.index()])).collect::<Vec<_>>(),
    }))
}
