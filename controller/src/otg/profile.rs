//! One joint's trajectory: a short sequence of constant-jerk segments.
//!
//! Every trajectory the generator produces, per joint, is a list of at most
//! [`MAX_SEGMENTS`] segments of constant jerk (a brake pre-phase of up to two segments, then
//! the seven phases of the main profile). The start state of every segment is integrated
//! once, exactly, when the profile is built, so evaluating it costs one short scan plus one
//! cubic.

use super::transfer::Transfer;

/// Segment capacity of one joint's profile: 2 brake segments + 7 phases + 1 spare.
pub const MAX_SEGMENTS: usize = 10;

/// Position, velocity and acceleration of one joint.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Pva {
    /// Position.
    pub p: f64,
    /// Velocity.
    pub v: f64,
    /// Acceleration.
    pub a: f64,
}

impl Pva {
    /// The state after `t` seconds of constant jerk `j` from `self` (exact integration).
    #[inline]
    pub fn advance(self, j: f64, t: f64) -> Pva {
        Pva {
            p: self.p + t * (self.v + t * (0.5 * self.a + t * (j / 6.0))),
            v: self.v + t * (self.a + t * (0.5 * j)),
            a: self.a + j * t,
        }
    }
}

/// The peaks `[|v|, |a|, |j|]` over `[0, dur]` of a motion with constant jerk `j` from
/// velocity `v0` and acceleration `a0`: the velocity is a quadratic (largest at an end or
/// where it turns), the acceleration linear, the jerk constant.
pub fn cubic_peaks(v0: f64, a0: f64, j: f64, dur: f64) -> [f64; 3] {
    let vel = |t: f64| v0 + t * (a0 + 0.5 * j * t);
    let mut v = vel(0.0).abs().max(vel(dur).abs());
    if j != 0.0 {
        let t = -a0 / j;
        if t > 0.0 && t < dur {
            v = v.max(vel(t).abs());
        }
    }
    [v, a0.abs().max((a0 + j * dur).abs()), j.abs()]
}

/// A joint trajectory made of constant-jerk segments, extended after its end with the
/// constant final acceleration (as Ruckig does).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Profile {
    n: usize,
    /// Cumulative end time of each segment.
    t_end: [f64; MAX_SEGMENTS],
    jerk: [f64; MAX_SEGMENTS],
    /// Start state of each segment.
    start: [Pva; MAX_SEGMENTS],
    /// State at the start of the profile.
    first: Pva,
    /// State at the end of the last segment (snapped to the target when finished).
    last: Pva,
    duration: f64,
}

impl Default for Profile {
    fn default() -> Self {
        Profile::new(Pva::default())
    }
}

impl Profile {
    /// An empty profile that rests in `start` (extended with its acceleration).
    pub fn new(start: Pva) -> Profile {
        Profile {
            n: 0,
            t_end: [0.0; MAX_SEGMENTS],
            jerk: [0.0; MAX_SEGMENTS],
            start: [Pva::default(); MAX_SEGMENTS],
            first: start,
            last: start,
            duration: 0.0,
        }
    }

    /// The profile of one velocity transfer from `start`: its three phases (jerk σJ, 0, −σJ).
    pub fn of_transfer(start: Pva, tr: &Transfer) -> Profile {
        let mut p = Profile::new(start);
        // Three pushes into an empty profile of capacity MAX_SEGMENTS cannot exhaust it.
        let _ = p.push(tr.j, tr.t[0]);
        let _ = p.push(0.0, tr.t[1]);
        let _ = p.push(-tr.j, tr.t[2]);
        p
    }

    /// Appends a segment of jerk `j` lasting `t`. Non-positive durations are skipped (tiny
    /// negative phase times from rounding are treated as zero, never as an error). Returns
    /// false when the capacity is exhausted (a construction bug, reported by the caller).
    #[inline]
    pub fn push(&mut self, j: f64, t: f64) -> bool {
        if t <= 0.0 || t.is_nan() {
            return true;
        }
        if self.n >= MAX_SEGMENTS {
            return false;
        }
        let i = self.n;
        self.start[i] = self.last;
        self.jerk[i] = j;
        self.duration += t;
        self.t_end[i] = self.duration;
        self.last = self.last.advance(j, t);
        self.n += 1;
        true
    }

    /// Replaces the integrated end state by the exact target (the integration error is far
    /// below the tolerances; snapping makes `Finished` land exactly on the target).
    pub fn snap_end(&mut self, target: Pva) {
        self.last = target;
    }

    /// Total duration of the segments.
    #[inline]
    pub fn duration(&self) -> f64 {
        self.duration
    }

