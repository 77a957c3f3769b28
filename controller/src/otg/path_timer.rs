//! Executing a [`WaypointTrajectory`] with braking along the path.
//!
//! # Behavior
//! Every brake keeps the path's geometry, so the corridor holds; only the timing changes.
//! Which timing change depends on where the brake starts:
//!
//! **A 1-D stop along the segment**, on a line piece. Its arc length stops time-optimally
//! under the segment's full scalar limits (the closed-form transfer to zero speed), the
//! quickest stop there is, with zero corridor deviation. It is taken on every full line piece
//! (from rest to rest, planned at the full limits: the nominal piece itself rests at the
//! segment's end under the same limits, so the stop always fits) and, at σ = 1, on a line
//! piece that runs into a corner piece when the stop ends on the segment before the
//! waypoint (possibly past the piece's end). In a corner piece, or where that stop does not
//! fit, the brake runs on at σ = 1 to the start or end of a line piece ahead from which one
//! fits. Resume on a full piece re-times the rest of the segment from rest (one one-joint
//! calculation) and rejoins the nominal trajectory at the segment's end, where both are at
//! rest; on another line piece it rejoins the nominal trajectory at the piece's end in its
//! moving state, or restarts through the corner's waypoint (docs/otg.md).
//!
//! **Time-scaling** as the last resort (corner pieces and the line pieces next to them that
//! neither start nor end at rest are planned with the braking reserve for it). The timer plays the
//! nominal trajectory `q(s)` at path time `s(t)` with the time-scale `σ = ds/dt ∈ [0, 1]`.
//! Running is σ = 1. Braking brings σ to 0 with the time-optimal jerk-limited transfer under
//! `|σ'| ≤ D`, `|σ''| ≤ E`; resuming brings it back to 1 the same way. The joint state is
//! - velocity `q'·σ`, within vmax because σ ≤ 1;
//! - acceleration `q''·σ² + q'·σ'`;
//! - jerk `q'''·σ³ + 3·q''·σ·σ' + q'·σ''`.
//!
//! With the peaks `V_k = max|q'_k|`, `A_k = max|q''_k|`, `J_k = max|q'''_k|` over the stretch
//! of path the transfer covers, the limits hold whenever `A_k + V_k·D ≤ amax_k` and
//! `J_k + 3·A_k·D + V_k·E ≤ jmax_k` for every joint. The peaks of the whole trajectory
//! ([`WaypointTrajectory::scaled_peaks`]) give limits valid anywhere; each brake and resume
//! fits larger ones to its own stretch (`fit_scale`). The reserve
//! ([`super::waypoints::WaypointInput::brake_reserve`]) keeps both positive. A time-scaled
//! brake from the nominal trajectory is a *staged stop* ([`super::scale`]): as σ falls past
//! fixed levels it re-fits D and E to the headroom the nominal terms (`σ²`, `σ³`) leave,
//! under the same stretch's peaks, which rests 5–10× sooner than one transfer (docs/otg.md,
//! "Staged stops"). A resume asked for during a time-scaled brake starts once that brake is
//! at rest.
//!
//! **At rest points.** Where the nominal trajectory is at rest (its start, every stop, its
//! end) the state is rest whatever σ is. A time-scaled brake that reaches one is held there,
//! and a time-scaled resume that reaches one runs on at σ = 1 from there. So time-scaling
//! never runs into a full line piece, and a brake started near a stop rests no later than
//! the stop.
//!
//! **At landing pieces.** A line piece that comes from a corner and ends at rest (on a stop
//! or the path's end) is planned at the full limits, so it is never time-scaled either. A
//! time-scaled brake or resume that reaches its start turns there into a 1-D motion along
//! its segment from the scaled state: the quickest stop, which is also the shortest (from
//! any state of the piece's own motion, itself a stop under the same limits, it ends before
//! the segment's end; from the slower scaled states the tests reach it does too), or the
//! quickest move to rest at the segment's end. `rest_point` predicts the same.
//!
//! **At departing pieces.** A line piece that leaves a rest point into a corner is planned
//! at the full limits too. Time-scaling never reaches it (it starts at a rest point). A brake
//! on it is a 1-D stop along it, or runs on at σ = 1 to a line piece where a stop fits, or
//! to its own end and time-scales from there (`Switch::Scale`), whichever rests sooner.
//!
//! # Performance
//! [`PathTimer::advance`] is one trajectory evaluation plus one 1-D profile evaluation.
//! [`PathTimer::rest_point`] and a brake or resume that time-scales fit their limits: a few
//! rounds of peaks over the pieces of the stretch (microseconds); a brake that time-scales
//! then builds its staged stop, up to 7 stages of 7 candidate transfers and a root of the
//! level crossing each (`scale_staged_stop` in the `otg` bench). Most brakes are 1-D stops
//! or run on, and never do. A resume on a full line
//! piece runs one one-joint calculation (about a microsecond). No allocation.

use super::profile::{Profile, Pva};
use super::scale::{RUNNING, Scale, stage_limits, staged_stop};
use super::sync::{Trajectory, calculate};
use super::transfer::{Transfer, transfer};
use super::types::{Input, Joints, KinState, MAX_DOFS};
use super::waypoints::WaypointTrajectory;

/// What the timer is doing.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum PathPhase {
    /// Playing the nominal trajectory (σ = 1).
    Running,
    /// Bringing the motion to rest along the path.
    Braking,
    /// At rest on the path before its end.
    Held,
    /// Bringing the motion back to the nominal trajectory.
    Resuming,
    /// At rest at the last waypoint.
    Finished,
}

/// A motion off the nominal timing along a line piece's segment: its arc length follows
/// `prof`.
#[derive(Clone, Copy, Debug, PartialEq)]
struct LineMotion {
    piece: usize,
    prof: Profile,
    tau: f64,
    /// A restart that rests at the segment's far waypoint (`Piece::reach`), from where the
    /// next segment's line piece restarts.
    to_corner: bool,
}

impl LineMotion {
    fn now(&self) -> Pva {
        self.prof.at(self.tau.min(self.prof.duration()))
    }
}

/// What a deferred brake does where it leaves the nominal trajectory.
#[derive(Clone, Copy, Debug, PartialEq)]
enum Switch {
    /// Stop along line piece `.0`'s segment.
    Stop(usize),
    /// Time-scale from there: the end of a departing piece (planned at the full limits, so
    /// never time-scaled itself) where no stop ahead rests sooner.
    Scale,
}

