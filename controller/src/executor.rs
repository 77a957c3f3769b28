//! The path executor: turns an accepted path into timed, jerk-limited setpoints, step by
//! step, and brakes along it on hold, e-stop and shutdown.
//!
//! # Behavior
//! - A `Move` step runs as one [`WaypointTrajectory`] through its waypoints, played by a
//!   [`PathTimer`]. Its corners are blended within the deviation the corridor check cleared
//!   for the step ([`Timing::deviation`], the setup's corridor δ or 0); with 0 it stops at
//!   each corner and never leaves the polyline. Arms not in the step hold their setpoint.
//!   The trajectories are planned when the program is filled (in the preparer thread, about
//!   a millisecond for 40 waypoints), never on the tick.
//! - A `Jaw` step moves one jaw along a 1-D line ([`crate::motion::Line`]) within its own
//!   limits, then dwells. The next step starts only when the previous one has finished.
//! - `hold` brakes along the path to rest and keeps the path; `resume` carries on from
//!   there. An e-stop brakes the same way, and the path is then abandoned.
//! - Time is the nominal tick time: the executor advances by the scheduled period times the
//!   ticks elapsed, so a missed tick does not shift the trajectory.
//!
//! # Performance
//! Allocation-free on the tick: one path-timer advance (about 70 ns) or one line evaluation
//! per tick; a brake or resume is a closed-form transfer or a one-joint calculation.

use shm_types::{ArmMask, JAW, JOINTS_PER_ARM, MAX_STEPS, Path, ValidPath, ValidStep};
use sim_bridge::ArmId;
use sim_bridge::description::JointLimits as ArmLimits;
use sim_bridge::plant::{JointState, Joints2};

use crate::motion::{JointLimits, Line, Phase, Vector};
use crate::otg::{
    KinState, Limits, MAX_DOFS, OtgError, PathPhase, PathTimer, WaypointInput, WaypointTrajectory,
};

/// The share of amax and jmax a blended move keeps free for braking along its path
/// ([`WaypointInput::brake_reserve`]).
pub const BRAKE_RESERVE: f64 = 0.02;

/// What a program's timing takes besides the path itself.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Timing {
    /// Both arms' joint limits.
    pub limits: [ArmLimits; 2],
    /// The corridor metric's weight of each arm joint (the setup's
    /// `corridor.joint_weights`).
    pub weights: [f64; JOINTS_PER_ARM],
    /// Per step, how far its trajectory may leave its polyline in that metric: what the
    /// corridor check cleared ([`crate::accept::Clearance::deviation`]); 0 runs the step
    /// exactly along its polyline.
    pub deviation: [f64; MAX_STEPS],
    /// [`WaypointInput::brake_reserve`] of blended moves.
    pub brake_reserve: f64,
}

impl Timing {
    /// Every step with the same allowed `deviation`, and the default brake reserve.
    pub fn uniform(limits: [ArmLimits; 2], weights: [f64; JOINTS_PER_ARM], deviation: f64) -> Self {
        Self {
            limits,
            weights,
            deviation: [deviation; MAX_STEPS],
            brake_reserve: BRAKE_RESERVE,
        }
    }
}

/// An accepted path as the executor keeps it: the raw path, its validated steps and each
/// move's trajectory.
#[derive(Debug, Clone)]
pub struct Program {
    /// The path, copied out of shared memory.
    pub path: Path,
    /// The validated steps.
    pub steps: [Option<ValidStep>; MAX_STEPS],
    /// Number of steps.
    pub n_steps: usize,
    /// Each move step's trajectory through its waypoints, by step index (about 0.9 MB of pieces each,
    /// so the program lives in a preallocated box).
    moves: Box<[WaypointTrajectory]>,
    /// Scratch space for planning a move (it holds 256 waypoints of 10 joints).
    input: Box<WaypointInput>,
    /// The nominal duration of each step, dwell excluded.
    pub step_durations: [f64; MAX_STEPS],
    /// Each move step's largest deviation from its polyline, in the corridor metric.
    pub deviations: [f64; MAX_STEPS],
    /// The path's nominal duration, dwells included.
    pub duration: f64,
}

impl Program {
    /// A program from a validated path, with its nominal timing; fails if the generator
    /// refuses a step (then the path is rejected).
    pub fn new(
        path: &Path,
        vp: &ValidPath<'_>,
        timing: &Timing,
        start: &Joints2,
    ) -> Result<Box<Self>, (usize, OtgError)> {
        let mut p = Self::blank(path);
        p.fill(path, vp, timing, start)?;
        Ok(p)
    }

