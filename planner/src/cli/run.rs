//! `planner run [--scene FILE] [--setup NAME] [--config FILE] [--fixed-handoff]`: the daemon.
use std::path::PathBuf;

use anyhow::Context;
use clap::Args;
use planner::daemon::{DaemonSetup, resolve_setup, run as run_daemon};
use planner::daemon_config::PlannerConfig;
use shm_types::cli::CommonArgs;
use sim_bridge::SceneFile;

/// Arguments of `planner run`.
#[derive(Debug, Args)]
pub struct RunArgs {
    /// The scene file (default: the config's, else the embedded default scene).
    #[arg(long)]
    pub scene: Option<PathBuf>,
    /// The setup (default: the config's, else the default scenario's setup).
    #[arg(long)]
    pub setup: Option<String>,
    /// A TOML config file (see docs/planner.md); flags override it.
    #[arg(long)]
    pub config: Option<PathBuf>,
    /// Keep the scenario's handoff pose (candidate 0) for every handoff.
    #[arg(long)]
    pub fixed_handoff: bool,
    /// Heartbeat rate in Hz (default 20).
    #[arg(long)]
    pub heartbeat_hz: Option<u32>,
    /// The shared flags.
    #[command(flatten)]
    pub common: CommonArgs,
}

/// Runs the daemon until SIGINT/SIGTERM.
pub fn run(a: &RunArgs) -> anyhow::Result<()> {
    let mut cfg = match &a.config {
        Some(p) => PlannerConfig::from_path(p)?,
        None => PlannerConfig::default(),
    };
    // Flags override the file.
    if a.scene.is_some() {
        cfg.scene.clone_from(&a.scene);
    }
    if a.setup.is_some() {
        cfg.setup.clone_from(&a.setup);
    }
    if a.fixed_handoff {
        cfg.handoff.fixed = true;
    }
    if let Some(hz) = a.heartbeat_hz {
        cfg.heartbeat_hz = hz;
    }
    let mut common = a.common.clone();
    if common.log_format == shm_types::cli::LogFormat::Text {
        common.log_format = cfg.log_format;
    }
    common.init_tracing();
    cfg.validate()?;
    shm_types::shutdown::install().context("installing the SIGINT/SIGTERM handler")?;
    let scene = match &cfg.scene {
        Some(p) => SceneFile::from_path(p).with_context(|| format!("scene {}", p.display()))?,
        None => SceneFile::default_scene()?,
    };
    let setup = resolve_setup(&scene, cfg.setup.as_deref())?;
    let report = run_daemon(DaemonSetup {
        instance: common.instance()?,
        scene,
        setup,
        config: cfg,
        max_requests: None,
    })?;
    if common.json {
        shm_types::cli::print_json(&serde_json::json!({
            "served": report.served,
            "paths": report.paths,
        }));
    }
    Ok(())
}
