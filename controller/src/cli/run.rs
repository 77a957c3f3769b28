//! `controller run`: the controller daemon.

use std::path::PathBuf;
use std::time::Duration;

use anyhow::Context;
use controller::config::ControllerConfig;
use controller::daemon::{DaemonConfig, ExitReport};
use controller::rt::RtRequest;
use shm_types::OperatingState;
use shm_types::cli::CommonArgs;
use sim_bridge::SceneFile;
use sim_bridge::plant::KinematicPlantConfig;

/// Exit code: the run ended normally.
pub const EXIT_OK: i32 = 0;
/// Exit code: bad arguments or configuration (clap uses 2 as well).
pub const EXIT_CONFIG: i32 = 2;
/// Exit code: shared memory or iceoryx2 failed at start-up.
pub const EXIT_TRANSPORT: i32 = 3;
/// Exit code: the arms were in `fault` at exit.
pub const EXIT_FAULT: i32 = 4;
/// Exit code: the arms were e-stopped at exit.
pub const EXIT_ESTOP: i32 = 5;
/// Exit code: the arms were in `fault` at exit because the watchdog tripped.
pub const EXIT_WATCHDOG: i32 = 6;

/// Options of `controller run`. Each flag overrides the `--config` file, which overrides the
/// default shown.
#[derive(Debug, clap::Args)]
pub struct Args {
    #[command(flatten)]
    common: CommonArgs,
    /// A TOML config file (see `controller::config`); flags override it.
    #[arg(long)]
    config: Option<PathBuf>,
    /// Scene file [default: the shipped scene with both setups].
    #[arg(long)]
    scene: Option<PathBuf>,
    /// Setup to run [default: canonical].
    #[arg(long)]
    setup: Option<String>,
    /// Scenario whose start the arms take [default: the scene's default for the setup].
    #[arg(long)]
    scenario: Option<String>,
    /// Loop rate in Hz [default: 1000].
    #[arg(long)]
    rate: Option<f64>,
    /// Ask for SCHED_FIFO, mlockall and CPU affinity (each refusal is reported).
    #[arg(long)]
    rt: bool,
    /// SCHED_FIFO priority with --rt [default: 80].
    #[arg(long, value_parser = clap::value_parser!(i32).range(1..=99))]
    rt_priority: Option<i32>,
    /// CPU for the loop with --rt [default: the last one].
    #[arg(long)]
    cpu: Option<usize>,
    /// Plant: first-order lag of measured behind commanded, in s [default: 0].
    #[arg(long)]
    plant_lag: Option<f64>,
    /// Plant: measurement noise standard deviation (rad or m, every joint) [default: 0].
    #[arg(long)]
    plant_noise: Option<f64>,
    /// Plant: noise seed [default: 1].
    #[arg(long)]
    noise_seed: Option<u64>,
    /// Watchdog bound in ms [default: 300].
    #[arg(long)]
    watchdog_ms: Option<u64>,
    /// Stop after this many ticks (benchmarks).
    #[arg(long)]
    max_ticks: Option<u64>,
    /// At exit, write the run summary with the loop's full histograms to this file.
    #[arg(long)]
    stats_json: Option<PathBuf>,
}

