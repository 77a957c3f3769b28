//! The client side of the planner: send a `PlanRequest`, wait for the `PlanResult` and the
//! execution events, and judge a handoff on the measured state.
//!
//! # Behavior
//! - The client subscribes to results, events, paths and the state *before* it sends, so
//!   nothing it waits for can be missed.
//! - It keeps the last [`STATE_RING`] `ArmState`s, so that the state at the tick of an event
//!   (the end of the close-dwell) can be looked up when the event arrives.
//! - A handoff is judged by `sim_bridge::handoff::check_success` on the *measured* joints at
//!   the tick the `close` step finished, and the needle's holder after the path must be the
//!   receiver.

use std::collections::VecDeque;
use std::time::{Duration, Instant};

use shm_types::{
    ArmState, Event, EventKind, NeedleHolder, Path, PlanRequest, PlanResult, PlanStatus, StepKind,
    Transport, new_run_id, validate_event, validate_plan_result,
};
use sim_bridge::handoff::{HandoffCheck, check_success};
use sim_bridge::needle::{NeedleModel, NeedlePlacement};
use sim_bridge::{ArmId, Robot};

use crate::error::PlannerError;

/// `ArmState`s kept for look-ups by tick (a bit over 0.5 s at 1 kHz).
pub const STATE_RING: usize = 600;

/// What happened to one request.
#[derive(Debug, Clone)]
pub struct RequestReport {
    /// The request id.
    pub request_id: u64,
    /// The planner's result.
    pub result: PlanResult,
    /// The path, when one was planned and seen.
    pub path: Option<Box<Path>>,
    /// The controller's events for this request, in order.
    pub events: Vec<Event>,
    /// The path finished.
    pub finished: bool,
    /// Why execution failed (rejected, fault, e-stop, held), if it did.
    pub execution_failure: Option<String>,
    /// The state at the tick the `close` jaw step finished (handoffs).
    pub close_state: Option<ArmState>,
    /// The state after the path finished (or failed).
    pub final_state: Option<ArmState>,
    /// Planning wall time from the result (ms).
    pub planning_time_ms: f64,
    /// Time from sending to the end (s).
    pub wall_s: f64,
}

impl RequestReport {
    /// The result's status.
    pub fn status(&self) -> Option<PlanStatus> {
        validate_plan_result(&self.result).ok().map(|v| v.status)
    }

    /// True when a path was planned and ran to its end (or nothing had to move).
    pub fn executed(&self) -> bool {
        self.status() == Some(PlanStatus::Planned)
            && (self.result.path_id == 0 || self.finished)
            && self.execution_failure.is_none()
    }

    /// Why the request failed, if it did: the planner's reason and detail, or the
    /// execution's failure.
    pub fn failure(&self) -> Option<String> {
        match validate_plan_result(&self.result) {
            Ok(v) if v.status == PlanStatus::Planned => self.execution_failure.clone(),
            Ok(v) => Some(format!("{:?}: {}", v.reason, v.detail)),
            Err(e) => Some(format!("invalid result: {e}")),
        }
    }

    /// The index of the receiver's `close` jaw step (the jaw step that closes onto the
    /// hold value), for handoff paths.
    pub fn close_step(&self, hold: f64) -> Option<(usize, ArmId)> {
        let p = self.path.as_ref()?;
        let n = (p.n_steps as usize).min(p.steps.len());
        p.steps[..n].iter().enumerate().find_map(|(i, s)| {
            let arm = u8::try_from(s.jaw_arm).ok()?;
            let arm = ArmId::from_tag(shm_types::Field::new("jaw_arm"), arm).ok()?;
            (s.kind == StepKind::Jaw.tag() && (s.jaw_target - hold).abs() < 1e-9)
                .then_some((i, arm))
        })
    }
}