/// Time-scaling state machine over one [`WaypointTrajectory`]. It holds no reference: pass
/// the same trajectory to every call.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PathTimer {
    phase: PathPhase,
    /// Path time now (on a line motion: where it left the nominal timing).
    s: f64,
    /// Time-scale and its derivative now.
    sigma: f64,
    sigma_dot: f64,
    /// The running time-scale motion: p = path time since `s0`, v = σ, a = σ'.
    scale: Scale,
    s0: f64,
    tau: f64,
    /// The landing line piece the running time-scale transfer would run into, where it
    /// turns into a 1-D motion along that piece's segment.
    land: Option<usize>,
    /// Limits of σ' and σ'' of the running time-scale transfer.
    d: f64,
    e: f64,
    /// Limits of σ' and σ'' that hold over the whole trajectory.
    global: (f64, f64),
    /// Duration of the staged stop from σ = 1 under the whole trajectory's peaks.
    global_stop: f64,
    duration: f64,
    /// Set while the motion is a 1-D stop or restart on a line piece.
    line: Option<LineMotion>,
    /// A resume asked for during such a stop, started once at rest.
    resume_pending: bool,
    /// A brake asked for during a 1-D restart whose stop would not end on its piece,
    /// started once the restart has rejoined the nominal trajectory.
    brake_pending: bool,
    /// A brake that runs on at σ = 1 to path time `.0` (the start or the end of a line
    /// piece), then stops along that piece's segment or time-scales from there.
    deferred: Option<(f64, Switch)>,
    /// The part of the last `advance`'s dt past the end of the path.
    over: f64,
}

impl PathTimer {
    /// A timer at rest at the start of `traj`, running (call [`PathTimer::advance`]).
    pub fn new(traj: &WaypointTrajectory) -> PathTimer {
        let (d, e) = global_scale_limits(traj);
        let global_stop = staged_stop(
            traj.limits(),
            traj.dofs(),
            |k| traj.scaled_peaks(k),
            RUNNING,
        )
        .map_or(transfer(1.0, 0.0, 0.0, e, d).dur, |(sc, _)| sc.duration());
        PathTimer {
            phase: if traj.duration() > 0.0 {
                PathPhase::Running
            } else {
                PathPhase::Finished
            },
            s: 0.0,
            sigma: 1.0,
            sigma_dot: 0.0,
            scale: Scale::default(),
            s0: 0.0,
            tau: 0.0,
            land: None,
            d,
            e,
            global: (d, e),
            global_stop,
            duration: traj.duration(),
            line: None,
            resume_pending: false,
            brake_pending: false,
            deferred: None,
            over: 0.0,
        }
    }

    /// The limits (D, E) of σ' and σ'' this timer brakes and resumes with (of a staged stop,
    /// its first stage's).
    pub fn scale_limits(&self) -> (f64, f64) {
        (self.d, self.e)
    }

    /// The phase.
    pub fn phase(&self) -> PathPhase {
        self.phase
    }

    /// Path time now: the time at which the nominal trajectory passes the current position.
    pub fn path_time(&self, traj: &WaypointTrajectory) -> f64 {
        match &self.line {
            None => self.s,
            Some(lm) => {
                // The nominal line piece is monotone in its arc length.
                let p = traj.piece(lm.piece);
                p.t0 + time_at(|t| p.profile.at(t).p, lm.now().p, p.profile.duration())
            }
        }
    }

    /// True when at rest (held or finished).
    pub fn is_at_rest(&self) -> bool {
        matches!(self.phase, PathPhase::Held | PathPhase::Finished)
    }

    /// True at the last waypoint.
    pub fn is_finished(&self) -> bool {
        self.phase == PathPhase::Finished
    }

    /// The part of the last [`Self::advance`]'s dt that lies past the end of the path (all of
    /// it when the path had already finished), so a caller can run on into what follows
    /// within the same tick.
    pub fn overshoot(&self) -> f64 {
        self.over
    }

    /// Nominal path time left to the end (the wall time left when running).
    pub fn remaining(&self, traj: &WaypointTrajectory) -> f64 {
        (self.duration - self.path_time(traj)).max(0.0)
    }

    /// Advances by `dt` and returns the joint state.
    pub fn advance(&mut self, traj: &WaypointTrajectory, dt: f64) -> KinState {
        let dt = if dt > 0.0 { dt } else { 0.0 };
        if self.phase == PathPhase::Finished {
            self.over = dt;
            return self.state(traj);
        }
        self.over = 0.0;
        let mut dt = dt;
        if let Some((t_stop, switch)) = self.deferred {
            if self.s + dt < t_stop {
                self.s += dt;
                return self.state(traj);
            }
            dt -= t_stop - self.s;
            self.s = t_stop;
            self.deferred = None;
            match switch {
                Switch::Stop(i) => {
                    let p = traj.piece(i);
                    self.line = Some(line_stop(traj, i, p.profile.at(t_stop - p.t0)));
                }
                // The rest of the tick goes to the time-scale transfer below.
                Switch::Scale => self.start_brake_scale(traj),
            }
        }
        if let Some(lm) = self.line.as_mut() {
            if matches!(self.phase, PathPhase::Braking | PathPhase::Resuming) {
                lm.tau += dt;
                let over = lm.tau - lm.prof.duration();
                if over >= 0.0 {
                    if self.phase == PathPhase::Braking {
                        self.phase = PathPhase::Held;
                        if self.resume_pending {
                            self.resume(traj);
                        }
                    } else if lm.to_corner {
                        // At rest on the corner's waypoint: restart along the next segment.
                        if core::mem::take(&mut self.brake_pending) {
                            self.phase = PathPhase::Held;
                            return self.state(traj);
                        }
                        match next_line(traj, lm.piece).and_then(|j| {
                            let from = -traj.piece(j).back;
                            restart(traj, j, from).or_else(|| corner_restart(traj, j, from))
                        }) {
                            Some(mut next) => {
                                next.tau = over;
                                self.line = Some(next);
                            }
                            None => self.phase = PathPhase::Held,
                        }
                    } else {
                        let p = traj.piece(lm.piece);
                        let tol = 1e-9 * (p.back + p.reach).max(1.0);
                        if (lm.prof.last().p - p.profile.last().p).abs() > tol {
                            // A stop that rests short of the segment's end (the landing
                            // switch's fallback when its move would leave the segment):
                            // held there, and resumed from there along the segment.
                            self.phase = PathPhase::Held;
                            self.resume(traj);
                            return self.state(traj);
                        }
                        // In the nominal state at the segment's end: rejoin it.
                        self.s = p.t0 + p.profile.duration();
                        self.line = None;
                        self.phase = PathPhase::Running;
                        self.sigma = 1.0;
                        self.sigma_dot = 0.0;
                        if core::mem::take(&mut self.brake_pending) {
                            // Brake from the rejoining point, as `rest_point` predicted, then
                            // spend the rest of the tick on the brake.
                            self.brake(traj);
                            return self.advance(traj, over);
                        }
                        self.s += over;
                    }
                }
            }
        } else {
            match self.phase {
                PathPhase::Running => {
                    self.s += dt;
                }
                PathPhase::Braking | PathPhase::Resuming => {
                    let rest = traj.rest_after(self.s);
                    self.tau += dt;
                    if let Some(lm) = self.landing_switch(traj, self.tau) {
                        self.s = traj.piece(lm.piece).t0;
                        self.line = Some(lm);
                        return self.state(traj);
                    }
                    let dur = self.scale.duration();
                    if self.tau >= dur {
                        let end = self.scale.last();
                        if self.phase == PathPhase::Braking {
                            self.s = self.s0 + end.p;
                            self.sigma = 0.0;
                            self.phase = PathPhase::Held;
                        } else {
                            self.s = self.s0 + end.p + (self.tau - dur);
                            self.sigma = 1.0;
                            self.phase = PathPhase::Running;
                        }
                        self.sigma_dot = 0.0;
                    } else {
                        let st = self.scale.at(self.tau);
                        self.s = self.s0 + st.p;
                        self.sigma = st.v.clamp(0.0, 1.0);
                        self.sigma_dot = st.a;
                    }
                    if self.s >= rest && self.phase != PathPhase::Running {
                        // The nominal trajectory is at rest there: so is the motion.
                        self.s = rest;
                        self.sigma_dot = 0.0;
                        if self.phase == PathPhase::Braking {
                            self.sigma = 0.0;
                            self.phase = PathPhase::Held;
                        } else {
                            self.sigma = 1.0;
                            self.phase = PathPhase::Running;
                        }
                    }
                    if self.phase == PathPhase::Held && self.resume_pending {
                        self.resume(traj);
                    }
                }
                PathPhase::Held | PathPhase::Finished => {}
            }
        }
        if self.line.is_none() && self.s >= self.duration {
            self.over = self.s - self.duration;
            self.s = self.duration;
            self.phase = PathPhase::Finished;
            self.sigma = 0.0;
            self.sigma_dot = 0.0;
        }
        self.state(traj)
    }

