//! `cargo run --release -p tests --bin demo`: the needle handoff end to end.
//!
//! It builds the two daemons (a no-op when they are up to date), starts `controller run`
//! and `planner run` in the background on a fresh instance, runs
//! `planner request --scenario <default> --json` (the handoff of the default scene),
//! prints a summary (planning time, path length, execution time, handoff errors and the
//! control loop's statistics), stops the daemons with SIGTERM and checks that they exit 0
//! and leave no shared memory behind. Everything goes to `target/demo/`: `summary.json`,
//! `controller.log`, `planner.log`, `request.out`, and the recording of the handoff,
//! `handoff.mcap` (written by `sim-bridge record` in its own process), with its plots in
//! `plots/` (`sim-bridge plot`'s SVGs).
use std::path::PathBuf;
use std::process::Command;
use std::time::{Duration, Instant};

use anyhow::{Context, Result, bail};
use serde_json::{Value, json};
use shm_types::{LoopStats, Role, validate_loop_stats};
use tests::stack::{
    Daemon, bin, bin_dir, client, leftover_files, unique_instance, wait_for_heartbeat,
};

fn build_daemons() -> Result<()> {
    // Under `cargo run`, CARGO names the cargo that runs us: let it bring the daemons up to
    // date (cargo only built this binary and its libraries).
    let Ok(cargo) = std::env::var("CARGO") else {
        return Ok(());
    };
    let release = bin_dir()?.ends_with("release");
    let mut cmd = Command::new(cargo);
    cmd.args([
        "build",
        "-p",
        "controller",
        "-p",
        "planner",
        "--bins",
        "--quiet",
    ]);
    if release {
        cmd.arg("--release");
    }
    let st = cmd
        .status()
        .context("running cargo build for the daemons")?;
    if !st.success() {
        bail!("building the daemons failed ({st})");
    }
    Ok(())
}

fn pct(p: &shm_types::Percentiles) -> Value {
    json!({"p50_us": p.p50 as f64 / 1e3, "p99_us": p.p99 as f64 / 1e3, "p999_us": p.p999 as f64 / 1e3, "max_us": p.max as f64 / 1e3})
}