    /// An empty program, as a pool slot.
    pub fn blank(empty: &Path) -> Box<Self> {
        Box::new(Self {
            path: *empty,
            steps: [None; MAX_STEPS],
            n_steps: 0,
            moves: (0..MAX_STEPS)
                .map(|_| WaypointTrajectory::default())
                .collect(),
            input: Box::default(),
            step_durations: [0.0; MAX_STEPS],
            deviations: [0.0; MAX_STEPS],
            duration: 0.0,
        })
    }

    /// Refills this program in place from `path` (allocation-free reuse).
    pub fn fill(
        &mut self,
        path: &Path,
        vp: &ValidPath<'_>,
        timing: &Timing,
        start: &Joints2,
    ) -> Result<(), (usize, OtgError)> {
        self.path = *path;
        self.steps = [None; MAX_STEPS];
        self.n_steps = vp.len();
        for (i, s) in vp.steps().enumerate() {
            self.steps[i] = Some(s);
        }
        self.retime(timing, start)
    }

    fn retime(&mut self, timing: &Timing, start: &Joints2) -> Result<(), (usize, OtgError)> {
        let mut q = *start;
        let mut total = 0.0;
        self.step_durations = [0.0; MAX_STEPS];
        self.deviations = [0.0; MAX_STEPS];
        for si in 0..self.n_steps {
            let Some(step) = self.steps[si] else { continue };
            let d = match step {
                ValidStep::Move {
                    arms, first, count, ..
                } => {
                    let dofs = arms.composite_len();
                    move_input(&self.path, arms, first, count, timing, si, &mut self.input);
                    let traj = &mut self.moves[si];
                    WaypointTrajectory::plan(&self.input, traj).map_err(|e| (si, e))?;
                    self.deviations[si] = traj.max_deviation();
                    let last = &self.path.waypoints[first + count - 1][..dofs];
                    crate::accept::scatter(arms, last, &mut q);
                    traj.duration()
                }
                ValidStep::Jaw {
                    arm,
                    target,
                    dwell_s,
                    ..
                } => {
                    let lim = jaw_limits(arm, &timing.limits);
                    let line = Line::new(1, &pad(&[q[arm.index()][JAW]]), &pad(&[target]), &lim)
                        .map_err(|e| (si, e))?;
                    q[arm.index()][JAW] = target;
                    total += dwell_s;
                    line.nominal_duration()
                }
            };
            self.step_durations[si] = d;
            total += d;
        }
        self.duration = total;
        Ok(())
    }
}

/// The waypoint input of move step `si`.
fn move_input(
    path: &Path,
    arms: ArmMask,
    first: usize,
    count: usize,
    timing: &Timing,
    si: usize,
    out: &mut WaypointInput,
) {
    let dofs = arms.composite_len();
    let lim = composite_limits(arms, &timing.limits);
    out.dofs = dofs;
    out.count = count;
    for (w, src) in out.waypoints[..count]
        .iter_mut()
        .zip(&path.waypoints[first..first + count])
    {
        *w = pad(&src[..dofs]);
    }
    out.limits = Limits {
        max_velocity: lim.vmax,
        max_acceleration: lim.amax,
        max_jerk: lim.jmax,
    };
    out.delta = timing.deviation[si];
    out.weights = [1.0; MAX_DOFS];
    for k in 0..arms.arms().count() {
        out.weights[k * JOINTS_PER_ARM..(k + 1) * JOINTS_PER_ARM].copy_from_slice(&timing.weights);
    }
    out.brake_reserve = timing.brake_reserve;
}

fn pad(xs: &[f64]) -> Vector {
    let mut v = [0.0; MAX_DOFS];
    v[..xs.len()].copy_from_slice(xs);
    v
}

/// The limits of a composite of `arms`, in id order.
pub fn composite_limits(arms: ArmMask, limits: &[ArmLimits; 2]) -> JointLimits {
    let mut out = JointLimits {
        vmax: [0.0; MAX_DOFS],
        amax: [0.0; MAX_DOFS],
        jmax: [0.0; MAX_DOFS],
    };
    for (k, arm) in arms.arms().enumerate() {
        let l = &limits[arm.index()];
        let r = k * JOINTS_PER_ARM..(k + 1) * JOINTS_PER_ARM;
        out.vmax[r.clone()].copy_from_slice(&l.vmax);
        out.amax[r.clone()].copy_from_slice(&l.amax);
        out.jmax[r].copy_from_slice(&l.jmax);
    }
    out
}

