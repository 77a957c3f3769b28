//! The loop watchdog: a slow thread that notices a loop which stopped ticking.
//!
//! The loop stores its wake time every tick (one relaxed atomic store). The watchdog checks
//! every 50 ms; once the loop has been silent for longer than the bound (300 ms, dVRK's),
//! it reports it and latches a trip flag, and the loop faults on its next tick.

use std::sync::Arc;
use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};
use std::thread::JoinHandle;
use std::time::Duration;

use shm_types::monotonic_ns;

/// dVRK's bound on a silent loop.
pub const DEFAULT_BOUND: Duration = Duration::from_millis(300);
const POLL: Duration = Duration::from_millis(50);

/// State shared between the loop and the watchdog.
#[derive(Debug, Default)]
pub struct Heart {
    last_beat_ns: AtomicU64,
    tripped: AtomicBool,
    trips: AtomicU64,
    stop: AtomicBool,
}

impl Heart {
    /// Called by the loop every tick.
    pub fn beat(&self, now_ns: u64) {
        self.last_beat_ns.store(now_ns, Ordering::Relaxed);
    }

    /// True once the watchdog tripped; the loop clears it with [`Heart::acknowledge`].
    pub fn tripped(&self) -> bool {
        self.tripped.load(Ordering::Relaxed)
    }

    /// The loop has faulted on the trip.
    pub fn acknowledge(&self) {
        self.tripped.store(false, Ordering::Relaxed);
    }

    /// How often the watchdog tripped.
    pub fn trips(&self) -> u64 {
        self.trips.load(Ordering::Relaxed)
    }

    /// Checks once: trips if the last beat is older than `bound`. Returns true on a new trip.
    pub fn check(&self, now_ns: u64, bound: Duration) -> bool {
        let last = self.last_beat_ns.load(Ordering::Relaxed);
        let silent = now_ns.saturating_sub(last);
        if last != 0
            && silent > bound.as_nanos() as u64
            && !self.tripped.swap(true, Ordering::Relaxed)
        {
            self.trips.fetch_add(1, Ordering::Relaxed);
            return true;
        }
        false
    }
}

/// The watchdog thread; stops when dropped.
#[derive(Debug)]
pub struct Watchdog {
    heart: Arc<Heart>,
    handle: Option<JoinHandle<()>>,
}

impl Watchdog {
    /// Starts watching `heart` with `bound`.
    pub fn start(heart: Arc<Heart>, bound: Duration) -> std::io::Result<Self> {
        let h = heart.clone();
        let handle = std::thread::Builder::new()
            .name("watchdog".into())
            .spawn(move || {
                while !h.stop.load(Ordering::Relaxed) {
                    std::thread::sleep(POLL);
                    let now = monotonic_ns();
                    if h.check(now, bound) {
                        let silent_ms =
                            now.saturating_sub(h.last_beat_ns.load(Ordering::Relaxed)) / 1_000_000;
                        tracing::error!(
                            silent_ms,
                            bound_ms = bound.as_millis() as u64,
                            "watchdog: control loop stopped ticking"
                        );
                    }
                }
            })?;
        Ok(Self {
            heart,
            handle: Some(handle),
        })
    }
}

impl Drop for Watchdog {
    fn drop(&mut self) {
        self.heart.stop.store(true, Ordering::Relaxed);
        if let Some(h) = self.handle.take() {
            let _ = h.join();
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn trips_once_after_the_bound_and_rearms() {
        let h = Heart::default();
        let b = Duration::from_millis(300);
        assert!(!h.check(1_000_000_000, b), "never beaten: no trip");
        h.beat(1_000_000_000);
        assert!(!h.check(1_200_000_000, b));
        assert!(h.check(1_400_000_000, b));
        assert!(!h.check(1_500_000_000, b), "latched, reported once");
        assert!(h.tripped());
        h.acknowledge();
        h.beat(1_600_000_000);
        assert!(!h.check(1_700_000_000, b));
        assert_eq!(h.trips(), 1);
    }

    #[test]
    fn the_thread_notices_a_silent_loop() {
        let h = Arc::new(Heart::default());
        let _w = Watchdog::start(h.clone(), Duration::from_millis(100)).unwrap();
        h.beat(monotonic_ns());
        std::thread::sleep(Duration::from_millis(400));
        assert!(h.tripped());
    }
}
