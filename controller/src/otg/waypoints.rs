//! Waypoint sequences: one jerk-limited trajectory through a polyline of waypoints, from rest
//! at the first to rest at the last, that does not stop at the waypoints and stays inside the
//! corridor δ of the polyline.
//!
//! # Behavior
//! The trajectory alternates line pieces and corner pieces (see docs/otg.md, "Waypoint
//! sequences"):
//! - a **line piece** on each segment: a 1-D time-optimal jerk-limited profile of the
//!   arc length along the segment (computed with [`calculate`] on one joint) from the state
//!   the corner before it leaves to the state the corner after it needs. It never leaves the
//!   segment.
//! - at each interior waypoint one **turn**:
//!   - a *stop*, on the corner point (no corner piece);
//!   - a *blend* at corner speed `v`: the joint velocity goes from `v·e_in` to `v·e_out` with
//!     a jerk-limited blend fraction ([`super::blend`]), between line pieces that end and
//!     start at speed `v` with zero acceleration;
//!   - an *overlap corner* ([`super::blend::OverlapCorner`]): the incoming segment's motion
//!     comes to rest on the corner while the outgoing one starts from rest on it, between
//!     line pieces that end decelerating and start accelerating. In a *ramp corner* the
//!     incoming motion's last jerk ramp and the outgoing one's first run at the same time;
//!     in a *staggered corner* the outgoing ramp runs while the incoming motion still holds
//!     its deceleration, then the incoming ramp while the outgoing one holds its
//!     acceleration; in a *boosted corner* both ramp to a middle state on the joint box (far
//!     beyond either line's limit on a shallow turn, where the two nearly cancel on every
//!     joint) and then to the lines' values. The joints that reverse keep their acceleration
//!     through the corner instead of ramping it to zero twice, which makes these the quick
//!     way round a sharp corner;
//!   - an *accelerating blend* ([`super::blend::AccelBlend`]): a blend during which the path
//!     speed keeps changing at a constant rate, between line pieces that end and start with
//!     that acceleration: the quick way round a shallow corner.
//!
//!   Only corner pieces (and the segments next to a moved corner, below) deviate from the
//!   polyline.
//!
//! **Moved corners.** A corner piece cuts the inside of its corner, so on its own it would
//! use only the inner half of the corridor. So each interior corner (turns of about 8° to
//! 150°) is first moved outward along its bisector, so far that the segments' ends there
//! lie 0.6 δ outside the planner's lines (at most 0.95 δ from the waypoint), and every
//! corner piece is measured against the planner's segments at the waypoint, not the moved
//! ones. A line piece on a moved segment stays within its ends' moves of the planner's
//! segment. The moved segments are a little longer, which costs time where the corridor
//! does not bind, so the turns are chosen both ways and the quicker plan is built.
//!
//! **Choosing the turns.** A blend's largest speed (1) keeps every joint within vmax on both
//! segments, (2) keeps its corridor deviation bound within δ (bisection on a verified bound)
//! and (3) lets it use at most half of each segment. Its candidates are a fraction of that
//! speed and the speeds left after shrinking the faster end of every segment too short for a
//! monotone speed change. An overlap corner's candidates are fractions of the largest
//! fraction of the two segments' scalar accelerations whose window fits (limits, corridor,
//! half of each segment; bisection; for a leading or trailing one, of one motion's, with
//! the other's as large as the joints allow beside it), an accelerating blend's the largest
//! entry speed that fits at a few path accelerations of either sign. With rest, a shortest
//! path over the chain of corners picks the candidates with the least total duration
//! (pruned with a lower bound of each line piece's duration), so the plan is never slower
//! than stopping at every waypoint under the same limits.
//!
//! **Corridor norm.** The deviation of a joint position q from the polyline is the weighted
//! joint-space distance `min over polyline points p of sqrt(Σ_k (w_k (q_k − p_k))²)` with the
//! input's `weights` w (sim-bridge's `Corridor::joint_weights`; all ones gives the Euclidean
//! norm). [`WaypointTrajectory::max_deviation`] is an upper bound of it: the corners' moves,
//! and for every corner piece dense samples plus a second-order gap (see
//! [`super::blend::deviation_bound`] and [`super::blend::TwoMotion::deviation_bound`]).
//!
//! **Braking reserve.** Corner pieces and the line pieces next to them are planned with
//! `(1 − brake_reserve)·amax` and `(1 − brake_reserve)·jmax` (velocity at full vmax; default
//! reserve 0.02, 0.05 before the path timer's staged stops). The reserve is what lets
//! [`super::path_timer::PathTimer`] brake them by time-scaling within the limits, which it
//! does only as a last resort: it brakes with 1-D stops along line pieces at the full limits
//! wherever it can, which need no reserve. A line piece that ends at rest (on a stop or the
//! last waypoint, from rest or from a corner) is planned at the full limits: a 1-D stop
//! along it always fits, and a time-scaled motion that reaches it turns into a 1-D one
//! there. So is one that *departs* from rest into a
//! corner: time-scaling never reaches it (it starts at a rest point), and a brake on it
//! stops along its segment, or runs on to a line piece where a stop fits or to its own end
//! and time-scales from there. So a path of two waypoints takes exactly as long as one
//! `motion::Line`, and the corner choice weighs a stop's full-limit segments against a
//! corner piece's reserve.
//!
//! # Performance
//! Planning allocates nothing; its cost is dominated by the line pieces of the turn choice
//! (up to 576 one-joint calculations per segment, fewer after pruning, for each of the two
//! choices: corners moved and in place) and the bisections
//! (see docs/otg.md for the measured 40-waypoint figure). [`WaypointTrajectory::at_time`] is a
//! binary search over the pieces plus one cubic per joint.

use super::blend::{
    AccelBlend, CornerGeometry, MAX_PHASES, OverlapCorner, TwoMotion, deviation_bound,
    fraction_profile,
};
use super::profile::{Profile, Pva, cubic_peaks};
use super::sync::{Trajectory, calculate};
use super::types::{Field, Input, Joints, KinState, Limits, MAX_DOFS, OtgError};

/// Capacity of a waypoint sequence.
pub const MAX_WAYPOINTS: usize = 256;
/// Capacity of pieces: one line per segment and up to [`MAX_PHASES`] corner pieces per
/// interior waypoint.
pub const MAX_PIECES: usize = (1 + MAX_PHASES) * MAX_WAYPOINTS;

/// Bisection steps for a corner speed (relative resolution 2^-24).
const SPEED_BISECTIONS: usize = 24;
/// Factor by which a corner speed shrinks while a segment is too short for its line piece.
const SHRINK: f64 = 0.97;
/// Passes of the shrinking loop before the remaining offending corners are set to rest.
const SHRINK_PASSES: usize = 400;
/// Candidate corner speeds besides the shrunk one, as fractions of the largest the corner
/// allows; the last is rest.
const FRACTIONS: [f64; BLENDS - 1] = [1.0, 0.7, 0.0];
/// Number of blend (and rest) candidates per corner.
const BLENDS: usize = 4;
/// Overlap-corner candidates: a shape and a fraction of the largest acceleration fraction
/// at which that shape fits (found by bisection once per shape; equal shapes are adjacent).
const OVERLAPS: [(Shape, f64); NOVERLAPS] = [
    (Shape::Ramp, 1.0),
    (Shape::Ramp, 0.75),
    (Shape::Staggered, 1.0),
    (Shape::Staggered, 0.7),
    (Shape::Lead, 1.0),
    (Shape::Lead, 0.8),
    (Shape::Trail, 1.0),
    (Shape::Trail, 0.8),
    (Shape::Boost(1.0, 1.0), 1.0),
    (Shape::Boost(1.0, 1.0), 0.7),
    (Shape::BoostHalf, 1.0),
    (Shape::Boost(1.0, 0.5), 1.0),
    (Shape::Boost(0.5, 1.0), 1.0),
    (Shape::BoostIn, 1.0),
    (Shape::BoostIn, 0.8),
    (Shape::BoostOut, 1.0),
    (Shape::BoostOut, 0.8),
];
/// Number of overlap-corner candidates per corner.
const NOVERLAPS: usize = 17;
/// Bisection steps for the largest acceleration fraction of an overlap corner.
const OVERLAP_BISECTIONS: usize = 14;
/// The most a boosted corner multiplies its accelerations by inside its window.
const BOOST_CAP: f64 = 4.0;
/// Accelerating-blend candidates: the path acceleration through the corner as a fraction
/// of the smaller scalar acceleration of the two segments, each at the largest entry speed
/// that fits. The harder braking one (−0.6) takes the planner's negative_joint_goal leg
/// from 0.758 to 0.740 of stopping (docs/otg.md).
const ACCELS: [f64; NACCELS] = [0.25, -0.25, -0.6];
/// Number of accelerating-blend candidates per corner.
const NACCELS: usize = 3;
/// Entry speeds tried, from the top, before the bisection for an accelerating blend's
/// largest (its feasible speeds are an interval: a decelerating one needs enough speed to
/// end moving).
const ACCEL_SCAN: usize = 8;
/// Number of candidates per corner.
const CANDIDATES: usize = BLENDS + NOVERLAPS + NACCELS;
/// How far the segments next to a corner are moved outward at the corner, as a fraction of
/// δ ([`moved`]), and the most the corner itself may move.
const MOVE: f64 = 0.6;
const MOVE_CAP: f64 = 0.95;
/// Corners are moved only between these cosines of the turn (about 8° to 150°).
const MOVE_MIN_COS: f64 = -0.87;
const MOVE_MAX_COS: f64 = 0.99;

