//! The controller's tick logic without any transport: `read → update → write` on the
//! plant, the state machine, the executor and the checks, producing events.
//!
//! The daemon wraps it with iceoryx2; the in-process tests drive it directly, tick by tick.
//!
//! # Behavior
//! - Every tick checks the setpoint against the position limits and the measured state
//!   against the setpoint (tracking). Either violation faults and brakes along the path.
//! - A planner that is lost lets the current path finish, then the arms hold.
//!
//! # Performance
//! Allocation-free and lock-free in the steady state (proven by the counting-allocator test).

use core::fmt::Write;

use shm_types::{CommandKind, EventKind, JAW, NO_ARM, OperatingState, Text};
use sim_bridge::ArmId;
use sim_bridge::description::JointLimits as ArmLimits;
use sim_bridge::plant::{Holder, JointState, Joints2, KinematicPlant, Plant};

use crate::accept::Rejection;
use crate::executor::{Executor, Happening, Program};
use crate::machine::{Action, Machine};

/// Capacity of the per-tick event queue: a tick can run through every step of a path (steps
/// that take no time), three events each, besides the path's own events and the commands'.
pub const EVENT_CAPACITY: usize = 3 * shm_types::MAX_STEPS + 16;

/// Controller reason codes carried in `Event::reason` for faults.
pub mod fault_code {
    /// A setpoint left the position limits.
    pub const POSITION_LIMIT: u32 = 300;
    /// The measured state left the setpoint by more than the tracking tolerance.
    pub const TRACKING: u32 = 301;
    /// The watchdog saw the loop stop.
    pub const WATCHDOG: u32 = 302;
    /// The generator failed while executing.
    pub const GENERATOR: u32 = 303;
    /// The plant reported a fault.
    pub const PLANT: u32 = 304;
    /// The receiver's jaw closed but the handoff check failed: the holder keeps the needle.
    pub const HANDOFF: u32 = 305;
}

/// One event as the core emits it; the daemon stamps and publishes it.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CoreEvent {
    /// What happened.
    pub kind: EventKind,
    /// The path (0 if none).
    pub path_id: u64,
    /// The request or command id it answers (0 if none).
    pub request_id: u64,
    /// The step concerned.
    pub step: u32,
    /// The arm tag, or `NO_ARM`.
    pub arm: u32,
    /// A reason code.
    pub reason: u32,
    /// The value that goes with the reason.
    pub value: f64,
    /// The limit it broke.
    pub limit: f64,
    /// Detail text.
    pub detail: Text<96>,
}

impl CoreEvent {
    fn new(kind: EventKind) -> Self {
        Self {
            kind,
            path_id: 0,
            request_id: 0,
            step: 0,
            arm: NO_ARM,
            reason: 0,
            value: f64::NAN,
            limit: f64::NAN,
            detail: Text::default(),
        }
    }
}

/// A fixed-capacity event queue.
#[derive(Debug, Clone)]
pub struct Events {
    items: [Option<CoreEvent>; EVENT_CAPACITY],
    n: usize,
    /// Events dropped because the queue was full (never expected).
    pub dropped: u64,
}

impl Default for Events {
    fn default() -> Self {
        Self {
            items: [None; EVENT_CAPACITY],
            n: 0,
            dropped: 0,
        }
    }
}

impl Events {
    fn push(&mut self, e: CoreEvent) {
        match self.items.get_mut(self.n) {
            Some(slot) => {
                *slot = Some(e);
                self.n += 1;
            }
            None => self.dropped += 1,
        }
    }

    /// Takes every queued event, in order.
    pub fn drain(&mut self, mut f: impl FnMut(&CoreEvent)) {
        for e in self.items[..self.n].iter().flatten() {
            f(e);
        }
        self.n = 0;
    }

    /// Number queued.
    pub fn len(&self) -> usize {
        self.n
    }

    /// True when none is queued.
    pub fn is_empty(&self) -> bool {
        self.n == 0
    }
}

/// A named scenario start the sim-only `reset` can place the arms at.
#[derive(Debug, Clone, Copy)]
pub struct ResetTarget {
    /// The scenario name.
    pub name: Text<32>,
    /// The start joints.
    pub start: Joints2,
}

/// Settings of the core.
#[derive(Debug, Clone, Copy)]
pub struct CoreConfig {
    /// Per-arm limits.
    pub limits: [ArmLimits; 2],
    /// Tracking tolerance per joint (rad or m).
    pub tracking_tol: [f64; 5],
    /// The jaw value at which a jaw holds the needle (for event wording).
    pub jaw_hold: f64,
}

