//! The one module with the distance primitives: point–segment and segment–segment.
//!
//! # Why hand-written on nalgebra, not parry3d
//! parry3d 0.26+ moved to glam while the workspace uses nalgebra 0.35, and 0.25.3 (the last
//! nalgebra release) pins an older nalgebra; a capsule check needs only these two closed-form
//! distances, which inline into the collision loop with no conversion, no dynamic dispatch
//! and no allocation. If the stack ever needs meshes, this module is the one boundary to
//! swap. All functions return *squared* distances so that boolean checks avoid `sqrt`.

use nalgebra::Vector3;

/// Squared lengths below this are treated as a degenerate (point) segment.
const DEGENERATE: f64 = 1e-24;

/// Parameter `t ∈ [0, 1]` of the point of segment `a`-`b` closest to `p`.
#[inline(always)]
pub fn closest_on_segment(p: &Vector3<f64>, a: &Vector3<f64>, b: &Vector3<f64>) -> f64 {
    let ab = b - a;
    let l2 = ab.norm_squared();
    if l2 <= DEGENERATE {
        0.0
    } else {
        ((p - a).dot(&ab) / l2).clamp(0.0, 1.0)
    }
}

/// Squared distance from point `p` to segment `a`-`b`.
#[inline(always)]
pub fn point_segment_dist2(p: &Vector3<f64>, a: &Vector3<f64>, b: &Vector3<f64>) -> f64 {
    let t = closest_on_segment(p, a, b);
    (a + (b - a) * t - p).norm_squared()
}

/// Parameters `(s, t)` of the closest points `p1 + s (q1 - p1)` and `p2 + t (q2 - p2)` of two
/// segments, and their squared distance.
///
/// # Behavior
/// Minimizes `|p1 + s d1 - p2 - t d2|²` over the unit square: the unconstrained minimum of
/// `s` for the infinite lines (clamped), then the best `t` for that `s` (clamped), and if `t`
/// had to be clamped, `s` is recomputed for that `t`. Since the function is convex and
/// separable along these directions, this reaches the constrained minimum. Parallel
/// segments (zero determinant) fix `s = 0` first; the result is still a minimizer.
#[inline(always)]
pub fn segment_segment_closest(
    p1: &Vector3<f64>,
    q1: &Vector3<f64>,
    p2: &Vector3<f64>,
    q2: &Vector3<f64>,
) -> (f64, f64, f64) {
    let d1 = q1 - p1;
    let d2 = q2 - p2;
    let r = p1 - p2;
    let a = d1.norm_squared();
    let e = d2.norm_squared();
    let f = d2.dot(&r);
    let (s, t);
    if a <= DEGENERATE && e <= DEGENERATE {
        s = 0.0;
        t = 0.0;
    } else if a <= DEGENERATE {
        s = 0.0;
        t = (f / e).clamp(0.0, 1.0);
    } else {
        let c = d1.dot(&r);
        if e <= DEGENERATE {
            t = 0.0;
            s = (-c / a).clamp(0.0, 1.0);
        } else {
            let b = d1.dot(&d2);
            let denom = a * e - b * b;
            // Relative test: denom = a e sin²(angle); below 1e-14 the lines are parallel
            // for our purposes and any s on the overlap gives the same distance.
            let s0 = if denom > 1e-14 * a * e {
                ((b * f - c * e) / denom).clamp(0.0, 1.0)
            } else {
                0.0
            };
            let t0 = (b * s0 + f) / e;
            if t0 < 0.0 {
                t = 0.0;
                s = (-c / a).clamp(0.0, 1.0);
            } else if t0 > 1.0 {
                t = 1.0;
                s = ((b - c) / a).clamp(0.0, 1.0);
            } else {
                t = t0;
                s = s0;
            }
        }
    }
    let d = r + d1 * s - d2 * t;
    (s, t, d.norm_squared())
}

/// Squared distance between segments `p1`-`q1` and `p2`-`q2`.
#[inline(always)]
pub fn segment_segment_dist2(
    p1: &Vector3<f64>,
    q1: &Vector3<f64>,
    p2: &Vector3<f64>,
    q2: &Vector3<f64>,
) -> f64 {
    segment_segment_closest(p1, q1, p2, q2).2
}