fn main() -> Result<()> {
    build_daemons()?;
    let out = bin_dir()?.parent().context("target dir")?.join("demo");
    std::fs::create_dir_all(&out).with_context(|| format!("creating {}", out.display()))?;
    let scene = sim_bridge::SceneFile::default_scene()?;
    let scenario = scene.default_scenario.clone();
    let instance = unique_instance("demo");
    println!(
        "demo: instance {instance}, scenario {scenario}, outputs in {}",
        out.display()
    );

    let t = client(&instance, "demo")?;
    let stats_sub = t.subscriber::<LoopStats>(16)?;
    let clog: PathBuf = out.join("controller.log");
    let plog: PathBuf = out.join("planner.log");
    let mut controller = Daemon::spawn("controller", &instance, &[], Some(&clog))?;
    wait_for_heartbeat(&t, Role::Controller, Duration::from_secs(10))
        .context("the controller did not start (see controller.log)")?;
    let mut planner = Daemon::spawn("planner", &instance, &[], Some(&plog))?;
    wait_for_heartbeat(&t, Role::Planner, Duration::from_secs(10))
        .context("the planner did not start (see planner.log)")?;
    println!(
        "demo: controller (pid {}) and planner (pid {}) running",
        controller.pid(),
        planner.pid()
    );

    let recording = recording::start(&instance, &out)?;

    let t0 = Instant::now();
    let req = Command::new(bin("planner")?)
        .args([
            "request",
            "--scenario",
            &scenario,
            "--json",
            "--timeout",
            "60",
            "--instance",
        ])
        .arg(instance.as_str())
        .output()
        .context("running planner request")?;
    let wall = t0.elapsed().as_secs_f64();
    std::fs::write(out.join("request.out"), &req.stdout)?;
    let text = String::from_utf8_lossy(&req.stdout);
    let result: Value = text
        .lines()
        .last()
        .and_then(|l| serde_json::from_str(l).ok())
        .unwrap_or_else(
            || json!({"success": false, "failure_reason": "no JSON from planner request"}),
        );
    // The loop statistics of the last full window.
    std::thread::sleep(Duration::from_millis(1100));
    let mut loop_stats = None;
    while let Some(s) = stats_sub.receive_copy()? {
        if validate_loop_stats(&s).is_ok() {
            loop_stats = Some(s);
        }
    }
    let recorded = recording::finish(recording, &out)?;
    let (cst, _) = controller_stop(&mut planner, &mut controller)?;
    // Our own node's files go with our transport.
    drop(stats_sub);
    drop(t);
    let leftovers = leftover_files(&instance);

    let f = |k: &str| result.get(k).cloned().unwrap_or(Value::Null);
    let ls = loop_stats.map(|s| {
        json!({
            "total_ticks": s.total_ticks, "total_missed": s.total_missed, "total_overruns": s.total_overruns,
            "period": pct(&s.period_ns), "lateness": pct(&s.lateness_ns), "compute": pct(&s.compute_ns),
        })
    });
    let summary = json!({
        "success": f("success"),
        "scenario": scenario,
        "instance": instance.as_str(),
        "planning_time_ms": f("planning_time_ms"),
        "path_length": f("path_length"),
        "execution_time_s": f("execution_time_s"),
        "measured_execution_s": f("measured_execution_s"),
        "handoff_position_error_mm": f("handoff_position_error_mm"),
        "handoff_axis_error_deg": f("handoff_axis_error_deg"),
        "handoff_tangent_error_deg": f("handoff_tangent_error_deg"),
        "needle_holder": f("needle_holder"),
        "failure_reason": f("failure_reason"),
        "request_wall_s": wall,
        "loop_stats": ls,
        "daemons_exit": cst,
        "leftover_shm_files": leftovers,
        "recording": recorded,
        "request": result,
    });
    std::fs::write(
        out.join("summary.json"),
        serde_json::to_string_pretty(&summary)?,
    )?;
    let num = |k: &str| f(k).as_f64().map_or("-".to_string(), |v| format!("{v:.3}"));
    println!(
        "demo: needle handoff {}",
        if f("success") == json!(true) {
            "SUCCEEDED"
        } else {
            "FAILED"
        }
    );
    println!("  planning time      {} ms", num("planning_time_ms"));
    println!(
        "  path length        {} (weighted joint metric)",
        num("path_length")
    );
    println!(
        "  execution time     {} s planned, {} s measured",
        num("execution_time_s"),
        num("measured_execution_s")
    );
    println!(
        "  handoff errors     position {} mm, axis {} deg, tangent {} deg",
        num("handoff_position_error_mm"),
        num("handoff_axis_error_deg"),
        num("handoff_tangent_error_deg")
    );
    println!("  needle held by     {}", f("needle_holder"));
    if let Some(s) = loop_stats {
        println!(
            "  control loop       {} ticks, {} missed, {} overruns; period p50 {:.1} us p99 {:.1} us max {:.1} us; compute p99 {:.1} us",
            s.total_ticks,
            s.total_missed,
            s.total_overruns,
            s.period_ns.p50 as f64 / 1e3,
            s.period_ns.p99 as f64 / 1e3,
            s.period_ns.max as f64 / 1e3,
            s.compute_ns.p99 as f64 / 1e3
        );
    }
    println!(
        "  daemons            {cst}; leftover shm files: {}",
        summary["leftover_shm_files"]
    );
    if f("failure_reason") != Value::Null {
        println!("  failure            {}", f("failure_reason"));
    }
    recording::say(&recorded);
    println!("demo: wrote {}", out.join("summary.json").display());
    if f("success") != json!(true) {
        std::process::exit(1);
    }
    Ok(())
}

/// SIGTERM to the planner, then the controller; both must exit 0.
fn controller_stop(planner: &mut Daemon, controller: &mut Daemon) -> Result<(String, ())> {
    let (ps, pt) = planner.stop(Duration::from_secs(10))?;
    let (cs, ct) = controller.stop(Duration::from_secs(10))?;
    if !ps.success() || !cs.success() {
        bail!("daemons exited with planner {ps}, controller {cs}");
    }
    Ok((
        format!(
            "planner exit 0 in {} ms, controller exit 0 in {} ms",
            pt.as_millis(),
            ct.as_millis()
        ),
        (),
    ))
}

