//! The supervisor thread: the controller's heartbeat, the planner's liveness and iceoryx2's
//! dead-node cleanup, all off the real-time thread.
//!
//! A planner that is killed shows up in iceoryx2's dead-node list, but a hung one
//! (SIGSTOP) does not; only its missing heartbeat shows it. After [`PLANNER_LOST_AFTER`]
//! without one, the supervisor raises `planner_lost`, which the loop turns into an event
//! and a hold once the current path is finished.

use std::sync::Arc;
use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};
use std::thread::JoinHandle;
use std::time::{Duration, Instant};

use shm_types::msg::heartbeat::HEARTBEAT_HZ;
use shm_types::{
    Heartbeat, Instance, Role, Transport, TransportOptions, monotonic_ns, validate_heartbeat,
};

/// The planner counts as lost after this long without a heartbeat.
pub const PLANNER_LOST_AFTER: Duration = Duration::from_millis(250);
const POLL: Duration = Duration::from_millis(5);
const CLEANUP_EVERY: Duration = Duration::from_secs(1);

/// Flags shared between the loop and the supervisor.
#[derive(Debug, Default)]
pub struct Shared {
    /// The loop's latest tick, for the heartbeat.
    pub tick: AtomicU64,
    /// Set while the planner is lost.
    pub planner_lost: AtomicBool,
    /// Asks the supervisor to stop.
    pub stop: AtomicBool,
}

/// Starts the supervisor.
pub fn spawn(
    instance: Instance,
    run_id: u64,
    robot_hash: u64,
    shared: Arc<Shared>,
) -> std::io::Result<JoinHandle<crate::error::Result<()>>> {
    std::thread::Builder::new()
        .name("supervisor".into())
        .spawn(move || {
            let t = Transport::open(
                &instance,
                "controller_supervisor",
                TransportOptions {
                    run_id: Some(run_id),
                    ..Default::default()
                },
            )?;
            let mut beat = t.publisher::<Heartbeat>()?;
            let beats = t.subscriber::<Heartbeat>(16)?;
            let started = monotonic_ns();
            let period = Duration::from_secs(1) / HEARTBEAT_HZ;
            let mut next_beat = Instant::now();
            let mut next_cleanup = Instant::now() + CLEANUP_EVERY;
            let mut planner_seen: Option<Instant> = None;
            while !shared.stop.load(Ordering::Relaxed) {
                let now = Instant::now();
                if now >= next_beat {
                    beat.publish_with(|h| {
                        h.role = Role::Controller.tag();
                        h.pid = std::process::id();
                        h.uptime_ns = monotonic_ns().saturating_sub(started);
                        h.robot_hash = robot_hash;
                        h.progress = shared.tick.load(Ordering::Relaxed);
                    })?;
                    next_beat += period;
                }
                while let Some(h) = beats.receive_copy()? {
                    if validate_heartbeat(&h) == Ok(Role::Planner) {
                        planner_seen = Some(Instant::now());
                        if shared.planner_lost.swap(false, Ordering::Relaxed) {
                            tracing::info!("planner heartbeat is back");
                        }
                    }
                }
                if let Some(seen) = planner_seen
                    && seen.elapsed() > PLANNER_LOST_AFTER
                    && !shared.planner_lost.swap(true, Ordering::Relaxed)
                {
                    tracing::warn!(
                        silent_ms = seen.elapsed().as_millis() as u64,
                        "planner_lost: no planner heartbeat"
                    );
                }
                if now >= next_cleanup {
                    let removed = t.cleanup_dead_nodes();
                    if removed > 0 {
                        tracing::info!(removed, "removed stale resources of dead nodes");
                    }
                    next_cleanup = now + CLEANUP_EVERY;
                }
                std::thread::sleep(POLL);
            }
            Ok(())
        })
}