fn jaw_limits(arm: ArmId, limits: &[ArmLimits; 2]) -> JointLimits {
    let l = &limits[arm.index()];
    JointLimits {
        vmax: [l.vmax[JAW]; MAX_DOFS],
        amax: [l.amax[JAW]; MAX_DOFS],
        jmax: [l.jmax[JAW]; MAX_DOFS],
    }
}

/// Something the executor reports from a tick.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Happening {
    /// Step `i` started.
    StepStarted(usize),
    /// Step `i` finished.
    StepFinished(usize),
    /// A jaw reached its target: (arm, step, closed?).
    JawReached(ArmId, usize, bool),
    /// The whole path finished.
    PathFinished,
    /// The arms came to rest after a brake.
    AtRest,
    /// The generator failed on a line (the executor holds where it is).
    GeneratorFailed(usize),
}

/// The happenings of one tick, allocation-free. A tick can run through every step (moves
/// and jaw moves of zero length, dwells of zero), with at most three happenings each.
#[derive(Debug, Clone, Copy)]
pub struct Happenings {
    items: [Option<Happening>; 3 * MAX_STEPS + 2],
    n: usize,
}

impl Default for Happenings {
    fn default() -> Self {
        Self {
            items: [None; 3 * MAX_STEPS + 2],
            n: 0,
        }
    }
}

impl Happenings {
    fn push(&mut self, h: Happening) {
        if let Some(slot) = self.items.get_mut(self.n) {
            *slot = Some(h);
            self.n += 1;
        }
    }

    /// The happenings in order.
    pub fn iter(&self) -> impl Iterator<Item = Happening> + '_ {
        self.items[..self.n].iter().flatten().copied()
    }
}

#[derive(Debug, Clone, Copy, PartialEq)]
enum Activity {
    Idle,
    Move { step: usize },
    Jaw { step: usize },
    Dwell { step: usize, left: f64 },
}

/// The executor.
#[derive(Debug)]
pub struct Executor {
    limits: [ArmLimits; 2],
    program: Box<Program>,
    loaded: bool,
    activity: Activity,
    /// The running move step's timer (over `program.moves[step]`).
    timer: PathTimer,
    /// The running jaw step's line.
    line: Line,
    setpoint: JointState,
    braking: bool,
    path_time: f64,
    remaining_after_step: f64,
    jaw_from: f64,
    rest_pending: bool,
}

impl Executor {
    /// An idle executor holding `start`.
    pub fn new(limits: [ArmLimits; 2], start: Joints2) -> Self {
        let empty = Path {
            ..shm_types::zeroed()
        };
        let idle = Line::new(
            1,
            &[0.0; MAX_DOFS],
            &[0.0; MAX_DOFS],
            &jaw_limits(ArmId::Needle, &limits),
        )
        .unwrap_or_else(|_| unreachable!("a zero-length line needs no calculation"));
        let program = Program::blank(&empty);
        let timer = PathTimer::new(&program.moves[0]);
        Self {
            limits,
            program,
            loaded: false,
            activity: Activity::Idle,
            timer,
            line: idle,
            setpoint: JointState {
                p: start,
                ..Default::default()
            },
            braking: false,
            path_time: 0.0,
            remaining_after_step: 0.0,
            jaw_from: 0.0,
            rest_pending: false,
        }
    }

    /// The current setpoint.
    pub fn setpoint(&self) -> &JointState {
        &self.setpoint
    }

    /// Sets the setpoint at rest (after a plant reset).
    pub fn place(&mut self, q: Joints2) {
        self.abandon();
        self.setpoint = JointState {
            p: q,
            ..Default::default()
        };
    }

    /// True while a path is loaded (running, braking or held).
    pub fn has_path(&self) -> bool {
        self.loaded
    }

    /// The loaded program.
    pub fn program(&self) -> Option<&Program> {
        self.loaded.then_some(&*self.program)
    }

    /// The active step index.
    pub fn step(&self) -> usize {
        match self.activity {
            Activity::Move { step } | Activity::Jaw { step } | Activity::Dwell { step, .. } => step,
            Activity::Idle => 0,
        }
    }

