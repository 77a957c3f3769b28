//! Corner pieces of a waypoint path and the corridor deviation they cause: blends, a
//! jerk-limited transfer of the joint velocity vector from `v·e1` (along the incoming
//! segment) to `v·e2` (along the outgoing one), and ramp corners ([`RampCorner`]), where
//! the incoming segment's last jerk ramp and the outgoing one's first run at the same time.
//!
//! # Behavior
//! The joint velocity during a blend of duration `T` is `u(τ) = v·e1 + φ(τ)·v·(e2 − e1)`,
//! where the *blend fraction* φ rises from 0 to 1 with the time-optimal rest-to-rest
//! velocity transfer of a scalar (jerk +J, coast, −J). So per joint:
//! - velocity is a convex combination of the two segment velocities: within vmax whenever
//!   both are;
//! - acceleration is `φ'·v·Δe_k` and jerk `φ''·v·Δe_k`, so choosing φ's limits as
//!   `A = amax_k/(v|Δe_k|)` and `J = jmax_k/(v|Δe_k|)` (minimum over k) keeps every joint
//!   within its limits exactly.
//!
//! The transfer is point-symmetric, so `∫₀ᵀ φ = T/2`: a blend started `v·T/2` before the
//! corner on the incoming segment ends exactly `v·T/2` after it on the outgoing one, at
//! velocity `v·e2` and zero acceleration. Relative to the corner `c`, the blend position is
//! `c + v·((τ − r(τ) − T/2)·e1 + r(τ)·e2)` with `r = ∫φ`: a planar curve in the cone
//! between the two segments, so its distance to the polyline is a 2-D problem once the
//! weighted Gram matrix of `e1, e2` is known.

use super::profile::{Profile, Pva};
use super::transfer::transfer;

/// Number of samples over one blend for the deviation bound.
pub const DEVIATION_SAMPLES: usize = 65;

/// One of the planner's segments at a corner, seen from its waypoint W: the segment is
/// `W + t·r` for t in [0, 1], with the weighted inner products it needs.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct RefSegment {
    /// |W r|².
    pub rr: f64,
    /// (W σ)·(W r), with σ the corner's shift.
    pub sr: f64,
    /// (W e1)·(W r).
    pub e1r: f64,
    /// (W e2)·(W r).
    pub e2r: f64,
}

/// The weighted geometry of one corner.
///
/// The corner pieces are planned around the corner point `C = W + σ`: the waypoint W,
/// moved by σ (outward, see `waypoints.rs`; σ = 0 when not moved), between the segments
/// that run into and out of C with unit directions e1, e2. Their deviation is measured
/// against the planner's own two segments at W, `refs` (the polyline that was checked).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct CornerGeometry {
    /// |W e1|².
    pub g11: f64,
    /// (W e1)·(W e2).
    pub g12: f64,
    /// |W e2|².
    pub g22: f64,
    /// Length of the incoming segment (Euclidean, the unit of the path parameter).
    pub len_in: f64,
    /// Length of the outgoing segment.
    pub len_out: f64,
    /// |W σ|², (W σ)·(W e1), (W σ)·(W e2).
    pub ss: f64,
    pub s1: f64,
    pub s2: f64,
    /// The planner's incoming segment (r = previous waypoint − W) and outgoing one
    /// (r = next waypoint − W).
    pub refs: [RefSegment; 2],
}

impl CornerGeometry {
    /// The geometry of corner point `W + shift` between unit directions `e1`, `e2` (over
    /// `dofs` joints, weights `w`), with the planner's segments `r_in`, `r_out` from W.
    #[allow(clippy::too_many_arguments)]
    pub fn new(
        w: &[f64],
        e1: &[f64],
        e2: &[f64],
        len_in: f64,
        len_out: f64,
        shift: &[f64],
        r_in: &[f64],
        r_out: &[f64],
    ) -> CornerGeometry {
        let dot = |a: &[f64], b: &[f64]| -> f64 {
            a.iter()
                .zip(b)
                .zip(w)
                .map(|((x, y), wk)| wk * wk * x * y)
                .sum()
        };
        let reference = |r: &[f64]| RefSegment {
            rr: dot(r, r),
            sr: dot(shift, r),
            e1r: dot(e1, r),
            e2r: dot(e2, r),
        };
        CornerGeometry {
            g11: dot(e1, e1),
            g12: dot(e1, e2),
            g22: dot(e2, e2),
            len_in,
            len_out,
            ss: dot(shift, shift),
            s1: dot(shift, e1),
            s2: dot(shift, e2),
            refs: [reference(r_in), reference(r_out)],
        }
    }
}