    /// Number of segments.
    #[inline]
    pub fn len(&self) -> usize {
        self.n
    }

    /// True when the profile has no segments.
    #[inline]
    pub fn is_empty(&self) -> bool {
        self.n == 0
    }

    /// The start state.
    #[inline]
    pub fn first(&self) -> Pva {
        self.first
    }

    /// The end state.
    #[inline]
    pub fn last(&self) -> Pva {
        self.last
    }

    /// The largest `[|v|, |a|, |j|]` over the profile's duration (its start state when it
    /// has no segments).
    pub fn peaks(&self) -> [f64; 3] {
        let mut out = [self.first.v.abs(), self.first.a.abs(), 0.0];
        for i in 0..self.n {
            if let Some((_, d, j, s)) = self.segment(i) {
                let pk = cubic_peaks(s.v, s.a, j, d);
                for m in 0..3 {
                    out[m] = out[m].max(pk[m]);
                }
            }
        }
        out
    }

    /// Segment `i` as (start time, duration, jerk, start state).
    pub fn segment(&self, i: usize) -> Option<(f64, f64, f64, Pva)> {
        if i >= self.n {
            return None;
        }
        let t0 = if i == 0 { 0.0 } else { self.t_end[i - 1] };
        Some((t0, self.t_end[i] - t0, self.jerk[i], self.start[i]))
    }

    /// The jerk applied at time `t` (0 after the end).
    pub fn jerk_at(&self, t: f64) -> f64 {
        for i in 0..self.n {
            if t < self.t_end[i] {
                return self.jerk[i];
            }
        }
        0.0
    }

    /// The state at time `t` (clamped to 0 below; after the end, constant acceleration).
    ///
    /// # Performance
    /// A linear scan over at most [`MAX_SEGMENTS`] end times and one cubic: a few ns.
    #[inline]
    pub fn at(&self, t: f64) -> Pva {
        let t = if t > 0.0 { t } else { 0.0 };
        let mut t0 = 0.0;
        for i in 0..self.n {
            let te = self.t_end[i];
            if t < te {
                return self.start[i].advance(self.jerk[i], t - t0);
            }
            t0 = te;
        }
        self.last.advance(0.0, t - self.duration)
    }

    /// Over the times `[t0, t1]` (within the profile): the least and the largest velocity,
    /// and the largest |acceleration| and |jerk|, as `[vmin, vmax, amax, jmax]`.
    pub fn range(&self, t0: f64, t1: f64) -> [f64; 4] {
        let (a, b) = (self.at(t0), self.at(t1));
        let mut out = [a.v.min(b.v), a.v.max(b.v), a.a.abs().max(b.a.abs()), 0.0];
        for i in 0..self.n {
            let Some((s0, d, j, s)) = self.segment(i) else {
                break;
            };
            let (lo, hi) = ((t0 - s0).max(0.0), (t1 - s0).min(d));
            if hi <= lo {
                continue;
            }
            out[3] = out[3].max(j.abs());
            let mut take = |t: f64| {
                let x = s.advance(j, t);
                out[0] = out[0].min(x.v);
                out[1] = out[1].max(x.v);
                out[2] = out[2].max(x.a.abs());
            };
            take(lo);
            take(hi);
            // The velocity's turning point, where the acceleration crosses zero.
            if j != 0.0 {
                let t = -s.a / j;
                if t > lo && t < hi {
                    take(t);
                }
            }
        }
        out
    }

    /// Position extrema over [0, duration]: (min, max). Checks segment ends and the
    /// interior velocity zeros of every segment.
    pub fn position_range(&self) -> (f64, f64) {
        let mut lo = self.first.p.min(self.last.p);
        let mut hi = self.first.p.max(self.last.p);
        for i in 0..self.n {
            let (_, d, j, s) = match self.segment(i) {
                Some(x) => x,
                None => break,
            };
            // v(t) = v + a t + j t^2 / 2 = 0
            let mut consider = |t: f64| {
                if t > 0.0 && t < d {
                    let p = s.advance(j, t).p;
                    lo = lo.min(p);
                    hi = hi.max(p);
                }
            };
            if j == 0.0 {
                if s.a != 0.0 {
                    consider(-s.v / s.a);
                }
            } else {
                let disc = s.a * s.a - 2.0 * j * s.v;
                if disc >= 0.0 {
                    let r = disc.sqrt();
                    consider((-s.a + r) / j);
                    consider((-s.a - r) / j);
                }
            }
            let e = s.advance(j, d).p;
            lo = lo.min(e);
            hi = hi.max(e);
        }
        (lo, hi)
    }
}
