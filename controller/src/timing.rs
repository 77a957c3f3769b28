//! Loop timing into preallocated histograms, handed off the real-time thread once a second.
//!
//! The loop records period, wakeup lateness and compute time of every tick into a window of
//! three HdrHistograms. When a window is full (one second of ticks), the loop swaps in a
//! spare window from a return channel and sends the full one to the telemetry thread, which
//! computes percentiles, publishes `LoopStats`, adds the window to the run totals, clears it
//! and sends it back. Moving a `Box` through a bounded crossbeam channel neither allocates
//! nor blocks; if no spare is back yet, the loop simply keeps filling the current window.

use crossbeam_channel::{Receiver, Sender, TrySendError, bounded};
use hdrhistogram::Histogram;
use shm_types::Percentiles;

/// Largest recordable value: 10 s in ns (anything longer saturates).
const MAX_NS: u64 = 10_000_000_000;
/// Windows in circulation: one being filled, one being published, one spare.
const WINDOWS: usize = 3;

/// One window of timing data.
#[derive(Debug)]
pub struct Window {
    /// Tick-to-tick wake period, in ns.
    pub period: Histogram<u64>,
    /// Wakeup lateness against the schedule, in ns.
    pub lateness: Histogram<u64>,
    /// Compute time of the tick body, in ns.
    pub compute: Histogram<u64>,
    /// Ticks recorded.
    pub ticks: u64,
    /// Ticks skipped by oversleeping.
    pub missed: u64,
    /// Ticks whose compute exceeded the period.
    pub overruns: u64,
}

fn hist() -> Histogram<u64> {
    // Bounds 1 ns ..= 10 s with 3 significant figures: fixed size, never resizes.
    Histogram::new_with_bounds(1, MAX_NS, 3)
        .unwrap_or_else(|_| unreachable!("static bounds are valid"))
}

impl Window {
    /// An empty window (allocates: call before the loop starts).
    pub fn new() -> Self {
        Self {
            period: hist(),
            lateness: hist(),
            compute: hist(),
            ticks: 0,
            missed: 0,
            overruns: 0,
        }
    }

    /// Records one tick. Allocation-free.
    pub fn record(
        &mut self,
        period_ns: Option<u64>,
        lateness_ns: u64,
        compute_ns: u64,
        missed: u64,
        nominal_period_ns: u64,
    ) {
        if let Some(p) = period_ns {
            self.period.saturating_record(p.max(1));
        }
        self.lateness.saturating_record(lateness_ns.max(1));
        self.compute.saturating_record(compute_ns.max(1));
        self.ticks += 1;
        self.missed += missed;
        if compute_ns > nominal_period_ns {
            self.overruns += 1;
        }
    }

    /// Adds another window into this one.
    pub fn add(&mut self, other: &Window) {
        // Same bounds on both sides, so `add` cannot fail or resize.
        let _ = self.period.add(&other.period);
        let _ = self.lateness.add(&other.lateness);
        let _ = self.compute.add(&other.compute);
        self.ticks += other.ticks;
        self.missed += other.missed;
        self.overruns += other.overruns;
    }

    /// Clears the window for reuse, keeping its memory.
    pub fn clear(&mut self) {
        self.period.reset();
        self.lateness.reset();
        self.compute.reset();
        self.ticks = 0;
        self.missed = 0;
        self.overruns = 0;
    }
}

impl Default for Window {
    fn default() -> Self {
        Self::new()
    }
}

/// The percentiles of one histogram (all zero when empty).
pub fn percentiles(h: &Histogram<u64>) -> Percentiles {
    if h.is_empty() {
        return Percentiles::default();
    }
    Percentiles {
        p50: h.value_at_quantile(0.50),
        p90: h.value_at_quantile(0.90),
        p99: h.value_at_quantile(0.99),
        p999: h.value_at_quantile(0.999),
        max: h.max(),
    }
}

/// The real-time side: records ticks and hands full windows over.
#[derive(Debug)]
pub struct Recorder {
    current: Box<Window>,
    full: Sender<Box<Window>>,
    spares: Receiver<Box<Window>>,
    window_ticks: u64,
    nominal_period_ns: u64,
    last_woke_ns: Option<u64>,
    parked: Option<Box<Window>>,
}

/// The telemetry side: receives full windows and returns them cleared.
#[derive(Debug)]
pub struct Collector {
    /// Full windows from the loop.
    pub full: Receiver<Box<Window>>,
    /// Cleared windows back to the loop.
    pub spares: Sender<Box<Window>>,
}

/// A recorder and its collector, with every window allocated up front.
pub fn channel(nominal_period_ns: u64, window_ticks: u64) -> (Recorder, Collector) {
    let (full_tx, full_rx) = bounded(WINDOWS);
    let (spare_tx, spare_rx) = bounded(WINDOWS);
    for _ in 1..WINDOWS {
        // The channel has room for every window, so this cannot fail.
        let _ = spare_tx.try_send(Box::new(Window::new()));
    }
    let rec = Recorder {
        current: Box::new(Window::new()),
        full: full_tx,
        spares: spare_rx,
        window_ticks: window_ticks.max(1),
        nominal_period_ns,
        last_woke_ns: None,
        parked: None,
    };
    (
        rec,
        Collector {
            full: full_rx,
            spares: spare_tx,
        },
    )
}

impl Recorder {
    /// Records one tick and, when the window is full and a spare is available, hands the
    /// window to the collector. Allocation-free and non-blocking.
    pub fn record(&mut self, woke_ns: u64, lateness_ns: u64, compute_ns: u64, missed: u64) {
        let period = self.last_woke_ns.map(|w| woke_ns.saturating_sub(w));
        self.last_woke_ns = Some(woke_ns);
        self.current.record(
            period,
            lateness_ns,
            compute_ns,
            missed,
            self.nominal_period_ns,
        );
        if self.current.ticks >= self.window_ticks
            && let Ok(spare) = self.spares.try_recv()
        {
            let full = core::mem::replace(&mut self.current, spare);
            if let Err(TrySendError::Full(w) | TrySendError::Disconnected(w)) =
                self.full.try_send(full)
            {
                // Only WINDOWS boxes exist and the channel holds WINDOWS, so this happens only
                // once the collector is gone (shutdown): keep the data, park the spare.
                self.parked = Some(core::mem::replace(&mut self.current, w));
            }
        }
    }

    /// Flushes the current window to the collector (at shutdown).
    pub fn flush(&mut self) {
        let empty = Box::new(Window::new());
        let w = core::mem::replace(&mut self.current, empty);
        let _ = self.full.try_send(w);
    }
}
