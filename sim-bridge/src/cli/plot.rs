//! `sim-bridge plot FILE --out DIR`: SVG plots of a recording (see `sim_bridge::plot`).
//!
//! The setup is the one whose robot hash the recorded paths carry, else the recording's
//! `setup` metadata, else `--setup` (or the scene's default); the scenario is the paths'.
use std::path::PathBuf;

use anyhow::Result;
use clap::Args;
use serde_json::{Value, json};
use sim_bridge::plot::{PlotWorld, write_plots};
use sim_bridge::recording::Recording;

use super::Common;

/// Arguments of `plot`.
#[derive(Debug, Args)]
pub struct PlotArgs {
    /// Shared flags (`--scene` for recordings of another scene file).
    #[command(flatten)]
    pub common: Common,
    /// The MCAP recording.
    #[arg(value_name = "FILE")]
    pub file: PathBuf,
    /// The directory for the SVG files.
    #[arg(long, value_name = "DIR")]
    pub out: PathBuf,
}

/// Run `plot`.
pub fn run(a: &PlotArgs) -> Result<Value> {
    let (scene, fallback) = a.common.load()?;
    let rec = Recording::read(&a.file)?;
    let world = PlotWorld::for_recording(&rec, &scene, &fallback);
    let report = write_plots(&rec, &world, &a.out)?;
    Ok(json!({
        "ok": true,
        "file": a.file.display().to_string(),
        "setup": world.setup.name,
        "scenario": world.scenario.as_ref().map(|s| s.name.clone()),
        "states": report.states,
        "handoff_s": report.handoff_s,
        "files": report.files.iter().map(|f| f.display().to_string()).collect::<Vec<_>>(),
    }))
}
