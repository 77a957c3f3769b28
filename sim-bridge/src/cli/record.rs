//! `sim-bridge record`: subscribes to the controller's state, events and loop statistics and
//! the planner's paths on one instance and writes them to an MCAP file.
//!
//! # Behavior
//! - The subscribers are created before the file: once the file exists, the recorder hears
//!   everything published (a test waits for the file before it starts the stack's work).
//! - The main thread polls the four subscribers (everything waiting, then a 1 ms sleep when
//!   nothing was), copies the samples out of shared memory and hands them to a writer
//!   thread, so file I/O never delays the polling. The `ArmState` buffer holds 64 samples
//!   (64 ms at 1 kHz). iceoryx2's safe overflow means the controller never waits for the
//!   recorder: a recorder that falls behind loses its oldest samples, and the gaps are
//!   counted from the header sequence numbers (`lost` in the output).
//! - It stops after `--duration` seconds or on SIGINT/SIGTERM, drains what is waiting,
//!   and finalizes the file (summary, index, footer) before it exits 0.
use std::collections::BTreeMap;
use std::path::PathBuf;
use std::sync::mpsc;
use std::time::{Duration, Instant};

use anyhow::{Context, Result};
use clap::Args;
use serde_json::{Value, json};
use shm_types::{
    ArmState, Event, Instance, LoopStats, Message, Path, SeqTracker, Transport, TransportOptions,
};
use sim_bridge::hash::robot_hash_hex;
use sim_bridge::recording::{Channel, META_INSTANCE, Recorded, RecordingWriter};

use super::Common;

/// The `ArmState` subscriber's buffer: 64 ms of ticks at 1 kHz.
pub const ARM_STATE_BUFFER: usize = 64;
/// The idle poll period.
const POLL: Duration = Duration::from_millis(1);

/// Arguments of `record`.
#[derive(Debug, Args)]
pub struct RecordArgs {
    /// Shared flags (`--setup` and `--scene` name the robot in the metadata).
    #[command(flatten)]
    pub common: Common,
    /// The stack instance to record (default: `DAVINCI_INSTANCE`, else `davinci`).
    #[arg(long, env = shm_types::instance::INSTANCE_ENV)]
    pub instance: Option<String>,
    /// The MCAP file to write.
    #[arg(long, value_name = "FILE")]
    pub out: PathBuf,
    /// Stop after this many seconds (default: until SIGINT/SIGTERM).
    #[arg(long, value_name = "S")]
    pub duration: Option<f64>,
    /// Extra metadata, e.g. `--meta noise_seed=7 --meta plan_seed=1` (repeatable).
    #[arg(long = "meta", value_name = "KEY=VALUE")]
    pub meta: Vec<String>,
}

/// Run `record`.
pub fn run(a: &RecordArgs) -> Result<Value> {
    let instance = Instance::resolve(a.instance.as_deref())?;
    if let Some(d) = a.duration {
        anyhow::ensure!(
            d.is_finite() && d > 0.0,
            "--duration must be a positive number of seconds"
        );
    }
    let mut metadata = BTreeMap::new();
    for kv in &a.meta {
        let (k, v) = kv
            .split_once('=')
            .with_context(|| format!("--meta `{kv}` is not KEY=VALUE"))?;
        metadata.insert(k.to_owned(), v.to_owned());
    }
    metadata.insert(META_INSTANCE.to_owned(), instance.as_str().to_owned());
    metadata.insert("recorder".to_owned(), "sim-bridge record".to_owned());
    if a.common.setup.is_some() || a.common.scene.is_some() {
        let (_, setup) = a.common.load()?;
        metadata.insert("robot_hash".to_owned(), robot_hash_hex(&setup));
        metadata.insert("setup".to_owned(), setup.name.clone());
    }
    shm_types::shutdown::install().context("installing the SIGINT/SIGTERM handler")?;

    let t = Transport::open(&instance, "sim-bridge-record", TransportOptions::default())?;
    let states = t.subscriber::<ArmState>(ARM_STATE_BUFFER)?;
    let events = t.subscriber::<Event>(Event::QOS.max_subscriber_buffer)?;
    let paths = t.subscriber::<Path>(Path::QOS.max_subscriber_buffer)?;
    let stats = t.subscriber::<LoopStats>(LoopStats::QOS.max_subscriber_buffer)?;
    metadata.insert(
        "start_monotonic_ns".to_owned(),
        shm_types::monotonic_ns().to_string(),
    );
    let writer = RecordingWriter::create(&a.out, &metadata)?;

    // The writer thread owns the file; the polling thread never touches it.
    let (tx, rx) = mpsc::channel::<Recorded>();
    let writing = std::thread::Builder::new()
        .name("record-writer".into())
        .spawn(move || -> sim_bridge::Result<_> {
            let mut w = writer;
            for m in rx {
                w.write(&m)?;
            }
            w.finish()
        })
        .context("spawning the writer thread")?;

    let mut trackers = [SeqTracker::default(); 4];
    let t0 = Instant::now();
    let deadline = a.duration.map(|d| t0 + Duration::from_secs_f64(d));
    let send = |m: Recorded, trackers: &mut [SeqTracker; 4]| -> Result<()> {
        trackers[m.channel() as usize].observe(m.header());
        tx.send(m)
            .map_err(|_| anyhow::anyhow!("the writer thread stopped (see its error)"))
    };
    loop {
        let stop =
            shm_types::shutdown::requested() || deadline.is_some_and(|d| Instant::now() >= d);
        let mut got = false;
        while let Some(m) = states.receive_copy()? {
            send(Recorded::ArmState(m), &mut trackers)?;
            got = true;
        }
        while let Some(m) = events.receive_copy()? {
            send(Recorded::Event(m), &mut trackers)?;
            got = true;
        }
        while let Some(s) = paths.receive()? {
            // Copy the 21 kB path straight into its box (not through the stack twice).
            send(Recorded::Path(Box::new(*s.payload())), &mut trackers)?;
            got = true;
        }
        while let Some(m) = stats.receive_copy()? {
            send(Recorded::LoopStats(m), &mut trackers)?;
            got = true;
        }
        // Checked before the drain above, so what arrived before the stop is kept.
        if stop {
            break;
        }
        if !got {
            std::thread::sleep(POLL);
        }
    }
    // Closing the channel ends the writer's loop.
    drop(tx);
    let counts = writing
        .join()
        .map_err(|_| anyhow::anyhow!("the writer thread panicked"))??;
    let mut messages = serde_json::Map::new();
    let mut lost = serde_json::Map::new();
    for c in Channel::ALL {
        messages.insert(c.short().into(), json!(counts[c as usize]));
        lost.insert(c.short().into(), json!(trackers[c as usize].lost));
    }
    Ok(json!({
        "ok": true,
        "out": a.out.display().to_string(),
        "instance": instance.as_str(),
        "duration_s": t0.elapsed().as_secs_f64(),
        "messages": messages,
        "lost": lost,
    }))
}
