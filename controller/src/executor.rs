//! The path executor: turns an accepted path into timed, jerk-limited setpoints, step by
//! step, and brakes along it on hold, e-stop and shutdown.
//!
//! # Behavior
//! - A `Move` step runs its waypoints as straight joint-space lines, each a jerk-limited
//!   profile from rest to rest ([`crate::motion::Line`]): the setpoint never leaves the
//!   polyline the planner and the acceptance check validated, so the corridor deviation is
//!   zero. Arms not in the step hold their setpoint.
//! - A `Jaw` step moves one jaw within its own limits, then dwells. The next step starts only
//!   when the previous one has finished.
//! - `hold` brakes the current line to rest along the line and keeps the path; `resume`
//!   re-times the rest of that line from rest and carries on. An e-stop brakes the same way,
//!   as fast as the limits allow, and the path is then abandoned.
//! - Time is the nominal tick time: the executor advances by the scheduled period times the
//!   ticks elapsed, so a missed tick does not shift the trajectory.
//!
//! # Performance
//! Allocation-free; one 1-DoF generator calculation when a line starts or brakes, otherwise
//! one profile evaluation per tick.

use shm_types::{
    ArmMask, JAW, JOINTS_PER_ARM, MAX_STEPS, MAX_WAYPOINTS, Path, ValidPath, ValidStep,
};
use sim_bridge::ArmId;
use sim_bridge::description::JointLimits as ArmLimits;
use sim_bridge::plant::{JointState, Joints2};

use crate::motion::{JointLimits, Line, Phase, Vector};
use crate::otg::{KinState, MAX_DOFS, OtgError};

/// An accepted path as the executor keeps it: the raw path and its validated steps.
#[derive(Debug, Clone)]
pub struct Program {
    /// The path, copied out of shared memory.
    pub path: Path,
    /// The validated steps.
    pub steps: [Option<ValidStep>; MAX_STEPS],
    /// Number of steps.
    pub n_steps: usize,
    /// The nominal duration of each line, rest to rest (moves: one per segment, flattened
    /// in step order; jaw steps: one each, dwell excluded).
    pub line_durations: [f64; MAX_WAYPOINTS + MAX_STEPS],
    /// The path's nominal duration, dwells included.
    pub duration: f64,
}

impl Program {
    /// A program from a validated path, with its nominal timing; fails if the generator
    /// refuses a line (then the path is rejected).
    pub fn new(
        path: &Path,
        vp: &ValidPath<'_>,
        limits: &[ArmLimits; 2],
        start: &Joints2,
    ) -> Result<Box<Self>, (usize, OtgError)> {
        let mut p = Box::new(Self {
            path: *path,
            steps: [None; MAX_STEPS],
            n_steps: vp.len(),
            line_durations: [0.0; MAX_WAYPOINTS + MAX_STEPS],
            duration: 0.0,
        });
        for (i, s) in vp.steps().enumerate() {
            p.steps[i] = Some(s);
        }
        p.retime(limits, start)?;
        Ok(p)
    }

    /// An empty program, as a pool slot.
    pub fn blank(empty: &Path) -> Box<Self> {
        Box::new(Self {
            path: *empty,
            steps: [None; MAX_STEPS],
            n_steps: 0,
            line_durations: [0.0; MAX_WAYPOINTS + MAX_STEPS],
            duration: 0.0,
        })
    }

    /// Refills this program in place from `path` (allocation-free reuse).
    pub fn fill(
        &mut self,
        path: &Path,
        vp: &ValidPath<'_>,
        limits: &[ArmLimits; 2],
        start: &Joints2,
    ) -> Result<(), (usize, OtgError)> {
        self.path = *path;
        self.steps = [None; MAX_STEPS];
        self.n_steps = vp.len();
        for (i, s) in vp.steps().enumerate() {
            self.steps[i] = Some(s);
        }
        self.retime(limits, start)
    }