    /// Time into the path and time left, in s.
    pub fn progress(&self) -> (f64, f64) {
        let left = match self.activity {
            Activity::Idle => 0.0,
            Activity::Move { step } => {
                self.timer.remaining(&self.program.moves[step]) + self.remaining_after_step
            }
            Activity::Jaw { .. } => self.line.remaining() + self.remaining_after_step,
            Activity::Dwell { left, .. } => left + self.remaining_after_step,
        };
        (self.path_time, left)
    }

    /// True while braking.
    pub fn braking(&self) -> bool {
        self.braking
    }

    /// Swaps `program` in as the active path, starting now. The previous program's box is
    /// handed back for reuse (no allocation on the tick).
    pub fn load(&mut self, program: Box<Program>) -> Box<Program> {
        let old = core::mem::replace(&mut self.program, program);
        self.loaded = true;
        self.braking = false;
        self.path_time = 0.0;
        self.remaining_after_step = self.program.duration;
        self.activity = Activity::Idle;
        old
    }

    /// Drops the path; the setpoint stays where it is, at rest.
    pub fn abandon(&mut self) {
        self.loaded = false;
        self.activity = Activity::Idle;
        self.braking = false;
        self.setpoint.v = [[0.0; 5]; 2];
        self.setpoint.a = [[0.0; 5]; 2];
    }

    /// Brakes along the current path to rest. Returns false when the generator failed (the
    /// setpoint then stays as it is, which a kinematic plant can follow; the caller faults).
    pub fn brake(&mut self) -> bool {
        self.braking = true;
        self.rest_pending = true;
        match self.activity {
            Activity::Move { step } => {
                self.timer.brake(&self.program.moves[step]);
                true
            }
            Activity::Jaw { .. } => self.line.brake().is_ok(),
            _ => true,
        }
    }

    /// Continues a held path. Returns false when the generator failed to re-time the rest
    /// of a line (the arms then stay held).
    pub fn resume(&mut self) -> bool {
        self.braking = false;
        match self.activity {
            Activity::Move { step } => {
                self.timer.resume(&self.program.moves[step]);
                self.timer.phase() != PathPhase::Held
            }
            Activity::Jaw { .. } => self.line.resume().is_ok(),
            _ => true,
        }
    }

    /// Where both arms come to rest if told to hold now.
    pub fn rest_point(&self) -> Joints2 {
        let mut q = self.setpoint.p;
        let mut v = [0.0; MAX_DOFS];
        match self.activity {
            Activity::Move { step } => {
                if let Some(ValidStep::Move { arms, .. }) = self.program.steps[step] {
                    self.timer.rest_point(&self.program.moves[step], &mut v);
                    crate::accept::scatter(arms, &v[..arms.composite_len()], &mut q);
                }
            }
            Activity::Jaw { step } => {
                if let Some(ValidStep::Jaw { arm, .. }) = self.program.steps[step] {
                    self.line.rest_point(&mut v);
                    q[arm.index()][JAW] = v[0];
                }
            }
            _ => {}
        }
        q
    }

    /// Advances by `dt` seconds of nominal time.
    pub fn tick(&mut self, dt: f64) -> Happenings {
        let mut out = Happenings::default();
        if !self.loaded {
            return out;
        }
        if !self.braking || !matches!(self.activity, Activity::Dwell { .. }) {
            self.path_time += dt;
        }
        let mut budget = dt;
        // Each pass either consumes the budget or finishes one step or dwell.
        for _ in 0..2 * MAX_STEPS + 2 {
            match self.activity {
                Activity::Idle => {
                    if self.braking {
                        self.report_rest(&mut out);
                        return out;
                    }
                    if !self.start_step(0, &mut out) {
                        return out;
                    }
                }
                Activity::Move { step } => {
                    let k = self.timer.advance(&self.program.moves[step], budget);
                    self.write_move(step, &k);
                    match self.timer.phase() {
                        // Held, or braked onto the end of the move: at rest there.
                        PathPhase::Held | PathPhase::Finished if self.braking => {
                            self.report_rest(&mut out);
                            return out;
                        }
                        PathPhase::Held => {
                            // Held without a brake: a resume found no way to restart (its
                            // one-joint calculations failed). Report it; the core faults.
                            out.push(Happening::GeneratorFailed(step));
                            self.abandon();
                            return out;
                        }
                        PathPhase::Finished => {
                            budget = self.timer.overshoot();
                            out.push(Happening::StepFinished(step));
                            if !self.start_step(step + 1, &mut out) {
                                return out;
                            }
                        }
                        _ => return out,
                    }
                }
                Activity::Jaw { step } => {
                    let over = self.line.advance(budget);
                    self.write_jaw(step);
                    match self.line.phase() {
                        Phase::Held | Phase::Done if self.braking => {
                            self.report_rest(&mut out);
                            return out;
                        }
                        Phase::Done => {
                            budget = over;
                            self.start_dwell(step, &mut out);
                        }
                        _ => return out,
                    }
                }
                Activity::Dwell { step, left } => {
                    if self.braking {
                        // Nothing moves during a dwell: at rest at once, and the dwell
                        // waits for the resume.
                        self.report_rest(&mut out);
                        return out;
                    }
                    if budget < left {
                        self.activity = Activity::Dwell {
                            step,
                            left: left - budget,
                        };
                        return out;
                    }
                    budget -= left;
                    out.push(Happening::StepFinished(step));
                    if !self.start_step(step + 1, &mut out) {
                        return out;
                    }
                }
            }
            if budget <= 0.0 {
                return out;
            }
        }
        out
    }

