//! The absolute-deadline tick schedule.
//!
//! Tick `k` is due at `start + k·period` on `CLOCK_MONOTONIC`. The loop sleeps with
//! `clock_nanosleep(TIMER_ABSTIME)` to that deadline, so nothing drifts (a relative sleep
//! drifts to about 960 Hz here). A tick that wakes a whole period or more late skips ahead:
//! the ticks it overslept are counted as missed and never run, and the next deadline stays
//! on the grid.

use shm_types::monotonic_ns;

/// One tick as the schedule hands it out.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Tick {
    /// The tick index since the schedule started; setpoints are computed at its nominal time.
    pub index: u64,
    /// The nominal (deadline) time, in ns on `CLOCK_MONOTONIC`.
    pub nominal_ns: u64,
    /// When the loop actually woke.
    pub woke_ns: u64,
    /// Ticks skipped because this one woke too late.
    pub missed: u64,
}

impl Tick {
    /// How late the loop woke, in ns.
    pub fn lateness_ns(&self) -> u64 {
        self.woke_ns.saturating_sub(self.nominal_ns)
    }
}

/// The schedule.
#[derive(Debug, Clone)]
pub struct Ticker {
    start_ns: u64,
    period_ns: u64,
    next: u64,
}

impl Ticker {
    /// A schedule whose tick 0 is due one period from now.
    pub fn new(period_ns: u64) -> Self {
        let period_ns = period_ns.max(1);
        Self {
            start_ns: monotonic_ns() + period_ns,
            period_ns,
            next: 0,
        }
    }

    /// The period in ns.
    pub fn period_ns(&self) -> u64 {
        self.period_ns
    }

    /// The deadline of tick `k`.
    pub fn deadline_ns(&self, k: u64) -> u64 {
        self.start_ns + k * self.period_ns
    }

    /// Sleeps until the next tick is due and returns it.
    ///
    /// # Behavior
    /// If the loop wakes (or arrives) `n ≥ 1` whole periods after the deadline, the `n`
    /// overslept ticks are skipped and reported as `missed`; the returned tick is the latest
    /// one whose deadline has passed. No allocation, no lock.
    pub fn wait(&mut self) -> Tick {
        let deadline = self.deadline_ns(self.next);
        sleep_until(deadline);
        let woke = monotonic_ns();
        let late = woke.saturating_sub(deadline);
        let missed = late / self.period_ns;
        let index = self.next + missed;
        self.next = index + 1;
        Tick {
            index,
            nominal_ns: self.deadline_ns(index),
            woke_ns: woke,
            missed,
        }
    }
}

/// Sleeps until `deadline_ns` on `CLOCK_MONOTONIC`, resuming after signals.
pub fn sleep_until(deadline_ns: u64) {
    let ts = libc::timespec {
        tv_sec: (deadline_ns / 1_000_000_000) as libc::time_t,
        tv_nsec: (deadline_ns % 1_000_000_000) as libc::c_long,
    };
    loop {
        // SAFETY: `ts` is a valid timespec; the remainder pointer may be null with
        // TIMER_ABSTIME.
        let rc = unsafe {
            libc::clock_nanosleep(
                libc::CLOCK_MONOTONIC,
                libc::TIMER_ABSTIME,
                &ts,
                core::ptr::null_mut(),
            )
        };
        if rc != libc::EINTR {
            return;
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn ticks_stay_on_the_grid_and_oversleeping_skips() {
        let mut t = Ticker::new(2_000_000);
        let a = t.wait();
        // Tick 0, unless a loaded machine already overslept it.
        assert_eq!(a.index, a.missed);
        assert_eq!(a.nominal_ns, t.deadline_ns(0));
        assert!(a.woke_ns >= a.nominal_ns);
        // Oversleep by several periods: those ticks are missed, the grid is kept.
        std::thread::sleep(std::time::Duration::from_millis(9));
        let b = t.wait();
        assert!(b.missed >= 3, "{b:?}");
        assert_eq!(b.index, 1 + b.missed);
        assert_eq!(b.nominal_ns, t.deadline_ns(b.index));
        let c = t.wait();
        assert_eq!(c.index, b.index + 1 + c.missed);
    }
}
