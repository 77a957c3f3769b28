//! Motion along straight joint-space lines: the executor's building block for jaw steps (moves
//! run as [`crate::otg::WaypointTrajectory`]s).
//!
//! A line from `a` to `b` is one jerk-limited profile of the scalar `s ∈ [0, 1]` with
//! `q = a + s (b − a)`, under the tightest of every joint's limits scaled by its share of the
//! line. The motion therefore never leaves the segment (zero corridor deviation), and
//! braking along it is a 1-D problem: the time-optimal stop of `s`, which the generator
//! plans to the shortest stopping point.
//!
//! # Performance
//! One 1-DoF calculation per line and per brake (about a microsecond); sampling is one
//! profile evaluation. No allocation.

use crate::otg::{Input, KinState, Limits, MAX_DOFS, OtgError, Trajectory, calculate};

/// Joint values of a composite (up to both arms with jaws).
pub type Vector = [f64; MAX_DOFS];

/// Per-joint kinematic limits of the moving joints.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct JointLimits {
    /// Max |velocity| per joint.
    pub vmax: Vector,
    /// Max |acceleration| per joint.
    pub amax: Vector,
    /// Max |jerk| per joint.
    pub jmax: Vector,
}

/// The phase of a line motion.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Phase {
    /// Moving toward the end of the line.
    Running,
    /// Braking along the line to rest.
    Braking,
    /// At rest before the end (held).
    Held,
    /// At the end of the line.
    Done,
}

/// One straight line being executed.
#[derive(Debug, Clone, Copy)]
pub struct Line {
    dofs: usize,
    from: Vector,
    delta: Vector,
    limits: [f64; 3],
    traj: Trajectory,
    t: f64,
    phase: Phase,
    s_state: KinState,
}

/// The limits of `s` on the line `delta`: each joint's limit divided by its share.
fn scalar_limits(dofs: usize, delta: &Vector, lim: &JointLimits) -> [f64; 3] {
    let mut out = [f64::INFINITY; 3];
    for k in 0..dofs {
        let d = delta[k].abs();
        if d > 0.0 {
            out[0] = out[0].min(lim.vmax[k] / d);
            out[1] = out[1].min(lim.amax[k] / d);
            out[2] = out[2].min(lim.jmax[k] / d);
        }
    }
    out
}

fn one_dof(
    from: (f64, f64, f64),
    to: f64,
    limits: [f64; 3],
    out: &mut Trajectory,
) -> Result<(), OtgError> {
    let mut input = Input {
        dofs: 1,
        ..Default::default()
    };
    input.current.position[0] = from.0;
    input.current.velocity[0] = from.1;
    input.current.acceleration[0] = from.2;
    input.target.position[0] = to;
    input.limits = Limits {
        max_velocity: [limits[0]; MAX_DOFS],
        max_acceleration: [limits[1]; MAX_DOFS],
        max_jerk: [limits[2]; MAX_DOFS],
    };
    calculate(&input, out)
}

/// The shortest stopping position of a scalar at `(p, v, a)` under `(vmax, amax, jmax)` when
/// it moves forward (`v ≥ 0`): decelerate with the largest jerk to at most `amax`, hold it,
/// and release the jerk so that velocity and acceleration reach zero together.
pub fn stopping_point(p: f64, v: f64, a: f64, amax: f64, jmax: f64) -> f64 {
    if v <= 0.0 && a <= 0.0 {
        // Already stopped or moving backward: stop where we are (the generator plans the
        // exact reversal-free stop from the state).
        return p + (v * v / (2.0 * amax)).min(0.0);
    }
    let j = jmax;
    // Peak deceleration without a plateau: v + (a² − 2 ap²)/(2j) = 0.
    let ap_free = ((2.0 * j * v + a * a) / 2.0).max(0.0).sqrt();
    let ap = ap_free.min(amax);
    let (mut pp, mut vv, mut aa) = (p, v, a);
    let mut advance = |jerk: f64, t: f64| {
        if t > 0.0 {
            pp += vv * t + aa * t * t / 2.0 + jerk * t * t * t / 6.0;
            vv += aa * t + jerk * t * t / 2.0;
            aa += jerk * t;
        }
        (vv, aa)
    };
    // Ramp the acceleration down to −ap.
    let (v1, _) = advance(-j, (a + ap) / j);
    // Plateau at −ap until the release ramp lands on v = 0.
    let plateau = if ap < ap_free {
        (v1 - ap * ap / (2.0 * j)) / ap
    } else {
        0.0
    };
    advance(0.0, plateau.max(0.0));
    // Release to a = 0.
    advance(j, ap / j);
    pp
}

