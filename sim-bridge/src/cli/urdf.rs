//! `sim-bridge urdf --setup NAME [--out FILE]`: the URDF of a setup (see `sim_bridge::urdf`),
//! to view the robot and a recording in RViz or Foxglove. Without `--out` the XML goes to
//! stdout and the JSON summary is not printed.
use std::path::PathBuf;

use anyhow::{Context, Result};
use clap::Args;
use serde_json::{Value, json};
use sim_bridge::hash::robot_hash_hex;
use sim_bridge::urdf::UrdfModel;

use super::Common;

/// Arguments of `urdf`.
#[derive(Debug, Args)]
pub struct UrdfArgs {
    /// Shared flags (`--setup` picks the robot).
    #[command(flatten)]
    pub common: Common,
    /// Write the URDF here (default: stdout).
    #[arg(long, value_name = "FILE")]
    pub out: Option<PathBuf>,
}

/// Run `urdf`.
pub fn run(a: &UrdfArgs) -> Result<Value> {
    let (_, setup) = a.common.load()?;
    let model = UrdfModel::of(&setup);
    let xml = model.to_xml();
    match &a.out {
        Some(p) => {
            std::fs::write(p, &xml).with_context(|| format!("writing {}", p.display()))?;
            Ok(json!({
                "ok": true,
                "out": p.display().to_string(),
                "setup": setup.name,
                "robot_hash": robot_hash_hex(&setup),
                "links": model.links.len(),
                "joints": model.joints.len(),
            }))
        }
        None => {
            print!("{xml}");
            Ok(Value::Null)
        }
    }
}