/// The weighted distance `sqrt(Σ (w_k Δq_k)²)` of `q` to the polyline through `waypoints`
/// (every segment, ends included): the norm of the corridor. For checking an executed
/// trajectory, not for the cycle (it scans every segment). Infinite without waypoints.
pub fn polyline_distance(dofs: usize, weights: &Joints, waypoints: &[Joints], q: &Joints) -> f64 {
    let dofs = dofs.min(MAX_DOFS);
    let point = |a: &Joints, b: &Joints, t: f64| -> f64 {
        (0..dofs)
            .map(|k| {
                let x = weights[k] * (q[k] - (a[k] + t * (b[k] - a[k])));
                x * x
            })
            .sum::<f64>()
            .sqrt()
    };
    if let [only] = waypoints {
        return point(only, only, 0.0);
    }
    let mut best = f64::INFINITY;
    for w in waypoints.windows(2) {
        let (a, b) = (&w[0], &w[1]);
        let (mut ab2, mut aq_ab) = (0.0, 0.0);
        for k in 0..dofs {
            let w2 = weights[k] * weights[k];
            ab2 += w2 * (b[k] - a[k]) * (b[k] - a[k]);
            aq_ab += w2 * (q[k] - a[k]) * (b[k] - a[k]);
        }
        let t = if ab2 > 0.0 {
            (aq_ab / ab2).clamp(0.0, 1.0)
        } else {
            0.0
        };
        best = best.min(point(a, b, t));
    }
    best
}

/// The input of a waypoint sequence (fixed capacity, `Copy`).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct WaypointInput {
    /// Number of joints, 1..=[`MAX_DOFS`].
    pub dofs: usize,
    /// Number of waypoints, 1..=[`MAX_WAYPOINTS`] (consecutive duplicates are allowed).
    pub count: usize,
    /// The waypoints; the trajectory starts at rest at `waypoints[0]` and ends at rest at
    /// `waypoints[count − 1]`.
    pub waypoints: [Joints; MAX_WAYPOINTS],
    /// Per-joint limits (symmetric).
    pub limits: Limits,
    /// Corridor tolerance δ in the weighted norm (see the module docs), ≥ 0.
    pub delta: f64,
    /// Corridor weights w_k ≥ 0 of the norm `sqrt(Σ (w_k Δq_k)²)`.
    pub weights: Joints,
    /// Fraction of amax and jmax kept free for braking along the path by time-scaling, in
    /// [0.01, 0.9], on the pieces that may be time-scaled (corner pieces and the line pieces
    /// next to them that neither start nor end at rest); default 0.02. Larger is a quicker
    /// time-scaled brake and resume, and a slower nominal trajectory.
    pub brake_reserve: f64,
}

impl Default for WaypointInput {
    fn default() -> Self {
        WaypointInput {
            dofs: 0,
            count: 0,
            waypoints: [[0.0; MAX_DOFS]; MAX_WAYPOINTS],
            limits: Limits::default(),
            delta: 0.0,
            weights: [1.0; MAX_DOFS],
            brake_reserve: 0.02,
        }
    }
}

/// One piece: `q(τ) = start + τ·lin + r(τ)·dir + r2(τ)·dir2` for τ in [0, duration],
/// where r is the piece's 1-D profile (arc length for a line, the integrated blend fraction
/// for a blend, the incoming arc length for a phase of an overlap corner) and r2 the
/// constant-jerk motion `start2.advance(jerk2, τ)`. Only an overlap corner's phases have
/// the second term (the outgoing motion, relative to its corner), and then r has a single
/// segment of constant jerk.
#[derive(Clone, Copy, Debug, PartialEq)]
pub(crate) struct Piece {
    pub(crate) t0: f64,
    pub(crate) start: Joints,
    lin: Joints,
    pub(crate) dir: Joints,
    pub(crate) profile: Profile,
    /// An overlap corner phase (the second motion is in use).
    second: bool,
    /// An overlap corner phase's outgoing direction, start state and jerk.
    dir2: Joints,
    start2: Pva,
    jerk2: f64,
    /// A line piece from rest to rest, planned at the full limits `scalar` (no braking
    /// reserve): the path timer brakes it as a 1-D stop along its segment.
    pub(crate) full: bool,
    /// A line piece that ends at rest (a full one, or one that *lands* from a corner on the
    /// next stop or the path's end), planned at the full limits: the path timer never
    /// time-scales it; a 1-D stop along it always fits.
    pub(crate) lands: bool,
    /// A line piece from rest into a corner, planned at the full limits: the path timer
    /// never time-scales it; a brake there that cannot stop along it runs on to a line
    /// piece where a stop fits, or to its own end and time-scales from there.
    pub(crate) departs: bool,
    /// The scalar (v, a, j) limits of a line piece's profile.
    pub(crate) scalar: [f64; 3],
    /// A line piece's full scalar limits, without the reserve: those of a 1-D stop along
    /// its segment (zero for a blend).
    pub(crate) stop: [f64; 3],
    /// A line piece's segment in its arc length: from `-back` (the waypoint it leaves) to
    /// `reach` (the waypoint it heads for). Motions off the nominal timing may use all of it.
    pub(crate) back: f64,
    pub(crate) reach: f64,
}

impl Default for Piece {
    fn default() -> Self {
        Piece {
            t0: 0.0,
            start: [0.0; MAX_DOFS],
            lin: [0.0; MAX_DOFS],
            dir: [0.0; MAX_DOFS],
            profile: Profile::default(),
            second: false,
            dir2: [0.0; MAX_DOFS],
            start2: Pva::default(),
            jerk2: 0.0,
            full: false,
            lands: false,
            departs: false,
            scalar: [0.0; 3],
            stop: [0.0; 3],
            back: 0.0,
            reach: 0.0,
        }
    }
}

/// A trajectory through waypoints, of fixed capacity: `Default` allocates its pieces once
/// (about 0.9 MB on the heap; the struct itself is a few KB), and [`Self::plan`] reuses
/// them without allocating. Cloning allocates.
#[derive(Clone, Debug, PartialEq)]
pub struct WaypointTrajectory {
    dofs: usize,
    n: usize,
    /// [`MAX_PIECES`] pieces, allocated once by `Default` (about 0.9 MB, too large for a
    /// thread's stack); planning reuses them.
    pieces: Box<[Piece]>,
    duration: f64,
    end: Joints,
    max_deviation: f64,
    /// Largest |q'|, |q''|, |q'''| per joint over the whole trajectory.
    peak: [Joints; 3],
    /// The same over the pieces braked by time-scaling (all but the full line pieces).
    scaled_peak: [Joints; 3],
    /// Path times at which the trajectory is at rest, increasing: its start, every stop
    /// and its end.
    rests: [f64; MAX_WAYPOINTS],
    nrests: usize,
    limits: Limits,
    corner_speeds: [f64; MAX_WAYPOINTS],
    corners: usize,
    stops: usize,
}

impl Default for WaypointTrajectory {
    fn default() -> Self {
        WaypointTrajectory {
            dofs: 0,
            n: 0,
            pieces: vec![Piece::default(); MAX_PIECES].into_boxed_slice(),
            duration: 0.0,
            end: [0.0; MAX_DOFS],
            max_deviation: 0.0,
            peak: [[0.0; MAX_DOFS]; 3],
            scaled_peak: [[0.0; MAX_DOFS]; 3],
            rests: [0.0; MAX_WAYPOINTS],
            nrests: 0,
            limits: Limits::default(),
            corner_speeds: [0.0; MAX_WAYPOINTS],
            corners: 0,
            stops: 0,
        }
    }
}

/// Scalar (path-parameter) limits of a unit direction: each joint's limit over its share.
fn scalar_limits(dofs: usize, e: &Joints, l: &Limits, scale: f64) -> [f64; 3] {
    let mut out = [f64::INFINITY; 3];
    for k in 0..dofs {
        let d = e[k].abs();
        if d > 0.0 {
            out[0] = out[0].min(l.max_velocity[k] / d);
            out[1] = out[1].min(scale * l.max_acceleration[k] / d);
            out[2] = out[2].min(scale * l.max_jerk[k] / d);
        }
    }
    out
}

/// Duration of the time-optimal velocity change by `dv` (zero acceleration at both ends).
fn transfer_time(dv: f64, a: f64, j: f64) -> f64 {
    let dv = dv.abs();
    if dv <= 0.0 {
        0.0
    } else if dv >= a * a / j {
        dv / a + a / j
    } else {
        2.0 * (dv / j).sqrt()
    }
}