impl Line {
    /// A line from `from` to `to` over the first `dofs` joints, starting at rest.
    pub fn new(
        dofs: usize,
        from: &Vector,
        to: &Vector,
        lim: &JointLimits,
    ) -> Result<Self, OtgError> {
        let mut delta = [0.0; MAX_DOFS];
        for k in 0..dofs.min(MAX_DOFS) {
            delta[k] = to[k] - from[k];
        }
        let limits = scalar_limits(dofs, &delta, lim);
        let mut line = Self {
            dofs,
            from: *from,
            delta,
            limits,
            traj: Trajectory::default(),
            t: 0.0,
            phase: Phase::Running,
            s_state: KinState::default(),
        };
        if limits[0].is_finite() {
            one_dof((0.0, 0.0, 0.0), 1.0, limits, &mut line.traj)?;
        } else {
            // A zero-length line: nothing to move.
            line.phase = Phase::Done;
            line.s_state.position[0] = 1.0;
        }
        Ok(line)
    }

    /// The duration of the whole line from rest to rest, for planning and reports.
    pub fn nominal_duration(&self) -> f64 {
        if self.phase == Phase::Done && self.t == 0.0 {
            0.0
        } else {
            self.traj.duration()
        }
    }

    /// The phase.
    pub fn phase(&self) -> Phase {
        self.phase
    }

    /// Time left until the end of the line (or until rest while braking).
    pub fn remaining(&self) -> f64 {
        match self.phase {
            Phase::Running | Phase::Braking => (self.traj.duration() - self.t).max(0.0),
            Phase::Held | Phase::Done => 0.0,
        }
    }

    /// Advances by `dt` and returns the time left over past the end of the line (> 0 only
    /// when it finished inside this step), so the next line can start on the same clock.
    pub fn advance(&mut self, dt: f64) -> f64 {
        if matches!(self.phase, Phase::Held | Phase::Done) {
            return dt;
        }
        self.t += dt;
        let d = self.traj.duration();
        let over = self.t - d;
        let t = self.t.min(d);
        self.traj.at_time(t, &mut self.s_state);
        if over >= 0.0 {
            self.s_state.velocity[0] = 0.0;
            self.s_state.acceleration[0] = 0.0;
            self.phase = if self.phase == Phase::Braking {
                Phase::Held
            } else {
                Phase::Done
            };
            if self.phase == Phase::Done {
                self.s_state.position[0] = 1.0;
            }
            return over;
        }
        0.0
    }

    /// The joint state on the line now.
    pub fn state(&self, out: &mut KinState) {
        let (s, sd, sdd) = (
            self.s_state.position[0],
            self.s_state.velocity[0],
            self.s_state.acceleration[0],
        );
        for k in 0..self.dofs {
            out.position[k] = self.from[k] + s * self.delta[k];
            out.velocity[k] = sd * self.delta[k];
            out.acceleration[k] = sdd * self.delta[k];
        }
    }

    /// The joints where the line would come to rest if braked now.
    pub fn rest_point(&self, out: &mut Vector) {
        let s = match self.phase {
            Phase::Running => {
                let st = &self.s_state;
                stopping_point(
                    st.position[0],
                    st.velocity[0],
                    st.acceleration[0],
                    self.limits[1],
                    self.limits[2],
                )
                .min(1.0)
            }
            Phase::Braking => self.traj.profile(0).last().p,
            Phase::Held | Phase::Done => self.s_state.position[0],
        };
        for k in 0..self.dofs {
            out[k] = self.from[k] + s * self.delta[k];
        }
    }

    /// Brakes along the line to rest, as fast as the limits allow.
    pub fn brake(&mut self) -> Result<(), OtgError> {
        if self.phase != Phase::Running {
            return Ok(());
        }
        let st = self.s_state;
        let (p, v, a) = (st.position[0], st.velocity[0], st.acceleration[0]);
        let stop = stopping_point(p, v, a, self.limits[1], self.limits[2]).min(1.0);
        let mut traj = Trajectory::default();
        one_dof((p, v, a), stop.max(p), self.limits, &mut traj)?;
        self.traj = traj;
        self.t = 0.0;
        self.phase = Phase::Braking;
        Ok(())
    }

