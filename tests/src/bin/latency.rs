//! `latency`: measures the stack before you trust it.
//!
//! ```text
//! latency --duration SECS [--json FILE] [--svg FILE] [--attach INSTANCE] [--rate HZ]
//!         [--rt] [--load] [--loop-cpu N] [--harness-cpu N] [--samples N]
//! ```
//!
//! 1. IPC: (a) `ArmState` from the controller daemon's own publisher to a subscriber here that
//!    runs our validation, and `Path` from the planner daemon when one runs; beside them, in
//!    the same run, a raw iceoryx2 busy-poll ping-pong of payloads of the same sizes (the
//!    floor). (b) `Path` published → the controller's accepting tick (`PathAccepted`).
//! 2. The control loop: wakeup lateness, period, compute time and missed ticks from the
//!    daemon's own histograms, beside a bare absolute-deadline loop (cyclictest style) run in
//!    the same conditions (rate, pinning, `--rt`, `--load`).
//! 3. End to end, when the planner runs: request sent → path published → accepted → first
//!    moving setpoint → path finished, for joint-goal moves of the gripper arm.
//!
//! Prints a table (p50, p90, p99, p99.9, max, counts) and the ratios to the floors; writes the
//! histograms and ratios as JSON (`--json`) and an SVG plot of the distributions (`--svg`).

use std::path::PathBuf;
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::{Duration, Instant};

use anyhow::{Context, Result, bail};
use clap::Parser;
use shm_types::{
    ArmMask, ArmState, Event, EventKind, Instance, OperatingState, Path, PathBuilder, PlanRequest,
    PlanResult, Role, TaskKind, Text, monotonic_ns, validate_arm_state, validate_event,
    validate_path,
};
use sim_bridge::{Robot, SceneFile};
use tests::floor::{bare_loop, ns_histogram, pin_to, raw_pingpong};
use tests::report::{Series, ratio, svg, table, to_json};
use tests::stack::{Daemon, bin, client, unique_instance, wait_for_heartbeat};

#[derive(Parser, Debug)]
#[command(
    name = "latency",
    about = "Latency harness of the da Vinci motion stack"
)]
struct Args {
    /// Seconds of measurement of our stack (the floors take about as long again).
    #[arg(long, default_value_t = 10.0)]
    duration: f64,
    /// Write histograms and ratios here as JSON.
    #[arg(long)]
    json: Option<PathBuf>,
    /// Write an SVG plot of the distributions here.
    #[arg(long)]
    svg: Option<PathBuf>,
    /// Measure a running stack on this instance instead of starting one.
    #[arg(long)]
    attach: Option<String>,
    /// Control-loop rate of the started controller and of the bare loop.
    #[arg(long, default_value_t = 1000.0)]
    rate: f64,
    /// Run the controller and the bare loop with SCHED_FIFO, mlockall and pinning.
    #[arg(long)]
    rt: bool,
    /// Load the other core with a busy thread (the 2-core worst case).
    #[arg(long)]
    load: bool,
    /// CPU of the control loop (and of the bare loop).
    #[arg(long, default_value_t = 1)]
    loop_cpu: usize,
    /// CPU of this harness's receiving thread (and of the ping side of the floor).
    #[arg(long, default_value_t = 0)]
    harness_cpu: usize,
    /// Also measure the raw iceoryx2 floor for a payload of this many bytes.
    #[arg(long)]
    payload: Option<usize>,
    /// Round trips of each raw ping-pong floor.
    #[arg(long, default_value_t = 20_000)]
    samples: usize,
    /// Seconds between the test paths of (b) (and the planner requests of 3).
    #[arg(long, default_value_t = 0.5)]
    path_every: f64,
}

/// A busy thread on `cpu` until dropped.
struct Load(Arc<AtomicBool>, Option<std::thread::JoinHandle<()>>);

impl Load {
    fn start(cpu: usize) -> Self {
        let stop = Arc::new(AtomicBool::new(false));
        let s = stop.clone();
        let h = std::thread::spawn(move || {
            pin_to(cpu);
            let mut x = 0u64;
            while !s.load(Ordering::Relaxed) {
                x = x.wrapping_mul(6364136223846793005).wrapping_add(1);
                std::hint::black_box(x);
            }
        });
        Self(stop, Some(h))
    }
}

