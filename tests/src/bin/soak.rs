//! `soak`: runs the daemon pair for a long time under load and faults, and checks it all along.
//!
//! ```text
//! soak --duration SECS [--json FILE] [--self-test] [--rt] [--load] [--seed N]
//! ```
//!
//! # Behavior
//! Starts a controller (`--rt` passed on) and a planner on a fresh instance, optionally a
//! busy lowest-priority thread per core (`--load`), and drives a random mix of work: joint
//! goals of either arm, needle handoffs (the planner alternates the holder), moves back to the
//! scenario start, preemptions (a request while the arms move: the planner holds first),
//! holds and resumes, e-stops with recovery, and malformed requests. Faults are injected on
//! a schedule (see [`FaultKind`]); each runs at least once in any run, however short.
//!
//! Four threads watch the stack while the main thread drives it:
//! - **state**: busy-polls `ArmState` (buffer 64): gaps per controller run (counted, not a
//!   failure), delivery latency, limits and continuity ([`tests::soak::limits`]);
//! - **monitor**: `Path`, `PlanResult`, `Event`, `Command` (no gap, no reordering within a
//!   `run_id`), `LoopStats` windows; forwards results and events to the driver;
//! - **collision**: replays every distinct received setpoint through `MotionChecker` with the
//!   needle tracked, with the contact rule of the path's active step when the path was
//!   received, else the holder-only rule;
//! - the driver samples RSS, fds and shared-memory files once a second.
//!
//! # Returns
//! Exit code 0 only when every check passed; 1 when one failed; 2 on a setup error.
//! `--self-test` feeds one limit violation and one lost `Event` into the checks, so it
//! must exit 1.

use std::collections::{BTreeMap, HashMap, VecDeque};
use std::path::PathBuf;
use std::process::{Command as Proc, Stdio};
use std::sync::atomic::{AtomicBool, AtomicI32, AtomicU64, Ordering};
use std::sync::{Arc, Mutex};
use std::thread::JoinHandle;
use std::time::{Duration, Instant};

use anyhow::{Context, Result, bail};
use clap::Parser;
use controller::accept::contact_rule;
use controller::client::{Ack, CommandClient};
use crossbeam_channel::{Receiver, Sender, TryRecvError, bounded, unbounded};
use hdrhistogram::Histogram;
use rand::{Rng, RngCore, SeedableRng};
use rand_chacha::ChaCha8Rng;
use serde_json::{Value, json};
use shm_types::{
    ArmMask, ArmState, Command, CommandKind, Event, EventKind, FailReason, Instance, LoopStats,
    NeedleHolder, OperatingState, Path, PathBuilder, PlanRequest, PlanResult, PlanStatus,
    Publisher, StepKind, TaskKind, Text, monotonic_ns, validate_event, validate_loop_stats,
    validate_path,
};
use sim_bridge::collision::World;
use sim_bridge::metric::joint_limits;
use sim_bridge::motion_check::MotionChecker;
use sim_bridge::needle::NeedleModel;
use sim_bridge::{ArmId, JointLimits, Robot, SceneFile, Setup};
use tests::floor::ns_histogram;
use tests::soak::limits::LimitCheck;
use tests::soak::load::BusyLoad;
use tests::soak::resources::{Growth, fd_count, rss_kib, shm_usage};
use tests::soak::seq::StreamOrder;
use tests::soak::steal::{StealMeter, rt_thread_cpu};
use tests::soak::verdict::Verdict;
use tests::stack::{Daemon, bin, client, leftover_files, unique_instance, wait_for_heartbeat};

/// The scenario every request runs in: the controller's default, the needle handoff.
const SCENARIO: &str = "free_handoff";
/// Warm-up share of the run before the resource baselines are taken.
const WARMUP_SHARE: f64 = 0.2;
/// RSS growth bound after warm-up, KiB.
const RSS_BOUND_KIB: i64 = 1024;
/// Missed-tick bound, as a share of ticks.
const MISSED_BOUND: f64 = 0.005;
/// How long any request may take to be answered.
const RESULT_TIMEOUT: Duration = Duration::from_secs(60);
/// How long a command may take to be acknowledged.
const ACK_TIMEOUT: Duration = Duration::from_secs(5);

#[derive(Parser, Debug)]
#[command(
    name = "soak",
    about = "Soak and fault test of the da Vinci motion stack"
)]
struct Args {
    /// Seconds of work (the faults still pending at the end run after it).
    #[arg(long, default_value_t = 600.0)]
    duration: f64,
    /// Write the summary here as JSON (it is also the last line of stdout).
    #[arg(long)]
    json: Option<PathBuf>,
    /// Inject a limit violation and a lost message into the checks: must exit non-zero.
    #[arg(long)]
    self_test: bool,
    /// Run the controller with --rt (SCHED_FIFO, mlockall, pinning).
    #[arg(long)]
    rt: bool,
    /// One busy thread per core at nice 19 / SCHED_IDLE.
    #[arg(long)]
    load: bool,
    /// Seed of the work mix.
    #[arg(long, default_value_t = 1)]
    seed: u64,
    /// Directory of the daemons' logs.
    #[arg(long, default_value = "target/soak")]
    log_dir: PathBuf,
}

/// The faults the soak injects.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord)]
enum FaultKind {
    /// `kill -9` of the planner mid-motion, then a restart.
    KillPlanner,
    /// `kill -9` of the controller mid-motion, then a restart (a new run, a reset plant).
    KillController,
    /// SIGSTOP of the planner for 1 s with a request waiting, then SIGCONT.
    StopPlanner,
    /// Random and adversarial payloads on the path service.
    GarbagePaths,
    /// A whole-process stall of the controller (SIGSTOP 0.5 s): the loop's fault path. There
    /// is no CLI for plant faults, so this and the e-stops exercise fault, hold and recovery.
    StallController,
    /// A controller started with a tiny `/dev/shm` in a private mount namespace.
    ShmExhausted,
}

impl FaultKind {
    const ALL: [FaultKind; 6] = [
        FaultKind::KillPlanner,
        FaultKind::KillController,
        FaultKind::StopPlanner,
        FaultKind::GarbagePaths,
        FaultKind::StallController,
        FaultKind::ShmExhausted,
    ];

    fn name(self) -> &'static str {
        match self {
            Self::KillPlanner => "kill9_planner",
            Self::KillController => "kill9_controller",
            Self::StopPlanner => "sigstop_planner",
            Self::GarbagePaths => "garbage_paths",
            Self::StallController => "stall_controller",
            Self::ShmExhausted => "shm_exhausted",
        }
    }
}

/// The fault schedule, in seconds from the start: the restarts inside the warm-up (so that
/// the resource baselines measure the daemons that run to the end), the rest spread over
/// the remaining run, cycling.
fn schedule(duration: f64) -> VecDeque<(f64, FaultKind)> {
    let mut s = VecDeque::new();
    s.push_back((0.05 * duration, FaultKind::KillPlanner));
    s.push_back((0.12 * duration, FaultKind::KillController));
    let rest = [
        FaultKind::GarbagePaths,
        FaultKind::StopPlanner,
        FaultKind::StallController,
        FaultKind::ShmExhausted,
    ];
    let slots = ((0.65 * duration / 15.0) as usize).max(rest.len());
    for i in 0..slots {
        let at = 0.25 * duration + 0.65 * duration * i as f64 / slots as f64;
        s.push_back((at, rest[i % rest.len()]));
    }
    s
}

/// What the threads share.
#[derive(Debug, Default)]
struct Shared {
    stop: AtomicBool,
    latest: Mutex<Option<ArmState>>,
    self_test: AtomicBool,
    /// Set once warm-up is over: the self-test injections happen after it.
    warm: AtomicBool,
    /// Scenario `Reset` commands sent: each moves the plant once within a controller run,
    /// which the limit check must not take for a jump.
    resets_sent: AtomicU64,
    /// The running controller's pid (0 before it starts).
    controller_pid: AtomicI32,
}

impl Shared {
    fn latest(&self) -> Option<ArmState> {
        self.latest.lock().ok().and_then(|g| *g)
    }
}

/// What the state thread measured.
#[derive(Debug)]
struct StateReport {
    order: StreamOrder,
    limits: LimitCheck,
    delivery: Histogram<u64>,
    runs: Vec<u64>,
    forwarded: u64,
    dropped: u64,
    /// Each time the needle fell out of a jaw within one controller run (nothing may drop it).
    needle_drops: Vec<String>,
}