/// The default tracking tolerance: how far measured may trail the setpoint.
///
/// With a first-order lag `τ`, measured trails by at most `vmax·τ` at full speed, and
/// Gaussian noise of deviation `σ` exceeds `6σ` about once in 10⁹ samples; on top, a floor
/// of 1 mrad (1 mm for the insertion) for rounding.
pub fn tracking_tolerance(limits: &[ArmLimits; 2], lag_s: f64, noise_std: [f64; 5]) -> [f64; 5] {
    let mut tol = [0.0; 5];
    for j in 0..5 {
        let vmax = limits[0].vmax[j].max(limits[1].vmax[j]);
        tol[j] = vmax * lag_s + 6.0 * noise_std[j] + 1e-3;
    }
    tol
}

/// The controller core.
#[derive(Debug)]
pub struct ControllerCore {
    config: CoreConfig,
    machine: Machine,
    exec: Executor,
    plant: KinematicPlant,
    measured: JointState,
    holder: Holder,
    events: Events,
    tick: u64,
    t_ns: u64,
    planner_lost: bool,
    hold_after_path: bool,
    shutting_down: bool,
    spare: Option<Box<Program>>,
    resets: [Option<ResetTarget>; 16],
    /// The pending hold command's id, acknowledged with `Held` at rest.
    hold_ack: Option<u64>,
    /// The setpoint written to the plant on the last tick.
    commanded: JointState,
    /// (path_id, request_id) of the path last started.
    active: (u64, u64),
    /// A grasp to judge when its step ends: (receiver, step).
    grasp_check: Option<(ArmId, usize)>,
    /// The reason code of the last fault entered.
    last_fault: u32,
}

impl ControllerCore {
    /// A core driving `plant`, `Enabled` at the plant's current state.
    pub fn new(config: CoreConfig, mut plant: KinematicPlant, resets: &[ResetTarget]) -> Self {
        let measured = plant.read();
        let start = plant.truth().p;
        let mut table = [None; 16];
        for (slot, r) in table.iter_mut().zip(resets) {
            *slot = Some(*r);
        }
        let holder = plant.holder();
        Self {
            config,
            machine: Machine::new(OperatingState::Enabled),
            exec: Executor::new(config.limits, start),
            plant,
            measured,
            holder,
            events: Events::default(),
            tick: 0,
            t_ns: 0,
            planner_lost: false,
            hold_after_path: false,
            shutting_down: false,
            spare: None,
            resets: table,
            hold_ack: None,
            commanded: JointState {
                p: start,
                ..Default::default()
            },
            active: (0, 0),
            grasp_check: None,
            last_fault: 0,
        }
    }

    /// The operating state.
    pub fn mode(&self) -> OperatingState {
        self.machine.mode()
    }

    /// The state machine.
    pub fn machine(&self) -> &Machine {
        &self.machine
    }

    /// The executor.
    pub fn executor(&self) -> &Executor {
        &self.exec
    }

    /// The plant.
    pub fn plant(&self) -> &KinematicPlant {
        &self.plant
    }

    /// The plant, to inject faults in tests.
    pub fn plant_mut(&mut self) -> &mut KinematicPlant {
        &mut self.plant
    }

    /// The latest measured state.
    pub fn measured(&self) -> &JointState {
        &self.measured
    }

    /// Who holds the needle.
    pub fn holder(&self) -> Holder {
        self.holder
    }

    /// The events queued since the last drain.
    pub fn events(&mut self) -> &mut Events {
        &mut self.events
    }

    /// True when nothing moves.
    pub fn at_rest(&self) -> bool {
        self.machine.at_rest()
    }

    /// A spare program box for the preparer to fill, if one came back.
    pub fn take_spare(&mut self) -> Option<Box<Program>> {
        self.spare.take()
    }

    fn event(&mut self, kind: EventKind) -> CoreEvent {
        let mut e = CoreEvent::new(kind);
        // The path last started: its ids stay on the events that end it (finished, held
        // after a fault) even after the executor let go of it.
        (e.path_id, e.request_id) = self.active;
        e.step = self.exec.step() as u32;
        e
    }

    fn emit(&mut self, e: CoreEvent) {
        self.events.push(e);
    }

