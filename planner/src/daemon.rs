//! The planner daemon: requests in, paths to the controller, results to the clients.
//!
//! ```text
//!  main thread   every ~1 ms: controller heartbeats (robot hash), ArmState (latest,
//!                buffer 1), events (needle tracking), requests → checks → plan → Path +
//!                PlanResult
//!  heartbeat     Heartbeat(Planner) at heartbeat_hz, also while a request is planned
//! ```
//!
//! # Behavior
//! - Plans from the latest *setpoint* of the controller, never the measured state, and
//!   stamps the path with the controller's run id, the tick it planned from and the robot
//!   hash.
//! - Refuses early (status `Rejected`): an invalid request, an unknown scenario or one of
//!   another setup, no controller (no heartbeat or no fresh state), a controller with another
//!   robot hash, a controller in fault, e-stop or disabled, a needle that nobody holds.
//! - Preemption: when the arms are busy, it sends `hold`, waits for `Held` and for the
//!   state to show the arms at rest, and plans from there.
//! - The needle: the planner tracks where the needle sits in its holder's jaw. A new
//!   controller run or a `Reset` event puts it back at the description's grasp rule; a
//!   handoff this planner planned moves it to the receiver's jaw as the plant does.
//! - SIGINT/SIGTERM: finishes the request at hand, stops the heartbeat, releases its shared
//!   memory and returns.

use std::sync::Arc;
use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};
use std::thread::JoinHandle;
use std::time::{Duration, Instant};

use controller::client::{Ack, CommandClient};
use shm_types::msg::heartbeat::HEARTBEAT_HZ;
use shm_types::{
    ArmState, CommandKind, Event, EventKind, FailReason, Heartbeat, Instance, NeedleHolder,
    OperatingState, Path, PlanRequest, PlanResult, PlanStats, PlanStatus, RobotLimits, Role, Text,
    Transport, TransportOptions, monotonic_ns, shutdown, validate_arm_state, validate_event,
    validate_heartbeat, validate_plan_request,
};
use sim_bridge::collision::World;
use sim_bridge::metric::joint_limits;
use sim_bridge::needle::{NeedleModel, NeedlePlacement};
use sim_bridge::plant::Joints2;
use sim_bridge::{ArmId, Robot, SceneFile};

use crate::daemon_config::PlannerConfig;
use crate::daemon_path::{LegReport, PathIds};
use crate::daemon_task::{PlanState, SetupWorlds, TaskOutcome, plan_task, terminated_by};
use crate::error::PlannerError;

/// How the daemon runs.
#[derive(Debug, Clone)]
pub struct DaemonSetup {
    /// The instance.
    pub instance: Instance,
    /// The scene.
    pub scene: SceneFile,
    /// The setup name.
    pub setup: String,
    /// Settings.
    pub config: PlannerConfig,
    /// Stop after serving this many requests (tests); `None` runs until a signal.
    pub max_requests: Option<u64>,
}

/// How the daemon ended.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct ExitReport {
    /// Requests answered.
    pub served: u64,
    /// Paths published.
    pub paths: u64,
}

/// The setup to run: the given one, else the setup of the scene's default scenario.
pub fn resolve_setup(scene: &SceneFile, setup: Option<&str>) -> Result<String, PlannerError> {
    Ok(match setup {
        Some(s) => scene.setup(s)?.name.clone(),
        None => scene.default_setup()?.name.clone(),
    })
}

/// Where the needle is, as far as this planner knows.
#[derive(Debug, Clone, Copy)]
struct NeedleTrack {
    controller_run: u64,
    placement: NeedlePlacement,
    /// A handoff path in flight and the placement it leaves.
    pending: Option<(u64, NeedlePlacement)>,
}

struct Daemon {
    cfg: PlannerConfig,
    robot: Robot,
    robot_hash: u64,
    needle: NeedleModel,
    limits: RobotLimits,
    worlds: SetupWorlds,
    scene: SceneFile,
    states: shm_types::Subscriber<ArmState>,
    events: shm_types::Subscriber<Event>,
    beats: shm_types::Subscriber<Heartbeat>,
    paths: shm_types::Publisher<Path>,
    results: shm_types::Publisher<PlanResult>,
    commands: CommandClient,
    latest: Option<ArmState>,
    controller_beat: Option<(Instant, Heartbeat)>,
    track: Option<NeedleTrack>,
    next_path: u64,
    run_id: u64,
    served: u64,
    published: u64,
}