    /// Reports `AtRest` once per brake.
    fn report_rest(&mut self, out: &mut Happenings) {
        if core::mem::take(&mut self.rest_pending) {
            out.push(Happening::AtRest);
        }
    }

    fn write_move(&mut self, step: usize, k: &KinState) {
        if let Some(ValidStep::Move { arms, .. }) = self.program.steps[step] {
            for (i, arm) in arms.arms().enumerate() {
                let r = i * JOINTS_PER_ARM..(i + 1) * JOINTS_PER_ARM;
                self.setpoint.p[arm.index()].copy_from_slice(&k.position[r.clone()]);
                self.setpoint.v[arm.index()].copy_from_slice(&k.velocity[r.clone()]);
                self.setpoint.a[arm.index()].copy_from_slice(&k.acceleration[r]);
            }
        }
    }

    fn write_jaw(&mut self, step: usize) {
        if let Some(ValidStep::Jaw { arm, .. }) = self.program.steps[step] {
            let mut k = KinState::default();
            self.line.state(&mut k);
            self.setpoint.p[arm.index()][JAW] = k.position[0];
            self.setpoint.v[arm.index()][JAW] = k.velocity[0];
            self.setpoint.a[arm.index()][JAW] = k.acceleration[0];
        }
    }

    /// Starts step `i` (or finishes the path); false when nothing more runs this tick.
    fn start_step(&mut self, i: usize, out: &mut Happenings) -> bool {
        if i >= self.program.n_steps {
            self.activity = Activity::Idle;
            self.loaded = false;
            out.push(Happening::PathFinished);
            return false;
        }
        out.push(Happening::StepStarted(i));
        self.remaining_after_step =
            (self.remaining_after_step - self.program.step_durations[i]).max(0.0);
        match self.program.steps[i] {
            Some(ValidStep::Move { .. }) => {
                self.timer = PathTimer::new(&self.program.moves[i]);
                self.activity = Activity::Move { step: i };
                true
            }
            Some(ValidStep::Jaw { arm, target, .. }) => {
                let lim = jaw_limits(arm, &self.limits);
                self.jaw_from = self.setpoint.p[arm.index()][JAW];
                let from = pad(&[self.jaw_from]);
                match Line::new(1, &from, &pad(&[target]), &lim) {
                    Ok(l) => {
                        self.line = l;
                        self.activity = Activity::Jaw { step: i };
                        true
                    }
                    Err(_) => {
                        out.push(Happening::GeneratorFailed(i));
                        self.abandon();
                        false
                    }
                }
            }
            None => false,
        }
    }

    /// The jaw of step `step` reached its target: its dwell starts.
    fn start_dwell(&mut self, step: usize, out: &mut Happenings) {
        let (arm, target, dwell_s) = match self.program.steps[step] {
            Some(ValidStep::Jaw {
                arm,
                target,
                dwell_s,
                ..
            }) => (arm, target, dwell_s),
            _ => return,
        };
        out.push(Happening::JawReached(arm, step, target < self.jaw_from));
        self.remaining_after_step = (self.remaining_after_step - dwell_s).max(0.0);
        self.activity = Activity::Dwell {
            step,
            left: dwell_s,
        };
    }
}