/// A planner client.
#[derive(Debug)]
pub struct PlannerClient {
    requests: shm_types::Publisher<PlanRequest>,
    results: shm_types::Subscriber<PlanResult>,
    events: shm_types::Subscriber<Event>,
    paths: shm_types::Subscriber<Path>,
    states: shm_types::Subscriber<ArmState>,
    ring: VecDeque<ArmState>,
    client_id: u64,
}

impl PlannerClient {
    /// Opens the ports on `t`.
    pub fn new(t: &Transport) -> Result<Self, PlannerError> {
        Ok(Self {
            requests: t.publisher()?,
            results: t.subscriber(64)?,
            events: t.subscriber(256)?,
            paths: t.subscriber(4)?,
            states: t.subscriber(64)?,
            ring: VecDeque::with_capacity(STATE_RING),
            client_id: new_run_id(),
        })
    }

    /// Drains the state subscriber into the ring.
    fn pump_states(&mut self) -> Result<(), PlannerError> {
        while let Some(s) = self.states.receive_copy()? {
            if self.ring.len() == STATE_RING {
                self.ring.pop_front();
            }
            self.ring.push_back(s);
        }
        Ok(())
    }

    /// The newest state, waiting up to `timeout` for one.
    pub fn state(&mut self, timeout: Duration) -> Result<ArmState, PlannerError> {
        let deadline = Instant::now() + timeout;
        loop {
            self.pump_states()?;
            if let Some(s) = self.ring.back() {
                return Ok(*s);
            }
            if Instant::now() > deadline {
                return Err(PlannerError::Timeout {
                    what: "controller state",
                    after_ms: timeout.as_millis() as u64,
                });
            }
            std::thread::sleep(Duration::from_millis(1));
        }
    }

    fn state_at(&self, tick: u64) -> Option<ArmState> {
        self.ring.iter().rev().find(|s| s.tick == tick).copied()
    }

    /// Sends a request built by `fill` (ids are set here) and waits up to `timeout` for its
    /// result and, when a path was planned, for its execution to end.
    ///
    /// `hold` is the setup's jaw hold value (to find the close step of a handoff).
    pub fn request(
        &mut self,
        fill: impl FnOnce(&mut PlanRequest),
        hold: f64,
        timeout: Duration,
    ) -> Result<RequestReport, PlannerError> {
        let t0 = Instant::now();
        let deadline = t0 + timeout;
        let request_id = new_run_id();
        let client_id = self.client_id;
        // Drop what arrived before this request.
        while self.results.receive()?.is_some() {}
        while self.events.receive()?.is_some() {}
        self.pump_states()?;
        self.requests.publish_with(|r| {
            fill(r);
            r.request_id = request_id;
            r.client_id = client_id;
        })?;
        let timed_out = |what| PlannerError::Timeout {
            what,
            after_ms: timeout.as_millis() as u64,
        };
        let result = loop {
            self.pump_states()?;
            if let Some(r) = self.results.receive_copy()?
                && r.request_id == request_id
                && r.client_id == client_id
            {
                break r;
            }
            if Instant::now() > deadline {
                return Err(timed_out("plan result"));
            }
            std::thread::sleep(Duration::from_millis(1));
        };
        let mut rep = RequestReport {
            request_id,
            result,
            path: None,
            events: Vec::new(),
            finished: false,
            execution_failure: None,
            close_state: None,
            final_state: None,
            planning_time_ms: result.stats.time_ns as f64 * 1e-6,
            wall_s: 0.0,
        };
        if rep.status() != Some(PlanStatus::Planned) || result.path_id == 0 {
            rep.final_state = self.ring.back().copied();
            rep.wall_s = t0.elapsed().as_secs_f64();
            return Ok(rep);
        }
        let mut close: Option<usize> = None;
        let mut accepted = false;
        loop {
            self.pump_states()?;
            if rep.path.is_none() {
                while let Some(p) = self.paths.receive_copy()? {
                    if p.path_id == result.path_id {
                        rep.path = Some(Box::new(p));
                        close = rep.close_step(hold).map(|(i, _)| i);
                    }
                }
            }
            let mut done = false;
            while let Some(e) = self.events.receive_copy()? {
                // The controller emits the last StepFinished and the PathFinished after it
                // let go of the program, without the ids: while our path runs, they are ours.
                let anonymous_end = e.request_id == 0
                    && e.path_id == 0
                    && accepted
                    && (e.kind == EventKind::StepFinished.tag()
                        || e.kind == EventKind::PathFinished.tag());
                if e.request_id != request_id && !anonymous_end {
                    continue;
                }
                if e.kind == EventKind::PathAccepted.tag() {
                    accepted = true;
                }
                let Ok(v) = validate_event(&e) else { continue };
                rep.events.push(e);
                match v.kind {
                    EventKind::StepFinished if Some(e.step as usize) == close => {
                        rep.close_state = self.state_at(e.tick);
                    }
                    EventKind::PathFinished => {
                        rep.finished = true;
                        done = true;
                    }
                    EventKind::PathRejected | EventKind::Fault | EventKind::EStop => {
                        rep.execution_failure = Some(format!("{:?}: {}", v.kind, v.detail));
                        done = true;
                    }
                    _ => {}
                }
            }
            if done {
                // Let the state of the final tick arrive.
                std::thread::sleep(Duration::from_millis(5));
                self.pump_states()?;
                rep.final_state = self.ring.back().copied();
                break;
            }
            if Instant::now() > deadline {
                return Err(timed_out("path execution"));
            }
            std::thread::sleep(Duration::from_millis(1));
        }
        rep.wall_s = t0.elapsed().as_secs_f64();
        Ok(rep)
    }
}

