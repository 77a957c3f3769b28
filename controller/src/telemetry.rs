//! The telemetry thread: turns full timing windows into `LoopStats`, once a second, off the
//! real-time thread, and keeps the run totals for the exit report.

use std::sync::Arc;
use std::sync::atomic::{AtomicU32, Ordering};
use std::thread::JoinHandle;
use std::time::Duration;

use crossbeam_channel::RecvTimeoutError;
use shm_types::{Instance, LoopStats, Transport, TransportOptions};

use crate::timing::{Collector, Window, percentiles};

/// The run totals, returned when the thread ends.
#[derive(Debug)]
pub struct Totals {
    /// Everything recorded since start.
    pub window: Box<Window>,
    /// `LoopStats` messages published.
    pub published: u64,
}

impl Totals {
    /// The exit report: period, lateness and compute percentiles and the missed ticks.
    pub fn report(&self) -> serde_json::Value {
        let p = |h: &hdrhistogram::Histogram<u64>| {
            let q = percentiles(h);
            serde_json::json!({
                "p50_us": q.p50 as f64 / 1e3, "p90_us": q.p90 as f64 / 1e3, "p99_us": q.p99 as f64 / 1e3,
                "p999_us": q.p999 as f64 / 1e3, "max_us": q.max as f64 / 1e3,
            })
        };
        let buckets = |h: &hdrhistogram::Histogram<u64>| -> Vec<[u64; 2]> {
            h.iter_recorded()
                .map(|v| [v.value_iterated_to(), v.count_at_value()])
                .collect()
        };
        serde_json::json!({
            "ticks": self.window.ticks,
            "missed_ticks": self.window.missed,
            "overruns": self.window.overruns,
            "period": p(&self.window.period),
            "lateness": p(&self.window.lateness),
            "compute": p(&self.window.compute),
            "histograms_ns": {
                "period": buckets(&self.window.period),
                "lateness": buckets(&self.window.lateness),
                "compute": buckets(&self.window.compute),
            },
        })
    }
}

/// Starts the telemetry thread. It ends when the recorder side is dropped.
pub fn spawn(
    instance: Instance,
    run_id: u64,
    collector: Collector,
    nominal_period_ns: u64,
    rt_flags: Arc<AtomicU32>,
) -> std::io::Result<JoinHandle<crate::error::Result<Totals>>> {
    std::thread::Builder::new()
        .name("telemetry".into())
        .spawn(move || {
            // iceoryx2 ports are not Send: this thread opens its own node.
            let t = Transport::open(
                &instance,
                "controller_telemetry",
                TransportOptions {
                    run_id: Some(run_id),
                    ..Default::default()
                },
            )?;
            let mut publisher = t.publisher::<LoopStats>()?;
            let mut totals = Totals {
                window: Box::new(Window::new()),
                published: 0,
            };
            loop {
                match collector.full.recv_timeout(Duration::from_millis(100)) {
                    Ok(mut w) => {
                        totals.window.add(&w);
                        let tot = &totals.window;
                        publisher.publish_with(|m| {
                            m.window_ticks = w.ticks;
                            m.total_ticks = tot.ticks;
                            m.window_missed = w.missed;
                            m.total_missed = tot.missed;
                            m.total_overruns = tot.overruns;
                            m.nominal_period_ns = nominal_period_ns;
                            m.period_ns = percentiles(&w.period);
                            m.lateness_ns = percentiles(&w.lateness);
                            m.compute_ns = percentiles(&w.compute);
                            m.rt_flags = rt_flags.load(Ordering::Relaxed);
                        })?;
                        totals.published += 1;
                        w.clear();
                        // The recorder may be gone at shutdown; the window is then simply dropped.
                        let _ = collector.spares.try_send(w);
                    }
                    Err(RecvTimeoutError::Timeout) => {}
                    Err(RecvTimeoutError::Disconnected) => return Ok(totals),
                }
            }
        })
}