/// The blend fraction φ as a 1-D profile: position r = ∫φ, velocity φ, acceleration φ'.
/// `a_lim`, `j_lim` are φ's limits (per second² and per second³).
///
/// # Returns
/// The profile from (0, 0, 0) to (T/2, 1, 0); its duration is T.
pub fn fraction_profile(a_lim: f64, j_lim: f64) -> Profile {
    Profile::of_transfer(Pva::default(), &transfer(0.0, 0.0, 1.0, j_lim, a_lim))
}

/// Weighted distance of the point `C + x·e1 + y·e2` (in the corner's oblique coordinates)
/// to the planner's two segments at the corner ([`CornerGeometry::refs`]). A distance to
/// part of the polyline, so an upper bound of the distance to all of it.
#[inline]
pub fn corner_distance(g: &CornerGeometry, x: f64, y: f64) -> f64 {
    // q − W = σ + x e1 + y e2, and its squared norm.
    let qq = g.ss + x * x * g.g11 + y * y * g.g22 + 2.0 * (x * g.s1 + y * g.s2 + x * y * g.g12);
    let mut best = f64::INFINITY;
    for r in &g.refs {
        let qr = r.sr + x * r.e1r + y * r.e2r;
        let t = if r.rr > 0.0 {
            (qr / r.rr).clamp(0.0, 1.0)
        } else {
            0.0
        };
        best = best.min(qq - 2.0 * t * qr + t * t * r.rr);
    }
    best.max(0.0).sqrt()
}

/// An upper bound of the weighted corridor deviation of the blend with speed `v` and
/// fraction profile `phi`.
///
/// # Behavior
/// Samples [`DEVIATION_SAMPLES`] equally spaced times over the blend and adds the Lipschitz
/// margin `|u|_w,max · h/2`: the distance to a fixed set is 1-Lipschitz in the position, and
/// the weighted speed during the blend is at most `v·max(|W e1|, |W e2|)` (a convex
/// combination), so no point between two samples can be farther than this bound.
pub fn deviation_bound(g: &CornerGeometry, v: f64, phi: &Profile) -> f64 {
    let t_b = phi.duration();
    if v <= 0.0 || t_b <= 0.0 {
        return 0.0;
    }
    let h = t_b / (DEVIATION_SAMPLES - 1) as f64;
    let mut worst: f64 = 0.0;
    for i in 0..DEVIATION_SAMPLES {
        let tau = i as f64 * h;
        let r = phi.at(tau).p;
        let x = v * (tau - r - 0.5 * t_b);
        let y = v * r;
        worst = worst.max(corner_distance(g, x.min(0.0), y.max(0.0)));
    }
    let speed = v * g.g11.max(g.g22).sqrt();
    worst + speed * h * 0.5
}

/// The per-joint peaks `[|v|, |a|, |j|]` over `[0, dur]` of a motion with constant jerk `j`
/// from velocity `v0` and acceleration `a0`: the velocity is a quadratic (largest at an end
/// or where it turns), the acceleration linear, the jerk constant.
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

/// A corner whose incoming and outgoing motions overlap: the incoming segment's motion comes
/// to rest exactly on the corner while the outgoing one starts from rest on it.
///
/// # Behavior
/// Over the window `τ ∈ [0, window]` the position is `c + X(τ)·e1 + Y(τ)·e2` (relative to
/// the corner c):
/// - X, the incoming motion, holds the deceleration `a_in` until `window − t_in`, then ramps
///   it to zero over `t_in` (jerk `a_in/t_in`) and rests on the corner;
/// - Y, the outgoing motion, ramps its acceleration from zero to `a_out` over `t_out` (jerk
///   `a_out/t_out`) from rest on the corner, then holds it.
///
/// Two shapes are used:
/// - a **ramp corner** (`t_in = t_out = window`): the two ramps run at the same time, so per
///   joint the acceleration is a convex combination of the two segments' end accelerations
///   and the jerks add;
/// - a **staggered corner** (`window = t_in + t_out`): the outgoing ramp first, while the
///   incoming motion holds its deceleration, then the incoming ramp, while the outgoing one
///   holds its acceleration. The jerks never add; the accelerations do, at full size, when
///   the outgoing ramp ends, so on the joints that reverse `a_in·|e1_k| + a_out·|e2_k|` must
///   fit within amax_k. It overlaps the two motions twice as long as a ramp corner.
///
/// Both keep the reversing joints' acceleration through the corner instead of ramping it to
/// zero twice, which is the shape of the time-optimal corners the reference optimizer finds
/// (docs/otg.md). Per joint the motion is piecewise cubic with breaks at `window − t_in` and
/// `t_out` ([`OverlapCorner::phases`]), so its peaks are exact ([`cubic_peaks`]).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct OverlapCorner {
    /// Deceleration of the incoming segment before its final ramp (> 0).
    pub a_in: f64,
    /// Acceleration of the outgoing segment after its first ramp (> 0).
    pub a_out: f64,
    /// Duration of the incoming motion's final ramp (> 0).
    pub t_in: f64,
    /// Duration of the outgoing motion's first ramp (> 0).
    pub t_out: f64,
    /// Window duration, in `[max(t_in, t_out), t_in + t_out]`.
    pub window: f64,
}