/// The handoff judged on a state's measured joints.
///
/// `placement` is the needle in the holder's jaw as the judge knows it.
pub fn judge_handoff(
    robot: &Robot,
    needle: &NeedleModel,
    placement: &NeedlePlacement,
    state: &ArmState,
) -> HandoffCheck {
    let h = placement.holder;
    let r = h.other();
    check_success(
        robot,
        needle,
        placement,
        &state.arms[h.index()].measured_p,
        &state.arms[r.index()].measured_p,
    )
}

/// The needle's holder in a state, if exactly one arm holds it.
pub fn holder_of(state: &ArmState) -> Option<ArmId> {
    NeedleHolder::from_tag(shm_types::Field::new("needle_holder"), state.needle_holder)
        .ok()
        .and_then(NeedleHolder::arm)
}

/// The weighted joint-space length of a wire path's move steps.
pub fn wire_path_length(p: &Path, weights: &[f64; 5]) -> f64 {
    let n = (p.n_steps as usize).min(p.steps.len());
    let mut total = 0.0;
    for s in &p.steps[..n] {
        if s.kind != StepKind::Move.tag() {
            continue;
        }
        let dofs = (s.arm_mask.count_ones() as usize * 5).min(shm_types::MAX_COMPOSITE);
        let first = s.first as usize;
        let end = (first + s.count as usize).min(p.waypoints.len());
        for i in first + 1..end {
            let (a, b) = (&p.waypoints[i - 1], &p.waypoints[i]);
            let mut acc = 0.0;
            for j in 0..dofs {
                let d = weights[j % 5] * (a[j] - b[j]);
                acc += d * d;
            }
            total += acc.sqrt();
        }
    }
    total
}

/// Seconds from `PathAccepted` to `PathFinished` in a report's events, on the controller's
/// clock.
pub fn measured_execution_s(events: &[Event]) -> Option<f64> {
    let t = |k: EventKind| events.iter().find(|e| e.kind == k.tag()).map(|e| e.t_ns);
    let (a, f) = (t(EventKind::PathAccepted)?, t(EventKind::PathFinished)?);
    Some(f.saturating_sub(a) as f64 * 1e-9)
}