/// Runs the daemon until SIGINT/SIGTERM (or `max_requests`).
pub fn run(setup: DaemonSetup) -> Result<ExitReport, PlannerError> {
    setup.config.validate()?;
    let s = setup.scene.setup(&setup.setup)?.clone();
    let robot = Robot::new(&s);
    let robot_hash = robot.hash();
    let lim = joint_limits(&s);
    let worlds = SetupWorlds {
        scenarios: setup
            .scene
            .scenarios
            .iter()
            .filter(|sc| sc.setup == s.name)
            .map(|sc| (sc.clone(), World::new(&s, &sc.obstacles)))
            .collect(),
    };
    // Start-up phases are timed into the "planner running" line: a restart after kill -9
    // once took a minute in the soak (docs/soak.md), and this says where.
    let t_open = Instant::now();
    let t = Transport::open(&setup.instance, "planner", TransportOptions::default())?;
    let open_ms = t_open.elapsed().as_secs_f64() * 1e3;
    let t_ports = Instant::now();
    let run_id = t.run_id();
    let served = Arc::new(AtomicU64::new(0));
    let stop = Arc::new(AtomicBool::new(false));
    let requests = t.subscriber::<PlanRequest>(64)?;
    let mut d = Daemon {
        cfg: setup.config.clone(),
        needle: NeedleModel::new(&s.needle),
        robot,
        robot_hash,
        limits: RobotLimits {
            min: [lim[0].min, lim[1].min],
            max: [lim[0].max, lim[1].max],
        },
        worlds,
        scene: setup.scene.clone(),
        states: t.subscriber::<ArmState>(1)?,
        events: t.subscriber::<Event>(256)?,
        beats: t.subscriber::<Heartbeat>(16)?,
        paths: t.publisher::<Path>()?,
        results: t.publisher::<PlanResult>()?,
        commands: CommandClient::new(&t).map_err(|e| PlannerError::Controller(e.to_string()))?,
        latest: None,
        controller_beat: None,
        track: None,
        next_path: 0,
        run_id,
        served: 0,
        published: 0,
    };
    let ports_ms = t_ports.elapsed().as_secs_f64() * 1e3;
    let t_beat = Instant::now();
    // The heartbeat starts last: a client that sees it finds every port of the daemon there
    // (requests sent earlier would be lost, since requests keep no history).
    let beat = spawn_heartbeat(
        setup.instance.clone(),
        run_id,
        robot_hash,
        setup.config.heartbeat_hz,
        served.clone(),
        stop.clone(),
    )?;
    tracing::info!(
        instance = %setup.instance,
        setup = %s.name,
        scenarios = d.worlds.scenarios.len(),
        robot_hash = format!("{robot_hash:016x}"),
        run_id = format!("{run_id:016x}"),
        open_ms = format!("{open_ms:.1}"),
        ports_ms = format!("{ports_ms:.1}"),
        heartbeat_ms = format!("{:.1}", t_beat.elapsed().as_secs_f64() * 1e3),
        "planner running"
    );
    let result = (|| -> Result<(), PlannerError> {
        while !shutdown::requested() {
            d.poll()?;
            if let Some(req) = requests.receive_copy()? {
                d.handle(&req)?;
                served.store(d.served, Ordering::Relaxed);
                if setup.max_requests.is_some_and(|m| d.served >= m) {
                    break;
                }
                continue;
            }
            std::thread::sleep(Duration::from_millis(1));
        }
        Ok(())
    })();
    stop.store(true, Ordering::Relaxed);
    let beat_result = beat
        .join()
        .map_err(|_| PlannerError::Controller("heartbeat thread panicked".into()))?;
    result?;
    beat_result?;
    tracing::info!(served = d.served, paths = d.published, "planner stopped");
    Ok(ExitReport {
        served: d.served,
        paths: d.published,
    })
}