/// Shortest distance over which the speed changes from `va` to `vb` (by symmetry of the
/// transfer its mean speed is the mean of the two).
fn min_distance(va: f64, vb: f64, a: f64, j: f64) -> f64 {
    0.5 * (va + vb) * transfer_time(vb - va, a, j)
}

/// Per-corner data used during planning.
#[derive(Clone, Copy, Default)]
struct Corner {
    /// φ's limits per unit corner speed: A = a0 / v, J = j0 / v.
    a0: f64,
    j0: f64,
    geom: CornerGeometry,
    /// Velocity cap (both segments).
    vcap: f64,
}

impl Corner {
    fn phi(&self, v: f64) -> Profile {
        fraction_profile(self.a0 / v, self.j0 / v)
    }
    /// Half-length of the blend along each segment.
    fn half_length(&self, v: f64) -> f64 {
        if v <= 0.0 || !self.a0.is_finite() {
            return 0.0;
        }
        0.5 * v * transfer_time(1.0, self.a0 / v, self.j0 / v)
    }
    /// Duration of the blend at speed `v` (none at rest or without a turn).
    fn blend_time(&self, v: f64) -> f64 {
        if v > 0.0 && self.a0.is_finite() {
            self.phi(v).duration()
        } else {
            0.0
        }
    }
    fn deviation(&self, v: f64) -> f64 {
        if v <= 0.0 || !self.a0.is_finite() {
            return 0.0;
        }
        deviation_bound(&self.geom, v, &self.phi(v))
    }
}

/// What the trajectory does at a corner.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
enum Turn {
    /// Rest exactly on the waypoint.
    #[default]
    Stop,
    /// A blend at this corner speed (> 0).
    Blend(f64),
    /// An overlap corner (ramp or staggered).
    Overlap(OverlapCorner),
    /// An accelerating blend.
    Accel(AccelBlend),
}

impl Turn {
    /// A blend at speed `v`, or a stop when `v` is zero.
    fn blend(v: f64) -> Turn {
        if v > 0.0 { Turn::Blend(v) } else { Turn::Stop }
    }
}

/// Rest on the waypoint: a line piece's end state after a stop (distance from the corner,
/// speed, acceleration along the segment).
const REST: [f64; 3] = [0.0; 3];

/// The chain of segments and corners whose speeds are chosen together.
struct ChainInput<'a> {
    nseg: usize,
    len: &'a [f64; MAX_WAYPOINTS],
    /// Scalar (v, a, j) limits per segment, with the braking reserve.
    slim: &'a [[f64; 3]; MAX_WAYPOINTS],
    /// The same without it, for line pieces from rest to rest.
    slim_full: &'a [[f64; 3]; MAX_WAYPOINTS],
    corner: &'a [Corner; MAX_WAYPOINTS],
}

impl ChainInput<'_> {
    /// Lengths the blends at either end take from segment `i` at entry speed `va` and exit
    /// speed `vb`.
    fn half_lengths(&self, i: usize, va: f64, vb: f64) -> (f64, f64) {
        let ha = if i > 0 {
            self.corner[i - 1].half_length(va)
        } else {
            0.0
        };
        let hb = if i + 1 < self.nseg {
            self.corner[i].half_length(vb)
        } else {
            0.0
        };
        (ha, hb)
    }

    /// Where the incoming segment's line piece ends before corner `c` turning as `turn`:
    /// distance before the corner, speed and acceleration along the segment.
    fn tail(&self, c: usize, turn: &Turn) -> [f64; 3] {
        match turn {
            Turn::Stop => REST,
            Turn::Blend(v) => [self.corner[c].half_length(*v), *v, 0.0],
            Turn::Overlap(r) => r.tail(),
            Turn::Accel(b) => b.tail(),
        }
    }

    /// Where the outgoing segment's line piece starts after corner `c`: distance after the
    /// corner, speed and acceleration along the segment.
    fn head(&self, c: usize, turn: &Turn) -> [f64; 3] {
        match turn {
            Turn::Stop => REST,
            Turn::Blend(v) => [self.corner[c].half_length(*v), *v, 0.0],
            Turn::Overlap(r) => r.head(),
            Turn::Accel(b) => b.head(),
        }
    }

    /// Duration of the corner piece.
    fn window(&self, c: usize, turn: &Turn) -> f64 {
        match turn {
            Turn::Stop => 0.0,
            Turn::Blend(v) => self.corner[c].blend_time(*v),
            Turn::Overlap(r) => r.window,
            Turn::Accel(b) => b.window(),
        }
    }

    /// The scalar limits of segment `i`'s line piece: the full limits when it starts or ends
    /// at rest (it is braked along its segment, or run on to a line piece where a stop along
    /// it fits, which needs no reserve), else with the reserve.
    fn limits(&self, i: usize, from: &[f64; 3], to: &[f64; 3]) -> [f64; 3] {
        if *to == REST || *from == REST {
            self.slim_full[i]
        } else {
            self.slim[i]
        }
    }

    /// Whether segment `i` leaves room between its blends for a monotone speed change from
    /// `va` to `vb`, whose shortest distance is `(va + vb)/2 · T_transfer`.
    fn long_enough(&self, i: usize, va: f64, vb: f64) -> bool {
        let (ha, hb) = self.half_lengths(i, va, vb);
        let (from, to) = ([ha, va, 0.0], [hb, vb, 0.0]);
        self.room(i, &from, &to)
    }

    /// The same for line-piece ends `from` and `to` at zero acceleration; with an
    /// acceleration at either end, only whether any length is left.
    fn room(&self, i: usize, from: &[f64; 3], to: &[f64; 3]) -> bool {
        if from[2] != 0.0 || to[2] != 0.0 {
            return from[0] + to[0] < self.len[i];
        }
        let [_, amax, jmax] = self.limits(i, from, to);
        let need = min_distance(from[1], to[1], amax, jmax) * (1.0 + 1e-9) + from[0] + to[0];
        need <= self.len[i] * (1.0 - 1e-12)
    }

    /// The line piece of segment `i` from the end state `from` of the corner before it (its
    /// distance after that corner, speed, acceleration) to the state `to` before the next,
    /// or `None` when the segment has no room for it (it would leave the segment).
    fn line(
        &self,
        i: usize,
        from: &[f64; 3],
        to: &[f64; 3],
        one: &mut Trajectory,
    ) -> Result<Option<Profile>, OtgError> {
        if !self.room(i, from, to) {
            return Ok(None);
        }
        let len = self.len[i];
        let rem = len - from[0] - to[0];
        let prof = match line_profile(rem, from, to, self.limits(i, from, to), one) {
            Ok(p) => p,
            // An overlap corner's end state may not be reachable at all: no such line piece.
            Err(_) if from[2] != 0.0 || to[2] != 0.0 => return Ok(None),
            Err(e) => return Err(e),
        };
        let (lo, hi) = prof.position_range();
        let tol = 1e-9 * len.max(1e-3);
        Ok((lo >= -tol && hi <= rem + tol).then_some(prof))
    }

    /// A lower bound of [`Self::line_time`]: the quickest motion over the same distance
    /// between the same speeds with the acceleration limited but the jerk not (any
    /// jerk-limited profile is one of those), shrunk by 1e-9 against rounding. Zero where
    /// the speed change does not fit (the line piece is then checked in full).
    fn line_lower_bound(&self, i: usize, from: &[f64; 3], to: &[f64; 3]) -> f64 {
        let rem = self.len[i] - from[0] - to[0];
        let [vmax, amax, _] = self.limits(i, from, to);
        let (va, vb) = (from[1], to[1]);
        if rem <= 0.0 || amax <= 0.0 || !amax.is_finite() {
            return 0.0;
        }
        let peak = (amax * rem + 0.5 * (va * va + vb * vb)).sqrt();
        if peak < va.max(vb) {
            return 0.0;
        }
        let t = if peak <= vmax {
            (2.0 * peak - va - vb) / amax
        } else {
            let ramps = (2.0 * vmax * vmax - va * va - vb * vb) / (2.0 * amax);
            (2.0 * vmax - va - vb) / amax + (rem - ramps) / vmax
        };
        t.max(0.0) * (1.0 - 1e-9)
    }

    /// Duration of segment `i`'s line piece, infinite when infeasible.
    fn line_time(
        &self,
        i: usize,
        from: &[f64; 3],
        to: &[f64; 3],
        one: &mut Trajectory,
    ) -> Result<f64, OtgError> {
        Ok(self
            .line(i, from, to, one)?
            .map_or(f64::INFINITY, |p| p.duration()))
    }

    /// Sets `turn` to the candidates `cand` (per corner; duplicates are skipped) with the
    /// shortest total duration (line pieces plus corner pieces): dynamic programming over
    /// the corners, one state per candidate. Rest at every corner is always feasible, so a
    /// choice always exists. Returns its total duration (the same sum, in the same order, as
    /// the pieces built from it).
    fn choose(
        &self,
        cand: &[[Turn; CANDIDATES]; MAX_WAYPOINTS],
        turn: &mut [Turn; MAX_WAYPOINTS],
        one: &mut Trajectory,
    ) -> Result<f64, OtgError> {
        let corners = self.nseg.saturating_sub(1);
        if corners == 0 {
            return Ok(f64::NAN);
        }
        let mut best = [[f64::INFINITY; CANDIDATES]; MAX_WAYPOINTS];
        let mut from = [[0u8; CANDIDATES]; MAX_WAYPOINTS];
        for c in 0..corners {
            for m in 0..CANDIDATES {
                let v = &cand[c][m];
                if cand[c][..m].contains(v) {
                    continue;
                }
                let tail = self.tail(c, v);
                let window = self.window(c, v);
                if c == 0 {
                    best[0][m] = self.line_time(0, &REST, &tail, one)? + window;
                    continue;
                }
                // The best predecessor so far first, so that the lower bound prunes most
                // of the others; ties go to the lowest index, as in plain order.
                let first = (0..CANDIDATES)
                    .min_by(|&a, &b| best[c - 1][a].total_cmp(&best[c - 1][b]))
                    .unwrap_or(0);
                for p in core::iter::once(first).chain((0..CANDIDATES).filter(|&p| p != first)) {
                    let prev = best[c - 1][p];
                    if !prev.is_finite() {
                        continue;
                    }
                    let head = self.head(c - 1, &cand[c - 1][p]);
                    let better =
                        |t: f64| t < best[c][m] || (t == best[c][m] && p < from[c][m] as usize);
                    if !better(prev + self.line_lower_bound(c, &head, &tail) + window) {
                        continue;
                    }
                    let total = prev + self.line_time(c, &head, &tail, one)? + window;
                    if better(total) {
                        best[c][m] = total;
                        from[c][m] = p as u8;
                    }
                }
            }
        }
        let last = corners - 1;
        // Rest at every corner (candidate BLENDS − 1) is feasible, so `pick` is always set.
        let (mut pick, mut total) = (BLENDS - 1, f64::INFINITY);
        for m in 0..CANDIDATES {
            if best[last][m].is_finite() {
                let head = self.head(last, &cand[last][m]);
                let t = best[last][m] + self.line_time(self.nseg - 1, &head, &REST, one)?;
                if t < total {
                    (pick, total) = (m, t);
                }
            }
        }
        for c in (0..corners).rev() {
            turn[c] = cand[c][pick];
            pick = from[c][pick] as usize;
        }
        Ok(total)
    }
}

