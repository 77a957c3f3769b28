//! The weighted joint metric, plain-array limits and the corridor's Cartesian bound.
//!
//! Planner and controller must agree on these, so they are computed from the description
//! only (and the description is what the robot hash covers).

use crate::description::{ArmDescription, Corridor, JointLimits, Setup};
use crate::ids::ArmId;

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
