//! `controller run`: the controller daemon.

use std::path::PathBuf;
use std::time::Duration;

use anyhow::Context;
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
/// Exit code: the watchdog tripped during the run.
pub const EXIT_WATCHDOG: i32 = 6;

/// Options of `controller run`.
#[derive(Debug, clap::Args)]
pub struct Args {
    #[command(flatten)]
    common: CommonArgs,
    /// Scene file (default: the shipped scene with both setups).
    #[arg(long)]
    scene: Option<PathBuf>,
    /// Setup to run.
    #[arg(long, default_value = "canonical")]
    setup: String,
    /// Scenario whose start the arms take (default: the scene's default for the setup).
    #[arg(long)]
    scenario: Option<String>,
    /// Loop rate in Hz.
    #[arg(long, default_value_t = 1000.0)]
    rate: f64,
    /// Ask for SCHED_FIFO, mlockall and CPU affinity (each refusal is reported).
    #[arg(long)]
    rt: bool,
    /// SCHED_FIFO priority with --rt.
    #[arg(long, default_value_t = 80, value_parser = clap::value_parser!(i32).range(1..=99))]
    rt_priority: i32,
    /// CPU for the loop with --rt (default: the last one).
    #[arg(long)]
    cpu: Option<usize>,
    /// Plant: first-order lag of measured behind commanded, in s.
    #[arg(long, default_value_t = 0.0)]
    plant_lag: f64,
    /// Plant: measurement noise standard deviation (rad or m, every joint).
    #[arg(long, default_value_t = 0.0)]
    plant_noise: f64,
    /// Plant: noise seed.
    #[arg(long, default_value_t = 1)]
    noise_seed: u64,
    /// Watchdog bound in ms.
    #[arg(long, default_value_t = 300)]
    watchdog_ms: u64,
    /// Stop after this many ticks (benchmarks).
    #[arg(long)]
    max_ticks: Option<u64>,
    /// At exit, write the run summary with the loop's full histograms to this file.
    #[arg(long)]
    stats_json: Option<PathBuf>,
}

fn config(a: &Args) -> anyhow::Result<DaemonConfig> {
    let scene = match &a.scene {
        Some(p) => {
            SceneFile::from_path(p).with_context(|| format!("scene file {}", p.display()))?
        }
        None => SceneFile::default_scene()?,
    };
    if !(a.plant_lag.is_finite() && (0.0..=1.0).contains(&a.plant_lag)) {
        anyhow::bail!("--plant-lag {} is outside 0..=1 s", a.plant_lag);
    }
    if !(a.plant_noise.is_finite() && (0.0..=0.01).contains(&a.plant_noise)) {
        anyhow::bail!("--plant-noise {} is outside 0..=0.01", a.plant_noise);
    }
    let mut rt = RtRequest {
        priority: a.rt_priority,
        ..RtRequest::default()
    };
    if let Some(c) = a.cpu {
        rt.cpu = c;
    }
    Ok(DaemonConfig {
        instance: a.common.instance()?,
        scene,
        setup: a.setup.clone(),
        scenario: a.scenario.clone(),
        rate_hz: a.rate,
        rt: a.rt.then_some(rt),
        plant: KinematicPlantConfig {
            lag_s: a.plant_lag,
            noise_std: [a.plant_noise; 5],
            noise_seed: a.noise_seed,
        },
        watchdog: Duration::from_millis(a.watchdog_ms),
        max_ticks: a.max_ticks,
    })
}

fn exit_code(r: &ExitReport) -> i32 {
    if r.watchdog_trips > 0 {
        EXIT_WATCHDOG
    } else {
        match r.final_mode {
            OperatingState::Fault => EXIT_FAULT,
            OperatingState::EStopped => EXIT_ESTOP,
            _ => EXIT_OK,
        }
    }
}

/// Runs the daemon; returns the process exit code.
pub fn run(a: &Args) -> i32 {
    a.common.init_tracing();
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
