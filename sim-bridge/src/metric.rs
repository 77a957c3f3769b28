//! The weighted joint metric, plain-array limits and the corridor's Cartesian bound.
//!
//! Planner and controller must agree on these, so they are computed from the description
//! only (and the description is what the robot hash covers).

use crate::description::{ArmDescription, Corridor, JointLimits, Setup};
use crate::ids::{ArmId, Link};

/// Weighted joint-space distance `sqrt(sum_i (w_i (a_i - b_i))^2)` over `[t1, t2, t3, d, jaw]`.
///
/// Radians count as themselves, metres of insertion and radians of jaw are scaled by their
/// weights (see [`Corridor::joint_weights`]).
#[inline]
pub fn weighted_distance(weights: &[f64; 5], a: &[f64; 5], b: &[f64; 5]) -> f64 {
    let mut s = 0.0;
    for i in 0..5 {
        let d = weights[i] * (a[i] - b[i]);
        s += d * d;
    }
    s.sqrt()
}

/// The weighted distance over the 4 kinematic joints only (jaw ignored), as used to pick the
/// IK branch nearest a seed.
#[inline]
pub fn weighted_distance4(weights: &[f64; 5], a: &[f64; 5], b: &[f64; 5]) -> f64 {
    let mut s = 0.0;
    for i in 0..4 {
        let d = weights[i] * (a[i] - b[i]);
        s += d * d;
    }
    s.sqrt()
}

/// Per-arm limits as plain arrays, indexed by [`ArmId::index`]: `min`, `max`, `vmax`, `amax`,
/// `jmax`, each `[f64; 5]` over `[t1, t2, t3, d, jaw]`.
pub fn joint_limits(setup: &Setup) -> [JointLimits; 2] {
    [setup.arms[0].limits, setup.arms[1].limits]
}

/// Upper bounds on how far any point of the arm's collision geometry (capsule cores, and
/// the needle's sphere centres when this arm carries it) moves per unit of each joint:
/// metres per radian for `t1, t2, t3`, 1 for `d`, metres per radian for the jaw.
///
/// # Behavior
/// Each bound is a lever arm taken over *all* configurations within the limits, from the
/// triangle inequality along the chain, so it is a global Lipschitz constant:
/// - `t3`: distal points are `o4 + l5 x5 + d z5 + R6 v` with `|v| <= |tool_tip|` (plus the
///   needle diameter), and `x5 ⟂ z5`, so their distance from `o4` is at most
///   `sqrt(l5² + d_max²) + |tool_tip| + 2 r_needle`;
/// - `t2`: `|o4 - o2| = sqrt(l3² + l4²)` exactly (the planar elbow), plus the `t3` bound;
/// - `t1`: the column lies on the axis; `|o2 - o1| = l2`, plus the `t2` bound;
/// - `d`: every distal point translates by `Δd`;
/// - `jaw`: each jaw half turns by `Δjaw / 2` about its pivot: `jaw_length / 2`.
pub fn lever_bounds(setup: &Setup, arm: ArmId) -> [f64; 5] {
    lever_bounds_of(setup.arm(arm), setup.needle.radius)
}

/// As [`lever_bounds`] for one arm description and a needle radius.
pub fn lever_bounds_of(a: &ArmDescription, needle_radius: f64) -> [f64; 5] {
    let l = &a.lengths;
    let d_max = (a.limits.min[3] + a.joint_offsets[3])
        .abs()
        .max((a.limits.max[3] + a.joint_offsets[3]).abs());
    let tip = a.tool_tip.iter().map(|c| c * c).sum::<f64>().sqrt();
    let lever3 = (l.l5 * l.l5 + d_max * d_max).sqrt() + tip + 2.0 * needle_radius;
    let lever2 = (l.l3 * l.l3 + l.l4 * l.l4).sqrt() + lever3;
    let lever1 = l.l2 + lever2;
    [lever1, lever2, lever3, 1.0, 0.5 * a.jaw_length]
}

/// Conservative Cartesian bound of a joint-space deviation.
///
/// # Returns
/// An upper bound (m) on how far any capsule point of `arm` (and the needle it may carry)
/// can be from its position at `q` when the configuration is anywhere within weighted
/// distance `delta` of `q`. Inflate every capsule of that arm by this amount to check a
/// corridor of width `delta` around a checked configuration.
///
/// # Behavior
/// `|Δp| <= Σ lever_i |Δq_i| = Σ (lever_i / w_i) (w_i |Δq_i|) <= sqrt(Σ (lever_i / w_i)²) · delta`
/// (mean-value theorem along the straight joint segment, then Cauchy–Schwarz). For the
/// states between two checked samples at joint-space resolution `res`, use
/// `delta + res / 2`.
pub fn cartesian_bound(setup: &Setup, arm: ArmId, delta: f64) -> f64 {
    cartesian_bound_of(setup.arm(arm), setup.needle.radius, &setup.corridor, delta)
}