/// One phase of an [`OverlapCorner`]: both motions at constant jerk.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct OverlapPhase {
    /// Start time within the window.
    pub t0: f64,
    /// Duration (> 0).
    pub dur: f64,
    /// The incoming motion's arc length (from the window's start), speed and acceleration
    /// at the phase's start, and its jerk.
    pub inc: Pva,
    pub inc_jerk: f64,
    /// The outgoing motion's arc length (from the corner), speed and acceleration at the
    /// phase's start, and its jerk.
    pub out: Pva,
    pub out_jerk: f64,
}

impl OverlapCorner {
    /// A ramp corner: both ramps over the whole window `t`.
    pub fn ramp(a_in: f64, a_out: f64, t: f64) -> OverlapCorner {
        OverlapCorner {
            a_in,
            a_out,
            t_in: t,
            t_out: t,
            window: t,
        }
    }

    /// A staggered corner: the outgoing ramp `t_out`, then the incoming ramp `t_in`.
    pub fn staggered(a_in: f64, a_out: f64, t_in: f64, t_out: f64) -> OverlapCorner {
        OverlapCorner {
            a_in,
            a_out,
            t_in,
            t_out,
            window: t_in + t_out,
        }
    }

    /// How long the incoming motion holds its deceleration, and the outgoing its acceleration.
    fn holds(&self) -> (f64, f64) {
        (
            (self.window - self.t_in).max(0.0),
            (self.window - self.t_out).max(0.0),
        )
    }

    /// Distance before the corner, speed and signed acceleration along the incoming segment
    /// where the window starts.
    pub fn tail(&self) -> [f64; 3] {
        let (h, _) = self.holds();
        let (a, t) = (self.a_in, self.t_in);
        [
            a * (t * t / 6.0 + 0.5 * t * h + 0.5 * h * h),
            a * (0.5 * t + h),
            -a,
        ]
    }

    /// Distance after the corner, speed and acceleration along the outgoing segment where
    /// the window ends.
    pub fn head(&self) -> [f64; 3] {
        let (_, h) = self.holds();
        let (a, t) = (self.a_out, self.t_out);
        [
            a * (t * t / 6.0 + 0.5 * t * h + 0.5 * h * h),
            a * (0.5 * t + h),
            a,
        ]
    }

    /// The incoming motion over the window as a 1-D profile of the arc length from the
    /// window's start: hold, then the final ramp to rest.
    pub fn incoming(&self) -> Profile {
        let [_, v, a] = self.tail();
        let mut p = Profile::new(Pva { p: 0.0, v, a });
        // Two pushes into an empty profile cannot exhaust its capacity.
        let _ = p.push(0.0, self.holds().0);
        let _ = p.push(self.a_in / self.t_in, self.t_in);
        p
    }

    /// The outgoing motion over the window as a 1-D profile of the arc length from the
    /// corner: the first ramp from rest, then the hold.
    pub fn outgoing(&self) -> Profile {
        let mut p = Profile::new(Pva::default());
        // Two pushes into an empty profile cannot exhaust its capacity.
        let _ = p.push(self.a_out / self.t_out, self.t_out);
        let _ = p.push(0.0, self.holds().1);
        p
    }

    /// The window split where either motion changes its jerk: up to three phases, returned
    /// with their number.
    pub fn phases(&self) -> ([OverlapPhase; 3], usize) {
        let (inc, out) = (self.incoming(), self.outgoing());
        let (h_in, _) = self.holds();
        let (b1, b2) = (h_in.min(self.t_out), h_in.max(self.t_out));
        let mut phases = [OverlapPhase::default(); 3];
        let mut n = 0;
        let mut t0 = 0.0;
        for t1 in [b1, b2, self.window] {
            let t1 = t1.min(self.window);
            // Phases shorter than rounding are merged into the next.
            if t1 - t0 <= 1e-12 * self.window {
                continue;
            }
            let mid = 0.5 * (t0 + t1);
            phases[n] = OverlapPhase {
                t0,
                dur: t1 - t0,
                inc: inc.at(t0),
                inc_jerk: inc.jerk_at(mid),
                out: out.at(t0),
                out_jerk: out.jerk_at(mid),
            };
            n += 1;
            t0 = t1;
        }
        (phases, n)
    }

