//! The controller daemon: the fixed-rate loop and the threads around it.
//!
//! ```text
//!  main thread (the loop, optionally SCHED_FIFO, pinned, mlockall'd)
//!    every tick: wait for the absolute deadline → commands → prepared paths →
//!                core.step (read plant → executor → checks → write plant) →
//!                ArmState (loaned in place) → events → timing histograms → heartbeat
//!  preparer    Path subscriber, validation, corridor check, timing (non-RT)
//!  telemetry   LoopStats once a second from the loop's histogram windows
//!  supervisor  controller heartbeat, planner liveness, dead-node cleanup
//!  watchdog    faults the loop when it stops ticking for 300 ms
//! ```
//!
//! The loop never blocks on a lock a non-real-time thread holds, never logs per tick and
//! never allocates in the steady state: everything it talks to is a lock-free bounded
//! channel or an atomic, and every buffer is allocated before the first tick.

use std::sync::Arc;
use std::sync::atomic::{AtomicU32, Ordering};
use std::time::Duration;

use shm_types::{
    ArmState, Command, Event, Instance, NeedleHolder, RobotLimits, Text, Transport,
    TransportOptions, monotonic_ns, shutdown, validate_command,
};
use sim_bridge::collision::World;
use sim_bridge::metric::joint_limits;
use sim_bridge::plant::{Holder, KinematicPlant, KinematicPlantConfig};
use sim_bridge::{Robot, SceneFile};

use crate::accept::AcceptContext;
use crate::core::{
    ControllerCore, CoreConfig, CoreEvent, ResetTarget, fault_code, tracking_tolerance,
};
use crate::error::{ControllerError, Result};
use crate::prepare::{Prepared, PreparerSetup, Snapshot};
use crate::rt::{RtReport, RtRequest};
use crate::telemetry::Totals;
use crate::ticker::Ticker;
use crate::watchdog::{Heart, Watchdog};

/// How the daemon runs.
#[derive(Debug, Clone)]
pub struct DaemonConfig {
    /// The stack instance.
    pub instance: Instance,
    /// The scene file.
    pub scene: SceneFile,
    /// The setup to run.
    pub setup: String,
    /// The scenario whose start the arms take at start-up (default: the scene's default
    /// scenario if it belongs to the setup, else the setup's first).
    pub scenario: Option<String>,
    /// Loop rate in Hz.
    pub rate_hz: f64,
    /// Real-time settings, if asked for.
    pub rt: Option<RtRequest>,
    /// The kinematic plant.
    pub plant: KinematicPlantConfig,
    /// The watchdog bound.
    pub watchdog: Duration,
    /// Stop after this many ticks (tests and benchmarks); `None` runs until a signal.
    pub max_ticks: Option<u64>,
}

/// How the daemon ended.
#[derive(Debug)]
pub struct ExitReport {
    /// The operating state at exit.
    pub final_mode: shm_types::OperatingState,
    /// The fault in force at exit (`core::fault_code`), if the arms were in `Fault`.
    pub final_fault: Option<u32>,
    /// Watchdog trips during the run.
    pub watchdog_trips: u64,
    /// What `--rt` got.
    pub rt: RtReport,
    /// Loop statistics.
    pub totals: Option<Totals>,
    /// Events dropped because the queue overflowed (expected 0).
    pub events_dropped: u64,
}

fn needle_holder(h: Holder) -> NeedleHolder {
    match h {
        Holder::Arm(a) => NeedleHolder::of(a),
        Holder::Both { .. } => NeedleHolder::Both,
        Holder::Free => NeedleHolder::Free,
    }
}