fn invalid(index: usize, joint: usize, field: Field, value: f64) -> OtgError {
    OtgError::InvalidPath {
        index,
        joint,
        field,
        value,
    }
}

/// Validates a waypoint input.
pub fn validate_waypoints(input: &WaypointInput) -> Result<(), OtgError> {
    if input.dofs == 0 || input.dofs > MAX_DOFS {
        return Err(OtgError::DofsOutOfRange {
            dofs: input.dofs,
            max: MAX_DOFS,
        });
    }
    if input.count > MAX_WAYPOINTS {
        return Err(OtgError::TooManyWaypoints {
            count: input.count,
            max: MAX_WAYPOINTS,
        });
    }
    if input.count == 0 {
        return Err(invalid(0, 0, Field::Waypoint, 0.0));
    }
    for (i, w) in input.waypoints[..input.count].iter().enumerate() {
        for (k, &x) in w[..input.dofs].iter().enumerate() {
            if !x.is_finite() {
                return Err(invalid(i, k, Field::Waypoint, x));
            }
        }
    }
    let l = &input.limits;
    for k in 0..input.dofs {
        for (f, x) in [
            (Field::MaxVelocity, l.max_velocity[k]),
            (Field::MaxAcceleration, l.max_acceleration[k]),
            (Field::MaxJerk, l.max_jerk[k]),
        ] {
            if !x.is_finite() {
                return Err(OtgError::NotFinite {
                    joint: k,
                    field: f,
                    value: x,
                });
            }
            if x <= 0.0 {
                return Err(OtgError::NonPositiveLimit {
                    joint: k,
                    field: f,
                    value: x,
                });
            }
        }
        let w = input.weights[k];
        if !(w.is_finite() && w >= 0.0) {
            return Err(invalid(0, k, Field::Tolerance, w));
        }
    }
    if !(input.delta.is_finite() && input.delta >= 0.0) {
        return Err(invalid(0, 0, Field::Tolerance, input.delta));
    }
    if !(input.brake_reserve.is_finite() && (0.01..=0.9).contains(&input.brake_reserve)) {
        return Err(invalid(0, 0, Field::Tolerance, input.brake_reserve));
    }
    Ok(())
}

/// How far an interior waypoint's corner is moved outward: along the outward bisector of
/// the corner in the weighted norm, so far that the two segments' ends there move
/// [`MOVE`]·δ away from the planner's lines (the corner itself by that over cos(θ/2), at
/// most [`MOVE_CAP`]·δ, so a stop on it stays inside the corridor), at most a tenth of the
/// shorter segment, and not at all where the turn is slight or nearly a reversal.
///
/// Why: a corner piece cuts the inside of its corner, so on its own it uses only the inner
/// half of the corridor. Moved outward, the segments next to the corner run inside the
/// corridor's outer half and the corner piece, measured against the planner's segments at
/// the waypoint ([`CornerGeometry`]), may cut deeper. A line piece on a moved segment is
/// within the larger of its ends' moves of the planner's segment (the distance between two
/// segments is convex along them).
fn moved(input: &WaypointInput, a: &Joints, w: &Joints, b: &Joints) -> Joints {
    let dofs = input.dofs;
    let (e1, l1) = direction(dofs, a, w);
    let (e2, l2) = direction(dofs, w, b);
    let (n1, n2) = (weighted_norm(input, &e1), weighted_norm(input, &e2));
    let mut out = [0.0; MAX_DOFS];
    let cos: f64 = (0..dofs).map(|k| e1[k] * e2[k]).sum();
    if n1 <= 0.0 || n2 <= 0.0 || !(MOVE_MIN_COS..=MOVE_MAX_COS).contains(&cos) {
        return out;
    }
    for k in 0..dofs {
        out[k] = e1[k] / n1 - e2[k] / n2;
    }
    let (wn, n) = (
        weighted_norm(input, &out),
        (0..dofs).map(|k| out[k] * out[k]).sum::<f64>().sqrt(),
    );
    if wn <= 0.0 {
        return [0.0; MAX_DOFS];
    }
    // |ê1 − ê2| = 2 sin(θ/2) for the turn θ in the weighted norm; moving the corner by
    // MOVE·δ/cos(θ/2) moves both segments' ends MOVE·δ away from the planner's lines.
    let half_cos = (1.0 - 0.25 * wn * wn).max(0.0).sqrt();
    let s = (MOVE * input.delta / half_cos.max(1e-9)).min(MOVE_CAP * input.delta);
    let scale = (s / wn).min(0.1 * l1.min(l2) / n);
    for x in out[..dofs].iter_mut() {
        *x *= scale;
    }
    out
}

/// The weighted norm `sqrt(Σ (w_k x_k)²)` of the corridor.
fn weighted_norm(input: &WaypointInput, x: &Joints) -> f64 {
    (0..input.dofs)
        .map(|k| (input.weights[k] * x[k]).powi(2))
        .sum::<f64>()
        .sqrt()
}

/// The indices of the distinct consecutive waypoints (zero-length segments carry no
/// direction) and their number.
fn distinct(input: &WaypointInput) -> ([usize; MAX_WAYPOINTS], usize) {
    let mut pts = [0usize; MAX_WAYPOINTS];
    let mut np = 0;
    for i in 0..input.count {
        if np == 0
            || direction(
                input.dofs,
                &input.waypoints[pts[np - 1]],
                &input.waypoints[i],
            )
            .1 > 0.0
        {
            pts[np] = i;
            np += 1;
        }
    }
    (pts, np)
}

/// The 1-D time-optimal profile over the distance `rem` from the end state `from` (speed,
/// acceleration at indices 1, 2) to `to` under the scalar limits `lim`.
fn line_profile(
    rem: f64,
    from: &[f64; 3],
    to: &[f64; 3],
    lim: [f64; 3],
    one: &mut Trajectory,
) -> Result<Profile, OtgError> {
    let mut inp = Input {
        dofs: 1,
        ..Input::default()
    };
    inp.current.velocity[0] = from[1];
    inp.current.acceleration[0] = from[2];
    inp.target.position[0] = rem;
    inp.target.velocity[0] = to[1];
    inp.target.acceleration[0] = to[2];
    inp.limits.max_velocity[0] = lim[0];
    inp.limits.max_acceleration[0] = lim[1];
    inp.limits.max_jerk[0] = lim[2];
    calculate(&inp, one)?;
    Ok(*one.profile(0))
}

/// Unit direction and length of `b − a` over the first `dofs` joints.
fn direction(dofs: usize, a: &Joints, b: &Joints) -> (Joints, f64) {
    let mut e = [0.0; MAX_DOFS];
    let mut len2 = 0.0;
    for k in 0..dofs {
        e[k] = b[k] - a[k];
        len2 += e[k] * e[k];
    }
    let len = len2.sqrt();
    if len > 0.0 {
        for x in e[..dofs].iter_mut() {
            *x /= len;
        }
    }
    (e, len)
}