fn spawn_heartbeat(
    instance: Instance,
    run_id: u64,
    robot_hash: u64,
    hz: u32,
    served: Arc<AtomicU64>,
    stop: Arc<AtomicBool>,
) -> Result<JoinHandle<Result<(), PlannerError>>, PlannerError> {
    // The heartbeat has its own node, so that it keeps beating while a request is planned.
    let t = Transport::open(
        &instance,
        "planner_heartbeat",
        TransportOptions {
            run_id: Some(run_id),
            ..Default::default()
        },
    )?;
    std::thread::Builder::new()
        .name("heartbeat".into())
        .spawn(move || {
            let mut p = t.publisher::<Heartbeat>()?;
            let started = monotonic_ns();
            let period = Duration::from_secs(1) / hz.max(1);
            let mut next = Instant::now();
            while !stop.load(Ordering::Relaxed) && !shutdown::requested() {
                let now = Instant::now();
                if now >= next {
                    p.publish_with(|h| {
                        h.role = Role::Planner.tag();
                        h.pid = std::process::id();
                        h.uptime_ns = monotonic_ns().saturating_sub(started);
                        h.robot_hash = robot_hash;
                        h.progress = served.load(Ordering::Relaxed);
                    })?;
                    next += period;
                    if next < now {
                        next = now + period;
                    }
                }
                std::thread::sleep(Duration::from_millis(5).min(period));
            }
            drop(p);
            drop(t);
            Ok(())
        })
        .map_err(|e| PlannerError::Controller(format!("spawning the heartbeat: {e}")))
}

impl Daemon {
    /// Drains heartbeats, state and events.
    fn poll(&mut self) -> Result<(), PlannerError> {
        while let Some(h) = self.beats.receive_copy()? {
            if validate_heartbeat(&h) == Ok(Role::Controller) {
                self.controller_beat = Some((Instant::now(), h));
            }
        }
        if let Some(s) = self.states.latest()? {
            self.latest = Some(s);
            let run = s.header.run_id;
            if self.track.is_none_or(|t| t.controller_run != run) {
                // A new controller run starts with the needle at the description's grasp.
                self.track = Some(NeedleTrack {
                    controller_run: run,
                    placement: self.needle.initial_placement(),
                    pending: None,
                });
            }
        }
        while let Some(e) = self.events.receive_copy()? {
            let Ok(v) = validate_event(&e) else { continue };
            let Some(track) = self.track.as_mut() else {
                continue;
            };
            if e.header.run_id != track.controller_run {
                continue;
            }
            match v.kind {
                EventKind::Reset => {
                    track.placement = self.needle.initial_placement();
                    track.pending = None;
                }
                EventKind::NeedleTransferred => {
                    if let Some((path_id, p)) = track.pending
                        && path_id == e.path_id
                        && v.arm == Some(p.holder)
                    {
                        track.placement = p;
                        track.pending = None;
                    }
                }
                EventKind::PathRejected | EventKind::Fault
                    if track.pending.is_some_and(|(id, _)| id == e.path_id) =>
                {
                    track.pending = None;
                }
                _ => {}
            }
        }
        Ok(())
    }

    fn reply(
        &mut self,
        req: &PlanRequest,
        status: PlanStatus,
        reason: FailReason,
        detail: &str,
        path_id: u64,
        stats: PlanStats,
    ) -> Result<(), PlannerError> {
        self.served += 1;
        match status {
            PlanStatus::Planned => {
                tracing::info!(request_id = req.request_id, path_id, detail, "planned")
            }
            _ => tracing::warn!(
                request_id = req.request_id,
                ?status,
                ?reason,
                detail,
                "request not planned"
            ),
        }
        self.results.publish_with(|r| {
            r.request_id = req.request_id;
            r.client_id = req.client_id;
            r.path_id = path_id;
            r.status = status.tag();
            r.reason = reason.tag();
            r.stats = stats;
            r.detail = Text::from_str_truncated(detail);
        })?;
        Ok(())
    }

    fn refuse(
        &mut self,
        req: &PlanRequest,
        reason: FailReason,
        detail: &str,
    ) -> Result<(), PlannerError> {
        self.reply(
            req,
            PlanStatus::Rejected,
            reason,
            detail,
            0,
            PlanStats::default(),
        )
    }

