//! Executing a [`WaypointTrajectory`] with braking along the path by time-scaling.
//!
//! # Behavior
//! The timer plays the nominal trajectory `q(s)` at path time `s(t)` with the time-scale
//! `σ = ds/dt ∈ [0, 1]`. Running is σ = 1. Braking brings σ to 0 with the time-optimal
//! jerk-limited transfer under `|σ'| ≤ D`, `|σ''| ≤ E`; resuming brings it back to 1 the
//! same way. The geometric curve is the same at every σ, so the corridor holds. The joint
//! state is
//! - velocity `q'·σ`, within vmax because σ ≤ 1;
//! - acceleration `q''·σ² + q'·σ'`;
//! - jerk `q'''·σ³ + 3·q''·σ·σ' + q'·σ''`.
//!
//! With the trajectory's own peaks `V_k = max|q'_k|`, `A_k = max|q''_k|`,
//! `J_k = max|q'''_k|` ([`WaypointTrajectory::peaks`]), the limits hold whenever
//! `A_k + V_k·D ≤ amax_k` and `J_k + 3·A_k·D + V_k·E ≤ jmax_k` for every joint: that is how
//! D and E are chosen. The trajectory is planned with a braking reserve
//! ([`super::waypoints::WaypointInput::brake_reserve`]) so that both are positive.
//!
//! After the end of the nominal trajectory (s ≥ duration) the state is the last waypoint
//! at rest whatever σ is (q' = q'' = 0 there), so a brake or resume running past the end
//! simply finishes.
//!
//! # Performance
//! [`PathTimer::advance`] is one trajectory evaluation plus one 1-D profile evaluation;
//! [`PathTimer::rest_point`] one closed-form transfer plus one evaluation. No allocation.

use super::profile::{Profile, Pva};
use super::transfer::transfer;
use super::types::{Joints, KinState, MAX_DOFS};
use super::waypoints::WaypointTrajectory;

/// What the timer is doing.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum PathPhase {
    /// Playing the nominal trajectory (σ = 1).
    Running,
    /// Bringing σ to 0.
    Braking,
    /// At rest on the path before its end.
    Held,
    /// Bringing σ back to 1.
    Resuming,
    /// At rest at the last waypoint.
    Finished,
}

/// Time-scaling state machine over one [`WaypointTrajectory`]. It holds no reference: pass
/// the same trajectory to every call.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PathTimer {
    phase: PathPhase,
    /// Path time now.
    s: f64,
    /// Time-scale and its derivative now.
    sigma: f64,
    sigma_dot: f64,
    /// The running time-scale transfer: p = path time since `s0`, v = σ, a = σ'.
    scale: Profile,
    s0: f64,
    tau: f64,
    /// Limits of σ' and σ''.
    d: f64,
    e: f64,
    duration: f64,
}

impl PathTimer {
    /// A timer at rest at the start of `traj`, running (call [`PathTimer::advance`]).
    pub fn new(traj: &WaypointTrajectory) -> PathTimer {
        let (d, e) = scale_limits(traj);
        PathTimer {
            phase: if traj.duration() > 0.0 {
                PathPhase::Running
            } else {
                PathPhase::Finished
            },
            s: 0.0,
            sigma: 1.0,
            sigma_dot: 0.0,
            scale: Profile::default(),
            s0: 0.0,
            tau: 0.0,
            d,
            e,
            duration: traj.duration(),
        }
    }

    /// The limits (D, E) of σ' and σ'' this timer brakes and resumes with.
    pub fn scale_limits(&self) -> (f64, f64) {
        (self.d, self.e)
    }

    /// The phase.
    pub fn phase(&self) -> PathPhase {
        self.phase
    }

    /// Path time now (the nominal trajectory's time).
    pub fn path_time(&self) -> f64 {
        self.s
    }

    /// True when at rest (held or finished).
    pub fn is_at_rest(&self) -> bool {
        matches!(self.phase, PathPhase::Held | PathPhase::Finished)
    }