    /// The joint state now.
    pub fn state(&self, traj: &WaypointTrajectory) -> KinState {
        let mut q = KinState::default();
        if let Some(lm) = &self.line {
            let p = traj.piece(lm.piece);
            let r = lm.now();
            let moving = !self.is_at_rest();
            for k in 0..traj.dofs() {
                q.position[k] = p.start[k] + r.p * p.dir[k];
                if moving {
                    q.velocity[k] = r.v * p.dir[k];
                    q.acceleration[k] = r.a * p.dir[k];
                }
            }
            return q;
        }
        traj.at_time(self.s, &mut q);
        if self.is_at_rest() {
            q.velocity = [0.0; MAX_DOFS];
            q.acceleration = [0.0; MAX_DOFS];
            return q;
        }
        let (sg, sd) = (self.sigma, self.sigma_dot);
        for k in 0..traj.dofs() {
            let (v, a) = (q.velocity[k], q.acceleration[k]);
            q.velocity[k] = v * sg;
            q.acceleration[k] = a * sg * sg + v * sd;
        }
        q
    }

    /// Brakes along the path to rest (no effect when already braking or at rest).
    pub fn brake(&mut self, traj: &WaypointTrajectory) {
        self.resume_pending = false;
        match self.phase {
            PathPhase::Running | PathPhase::Resuming => {}
            _ => return,
        }
        // Each brake decides afresh: one asked for earlier in a restart, when its stop did not
        // fit, is replaced by this one (`rest_point` reads the flag).
        self.brake_pending = false;
        if let Some(lm) = self.line {
            let stop = line_stop(traj, lm.piece, lm.now());
            if lm.to_corner {
                // The rest of a restart to the corner's waypoint is a stop there at the full
                // limits: keep it where the quickest stop would not end before the waypoint
                // (in exact arithmetic they end together late in the restart).
                if fits_before_corner(traj, &stop) {
                    self.line = Some(stop);
                }
            } else if fits(traj, &stop) {
                self.line = Some(stop);
            } else {
                // A restart about to rejoin a blend: brake once it has.
                self.brake_pending = true;
                return;
            }
        } else if traj.is_rest(self.s) {
            self.sigma = 0.0;
            self.sigma_dot = 0.0;
            self.phase = PathPhase::Held;
            return;
        } else if let Some(lm) = self.line_stop_here(traj) {
            self.line = Some(lm);
        } else if self.phase == PathPhase::Running {
            let p = traj.piece(traj.locate(self.s));
            self.deferred = match self.deferred_stop(traj) {
                Some((t, i, _)) => Some((t, Switch::Stop(i))),
                None if p.departs => Some((p.t0 + p.profile.duration(), Switch::Scale)),
                None => {
                    self.start_brake_scale(traj);
                    None
                }
            };
        } else {
            // A brake during a time-scaled resume keeps the resume's limits: they were
            // fitted to cover a stop from anywhere on it (see `fit_scale`).
            self.start_scale(traj, 0.0);
        }
        self.phase = PathPhase::Braking;
    }

    /// Resumes from rest, or once a brake in progress has come to rest, back to the
    /// nominal speed.
    pub fn resume(&mut self, traj: &WaypointTrajectory) {
        self.brake_pending = false;
        match (self.phase, self.line) {
            (PathPhase::Braking, None) if self.deferred.is_some() => {
                // Still on the nominal trajectory: nothing to undo.
                self.deferred = None;
                self.phase = PathPhase::Running;
            }
            (PathPhase::Braking, _) => self.resume_pending = true,
            (PathPhase::Held, Some(lm)) => {
                self.resume_pending = false;
                if let Some(prof) = line_restart(traj, lm.piece, lm.now().p) {
                    self.line = Some(LineMotion {
                        piece: lm.piece,
                        prof,
                        tau: 0.0,
                        to_corner: false,
                    });
                    self.phase = PathPhase::Resuming;
                    return;
                }
                if let Some(c) = corner_restart(traj, lm.piece, lm.now().p) {
                    self.line = Some(c);
                    self.phase = PathPhase::Resuming;
                    return;
                }
                // No 1-D restart (one-joint calculations that cannot fail within valid
                // limits): where the nominal trajectory passes the rest point (its arc length
                // is monotone on a line piece), time-scaling takes over from there; off it, or
                // on a piece at the full limits (departing or landing: no room to time-scale),
                // the motion stays held.
                let r = lm.now().p;
                let p = traj.piece(lm.piece);
                if p.departs || p.lands || !(0.0..=p.profile.last().p).contains(&r) {
                    return;
                }
                self.s = self.path_time(traj);
                self.line = None;
                self.resume(traj);
            }
            (PathPhase::Held, None) if traj.is_rest(self.s) => {
                self.resume_pending = false;
                self.sigma = 1.0;
                self.sigma_dot = 0.0;
                self.phase = PathPhase::Running;
            }
            (PathPhase::Held, None) => {
                self.resume_pending = false;
                (self.sigma, self.sigma_dot) = (0.0, 0.0);
                (self.d, self.e) = self.fit_scale(traj, true);
                self.start_scale(traj, 1.0);
                self.phase = PathPhase::Resuming;
            }
            _ => {}
        }
    }

    /// The 1-D stop along the segment that a brake at σ = 1 takes on a line piece: always
    /// on a full line piece, and on one that runs into a corner piece when the stop ends
    /// before the waypoint (at the full limits it is quicker than any time-scaling).
    fn line_stop_here(&self, traj: &WaypointTrajectory) -> Option<LineMotion> {
        if self.phase != PathPhase::Running || self.s >= self.duration {
            return None;
        }
        let i = traj.locate(self.s);
        let p = traj.piece(i);
        if p.stop[1] <= 0.0 {
            return None;
        }
        let lm = line_stop(traj, i, p.profile.at(self.s - p.t0));
        fits(traj, &lm).then_some(lm)
    }