    fn retime(
        &mut self,
        limits: &[ArmLimits; 2],
        start: &Joints2,
    ) -> Result<(), (usize, OtgError)> {
        let mut q = *start;
        let mut li = 0;
        let mut total = 0.0;
        for si in 0..self.n_steps {
            let Some(step) = self.steps[si] else { continue };
            match step {
                ValidStep::Move {
                    arms, first, count, ..
                } => {
                    let lim = composite_limits(arms, limits);
                    let dofs = arms.composite_len();
                    for seg in 0..count - 1 {
                        let a = pad(&self.path.waypoints[first + seg][..dofs]);
                        let b = pad(&self.path.waypoints[first + seg + 1][..dofs]);
                        let line = Line::new(dofs, &a, &b, &lim).map_err(|e| (si, e))?;
                        self.line_durations[li] = line.nominal_duration();
                        total += line.nominal_duration();
                        li += 1;
                    }
                    let last = &self.path.waypoints[first + count - 1][..dofs];
                    crate::accept::scatter(arms, last, &mut q);
                }
                ValidStep::Jaw {
                    arm,
                    target,
                    dwell_s,
                    ..
                } => {
                    let lim = jaw_limits(arm, limits);
                    let line = Line::new(1, &pad(&[q[arm.index()][JAW]]), &pad(&[target]), &lim)
                        .map_err(|e| (si, e))?;
                    self.line_durations[li] = line.nominal_duration();
                    total += line.nominal_duration() + dwell_s;
                    li += 1;
                    q[arm.index()][JAW] = target;
                }
            }
        }
        self.duration = total;
        Ok(())
    }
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

/// Up to four happenings per tick, allocation-free.
#[derive(Debug, Clone, Copy, Default)]
pub struct Happenings {
    items: [Option<Happening>; 4],
    n: usize,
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
    Line { step: usize, seg: usize },
    Dwell { step: usize, left: f64 },
}

/// The executor.
#[derive(Debug)]
pub struct Executor {
    limits: [ArmLimits; 2],
    program: Box<Program>,
    loaded: bool,
    activity: Activity,
    line: Line,
    line_index: usize,
    setpoint: JointState,
    braking: bool,
    path_time: f64,
    remaining_after_line: f64,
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
        Self {
            limits,
            program: Program::blank(&empty),
            loaded: false,
            activity: Activity::Idle,
            line: idle,
            line_index: 0,
            setpoint: JointState {
                p: start,
                ..Default::default()
            },
            braking: false,
            path_time: 0.0,
            remaining_after_line: 0.0,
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
            Activity::Line { step, .. } | Activity::Dwell { step, .. } => step,
            Activity::Idle => 0,
        }
    }