    /// Operator command `kind` with id `command_id` (and a scenario for `Reset`).
    pub fn command(&mut self, kind: CommandKind, command_id: u64, scenario: &str) {
        if self.shutting_down {
            let mut e = self.event(EventKind::CommandRejected);
            e.request_id = command_id;
            let _ = write!(e.detail, "{kind:?} refused: shutting down");
            self.emit(e);
            return;
        }
        let reset_to = if kind == CommandKind::Reset {
            match self
                .resets
                .iter()
                .flatten()
                .find(|r| r.name.as_str() == Some(scenario))
            {
                Some(r) => Some(r.start),
                None => {
                    let mut e = self.event(EventKind::CommandRejected);
                    e.request_id = command_id;
                    let _ = write!(
                        e.detail,
                        "reset refused: no scenario {scenario:?} in this setup"
                    );
                    self.emit(e);
                    return;
                }
            }
        } else {
            None
        };
        let action = match self.machine.command(kind) {
            Ok(a) => a,
            Err(refusal) => {
                let mut e = self.event(EventKind::CommandRejected);
                e.request_id = command_id;
                let _ = write!(e.detail, "{refusal}");
                self.emit(e);
                return;
            }
        };
        let ack = crate::client::ack_kind(kind);
        match action {
            Action::BrakeHold => {
                let mut e = self.event(EventKind::HoldStarted);
                e.request_id = command_id;
                self.emit(e);
                self.hold_ack = Some(command_id);
                if !self.exec.brake() {
                    self.fault(fault_code::GENERATOR, "the generator failed to brake");
                }
                return;
            }
            Action::BrakeEStop => {
                if !self.exec.brake() {
                    self.fault(fault_code::GENERATOR, "the generator failed to brake");
                }
            }
            Action::ResumePath => {
                if !self.exec.resume() {
                    self.fault(fault_code::GENERATOR, "the generator failed to resume");
                    return;
                }
            }
            Action::DropPath => self.exec.abandon(),
            Action::ResetPlant => {
                if let Some(q) = reset_to {
                    let holder = self.plant.robot().setup.needle.held_by;
                    self.plant.reset(q, holder);
                    self.exec.place(q);
                    self.commanded = JointState {
                        p: q,
                        ..Default::default()
                    };
                    self.measured = self.plant.read();
                    self.holder = self.plant.holder();
                }
            }
            Action::Ack | Action::StartPath | Action::BrakeFault => {}
        }
        if kind == CommandKind::Hold && self.machine.at_rest() {
            // Already at rest: the hold is acknowledged at once.
            let mut e = self.event(EventKind::Held);
            e.request_id = command_id;
            self.emit(e);
            return;
        }
        let mut e = self.event(ack);
        e.request_id = command_id;
        self.emit(e);
    }

    /// Offers a prepared path. On refusal the program box comes back with the reason.
    pub fn offer(
        &mut self,
        program: Box<Program>,
        snapshot: &Joints2,
    ) -> Result<(), (Box<Program>, Rejection)> {
        if self.shutting_down {
            return Err((
                program,
                Rejection::Busy(crate::machine::Refusal::State {
                    what: "path",
                    state: self.machine.mode(),
                    hint: "shutting down",
                }),
            ));
        }
        if let Err(r) = self.machine.clone().offer_path() {
            return Err((program, Rejection::Busy(r)));
        }
        // The path was checked against the arms as they were then; they must still be there.
        let sp = self.exec.setpoint().p;
        for arm in ArmId::ALL {
            for j in 0..5 {
                let (got, want) = (snapshot[arm.index()][j], sp[arm.index()][j]);
                if (got - want).abs() > crate::accept::START_TOLERANCE {
                    return Err((
                        program,
                        Rejection::StartMismatch {
                            step: 0,
                            arm,
                            joint: j,
                            got,
                            want,
                        },
                    ));
                }
            }
        }
        let _ = self.machine.offer_path();
        self.active = (program.path.path_id, program.path.request_id);
        let old = self.exec.load(program);
        self.spare = Some(old);
        let e = self.event(EventKind::PathAccepted);
        self.emit(e);
        Ok(())
    }

    /// Reports a path the preparer refused; the arms keep doing what they do.
    pub fn reject(&mut self, path_id: u64, request_id: u64, reason: u32, detail: &Text<96>) {
        let mut e = CoreEvent::new(EventKind::PathRejected);
        e.path_id = path_id;
        e.request_id = request_id;
        e.reason = reason;
        e.detail = *detail;
        self.emit(e);
    }