    fn handle(&mut self, req: &PlanRequest) -> Result<(), PlannerError> {
        let t0 = Instant::now();
        let v = match validate_plan_request(req, Some(&self.limits)) {
            Ok(v) => v,
            Err(e) => return self.refuse(req, FailReason::InvalidRequest, &e.to_string()),
        };
        let Some((scenario, world)) = self.worlds.get(v.scenario).cloned() else {
            return match self.scene.scenario(v.scenario) {
                Ok(sc) => {
                    let detail = format!(
                        "scenario {:?} belongs to setup {:?}; this planner runs {:?}",
                        v.scenario, sc.setup, self.robot.setup.name
                    );
                    self.refuse(req, FailReason::WrongSetup, &detail)
                }
                Err(_) => {
                    let detail = format!("no scenario {:?} in the scene", v.scenario);
                    self.refuse(req, FailReason::UnknownScenario, &detail)
                }
            };
        };
        let stale = Duration::from_millis(self.cfg.state_timeout_ms);
        // A planner that just started may not have seen the controller's first heartbeat
        // (20 Hz) or state yet: give them one supervision interval.
        let settle = Instant::now() + Duration::from_millis(250).min(stale);
        loop {
            self.poll()?;
            if (self.controller_beat.is_some() && self.latest.is_some()) || Instant::now() > settle
            {
                break;
            }
            std::thread::sleep(Duration::from_millis(1));
        }
        match self.controller_beat {
            None => {
                return self.refuse(
                    req,
                    FailReason::ControllerUnavailable,
                    "no controller heartbeat",
                );
            }
            Some((seen, _)) if seen.elapsed() > stale => {
                let detail = format!(
                    "the controller's heartbeat is {} ms old",
                    seen.elapsed().as_millis()
                );
                return self.refuse(req, FailReason::ControllerUnavailable, &detail);
            }
            Some((_, h)) if h.robot_hash != self.robot_hash => {
                let detail = format!(
                    "the controller runs robot {:016x}, this planner {:016x} ({})",
                    h.robot_hash, self.robot_hash, self.robot.setup.name
                );
                return self.refuse(req, FailReason::RobotHashMismatch, &detail);
            }
            Some(_) => {}
        }
        let mut state = match self.fresh_state(stale) {
            Ok(s) => s,
            Err((reason, detail)) => return self.refuse(req, reason, &detail),
        };
        let modes = match validate_arm_state(&state, Some(&self.limits)) {
            Ok(m) => m,
            Err(e) => {
                let detail = format!("the controller's state is invalid: {e}");
                return self.refuse(req, FailReason::ControllerUnavailable, &detail);
            }
        };
        let mode = modes.operating[0];
        match mode {
            OperatingState::Enabled => {}
            OperatingState::Holding if at_rest(&state) => {}
            OperatingState::Busy | OperatingState::Holding => {
                state = match self.preempt(stale) {
                    Ok(s) => s,
                    Err((reason, detail)) => return self.refuse(req, reason, &detail),
                };
            }
            other => {
                let detail = format!("the arms are {other:?}: clear the fault or enable first");
                return self.refuse(req, FailReason::ControllerNotReady, &detail);
            }
        }
        let holder = match NeedleHolder::from_tag(
            shm_types::Field::new("needle_holder"),
            state.needle_holder,
        ) {
            Ok(h) => h,
            Err(e) => return self.refuse(req, FailReason::ControllerUnavailable, &e.to_string()),
        };
        let Some(holder_arm) = holder.arm() else {
            let detail = format!("the needle is held by {holder:?}: reset the scenario");
            return self.refuse(req, FailReason::ControllerNotReady, &detail);
        };
        let placement = match self.track {
            Some(t) if t.placement.holder == holder_arm => t.placement,
            _ => {
                // Not tracked (this planner started after a handoff): the description's
                // grasp rule in the holder's jaw is the best estimate.
                tracing::warn!(holder = %holder_arm, "needle placement not tracked: assuming the grasp rule");
                let mut p = self.needle.initial_placement();
                p.holder = holder_arm;
                p
            }
        };
        let setpoint: Joints2 = [state.arms[0].setpoint_p, state.arms[1].setpoint_p];
        let plan_state = PlanState {
            setpoint,
            placement,
        };
        let outcome = plan_task(&v, &scenario, &world, &plan_state, &self.cfg)?;
        let mut stats = PlanStats::default();
        let elapsed = || t0.elapsed().as_nanos().min(u128::from(u64::MAX)) as u64;
        match outcome {
            TaskOutcome::Failed {
                reason,
                detail,
                legs,
            } => {
                fill_stats(&mut stats, &legs);
                stats.time_ns = elapsed();
                self.reply(req, PlanStatus::Failed, reason, &detail, 0, stats)
            }
            TaskOutcome::Planned(p) => {
                fill_stats(&mut stats, &p.plan.legs);
                stats.execution_s = p.execution_s;
                if p.plan.steps.is_empty() {
                    stats.time_ns = elapsed();
                    return self.reply(
                        req,
                        PlanStatus::Planned,
                        FailReason::None,
                        "already there",
                        0,
                        stats,
                    );
                }
                self.next_path += 1;
                // Unique per planner run and distinct between runs.
                let path_id = (self.run_id & 0xffff_ffff_0000_0000) | self.next_path;
                let ids = PathIds {
                    path_id,
                    request_id: v.request_id,
                    controller_run_id: state.header.run_id,
                    planned_from_tick: state.tick,
                    robot_hash: self.robot_hash,
                };
                let wire = match p.plan.to_wire(ids, &scenario.name) {
                    Ok(w) => w,
                    Err(e) => {
                        stats.time_ns = elapsed();
                        return self.reply(
                            req,
                            PlanStatus::Failed,
                            FailReason::PathTooLong,
                            &e.to_string(),
                            0,
                            stats,
                        );
                    }
                };
                if let (Some(h), Some(t)) = (&p.handoff, self.track.as_mut()) {
                    t.pending = Some((path_id, h.new_placement));
                }
                stats.time_ns = elapsed();
                self.paths.publish(&wire)?;
                self.published += 1;
                let detail = format!(
                    "{} steps, {} waypoints, {:.3} s to execute",
                    p.plan.steps.len(),
                    p.plan.n_waypoints(),
                    p.execution_s
                );
                self.reply(
                    req,
                    PlanStatus::Planned,
                    FailReason::None,
                    &detail,
                    path_id,
                    stats,
                )
            }
        }
    }