/// As [`cartesian_bound`] for one arm description.
pub fn cartesian_bound_of(
    a: &ArmDescription,
    needle_radius: f64,
    corridor: &Corridor,
    delta: f64,
) -> f64 {
    let lev = lever_bounds_of(a, needle_radius);
    let mut s = 0.0;
    for i in 0..5 {
        let k = lev[i] / corridor.joint_weights[i];
        s += k * k;
    }
    s.sqrt() * delta
}

/// How many of the chain's joints move a link, in chain order `t1, t2, t3, d, jaw`: the
/// column lies on the `t1` axis (0), the offset turns with `t1` (1), the two elbow links with
/// `t1, t2` (2), the wrist with `t3` too (3), the carriage and the shaft with `d` too (4),
/// the jaw halves with the jaw too (5). The needle rides on the tool frame (4).
pub const fn link_depth(link: Link) -> usize {
    match link {
        Link::Column => 0,
        Link::Offset => 1,
        Link::LinkL4 | Link::LinkL3 => 2,
        Link::Wrist => 3,
        Link::Carriage | Link::Shaft => 4,
        Link::JawLeft | Link::JawRight => 5,
    }
}

/// The depth of a carried needle (see [`link_depth`]).
pub const NEEDLE_DEPTH: usize = 4;

/// Bounds on how fast bodies of the arms move, and move relative to each other, per unit of
/// weighted joint-space distance.
///
/// # Behavior
/// A body of depth `k` (see [`link_depth`]) is moved only by the first `k` joints, each
/// by at most its lever ([`lever_bounds`]) per unit of that joint, so it moves at most
/// `sqrt(Σ_{i<k} (lever_i / w_i)²)` per weighted unit (Cauchy–Schwarz, as in
/// [`cartesian_bound`]). Two bodies of the same arm at depths `j <= k` are moved together,
/// rigidly, by the first `j` joints, which keeps their distance; only joints `j..k` change
/// it. An arm that stays put has rate 0. So a carried needle and its holder's shaft never
/// approach each other, and the base links of a moving arm barely move.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct MotionRates {
    /// `abs[arm][k]`: a body of depth `k` of `arm`.
    abs: [[f64; 6]; 2],
    /// `rel[arm][j][k]`: two bodies of `arm` at depths `j <= k`.
    rel: [[[f64; 6]; 6]; 2],
}

impl MotionRates {
    /// The rates of `setup`'s arms; `moving[arm]` false makes that arm's rates 0.
    pub fn new(setup: &Setup, moving: [bool; 2]) -> MotionRates {
        let mut abs = [[0.0; 6]; 2];
        let mut rel = [[[0.0; 6]; 6]; 2];
        for arm in ArmId::ALL {
            let a = arm.index();
            if !moving[a] {
                continue;
            }
            let lev = lever_bounds(setup, arm);
            let w = setup.corridor.joint_weights;
            // cum[k] = Σ_{i<k} (lever_i / w_i)².
            let mut cum = [0.0; 6];
            for i in 0..5 {
                let g = lev[i] / w[i];
                cum[i + 1] = cum[i] + g * g;
            }
            for k in 0..6 {
                abs[a][k] = cum[k].sqrt();
                for j in 0..=k {
                    let d = (cum[k] - cum[j]).max(0.0).sqrt();
                    rel[a][j][k] = d;
                    rel[a][k][j] = d;
                }
            }
        }
        MotionRates { abs, rel }
    }

    /// Whether any body of `arm` moves.
    #[inline]
    pub fn moves(&self, arm: usize) -> bool {
        self.abs[arm][5] > 0.0
    }

    /// The largest rate of any pair (for pruning).
    #[inline]
    pub fn max_pair(&self) -> f64 {
        2.0 * self.abs[0][5].max(self.abs[1][5])
    }

    /// A body of `arm` at depth `k` against something that does not move.
    #[inline]
    pub fn single(&self, arm: usize, k: usize) -> f64 {
        self.abs[arm][k]
    }

    /// Two bodies `(arm, depth)`: the rate at which their distance can change.
    #[inline]
    pub fn pair(&self, (a, j): (usize, usize), (b, k): (usize, usize)) -> f64 {
        if a == b {
            self.rel[a][j][k]
        } else {
            self.abs[a][j] + self.abs[b][k]
        }
    }
}