    /// Reports a command that failed validation; nothing changes.
    pub fn refuse_command(&mut self, command_id: u64, reason: u32, detail: &Text<96>) {
        let mut e = CoreEvent::new(EventKind::CommandRejected);
        e.request_id = command_id;
        e.reason = reason;
        e.detail = *detail;
        self.emit(e);
    }

    /// Faults: brake along the path and latch `Fault`.
    pub fn fault(&mut self, code: u32, why: &str) {
        let mut e = self.event(EventKind::Fault);
        e.reason = code;
        let _ = write!(e.detail, "{why}");
        self.fault_with(e);
    }

    /// The reason code of the fault in force, if the arms are in `Fault`.
    pub fn fault_reason(&self) -> Option<u32> {
        (self.machine.mode() == OperatingState::Fault).then_some(self.last_fault)
    }

    /// Faults with a prepared event (reported once, on the transition into `Fault`).
    fn fault_with(&mut self, e: CoreEvent) {
        let before = self.machine.mode();
        if before != OperatingState::Fault && before != OperatingState::EStopped {
            self.last_fault = e.reason;
        }
        let action = self.machine.fault();
        if action == Action::BrakeFault {
            let _ = self.exec.brake();
        } else if action == Action::DropPath {
            self.exec.abandon();
        }
        if before != OperatingState::Fault && before != OperatingState::EStopped {
            self.emit(e);
        }
    }

    /// The planner's liveness from the supervisor.
    pub fn set_planner_lost(&mut self, lost: bool) {
        if lost != self.planner_lost {
            self.planner_lost = lost;
            let e = self.event(if lost {
                EventKind::PlannerLost
            } else {
                EventKind::PlannerBack
            });
            self.emit(e);
            // The current path finishes; then the arms hold.
            self.hold_after_path = lost;
        }
    }

    /// Starts a graceful shutdown: brake along the path to rest, refuse everything new.
    pub fn shutdown(&mut self) {
        if self.shutting_down {
            return;
        }
        self.shutting_down = true;
        let e = self.event(EventKind::ShuttingDown);
        self.emit(e);
        if !self.machine.at_rest() {
            let _ = self.machine.command(CommandKind::Hold);
            let _ = self.exec.brake();
        }
    }

    /// True once a shutdown was asked for and the arms are at rest.
    pub fn shutdown_complete(&self) -> bool {
        self.shutting_down && self.at_rest()
    }

    /// One control tick of nominal length `dt` (the period times the ticks elapsed) at tick
    /// index `tick` and nominal time `t_ns`: read the plant, run the executor, check, write.
    pub fn step(&mut self, dt: f64, tick: u64, t_ns: u64) {
        self.tick = tick;
        self.t_ns = t_ns;
        // read
        self.measured = self.plant.read();
        // update
        let happenings = self.exec.tick(dt);
        for h in happenings.iter() {
            self.on_happening(h);
        }
        self.check_limits();
        self.check_tracking();
        // write
        let sp = *self.exec.setpoint();
        self.plant.write(&sp, dt);
        self.commanded = sp;
        let holder = self.plant.holder();
        if holder != self.holder {
            self.holder = holder;
            let mut e = self.event(EventKind::NeedleTransferred);
            if let Holder::Arm(a) = holder {
                e.arm = u32::from(a.tag());
            }
            let _ = write!(e.detail, "needle held by {holder:?}");
            self.emit(e);
        }
        if let Some(reason) = self.plant.fault() {
            self.fault(fault_code::PLANT, reason);
        }
    }

