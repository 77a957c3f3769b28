//! `sim-bridge ik`: tool-tip position to joints (all tool-down branches, or numerical).

use anyhow::Result;
use clap::Args;
use nalgebra::Vector3;
use serde_json::{Value, json};

use sim_bridge::ik::NumericIkOptions;
use sim_bridge::{Error, Robot};

use super::{Common, parse_arm, parse_list, parse_q};

/// Arguments of `ik`.
#[derive(Debug, Args)]
pub struct IkArgs {
    /// Shared flags.
    #[command(flatten)]
    pub common: Common,
    /// Arm name (`needle_arm` or `gripper_arm`).
    #[arg(long, value_name = "NAME")]
    pub arm: String,
    /// Tool-tip target `x,y,z` in the world (m).
    #[arg(long, value_name = "XYZ", allow_hyphen_values = true)]
    pub xyz: String,
    /// Seed joints `t1,t2,t3,d[,jaw]`: the branch nearest it is chosen. Default: zeros
    /// clamped into the limits.
    #[arg(long, value_name = "Q", allow_hyphen_values = true)]
    pub q: Option<String>,
    /// Numerical (damped least squares) IK without the tool-down constraint.
    #[arg(long)]
    pub any_orientation: bool,
}

fn error_kind(e: &Error) -> &'static str {
    match e {
        Error::Unreachable { .. } => "unreachable",
        Error::OutsideLimits { .. } => "outside_limits",
        Error::NotConverged { .. } => "not_converged",
        _ => "error",
    }
}

/// Run `ik`. IK failures are results (`"ok": false` with the reason), not CLI errors.
pub fn run(a: &IkArgs) -> Result<Value> {
    let (_, setup) = a.common.load()?;
    let arm = parse_arm(&a.arm)?;
    let robot = Robot::new(&setup);
    let k = robot.arm(arm);
    let xyz = parse_list(&a.xyz, 3, None)?;
    let target = Vector3::new(xyz[0], xyz[1], xyz[2]);
    let seed = match &a.q {
        Some(s) => parse_q(s, 0.0)?,
        None => core::array::from_fn(|i| 0.0f64.clamp(k.limits.min[i], k.limits.max[i])),
    };
    let mode = if a.any_orientation {
        "numerical"
    } else {
        "tool_down"
    };
    let (chosen, branches) = if a.any_orientation {
        (
            k.ik_position(&target, &seed, &NumericIkOptions::default()),
            Vec::new(),
        )
    } else {
        let all = k.ik_tool_down_all(&target, &seed, seed[4]);
        let branches = match &all {
            Ok(s) => s
                .iter()
                .map(|b| json!({ "q": b.q, "reach": b.reach, "elbow": b.elbow, "within_limits": b.within_limits }))
                .collect(),
            Err(_) => Vec::new(),
        };
        (k.ik_tool_down(&target, &seed), branches)
    };
    Ok(match chosen {
        Ok(q) => {
            let reached = k.tool_pose(&q).pos;
            json!({
                "ok": true, "setup": setup.name, "arm": arm.name(), "mode": mode,
                "target": xyz, "q": q, "residual_m": (reached - target).norm(), "branches": branches,
            })
        }
        Err(e) => json!({
            "ok": false, "setup": setup.name, "arm": arm.name(), "mode": mode,
            "target": xyz, "error_kind": error_kind(&e), "error": e.to_string(), "branches": branches,
        }),
    })
}
