//! The floors the harness measures ours against, in the same run and conditions:
//! a raw iceoryx2 busy-poll ping-pong of a payload of the same size, and a bare
//! absolute-deadline loop in the style of cyclictest.

use std::time::Duration;

use anyhow::{Context, Result};
use hdrhistogram::Histogram;
use iceoryx2::prelude::*;
use shm_types::{Instance, monotonic_ns};

/// Pins the calling thread to `cpu` (best effort; returns whether it worked).
pub fn pin_to(cpu: usize) -> bool {
    // SAFETY: cpu_set_t is plain data; CPU_SET stays in range for cpu < CPU_SETSIZE.
    unsafe {
        let mut set: libc::cpu_set_t = core::mem::zeroed();
        if cpu >= libc::CPU_SETSIZE as usize {
            return false;
        }
        libc::CPU_SET(cpu, &mut set);
        libc::sched_setaffinity(0, core::mem::size_of::<libc::cpu_set_t>(), &set) == 0
    }
}

/// Asks for SCHED_FIFO at `prio` for the calling thread; returns whether it worked.
pub fn set_fifo(prio: i32) -> bool {
    let p = libc::sched_param {
        sched_priority: prio,
    };
    // SAFETY: valid param, pid 0 = this thread.
    unsafe { libc::sched_setscheduler(0, libc::SCHED_FIFO, &p) == 0 }
}

/// A histogram in ns from 1 ns to 10 s.
pub fn ns_histogram() -> Histogram<u64> {
    Histogram::new_with_bounds(1, 10_000_000_000, 3)
        .unwrap_or_else(|_| unreachable!("static bounds"))
}

fn config_for(instance: &Instance) -> Result<iceoryx2::config::Config> {
    let mut cfg = iceoryx2::config::Config::default();
    let prefix = format!("{}floor_", instance.file_prefix());
    cfg.global.prefix = prefix
        .as_str()
        .try_into()
        .map_err(|e| anyhow::anyhow!("prefix: {e:?}"))?;
    Ok(cfg)
}

/// One-way latency of a raw iceoryx2 busy-poll ping-pong with a `payload`-byte message:
/// the pong thread echoes every ping; each leg's latency is receive time minus the send
/// stamp on `CLOCK_MONOTONIC`, the clock ours is measured on too.
///
/// # Returns
/// The one-way histogram in ns (both legs), `samples` round trips.
pub fn raw_pingpong(
    instance: &Instance,
    payload: usize,
    samples: usize,
    cpus: Option<(usize, usize)>,
    fifo: bool,
) -> Result<Histogram<u64>> {
    let payload = payload.max(8);
    let cfg = config_for(instance)?;
    let ping_name = format!("{instance}/floor/ping");
    let pong_name = format!("{instance}/floor/pong");
    let (ready_tx, ready_rx) = std::sync::mpsc::channel::<()>();
    let cfg2 = cfg.clone();
    let (pn, qn) = (ping_name.clone(), pong_name.clone());
    let pong = std::thread::Builder::new()
        .name("floor-pong".into())
        .spawn(move || -> Result<Histogram<u64>> {
            if let Some((_, c)) = cpus {
                pin_to(c);
            }
            if fifo {
                set_fifo(80);
            }
            let node = NodeBuilder::new()
                .config(&cfg2)
                .signal_handling_mode(SignalHandlingMode::Disabled)
                .create::<ipc::Service>()?;
            let ping = node
                .service_builder(&pn.as_str().try_into()?)
                .publish_subscribe::<[u8]>()
                .open_or_create()?;
            let pong = node
                .service_builder(&qn.as_str().try_into()?)
                .publish_subscribe::<[u8]>()
                .open_or_create()?;
            let sub = ping.subscriber_builder().create()?;
            let publ = pong
                .publisher_builder()
                .initial_max_slice_len(payload)
                .create()?;
            let _ = ready_tx.send(());
            let mut hist = ns_histogram();
            let mut n = 0;
            while n < samples {
                if let Some(s) = sub.receive()? {
                    let now = monotonic_ns();
                    let sent = u64::from_ne_bytes(s.payload()[..8].try_into()?);
                    hist.saturating_record(now.saturating_sub(sent).max(1));
                    let out = publ.loan_slice_uninit(payload)?;
                    let stamp = monotonic_ns().to_ne_bytes();
                    let out = out.write_from_fn(|i| if i < 8 { stamp[i] } else { 0 });
                    out.send()?;
                    n += 1;
                }
            }
            Ok(hist)
        })?;
    ready_rx
        .recv_timeout(Duration::from_secs(10))
        .context("pong thread did not start")?;
    if let Some((c, _)) = cpus {
        pin_to(c);
    }
    let node = NodeBuilder::new()
        .config(&cfg)
        .signal_handling_mode(SignalHandlingMode::Disabled)
        .create::<ipc::Service>()?;
    let ping = node
        .service_builder(&ping_name.as_str().try_into()?)
        .publish_subscribe::<[u8]>()
        .open_or_create()?;
    let pong_svc = node
        .service_builder(&pong_name.as_str().try_into()?)
        .publish_subscribe::<[u8]>()
        .open_or_create()?;
    let publ = ping
        .publisher_builder()
        .initial_max_slice_len(payload)
        .create()?;
    let sub = pong_svc.subscriber_builder().create()?;
    let mut hist = ns_histogram();
    // Let both sides connect before the first measured sample.
    std::thread::sleep(Duration::from_millis(20));
    for _ in 0..samples {
        let stamp = monotonic_ns().to_ne_bytes();
        let s = publ
            .loan_slice_uninit(payload)?
            .write_from_fn(|i| if i < 8 { stamp[i] } else { 0 });
        s.send()?;
        let deadline = monotonic_ns() + 1_000_000_000;
        loop {
            if let Some(r) = sub.receive()? {
                let now = monotonic_ns();
                let sent = u64::from_ne_bytes(r.payload()[..8].try_into()?);
                hist.saturating_record(now.saturating_sub(sent).max(1));
                break;
            }
            if monotonic_ns() > deadline {
                anyhow::bail!("raw ping-pong: no pong within 1 s");
            }
        }
    }
    let other = pong
        .join()
        .map_err(|_| anyhow::anyhow!("pong thread panicked"))??;
    hist.add(&other).map_err(|e| anyhow::anyhow!("{e:?}"))?;
    Ok(hist)
}

/// Wakeup lateness of a bare absolute-deadline loop (cyclictest style) at `period`, for
/// `ticks` ticks, optionally pinned and under SCHED_FIFO.
pub fn bare_loop(
    period: Duration,
    ticks: u64,
    cpu: Option<usize>,
    fifo: bool,
) -> Result<Histogram<u64>> {
    let handle = std::thread::Builder::new()
        .name("floor-loop".into())
        .spawn(move || {
            if let Some(c) = cpu {
                pin_to(c);
            }
            if fifo {
                set_fifo(80);
            }
            let mut hist = ns_histogram();
            let period_ns = period.as_nanos() as u64;
            let start = monotonic_ns() + period_ns;
            let mut k = 0;
            while k < ticks {
                let deadline = start + k * period_ns;
                controller::ticker::sleep_until(deadline);
                let late = monotonic_ns().saturating_sub(deadline);
                hist.saturating_record(late.max(1));
                // Skip ahead like the controller does.
                k += 1 + late / period_ns;
            }
            hist
        })?;
    handle
        .join()
        .map_err(|_| anyhow::anyhow!("bare loop thread panicked"))
}