/// The shape of an overlap-corner candidate.
#[derive(Clone, Copy, PartialEq)]
enum Shape {
    /// Both ramps over one window.
    Ramp,
    /// The outgoing ramp, then the incoming one, each as short as its segment's scalar jerk
    /// limit allows.
    Staggered,
    /// Staggered, with the incoming deceleration at the fraction of its segment's scalar
    /// limit and the outgoing acceleration as large as every joint allows while both hold
    /// (up to its own segment's limit). Where the outgoing direction has room on the joints
    /// that limit the incoming one, this keeps the deceleration at the line's and turns
    /// harder than the proportional [`Shape::Staggered`], as the reference optimum's corners
    /// do (with [`Shape::Trail`]: median 0.788 → 0.772, max 0.855 → 0.842, docs/otg.md).
    Lead,
    /// The same with the roles swapped.
    Trail,
    /// A boosted corner ([`OverlapCorner::boosted`]) between lines at the fraction of their
    /// scalar limits, its middle state at the largest multiple (up to [`BOOST_CAP`]) of
    /// (w_in·a_in, w_out·a_out) that every joint allows: above both lines' values on a
    /// shallow turn, below them on a sharp one.
    Boost(f64, f64),
    /// The same with weights 1, halfway from the lines' values to that multiple.
    BoostHalf,
    /// Boosted with the outgoing (incoming) peak at its line's value and the other as large
    /// as every joint allows (up to [`BOOST_CAP`] times its line's).
    BoostIn,
    BoostOut,
}

/// The overlap corner of shape `shape` at corner `c` (between segments `c` and `c + 1`)
/// whose accelerations are the fraction `f` of the segments' scalar accelerations (with the
/// braking reserve; for a staggered corner, of the largest pair whose sum fits every
/// joint; for a leading or trailing one, only the incoming or the outgoing one is, and the
/// other is the largest that fits beside it), or `None` when it breaks a limit, leaves the
/// corridor or takes more than half of either segment.
///
/// A ramp corner's window lasts as long as the joint with the largest jerk demand
/// `|a_in·e1_k + a_out·e2_k|` needs at the reserve's jerk limit, and at least as long as each
/// ramp alone needs at its segment's scalar jerk limit (near an exact reversal the two
/// cancel).
fn overlap_corner(
    input: &WaypointInput,
    dir: &[Joints; MAX_WAYPOINTS],
    slim: &[[f64; 3]; MAX_WAYPOINTS],
    geom: &CornerGeometry,
    c: usize,
    shape: Shape,
    f: f64,
) -> Option<OverlapCorner> {
    let alpha = 1.0 - input.brake_reserve;
    let l = &input.limits;
    let (e1, e2) = (&dir[c], &dir[c + 1]);
    let (lin, lout) = (&slim[c], &slim[c + 1]);
    let r = match shape {
        Shape::Ramp => {
            let (a_in, a_out) = (f * lin[1], f * lout[1]);
            let mut t = (a_in / lin[2]).max(a_out / lout[2]);
            for k in 0..input.dofs {
                t = t.max((a_in * e1[k] + a_out * e2[k]).abs() / (alpha * l.max_jerk[k]));
            }
            OverlapCorner::ramp(a_in, a_out, t)
        }
        Shape::Staggered => {
            // When the outgoing ramp ends both accelerations are at full size: on the
            // joints that reverse they add.
            let share = box_scale(input, e1, e2, lin[1], lout[1], 1.0);
            let (a_in, a_out) = (f * share * lin[1], f * share * lout[1]);
            OverlapCorner::staggered(a_in, a_out, a_in / lin[2], a_out / lout[2])
        }
        Shape::Lead | Shape::Trail => {
            // One motion at the fraction of its scalar limit, the other as large as every
            // joint allows while both hold.
            let free = if shape == Shape::Lead {
                box_free(input, f * lin[1], e1, e2, lout[1])
            } else {
                box_free(input, f * lout[1], e2, e1, lin[1])
            };
            if free.is_nan() || free <= 0.0 {
                return None;
            }
            let (a_in, a_out) = if shape == Shape::Lead {
                (f * lin[1], free)
            } else {
                (free, f * lout[1])
            };
            OverlapCorner::staggered(a_in, a_out, a_in / lin[2], a_out / lout[2])
        }
        Shape::Boost(..) | Shape::BoostHalf | Shape::BoostIn | Shape::BoostOut => {
            // The lines at the fraction of their scalar limits, the window's middle state
            // on the joint box.
            let (a_in, a_out) = (f * lin[1], f * lout[1]);
            let peaks = match shape {
                Shape::Boost(w_in, w_out) => {
                    let (x, y) = (w_in * a_in, w_out * a_out);
                    let s = box_scale(input, e1, e2, x, y, BOOST_CAP);
                    [s * x, s * y]
                }
                Shape::BoostHalf => {
                    let s = 0.5 * (1.0 + box_scale(input, e1, e2, a_in, a_out, BOOST_CAP));
                    [s * a_in, s * a_out]
                }
                Shape::BoostIn => [box_free(input, a_out, e2, e1, BOOST_CAP * a_in), a_out],
                _ => [a_in, box_free(input, a_in, e1, e2, BOOST_CAP * a_out)],
            };
            let [px, py] = peaks;
            // Each phase's jerk on joint k is its change of acceleration over the phase:
            // the phase lasts as long as the joint with the largest change needs.
            let (mut t1, mut t2) = (0.0f64, 0.0f64);
            for k in 0..input.dofs {
                let jl = alpha * l.max_jerk[k];
                t1 = t1.max((py * e2[k] - (px - a_in) * e1[k]).abs() / jl);
                t2 = t2.max((px * e1[k] - (py - a_out) * e2[k]).abs() / jl);
            }
            let positive = px > 0.0 && py > 0.0 && t1 > 0.0 && t2 > 0.0;
            if !positive {
                return None;
            }
            OverlapCorner::boosted(a_in, a_out, peaks, t1, t2)
        }
    };
    two_motion_fits(input, e1, e2, lin, lout, geom, &r).then_some(r)
}

/// The largest s in [0, `cap`] with `|s·(a_out·e2_k − a_in·e1_k)| ≤ (1 − reserve)·amax_k` on
/// every joint: how far the accelerations `a_in` (decelerating along e1) and `a_out` (along
/// e2) scale together when both are at full size.
fn box_scale(
    input: &WaypointInput,
    e1: &Joints,
    e2: &Joints,
    a_in: f64,
    a_out: f64,
    cap: f64,
) -> f64 {
    let alpha = 1.0 - input.brake_reserve;
    let mut s = cap;
    for k in 0..input.dofs {
        let sum = (a_out * e2[k] - a_in * e1[k]).abs();
        if sum > 0.0 {
            s = s.min(alpha * input.limits.max_acceleration[k] / sum);
        }
    }
    s
}

/// The largest x in [0, `cap`] with `|x·e_free_k − fixed·e_fixed_k| ≤ (1 − reserve)·amax_k` on
/// every joint: one motion's acceleration beside the other's `fixed` one (with `fixed` within
/// its own line's limits zero fits, so only the upper end of that interval binds).
fn box_free(input: &WaypointInput, fixed: f64, e_fixed: &Joints, e_free: &Joints, cap: f64) -> f64 {
    let alpha = 1.0 - input.brake_reserve;
    let mut free = cap;
    for k in 0..input.dofs {
        let (c, a, d) = (
            fixed * e_fixed[k],
            alpha * input.limits.max_acceleration[k],
            e_free[k],
        );
        if d > 0.0 {
            free = free.min((c + a) / d);
        } else if d < 0.0 {
            free = free.min((c - a) / d);
        }
    }
    free
}

/// Whether the two-motion corner `r` between unit directions `e1`, `e2` (scalar limits
/// `lin`, `lout`, with the reserve) keeps every joint within its limits, stays in the
/// corridor and takes at most half of either segment, and whether its line pieces can end
/// and start in its window's states.
fn two_motion_fits(
    input: &WaypointInput,
    e1: &Joints,
    e2: &Joints,
    lin: &[f64; 3],
    lout: &[f64; 3],
    geom: &CornerGeometry,
    r: &impl TwoMotion,
) -> bool {
    let alpha = 1.0 - input.brake_reserve;
    let l = &input.limits;
    // A line piece can only end (start) in the window's state if the speed it had before
    // (will have after) the acceleration ramp stays within its limit: v + a²/(2j) ≤ vmax.
    let reachable = |end: [f64; 3], l: &[f64; 3]| end[1] + end[2] * end[2] / (2.0 * l[2]) <= l[0];
    let within = |k: usize| {
        let [v, a, j] = r.joint_peaks(e1[k], e2[k]);
        let tol = 1.0 + 1e-12;
        v <= l.max_velocity[k]
            && a <= alpha * l.max_acceleration[k] * tol
            && j <= alpha * l.max_jerk[k] * tol
    };
    let (tail, head) = (r.tail(), r.head());
    r.window().is_finite()
        && r.window() > 0.0
        && reachable(tail, lin)
        && reachable(head, lout)
        && tail[0] >= 0.0
        && head[0] >= 0.0
        && tail[0] <= 0.5 * geom.len_in
        && head[0] <= 0.5 * geom.len_out
        && (0..input.dofs).all(within)
        && r.deviation_bound(geom) <= input.delta
}