    /// From rest after a brake, re-times the rest of the line.
    pub fn resume(&mut self) -> Result<(), OtgError> {
        if self.phase != Phase::Held {
            return Ok(());
        }
        let p = self.s_state.position[0];
        let mut traj = Trajectory::default();
        one_dof((p, 0.0, 0.0), 1.0, self.limits, &mut traj)?;
        self.traj = traj;
        self.t = 0.0;
        self.phase = Phase::Running;
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn lim() -> JointLimits {
        JointLimits {
            vmax: [0.8; MAX_DOFS],
            amax: [1.5; MAX_DOFS],
            jmax: [10.0; MAX_DOFS],
        }
    }

    fn run(line: &mut Line, dt: f64, out: &mut Vec<KinState>) {
        for _ in 0..100_000 {
            let over = line.advance(dt);
            let mut s = KinState::default();
            line.state(&mut s);
            out.push(s);
            if over > 0.0 || matches!(line.phase(), Phase::Done | Phase::Held) {
                break;
            }
        }
    }

    #[test]
    fn a_line_stays_on_its_segment_and_respects_every_joint_limit() {
        let from = [0.1, -0.2, 0.3, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0];
        let to = [0.9, 0.4, -0.5, 0.05, 1.0, 0.0, 0.0, 0.0, 0.0, 0.0];
        let l = lim();
        let mut line = Line::new(5, &from, &to, &l).unwrap();
        let mut samples = Vec::new();
        run(&mut line, 1e-3, &mut samples);
        assert_eq!(line.phase(), Phase::Done);
        let last = samples.last().unwrap();
        for k in 0..5 {
            assert!((last.position[k] - to[k]).abs() < 1e-9);
        }
        for s in &samples {
            // On the segment: the same s for every joint.
            let sk = (s.position[0] - from[0]) / (to[0] - from[0]);
            for k in 0..5 {
                let expect = from[k] + sk * (to[k] - from[k]);
                assert!((s.position[k] - expect).abs() < 1e-12);
                assert!(s.velocity[k].abs() <= l.vmax[k] * (1.0 + 1e-9));
                assert!(s.acceleration[k].abs() <= l.amax[k] * (1.0 + 1e-9));
            }
        }
    }

    #[test]
    fn braking_stops_on_the_segment_at_the_predicted_rest_point_and_resume_finishes() {
        let from = [0.0; MAX_DOFS];
        let mut to = [0.0; MAX_DOFS];
        to[0] = 1.0;
        to[1] = -0.5;
        let l = lim();
        let mut line = Line::new(2, &from, &to, &l).unwrap();
        for _ in 0..700 {
            line.advance(1e-3);
        }
        let mut predicted = [0.0; MAX_DOFS];
        line.rest_point(&mut predicted);
        line.brake().unwrap();
        let mut samples = Vec::new();
        run(&mut line, 1e-3, &mut samples);
        assert_eq!(line.phase(), Phase::Held);
        let rest = samples.last().unwrap();
        assert!(
            (rest.position[0] - predicted[0]).abs() < 1e-9,
            "{} vs {}",
            rest.position[0],
            predicted[0]
        );
        assert!(rest.position[0] < 1.0);
        for s in &samples {
            assert!(s.acceleration[0].abs() <= l.amax[0] * (1.0 + 1e-9));
            assert!(s.velocity[0] >= -1e-12, "no reversal");
        }
        line.resume().unwrap();
        let mut more = Vec::new();
        run(&mut line, 1e-3, &mut more);
        assert_eq!(line.phase(), Phase::Done);
        assert!((more.last().unwrap().position[0] - 1.0).abs() < 1e-9);
    }

    #[test]
    fn stopping_point_matches_the_generator() {
        for &(v, a) in &[
            (0.5, 0.0),
            (0.8, 1.2),
            (0.1, -1.0),
            (0.05, 1.5),
            (0.8, -1.5),
        ] {
            let stop = stopping_point(0.0, v, a, 1.5, 10.0);
            let mut t = Trajectory::default();
            one_dof((0.0, v, a), stop, [0.8, 1.5, 10.0], &mut t).unwrap();
            let mut s = KinState::default();
            let mut min_v = f64::INFINITY;
            let n = (t.duration() / 1e-4) as usize;
            for i in 0..=n {
                t.at_time(i as f64 * 1e-4, &mut s);
                min_v = min_v.min(s.velocity[0]);
            }
            assert!(min_v > -1e-6, "({v}, {a}): the stop reverses ({min_v})");
        }
    }
}