    fn on_happening(&mut self, h: Happening) {
        match h {
            Happening::StepStarted(i) => {
                let mut e = self.event(EventKind::StepStarted);
                e.step = i as u32;
                self.emit(e);
            }
            Happening::StepFinished(i) => {
                if let Some((receiver, step)) = self.grasp_check.take()
                    && step == i
                {
                    self.check_handoff(receiver, i);
                }
                let mut e = self.event(EventKind::StepFinished);
                e.step = i as u32;
                self.emit(e);
            }
            Happening::JawReached(arm, i, closed) => {
                // A jaw that closed onto the needle held by the other arm: judge the grasp
                // when its dwell ends.
                if closed && matches!(self.holder, Holder::Arm(h) if h != arm)
                    || matches!(self.holder, Holder::Both { to, .. } if to == arm)
                {
                    self.grasp_check = Some((arm, i));
                }
                let mut e = self.event(if closed {
                    EventKind::JawClosed
                } else {
                    EventKind::JawOpened
                });
                e.step = i as u32;
                e.arm = u32::from(arm.tag());
                e.value = self.exec.setpoint().p[arm.index()][JAW];
                e.limit = self.config.jaw_hold;
                self.emit(e);
            }
            Happening::PathFinished => {
                let e = self.event(EventKind::PathFinished);
                self.emit(e);
                self.machine.path_finished();
                if self.hold_after_path {
                    self.hold_after_path = false;
                    let e = self.event(EventKind::Held);
                    self.emit(e);
                }
            }
            Happening::AtRest => {
                self.machine.brake_done();
                match self.machine.mode() {
                    OperatingState::EStopped | OperatingState::Fault => {
                        let e = self.event(EventKind::Held);
                        self.emit(e);
                        self.exec.abandon();
                    }
                    _ => {
                        let mut e = self.event(EventKind::Held);
                        e.request_id = self.hold_ack.take().unwrap_or(e.request_id);
                        self.emit(e);
                    }
                }
            }
            Happening::GeneratorFailed(i) => {
                let _ = i;
                self.fault(fault_code::GENERATOR, "the generator refused a line");
            }
        }
    }

    /// The handoff success check (DESIGN.md tolerances) on the measured joints and the
    /// plant's own needle, reported as a `HandoffChecked` event.
    fn check_handoff(&mut self, receiver: ArmId, step: usize) {
        let placement = *self.plant.placement();
        let holder = placement.holder;
        if holder == receiver && !matches!(self.holder, Holder::Both { .. }) {
            return;
        }
        let giver = receiver.other();
        let check = sim_bridge::handoff::check_success(
            self.plant.robot(),
            self.plant.needle_model(),
            &placement,
            &self.measured.p[giver.index()],
            &self.measured.p[receiver.index()],
        );
        let mut e = self.event(EventKind::HandoffChecked);
        e.step = step as u32;
        e.arm = u32::from(receiver.tag());
        e.value = check.position_error_mm;
        e.limit = self.plant.robot().setup.handoff.pos_tol * 1e3;
        e.reason = u32::from(check.success);
        let _ = write!(
            e.detail,
            "position {:.3} mm, axis {:.2} deg, tangent {:.2} deg: {}",
            check.position_error_mm,
            check.axis_error_deg,
            check.tangent_error_deg,
            if check.success { "success" } else { "failed" }
        );
        self.emit(e);
        if !check.success {
            // Interlock: never go on to the release with a needle the receiver does not hold.
            self.fault(
                fault_code::HANDOFF,
                "handoff check failed: the holder keeps the needle",
            );
        }
    }

    fn check_limits(&mut self) {
        let sp = self.exec.setpoint().p;
        for arm in ArmId::ALL {
            let l = self.config.limits[arm.index()];
            for j in 0..5 {
                let v = sp[arm.index()][j];
                if !(l.min[j] - 1e-9..=l.max[j] + 1e-9).contains(&v) {
                    let mut e = self.event(EventKind::Fault);
                    e.arm = u32::from(arm.tag());
                    e.value = v;
                    e.limit = if v < l.min[j] { l.min[j] } else { l.max[j] };
                    e.reason = fault_code::POSITION_LIMIT;
                    let _ = write!(
                        e.detail,
                        "{arm}[{j}] setpoint {v:.6} outside [{:.4}, {:.4}]",
                        l.min[j], l.max[j]
                    );
                    self.fault_with(e);
                    return;
                }
            }
        }
    }

    fn check_tracking(&mut self) {
        if matches!(
            self.machine.mode(),
            OperatingState::Fault | OperatingState::EStopped
        ) {
            return;
        }
        // The plant was read before this tick's update: compare with what it was told last.
        let sp = self.commanded.p;
        for arm in ArmId::ALL {
            for j in 0..5 {
                let err = (self.measured.p[arm.index()][j] - sp[arm.index()][j]).abs();
                if err > self.config.tracking_tol[j] {
                    let mut e = self.event(EventKind::Fault);
                    e.arm = u32::from(arm.tag());
                    e.value = err;
                    e.limit = self.config.tracking_tol[j];
                    e.reason = fault_code::TRACKING;
                    let _ = write!(
                        e.detail,
                        "{arm}[{j}] tracking error {err:.6} > {:.6}",
                        self.config.tracking_tol[j]
                    );
                    self.fault_with(e);
                    return;
                }
            }
        }
    }
}
