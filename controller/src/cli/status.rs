//! `controller status`: a live one-screen view of a running controller (arm states,
//! operating state, needle, loop statistics), or one JSON snapshot with `--json`.

use std::time::{Duration, Instant};

use shm_types::cli::CommonArgs;
use shm_types::{
    ArmState, Field, LoopStats, NeedleHolder, OperatingState, Transport, TransportOptions,
    validate_arm_state, validate_loop_stats,
};

/// Options of `controller status`.
#[derive(Debug, clap::Args)]
pub struct Args {
    #[command(flatten)]
    common: CommonArgs,
    /// Seconds to wait for the controller's state.
    #[arg(long, default_value_t = 3.0)]
    timeout: f64,
    /// Keep refreshing the screen (Ctrl-C to stop).
    #[arg(long)]
    watch: bool,
}

fn snapshot(s: &ArmState, stats: Option<&LoopStats>) -> serde_json::Value {
    let holder = NeedleHolder::from_tag(Field::new("needle_holder"), s.needle_holder).ok();
    let arms: Vec<_> = ["needle_arm", "gripper_arm"]
        .iter()
        .zip(&s.arms)
        .map(|(name, a)| {
            serde_json::json!({
                "arm": name,
                "operating_state": OperatingState::from_tag(Field::new("operating_state"), a.operating_state).ok().map(|o| format!("{o:?}")),
                "setpoint_p": a.setpoint_p, "setpoint_v": a.setpoint_v, "measured_p": a.measured_p, "rest_p": a.rest_p,
            })
        })
        .collect();
    let us = |ns: u64| ns as f64 / 1e3;
    serde_json::json!({
        "run_id": format!("{:016x}", s.header.run_id),
        "tick": s.tick,
        "path_id": s.path_id,
        "step": s.step,
        "path_time_s": s.path_time_s,
        "path_remaining_s": s.path_remaining_s,
        "needle_holder": holder.map(|h| format!("{h:?}")),
        "arms": arms,
        "loop": stats.map(|l| serde_json::json!({
            "total_ticks": l.total_ticks, "total_missed": l.total_missed,
            "period_p50_us": us(l.period_ns.p50), "period_p99_us": us(l.period_ns.p99),
            "lateness_p50_us": us(l.lateness_ns.p50), "lateness_p99_us": us(l.lateness_ns.p99), "lateness_max_us": us(l.lateness_ns.max),
            "compute_p50_us": us(l.compute_ns.p50), "compute_p99_us": us(l.compute_ns.p99),
            "rt_flags": l.rt_flags,
        })),
    })
}

fn screen(v: &serde_json::Value) -> String {
    let mut out = String::new();
    out.push_str(&format!(
        "controller run {}  tick {}  needle held by {}\n",
        v["run_id"].as_str().unwrap_or("?"),
        v["tick"],
        v["needle_holder"].as_str().unwrap_or("?")
    ));
    out.push_str(&format!(
        "path {}  step {}  t {:.3} s  left {:.3} s\n",
        v["path_id"],
        v["step"],
        v["path_time_s"].as_f64().unwrap_or(0.0),
        v["path_remaining_s"].as_f64().unwrap_or(0.0)
    ));
    for a in v["arms"].as_array().into_iter().flatten() {
        let q: Vec<String> = a["setpoint_p"]
            .as_array()
            .into_iter()
            .flatten()
            .map(|x| format!("{:+.4}", x.as_f64().unwrap_or(f64::NAN)))
            .collect();
        out.push_str(&format!(
            "{:<12} {:<9} setpoint [{}]\n",
            a["arm"].as_str().unwrap_or("?"),
            a["operating_state"].as_str().unwrap_or("?"),
            q.join(", ")
        ));
    }
    if let Some(l) = v["loop"].as_object() {
        out.push_str(&format!(
            "loop: {} ticks, {} missed; lateness p50 {:.1} µs p99 {:.1} µs max {:.1} µs; compute p99 {:.1} µs\n",
            l["total_ticks"], l["total_missed"], l["lateness_p50_us"].as_f64().unwrap_or(0.0), l["lateness_p99_us"].as_f64().unwrap_or(0.0), l["lateness_max_us"].as_f64().unwrap_or(0.0), l["compute_p99_us"].as_f64().unwrap_or(0.0)
        ));
    }
    out
}

/// Runs the subcommand; returns the exit code (1 if no controller answered).
pub fn run(a: &Args) -> anyhow::Result<i32> {
    a.common.init_tracing();
    let t = Transport::open(
        &a.common.instance()?,
        &format!("controller_status_{}", std::process::id()),
        TransportOptions::default(),
    )?;
    let states = t.subscriber::<ArmState>(1)?;
    let stats = t.subscriber::<LoopStats>(1)?;
    shm_types::shutdown::install()?;
    let deadline = Instant::now() + Duration::from_secs_f64(a.timeout.clamp(0.1, 600.0));
    let mut last_stats: Option<LoopStats> = None;
    loop {
        if let Some(l) = stats.latest()?
            && validate_loop_stats(&l).is_ok()
        {
            last_stats = Some(l);
        }
        if let Some(s) = states.latest()?
            && validate_arm_state(&s, None).is_ok()
        {
            let v = snapshot(&s, last_stats.as_ref());
            if !a.watch {
                if a.common.json {
                    shm_types::cli::print_json(&v);
                } else {
                    print!("{}", screen(&v));
                }
                return Ok(0);
            }
            print!("\x1b[2J\x1b[H{}", screen(&v));
        } else if !a.watch && Instant::now() > deadline {
            eprintln!(
                "controller status: no controller state on instance {} within {} s",
                t.instance(),
                a.timeout
            );
            return Ok(1);
        }
        if shm_types::shutdown::requested() {
            return Ok(0);
        }
        std::thread::sleep(Duration::from_millis(if a.watch { 200 } else { 5 }));
    }
}