/// The accelerating blend at corner `c` entered at speed `v0` with path acceleration `a`,
/// with g' and g'' as large as every joint allows ([`AccelBlend`]), or `None` when it does
/// not fit ([`two_motion_fits`]).
fn accel_blend(
    input: &WaypointInput,
    dir: &[Joints; MAX_WAYPOINTS],
    slim: &[[f64; 3]; MAX_WAYPOINTS],
    geom: &CornerGeometry,
    c: usize,
    v0: f64,
    a: f64,
) -> Option<AccelBlend> {
    let alpha = 1.0 - input.brake_reserve;
    let l = &input.limits;
    let (e1, e2) = (&dir[c], &dir[c + 1]);
    let (mut g_acc, mut g_jerk) = (f64::INFINITY, f64::INFINITY);
    for k in 0..input.dofs {
        let de = e2[k] - e1[k];
        if de != 0.0 {
            // a·e1_k + g'·Δe_k within ±amax_k at the peak of g'.
            g_acc = g_acc.min((alpha * l.max_acceleration[k] - de.signum() * a * e1[k]) / de.abs());
            g_jerk = g_jerk.min(alpha * l.max_jerk[k] / de.abs());
        }
    }
    let b = AccelBlend::new(v0, a, g_acc, g_jerk)?;
    two_motion_fits(input, e1, e2, &slim[c], &slim[c + 1], geom, &b).then_some(b)
}

/// The largest fraction in [0, 1] for which `fits` holds: 1, or the bisection's lower end
/// (0 when none fits).
fn largest_fraction(fits: impl Fn(f64) -> bool) -> f64 {
    if fits(1.0) {
        return 1.0;
    }
    bisect(0.0, 1.0, OVERLAP_BISECTIONS, fits)
}

/// The lower end after `steps` bisections of `[lo, hi]`, where `fits(lo)` is taken to hold
/// and `fits(hi)` not.
fn bisect(mut lo: f64, mut hi: f64, steps: usize, fits: impl Fn(f64) -> bool) -> f64 {
    for _ in 0..steps {
        let mid = 0.5 * (lo + hi);
        if fits(mid) {
            lo = mid;
        } else {
            hi = mid;
        }
    }
    lo
}

/// The largest speed in (0, `vcap`] for which `fits` holds, when one of [`ACCEL_SCAN`]
/// equally spaced speeds from the top does: then refined by bisection toward the next one
/// above.
fn largest_speed(vcap: f64, fits: impl Fn(f64) -> bool) -> Option<f64> {
    if !(vcap.is_finite() && vcap > 0.0) {
        return None;
    }
    let step = vcap / ACCEL_SCAN as f64;
    let k = (1..=ACCEL_SCAN).rev().find(|&k| fits(k as f64 * step))?;
    let lo = k as f64 * step;
    if k == ACCEL_SCAN {
        return Some(lo);
    }
    let hi = ((k + 1) as f64 * step).min(vcap);
    Some(bisect(lo, hi, OVERLAP_BISECTIONS / 2, fits))
}

/// Adds to `out` the per-joint peaks of |v|, |a|, |j| of overlap-corner phase `p` over its
/// times `[ta, tb]`: both of its motions have constant jerk ([`cubic_peaks`]).
fn phase_peaks(p: &Piece, dofs: usize, ta: f64, tb: f64, out: &mut [Joints; 3]) {
    let (s, s2) = (p.profile.at(ta), p.start2.advance(p.jerk2, ta));
    let j1 = p.profile.jerk_at(0.0);
    for k in 0..dofs {
        let (d, d2) = (p.dir[k], p.dir2[k]);
        let pk = cubic_peaks(
            p.lin[k] + s.v * d + s2.v * d2,
            s.a * d + s2.a * d2,
            j1 * d + p.jerk2 * d2,
            tb - ta,
        );
        for m in 0..3 {
            out[m][k] = out[m][k].max(pk[m]);
        }
    }
}

impl WaypointTrajectory {
    /// Plans the trajectory through `input`'s waypoints into `out`.
    ///
    /// # Returns
    /// `Ok(())`, or an [`OtgError`] for invalid input (or [`OtgError::Internal`] if a line
    /// piece could not be built, which the tests cover never happening).
    ///
    /// # Performance
    /// No allocation. Not for the real-time tick: about 75 ms for 40 waypoints
    /// (docs/otg.md has the measured figure).
    pub fn plan(input: &WaypointInput, out: &mut WaypointTrajectory) -> Result<(), OtgError> {
        validate_waypoints(input)?;
        // Moved corners help where the corridor binds the corner pieces and cost length
        // where it does not (a wide corridor, or corners that stop), so the quicker of the
        // two choices is built: the one with the corners in place is never slower than
        // stopping at every waypoint.
        let still = Self::plan_corners(input, false, false, out)?;
        if out.corners == 0 {
            return Self::plan_corners(input, false, true, out).map(|_| ());
        }
        let moved = Self::plan_corners(input, true, true, out)?;
        if moved >= still {
            Self::plan_corners(input, false, true, out)?;
        }
        Ok(())
    }