/// Runs the daemon until SIGINT/SIGTERM (or `max_ticks`), then brakes to rest and exits.
pub fn run(cfg: DaemonConfig) -> Result<ExitReport> {
    let world_err = |e: sim_bridge::Error| ControllerError::World(e.to_string());
    let setup = cfg.scene.setup(&cfg.setup).map_err(world_err)?.clone();
    let robot = Robot::new(&setup);
    let robot_hash = robot.hash();
    let scenarios: Vec<_> = cfg
        .scene
        .scenarios
        .iter()
        .filter(|s| s.setup == setup.name)
        .collect();
    let start_name = match &cfg.scenario {
        Some(n) => n.clone(),
        None if scenarios
            .iter()
            .any(|s| s.name == cfg.scene.default_scenario) =>
        {
            cfg.scene.default_scenario.clone()
        }
        None => scenarios
            .first()
            .map(|s| s.name.clone())
            .ok_or(ControllerError::Config {
                key: "setup",
                reason: format!("setup {:?} has no scenario to start from", setup.name),
            })?,
    };
    let start = cfg.scene.scenario(&start_name).map_err(world_err)?;
    if start.setup != setup.name {
        return Err(ControllerError::Config {
            key: "scenario",
            reason: format!(
                "scenario {start_name:?} belongs to setup {:?}, not {:?}",
                start.setup, setup.name
            ),
        });
    }
    if !(cfg.rate_hz.is_finite() && (10.0..=10_000.0).contains(&cfg.rate_hz)) {
        return Err(ControllerError::Config {
            key: "rate_hz",
            reason: format!("{} is outside 10..=10000", cfg.rate_hz),
        });
    }
    let limits = joint_limits(&setup);
    let wire_limits = RobotLimits {
        min: [limits[0].min, limits[1].min],
        max: [limits[0].max, limits[1].max],
    };
    let resets: Vec<ResetTarget> = scenarios
        .iter()
        .map(|s| ResetTarget {
            name: Text::from_str_truncated(&s.name),
            start: s.start_joints(),
        })
        .collect();
    let worlds: Vec<(String, World)> = scenarios
        .iter()
        .map(|s| (s.name.clone(), World::new(&setup, &s.obstacles)))
        .collect();

    let transport = Transport::open(&cfg.instance, "controller", TransportOptions::default())?;
    let run_id = transport.run_id();
    let mut state_pub = transport.publisher::<ArmState>()?;
    let mut event_pub = transport.publisher::<Event>()?;
    let commands = transport.subscriber::<Command>(32)?;

    let plant = KinematicPlant::new(
        &robot,
        start.start_joints(),
        setup.needle.held_by,
        cfg.plant,
    );
    let core_cfg = CoreConfig {
        limits,
        tracking_tol: tracking_tolerance(&limits, cfg.plant.lag_s, cfg.plant.noise_std),
        jaw_hold: setup.jaw.hold,
    };
    let mut core = ControllerCore::new(core_cfg, plant, &resets);

    let period_ns = (1e9 / cfg.rate_hz).round() as u64;
    let dt = period_ns as f64 * 1e-9;
    let (mut recorder, collector) =
        crate::timing::channel(period_ns, (cfg.rate_hz.round() as u64).max(1));
    let rt_flags = Arc::new(AtomicU32::new(0));
    let telemetry = crate::telemetry::spawn(
        cfg.instance.clone(),
        run_id,
        collector,
        period_ns,
        rt_flags.clone(),
    )
    .map_err(|source| ControllerError::Io {
        context: "spawning telemetry",
        source,
    })?;
    let shared = Arc::new(crate::supervisor::Shared::default());
    let supervisor =
        crate::supervisor::spawn(cfg.instance.clone(), run_id, robot_hash, shared.clone())
            .map_err(|source| ControllerError::Io {
                context: "spawning the supervisor",
                source,
            })?;
    let (link, preparer) = crate::prepare::spawn(PreparerSetup {
        instance: cfg.instance.clone(),
        run_id,
        ctx: AcceptContext {
            robot_hash,
            run_id,
            limits: wire_limits,
        },
        worlds,
        limits,
    })?;
    let heart = Arc::new(Heart::default());
    let watchdog =
        Watchdog::start(heart.clone(), cfg.watchdog).map_err(|source| ControllerError::Io {
            context: "spawning the watchdog",
            source,
        })?;

    let rt = match cfg.rt {
        Some(req) => {
            let report = crate::rt::apply(req);
            for line in report.refusals() {
                tracing::warn!("--rt: {line}");
            }
            if report.refusals().is_empty() {
                tracing::info!(
                    priority = req.priority,
                    cpu = req.cpu,
                    "real-time: SCHED_FIFO, mlockall and affinity in force"
                );
            }
            rt_flags.store(report.flags(), Ordering::Relaxed);
            report
        }
        None => RtReport::default(),
    };
    tracing::info!(
        instance = %cfg.instance, setup = %setup.name, scenario = %start_name, rate_hz = cfg.rate_hz,
        robot_hash = format!("{robot_hash:016x}"), run_id = format!("{run_id:016x}"), "controller running"
    );

    let stall_ns = cfg.watchdog.as_nanos() as u64;
    let mut stalls = 0u64;
    let mut ticker = Ticker::new(period_ns);
    let mut last_index: Option<u64> = None;
    loop {
        let tick = ticker.wait();
        let t0 = monotonic_ns();
        heart.beat(t0);
        if shutdown::requested() || cfg.max_ticks.is_some_and(|m| tick.index >= m) {
            core.shutdown();
        }
        if heart.tripped() {
            heart.acknowledge();
            core.fault(fault_code::WATCHDOG, "watchdog: the loop stopped ticking");
        }
        // A whole-process stall (SIGSTOP, a host freeze) stops the watchdog thread too; the
        // loop sees it in how far it woke past the tick that was due (the ticks it skipped).
        if tick.missed.saturating_mul(period_ns) + tick.lateness_ns() > stall_ns {
            stalls += 1;
            core.fault(
                fault_code::WATCHDOG,
                "watchdog: the loop woke more than the bound late",
            );
        }
        core.set_planner_lost(shared.planner_lost.load(Ordering::Relaxed));
        // Commands.
        while let Ok(Some(c)) = commands.receive_copy() {
            match validate_command(&c) {
                Ok(v) => core.command(v.kind, c.command_id, v.scenario),
                Err(e) => {
                    let mut detail = Text::default();
                    let _ = core::fmt::Write::write_fmt(
                        &mut detail,
                        format_args!("invalid command: {e}"),
                    );
                    core.refuse_command(c.command_id, 100 + e.code(), &detail);
                }
            }
        }
        // Prepared paths.
        while let Ok(v) = link.verdicts.try_recv() {
            match v {
                Prepared::Ready { program, setpoint } => {
                    if let Err((program, r)) = core.offer(program, &setpoint) {
                        let mut detail = Text::default();
                        r.write_detail(&mut detail);
                        core.reject(
                            program.path.path_id,
                            program.path.request_id,
                            r.code(),
                            &detail,
                        );
                        let _ = link.spares.try_send(program);
                    }
                }
                Prepared::Rejected {
                    path_id,
                    request_id,
                    code,
                    detail,
                } => core.reject(path_id, request_id, code, &detail),
            }
        }
        if let Some(spare) = core.take_spare() {
            let _ = link.spares.try_send(spare);
        }
        // The trajectory runs on nominal time: a missed tick advances it by its period too.
        let elapsed = last_index.map_or(1, |l| tick.index - l);
        last_index = Some(tick.index);
        core.step(dt * elapsed as f64, tick.index, tick.nominal_ns);
        while link.stale_snapshots.try_recv().is_ok() {}
        let _ = link.snapshots.try_send(Snapshot {
            setpoint: core.executor().setpoint().p,
            placement: *core.plant().placement(),
            // At rest is enough: a held path is replaced (preemption), and the state
            // machine has the last word at the start.
            at_rest: core.at_rest(),
        });
        publish_state(&mut state_pub, &core, tick.index, tick.nominal_ns);
        core.events().drain(|e| {
            let _ = publish_event(&mut event_pub, e, tick.index);
        });
        shared.tick.store(tick.index, Ordering::Relaxed);
        recorder.record(
            tick.woke_ns,
            tick.lateness_ns(),
            monotonic_ns().saturating_sub(t0),
            tick.missed,
        );
        if core.shutdown_complete() {
            break;
        }
    }

    // Shutdown: flush statistics, stop the threads, release shared memory.
    let final_mode = core.mode();
    let final_fault = core.fault_reason();
    let events_dropped = core.events().dropped;
    recorder.flush();
    drop(recorder);
    link.stop.store(true, Ordering::Relaxed);
    shared.stop.store(true, Ordering::Relaxed);
    drop(watchdog);
    let totals = telemetry
        .join()
        .map_err(|_| ControllerError::Thread("telemetry"))??;
    supervisor
        .join()
        .map_err(|_| ControllerError::Thread("supervisor"))??;
    drop(link);
    preparer
        .join()
        .map_err(|_| ControllerError::Thread("preparer"))??;
    Ok(ExitReport {
        final_mode,
        final_fault,
        watchdog_trips: heart.trips() + stalls,
        rt,
        totals: Some(totals),
        events_dropped,
    })
}