    /// The latest state, fresh.
    fn fresh_state(&mut self, stale: Duration) -> Result<ArmState, (FailReason, String)> {
        let Some(s) = self.latest else {
            return Err((
                FailReason::ControllerUnavailable,
                "no controller state received".into(),
            ));
        };
        let age_ns = monotonic_ns().saturating_sub(s.header.stamp_ns);
        if age_ns > stale.as_nanos() as u64 {
            return Err((
                FailReason::ControllerUnavailable,
                format!("the controller's state is {} ms old", age_ns / 1_000_000),
            ));
        }
        Ok(s)
    }

    /// Hold, wait for `Held` and for the state at rest; the state to plan from.
    fn preempt(&mut self, stale: Duration) -> Result<ArmState, (FailReason, String)> {
        let timeout = Duration::from_millis(self.cfg.hold_timeout_ms);
        tracing::info!("the arms are busy: preempting with hold");
        match self.commands.send(CommandKind::Hold, "", timeout) {
            Ok(Ack::Done(_)) => {}
            Ok(Ack::Refused(e)) => {
                return Err((
                    FailReason::ControllerNotReady,
                    format!("hold refused: {}", e.detail.display()),
                ));
            }
            Err(e) => return Err((FailReason::HoldTimeout, format!("hold: {e}"))),
        }
        let deadline = Instant::now() + timeout;
        while Instant::now() < deadline {
            if self.poll().is_err() {
                break;
            }
            if let Ok(s) = self.fresh_state(stale)
                && at_rest(&s)
            {
                return Ok(s);
            }
            std::thread::sleep(Duration::from_millis(1));
        }
        Err((
            FailReason::HoldTimeout,
            format!(
                "the arms did not come to rest within {} ms of hold",
                timeout.as_millis()
            ),
        ))
    }
}

/// True when every arm's setpoint is at rest (zero velocity, at its rest point).
fn at_rest(s: &ArmState) -> bool {
    ArmId::ALL.iter().all(|a| {
        let arm = &s.arms[a.index()];
        arm.setpoint_v.iter().all(|v| v.abs() < 1e-12)
            && arm
                .setpoint_p
                .iter()
                .zip(&arm.rest_p)
                .all(|(p, r)| (p - r).abs() < 1e-9)
    })
}

fn fill_stats(stats: &mut PlanStats, legs: &[LegReport]) {
    for l in legs {
        let s = &l.outcome.stats;
        stats.iterations += s.iterations;
        stats.tree_size += s.tree_size;
        stats.validity_checks += s.validity_checks;
        if stats.first_solution_ns == 0
            && let Some(t) = s.time_to_first_solution
        {
            stats.first_solution_ns = (t * 1e9) as u64;
        }
        stats.cost += l
            .outcome
            .simplified
            .as_ref()
            .map(|x| x.cost)
            .or(l.outcome.cost)
            .unwrap_or(0.0);
    }
    stats.terminated_by = terminated_by(legs).tag();
}

/// The heartbeat rate the daemons aim for, re-exported for the CLI's help text.
pub const DEFAULT_HEARTBEAT_HZ: u32 = HEARTBEAT_HZ;