impl Drop for Load {
    fn drop(&mut self) {
        self.0.store(true, Ordering::Relaxed);
        if let Some(h) = self.1.take() {
            let _ = h.join();
        }
    }
}

fn series(name: &str) -> Series {
    Series {
        name: name.into(),
        hist: ns_histogram(),
    }
}

fn from_buckets(name: &str, v: &serde_json::Value) -> Series {
    let mut s = series(name);
    for b in v.as_array().into_iter().flatten() {
        if let (Some(val), Some(n)) = (
            b.get(0).and_then(|x| x.as_u64()),
            b.get(1).and_then(|x| x.as_u64()),
        ) {
            let _ = s.hist.record_n(val.max(1), n);
        }
    }
    s
}

fn progress(label: &str, t0: Instant, total: f64) {
    eprint!(
        "\r{label}: {:.0}/{total:.0} s   ",
        t0.elapsed().as_secs_f64()
    );
}

fn main() -> Result<()> {
    let a = Args::parse();
    if !(a.duration.is_finite() && a.duration > 0.0 && a.duration <= 86_400.0) {
        bail!("--duration {} is outside (0, 86400] s", a.duration);
    }
    if !(a.rate.is_finite() && (10.0..=10_000.0).contains(&a.rate)) {
        bail!("--rate {} is outside 10..=10000 Hz", a.rate);
    }
    let cpus = std::thread::available_parallelism()
        .map(|n| n.get())
        .unwrap_or(1);
    if a.loop_cpu >= cpus || a.harness_cpu >= cpus {
        bail!("--loop-cpu/--harness-cpu must be below {cpus}");
    }
    let load_cpu = a.harness_cpu;
    let _load = a.load.then(|| Load::start(load_cpu));
    let period = Duration::from_secs_f64(1.0 / a.rate);

    // Floors first, in the same conditions.
    eprintln!(
        "floor: raw iceoryx2 ping-pong ({} round trips per payload size)…",
        a.samples
    );
    let floor_inst = unique_instance("latency-floor");
    // Pinned exactly when the controller is (--rt pins its loop), so both run alike.
    let pair = a.rt.then_some((a.harness_cpu, a.loop_cpu));
    let raw_state = raw_pingpong(
        &floor_inst,
        core::mem::size_of::<ArmState>(),
        a.samples,
        pair,
        a.rt,
    )?;
    let raw_path = raw_pingpong(
        &floor_inst,
        core::mem::size_of::<Path>(),
        a.samples.min(5000),
        pair,
        a.rt,
    )?;
    let raw_extra = match a.payload {
        Some(n) if !(8..=16 << 20).contains(&n) => bail!("--payload {n} is outside 8..=16 MiB"),
        Some(n) => Some((
            n,
            raw_pingpong(&floor_inst, n, a.samples.min(5000), pair, a.rt)?,
        )),
        None => None,
    };
    let floor_ticks = (a.duration * a.rate) as u64;
    eprintln!("floor: bare absolute-deadline loop, {floor_ticks} ticks…");
    let bare = bare_loop(period, floor_ticks, a.rt.then_some(a.loop_cpu), a.rt)?;

    // Our stack.
    let started = a.attach.is_none();
    let instance = match &a.attach {
        Some(n) => Instance::new(n)?,
        None => unique_instance("latency"),
    };
    let out_dir = PathBuf::from("target/latency");
    std::fs::create_dir_all(&out_dir).ok();
    let stats_file = out_dir.join(format!("{}-controller.json", instance.as_str()));
    let mut daemons = Vec::new();
    if started {
        let rate = a.rate.to_string();
        let cpu = a.loop_cpu.to_string();
        let stats = stats_file.display().to_string();
        let mut args = vec![
            "--rate",
            rate.as_str(),
            "--stats-json",
            stats.as_str(),
            "--cpu",
            cpu.as_str(),
        ];
        if a.rt {
            args.push("--rt");
        }
        daemons.push(Daemon::spawn(
            "controller",
            &instance,
            &args,
            Some(&out_dir.join("controller.log")),
        )?);
        if bin("planner").is_ok() {
            daemons.push(Daemon::spawn(
                "planner",
                &instance,
                &[],
                Some(&out_dir.join("planner.log")),
            )?);
        }
    }
    if a.rt {
        pin_to(a.harness_cpu);
    }
    let t = client(&instance, "latency")?;
    wait_for_heartbeat(&t, Role::Controller, Duration::from_secs(20)).context("controller")?;
    let planner = wait_for_heartbeat(
        &t,
        Role::Planner,
        Duration::from_secs(if started { 10 } else { 1 }),
    )
    .is_ok();
    let states = t.subscriber::<ArmState>(64)?;
    let events = t.subscriber::<Event>(256)?;
    let path_sub = t.subscriber::<Path>(4)?;
    let mut path_pub = t.publisher::<Path>()?;
    let own_run_id = path_pub.run_id();
    let mut req_pub = t.publisher::<PlanRequest>()?;
    let results = t.subscriber::<PlanResult>(64)?;
    let scene = SceneFile::default_scene()?;
    let hash = Robot::new(scene.setup("canonical")?).hash();

    let mut s_state = series("ArmState delivery (ours)");
    let mut s_path = series("Path delivery, planner → here (ours)");
    let mut s_accept = series("Path published → accepting tick");
    let mut e2e_planned = series("e2e: request → path published");
    let mut e2e_accept = series("e2e: request → path accepted");
    let mut e2e_move = series("e2e: request → first moving setpoint");
    let mut e2e_done = series("e2e: request → path finished");
    let mut latest: Option<ArmState> = None;
    let mut invalid = 0u64;
    // In flight: (path_id or request_id, t_sent, accepted?, moved?)
    let mut test_path: Option<(u64, u64)> = None;
    let mut request: Option<(u64, u64, bool, bool)> = None;
    let mut next_id = 1u64;
    let mut next_send = Instant::now() + Duration::from_millis(300);
    let mut toggle = false;
    let t0 = Instant::now();
    let mut last_progress = Instant::now();
    // The ArmState and Path subscribers are polled every iteration; the rest every 64th, so
    // that the receiving side adds as little as possible to the deliveries it measures.
    let mut iteration = 0u64;
    while t0.elapsed().as_secs_f64() < a.duration {
        while let Some(sample) = states.receive()? {
            let now = monotonic_ns();
            let s = *sample.payload();
            drop(sample);
            if validate_arm_state(&s, None).is_err() {
                invalid += 1;
                continue;
            }
            s_state
                .hist
                .saturating_record(now.saturating_sub(s.header.stamp_ns).max(1));
            if let Some((rid, sent, accepted, moved)) = request.as_mut()
                && *accepted
                && !*moved
                && s.request_id == *rid
                && s.arms[1].setpoint_v.iter().any(|v| *v != 0.0)
            {
                *moved = true;
                e2e_move
                    .hist
                    .saturating_record(s.header.stamp_ns.saturating_sub(*sent).max(1));
            }
            latest = Some(s);
        }
        while let Some(p) = path_sub.receive_copy()? {
            let now = monotonic_ns();
            if validate_path(&p, None).is_ok() && p.header.run_id != own_run_id {
                // Only the planner daemon's paths: ours are the harness's own publisher.
                s_path
                    .hist
                    .saturating_record(now.saturating_sub(p.header.stamp_ns).max(1));
                if let Some((rid, sent, _, _)) = request
                    && p.request_id == rid
                {
                    e2e_planned
                        .hist
                        .saturating_record(p.header.stamp_ns.saturating_sub(sent).max(1));
                }
            }
        }
        iteration += 1;
        if !iteration.is_multiple_of(64) {
            std::hint::spin_loop();
            continue;
        }
        while let Some(e) = events.receive_copy()? {
            let Ok(v) = validate_event(&e) else { continue };
            if let Some((pid, sent)) = test_path
                && e.path_id == pid
                && matches!(v.kind, EventKind::PathAccepted | EventKind::PathRejected)
            {
                if v.kind == EventKind::PathAccepted {
                    s_accept
                        .hist
                        .saturating_record(e.t_ns.saturating_sub(sent).max(1));
                }
                if v.kind == EventKind::PathRejected {
                    test_path = None;
                }
            }
            if let Some((pid, _)) = test_path
                && e.path_id == pid
                && v.kind == EventKind::PathFinished
            {
                test_path = None;
            }
            if let Some((rid, sent, accepted, _)) = request.as_mut()
                && e.request_id == *rid
            {
                match v.kind {
                    EventKind::PathAccepted => {
                        *accepted = true;
                        e2e_accept
                            .hist
                            .saturating_record(e.t_ns.saturating_sub(*sent).max(1));
                    }
                    EventKind::PathFinished => {
                        e2e_done
                            .hist
                            .saturating_record(e.t_ns.saturating_sub(*sent).max(1));
                        request = None;
                    }
                    EventKind::PathRejected => request = None,
                    _ => {}
                }
            }
        }
        while let Some(r) = results.receive_copy()? {
            if let Some((rid, ..)) = request
                && r.request_id == rid
                && r.status != shm_types::PlanStatus::Planned.tag()
            {
                request = None;
            }
        }
        // Send the next test path or request when the arms are idle.
        if Instant::now() >= next_send
            && test_path.is_none()
            && request.is_none()
            && let Some(s) = latest
            && s.arms[1].operating_state == OperatingState::Enabled.tag()
            && s.path_id == 0
        {
            next_send = Instant::now() + Duration::from_secs_f64(a.path_every);
            toggle = !toggle;
            if planner && toggle {
                let rid = next_id;
                next_id += 1;
                let here = s.arms[1].setpoint_p;
                let mut goal = here;
                goal[0] += if rid % 4 < 2 { 0.25 } else { -0.25 };
                let sent = monotonic_ns();
                req_pub.publish_with(|m| {
                    m.request_id = rid;
                    m.client_id = 7;
                    m.seed = rid;
                    m.task = TaskKind::JointGoal.tag();
                    m.arm_mask = ArmMask::GRIPPER.bits();
                    m.scenario = Text::from_str_truncated("free_handoff");
                    m.joint_goal[1] = goal;
                    m.budget.checks = 20_000;
                    m.budget.wall_ms = 1000;
                })?;
                request = Some((rid, sent, false, false));
            } else {
                let pid = (1u64 << 40) + next_id;
                next_id += 1;
                let here = s.arms[1].setpoint_p;
                let mut m = here;
                m[0] += 0.05;
                let mut b = PathBuilder::new(pid, pid, "free_handoff").for_controller(
                    s.header.run_id,
                    s.tick,
                    hash,
                );
                b.moves(ArmMask::GRIPPER, [&here[..], &m[..], &here[..]], 0)?;
                let p = b.build();
                let sent = monotonic_ns();
                path_pub.publish(&p)?;
                test_path = Some((pid, sent));
            }
        }
        if last_progress.elapsed() > Duration::from_secs(1) {
            progress("measuring", t0, a.duration);
            last_progress = Instant::now();
        }
        std::hint::spin_loop();
    }
    eprintln!();
    drop((states, events, path_sub, path_pub, req_pub, results, t));
    for d in daemons.iter_mut().rev() {
        let _ = d.stop(Duration::from_secs(10));
    }
    let loop_stats: Option<serde_json::Value> = std::fs::read_to_string(&stats_file)
        .ok()
        .and_then(|s| serde_json::from_str(&s).ok());
    let hists = loop_stats
        .as_ref()
        .and_then(|v| v.get("loop"))
        .and_then(|l| l.get("histograms_ns"));
    let ours_late = from_buckets(
        "controller wakeup lateness (ours)",
        hists
            .map(|h| &h["lateness"])
            .unwrap_or(&serde_json::Value::Null),
    );
    let ours_period = from_buckets(
        "controller period (ours)",
        hists
            .map(|h| &h["period"])
            .unwrap_or(&serde_json::Value::Null),
    );
    let ours_compute = from_buckets(
        "controller compute per tick (ours)",
        hists
            .map(|h| &h["compute"])
            .unwrap_or(&serde_json::Value::Null),
    );
    let missed = loop_stats
        .as_ref()
        .and_then(|v| v["loop"]["missed_ticks"].as_u64());
    let ticks = loop_stats
        .as_ref()
        .and_then(|v| v["loop"]["ticks"].as_u64());

    let raw_state = Series {
        name: format!(
            "raw iceoryx2 one-way, {} B (floor)",
            core::mem::size_of::<ArmState>()
        ),
        hist: raw_state,
    };
    let raw_path = Series {
        name: format!(
            "raw iceoryx2 one-way, {} B (floor)",
            core::mem::size_of::<Path>()
        ),
        hist: raw_path,
    };
    let bare = Series {
        name: "bare deadline loop lateness (floor)".into(),
        hist: bare,
    };
    let extra = raw_extra.map(|(n, h)| Series {
        name: format!("raw iceoryx2 one-way, {n} B (floor)"),
        hist: h,
    });
    let mut ipc = vec![&s_state, &raw_state, &s_path, &raw_path, &s_accept];
    if let Some(x) = &extra {
        ipc.push(x);
    }
    let lp = [&ours_late, &bare, &ours_period, &ours_compute];
    let e2e = [&e2e_planned, &e2e_accept, &e2e_move, &e2e_done];
    println!("\n1. IPC (one way, CLOCK_MONOTONIC)\n{}", table(&ipc));
    println!(
        "2. Control loop at {} Hz{}{}\n{}",
        a.rate,
        if a.rt { ", --rt" } else { "" },
        if a.load { ", other core loaded" } else { "" },
        table(&lp)
    );
    println!(
        "   ticks {}, missed {}",
        ticks.map_or("?".into(), |t| t.to_string()),
        missed.map_or("?".into(), |m| m.to_string())
    );
    if planner {
        println!(
            "3. End to end (gripper joint-goal moves, check budget 20000)\n{}",
            table(&e2e)
        );
    } else {
        println!("3. End to end: no planner daemon ran (build it, or --attach to a full stack)");
    }
    let r_state = ratio(&s_state, &raw_state, 0.99);
    let r_path = ratio(&s_path, &raw_path, 0.99);
    let r_loop = ratio(&ours_late, &bare, 0.99);
    let period_ns = period.as_nanos() as f64;
    let b_bound = period_ns
        + if ours_late.hist.is_empty() {
            0.0
        } else {
            ours_late.hist.value_at_quantile(0.99) as f64
        };
    let b_p99 = (!s_accept.hist.is_empty()).then(|| s_accept.hist.value_at_quantile(0.99) as f64);
    let fmt = |r: Option<f64>| r.map_or("n/a".to_string(), |x| format!("{x:.2}"));
    println!(
        "ratios (p99): ArmState ours/raw {}, Path ours/raw {}, loop lateness ours/bare {}",
        fmt(r_state),
        fmt(r_path),
        fmt(r_loop)
    );
    if let Some(b) = b_p99 {
        println!(
            "(b) p99 {:.1} µs vs one period + lateness p99 = {:.1} µs",
            b / 1e3,
            b_bound / 1e3
        );
    }
    if invalid > 0 {
        println!("invalid ArmState samples: {invalid}");
    }
    let all: Vec<&Series> = ipc
        .iter()
        .chain(lp.iter())
        .chain(e2e.iter())
        .copied()
        .collect();
    let summary = serde_json::json!({
        "duration_s": a.duration, "rate_hz": a.rate, "rt": a.rt, "load": a.load, "planner": planner,
        "ticks": ticks, "missed_ticks": missed, "invalid_states": invalid,
        "ratios_p99": { "arm_state_ours_over_raw": r_state, "path_ours_over_raw": r_path, "loop_lateness_ours_over_bare": r_loop },
        "b_p99_ns": b_p99, "b_bound_ns": b_bound,
        "series": all.iter().map(|s| to_json(s)).collect::<Vec<_>>(),
        "controller": loop_stats.map(|mut v| { if let Some(l) = v.get_mut("loop").and_then(|l| l.as_object_mut()) { l.remove("histograms_ns"); } v }),
    });
    if let Some(p) = &a.json {
        std::fs::write(p, serde_json::to_string_pretty(&summary)?)
            .with_context(|| format!("writing {}", p.display()))?;
        println!("wrote {}", p.display());
    }
    if let Some(p) = &a.svg {
        std::fs::write(p, svg("latency distributions (value at quantile)", &all))?;
        println!("wrote {}", p.display());
    }
    Ok(())
}