    /// A brake at σ = 1 where no 1-D stop fits (in a corner piece, or on a line piece before
    /// one): run on along the nominal trajectory to the first start or end of a line piece
    /// ahead from which its 1-D stop fits, and stop along it, when that rests sooner than
    /// time-scaling under the whole path's limits would. (Limits fitted to the stretch are
    /// larger, but fitting them costs microseconds, and `rest_point` makes this choice every
    /// tick; in the brake sweep every deferred stop rested within 1 s.) On a departing line
    /// piece (from rest, at the full limits, never time-scaled) that time-scaling starts
    /// where the piece ends. Returns the path time of the switch, the piece and the time to
    /// rest.
    fn deferred_stop(&self, traj: &WaypointTrajectory) -> Option<(f64, usize, f64)> {
        let i = traj.locate(self.s);
        let here = traj.piece(i);
        let mut scaled = self.global_stop;
        if here.departs {
            scaled += here.t0 + here.profile.duration() - self.s;
        }
        for j in i..traj.pieces() {
            let p = traj.piece(j);
            if p.t0 - self.s >= scaled {
                break;
            }
            if p.stop[1] <= 0.0 {
                continue;
            }
            // The end of a line piece before an overlap corner is where its nominal motion
            // already decelerates hard toward the waypoint (and comes to rest on it, at a
            // lower jerk than a stop's): a stop from there fits as a rule.
            for ts in [p.t0, p.t0 + p.profile.duration()] {
                if ts <= self.s {
                    continue;
                }
                let lm = line_stop(traj, j, p.profile.at(ts - p.t0));
                let took = ts - self.s + lm.prof.duration();
                if fits(traj, &lm) && took < scaled {
                    return Some((ts, j, took));
                }
            }
        }
        None
    }

    /// The largest limits of σ' and σ'' found for a time-scale transfer from the current
    /// state: to rest, or (`resume`) to σ = 1 followed by a stop from there, so that a
    /// brake during the resume is covered too.
    ///
    /// The limits that hold over the whole trajectory are valid anywhere. Larger ones hold
    /// over a stretch of path `[s, s + w]`, from the peaks there, and are valid when the
    /// transfer under them covers no more than the stretch. The stretch doubles from 10 ms
    /// of path time until that holds; it ends at the next rest point or the start of the
    /// next landing piece at the latest, where time-scaling ends (so that stretch is always
    /// valid).
    fn fit_scale(&self, traj: &WaypointTrajectory, resume: bool) -> (f64, f64) {
        self.fit_scale_over(traj, resume).0
    }

    /// [`Self::fit_scale`] with the peaks of the stretch it fitted the limits to (`None`: the
    /// whole trajectory's).
    fn fit_scale_over(
        &self,
        traj: &WaypointTrajectory,
        resume: bool,
    ) -> ((f64, f64), Option<[Joints; 3]>) {
        let (sg, sd) = (self.sigma, self.sigma_dot);
        let span = |d: f64, e: f64| {
            if resume {
                transfer(sg, sd, 1.0, e, d).dist + transfer(1.0, 0.0, 0.0, e, d).dist
            } else {
                transfer(sg, sd, 0.0, e, d).dist
            }
        };
        let global = self.global;
        let rest = traj.rest_after(self.s);
        let to_rest = traj
            .landing_after(self.s)
            .map_or(rest, |j| traj.piece(j).t0.min(rest))
            - self.s;
        let longest = span(global.0, global.1).min(to_rest);
        let mut w: f64 = 0.01;
        for _ in 0..24 {
            let w_now = w.min(to_rest);
            let pk = traj.peaks_between(self.s, self.s + w_now);
            let (d, e) = scale_limits(traj, |k| peaks_of(&pk, k));
            let usable = d > global.0 && e > 0.0 && sd.abs() <= d;
            if usable && (w_now >= to_rest || span(d, e) * (1.0 + 1e-9) <= w_now) {
                return ((d, e), Some(pk));
            }
            if w_now >= longest {
                break;
            }
            w *= 2.0;
        }
        (global, None)
    }

    /// A time-scaled brake from here: the staged stop ([`super::scale`]) under the peaks of
    /// the stretch the limits were fitted to, where it is quicker than the one transfer
    /// under those limits and covers no more of the path (so it stays within that stretch);
    /// else that transfer.
    fn start_brake_scale(&mut self, traj: &WaypointTrajectory) {
        let ((d, e), pk) = self.fit_scale_over(traj, false);
        (self.d, self.e) = (d, e);
        self.start_scale(traj, 0.0);
        let from = Pva {
            p: 0.0,
            v: self.sigma,
            a: self.sigma_dot,
        };
        let peaks = |k| {
            pk.as_ref()
                .map_or_else(|| traj.scaled_peaks(k), |pk| peaks_of(pk, k))
        };
        if let Some((sc, _)) = staged_stop(traj.limits(), traj.dofs(), peaks, from)
            && sc.duration() < self.scale.duration()
            && sc.last().p <= self.scale.last().p
        {
            self.scale = sc;
        }
    }

    fn start_scale(&mut self, traj: &WaypointTrajectory, target: f64) {
        let tr = transfer(self.sigma, self.sigma_dot, target, self.e, self.d);
        let start = Pva {
            p: 0.0,
            v: self.sigma,
            a: self.sigma_dot,
        };
        self.scale = Scale::single(start, tr);
        self.s0 = self.s;
        self.tau = 0.0;
        self.land = traj.landing_after(self.s);
    }

    /// The 1-D motion that takes over from the running time-scale transfer where it reaches
    /// the landing piece ahead (planned at the full limits, so never time-scaled), advanced
    /// to transfer time `tau`; `None` before it does. Braking, it is the quickest stop along
    /// the segment from the scaled state there (which always fits on a landing piece);
    /// resuming, the quickest move from that state to rest at the segment's end (as the
    /// nominal motion is there), or that stop where the move would leave the segment.
    fn landing_switch(&self, traj: &WaypointTrajectory, tau: f64) -> Option<LineMotion> {
        let j = self.land?;
        let p = traj.piece(j);
        let target = p.t0 - self.s0;
        let hi = tau.min(self.scale.duration());
        if self.scale.at(hi).p < target {
            return None;
        }
        // The path time s0 + scale.p is monotone (σ ≥ 0).
        let hi = time_at(|t| self.scale.at(t).p, target, hi);
        let st = self.scale.at(hi);
        let (sg, sd) = (st.v.clamp(0.0, 1.0), st.a);
        let nom = p.profile.at(0.0);
        let now = Pva {
            p: nom.p,
            v: nom.v * sg,
            a: nom.a * sg * sg + nom.v * sd,
        };
        // The move ends on the segment's end, within rounding of it.
        let tol = 1e-12 * (p.back + p.reach).max(1.0);
        let resumed = (self.phase == PathPhase::Resuming)
            .then(|| one_joint(traj, j, now, p.profile.last()))
            .flatten()
            .map(|prof| LineMotion {
                piece: j,
                prof,
                tau: 0.0,
                to_corner: false,
            })
            .filter(|m| within_segment(traj, m, tol));
        let mut lm = resumed.unwrap_or_else(|| line_stop(traj, j, now));
        lm.tau = tau - hi;
        Some(lm)
    }