fn state_thread(
    instance: Instance,
    shared: Arc<Shared>,
    limits: [JointLimits; 2],
    to_collision: Sender<ArmState>,
) -> Result<StateReport> {
    let t = client(&instance, "soak-state")?;
    let sub = t.subscriber::<ArmState>(64)?;
    let mut r = StateReport {
        order: StreamOrder::default(),
        limits: LimitCheck::new(limits),
        delivery: ns_histogram(),
        runs: Vec::new(),
        forwarded: 0,
        dropped: 0,
        needle_drops: Vec::new(),
    };
    let mut last_fwd: Option<ArmState> = None;
    let mut last_holder: Option<(u64, u32)> = None;
    let mut injected = false;
    let mut resets_seen = 0u64;
    let mut idle = 0u32;
    while !shared.stop.load(Ordering::Relaxed) {
        let Some(sample) = sub.receive()? else {
            idle += 1;
            if idle > 64 {
                // Busy-poll, but let other threads of this core run.
                std::thread::yield_now();
            } else {
                std::hint::spin_loop();
            }
            continue;
        };
        idle = 0;
        let now = monotonic_ns();
        let s = *sample.payload();
        drop(sample);
        r.delivery
            .saturating_record(now.saturating_sub(s.header.stamp_ns).max(1));
        r.order.observe(&s.header);
        if r.runs.last() != Some(&s.header.run_id) {
            r.runs.push(s.header.run_id);
        }
        // A Reset sent before this state was received: its jump comes within the command's
        // acknowledgement timeout.
        let resets = shared.resets_sent.load(Ordering::Acquire);
        while resets_seen < resets {
            resets_seen += 1;
            r.limits
                .expect_reset(s.t_nominal_ns + ACK_TIMEOUT.as_nanos() as u64);
        }
        r.limits.observe(&s);
        let free = NeedleHolder::Free.tag();
        if let Some((run, prev)) = last_holder
            && run == s.header.run_id
            && prev != free
            && s.needle_holder == free
        {
            r.needle_drops.push(format!(
                "run {:016x} tick {} path {} step {} {:?}: jaws {:.3} / {:.3}, held by {}",
                s.header.run_id,
                s.tick,
                s.path_id,
                s.step,
                mode(&s),
                s.arms[0].setpoint_p[4],
                s.arms[1].setpoint_p[4],
                holder_name(prev)
            ));
        }
        last_holder = Some((s.header.run_id, s.needle_holder));
        // Injected at once: a short self-test run may never leave its warm-up.
        if !injected && shared.self_test.load(Ordering::Relaxed) {
            // Self-test: a copy of a real state with the gripper's first joint past its limit.
            injected = true;
            let mut bad = s;
            bad.arms[1].setpoint_p[0] = limits[1].max[0] + 0.01;
            r.limits.observe(&bad);
        }
        if let Ok(mut g) = shared.latest.lock() {
            *g = Some(s);
        }
        // Replay only what changed: at rest the same state comes 1000 times a second.
        let changed = last_fwd.is_none_or(|p| {
            p.header.run_id != s.header.run_id
                || p.path_id != s.path_id
                || p.step != s.step
                || p.arms[0].setpoint_p != s.arms[0].setpoint_p
                || p.arms[1].setpoint_p != s.arms[1].setpoint_p
        });
        if changed {
            last_fwd = Some(s);
            if to_collision.try_send(s).is_ok() {
                r.forwarded += 1;
            } else {
                r.dropped += 1;
            }
        }
    }
    Ok(r)
}

/// What the collision replay found.
#[derive(Debug, Default)]
struct CollisionReport {
    checked_step_rule: u64,
    checked_holder_only: u64,
    collisions: u64,
    first: Option<String>,
}