    /// The largest `[|v|, |a|, |j|]` over the window of a joint whose unit-direction
    /// components are `e1k`, `e2k` (exact, per phase).
    pub fn joint_peaks(&self, e1k: f64, e2k: f64) -> [f64; 3] {
        let (phases, n) = self.phases();
        let mut out = [0.0f64; 3];
        for ph in &phases[..n] {
            let pk = cubic_peaks(
                ph.inc.v * e1k + ph.out.v * e2k,
                ph.inc.a * e1k + ph.out.a * e2k,
                ph.inc_jerk * e1k + ph.out_jerk * e2k,
                ph.dur,
            );
            for m in 0..3 {
                out[m] = out[m].max(pk[m]);
            }
        }
        out
    }

    /// An upper bound of the weighted corridor deviation over the window.
    ///
    /// # Behavior
    /// The planar distance at [`DEVIATION_SAMPLES`] equally spaced times. Between two
    /// samples `h` apart the weighted speed is at most `s = |X'|·|W e1| + |Y'|·|W e2|` with
    /// the incoming speed at the earlier sample (it only falls) and the outgoing at the
    /// later (it only rises), and the distance is 1-Lipschitz, so no point between samples
    /// with distances `d0`, `d1` is farther than `(d0 + d1 + s·h)/2`.
    pub fn deviation_bound(&self, g: &CornerGeometry) -> f64 {
        let (inc, out) = (self.incoming(), self.outgoing());
        let tail = self.tail()[0];
        let h = self.window / (DEVIATION_SAMPLES - 1) as f64;
        let (w1, w2) = (g.g11.sqrt(), g.g22.sqrt());
        let sample = |i: usize| {
            let tau = i as f64 * h;
            let (x, y) = (inc.at(tau), out.at(tau));
            let d = corner_distance(g, (x.p - tail).min(0.0), y.p.max(0.0));
            (d, x.v.abs(), y.v.abs())
        };
        let mut prev = sample(0);
        let mut worst = prev.0;
        for i in 1..DEVIATION_SAMPLES {
            let next = sample(i);
            let speed = prev.1 * w1 + next.2 * w2;
            worst = worst.max(0.5 * (prev.0 + next.0 + speed * h));
            prev = next;
        }
        worst
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_fraction_profile_ends_at_one_with_half_its_duration_travelled() {
        for (a, j) in [(2.0, 10.0), (50.0, 10.0), (0.3, 100.0)] {
            let p = fraction_profile(a, j);
            let end = p.last();
            assert!((end.v - 1.0).abs() < 1e-12);
            assert!(end.a.abs() < 1e-12);
            assert!((end.p - p.duration() / 2.0).abs() < 1e-12 * p.duration().max(1.0));
        }
    }

    #[test]
    fn a_point_on_a_segment_has_zero_distance_and_off_it_the_perpendicular_one() {
        // Right angle, unit weights, unit segments.
        let g = unshifted(&[1.0, 0.0], &[0.0, 1.0]);
        assert!(corner_distance(&g, -0.5, 0.0) < 1e-15);
        assert!(corner_distance(&g, 0.0, 0.5) < 1e-15);
        assert!((corner_distance(&g, -0.1, 0.3) - 0.1).abs() < 1e-15);
        // Beyond the incoming segment's far end, the distance to that end.
        assert!((corner_distance(&g, -1.3, 0.4) - 0.5).abs() < 1e-15);
    }

    /// A corner at its waypoint with unit segments, unit weights.
    fn unshifted(e1: &[f64], e2: &[f64]) -> CornerGeometry {
        let r_in: Vec<f64> = e1.iter().map(|x| -x).collect();
        CornerGeometry::new(&[1.0; 2], e1, e2, 1.0, 1.0, &[0.0; 2], &r_in, e2)
    }

    #[test]
    fn a_moved_corner_is_measured_against_the_planners_segments() {
        // Right angle at the origin, the corner point moved outward by (0.1, −0.1): the
        // moved point itself is 0.1·√2 from the waypoint, and a point on the moved
        // segments' inside can be closer to the planner's segments than to the moved ones.
        let (e1, e2) = ([1.0, 0.0], [0.0, 1.0]);
        let g = CornerGeometry::new(
            &[1.0; 2],
            &e1,
            &e2,
            1.0,
            1.0,
            &[0.1, -0.1],
            &[-1.0, 0.0],
            &[0.0, 1.0],
        );
        assert!((corner_distance(&g, 0.0, 0.0) - 0.1 * 2f64.sqrt()).abs() < 1e-15);
        // C + (−0.1, 0.1) is the waypoint itself.
        assert!(corner_distance(&g, -0.1, 0.1) < 1e-9);
        // On the moved incoming segment well before the corner: 0.1 below the planner's.
        assert!((corner_distance(&g, -0.5, 0.0) - 0.1).abs() < 1e-15);
    }

    /// A ramp corner and a staggered one with unequal ramps.
    fn overlap_corners() -> [OverlapCorner; 2] {
        [
            OverlapCorner::ramp(2.5, 3.0, 0.25),
            OverlapCorner::staggered(2.0, 1.5, 0.3, 0.2),
        ]
    }

    #[test]
    fn an_overlap_corner_meets_its_line_pieces_in_their_end_states() {
        for r in overlap_corners() {
            // Incoming: from the tail state to rest, exactly the tail's distance on.
            let end = r.incoming().last();
            let [d_in, _, _] = r.tail();
            assert!((end.p - d_in).abs() < 1e-15 && end.v.abs() < 1e-15 && end.a.abs() < 1e-15);
            // Outgoing: from rest to the head state, over the same window.
            let out = r.outgoing();
            let head = r.head();
            assert!((out.duration() - r.window).abs() < 1e-15);
            assert!((r.incoming().duration() - r.window).abs() < 1e-15);
            let e = out.last();
            assert!((e.p - head[0]).abs() < 1e-15);
            assert!((e.v - head[1]).abs() < 1e-15 && (e.a - head[2]).abs() < 1e-15);
            // The phases tile the window, in the two motions' states.
            let (ph, n) = r.phases();
            assert_eq!(n, if r.window == r.t_in { 1 } else { 2 });
            let mut t = 0.0;
            for p in &ph[..n] {
                assert!((p.t0 - t).abs() < 1e-15);
                assert_eq!(p.inc, r.incoming().at(p.t0));
                assert_eq!(p.out, out.at(p.t0));
                t += p.dur;
            }
            assert!((t - r.window).abs() < 1e-15);
        }
    }

    #[test]
    fn an_overlap_corners_peaks_and_deviation_bound_cover_dense_samples() {
        // 60° turn, unit weights, unit segments.
        let g = unshifted(&[1.0, 0.0], &[0.5, 0.75f64.sqrt()]);
        for r in overlap_corners() {
            let (inc, out) = (r.incoming(), r.outgoing());
            let n = 20_000;
            let at = |i: usize| r.window * i as f64 / n as f64;
            for (e1k, e2k) in [(0.6, 0.5), (-0.5, 0.7), (0.3, -0.9), (0.0, 1.0)] {
                let peak = r.joint_peaks(e1k, e2k);
                let mut seen = [0.0f64; 2];
                for i in 0..=n {
                    let (x, y) = (inc.at(at(i)), out.at(at(i)));
                    let v = (x.v * e1k + y.v * e2k).abs();
                    let a = (x.a * e1k + y.a * e2k).abs();
                    assert!(v <= peak[0] * (1.0 + 1e-12), "{e1k} {e2k}: {v} > {peak:?}");
                    assert!(a <= peak[1] * (1.0 + 1e-12), "{e1k} {e2k}: {a} > {peak:?}");
                    seen = [seen[0].max(v), seen[1].max(a)];
                }
                assert!(seen[0] >= peak[0] * (1.0 - 1e-6), "{e1k} {e2k}: v peak");
                assert!(seen[1] >= peak[1] * (1.0 - 1e-6), "{e1k} {e2k}: a peak");
            }
            let bound = r.deviation_bound(&g);
            let mut worst: f64 = 0.0;
            for i in 0..=n {
                // Oblique coordinates relative to the corner: X ≤ 0 on the incoming segment.
                let x = inc.at(at(i)).p - r.tail()[0];
                let y = out.at(at(i)).p;
                worst = worst.max(corner_distance(&g, x, y));
            }
            assert!(worst > 0.0 && worst <= bound, "{worst} > {bound}");
            // The bound is tight to within half its largest Lipschitz step.
            let h = r.window / (DEVIATION_SAMPLES - 1) as f64;
            let margin = 0.5 * (r.tail()[1] + r.head()[1]) * h;
            assert!(bound <= worst + margin, "{bound} vs {worst} + {margin}");
        }
    }
}