    /// The joint positions where the motion would come to rest if braked now.
    ///
    /// # Performance
    /// The choice of a brake (see [`PathTimer::brake`]) on a copy of the timer, then one
    /// evaluation: a closed-form transfer on a line piece, a few microseconds where the
    /// time-scale limits are fitted.
    pub fn rest_point(&self, traj: &WaypointTrajectory, out: &mut Joints) {
        // What `brake` would do now, on a copy: the rest point follows from the same choice.
        let mut t = *self;
        t.brake(traj);
        if t.brake_pending
            && let Some(lm) = t.line
        {
            // A restart rejoins its blend first, then brakes from there at σ = 1.
            let p = traj.piece(lm.piece);
            t.line = None;
            t.brake_pending = false;
            t.s = p.t0 + p.profile.duration();
            t.phase = PathPhase::Running;
            t.brake(traj);
        }
        let dofs = traj.dofs();
        let on_line = |i: usize, r: f64, out: &mut Joints| {
            let p = traj.piece(i);
            for k in 0..dofs {
                out[k] = p.start[k] + r * p.dir[k];
            }
        };
        if let Some(lm) = &t.line {
            let r = match t.phase {
                PathPhase::Braking => lm.prof.last().p,
                _ => lm.now().p,
            };
            on_line(lm.piece, r, out);
            return;
        }
        match t.deferred {
            Some((ts, Switch::Stop(j))) => {
                let p = traj.piece(j);
                on_line(
                    j,
                    line_stop(traj, j, p.profile.at(ts - p.t0)).prof.last().p,
                    out,
                );
                return;
            }
            Some((ts, Switch::Scale)) => {
                // Run on to the switch, then predict the time-scaled brake from there.
                t.s = ts;
                t.deferred = None;
                t.start_brake_scale(traj);
            }
            None => {}
        }
        if t.phase == PathPhase::Braking
            && let Some(lm) = t.landing_switch(traj, t.scale.duration())
        {
            on_line(lm.piece, lm.prof.last().p, out);
            return;
        }
        let s = match t.phase {
            PathPhase::Braking => (t.s0 + t.scale.last().p).min(traj.rest_after(t.s)),
            _ => t.s,
        };
        let mut q = KinState::default();
        traj.at_time(s.min(self.duration), &mut q);
        out[..dofs].copy_from_slice(&q.position[..dofs]);
    }
}

/// The first time in `[0, hi]` at which the nondecreasing position `pos(t)` reaches
/// `target` (bisection; `hi` when it does not before).
fn time_at(pos: impl Fn(f64) -> f64, target: f64, hi: f64) -> f64 {
    let (mut lo, mut hi) = (0.0, hi);
    for _ in 0..60 {
        let mid = 0.5 * (lo + hi);
        if pos(mid) < target {
            lo = mid;
        } else {
            hi = mid;
        }
    }
    hi
}

/// The time-optimal stop of full line piece `i`'s arc length from `now`, under its limits.
fn stop_on_line(traj: &WaypointTrajectory, i: usize, now: Pva) -> Transfer {
    let [_, a, j] = traj.piece(i).stop;
    transfer(now.v, now.a, 0.0, j, a)
}

/// That stop as the motion of the line piece.
fn line_stop(traj: &WaypointTrajectory, i: usize, now: Pva) -> LineMotion {
    LineMotion {
        piece: i,
        prof: Profile::of_transfer(now, &stop_on_line(traj, i, now)),
        tau: 0.0,
        to_corner: false,
    }
}

/// True when a 1-D stop ends on its segment: on a full piece always (its nominal motion
/// rests at the segment's end under the same limits), otherwise when it ends before the
/// waypoint the piece heads for. A stop may run past the piece's end into the stretch the
/// corner piece would have taken: it stays on the segment (zero deviation), and a resume
/// from there is a restart through the corner's waypoint.
fn fits(traj: &WaypointTrajectory, stop: &LineMotion) -> bool {
    let p = traj.piece(stop.piece);
    p.lands || within_segment(traj, stop, 0.0)
}

/// True when a 1-D motion never leaves its segment (by more than `tol`). A quickest stop from
/// a slow state that decelerates hard (v < a²/2j) passes zero speed and comes back, so its
/// farthest point, not its end, is what must lie before the waypoint.
fn within_segment(traj: &WaypointTrajectory, m: &LineMotion, tol: f64) -> bool {
    let p = traj.piece(m.piece);
    let (lo, hi) = m.prof.position_range();
    lo >= -p.back - tol && hi <= p.reach + tol
}

/// True when a 1-D stop from a motion headed for the segment's far waypoint ends before it
/// (always, for a time-optimal rest-to-rest motion under the same limits).
fn fits_before_corner(traj: &WaypointTrajectory, stop: &LineMotion) -> bool {
    within_segment(traj, stop, 0.0)
}

/// `line_restart` as a motion.
fn restart(traj: &WaypointTrajectory, i: usize, from: f64) -> Option<LineMotion> {
    line_restart(traj, i, from).map(|prof| LineMotion {
        piece: i,
        prof,
        tau: 0.0,
        to_corner: false,
    })
}

/// The 1-D move from rest at arc length `from` on line piece `i`'s segment to rest at the
/// waypoint it heads for, under the segment's full limits: a restart that skips the blend
/// there by stopping on its corner.
fn corner_restart(traj: &WaypointTrajectory, i: usize, from: f64) -> Option<LineMotion> {
    let p = traj.piece(i);
    if p.stop[1] <= 0.0 || p.lands {
        return None;
    }
    let prof = one_joint(
        traj,
        i,
        rest_at(from),
        Pva {
            p: p.reach,
            ..Pva::default()
        },
    )?;
    Some(LineMotion {
        piece: i,
        prof,
        tau: 0.0,
        to_corner: true,
    })
}

/// Rest at arc length `r`.
fn rest_at(r: f64) -> Pva {
    Pva {
        p: r,
        ..Pva::default()
    }
}

/// The time-optimal 1-D motion from `from` to `to` along line piece `i`'s segment (in its arc
/// length), under the segment's full limits.
fn one_joint(traj: &WaypointTrajectory, i: usize, from: Pva, to: Pva) -> Option<Profile> {
    let p = traj.piece(i);
    let mut inp = Input {
        dofs: 1,
        ..Input::default()
    };
    inp.current.position[0] = from.p;
    inp.current.velocity[0] = from.v;
    inp.current.acceleration[0] = from.a;
    inp.target.position[0] = to.p;
    inp.target.velocity[0] = to.v;
    inp.target.acceleration[0] = to.a;
    inp.limits.max_velocity[0] = p.stop[0];
    inp.limits.max_acceleration[0] = p.stop[1];
    inp.limits.max_jerk[0] = p.stop[2];
    let mut one = Trajectory::default();
    calculate(&inp, &mut one).ok()?;
    Some(*one.profile(0))
}

/// The first line piece after piece `i`.
fn next_line(traj: &WaypointTrajectory, i: usize) -> Option<usize> {
    (i + 1..traj.pieces()).find(|&j| traj.piece(j).stop[1] > 0.0)
}