fn config(a: &Args) -> anyhow::Result<DaemonConfig> {
    let file = match &a.config {
        Some(p) => ControllerConfig::from_path(p)?,
        None => ControllerConfig::default(),
    };
    let scene_path = a.scene.clone().or(file.scene.clone());
    let scene = match &scene_path {
        Some(p) => {
            SceneFile::from_path(p).with_context(|| format!("scene file {}", p.display()))?
        }
        None => SceneFile::default_scene()?,
    };
    let lag = a.plant_lag.or(file.plant.lag_s).unwrap_or(0.0);
    let noise = a.plant_noise.or(file.plant.noise_std).unwrap_or(0.0);
    if !(lag.is_finite() && (0.0..=1.0).contains(&lag)) {
        anyhow::bail!("--plant-lag {lag} is outside 0..=1 s");
    }
    if !(noise.is_finite() && (0.0..=0.01).contains(&noise)) {
        anyhow::bail!("--plant-noise {noise} is outside 0..=0.01");
    }
    let mut rt = RtRequest {
        priority: a.rt_priority.or(file.rt_priority).unwrap_or(80),
        ..RtRequest::default()
    };
    if let Some(c) = a.cpu.or(file.cpu) {
        rt.cpu = c;
    }
    let want_rt = a.rt || file.rt.unwrap_or(false);
    Ok(DaemonConfig {
        instance: a.common.instance()?,
        scene,
        setup: a
            .setup
            .clone()
            .or(file.setup.clone())
            .unwrap_or_else(|| "canonical".into()),
        scenario: a.scenario.clone().or(file.scenario.clone()),
        rate_hz: a.rate.or(file.rate_hz).unwrap_or(1000.0),
        rt: want_rt.then_some(rt),
        plant: KinematicPlantConfig {
            lag_s: lag,
            noise_std: [noise; 5],
            noise_seed: a.noise_seed.or(file.plant.noise_seed).unwrap_or(1),
        },
        watchdog: Duration::from_millis(a.watchdog_ms.or(file.watchdog_ms).unwrap_or(300)),
        max_ticks: a.max_ticks,
    })
}

fn exit_code(r: &ExitReport) -> i32 {
    // The state at exit decides: a fault that was cleared and recovered from is in the run's
    // report (`watchdog_trips`), not in the exit code.
    match (r.final_mode, r.final_fault) {
        (OperatingState::Fault, Some(controller::core::fault_code::WATCHDOG)) => EXIT_WATCHDOG,
        (OperatingState::Fault, _) => EXIT_FAULT,
        (OperatingState::EStopped, _) => EXIT_ESTOP,
        _ => EXIT_OK,
    }
}

/// Runs the daemon; returns the process exit code.
pub fn run(a: &Args) -> i32 {
    // The file may choose the log format when the flag is left at its default.
    let mut common = a.common.clone();
    if let Some(p) = &a.config
        && let Ok(f) = ControllerConfig::from_path(p)
        && f.log_format.as_deref() == Some("json")
    {
        common.log_format = shm_types::cli::LogFormat::Json;
    }
    common.init_tracing();
    let cfg = match config(a) {
        Ok(c) => c,
        Err(e) => {
            eprintln!("controller run: {e:#}");
            return EXIT_CONFIG;
        }
    };
    if let Err(e) = shm_types::shutdown::install() {
        eprintln!("controller run: installing the signal handler: {e}");
        return EXIT_CONFIG;
    }
    match controller::daemon::run(cfg) {
        Ok(report) => {
            let code = exit_code(&report);
            let summary = serde_json::json!({
                "final_state": format!("{:?}", report.final_mode),
                "exit_code": code,
                "watchdog_trips": report.watchdog_trips,
                "events_dropped": report.events_dropped,
                "rt_refused": report.rt.refusals(),
                "loop": report.totals.as_ref().map(|t| t.report()),
            });
            if let Some(path) = &a.stats_json
                && let Err(e) = std::fs::write(path, format!("{summary}\n"))
            {
                eprintln!("controller run: writing {}: {e}", path.display());
            }
            let mut short = summary.clone();
            if let Some(l) = short.get_mut("loop").and_then(|l| l.as_object_mut()) {
                l.remove("histograms_ns");
            }
            if a.common.json {
                shm_types::cli::print_json(&short);
            } else {
                eprintln!(
                    "controller: stopped ({:?}); loop statistics: {short:#}",
                    report.final_mode
                );
            }
            code
        }
        Err(e) => {
            eprintln!("controller run: {e}");
            match e {
                controller::error::ControllerError::Transport(_) => EXIT_TRANSPORT,
                _ => EXIT_CONFIG,
            }
        }
    }
}