fn collision_thread(
    setup: Setup,
    world_obstacles: sim_bridge::scene::Obstacles,
    states: Receiver<ArmState>,
    paths: Receiver<Path>,
) -> CollisionReport {
    let world = World::new(&setup, &world_obstacles);
    let needle = NeedleModel::new(&setup.needle);
    let mut r = CollisionReport::default();
    let mut known: HashMap<u64, Box<Path>> = HashMap::new();
    let mut order: VecDeque<u64> = VecDeque::new();
    let mut checker: Option<(u64, MotionChecker<'_>)> = None;
    loop {
        loop {
            match paths.try_recv() {
                Ok(p) => {
                    if validate_path(&p, None).is_ok() && !known.contains_key(&p.path_id) {
                        order.push_back(p.path_id);
                        known.insert(p.path_id, Box::new(p));
                        if order.len() > 256
                            && let Some(old) = order.pop_front()
                        {
                            known.remove(&old);
                        }
                    }
                }
                Err(TryRecvError::Empty) => break,
                Err(TryRecvError::Disconnected) => break,
            }
        }
        let s = match states.recv_timeout(Duration::from_millis(50)) {
            Ok(s) => s,
            Err(crossbeam_channel::RecvTimeoutError::Timeout) => continue,
            Err(crossbeam_channel::RecvTimeoutError::Disconnected) => break,
        };
        let q = [s.arms[0].setpoint_p, s.arms[1].setpoint_p];
        if checker
            .as_ref()
            .is_none_or(|(run, _)| *run != s.header.run_id)
        {
            // A new controller run: the plant starts again with the needle in the jaw the
            // state names, at the description's grasp.
            let holder =
                NeedleHolder::from_tag(shm_types::Field::new("needle_holder"), s.needle_holder)
                    .ok()
                    .and_then(|h| h.arm())
                    .unwrap_or(setup.needle.held_by);
            let mut placement = needle.initial_placement();
            placement.holder = holder;
            checker = Some((
                s.header.run_id,
                MotionChecker::new(&world, q, holder, placement),
            ));
        }
        let rule = known
            .get(&s.path_id)
            .filter(|_| s.path_id != 0)
            .and_then(|p| {
                let vp = validate_path(p, None).ok()?;
                let step = vp.steps().nth(s.step as usize)?;
                Some(contact_rule(&step))
            });
        match rule {
            Some(_) => r.checked_step_rule += 1,
            None => r.checked_holder_only += 1,
        }
        if let Some((_, c)) = checker.as_mut()
            && let Some(hit) = c.step(&q, rule.unwrap_or_default(), [0.0; 2])
        {
            r.collisions += 1;
            r.first.get_or_insert_with(|| {
                format!(
                    "run {:016x} tick {} path {} step {}: {}",
                    s.header.run_id, s.tick, s.path_id, s.step, hit.description
                )
            });
        }
    }
    r
}

/// One `LoopStats` window.
#[derive(Debug, Clone, Copy)]
struct Window {
    stamp_ns: u64,
    ticks: u64,
    missed: u64,
    /// Ticks' worth of time the hypervisor stole from the loop's CPU since the previous
    /// window (see `tests::soak::steal`).
    stolen: u64,
}

/// What the monitor thread saw.
#[derive(Debug, Default)]
struct MonitorReport {
    path: StreamOrder,
    result: StreamOrder,
    event: StreamOrder,
    command: StreamOrder,
    windows: Vec<Window>,
    rt_flags: u32,
}

fn monitor_thread(
    instance: Instance,
    shared: Arc<Shared>,
    results: Sender<(PlanResult, u64)>,
    events: Sender<(Event, u64)>,
    paths: Sender<Path>,
) -> Result<MonitorReport> {
    let t = client(&instance, "soak-monitor")?;
    let s_path = t.subscriber::<Path>(4)?;
    let s_result = t.subscriber::<PlanResult>(64)?;
    let s_event = t.subscriber::<Event>(256)?;
    let s_command = t.subscriber::<Command>(32)?;
    let s_stats = t.subscriber::<LoopStats>(16)?;
    let mut steal = StealMeter::new();
    let mut r = MonitorReport::default();
    let mut lost_one = false;
    while !shared.stop.load(Ordering::Relaxed) {
        while let Some(p) = s_path.receive_copy()? {
            r.path.observe(&p.header);
            let _ = paths.try_send(p);
        }
        while let Some(m) = s_result.receive_copy()? {
            r.result.observe(&m.header);
            let _ = results.send((m, monotonic_ns()));
        }
        while let Some(e) = s_event.receive_copy()? {
            // After the first event, so that the next one shows the gap.
            if !lost_one && shared.self_test.load(Ordering::Relaxed) && r.event.received > 0 {
                // Self-test: this event is "lost" to the order check (the driver still sees
                // it, so the run itself is unchanged).
                lost_one = true;
            } else {
                r.event.observe(&e.header);
            }
            let _ = events.send((e, monotonic_ns()));
        }
        while let Some(c) = s_command.receive_copy()? {
            r.command.observe(&c.header);
        }
        while let Some(s) = s_stats.receive_copy()? {
            if validate_loop_stats(&s).is_ok() {
                r.rt_flags = s.rt_flags;
                let cpu = rt_thread_cpu(shared.controller_pid.load(Ordering::Relaxed));
                let stolen_ns = steal.since_last(cpu);
                r.windows.push(Window {
                    stamp_ns: s.header.stamp_ns,
                    ticks: s.window_ticks,
                    missed: s.window_missed,
                    stolen: stolen_ns / s.nominal_period_ns.max(1),
                });
            }
        }
        std::thread::sleep(Duration::from_micros(500));
    }
    Ok(r)
}

/// A fault's record.
#[derive(Debug, Clone)]
struct FaultRecord {
    kind: FaultKind,
    injected: bool,
    survived: bool,
    detail: String,
}

/// What became of one request.
#[derive(Debug, Clone, Copy, Default)]
struct Outcome {
    result: Option<PlanResult>,
    accepted: bool,
    finished: bool,
}

fn at_rest(s: &ArmState) -> bool {
    s.arms
        .iter()
        .all(|a| a.setpoint_v.iter().all(|v| v.abs() < 1e-12))
}

fn mode(s: &ArmState) -> Option<OperatingState> {
    OperatingState::from_tag(
        shm_types::Field::new("operating_state"),
        s.arms[0].operating_state,
    )
    .ok()
}

/// The driver: the daemons, the clients, and what it expects of them.
struct Driver {
    instance: Instance,
    rt: bool,
    log_dir: PathBuf,
    controller: Daemon,
    planner: Daemon,
    controller_starts: u32,
    planner_starts: u32,
    controller_pid: Arc<AtomicI32>,
    t: shm_types::Transport,
    requests: Publisher<PlanRequest>,
    garbage: Publisher<Path>,
    commands: CommandClient,
    results_rx: Receiver<(PlanResult, u64)>,
    events_rx: Receiver<(Event, u64)>,
    shared: Arc<Shared>,
    events: Vec<Event>,
    results: HashMap<u64, PlanResult>,
    pending: HashMap<u64, u64>,
    next_id: u64,
    rng: ChaCha8Rng,
    limits: [JointLimits; 2],
    start_q: [[f64; 5]; 2],
    robot_hash: u64,
    h_result: Histogram<u64>,
    h_accept: Histogram<u64>,
    h_ack: Histogram<u64>,
    counts: BTreeMap<String, u64>,
    failures: Vec<String>,
    faults: Vec<FaultRecord>,
    t0: Instant,
    warmup: Duration,
    last_restart: Instant,
    /// Intervals (CLOCK_MONOTONIC ns) whose loop windows the missed-tick bound leaves out:
    /// the injected stalls and the controller's start-ups.
    excluded: Vec<(u64, u64)>,
    rss: [Growth; 2],
    fds: [Growth; 2],
    shm_files: Growth,
    shm_bytes: Growth,
    commands_sent: u64,
    commands_unacked: u64,
    bad_requests: u64,
    bad_requests_ok: u64,
    /// Restart faults still to come: the resource baselines wait for them.
    restarts_left: usize,
}

impl Driver {
    fn count(&mut self, what: &str) {
        *self.counts.entry(what.to_string()).or_default() += 1;
    }

    fn fail(&mut self, what: String) {
        eprintln!(
            "soak: [{:7.1} s] FAILED EXPECTATION: {what}",
            self.t0.elapsed().as_secs_f64()
        );
        self.failures
            .push(format!("{:.1} s: {what}", self.t0.elapsed().as_secs_f64()));
    }

    fn note(&self, what: &str) {
        eprintln!("soak: [{:7.1} s] {what}", self.t0.elapsed().as_secs_f64());
    }

    fn pump(&mut self) {
        while let Ok((r, at)) = self.results_rx.try_recv() {
            if let Some(sent) = self.pending.remove(&r.request_id) {
                self.h_result
                    .saturating_record(at.saturating_sub(sent).max(1));
                self.results.insert(r.request_id, r);
            }
        }
        while let Ok((e, _)) = self.events_rx.try_recv() {
            if self.events.len() > 20_000 {
                self.events.drain(..10_000);
            }
            self.events.push(e);
        }
    }

    /// Forget the events seen so far: the next waits look at what comes after.
    fn begin(&mut self) {
        self.pump();
        self.events.clear();
    }

    fn wait_event(
        &mut self,
        timeout: Duration,
        pred: impl Fn(&Event, EventKind) -> bool,
    ) -> Option<Event> {
        let deadline = Instant::now() + timeout;
        loop {
            self.pump();
            if let Some(e) = self
                .events
                .iter()
                .find(|e| validate_event(e).is_ok_and(|v| pred(e, v.kind)))
            {
                return Some(*e);
            }
            if Instant::now() > deadline {
                return None;
            }
            std::thread::sleep(Duration::from_millis(1));
        }
    }

    fn wait_state(
        &mut self,
        timeout: Duration,
        pred: impl Fn(&ArmState) -> bool,
    ) -> Option<ArmState> {
        let deadline = Instant::now() + timeout;
        loop {
            self.pump();
            if let Some(s) = self.shared.latest()
                && pred(&s)
            {
                return Some(s);
            }
            if Instant::now() > deadline {
                return None;
            }
            std::thread::sleep(Duration::from_millis(2));
        }
    }

    fn wait_result(&mut self, id: u64, timeout: Duration) -> Option<PlanResult> {
        let deadline = Instant::now() + timeout;
        loop {
            self.pump();
            if let Some(r) = self.results.remove(&id) {
                return Some(r);
            }
            if Instant::now() > deadline {
                return None;
            }
            std::thread::sleep(Duration::from_millis(1));
        }
    }

    /// Resets the scenario after a needle drop (sim-only), then waits for the needle to be
    /// held again.
    fn reset_dropped_needle(&mut self) {
        self.note("the needle was dropped: resetting the scenario");
        self.count("needle_resets");
        self.shared.resets_sent.fetch_add(1, Ordering::Release);
        self.commands_sent += 1;
        if let Err(e) = self
            .commands
            .send(CommandKind::Reset, SCENARIO, ACK_TIMEOUT)
        {
            self.commands_unacked += 1;
            self.fail(format!("Reset after a needle drop not acknowledged: {e}"));
        }
        if self
            .wait_state(Duration::from_secs(5), |s| {
                s.needle_holder != NeedleHolder::Free.tag()
            })
            .is_none()
        {
            self.fail("the needle is still dropped 5 s after a reset".into());
            std::thread::sleep(Duration::from_secs(1));
        }
    }

    fn command(&mut self, kind: CommandKind) -> Option<Ack> {
        self.commands_sent += 1;
        let t = Instant::now();
        match self.commands.send(kind, "", ACK_TIMEOUT) {
            Ok(a) => {
                self.h_ack
                    .saturating_record(t.elapsed().as_nanos().max(1) as u64);
                Some(a)
            }
            Err(e) => {
                self.commands_unacked += 1;
                self.fail(format!("{kind:?} not acknowledged: {e}"));
                None
            }
        }
    }

    /// Sends a request; `fill` writes the task.
    fn request(&mut self, fill: impl FnOnce(&mut PlanRequest)) -> Result<u64> {
        let id = self.next_id;
        self.next_id += 1;
        self.pending.insert(id, monotonic_ns());
        self.requests.publish_with(|m| {
            m.request_id = id;
            m.client_id = 9;
            m.seed = id;
            m.scenario = Text::from_str_truncated(SCENARIO);
            m.budget.wall_ms = 5000;
            fill(m);
        })?;
        self.count("requests_sent");
        Ok(id)
    }

    /// Waits for the result of `id`, then for its path to be accepted and, if `finish`,
    /// finished.
    fn follow(&mut self, id: u64, finish: bool) -> Outcome {
        let mut o = Outcome::default();
        let Some(r) = self.wait_result(id, RESULT_TIMEOUT) else {
            self.fail(format!(
                "request {id}: no PlanResult within {RESULT_TIMEOUT:?}"
            ));
            return o;
        };
        o.result = Some(r);
        if r.status != PlanStatus::Planned.tag() {
            self.count("requests_not_planned");
            return o;
        }
        self.count("requests_planned");
        if r.path_id == 0 {
            o.accepted = true;
            o.finished = true;
            return o;
        }
        let pid = r.path_id;
        let sent = monotonic_ns();
        let Some(e) = self.wait_event(Duration::from_secs(10), |e, k| {
            e.path_id == pid && matches!(k, EventKind::PathAccepted | EventKind::PathRejected)
        }) else {
            self.fail(format!(
                "path {pid:x}: neither accepted nor rejected within 10 s"
            ));
            return o;
        };
        if e.kind == EventKind::PathRejected.tag() {
            self.fail(format!(
                "planner path {pid:x} rejected ({}): {}",
                e.reason,
                e.detail.display()
            ));
            return o;
        }
        self.h_accept
            .saturating_record(e.t_ns.saturating_sub(r.header.stamp_ns.min(sent)).max(1));
        o.accepted = true;
        if finish {
            let limit = Duration::from_secs_f64(r.stats.execution_s * 3.0 + 15.0);
            if self
                .wait_event(limit, |e, k| {
                    e.path_id == pid && k == EventKind::PathFinished
                })
                .is_some()
            {
                o.finished = true;
                self.count("paths_finished");
            } else {
                self.fail(format!("path {pid:x}: not finished within {limit:?}"));
            }
        }
        o
    }

    /// Waits until the arms are at rest and take paths; recovers (and fails) when the
    /// controller faulted by itself.
    fn settle(&mut self) -> Option<ArmState> {
        let s = self.wait_state(Duration::from_secs(30), |s| {
            at_rest(s) && !matches!(mode(s), Some(OperatingState::Busy))
        });
        let Some(s) = s else {
            self.fail("the arms did not come to rest within 30 s".into());
            return None;
        };
        match mode(&s) {
            Some(OperatingState::Enabled | OperatingState::Holding) => Some(s),
            other => {
                self.fail(format!("controller in {other:?} without a fault injected"));
                self.recover();
                self.shared.latest()
            }
        }
    }

    /// clear-fault (retried while braking), then enable.
    fn recover(&mut self) -> bool {
        let deadline = Instant::now() + Duration::from_secs(10);
        loop {
            match self.command(CommandKind::ClearFault) {
                Some(Ack::Done(_)) => break,
                Some(Ack::Refused(e)) if Instant::now() < deadline => {
                    if !e.detail.display().contains("braking") {
                        // Nothing to clear (already enabled) is fine.
                        if e.detail.display().contains("no fault") {
                            break;
                        }
                    }
                    std::thread::sleep(Duration::from_millis(50));
                }
                _ => return false,
            }
        }
        matches!(self.command(CommandKind::Enable), Some(Ack::Done(_)))
            && self
                .wait_state(Duration::from_secs(5), |s| {
                    mode(s) == Some(OperatingState::Enabled)
                })
                .is_some()
    }

    fn random_goal(&mut self, arm: ArmId, s: &ArmState, far: bool) -> [f64; 5] {
        let i = arm.index();
        let base = self.start_q[i];
        let r = if far {
            [0.35, 0.2, 0.2, 0.015, 0.0]
        } else {
            [0.2, 0.12, 0.12, 0.01, 0.0]
        };
        let mut g = s.arms[i].setpoint_p;
        let l = self.limits[i];
        for j in 0..4 {
            let m = 0.05 * (l.max[j] - l.min[j]);
            let v = base[j] + self.rng.random_range(-1.0..=1.0) * r[j];
            g[j] = v.clamp(l.min[j] + m, l.max[j] - m);
        }
        if far {
            // Far from where it is, so that the move lasts.
            g[0] = if s.arms[i].setpoint_p[0] > base[0] {
                base[0] - r[0]
            } else {
                base[0] + r[0]
            }
            .clamp(l.min[0], l.max[0]);
        }
        g
    }

    fn joint_goal(&mut self, arm: ArmId, far: bool) -> Result<Option<(u64, Outcome)>> {
        let Some(s) = self.settle() else {
            return Ok(None);
        };
        let g = self.random_goal(arm, &s, far);
        self.begin();
        let id = self.request(|m| {
            m.task = TaskKind::JointGoal.tag();
            m.arm_mask = ArmMask::single(arm).bits();
            m.joint_goal[arm.index()] = g;
        })?;
        Ok(Some((id, Outcome::default())))
    }

    // ---------------------------------------------------------------------------------
    // The work mix.
    // ---------------------------------------------------------------------------------

    fn op_move(&mut self, arm: ArmId) -> Result<()> {
        if let Some((id, _)) = self.joint_goal(arm, false)? {
            let o = self.follow(id, true);
            if o.finished {
                self.count(&format!("moves_{}", arm.name()));
            }
        }
        Ok(())
    }

    fn op_handoff(&mut self) -> Result<()> {
        let Some(before) = self.settle() else {
            return Ok(());
        };
        self.begin();
        let id = self.request(|m| m.task = TaskKind::Handoff.tag())?;
        let o = self.follow(id, true);
        if o.finished && o.result.is_some_and(|r| r.path_id != 0) {
            let Some(after) = self.wait_state(Duration::from_secs(2), at_rest) else {
                return Ok(());
            };
            let dir = format!(
                "handoffs_{}_to_{}",
                holder_name(before.needle_holder),
                holder_name(after.needle_holder)
            );
            if before.needle_holder == after.needle_holder {
                self.fail(format!(
                    "handoff {id} finished but the needle stayed ({dir})"
                ));
            } else if self
                .wait_event(Duration::from_millis(200), |_, k| {
                    k == EventKind::NeedleTransferred
                })
                .is_none()
            {
                self.fail(format!("handoff {id}: no NeedleTransferred event"));
            } else {
                self.count(&dir);
            }
        }
        Ok(())
    }

    fn op_start(&mut self) -> Result<()> {
        if self.settle().is_none() {
            return Ok(());
        }
        self.begin();
        let id = self.request(|m| m.task = TaskKind::ScenarioStart.tag())?;
        if self.follow(id, true).finished {
            self.count("moves_to_start");
        }
        Ok(())
    }

    fn op_preempt(&mut self) -> Result<()> {
        let Some((a, _)) = self.joint_goal(ArmId::Gripper, true)? else {
            return Ok(());
        };
        let oa = self.follow(a, false);
        if !oa.accepted {
            return Ok(());
        }
        std::thread::sleep(Duration::from_millis(self.rng.random_range(50..250)));
        let Some(s) = self.shared.latest() else {
            return Ok(());
        };
        let g = self.random_goal(ArmId::Gripper, &s, false);
        let busy = mode(&s) == Some(OperatingState::Busy);
        let b = self.request(|m| {
            m.task = TaskKind::JointGoal.tag();
            m.arm_mask = ArmMask::GRIPPER.bits();
            m.joint_goal[1] = g;
        })?;
        let ob = self.follow(b, true);
        let held = self
            .wait_event(Duration::ZERO, |_, k| k == EventKind::HoldStarted)
            .is_some();
        if ob.finished && busy && held {
            self.count("preemptions");
        }
        Ok(())
    }

    fn op_hold_resume(&mut self) -> Result<()> {
        let Some((id, _)) = self.joint_goal(ArmId::Gripper, true)? else {
            return Ok(());
        };
        let o = self.follow(id, false);
        if !o.accepted {
            return Ok(());
        }
        let pid = o.result.map_or(0, |r| r.path_id);
        std::thread::sleep(Duration::from_millis(self.rng.random_range(50..200)));
        match self.command(CommandKind::Hold) {
            Some(Ack::Done(_)) => {}
            Some(Ack::Refused(e)) => {
                self.fail(format!("hold refused mid-path: {}", e.detail.display()));
                return Ok(());
            }
            None => return Ok(()),
        }
        let Some(h1) = self.wait_state(Duration::from_secs(5), at_rest) else {
            self.fail("not at rest after Held".into());
            return Ok(());
        };
        std::thread::sleep(Duration::from_millis(200));
        if let Some(h2) = self.shared.latest()
            && h2.header.run_id == h1.header.run_id
            && (h2.arms[0].setpoint_p != h1.arms[0].setpoint_p
                || h2.arms[1].setpoint_p != h1.arms[1].setpoint_p)
        {
            self.fail("the arms moved while held".into());
        }
        let was_holding = mode(&h1) == Some(OperatingState::Holding) && h1.path_id == pid;
        match self.command(CommandKind::Resume) {
            Some(Ack::Done(_)) => {
                if self
                    .wait_event(Duration::from_secs(30), |e, k| {
                        e.path_id == pid && k == EventKind::PathFinished
                    })
                    .is_some()
                    && was_holding
                {
                    self.count("holds_resumed");
                } else if was_holding {
                    self.fail(format!("path {pid:x} not finished after resume"));
                }
            }
            // The path had finished before the hold: nothing to resume.
            Some(Ack::Refused(_)) if !was_holding => self.count("holds_after_finish"),
            Some(Ack::Refused(e)) => self.fail(format!("resume refused: {}", e.detail.display())),
            None => {}
        }
        Ok(())
    }

    fn op_estop(&mut self) -> Result<()> {
        let Some((id, _)) = self.joint_goal(ArmId::Gripper, true)? else {
            return Ok(());
        };
        let o = self.follow(id, false);
        if !o.accepted {
            return Ok(());
        }
        std::thread::sleep(Duration::from_millis(self.rng.random_range(50..200)));
        if !matches!(self.command(CommandKind::EStop), Some(Ack::Done(_))) {
            self.fail("estop not done".into());
            return Ok(());
        }
        let Some(s) = self.wait_state(Duration::from_secs(5), |s| {
            at_rest(s) && mode(s) == Some(OperatingState::EStopped)
        }) else {
            self.fail("not at rest and EStopped within 5 s of estop".into());
            return Ok(());
        };
        // Held safely, and it says why: a request is refused while e-stopped.
        let r = self.request(|m| {
            m.task = TaskKind::ScenarioStart.tag();
        })?;
        match self.wait_result(r, RESULT_TIMEOUT) {
            Some(res)
                if res.status == PlanStatus::Rejected.tag()
                    && res.reason == FailReason::ControllerNotReady.tag() => {}
            Some(res) => self.fail(format!(
                "request while e-stopped: status {} reason {} ({})",
                res.status,
                res.reason,
                res.detail.display()
            )),
            None => self.fail(format!("request {r} while e-stopped: no answer")),
        }
        if let Some(s2) = self.shared.latest()
            && s2.header.run_id == s.header.run_id
            && (s2.arms[1].setpoint_p != s.arms[1].setpoint_p
                || s2.path_id != 0 && s2.path_id != s.path_id)
        {
            self.fail("the arms moved while e-stopped".into());
        }
        if self.recover() {
            self.count("estops_recovered");
        } else {
            self.fail("no recovery from e-stop".into());
        }
        Ok(())
    }

    fn op_bad_requests(&mut self) -> Result<()> {
        /// Writes one malformation into a request.
        type Corruption = Box<dyn Fn(&mut PlanRequest)>;
        let Some(before) = self.settle() else {
            return Ok(());
        };
        self.begin();
        let nan = f64::NAN;
        let cases: [(&str, Corruption); 8] = [
            ("task tag 99", Box::new(|m| m.task = 99)),
            (
                "NaN goal",
                Box::new(move |m| {
                    m.task = TaskKind::JointGoal.tag();
                    m.arm_mask = ArmMask::GRIPPER.bits();
                    m.joint_goal[1] = [nan; 5];
                }),
            ),
            (
                "goal outside the limits",
                Box::new(|m| {
                    m.task = TaskKind::JointGoal.tag();
                    m.arm_mask = ArmMask::GRIPPER.bits();
                    m.joint_goal[1] = [100.0; 5];
                }),
            ),
            (
                "arm mask 12",
                Box::new(|m| {
                    m.task = TaskKind::JointGoal.tag();
                    m.arm_mask = 12;
                }),
            ),
            (
                "unknown scenario",
                Box::new(|m| {
                    m.task = TaskKind::Handoff.tag();
                    m.scenario = Text::from_str_truncated("no_such_scenario");
                }),
            ),
            (
                "empty scenario",
                Box::new(|m| {
                    m.task = TaskKind::Handoff.tag();
                    m.scenario = Text::default();
                }),
            ),
            (
                "unknown flags",
                Box::new(|m| {
                    m.task = TaskKind::Handoff.tag();
                    m.flags = 0x8000_0000;
                }),
            ),
            (
                "tip goal NaN",
                Box::new(move |m| {
                    m.task = TaskKind::TipGoal.tag();
                    m.arm_mask = ArmMask::GRIPPER.bits();
                    m.tip_goal = [nan, 0.0, 0.0];
                }),
            ),
        ];
        let pick = self.rng.random_range(0..cases.len());
        for (k, (what, fill)) in cases.iter().enumerate() {
            // Each pass sends three of them, so every kind comes often.
            if (k + pick) % 3 != 0 {
                continue;
            }
            self.bad_requests += 1;
            let id = self.request(|m| fill(m))?;
            match self.wait_result(id, RESULT_TIMEOUT) {
                Some(r)
                    if r.status != PlanStatus::Planned.tag()
                        && r.path_id == 0
                        && !r.detail.display().is_empty() =>
                {
                    self.bad_requests_ok += 1
                }
                Some(r) => self.fail(format!(
                    "bad request ({what}) answered status {} path {:x}: {}",
                    r.status,
                    r.path_id,
                    r.detail.display()
                )),
                None => self.fail(format!("bad request ({what}): no answer")),
            }
        }
        if let Some(after) = self.shared.latest()
            && after.header.run_id == before.header.run_id
            && (after.arms[0].setpoint_p != before.arms[0].setpoint_p
                || after.arms[1].setpoint_p != before.arms[1].setpoint_p
                || after.path_id != before.path_id)
        {
            self.fail("the arms moved after bad requests".into());
        }
        if self
            .wait_event(Duration::ZERO, |_, k| k == EventKind::PathAccepted)
            .is_some()
        {
            self.fail("a path was accepted after bad requests".into());
        }
        Ok(())
    }

    // ---------------------------------------------------------------------------------
    // Faults.
    // ---------------------------------------------------------------------------------

    fn spawn_controller(&mut self) -> Result<()> {
        self.controller_starts += 1;
        let log = self
            .log_dir
            .join(format!("controller-{}.log", self.controller_starts));
        let args: &[&str] = if self.rt { &["--rt"] } else { &[] };
        self.controller = Daemon::spawn("controller", &self.instance, args, Some(&log))?;
        self.controller_pid
            .store(self.controller.pid(), Ordering::Relaxed);
        self.shared
            .controller_pid
            .store(self.controller.pid(), Ordering::Relaxed);
        Ok(())
    }

    fn spawn_planner(&mut self) -> Result<()> {
        self.planner_starts += 1;
        let log = self
            .log_dir
            .join(format!("planner-{}.log", self.planner_starts));
        self.planner = Daemon::spawn("planner", &self.instance, &[], Some(&log))?;
        Ok(())
    }

    fn restarted(&mut self, which: usize) {
        self.last_restart = Instant::now();
        if self.rss[which].baseline.is_some() {
            self.note("a daemon was replaced after warm-up: its resource baseline starts again");
        }
        self.rss[which].rebase();
        self.fds[which].rebase();
    }

    fn fault(&mut self, kind: FaultKind) -> Result<()> {
        self.note(&format!("fault: {}", kind.name()));
        let before = self.failures.len();
        let (injected, detail) = match kind {
            FaultKind::KillPlanner => self.fault_kill_planner()?,
            FaultKind::KillController => self.fault_kill_controller()?,
            FaultKind::StopPlanner => self.fault_stop_planner()?,
            FaultKind::GarbagePaths => self.fault_garbage()?,
            FaultKind::StallController => self.fault_stall()?,
            FaultKind::ShmExhausted => self.fault_shm(),
        };
        if matches!(kind, FaultKind::KillPlanner | FaultKind::KillController) {
            self.restarts_left = self.restarts_left.saturating_sub(1);
        }
        let survived = injected && self.failures.len() == before;
        if !survived {
            self.note(&format!("fault {} NOT survived: {detail}", kind.name()));
        }
        self.faults.push(FaultRecord {
            kind,
            injected,
            survived,
            detail,
        });
        Ok(())
    }

    /// A long gripper move, accepted; the path id.
    fn moving(&mut self) -> Result<Option<(u64, PlanResult)>> {
        let Some((id, _)) = self.joint_goal(ArmId::Gripper, true)? else {
            return Ok(None);
        };
        let o = self.follow(id, false);
        match (o.accepted, o.result) {
            (true, Some(r)) if r.path_id != 0 => Ok(Some((r.path_id, r))),
            _ => Ok(None),
        }
    }

    fn fault_kill_planner(&mut self) -> Result<(bool, String)> {
        let mid = self.moving()?;
        self.planner.kill9()?;
        let lost = self
            .wait_event(Duration::from_secs(3), |_, k| k == EventKind::PlannerLost)
            .is_some();
        if !lost {
            self.fail("no PlannerLost within 3 s of kill -9".into());
        }
        if let Some((pid, r)) = mid {
            // The current path finishes, then the arms hold.
            let limit = Duration::from_secs_f64(r.stats.execution_s * 3.0 + 15.0);
            if self
                .wait_event(limit, |e, k| {
                    e.path_id == pid && k == EventKind::PathFinished
                })
                .is_none()
            {
                self.fail("the path running at the planner's death did not finish".into());
            }
        }
        self.spawn_planner()?;
        self.restarted(1);
        let t_spawn = Instant::now();
        let mut back = self
            .wait_event(Duration::from_secs(30), |_, k| k == EventKind::PlannerBack)
            .is_some();
        let mut stalled = String::new();
        if !back {
            // A restart after kill -9 once stalled for a minute in CI: iceoryx2's node files
            // on a disk under writeback, before they moved to tmpfs (docs/soak.md). Should it
            // recur, say where it waits and for how long; only a planner that never comes up
            // fails.
            let waits = thread_waits(self.planner.pid() as u32);
            back = self
                .wait_event(Duration::from_secs(90), |_, k| k == EventKind::PlannerBack)
                .is_some();
            stalled = format!(
                "; the restart stalled: {} after {:.1} s (threads waiting in: {waits} at 30 s)",
                if back { "back" } else { "not back" },
                t_spawn.elapsed().as_secs_f64()
            );
            self.note(&format!("planner restart stalled{stalled}"));
            if !back {
                self.fail(format!(
                    "no PlannerBack within 120 s of the restart{stalled}"
                ));
            }
        }
        let ok = match self.joint_goal(ArmId::Gripper, false)? {
            Some((id, _)) => self.follow(id, true).finished,
            None => false,
        };
        if !ok {
            self.fail("no motion planned after the planner restart".into());
        }
        Ok((
            true,
            format!(
                "killed {} motion; PlannerLost {lost}, PlannerBack {back}, planning after restart {ok}{stalled}",
                if mid.is_some() { "mid" } else { "without" }
            ),
        ))
    }

    fn fault_kill_controller(&mut self) -> Result<(bool, String)> {
        let mid = self.moving()?;
        let old_run = self.shared.latest().map_or(0, |s| s.header.run_id);
        let t_kill = monotonic_ns();
        self.controller.kill9()?;
        self.spawn_controller()?;
        self.restarted(0);
        let Some(s) = self.wait_state(Duration::from_secs(30), |s| s.header.run_id != old_run)
        else {
            self.fail("no state from the restarted controller within 30 s".into());
            return Ok((true, "restarted controller sent no state".into()));
        };
        // Requests wait for the new run's heartbeat: it goes out once every port is open.
        let beats = self.t.subscriber::<shm_types::Heartbeat>(16)?;
        let deadline = Instant::now() + Duration::from_secs(20);
        let mut beat = false;
        while !beat && Instant::now() < deadline {
            while let Some(h) = beats.receive_copy()? {
                beat |= h.header.run_id == s.header.run_id;
            }
            std::thread::sleep(Duration::from_millis(5));
        }
        if !beat {
            self.fail("no heartbeat from the restarted controller".into());
        }
        self.excluded.push((t_kill, monotonic_ns() + 2_000_000_000));
        let reset = (0..2)
            .all(|a| (0..5).all(|j| (s.arms[a].setpoint_p[j] - self.start_q[a][j]).abs() < 1e-9))
            && s.needle_holder == NeedleHolder::NeedleArm.tag()
            && mode(&s) == Some(OperatingState::Enabled);
        if !reset {
            self.fail("the restarted controller is not Enabled at the scenario start".into());
        }
        // The planner plans for the new run by itself (its first requests may find no
        // fresh controller state yet: those are answered and retried).
        let mut ok = false;
        for _ in 0..5 {
            let Some((id, _)) = self.joint_goal(ArmId::Gripper, false)? else {
                break;
            };
            let o = self.follow(id, true);
            if o.finished {
                ok = true;
                break;
            }
            if o.result
                .is_some_and(|r| r.reason != FailReason::ControllerUnavailable.tag())
            {
                break;
            }
            std::thread::sleep(Duration::from_millis(500));
        }
        if !ok {
            self.fail("no motion after the controller restart".into());
        }
        Ok((
            true,
            format!(
                "killed {} motion; new run {:016x} reset to the start {reset}; motion after restart {ok}",
                if mid.is_some() { "mid" } else { "without" },
                s.header.run_id
            ),
        ))
    }

    fn fault_stop_planner(&mut self) -> Result<(bool, String)> {
        let Some(s) = self.settle() else {
            return Ok((false, "not at rest".into()));
        };
        self.begin();
        self.planner.signal(libc::SIGSTOP);
        let lost = self
            .wait_event(Duration::from_secs(3), |_, k| k == EventKind::PlannerLost)
            .is_some();
        let g = self.random_goal(ArmId::Gripper, &s, false);
        let id = self.request(|m| {
            m.task = TaskKind::JointGoal.tag();
            m.arm_mask = ArmMask::GRIPPER.bits();
            m.joint_goal[1] = g;
        })?;
        std::thread::sleep(Duration::from_millis(700));
        let early = self.results.contains_key(&id) || {
            self.pump();
            self.results.contains_key(&id)
        };
        self.planner.signal(libc::SIGCONT);
        if !lost {
            self.fail("no PlannerLost within 3 s of SIGSTOP".into());
        }
        if early {
            self.fail("a stopped planner answered".into());
        }
        let back = self
            .wait_event(Duration::from_secs(10), |_, k| k == EventKind::PlannerBack)
            .is_some();
        if !back {
            self.fail("no PlannerBack within 10 s of SIGCONT".into());
        }
        let o = self.follow(id, true);
        let answered = o.result.is_some();
        Ok((
            true,
            format!(
                "PlannerLost {lost}, PlannerBack {back}, the waiting request answered {answered}, planned {}",
                o.finished
            ),
        ))
    }

    fn fault_garbage(&mut self) -> Result<(bool, String)> {
        let Some(s) = self.settle() else {
            return Ok((false, "not at rest".into()));
        };
        let (run, tick) = (s.header.run_id, s.tick);
        let here = s.arms[1].setpoint_p;
        let mut there = here;
        there[0] += 0.05;
        let valid = |pid: u64| -> Result<Path> {
            let mut b =
                PathBuilder::new(pid, pid, SCENARIO).for_controller(run, tick, self.robot_hash);
            b.moves(ArmMask::GRIPPER, [&here[..], &there[..], &here[..]], 0)?;
            Ok(b.build())
        };
        let mut cases: Vec<(&str, Path, bool)> = Vec::new();
        for _ in 0..3 {
            let mut p = shm_types::zeroed::<Path>();
            // SAFETY: `Path` is `repr(C)` plain old data made of integers, floats and byte
            // arrays only (the wire contract forbids enums, bools and chars), so every bit
            // pattern is a valid value; the slice covers exactly its bytes.
            let bytes = unsafe {
                core::slice::from_raw_parts_mut(
                    (&mut p as *mut Path).cast::<u8>(),
                    core::mem::size_of::<Path>(),
                )
            };
            self.rng.fill_bytes(bytes);
            cases.push(("random bytes", p, true));
        }
        let base = 1u64 << 48;
        let mut p = valid(0)?;
        p.n_waypoints = u32::MAX;
        cases.push(("n_waypoints u32::MAX", p, false));
        let mut p = valid(0)?;
        p.n_steps = u32::MAX;
        cases.push(("n_steps u32::MAX", p, false));
        let mut p = valid(0)?;
        p.steps[0].first = 250;
        p.steps[0].count = 100;
        cases.push(("step range past the waypoints", p, false));
        let mut p = valid(0)?;
        p.waypoints[1][0] = f64::NAN;
        cases.push(("NaN waypoint", p, false));
        let mut p = valid(0)?;
        p.steps[0].kind = 99;
        cases.push(("bad step tag", p, false));
        let mut p = valid(0)?;
        p.steps[0].contacts = 0xff;
        cases.push(("bad contact bits", p, false));
        let mut p = valid(0)?;
        p.controller_run_id ^= 0x5a5a_5a5a;
        cases.push(("foreign controller run", p, false));
        let mut p = valid(0)?;
        p.robot_hash ^= 1;
        cases.push(("wrong robot hash", p, false));
        let mut p = valid(0)?;
        p.waypoints[1][0] = self.limits[1].max[0] + 0.5;
        cases.push(("joint beyond its limit", p, false));
        let mut p = valid(0)?;
        p.waypoints[0][0] += 0.01;
        cases.push(("start away from the arm", p, false));
        let _ = StepKind::Move;
        let mut rejected = 0usize;
        let mut reasons = Vec::new();
        let n = cases.len();
        for (k, (what, mut p, raw)) in cases.into_iter().enumerate() {
            let pid = base + self.next_id * 64 + k as u64;
            p.path_id = pid;
            self.begin();
            if raw {
                self.garbage.publish_raw(&p)?;
            } else {
                self.garbage.publish(&p)?;
            }
            match self.wait_event(Duration::from_secs(5), |e, k| {
                e.path_id == pid && matches!(k, EventKind::PathRejected | EventKind::PathAccepted)
            }) {
                Some(e) if e.kind == EventKind::PathRejected.tag() => {
                    rejected += 1;
                    reasons.push(format!("{what}: {}", e.reason));
                }
                Some(_) => self.fail(format!("garbage path ({what}) was ACCEPTED")),
                None => self.fail(format!("garbage path ({what}): no PathRejected within 5 s")),
            }
        }
        self.next_id += 1;
        std::thread::sleep(Duration::from_millis(100));
        if let Some(after) = self.shared.latest()
            && (after.header.run_id != run
                || after.arms[0].setpoint_p != s.arms[0].setpoint_p
                || after.arms[1].setpoint_p != s.arms[1].setpoint_p
                || after.path_id != 0
                || mode(&after) != mode(&s))
        {
            self.fail("something moved or changed state after the garbage paths".into());
        }
        Ok((
            true,
            format!("{rejected}/{n} rejected; reasons {}", reasons.join(", ")),
        ))
    }

    fn fault_stall(&mut self) -> Result<(bool, String)> {
        if self.settle().is_none() {
            return Ok((false, "not at rest".into()));
        }
        self.begin();
        let t_stop = monotonic_ns();
        self.controller.signal(libc::SIGSTOP);
        std::thread::sleep(Duration::from_millis(500));
        self.controller.signal(libc::SIGCONT);
        self.excluded.push((t_stop, monotonic_ns() + 1_000_000_000));
        let fault = self.wait_event(Duration::from_secs(3), |_, k| k == EventKind::Fault);
        let Some(f) = fault else {
            self.fail("no Fault event within 3 s of a 500 ms controller stall".into());
            return Ok((true, "no fault reported".into()));
        };
        let held = self
            .wait_state(Duration::from_secs(5), |s| {
                at_rest(s) && mode(s) == Some(OperatingState::Fault)
            })
            .is_some();
        if !held {
            self.fail("not holding in Fault after the stall".into());
        }
        // A request is refused with the reason while faulted.
        let id = self.request(|m| m.task = TaskKind::ScenarioStart.tag())?;
        let refused = self.wait_result(id, RESULT_TIMEOUT).is_some_and(|r| {
            r.status == PlanStatus::Rejected.tag()
                && r.reason == FailReason::ControllerNotReady.tag()
        });
        if !refused {
            self.fail("a request while faulted was not refused as ControllerNotReady".into());
        }
        let recovered = self.recover();
        if !recovered {
            self.fail("no recovery from the stall fault".into());
        }
        Ok((
            true,
            format!(
                "Fault {} ({}); held {held}; request refused {refused}; recovered {recovered}",
                f.reason,
                f.detail.display()
            ),
        ))
    }

    fn fault_shm(&mut self) -> (bool, String) {
        // SAFETY: geteuid has no preconditions.
        if unsafe { libc::geteuid() } != 0 {
            self.fail("shm exhaustion needs root (unshare -m); not injected".into());
            return (false, "not root".into());
        }
        let Ok(ctrl) = bin("controller") else {
            return (false, "controller not built".into());
        };
        let mut out = Vec::new();
        let mut ok = true;
        let mut retried = false;
        let mut sizes = vec!["64k", "256k"];
        while !sizes.is_empty() {
            let size = sizes.remove(0);
            let inst = unique_instance("soak-shm");
            let script = format!(
                "mount -t tmpfs -o size={size} tmpfs /dev/shm && exec {} run --instance {}",
                ctrl.display(),
                inst.as_str()
            );
            let child = Proc::new("unshare")
                .args(["-m", "sh", "-c", &script])
                .env("RUST_BACKTRACE", "0")
                .stdin(Stdio::null())
                .stdout(Stdio::null())
                .stderr(Stdio::piped())
                .spawn();
            let mut child = match child {
                Ok(c) => c,
                Err(e) => {
                    self.fail(format!("unshare: {e}"));
                    return (false, format!("unshare: {e}"));
                }
            };
            let deadline = Instant::now() + Duration::from_secs(30);
            let mut waits = String::new();
            let status = loop {
                match child.try_wait() {
                    Ok(Some(st)) => break Some(st),
                    Ok(None) if Instant::now() < deadline => {
                        std::thread::sleep(Duration::from_millis(20))
                    }
                    _ => {
                        // Where it waits, for the report: every thread's kernel wait channel.
                        waits = thread_waits(child.id());
                        let _ = child.kill();
                        let _ = child.wait();
                        break None;
                    }
                }
            };
            let mut stderr = String::new();
            if let Some(mut e) = child.stderr.take() {
                use std::io::Read;
                let _ = e.read_to_string(&mut stderr);
            }
            let line = stderr
                .lines()
                .rev()
                .find(|l| l.contains("/dev/shm"))
                .unwrap_or_else(|| stderr.lines().last().unwrap_or(""))
                .trim()
                .to_string();
            use std::os::unix::process::ExitStatusExt;
            match status {
                Some(st) if st.code() == Some(3) && stderr.contains("/dev/shm") => {
                    out.push(format!("{size}: exit 3, \"{line}\""))
                }
                Some(st) => {
                    ok = false;
                    let what = match st.signal() {
                        Some(sig) => format!("killed by signal {sig}"),
                        None => format!("exit {:?}", st.code()),
                    };
                    if stderr.contains("Operation not permitted") {
                        self.fail(format!("unshare -m refused: {line}"));
                        return (false, line);
                    }
                    self.fail(format!(
                        "controller with {size} of /dev/shm: {what}: {line}"
                    ));
                    out.push(format!("{size}: {what}"));
                }
                None if stderr.contains("/dev/shm has") && waits.contains("synchronize_rcu") => {
                    // The controller refused (its message is on stderr) and was on its way
                    // out, held up in the kernel: the last process of a mount namespace
                    // tears the tmpfs down on exit, which waits for an RCU grace period
                    // (seen in CI, three times). The refusal is what this fault checks.
                    out.push(format!(
                        "{size}: refused (\"{line}\"), but its exit waited over 30 s in the \
                         kernel ({waits})"
                    ));
                }
                None if !retried => {
                    // Seen once in CI (not reproduced in 8 runs under load): the controller
                    // neither refused nor exited. Reported with where it waited, and tried
                    // once more; a second hang fails the fault.
                    retried = true;
                    sizes.insert(0, size);
                    out.push(format!(
                        "{size}: did not refuse within 30 s (threads waiting in: {waits}; \
                         stderr: \"{line}\"), retried"
                    ));
                }
                None => {
                    ok = false;
                    self.fail(format!(
                        "controller with {size} of /dev/shm ran on for 30 s (waiting in: {waits})"
                    ));
                    out.push(format!("{size}: did not refuse (waiting in: {waits})"));
                }
            }
        }
        (ok, out.join("; "))
    }

    fn sample_resources(&mut self) {
        let elapsed = self.t0.elapsed();
        let base_now = elapsed >= self.warmup
            && self.restarts_left == 0
            && self.last_restart.elapsed() >= Duration::from_secs(5);
        if base_now && !self.shared.warm.load(Ordering::Relaxed) {
            self.shared.warm.store(true, Ordering::Relaxed);
        }
        for (i, pid) in [self.controller.pid(), self.planner.pid()]
            .into_iter()
            .enumerate()
        {
            if let Some(v) = rss_kib(pid) {
                self.rss[i].sample(v, base_now);
            }
            if let Some(v) = fd_count(pid) {
                self.fds[i].sample(v, base_now);
            }
        }
        let (files, bytes) = shm_usage(&self.instance);
        self.shm_files.sample(files, base_now);
        self.shm_bytes.sample(bytes, base_now);
    }
}

/// The kernel wait channel of every thread of process `pid` (`/proc/PID/task/*/wchan`),
/// as `name=count` pairs: what a hung process waits for.
fn thread_waits(pid: u32) -> String {
    let mut counts: BTreeMap<String, usize> = BTreeMap::new();
    if let Ok(tasks) = std::fs::read_dir(format!("/proc/{pid}/task")) {
        for t in tasks.flatten() {
            let w = std::fs::read_to_string(t.path().join("wchan")).unwrap_or_default();
            let w = if w.is_empty() || w == "0" {
                "running".to_string()
            } else {
                w
            };
            *counts.entry(w).or_default() += 1;
        }
    }
    if counts.is_empty() {
        return "unknown (no /proc entry)".into();
    }
    counts
        .iter()
        .map(|(w, n)| format!("{w}={n}"))
        .collect::<Vec<_>>()
        .join(" ")
}

/// Runs at least this long (s) must draw every kind of work (`work.mix`,
/// `requests.bad_refused`).
const MIX_REQUIRED_S: f64 = 300.0;

fn holder_name(tag: u32) -> &'static str {
    match NeedleHolder::from_tag(shm_types::Field::new("needle_holder"), tag) {
        Ok(NeedleHolder::NeedleArm) => "needle_arm",
        Ok(NeedleHolder::GripperArm) => "gripper_arm",
        Ok(NeedleHolder::Both) => "both",
        _ => "nobody",
    }
}