/// The 1-D restart from rest at arc length `from` on line piece `i` that rejoins the nominal
/// trajectory at the piece's end, in its state there, under the segment's full limits. On a
/// piece that runs into a blend, `None` when that motion would leave the piece.
fn line_restart(traj: &WaypointTrajectory, i: usize, from: f64) -> Option<Profile> {
    let p = traj.piece(i);
    let end = p.profile.last();
    let target = if p.full {
        Pva {
            p: end.p,
            ..Pva::default()
        }
    } else {
        end
    };
    // Rest to rest within valid limits (a full piece was planned with them) cannot fail; a
    // restart into a moving target may, and then time-scaling takes over.
    let prof = one_joint(traj, i, rest_at(from), target)?;
    let (lo, hi) = prof.position_range();
    (p.lands || (lo >= from - 1e-12 && hi <= end.p + 1e-12)).then_some(prof)
}

/// The largest D, E with `A_k + V_k D ≤ amax_k` and `J_k + 3 A_k D + V_k E ≤ jmax_k` over the
/// time-scaled pieces of the whole trajectory.
fn global_scale_limits(traj: &WaypointTrajectory) -> (f64, f64) {
    scale_limits(traj, |k| traj.scaled_peaks(k))
}

/// Limits D, E with `A_k + V_k D ≤ amax_k` and `J_k + 3 A_k D + V_k E ≤ jmax_k` for the
/// peaks `[V_k, A_k, J_k]` of joint k: [`stage_limits`] at σ = 1 for a stop from σ = 1
/// (zero without a reserve, which validation rules out).
fn scale_limits(traj: &WaypointTrajectory, peaks: impl Fn(usize) -> [f64; 3]) -> (f64, f64) {
    stage_limits(traj.limits(), traj.dofs(), peaks, 1.0, RUNNING, None).unwrap_or((0.0, 0.0))
}

/// Joint k's `[V_k, A_k, J_k]` from peaks laid out as `[velocities, accelerations, jerks]`.
fn peaks_of(pk: &[Joints; 3], k: usize) -> [f64; 3] {
    [pk[0][k], pk[1][k], pk[2][k]]
}

#[cfg(test)]
mod tests {
    #![allow(clippy::unwrap_used)]
    use super::*;
    use crate::otg::types::Limits;
    use crate::otg::waypoints::{WaypointInput, polyline_distance};

    const DT: f64 = 1e-3;

    /// Three waypoints, one 90° corner after a long segment: the second segment's line piece
    /// lands on the end.
    fn corner_path() -> (WaypointInput, Box<WaypointTrajectory>) {
        let mut inp = WaypointInput {
            dofs: 2,
            count: 3,
            delta: 0.01,
            limits: Limits {
                max_velocity: [1.0; MAX_DOFS],
                max_acceleration: [2.0; MAX_DOFS],
                max_jerk: [20.0; MAX_DOFS],
            },
            ..WaypointInput::default()
        };
        inp.waypoints[1][0] = 2.0;
        inp.waypoints[2][0] = 2.0;
        inp.waypoints[2][1] = 0.3;
        let mut traj = Box::<WaypointTrajectory>::default();
        WaypointTrajectory::plan(&inp, &mut traj).unwrap();
        (inp, traj)
    }

    /// Four waypoints, two corners: a departing line piece into a shallow 20° corner (fast:
    /// near its end a stop no longer fits before the waypoint), a long middle one (time-scaled
    /// brakes on it rest on it) and one that lands on the end after a 70° corner.
    fn two_corner_path() -> (WaypointInput, Box<WaypointTrajectory>) {
        let (mut inp, _) = corner_path();
        inp.count = 4;
        let (c, s) = (20f64.to_radians().cos(), 20f64.to_radians().sin());
        inp.waypoints[1] = [0.0; MAX_DOFS];
        inp.waypoints[1][0] = 1.0;
        inp.waypoints[2] = inp.waypoints[1];
        inp.waypoints[2][0] += 3.0 * c;
        inp.waypoints[2][1] += 3.0 * s;
        inp.waypoints[3] = inp.waypoints[2];
        inp.waypoints[3][1] += 0.3;
        let mut traj = Box::<WaypointTrajectory>::default();
        WaypointTrajectory::plan(&inp, &mut traj).unwrap();
        (inp, traj)
    }

    /// The first line piece that lands on a rest point from a corner.
    fn landing_piece(traj: &WaypointTrajectory) -> usize {
        (0..traj.pieces())
            .find(|&j| traj.piece(j).lands && !traj.piece(j).full)
            .unwrap()
    }

    /// Checks a state against the full limits (the jerk from the acceleration's change over
    /// the tick) and the corridor.
    fn check(inp: &WaypointInput, st: &KinState, prev: &KinState, what: &str) {
        let l = &inp.limits;
        for k in 0..inp.dofs {
            let tol = 1.0 + 1e-9;
            assert!(st.velocity[k].abs() <= l.max_velocity[k] * tol, "{what}: v");
            assert!(
                st.acceleration[k].abs() <= l.max_acceleration[k] * tol,
                "{what}: a"
            );
            let jerk = (st.acceleration[k] - prev.acceleration[k]) / DT;
            assert!(
                jerk.abs() <= l.max_jerk[k] * tol + 1e-6,
                "{what}: jerk {jerk}"
            );
        }
        let wp = &inp.waypoints[..inp.count];
        let dev = polyline_distance(inp.dofs, &inp.weights, wp, &st.position);
        assert!(dev <= inp.delta, "{what}: deviation {dev}");
    }

    /// Runs until at rest or finished, checking every tick; the last state.
    fn run(
        t: &mut PathTimer,
        traj: &WaypointTrajectory,
        inp: &WaypointInput,
        what: &str,
    ) -> KinState {
        run_until(t, traj, inp, what, PathTimer::is_at_rest, |_, _, _| {})
    }

    /// Runs until `done`, checking every tick and passing (timer, previous state, state) to
    /// `each`; the last state.
    fn run_until(
        t: &mut PathTimer,
        traj: &WaypointTrajectory,
        inp: &WaypointInput,
        what: &str,
        done: impl Fn(&PathTimer) -> bool,
        mut each: impl FnMut(&PathTimer, &KinState, &KinState),
    ) -> KinState {
        let mut prev = t.state(traj);
        for _ in 0..100_000 {
            if done(t) {
                return prev;
            }
            let st = t.advance(traj, DT);
            check(inp, &st, &prev, what);
            each(t, &prev, &st);
            prev = st;
        }
        panic!("{what}: never done");
    }

    /// Runs to the end (see `run_until`) and checks that the motion ends on the last waypoint.
    fn finish(
        t: &mut PathTimer,
        traj: &WaypointTrajectory,
        inp: &WaypointInput,
        what: &str,
        each: impl FnMut(&PathTimer, &KinState, &KinState),
    ) {
        let end = run_until(t, traj, inp, what, PathTimer::is_finished, each);
        for j in 0..inp.dofs {
            assert!(
                (end.position[j] - inp.waypoints[inp.count - 1][j]).abs() < 1e-9,
                "{what}: end"
            );
        }
    }