    /// [`Self::plan`] with the interior corners moved outward ([`moved`]) or not.
    /// Returns the duration of the turns it chose (NaN without corners). Without `build` it
    /// only chooses them, and `out` is left unfinished.
    fn plan_corners(
        input: &WaypointInput,
        move_corners: bool,
        build: bool,
        out: &mut WaypointTrajectory,
    ) -> Result<f64, OtgError> {
        let dofs = input.dofs;
        let alpha = 1.0 - input.brake_reserve;
        let (pts, np) = distinct(input);
        out.dofs = dofs;
        out.n = 0;
        out.duration = 0.0;
        out.max_deviation = 0.0;
        out.peak = [[0.0; MAX_DOFS]; 3];
        out.scaled_peak = [[0.0; MAX_DOFS]; 3];
        out.rests[0] = 0.0;
        out.nrests = 1;
        out.limits = input.limits;
        out.corners = np.saturating_sub(2);
        out.stops = 0;
        out.end = input.waypoints[input.count - 1];
        let nseg = np - 1;
        // The corner points: the waypoints, the interior ones moved outward (see `moved`).
        let mut at = [[0.0; MAX_DOFS]; MAX_WAYPOINTS];
        for i in 0..np {
            at[i] = input.waypoints[pts[i]];
            if move_corners && i > 0 && i + 1 < np {
                let [a, w, b] = [pts[i - 1], pts[i], pts[i + 1]].map(|j| &input.waypoints[j]);
                let shift = moved(input, a, w, b);
                for k in 0..dofs {
                    at[i][k] += shift[k];
                }
                out.max_deviation = out.max_deviation.max(weighted_norm(input, &shift));
            }
        }
        // Segment directions, lengths and scalar limits.
        let mut dir = [[0.0; MAX_DOFS]; MAX_WAYPOINTS];
        let mut len = [0.0; MAX_WAYPOINTS];
        let mut slim = [[0.0; 3]; MAX_WAYPOINTS];
        let mut slim_full = [[0.0; 3]; MAX_WAYPOINTS];
        for i in 0..nseg {
            let (e, l) = direction(dofs, &at[i], &at[i + 1]);
            dir[i] = e;
            len[i] = l;
            slim[i] = scalar_limits(dofs, &e, &input.limits, alpha);
            slim_full[i] = scalar_limits(dofs, &e, &input.limits, 1.0);
        }
        // Corner c sits between segment c and c + 1 (waypoint pts[c + 1]).
        let mut corner = [Corner::default(); MAX_WAYPOINTS];
        let mut speed = [0.0; MAX_WAYPOINTS];
        for c in 0..out.corners {
            let (e1, e2) = (&dir[c], &dir[c + 1]);
            let mut a0 = f64::INFINITY;
            let mut j0 = f64::INFINITY;
            for k in 0..dofs {
                let de = (e2[k] - e1[k]).abs();
                if de > 0.0 {
                    a0 = a0.min(alpha * input.limits.max_acceleration[k] / de);
                    j0 = j0.min(alpha * input.limits.max_jerk[k] / de);
                }
            }
            // Measured against the planner's segments at the waypoint, not the moved ones.
            let [a, w, b] = [pts[c], pts[c + 1], pts[c + 2]].map(|j| &input.waypoints[j]);
            let (mut shift, mut r_in, mut r_out) =
                ([0.0; MAX_DOFS], [0.0; MAX_DOFS], [0.0; MAX_DOFS]);
            for k in 0..dofs {
                shift[k] = at[c + 1][k] - w[k];
                r_in[k] = a[k] - w[k];
                r_out[k] = b[k] - w[k];
            }
            let cr = Corner {
                a0,
                j0,
                geom: CornerGeometry::new(
                    &input.weights[..dofs],
                    &e1[..dofs],
                    &e2[..dofs],
                    len[c],
                    len[c + 1],
                    &shift[..dofs],
                    &r_in[..dofs],
                    &r_out[..dofs],
                ),
                vcap: slim[c][0].min(slim[c + 1][0]),
            };
            corner[c] = cr;
            // The blend may use at most half of each adjacent segment.
            let fits = |v: f64| {
                let h = cr.half_length(v);
                h <= 0.5 * len[c] && h <= 0.5 * len[c + 1]
            };
            let ok = |v: f64| fits(v) && cr.deviation(v) <= input.delta;
            speed[c] = if ok(cr.vcap) {
                cr.vcap
            } else {
                bisect(0.0, cr.vcap, SPEED_BISECTIONS, ok)
            };
        }
        let vmax_corner = speed;
        let mut one = Trajectory::default();
        let chain = ChainInput {
            nseg,
            len: &len,
            slim: &slim,
            slim_full: &slim_full,
            corner: &corner,
        };
        // First, a feasible choice close to the largest speeds: make every segment long
        // enough for its line piece, and re-check the deviation of the final speeds (the
        // bisection's monotonicity is not relied on).
        loop {
            let mut changed = false;
            for pass in 0..=SHRINK_PASSES {
                changed = false;
                for i in 0..nseg {
                    let va = if i > 0 { speed[i - 1] } else { 0.0 };
                    let vb = if i + 1 < nseg { speed[i] } else { 0.0 };
                    if chain.long_enough(i, va, vb) {
                        continue;
                    }
                    changed = true;
                    let last = pass == SHRINK_PASSES;
                    if i > 0 && va >= vb {
                        speed[i - 1] = if last { 0.0 } else { va * SHRINK };
                    }
                    if i + 1 < nseg && vb >= va {
                        speed[i] = if last { 0.0 } else { vb * SHRINK };
                    }
                }
                if !changed {
                    break;
                }
            }
            let mut bad = changed;
            for c in 0..out.corners {
                if speed[c] > 0.0 && corner[c].deviation(speed[c]) > input.delta {
                    speed[c] = 0.0;
                    bad = true;
                }
            }
            if !bad {
                break;
            }
        }
        // Choose every corner's turn among candidates (blends at fractions of its largest
        // speed, rest, ramp corners) to minimize the total duration: a shortest path over the
        // chain of corners.
        let mut cand = [[Turn::Stop; CANDIDATES]; MAX_WAYPOINTS];
        for c in 0..out.corners {
            cand[c][0] = Turn::blend(speed[c]);
            for (m, f) in FRACTIONS.iter().enumerate() {
                let v = f * vmax_corner[c];
                if v > 0.0 && corner[c].deviation(v) <= input.delta {
                    cand[c][m + 1] = Turn::Blend(v);
                }
            }
            let mut top = (None, 0.0);
            for (m, &(shape, f)) in OVERLAPS.iter().enumerate() {
                let ov = |f: f64| overlap_corner(input, &dir, &slim, &corner[c].geom, c, shape, f);
                if top.0 != Some(shape) {
                    top = (Some(shape), largest_fraction(|f| ov(f).is_some()));
                }
                cand[c][BLENDS + m] = ov(f * top.1).map_or(Turn::Stop, Turn::Overlap);
            }
            let a_lim = slim[c][1].min(slim[c + 1][1]);
            for (m, f) in ACCELS.iter().enumerate() {
                let ab = |v: f64| accel_blend(input, &dir, &slim, &corner[c].geom, c, v, f * a_lim);
                cand[c][BLENDS + NOVERLAPS + m] =
                    largest_speed(corner[c].vcap, |v| ab(v).is_some())
                        .and_then(ab)
                        .map_or(Turn::Stop, Turn::Accel);
            }
        }
        let mut turn = [Turn::Stop; MAX_WAYPOINTS];
        let total = chain.choose(&cand, &mut turn, &mut one)?;
        if !build {
            return Ok(total);
        }
        // Build the pieces.
        let mut t = 0.0;
        for i in 0..nseg {
            let from = if i > 0 {
                chain.head(i - 1, &turn[i - 1])
            } else {
                REST
            };
            let to = if i + 1 < nseg {
                chain.tail(i, &turn[i])
            } else {
                REST
            };
            let e = dir[i];
            let mut start = at[i];
            for k in 0..dofs {
                start[k] += from[0] * e[k];
            }
            // The chosen turns were feasible when they were chosen: the same calculation.
            let prof = chain
                .line(i, &from, &to, &mut one)?
                .ok_or(OtgError::Internal {
                    joint: i,
                    what: "line piece leaves its segment",
                })?;
            let full = from == REST && to == REST;
            let lands = to == REST;
            let departs = from == REST && !lands;
            let pk = prof.peaks();
            for k in 0..dofs {
                for m in 0..3 {
                    let x = pk[m] * e[k].abs();
                    out.peak[m][k] = out.peak[m][k].max(x);
                    if !lands && !departs {
                        out.scaled_peak[m][k] = out.scaled_peak[m][k].max(x);
                    }
                }
            }
            out.push(Piece {
                t0: t,
                start,
                dir: e,
                profile: prof,
                full,
                lands,
                departs,
                scalar: chain.limits(i, &from, &to),
                stop: slim_full[i],
                back: from[0],
                reach: len[i] - from[0],
                ..Piece::default()
            })?;
            t += prof.duration();
            if to == REST && out.nrests < MAX_WAYPOINTS {
                out.rests[out.nrests] = t;
                out.nrests += 1;
            }
            if i + 1 >= nseg {
                continue;
            }
            let corner_at = at[i + 1];
            out.corner_speeds[i] = to[1];
            let piece = match turn[i] {
                Turn::Blend(v) if corner[i].a0.is_finite() => {
                    let phi = corner[i].phi(v);
                    let mut bstart = corner_at;
                    let mut lin = [0.0; MAX_DOFS];
                    let mut d = [0.0; MAX_DOFS];
                    let pp = phi.peaks();
                    for k in 0..dofs {
                        bstart[k] -= to[0] * e[k];
                        lin[k] = v * e[k];
                        d[k] = v * (dir[i + 1][k] - e[k]);
                        let vk = lin[k].abs().max((lin[k] + d[k]).abs());
                        out.add_peaks(k, [vk, pp[1] * d[k].abs(), pp[2] * d[k].abs()]);
                    }
                    out.max_deviation = out.max_deviation.max(corner[i].deviation(v));
                    Piece {
                        t0: t,
                        start: bstart,
                        lin,
                        dir: d,
                        profile: phi,
                        ..Piece::default()
                    }
                }
                Turn::Overlap(r) => {
                    let geom = &corner[i].geom;
                    t = out.push_two_motion(&r, geom, &corner_at, &e, &dir[i + 1], to[0], t)?;
                    continue;
                }
                Turn::Accel(b) => {
                    let geom = &corner[i].geom;
                    t = out.push_two_motion(&b, geom, &corner_at, &e, &dir[i + 1], to[0], t)?;
                    continue;
                }
                // A stop, or a pass-through without a turn (no corner piece).
                _ => {
                    out.stops += 1;
                    continue;
                }
            };
            t += piece.profile.duration();
            out.push(piece)?;
        }
        out.duration = t;
        Ok(total)
    }

    /// Pushes two-motion corner `r` at `corner_at` (between unit directions `e1`, `e2`,
    /// its window starting `tail` before the corner, at path time `t`) as one piece per
    /// phase: the incoming motion (relative to where the window starts) on `e1`, the
    /// outgoing one (relative to the corner) on `e2`. Returns the path time after it.
    #[allow(clippy::too_many_arguments)]
    fn push_two_motion(
        &mut self,
        r: &impl TwoMotion,
        geom: &CornerGeometry,
        corner_at: &Joints,
        e1: &Joints,
        e2: &Joints,
        tail: f64,
        t: f64,
    ) -> Result<f64, OtgError> {
        let dofs = self.dofs;
        let (phases, np) = r.phases();
        for ph in &phases[..np] {
            let mut pstart = *corner_at;
            for k in 0..dofs {
                pstart[k] -= (tail - ph.inc.p) * e1[k];
            }
            let mut profile = Profile::new(Pva { p: 0.0, ..ph.inc });
            // One push into an empty profile cannot exhaust its capacity.
            let _ = profile.push(ph.inc_jerk, ph.dur);
            let piece = Piece {
                t0: t + ph.t0,
                start: pstart,
                dir: *e1,
                profile,
                second: true,
                dir2: *e2,
                start2: ph.out,
                jerk2: ph.out_jerk,
                ..Piece::default()
            };
            let mut pk = [[0.0; MAX_DOFS]; 3];
            phase_peaks(&piece, dofs, 0.0, ph.dur, &mut pk);
            for k in 0..dofs {
                self.add_peaks(k, [pk[0][k], pk[1][k], pk[2][k]]);
            }
            self.push(piece)?;
        }
        self.max_deviation = self.max_deviation.max(r.deviation_bound(geom));
        Ok(t + r.window())
    }