    /// Time into the path and time left, in s.
    pub fn progress(&self) -> (f64, f64) {
        let left = match self.activity {
            Activity::Idle => 0.0,
            Activity::Line { .. } => self.line.remaining() + self.remaining_after_line,
            Activity::Dwell { left, .. } => left + self.remaining_after_line,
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
        self.line_index = 0;
        self.remaining_after_line = self.program.duration;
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

    /// Brakes along the current line to rest. Returns false when the generator failed (the
    /// setpoint then stays as it is, which a kinematic plant can follow; the caller faults).
    pub fn brake(&mut self) -> bool {
        self.braking = true;
        self.rest_pending = true;
        match self.activity {
            Activity::Line { .. } => self.line.brake().is_ok(),
            _ => true,
        }
    }

    /// Continues a held path.
    pub fn resume(&mut self) -> bool {
        self.braking = false;
        match self.activity {
            Activity::Line { .. } => self.line.resume().is_ok(),
            _ => true,
        }
    }

    /// Where both arms come to rest if told to hold now.
    pub fn rest_point(&self) -> Joints2 {
        let mut q = self.setpoint.p;
        if let Activity::Line { step, .. } = self.activity
            && let Some(s) = self.program.steps[step]
        {
            let mut v = [0.0; MAX_DOFS];
            self.line.rest_point(&mut v);
            match s {
                ValidStep::Move { arms, .. } => {
                    crate::accept::scatter(arms, &v[..arms.composite_len()], &mut q)
                }
                ValidStep::Jaw { arm, .. } => q[arm.index()][JAW] = v[0],
            }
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
        // Each pass either consumes the budget or finishes one line, dwell or step.
        for _ in 0..MAX_WAYPOINTS + 2 * MAX_STEPS {
            match self.activity {
                Activity::Idle => {
                    if self.braking {
                        if core::mem::take(&mut self.rest_pending) {
                            out.push(Happening::AtRest);
                        }
                        return out;
                    }
                    if !self.start_step(0, &mut out) {
                        return out;
                    }
                }
                Activity::Line { step, seg } => {
                    let was_braking = self.line.phase() == Phase::Braking;
                    let over = self.line.advance(budget);
                    self.write_line(step);
                    match self.line.phase() {
                        Phase::Held => {
                            if was_braking {
                                out.push(Happening::AtRest);
                            }
                            return out;
                        }
                        Phase::Done if !self.braking => {
                            budget = over;
                            self.line_index += 1;
                            if !self.next_line(step, seg + 1, &mut out) {
                                return out;
                            }
                        }
                        Phase::Done => {
                            // Braked exactly onto the end of the line: at rest there.
                            out.push(Happening::AtRest);
                            return out;
                        }
                        _ => return out,
                    }
                    if budget <= 0.0 {
                        return out;
                    }
                }
                Activity::Dwell { step, left } => {
                    if self.braking {
                        // Nothing moves during a dwell: at rest at once, and the dwell
                        // waits for the resume.
                        if core::mem::take(&mut self.rest_pending) {
                            out.push(Happening::AtRest);
                        }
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
        }
        out
    }

    fn write_line(&mut self, step: usize) {
        let Some(s) = self.program.steps[step] else {
            return;
        };
        let mut k = KinState::default();
        self.line.state(&mut k);
        match s {
            ValidStep::Move { arms, .. } => {
                for (i, arm) in arms.arms().enumerate() {
                    let r = i * JOINTS_PER_ARM..(i + 1) * JOINTS_PER_ARM;
                    self.setpoint.p[arm.index()].copy_from_slice(&k.position[r.clone()]);
                    self.setpoint.v[arm.index()].copy_from_slice(&k.velocity[r.clone()]);
                    self.setpoint.a[arm.index()].copy_from_slice(&k.acceleration[r]);
                }
            }
            ValidStep::Jaw { arm, .. } => {
                self.setpoint.p[arm.index()][JAW] = k.position[0];
                self.setpoint.v[arm.index()][JAW] = k.velocity[0];
                self.setpoint.a[arm.index()][JAW] = k.acceleration[0];
            }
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
        match self.program.steps[i] {
            Some(ValidStep::Move { .. }) => self.next_line(i, 0, out),
            Some(ValidStep::Jaw { arm, target, .. }) => {
                let lim = jaw_limits(arm, &self.limits);
                self.jaw_from = self.setpoint.p[arm.index()][JAW];
                let from = pad(&[self.jaw_from]);
                match Line::new(1, &from, &pad(&[target]), &lim) {
                    Ok(l) => {
                        self.line = l;
                        self.take_line_duration();
                        self.activity = Activity::Line { step: i, seg: 0 };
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

    fn take_line_duration(&mut self) {
        let d = self
            .program
            .line_durations
            .get(self.line_index)
            .copied()
            .unwrap_or(0.0);
        self.remaining_after_line = (self.remaining_after_line - d).max(0.0);
    }

    /// Moves to segment `seg` of step `step`, or past the step's end.
    fn next_line(&mut self, step: usize, seg: usize, out: &mut Happenings) -> bool {
        match self.program.steps[step] {
            Some(ValidStep::Move {
                arms, first, count, ..
            }) => {
                if seg + 1 >= count {
                    out.push(Happening::StepFinished(step));
                    return self.start_step(step + 1, out);
                }
                let dofs = arms.composite_len();
                let a = pad(&self.program.path.waypoints[first + seg][..dofs]);
                let b = pad(&self.program.path.waypoints[first + seg + 1][..dofs]);
                match Line::new(dofs, &a, &b, &composite_limits(arms, &self.limits)) {
                    Ok(l) => {
                        self.line = l;
                        self.take_line_duration();
                        self.activity = Activity::Line { step, seg };
                        true
                    }
                    Err(_) => {
                        out.push(Happening::GeneratorFailed(step));
                        self.abandon();
                        false
                    }
                }
            }
            Some(ValidStep::Jaw {
                arm,
                target,
                dwell_s,
                ..
            }) => {
                out.push(Happening::JawReached(arm, step, target < self.jaw_from));
                self.remaining_after_line = (self.remaining_after_line - dwell_s).max(0.0);
                self.activity = Activity::Dwell {
                    step,
                    left: dwell_s,
                };
                true
            }
            None => false,
        }
    }
}