    /// A tick of zero, negative or NaN length plays no motion, running, braking or finished,
    /// and reports no overshoot past the end. (A stray edit once turned such a tick into
    /// 0.1 s of motion, and no other test noticed.)
    #[test]
    fn a_tick_of_no_length_plays_no_motion() {
        let (_, traj) = corner_path();
        let mut t = PathTimer::new(&traj);
        for _ in 0..300 {
            t.advance(&traj, DT);
        }
        let still = |t: &mut PathTimer| {
            for dt in [0.0, -1.0, f64::NAN] {
                let (s, before) = (t.path_time(&traj), t.state(&traj));
                let after = t.advance(&traj, dt);
                assert_eq!(t.path_time(&traj), s, "dt {dt}");
                assert_eq!(after.position, before.position, "dt {dt}");
                assert_eq!(t.overshoot(), 0.0, "dt {dt}");
            }
        };
        still(&mut t);
        t.brake(&traj);
        t.advance(&traj, DT);
        still(&mut t);
        t.resume(&traj);
        while !t.is_finished() {
            t.advance(&traj, DT);
        }
        still(&mut t);
    }

    /// A resuming 1-D motion that is a stop (the landing switch's fallback, where the move to
    /// the segment's end would leave it) rests where it stops, without a jump to the end,
    /// and resumes from there to the end.
    #[test]
    fn a_resume_that_turns_into_a_stop_rests_where_it_stops_and_resumes() {
        let (inp, traj) = two_corner_path();
        let j = landing_piece(&traj);
        let p = traj.piece(j);
        let mut t = PathTimer::new(&traj);
        while t.path_time(&traj) < p.t0 {
            t.advance(&traj, DT);
        }
        t.line = Some(line_stop(&traj, j, p.profile.at(t.path_time(&traj) - p.t0)));
        t.phase = PathPhase::Resuming;
        let mut rested = false;
        finish(&mut t, &traj, &inp, "stop, then resume", |_, prev, st| {
            for k in 0..inp.dofs {
                let step = (st.position[k] - prev.position[k]).abs();
                assert!(
                    step <= inp.limits.max_velocity[k] * DT * (1.0 + 1e-9),
                    "a jump"
                );
            }
            rested |= st.velocity[..inp.dofs].iter().all(|v| *v == 0.0);
        });
        assert!(rested, "never at rest");
    }

    /// A quickest stop from a slow, hard-decelerating state passes zero speed and comes back:
    /// it fits only when its farthest point lies on the segment, wherever it ends.
    #[test]
    fn a_stop_that_passes_the_waypoint_and_comes_back_does_not_fit() {
        let (_, traj) = corner_path();
        let i = (0..traj.pieces())
            .find(|&j| traj.piece(j).stop[1] > 0.0 && !traj.piece(j).lands)
            .unwrap();
        let p = traj.piece(i);
        let [_, a, j] = p.stop;
        // v < a²/2j: the stop overshoots zero speed by about a³/6j² − v·a/j.
        let now = Pva {
            p: p.reach - 1e-4,
            v: 0.2 * a * a / (2.0 * j),
            a: -a,
        };
        let stop = line_stop(&traj, i, now);
        let (_, hi) = stop.prof.position_range();
        assert!(
            stop.prof.last().p <= p.reach && hi > p.reach,
            "{hi} {}",
            p.reach
        );
        assert!(!fits(&traj, &stop));
        let inside = line_stop(
            &traj,
            i,
            Pva {
                p: p.reach - 0.05,
                ..now
            },
        );
        assert!(fits(&traj, &inside));
    }

    /// A time-scaled brake (and the time-scaled resume from where it rests) forced at every
    /// tick of the corner: where it reaches the landing piece (planned at the full limits,
    /// no reserve) it turns into a 1-D motion along the segment, within the full limits and
    /// the corridor, and rests where `rest_point` predicted.
    #[test]
    fn time_scaling_that_reaches_a_landing_piece_turns_one_dimensional_within_the_limits() {
        let (inp, traj) = two_corner_path();
        let land = landing_piece(&traj);
        let t_land = traj.piece(land).t0;
        let ticks = (traj.duration() / DT) as usize;
        let (mut braked, mut resumed, mut staged) = (0, 0, 0);
        for k in 1..ticks {
            let mut t = PathTimer::new(&traj);
            for _ in 0..k {
                t.advance(&traj, DT);
            }
            if t.s >= t_land || traj.is_rest(t.s) {
                break;
            }
            if traj.piece(traj.locate(t.s)).departs {
                // At the full limits: never time-scaled (the next test).
                continue;
            }
            // Force time-scaling where `brake` would choose a 1-D stop ahead: on every other
            // tick one transfer, else the staged stop.
            if k % 2 == 0 {
                (t.d, t.e) = t.fit_scale(&traj, false);
                t.start_scale(&traj, 0.0);
            } else {
                t.start_brake_scale(&traj);
            }
            let is_staged = t.scale.stages() > 1;
            t.phase = PathPhase::Braking;
            let mut predicted = [0.0; MAX_DOFS];
            t.rest_point(&traj, &mut predicted);
            let st = run(&mut t, &traj, &inp, &format!("brake at tick {k}"));
            for j in 0..inp.dofs {
                assert!(
                    (st.position[j] - predicted[j]).abs() < 1e-9,
                    "tick {k}: rest point"
                );
            }
            if let Some(lm) = &t.line {
                // A staged brake can reach the landing piece slow and braking hard, where the
                // quickest stop passes zero speed and comes back: still on the segment.
                assert!(
                    within_segment(&traj, lm, 1e-12),
                    "tick {k}: off the segment"
                );
                braked += 1;
                staged += usize::from(is_staged);
                continue;
            }
            // Held by time-scaling before the landing piece: the resume time-scales too.
            t.resume(&traj);
            assert_eq!(
                t.phase,
                PathPhase::Resuming,
                "tick {k}: a time-scaled resume"
            );
            let mut switched = false;
            let what = format!("resume after tick {k}");
            finish(&mut t, &traj, &inp, &what, |t, _, _| {
                switched |= t.line.is_some() && t.phase == PathPhase::Resuming;
            });
            resumed += usize::from(switched);
        }
        eprintln!(
            "{braked} brakes and {resumed} resumes switched on the landing piece; \
             {staged} of those brakes staged"
        );
        assert!(
            braked > 0 && resumed > 0 && staged > 0,
            "{braked} brakes and {resumed} resumes switched, {staged} staged"
        );
    }