    /// Raises joint `k`'s peaks of |v|, |a|, |j| (whole path and time-scaled pieces) to `x`.
    fn add_peaks(&mut self, k: usize, x: [f64; 3]) {
        for m in 0..3 {
            self.peak[m][k] = self.peak[m][k].max(x[m]);
            self.scaled_peak[m][k] = self.scaled_peak[m][k].max(x[m]);
        }
    }

    fn push(&mut self, p: Piece) -> Result<(), OtgError> {
        if self.n >= self.pieces.len() {
            return Err(OtgError::Internal {
                joint: 0,
                what: "piece capacity",
            });
        }
        self.pieces[self.n] = p;
        self.n += 1;
        Ok(())
    }

    /// Index of the last piece starting at or before `t` (0 without pieces).
    pub(crate) fn locate(&self, t: f64) -> usize {
        let (mut lo, mut hi) = (0, self.n.max(1));
        while hi - lo > 1 {
            let mid = (lo + hi) / 2;
            if self.pieces[mid].t0 <= t {
                lo = mid;
            } else {
                hi = mid;
            }
        }
        lo
    }

    /// The landing line piece (one that ends at rest coming from a corner) that time-scaling
    /// from path time `t` would run into before the next rest point: the first line piece
    /// ending at rest that starts at or after `t` (at `t`: where a deferred brake time-scales
    /// from the end of a departing piece, and the corner between them takes no time), unless
    /// it is a full one (which starts on a rest point, where time-scaling ends anyway).
    pub(crate) fn landing_after(&self, t: f64) -> Option<usize> {
        // Every line piece that ends at rest ends on a rest point, where the next piece
        // starts (the pieces' start times and the rest points are the same running sums).
        let rest = self.rest_after(t);
        let mut j = self.locate(rest);
        if j > 0 && self.pieces[j].t0 >= rest {
            j -= 1;
        }
        let p = self.pieces.get(j).filter(|_| j < self.n)?;
        (p.lands && !p.full && p.t0 >= t).then_some(j)
    }

    /// Number of pieces.
    pub(crate) fn pieces(&self) -> usize {
        self.n
    }

    /// Piece `i` (clamped to the last).
    pub(crate) fn piece(&self, i: usize) -> &Piece {
        &self.pieces[i.min(self.n.max(1) - 1)]
    }

    /// The peaks `[V_k, A_k, J_k]` of the joint speed, acceleration and jerk magnitudes over
    /// the path times `[t0, t1]`: what time-scaling that stretch must leave room for.
    pub(crate) fn peaks_between(&self, t0: f64, t1: f64) -> [Joints; 3] {
        let mut out: [Joints; 3] = [[0.0; MAX_DOFS]; 3];
        for p in &self.pieces[self.locate(t0).min(self.n)..self.n] {
            if p.t0 > t1 {
                break;
            }
            let dur = p.profile.duration();
            let (ta, tb) = ((t0 - p.t0).clamp(0.0, dur), (t1 - p.t0).clamp(0.0, dur));
            if p.second {
                phase_peaks(p, self.dofs, ta, tb, &mut out);
                continue;
            }
            let [vlo, vhi, a, j] = p.profile.range(ta, tb);
            for k in 0..self.dofs {
                // The velocity lin + r'·dir is linear in r': its extremes are at r's.
                let v = (p.lin[k] + vlo * p.dir[k])
                    .abs()
                    .max((p.lin[k] + vhi * p.dir[k]).abs());
                let d = p.dir[k].abs();
                out[0][k] = out[0][k].max(v);
                out[1][k] = out[1][k].max(a * d);
                out[2][k] = out[2][k].max(j * d);
            }
        }
        out
    }

    /// The first path time after `t` at which the trajectory is at rest (its end at the
    /// latest).
    pub(crate) fn rest_after(&self, t: f64) -> f64 {
        let rests = &self.rests[..self.nrests];
        let i = rests.partition_point(|&r| r <= t);
        rests
            .get(i)
            .map_or(self.duration, |&r| r.min(self.duration))
    }

    /// True when the trajectory is at rest at path time `t` exactly.
    pub(crate) fn is_rest(&self, t: f64) -> bool {
        t >= self.duration || self.rests[..self.nrests].contains(&t)
    }

    /// Number of joints.
    pub fn dofs(&self) -> usize {
        self.dofs
    }

    /// Duration from rest at the first waypoint to rest at the last.
    pub fn duration(&self) -> f64 {
        self.duration
    }

    /// Upper bound of the weighted corridor deviation (see the module docs for the norm and
    /// how it is bounded). It is at most the input's δ.
    pub fn max_deviation(&self) -> f64 {
        self.max_deviation
    }

    /// Number of interior (distinct) waypoints and how many of them the path stops at.
    pub fn corner_counts(&self) -> (usize, usize) {
        (self.corners, self.stops)
    }

    /// Corner speeds: the Euclidean joint-space speed at which each interior distinct
    /// waypoint's corner piece is entered (a blend's speed, or a two-motion corner's speed
    /// when its window starts); 0 where the path stops.
    pub fn corner_speeds(&self) -> &[f64] {
        &self.corner_speeds[..self.corners]
    }

    /// Largest |q'|, |q''|, |q'''| of joint `k` over the trajectory (index 0, 1, 2).
    pub fn peaks(&self, k: usize) -> [f64; 3] {
        let k = k.min(MAX_DOFS - 1);
        [self.peak[0][k], self.peak[1][k], self.peak[2][k]]
    }

    /// Largest |q'|, |q''|, |q'''| of joint `k` over the pieces that may be braked by
    /// time-scaling: corner pieces and the line pieces next to them (planned with the
    /// reserve). The line pieces that start or end at rest are left out: they are never
    /// time-scaled.
    pub fn scaled_peaks(&self, k: usize) -> [f64; 3] {
        let k = k.min(MAX_DOFS - 1);
        [
            self.scaled_peak[0][k],
            self.scaled_peak[1][k],
            self.scaled_peak[2][k],
        ]
    }

    /// The limits the trajectory was planned under.
    pub fn limits(&self) -> &Limits {
        &self.limits
    }

    /// The final waypoint.
    pub fn end(&self) -> &Joints {
        &self.end
    }

    /// The state at time `t` (rest at the first waypoint before 0, at the last after the end).
    ///
    /// # Performance
    /// A binary search over the pieces and one cubic per joint; no allocation.
    pub fn at_time(&self, t: f64, out: &mut KinState) {
        let dofs = self.dofs;
        if self.n == 0 || t >= self.duration {
            for k in 0..dofs {
                out.position[k] = self.end[k];
                out.velocity[k] = 0.0;
                out.acceleration[k] = 0.0;
            }
            return;
        }
        let p = &self.pieces[self.locate(t)];
        let tau = (t - p.t0).max(0.0);
        let within = tau.min(p.profile.duration());
        let r: Pva = p.profile.at(within);
        let r2 = p.start2.advance(p.jerk2, within);
        for k in 0..dofs {
            out.position[k] = p.start[k] + tau * p.lin[k] + r.p * p.dir[k] + r2.p * p.dir2[k];
            out.velocity[k] = p.lin[k] + r.v * p.dir[k] + r2.v * p.dir2[k];
            out.acceleration[k] = r.a * p.dir[k] + r2.a * p.dir2[k];
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A zig-zag in the plane of joints 0 and 1: turns of `turn` degrees alternating left
    /// and right, segments of 0.2.
    fn zigzag(delta: f64, turn: f64) -> WaypointInput {
        let mut inp = WaypointInput {
            dofs: 2,
            count: 8,
            delta,
            ..WaypointInput::default()
        };
        for k in 0..2 {
            inp.limits.max_velocity[k] = 1.0;
            inp.limits.max_acceleration[k] = 2.0;
            inp.limits.max_jerk[k] = 10.0;
        }
        let half = 0.5 * turn.to_radians();
        for i in 1..inp.count {
            let a = if i % 2 == 0 { half } else { -half };
            inp.waypoints[i][0] = inp.waypoints[i - 1][0] + 0.2 * a.cos();
            inp.waypoints[i][1] = inp.waypoints[i - 1][1] + 0.2 * a.sin();
        }
        inp
    }

    #[test]
    fn the_quicker_of_moved_and_unmoved_corners_is_built() {
        let mut out = WaypointTrajectory::default();
        // Moving pays where the corridor binds the corner pieces (measured: 14 % and 6 %
        // quicker at δ = 0.002) and costs length where it does not (10–12 % slower at 0.2).
        for (turn, delta, moved_wins) in [
            (20.0, 0.002, true),
            (60.0, 0.002, true),
            (20.0, 0.2, false),
            (60.0, 0.2, false),
        ] {
            let inp = zigzag(delta, turn);
            let still = WaypointTrajectory::plan_corners(&inp, false, false, &mut out).unwrap();
            let moved = WaypointTrajectory::plan_corners(&inp, true, false, &mut out).unwrap();
            WaypointTrajectory::plan(&inp, &mut out).unwrap();
            assert_eq!(out.duration(), still.min(moved), "{turn}° δ {delta}");
            assert_eq!(
                moved < still,
                moved_wins,
                "{turn}° δ {delta}: {moved} vs {still}"
            );
            assert!(out.max_deviation() <= delta);
        }
    }
}