fn pct(h: &Histogram<u64>) -> Value {
    if h.is_empty() {
        return json!({"count": 0});
    }
    let us = |q: f64| h.value_at_quantile(q) as f64 / 1e3;
    json!({
        "count": h.len(), "p50_us": us(0.5), "p90_us": us(0.9), "p99_us": us(0.99),
        "p999_us": us(0.999), "max_us": h.max() as f64 / 1e3,
    })
}

fn growth_json(g: &Growth) -> Value {
    json!({"baseline": g.baseline, "max": g.max, "last": g.last, "growth": g.growth(),
           "samples": g.samples, "rebased": g.rebased})
}

fn main() {
    match run() {
        Ok(true) => {}
        Ok(false) => std::process::exit(1),
        Err(e) => {
            eprintln!("soak: {e:#}");
            std::process::exit(2);
        }
    }
}

fn run() -> Result<bool> {
    let a = Args::parse();
    if !(a.duration.is_finite() && a.duration > 0.0 && a.duration <= 86_400.0) {
        bail!("--duration {} is outside (0, 86400] s", a.duration);
    }
    std::fs::create_dir_all(&a.log_dir)
        .with_context(|| format!("creating {}", a.log_dir.display()))?;
    let scene = SceneFile::default_scene()?;
    let setup = scene.setup("canonical")?.clone();
    let scenario = scene.scenario(SCENARIO)?.clone();
    let limits = joint_limits(&setup);
    let robot_hash = Robot::new(&setup).hash();
    let cpus = std::thread::available_parallelism().map_or(1, |n| n.get());
    let load = a.load.then(|| BusyLoad::start(cpus));

    let instance = unique_instance("soak");
    println!(
        "soak: instance {instance}, {} s{}{}{}, logs in {}",
        a.duration,
        if a.rt { ", --rt" } else { "" },
        if a.load { ", both cores loaded" } else { "" },
        if a.self_test { ", SELF-TEST" } else { "" },
        a.log_dir.display()
    );
    let shared = Arc::new(Shared::default());
    shared.self_test.store(a.self_test, Ordering::Relaxed);
    let t = client(&instance, "soak")?;
    // The watchers subscribe before the daemons start, so they see every message.
    let (tx_res, rx_res) = unbounded();
    let (tx_ev, rx_ev) = unbounded();
    let (tx_path, rx_path) = bounded::<Path>(64);
    let (tx_state, rx_state) = bounded::<ArmState>(200_000);
    let monitor: JoinHandle<Result<MonitorReport>> = {
        let (i, s) = (instance.clone(), shared.clone());
        std::thread::spawn(move || monitor_thread(i, s, tx_res, tx_ev, tx_path))
    };
    let states: JoinHandle<Result<StateReport>> = {
        let (i, s) = (instance.clone(), shared.clone());
        std::thread::spawn(move || state_thread(i, s, limits, tx_state))
    };
    let collisions: JoinHandle<CollisionReport> = {
        let (st, obs) = (setup.clone(), scenario.obstacles.clone());
        std::thread::spawn(move || collision_thread(st, obs, rx_state, rx_path))
    };
    std::thread::sleep(Duration::from_millis(200));

    let rt_args: &[&str] = if a.rt { &["--rt"] } else { &[] };
    let controller = Daemon::spawn(
        "controller",
        &instance,
        rt_args,
        Some(&a.log_dir.join("controller-1.log")),
    )?;
    wait_for_heartbeat(&t, shm_types::Role::Controller, Duration::from_secs(20))
        .context("the controller did not start")?;
    let planner = Daemon::spawn(
        "planner",
        &instance,
        &[],
        Some(&a.log_dir.join("planner-1.log")),
    )?;
    wait_for_heartbeat(&t, shm_types::Role::Planner, Duration::from_secs(20))
        .context("the planner did not start")?;
    let t_start_ns = monotonic_ns();
    let mut d = Driver {
        instance: instance.clone(),
        rt: a.rt,
        log_dir: a.log_dir.clone(),
        controller_pid: {
            shared
                .controller_pid
                .store(controller.pid(), Ordering::Relaxed);
            Arc::new(AtomicI32::new(controller.pid()))
        },
        controller,
        planner,
        controller_starts: 1,
        planner_starts: 1,
        requests: t.publisher()?,
        garbage: t.publisher()?,
        commands: CommandClient::new(&t)?,
        t,
        results_rx: rx_res,
        events_rx: rx_ev,
        shared: shared.clone(),
        events: Vec::new(),
        results: HashMap::new(),
        pending: HashMap::new(),
        next_id: 1,
        rng: ChaCha8Rng::seed_from_u64(a.seed),
        limits,
        start_q: scenario.start_joints(),
        robot_hash,
        h_result: ns_histogram(),
        h_accept: ns_histogram(),
        h_ack: ns_histogram(),
        counts: BTreeMap::new(),
        failures: Vec::new(),
        faults: Vec::new(),
        t0: Instant::now(),
        warmup: Duration::from_secs_f64(a.duration * WARMUP_SHARE),
        last_restart: Instant::now(),
        excluded: vec![(0, t_start_ns + 2_000_000_000)],
        rss: Default::default(),
        fds: Default::default(),
        shm_files: Growth::default(),
        shm_bytes: Growth::default(),
        commands_sent: 0,
        commands_unacked: 0,
        bad_requests: 0,
        bad_requests_ok: 0,
        restarts_left: 2,
    };
    let _ = d.t.instance();
    let mut plan = schedule(a.duration);
    let mut last_sample = Instant::now() - Duration::from_secs(2);
    let mut last_progress = Instant::now();
    let mut ops = 0u64;
    loop {
        let elapsed = d.t0.elapsed().as_secs_f64();
        if last_sample.elapsed() >= Duration::from_secs(1) {
            d.sample_resources();
            last_sample = Instant::now();
        }
        if last_progress.elapsed() >= Duration::from_secs(10) {
            last_progress = Instant::now();
            d.note(&format!(
                "{ops} operations, {} faults, {} failed expectations",
                d.faults.len(),
                d.failures.len()
            ));
        }
        if let Some(&(at, kind)) = plan.front()
            && (elapsed >= at || elapsed >= a.duration)
        {
            plan.pop_front();
            d.fault(kind)?;
            continue;
        }
        if elapsed >= a.duration {
            break;
        }
        if d.shared
            .latest()
            .is_some_and(|s| s.needle_holder == NeedleHolder::Free.tag())
        {
            // A dropped needle holds everything (requests are refused until a reset): the
            // state thread has counted it as a failure; reset so the soak goes on.
            d.reset_dropped_needle();
            continue;
        }
        ops += 1;
        match d.rng.random_range(0..100u32) {
            0..25 => d.op_move(ArmId::Gripper)?,
            25..38 => d.op_move(ArmId::Needle)?,
            38..56 => d.op_handoff()?,
            56..64 => d.op_start()?,
            64..74 => d.op_preempt()?,
            74..84 => d.op_hold_resume()?,
            84..90 => d.op_estop()?,
            _ => d.op_bad_requests()?,
        }
    }
    // Every request answered: wait for the stragglers.
    let deadline = Instant::now() + RESULT_TIMEOUT;
    while !d.pending.is_empty() && Instant::now() < deadline {
        d.pump();
        std::thread::sleep(Duration::from_millis(10));
    }
    d.sample_resources();
    let unanswered: Vec<u64> = d.pending.keys().copied().collect();
    std::thread::sleep(Duration::from_millis(1200));

    // Stop: the planner first, then the controller; both by SIGTERM.
    let p_exit = d.planner.stop(Duration::from_secs(10));
    let c_exit = d.controller.stop(Duration::from_secs(10));
    std::thread::sleep(Duration::from_millis(300));
    shared.stop.store(true, Ordering::Relaxed);
    let mon = monitor
        .join()
        .map_err(|_| anyhow::anyhow!("monitor thread panicked"))??;
    let st = states
        .join()
        .map_err(|_| anyhow::anyhow!("state thread panicked"))??;
    let col = collisions
        .join()
        .map_err(|_| anyhow::anyhow!("collision thread panicked"))?;
    let load_ok = load.map(|l| l.stop());

    let mut v = Verdict::default();
    let order = |v: &mut Verdict, name: &str, o: &StreamOrder, need: bool| {
        v.check(
            name,
            o.clean() && (!need || o.received > 0),
            format!(
                "{} received from {} sender runs, {} lost, {} reordered{}",
                o.received,
                o.runs(),
                o.lost,
                o.reordered,
                o.first_problem
                    .as_ref()
                    .map_or(String::new(), |p| format!("; first: {p}"))
            ),
        );
    };
    order(&mut v, "seq.path", &mon.path, true);
    order(&mut v, "seq.plan_result", &mon.result, true);
    order(&mut v, "seq.event", &mon.event, true);
    order(&mut v, "seq.command", &mon.command, true);
    v.check(
        "commands.acknowledged",
        d.commands_sent > 0 && d.commands_unacked == 0,
        format!(
            "{} sent, {} not acknowledged within {ACK_TIMEOUT:?}",
            d.commands_sent, d.commands_unacked
        ),
    );
    let sent = d.counts.get("requests_sent").copied().unwrap_or(0);
    v.check(
        "requests.answered",
        sent > 0 && unanswered.is_empty(),
        format!(
            "{sent} sent, {} unanswered within {RESULT_TIMEOUT:?}",
            unanswered.len()
        ),
    );
    // A run shorter than MIX_REQUIRED_S fits too few operations (a 60 s run under load: about
    // 10–30, a handoff executing for 6–7 s) to draw every kind of the random mix: it reports
    // a kind it did not draw, and fails only on a kind that misbehaved.
    let short = a.duration < MIX_REQUIRED_S;
    let not_drawn = |missing: bool| {
        if missing && short {
            format!(" (not all drawn: not required below {MIX_REQUIRED_S} s)")
        } else {
            String::new()
        }
    };
    v.check(
        "requests.bad_refused",
        (d.bad_requests > 0 || short) && d.bad_requests_ok == d.bad_requests,
        format!(
            "{}/{} malformed requests refused with a reason, no path{}",
            d.bad_requests_ok,
            d.bad_requests,
            not_drawn(d.bad_requests == 0)
        ),
    );
    v.check(
        "arm_state.flow",
        st.runs.len() == d.controller_starts as usize && st.order.received > 0,
        format!(
            "{} states from {} controller runs (started {}); {} lost to the subscriber's overflow (counted, not a failure)",
            st.order.received,
            st.runs.len(),
            d.controller_starts,
            st.order.lost
        ),
    );
    v.check(
        "limits",
        st.limits.checked > 0 && st.limits.violations == 0,
        format!(
            "{} states checked (p within limits, |v| <= vmax, |a| <= amax, continuity), {} resets, {} scenario resets, {} violations{}",
            st.limits.checked,
            st.limits.resets,
            st.limits.scenario_resets,
            st.limits.violations,
            st.limits.first.as_ref().map_or(String::new(), |f| format!("; first: {f}"))
        ),
    );
    v.check(
        "needle.kept",
        st.needle_drops.is_empty(),
        if st.needle_drops.is_empty() {
            "the needle never fell out of a jaw".to_string()
        } else {
            format!(
                "{} drops; first: {}",
                st.needle_drops.len(),
                st.needle_drops[..st.needle_drops.len().min(3)].join(" | ")
            )
        },
    );
    v.check(
        "collision",
        col.checked_step_rule + col.checked_holder_only > 0 && col.collisions == 0 && st.dropped == 0,
        format!(
            "{} distinct setpoints replayed ({} with the step's contact rule, {} holder-only), {} not replayed, {} collisions{}",
            col.checked_step_rule + col.checked_holder_only,
            col.checked_step_rule,
            col.checked_holder_only,
            st.dropped,
            col.collisions,
            col.first.as_ref().map_or(String::new(), |f| format!("; first: {f}"))
        ),
    );
    let excluded = |w: &Window| {
        let (a0, b0) = (w.stamp_ns.saturating_sub(1_200_000_000), w.stamp_ns);
        d.excluded.iter().any(|&(a, b)| a0 <= b && a <= b0)
    };
    let kept: Vec<&Window> = mon.windows.iter().filter(|w| !excluded(w)).collect();
    let (ticks, missed, stolen, unexplained) = kept.iter().fold((0, 0, 0, 0), |(t, m, s, u), w| {
        (
            t + w.ticks,
            m + w.missed,
            s + w.stolen,
            u + w.missed.saturating_sub(w.stolen),
        )
    });
    let share = |n: u64| {
        if ticks > 0 {
            n as f64 / ticks as f64
        } else {
            1.0
        }
    };
    v.check(
        "loop.missed_ticks",
        ticks > 0 && share(unexplained) <= MISSED_BOUND,
        format!(
            "{unexplained} missed of {ticks} ticks ({:.4}%, bound {:.2}%) beyond the hypervisor's steal on the loop's CPU; {missed} missed in all ({:.4}%), {stolen} ticks' worth stolen; over {} one-second windows; {} windows around injected stalls and start-ups left out",
            share(unexplained) * 100.0,
            MISSED_BOUND * 100.0,
            share(missed) * 100.0,
            kept.len(),
            mon.windows.len() - kept.len()
        ),
    );
    for (i, name) in ["controller", "planner"].iter().enumerate() {
        let g = &d.rss[i];
        v.check(
            &format!("rss.{name}"),
            g.samples >= 3 && g.growth().is_some_and(|x| x <= RSS_BOUND_KIB),
            format!(
                "VmRSS baseline {:?} KiB, max {:?}, growth {:?} KiB (bound {RSS_BOUND_KIB}) over {} samples after warm-up",
                g.baseline, g.max, g.growth(), g.samples
            ),
        );
        let f = &d.fds[i];
        v.check(
            &format!("fds.{name}"),
            // A leak stays: judged on the last sample (an fd open for a moment while a
            // sample is taken, e.g. during dead-node cleanup, is not one).
            f.samples >= 3 && f.settled().is_some_and(|x| x <= 0),
            format!(
                "open fds baseline {:?}, last {:?}, max {:?} over {} samples",
                f.baseline, f.last, f.max, f.samples
            ),
        );
    }
    v.check(
        "shm.flat",
        d.shm_files.samples >= 3
            && d.shm_files.growth().is_some_and(|x| x <= 0)
            && d.shm_bytes.growth().is_some_and(|x| x <= 0),
        format!(
            "instance files baseline {:?} max {:?}; bytes baseline {:?} max {:?}",
            d.shm_files.baseline, d.shm_files.max, d.shm_bytes.baseline, d.shm_bytes.max
        ),
    );
    let exit = |r: &Result<(std::process::ExitStatus, Duration)>| match r {
        Ok((st, t)) => format!("{st} in {} ms", t.as_millis()),
        Err(e) => format!("{e:#}"),
    };
    let clean = |r: &Result<(std::process::ExitStatus, Duration)>| {
        r.as_ref().is_ok_and(|(st, _)| st.success())
    };
    v.check(
        "daemons.exit",
        clean(&p_exit) && clean(&c_exit),
        format!("planner {}, controller {}", exit(&p_exit), exit(&c_exit)),
    );
    for k in FaultKind::ALL {
        let recs: Vec<&FaultRecord> = d.faults.iter().filter(|f| f.kind == k).collect();
        let survived = recs.iter().filter(|f| f.survived).count();
        v.check(
            &format!("fault.{}", k.name()),
            !recs.is_empty() && recs.iter().all(|f| f.injected && f.survived),
            format!(
                "{} injected, {survived} survived{}",
                recs.len(),
                recs.first()
                    .map_or(String::new(), |f| format!("; {}", f.detail))
            ),
        );
    }
    let c = |k: &str| d.counts.get(k).copied().unwrap_or(0);
    let handoff_fwd = c("handoffs_needle_arm_to_gripper_arm");
    let handoff_back = c("handoffs_gripper_arm_to_needle_arm");
    let all_kinds = c("moves_gripper_arm") > 0
        && c("moves_needle_arm") > 0
        && handoff_fwd > 0
        && handoff_back > 0
        && c("preemptions") > 0
        && c("holds_resumed") > 0
        && c("estops_recovered") > 0;
    v.check(
        "work.mix",
        all_kinds || short,
        format!(
            "moves gripper {} needle {} to-start {}; handoffs needle->gripper {handoff_fwd} gripper->needle {handoff_back}; preemptions {}; holds resumed {}; e-stops recovered {}{}",
            c("moves_gripper_arm"),
            c("moves_needle_arm"),
            c("moves_to_start"),
            c("preemptions"),
            c("holds_resumed"),
            c("estops_recovered"),
            not_drawn(!all_kinds)
        ),
    );
    v.check(
        "expectations",
        d.failures.is_empty(),
        if d.failures.is_empty() {
            "every expectation of the work mix and the faults held".to_string()
        } else {
            format!(
                "{} failed: {}",
                d.failures.len(),
                d.failures
                    .iter()
                    .take(5)
                    .cloned()
                    .collect::<Vec<_>>()
                    .join(" | ")
            )
        },
    );
    if let Some(ok) = load_ok {
        v.check(
            "load",
            ok,
            format!("{cpus} busy threads pinned at nice 19 / SCHED_IDLE: granted {ok}"),
        );
    }
    let elapsed = d.t0.elapsed().as_secs_f64();
    let mut summary = json!({
        "duration_s": a.duration, "elapsed_s": elapsed, "rt": a.rt, "load": a.load,
        "self_test": a.self_test, "seed": a.seed, "instance": instance.as_str(),
        "rt_flags": mon.rt_flags,
        "counts": d.counts, "operations": ops,
        "arm_state": {"received": st.order.received, "lost": st.order.lost, "runs": st.runs.len()},
        "latency": {
            "request_to_result": pct(&d.h_result),
            "result_to_accepted": pct(&d.h_accept),
            "command_ack": pct(&d.h_ack),
            "arm_state_delivery": pct(&st.delivery),
        },
        "loop": {"ticks": ticks, "missed": missed, "stolen": stolen, "missed_beyond_steal": unexplained, "windows": kept.len()},
        "resources": {
            "rss_kib": {"controller": growth_json(&d.rss[0]), "planner": growth_json(&d.rss[1])},
            "fds": {"controller": growth_json(&d.fds[0]), "planner": growth_json(&d.fds[1])},
            "shm_files": growth_json(&d.shm_files), "shm_bytes": growth_json(&d.shm_bytes),
        },
        "faults": d.faults.iter().map(|f| json!({"fault": f.kind.name(), "injected": f.injected, "survived": f.survived, "detail": f.detail})).collect::<Vec<_>>(),
        "failures": d.failures,
    });
    // The driver's own node goes before the leftover check.
    drop(d);
    std::thread::sleep(Duration::from_millis(200));
    let leftovers = leftover_files(&instance);
    v.check(
        "shm.leftovers",
        leftovers.is_empty(),
        format!(
            "{} files of the instance left after the stop: {:?}",
            leftovers.len(),
            leftovers.iter().take(3).collect::<Vec<_>>()
        ),
    );
    let passed = v.passed();
    summary["checks"] = v.to_json();
    summary["passed"] = json!(passed);
    println!(
        "\nsoak: {} after {elapsed:.0} s\n{}",
        if passed { "PASSED" } else { "FAILED" },
        v.table()
    );
    println!(
        "latency: request->result {}; ArmState delivery {}",
        summary["latency"]["request_to_result"], summary["latency"]["arm_state_delivery"]
    );
    if let Some(p) = &a.json {
        std::fs::write(p, serde_json::to_string_pretty(&summary)?)
            .with_context(|| format!("writing {}", p.display()))?;
    }
    println!("{summary}");
    Ok(passed)
}