    /// A brake during a 1-D restart whose stop does not fit waits for the restart to rejoin
    /// the nominal trajectory; a second brake later in the restart, whose stop fits, stops
    /// there and then, and `rest_point` predicts that stop, not the one after rejoining.
    /// (Found by the large fuzz run on 2026-12-21: seed 1738 rested 4.8e-8 away from its
    /// predicted point.) A 160° turn: the restart rejoins a slow corner, so late in it the
    /// stop fits again.
    #[test]
    fn a_second_brake_in_a_restart_replaces_a_pending_one() {
        let (mut inp, _) = corner_path();
        // The corner this scenario needs is planned at the reserve 0.05 (at 0.02 no brake in
        // the restart is left pending).
        inp.brake_reserve = 0.05;
        let a = 20f64.to_radians();
        inp.waypoints[1][0] = 1.0;
        inp.waypoints[2][0] = 1.0 - 0.5 * a.cos();
        inp.waypoints[2][1] = 0.5 * a.sin();
        let mut traj = Box::<WaypointTrajectory>::default();
        WaypointTrajectory::plan(&inp, &mut traj).unwrap();
        let ticks = (traj.piece(0).profile.duration() / DT) as usize;
        let mut replaced = 0;
        let mut pending = 0;
        for k in (1..ticks).step_by(7) {
            let mut t = PathTimer::new(&traj);
            for _ in 0..k {
                t.advance(&traj, DT);
            }
            t.brake(&traj);
            if t.line.is_none() {
                continue;
            }
            run(&mut t, &traj, &inp, "first brake");
            t.resume(&traj);
            // Every 5th tick of the restart a first brake, and every 5th after it a second.
            // Five ticks on; whether still in the restart.
            let step = |t: &mut PathTimer| {
                for _ in 0..5 {
                    t.advance(&traj, DT);
                }
                t.phase == PathPhase::Resuming && t.line.is_some()
            };
            let mut u0 = t;
            for _ in 0..80 {
                if !step(&mut u0) {
                    break;
                }
                let mut u = u0;
                u.brake(&traj);
                if !u.brake_pending {
                    continue;
                }
                pending += 1;
                for _ in 0..80 {
                    if !step(&mut u) {
                        break;
                    }
                    let mut w = u;
                    let mut predicted = [0.0; MAX_DOFS];
                    w.rest_point(&traj, &mut predicted);
                    w.brake(&traj);
                    if w.phase != PathPhase::Braking {
                        continue;
                    }
                    replaced += 1;
                    let st = run(&mut w, &traj, &inp, "second brake");
                    for j in 0..inp.dofs {
                        assert!(
                            (st.position[j] - predicted[j]).abs() < 1e-9,
                            "tick {k}: rest point"
                        );
                    }
                }
            }
        }
        eprintln!("{replaced} second brakes stopped in {pending} restarts with one pending");
        assert!(replaced > 0, "no second brake stopped in a restart");
    }

    /// Brakes at every tick of the departing piece (from rest into the corner, planned at
    /// the full limits, no reserve): each stops along the segment or runs on, never
    /// time-scaling the piece; within the full limits and the corridor, at the predicted rest
    /// point; the resume from there finishes on the end. Counts (stops on the piece, deferred
    /// stops, deferred time-scaled brakes).
    fn brake_on_departing_piece(inp: &WaypointInput, traj: &WaypointTrajectory) -> [usize; 3] {
        assert!(traj.piece(0).departs && traj.piece(0).scalar == traj.piece(0).stop);
        let t_corner = traj.piece(0).profile.duration();
        let ticks = (t_corner / DT) as usize;
        let mut counts = [0; 3];
        // Every 10th tick, and every tick of the last 60, where the choices change.
        for k in (1..ticks).filter(|k| k % 10 == 0 || k + 60 > ticks) {
            let mut t = PathTimer::new(traj);
            for _ in 0..k {
                t.advance(traj, DT);
            }
            let mut predicted = [0.0; MAX_DOFS];
            t.rest_point(traj, &mut predicted);
            t.brake(traj);
            assert!(t.scale.duration() == 0.0, "tick {k}: time-scaled");
            counts[match t.deferred {
                None if t.line.is_some() => 0,
                Some((_, Switch::Stop(_))) => 1,
                Some((ts, Switch::Scale)) => {
                    assert_eq!(ts, t_corner, "tick {k}: time-scales where the piece ends");
                    2
                }
                None => panic!("tick {k}: neither a stop nor deferred"),
            }] += 1;
            let st = run(&mut t, traj, inp, &format!("brake at tick {k}"));
            for j in 0..inp.dofs {
                assert!(
                    (st.position[j] - predicted[j]).abs() < 1e-9,
                    "tick {k}: rest point"
                );
            }
            t.resume(traj);
            finish(
                &mut t,
                traj,
                inp,
                &format!("resume after tick {k}"),
                |_, _, _| {},
            );
        }
        counts
    }

    /// Into a shallow corner with a long segment after it: near the corner a stop no longer
    /// fits before the waypoint, and the brake runs on to the next line piece.
    #[test]
    fn a_brake_on_a_departing_piece_stops_along_a_segment_within_the_full_limits() {
        let (inp, traj) = two_corner_path();
        let [here, deferred, scaled] = brake_on_departing_piece(&inp, &traj);
        eprintln!("{here} stops on the piece, {deferred} deferred, {scaled} time-scaled");
        assert!(here > 0 && deferred > 0, "{here} here, {deferred} deferred");
    }

    /// Into a zigzag of short segments, fast: no stop fits before the landing piece at the
    /// end, so running on to it would take longer than time-scaling from the end of the
    /// departing piece, which the brake does instead.
    #[test]
    fn a_brake_on_a_departing_piece_before_a_long_zigzag_time_scales_after_it() {
        let (mut inp, _) = corner_path();
        // At the default reserve (0.02) the corners are quicker and the run on to the
        // landing piece beats time-scaling; at 0.05 it does not.
        inp.brake_reserve = 0.05;
        inp.count = 33;
        inp.waypoints[1] = [0.0; MAX_DOFS];
        inp.waypoints[1][0] = 1.0;
        let a = 15f64.to_radians();
        for i in 2..inp.count {
            let len = if i + 1 == inp.count { 1.0 } else { 0.05 };
            let turn = if i % 2 == 0 { a } else { -a };
            inp.waypoints[i] = inp.waypoints[i - 1];
            inp.waypoints[i][0] += len * turn.cos();
            inp.waypoints[i][1] += len * turn.sin();
        }
        let mut traj = Box::<WaypointTrajectory>::default();
        WaypointTrajectory::plan(&inp, &mut traj).unwrap();
        let [here, deferred, scaled] = brake_on_departing_piece(&inp, &traj);
        eprintln!("{here} stops on the piece, {deferred} deferred, {scaled} time-scaled");
        assert!(
            scaled > 0,
            "{here} here, {deferred} deferred, {scaled} time-scaled"
        );
        // Those time-scaled brakes are staged stops (`super::scale`): each rests sooner than
        // one transfer under its first stage's limits would.
        let t_corner = traj.piece(0).profile.duration();
        let (mut worst, mut n): (f64, usize) = (0.0, 0);
        for k in (1..(t_corner / DT) as usize).rev().take(60) {
            let mut t = PathTimer::new(&traj);
            for _ in 0..k {
                t.advance(&traj, DT);
            }
            t.brake(&traj);
            if !matches!(t.deferred, Some((_, Switch::Scale))) {
                continue;
            }
            let mut took = 0.0;
            while t.deferred.is_some() {
                t.advance(&traj, DT);
                took += DT;
            }
            let (d, e) = t.scale_limits();
            let one = took + transfer(1.0, 0.0, 0.0, e, d).dur;
            assert!(t.scale.stages() > 1, "tick {k}: one stage");
            while !t.is_at_rest() {
                t.advance(&traj, DT);
                took += DT;
            }
            worst = worst.max(took / one);
            n += 1;
        }
        eprintln!("{n} staged brakes: at worst {worst:.3} of one transfer's time to rest");
        // Measured 0.16 (0.86 s against 5.6 s).
        assert!(n > 0 && worst < 0.3, "{n} brakes, worst {worst}");
    }
}