    /// True at the last waypoint.
    pub fn is_finished(&self) -> bool {
        self.phase == PathPhase::Finished
    }

    /// Nominal path time left to the end (the wall time left when running).
    pub fn remaining(&self) -> f64 {
        (self.duration - self.s).max(0.0)
    }

    /// Advances by `dt` and returns the joint state.
    pub fn advance(&mut self, traj: &WaypointTrajectory, dt: f64) -> KinState {
        let dt = if dt > 0.0 { dt } else { 0.0 };
        match self.phase {
            PathPhase::Running => {
                self.s += dt;
            }
            PathPhase::Braking | PathPhase::Resuming => {
                self.tau += dt;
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
            }
            PathPhase::Held | PathPhase::Finished => {}
        }
        if self.s >= self.duration {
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
    pub fn brake(&mut self) {
        if matches!(self.phase, PathPhase::Running | PathPhase::Resuming) {
            self.start_scale(0.0);
            self.phase = PathPhase::Braking;
        }
    }

    /// Resumes from rest or from a brake in progress back to the nominal speed.
    pub fn resume(&mut self) {
        if matches!(self.phase, PathPhase::Held | PathPhase::Braking) {
            self.start_scale(1.0);
            self.phase = PathPhase::Resuming;
        }
    }

    fn start_scale(&mut self, target: f64) {
        let tr = transfer(self.sigma, self.sigma_dot, target, self.e, self.d);
        let mut p = Profile::new(Pva {
            p: 0.0,
            v: self.sigma,
            a: self.sigma_dot,
        });
        // Three pushes into an empty profile of capacity 10 cannot exhaust it.
        let _ = p.push(tr.j, tr.t[0]);
        let _ = p.push(0.0, tr.t[1]);
        let _ = p.push(-tr.j, tr.t[2]);
        self.scale = p;
        self.s0 = self.s;
        self.tau = 0.0;
    }

    /// The path time at which the motion would come to rest if braked now.
    pub fn rest_time(&self) -> f64 {
        let s = match self.phase {
            PathPhase::Running | PathPhase::Resuming => {
                self.s + transfer(self.sigma, self.sigma_dot, 0.0, self.e, self.d).dist
            }
            PathPhase::Braking => self.s0 + self.scale.last().p,
            PathPhase::Held | PathPhase::Finished => self.s,
        };
        s.min(self.duration)
    }

    /// The joint positions where the motion would come to rest if braked now.
    ///
    /// # Performance
    /// One closed-form transfer and one trajectory evaluation (called every tick).
    pub fn rest_point(&self, traj: &WaypointTrajectory, out: &mut Joints) {
        let mut q = KinState::default();
        traj.at_time(self.rest_time(), &mut q);
        out[..traj.dofs()].copy_from_slice(&q.position[..traj.dofs()]);
    }
}

/// The largest D, E with `A_k + V_k D ≤ amax_k` and `J_k + 3 A_k D + V_k E ≤ jmax_k`.
/// D is capped at half of what would leave no jerk for E, so E stays positive.
fn scale_limits(traj: &WaypointTrajectory) -> (f64, f64) {
    let l = traj.limits();
    let mut d = f64::INFINITY;
    for k in 0..traj.dofs() {
        let [v, a, j] = traj.peaks(k);
        if v > 0.0 {
            d = d.min(((l.max_acceleration[k] - a) / v).max(0.0));
        }
        if a > 0.0 {
            d = d.min(((l.max_jerk[k] - j) / (6.0 * a)).max(0.0));
        }
    }
    let mut e = f64::INFINITY;
    for k in 0..traj.dofs() {
        let [v, a, j] = traj.peaks(k);
        if v > 0.0 {
            e = e.min(((l.max_jerk[k] - j - 3.0 * a * d) / v).max(0.0));
        }
    }
    // A trajectory that never moves: any finite scale limits will do.
    let cap = 1e6;
    (
        if d.is_finite() { d.min(cap) } else { cap },
        if e.is_finite() { e.min(cap) } else { cap },
    )
}