/// The recording of the handoff: `sim-bridge record` in its own process while the request
/// runs, then `sim-bridge plot` of the file.
mod recording {
    use std::path::Path;
    use std::process::{Child, Command, Stdio};
    use std::time::{Duration, Instant};

    use anyhow::{Context, Result, bail};
    use serde_json::{Value, json};
    use shm_types::Instance;
    use tests::stack::{bin, bin_dir};

    /// Builds `sim-bridge` (under `cargo run`), starts the recorder and waits until it
    /// listens (it creates the file once its subscribers exist).
    pub fn start(instance: &Instance, out: &Path) -> Result<Child> {
        if let Ok(cargo) = std::env::var("CARGO") {
            let mut cmd = Command::new(cargo);
            cmd.args([
                "build",
                "-p",
                "sim-bridge",
                "--bin",
                "sim-bridge",
                "--quiet",
            ]);
            if bin_dir()?.ends_with("release") {
                cmd.arg("--release");
            }
            if !cmd.status().context("building sim-bridge")?.success() {
                bail!("building sim-bridge failed");
            }
        }
        let file = out.join("handoff.mcap");
        let _ = std::fs::remove_file(&file);
        let child = Command::new(bin("sim-bridge")?)
            .args(["record", "--json", "--instance", instance.as_str()])
            .arg("--out")
            .arg(&file)
            .args([
                "--meta",
                "source=demo",
                "--meta",
                "noise_seed=1",
                "--meta",
                "plan_seed=1",
                "--meta",
                "plant_noise=0",
            ])
            .stdout(Stdio::piped())
            .spawn()
            .context("spawning sim-bridge record")?;
        let t0 = Instant::now();
        while !file.exists() {
            if t0.elapsed() > Duration::from_secs(10) {
                bail!("sim-bridge record did not start");
            }
            std::thread::sleep(Duration::from_millis(5));
        }
        Ok(child)
    }

    /// SIGTERM to the recorder (it finalizes the file), then the plots.
    pub fn finish(child: Child, out: &Path) -> Result<Value> {
        // SAFETY: kill with the pid of a child we spawned and a valid signal number.
        unsafe {
            libc::kill(child.id() as i32, libc::SIGTERM);
        }
        let o = child
            .wait_with_output()
            .context("waiting for sim-bridge record")?;
        if !o.status.success() {
            bail!("sim-bridge record exited with {}", o.status);
        }
        let rec: Value = String::from_utf8_lossy(&o.stdout)
            .lines()
            .last()
            .and_then(|l| serde_json::from_str(l).ok())
            .unwrap_or(Value::Null);
        let file = out.join("handoff.mcap");
        let plots = out.join("plots");
        let p = Command::new(bin("sim-bridge")?)
            .args(["plot", "--json"])
            .arg(&file)
            .arg("--out")
            .arg(&plots)
            .output()
            .context("running sim-bridge plot")?;
        let plot: Value = String::from_utf8_lossy(&p.stdout)
            .lines()
            .last()
            .and_then(|l| serde_json::from_str(l).ok())
            .unwrap_or(Value::Null);
        if !p.status.success() {
            bail!(
                "sim-bridge plot failed: {}",
                String::from_utf8_lossy(&p.stderr)
            );
        }
        Ok(json!({
            "file": file.display().to_string(),
            "messages": rec["messages"],
            "lost": rec["lost"],
            "plots": plot["files"],
            "handoff_s": plot["handoff_s"],
        }))
    }

    /// The lines of the summary that say where the recording and the plots are.
    pub fn say(r: &Value) {
        println!(
            "  recording          {} ({} states, {} events, {} paths; lost {})",
            r["file"].as_str().unwrap_or("-"),
            r["messages"]["arm_state"],
            r["messages"]["event"],
            r["messages"]["path"],
            r["lost"]
        );
        if let Some(files) = r["plots"].as_array() {
            for f in files {
                println!("  plot               {}", f.as_str().unwrap_or("-"));
            }
        }
    }
}
