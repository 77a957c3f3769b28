//! Command-line interface: shared flags and the subcommand enum.

mod check;
mod export;
mod fk;
mod ik;
mod plot;
mod record;
mod replay;
mod urdf;

use anyhow::{Context, Result, bail};
use clap::{Args, Parser, Subcommand};
use serde_json::{Value, json};

use sim_bridge::fk::{Capsule, Pose};
use sim_bridge::{ArmId, SceneFile, Setup};

/// The sim-bridge world model (queries) and the stack's recordings. Every subcommand prints
/// JSON.
#[derive(Debug, Parser)]
#[command(name = "sim-bridge", version, about)]
pub struct Cli {
    /// The subcommand.
    #[command(subcommand)]
    pub command: Command,
}

/// The subcommands, one file each under `src/cli/`.
#[derive(Debug, Subcommand)]
pub enum Command {
    /// Forward kinematics: all frames, the tool tip and the capsules of one arm.
    Fk(fk::FkArgs),
    /// Inverse kinematics of a tool-tip position (tool-down closed form, or numerical).
    Ik(ik::IkArgs),
    /// Collision check of both arms in a scenario's scene, with a report.
    Check(check::CheckArgs),
    /// Record a running stack's state, events, paths and loop statistics to MCAP.
    Record(record::RecordArgs),
    /// Republish a recording onto an instance (its own by default).
    Replay(replay::ReplayArgs),
    /// Export a recording as one CSV per channel.
    Export(export::ExportArgs),
    /// SVG plots of a recording: joints against limits, jaws, tool paths, the handoff.
    Plot(plot::PlotArgs),
    /// A URDF of the loaded setup, for RViz and Foxglove.
    Urdf(urdf::UrdfArgs),
}

impl Command {
    /// The flags every subcommand shares.
    pub fn common(&self) -> &Common {
        match self {
            Command::Fk(a) => &a.common,
            Command::Ik(a) => &a.common,
            Command::Check(a) => &a.common,
            Command::Record(a) => &a.common,
            Command::Replay(a) => &a.common,
            Command::Export(a) => &a.common,
            Command::Plot(a) => &a.common,
            Command::Urdf(a) => &a.common,
        }
    }
}

/// Flags shared by every subcommand.
#[derive(Debug, Args)]
pub struct Common {
    /// Scene file (TOML). Default: the shipped scene, embedded in the binary.
    #[arg(long, value_name = "FILE")]
    pub scene: Option<std::path::PathBuf>,
    /// Setup name. Default: the setup of the scene's default scenario.
    #[arg(long, value_name = "NAME")]
    pub setup: Option<String>,
    /// Print one compact JSON object on the last line of stdout (otherwise pretty JSON).
    #[arg(long)]
    pub json: bool,
}

impl Common {
    /// Load the scene file and pick the setup.
    pub fn load(&self) -> Result<(SceneFile, Setup)> {
        let scene = match &self.scene {
            Some(p) => {
                SceneFile::from_path(p).with_context(|| format!("loading {}", p.display()))?
            }
            None => SceneFile::default_scene().context("loading the shipped default scene")?,
        };
        let setup = match &self.setup {
            Some(name) => scene.setup(name)?.clone(),
            None => scene.default_setup()?.clone(),
        };
        Ok((scene, setup))
    }
}

/// Run a parsed command line.
pub fn run(cli: Cli) -> Result<Value> {
    match cli.command {
        Command::Fk(a) => fk::run(&a),
        Command::Ik(a) => ik::run(&a),
        Command::Check(a) => check::run(&a),
        Command::Record(a) => record::run(&a),
        Command::Replay(a) => replay::run(&a),
        Command::Export(a) => export::run(&a),
        Command::Plot(a) => plot::run(&a),
        Command::Urdf(a) => urdf::run(&a),
    }
}

/// Print the result: pretty, or one line with `--json`.
pub fn print(v: &Value, json: bool) {
    if json {
        println!("{v}");
    } else {
        println!(
            "{}",
            serde_json::to_string_pretty(v).unwrap_or_else(|_| v.to_string())
        );
    }
}

/// Parse an arm name.
pub fn parse_arm(s: &str) -> Result<ArmId> {
    ArmId::from_name(s)
        .ok_or_else(|| anyhow::anyhow!("unknown arm `{s}` (expected needle_arm or gripper_arm)"))
}

/// Parse `a,b,c,...` into exactly `n` numbers, or `n - 1` numbers with `fill` appended
/// (joint vectors may omit the jaw).
pub fn parse_list(s: &str, n: usize, fill: Option<f64>) -> Result<Vec<f64>> {
    let mut v = s
        .split(',')
        .map(|x| {
            x.trim()
                .parse::<f64>()
                .with_context(|| format!("`{x}` is not a number"))
        })
        .collect::<Result<Vec<_>>>()?;
    if let (Some(f), true) = (fill, v.len() + 1 == n) {
        v.push(f);
    }
    if v.len() != n {
        bail!("expected {n} comma-separated numbers, got {}", v.len());
    }
    if let Some(x) = v.iter().find(|x| !x.is_finite()) {
        bail!("{x} is not a finite number");
    }
    Ok(v)
}

/// Parse a joint vector `t1,t2,t3,d[,jaw]` (jaw default `jaw`).
pub fn parse_q(s: &str, jaw: f64) -> Result<[f64; 5]> {
    let v = parse_list(s, 5, Some(jaw))?;
    Ok([v[0], v[1], v[2], v[3], v[4]])
}

/// A pose as `{"xyz": [..], "quat_xyzw": [..]}`.
pub fn pose_json(p: &Pose) -> Value {
    json!({ "xyz": [p.pos.x, p.pos.y, p.pos.z], "quat_xyzw": p.quat_xyzw() })
}

/// A capsule as `{"link": .., "a": [..], "b": [..], "radius": ..}`.
pub fn capsule_json(link: &str, c: &Capsule) -> Value {
    json!({ "link": link, "a": [c.a.x, c.a.y, c.a.z], "b": [c.b.x, c.b.y, c.b.z], "radius": c.r })
}