fn publish_state(
    p: &mut shm_types::Publisher<ArmState>,
    core: &ControllerCore,
    tick: u64,
    t_ns: u64,
) {
    let exec = core.executor();
    let sp = exec.setpoint();
    let m = core.measured();
    let rest = exec.rest_point();
    let (elapsed, left) = exec.progress();
    let mode = core.mode().tag();
    let _ = p.publish_with(|s| {
        s.tick = tick;
        s.t_nominal_ns = t_ns;
        if let Some(prog) = exec.program() {
            s.path_id = prog.path.path_id;
            s.request_id = prog.path.request_id;
        }
        s.path_time_s = elapsed;
        s.path_remaining_s = left;
        s.step = exec.step() as u32;
        s.needle_holder = needle_holder(core.holder()).tag();
        for a in 0..2 {
            let arm = &mut s.arms[a];
            arm.measured_p = m.p[a];
            arm.measured_v = m.v[a];
            arm.measured_a = m.a[a];
            arm.setpoint_p = sp.p[a];
            arm.setpoint_v = sp.v[a];
            arm.setpoint_a = sp.a[a];
            arm.rest_p = rest[a];
            arm.operating_state = mode;
        }
    });
}

fn publish_event(p: &mut shm_types::Publisher<Event>, e: &CoreEvent, tick: u64) -> Result<()> {
    p.publish_with(|m| {
        m.kind = e.kind.tag();
        m.path_id = e.path_id;
        m.request_id = e.request_id;
        m.step = e.step;
        m.arm = e.arm;
        m.reason = e.reason;
        m.value = e.value;
        m.limit = e.limit;
        m.detail = e.detail;
        m.tick = tick;
        m.t_ns = monotonic_ns();
    })?;
    Ok(())
}
