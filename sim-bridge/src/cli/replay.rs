//! `sim-bridge replay`: republishes a recording onto the services, at its original timing,
//! scaled, or as fast as possible.
//!
//! # Behavior
//! - The target instance is `<recorded instance>-replay` (or `replay` when that name would
//!   be too long), never the recorded one by default: a live controller on the recorded
//!   instance would otherwise execute the replayed paths. Only an explicit `--instance`
//!   changes it; `DAVINCI_INSTANCE` is deliberately not read here.
//! - Messages go out in the recording's canonical order (log time, channel, sequence) with
//!   `publish_raw`: header, run id and sequence numbers exactly as recorded, so a consumer
//!   sees the original stream. Replayed paths keep their `controller_run_id`, so even a
//!   controller on the target instance refuses them (`ForeignRun`).
//! - Timing: message `k` goes out at `start + (log_time_k - log_time_0) / speed`, on
//!   absolute deadlines, so the replay does not drift. `--fast` sends without waiting; a
//!   subscriber whose buffer fills then loses its oldest samples (safe overflow).
//! - After the last message the publishers stay up for `--linger-ms`, so subscribers can
//!   take what is still queued.
use std::path::PathBuf;
use std::time::{Duration, Instant};

use anyhow::{Context, Result, bail};
use clap::Args;
use serde_json::{Value, json};
use shm_types::{Instance, Transport, TransportOptions};
use sim_bridge::recording::{Channel, Recorded, Recording};

use super::Common;

/// Arguments of `replay`.
#[derive(Debug, Args)]
pub struct ReplayArgs {
    /// Shared flags.
    #[command(flatten)]
    pub common: Common,
    /// The MCAP recording.
    #[arg(value_name = "FILE")]
    pub file: PathBuf,
    /// The instance to publish on (default: `<recorded instance>-replay`).
    #[arg(long)]
    pub instance: Option<String>,
    /// Time scale: 2 replays twice as fast as recorded.
    #[arg(long, default_value_t = 1.0, conflicts_with = "fast")]
    pub speed: f64,
    /// Publish without waiting between messages.
    #[arg(long)]
    pub fast: bool,
    /// Keep the publishers up this long after the last message.
    #[arg(long, default_value_t = 300)]
    pub linger_ms: u64,
}

/// The default replay instance for a recording of `recorded`.
pub fn replay_instance(recorded: Option<&str>) -> Result<Instance> {
    if let Some(r) = recorded
        && let Ok(i) = Instance::new(&format!("{r}-replay"))
    {
        return Ok(i);
    }
    Ok(Instance::new("replay")?)
}

/// Run `replay`.
pub fn run(a: &ReplayArgs) -> Result<Value> {
    if !(a.speed.is_finite() && a.speed > 0.0) {
        bail!("--speed must be a positive number");
    }
    let rec = Recording::read(&a.file)?;
    let instance = match &a.instance {
        Some(n) => Instance::new(n)?,
        None => replay_instance(rec.instance())?,
    };
    shm_types::shutdown::install().context("installing the SIGINT/SIGTERM handler")?;
    let t = Transport::open(&instance, "sim-bridge-replay", TransportOptions::default())?;
    let mut states = t.publisher::<shm_types::ArmState>()?;
    let mut events = t.publisher::<shm_types::Event>()?;
    let mut paths = t.publisher::<shm_types::Path>()?;
    let mut stats = t.publisher::<shm_types::LoopStats>()?;

    let order = rec.canonical();
    let t_first = order.first().map_or(0, |e| e.log_time);
    let start = Instant::now();
    let mut sent = [0u64; 4];
    let mut interrupted = false;
    for e in &order {
        if shm_types::shutdown::requested() {
            interrupted = true;
            break;
        }
        if !a.fast {
            let offset = e.log_time.saturating_sub(t_first) as f64 / a.speed;
            let due = start + Duration::from_secs_f64(offset / 1e9);
            let now = Instant::now();
            if due > now {
                std::thread::sleep(due - now);
            }
        }
        match &e.msg {
            Recorded::ArmState(m) => states.publish_raw(m)?,
            Recorded::Event(m) => events.publish_raw(m)?,
            Recorded::Path(m) => paths.publish_raw(m)?,
            Recorded::LoopStats(m) => stats.publish_raw(m)?,
        };
        sent[e.msg.channel() as usize] += 1;
    }
    let elapsed = start.elapsed().as_secs_f64();
    std::thread::sleep(Duration::from_millis(a.linger_ms));
    let mut messages = serde_json::Map::new();
    for c in Channel::ALL {
        messages.insert(c.short().into(), json!(sent[c as usize]));
    }
    let span = order
        .last()
        .map_or(0, |e| e.log_time.saturating_sub(t_first));
    Ok(json!({
        "ok": !interrupted,
        "file": a.file.display().to_string(),
        "recorded_instance": rec.instance(),
        "instance": instance.as_str(),
        "recorded_span_s": span as f64 / 1e9,
        "replay_s": elapsed,
        "messages": messages,
        "interrupted": interrupted,
    }))
}
