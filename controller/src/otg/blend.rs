//! Corner pieces of a waypoint path and the corridor deviation they cause:
//! - blends, a jerk-limited transfer of the joint velocity vector from `v·e1` (along the
//!   incoming segment) to `v·e2` (along the outgoing one) at constant path speed;
//! - two-motion corners ([`TwoMotion`]): the incoming segment's motion comes to rest on the
//!   corner while the outgoing one starts from rest on it, overlapping in time. Two kinds:
//!   overlap corners ([`OverlapCorner`]: ramp and staggered corners) and accelerating
//!   blends ([`AccelBlend`]).
//!
//! The deviation is measured against the planner's own two segments at the waypoint, also
//! when the corner point was moved outward ([`CornerGeometry`]), and bounded by dense
//! samples plus a second-order gap (`sampled_bound`).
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
//! between the two segments, so its distance to the planner's segments needs only a few
//! weighted inner products ([`CornerGeometry`]).

use super::profile::{Profile, Pva, cubic_peaks};
use super::transfer::transfer;

/// Number of samples over one blend for the deviation bound.
pub const DEVIATION_SAMPLES: usize = 33;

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

/// Weighted distances of the point `C + x·e1 + y·e2` (in the corner's oblique coordinates)
/// to each of the planner's two segments at the corner ([`CornerGeometry::refs`]).
#[inline]
fn ref_distances(g: &CornerGeometry, x: f64, y: f64) -> [f64; 2] {
    // q − W = σ + x e1 + y e2, and its squared norm.
    let qq = g.ss + x * x * g.g11 + y * y * g.g22 + 2.0 * (x * g.s1 + y * g.s2 + x * y * g.g12);
    g.refs.map(|r| {
        let qr = r.sr + x * r.e1r + y * r.e2r;
        let t = if r.rr > 0.0 {
            (qr / r.rr).clamp(0.0, 1.0)
        } else {
            0.0
        };
        (qq - 2.0 * t * qr + t * t * r.rr).max(0.0).sqrt()
    })
}

/// Weighted distance of the point `C + x·e1 + y·e2` to the planner's two segments at the
/// corner: a distance to part of the polyline, so an upper bound of the distance to all of
/// it.
#[inline]
pub fn corner_distance(g: &CornerGeometry, x: f64, y: f64) -> f64 {
    let [d1, d2] = ref_distances(g, x, y);
    d1.min(d2)
}

/// An upper bound of the weighted deviation of a corner piece sampled at `n ≥ 2` equally
/// spaced times `h` apart, its oblique coordinates given by `at(i)`, whose weighted joint
/// acceleration is at most `acc`.
///
/// Between two samples the position is within `acc·h²/8` of the chord between them (the
/// interpolation error of a curve with bounded second derivative), and on the chord the
/// distance to a segment, a convex function, is at most its linear interpolant between the
/// two samples. The distance is 1-Lipschitz, so no point between the samples is farther
/// from the nearer segment than the lower of the two interpolants at its largest, plus
/// `acc·h²/8`: a second-order bound, far tighter than a Lipschitz margin proportional to
/// the speed and h.
fn sampled_bound(
    g: &CornerGeometry,
    n: usize,
    h: f64,
    acc: f64,
    at: impl Fn(usize) -> (f64, f64),
) -> f64 {
    let gap = acc * h * h / 8.0;
    let dist = |i: usize| {
        let (x, y) = at(i);
        ref_distances(g, x, y)
    };
    let mut prev = dist(0);
    let mut worst = prev[0].min(prev[1]);
    for i in 1..n {
        let next = dist(i);
        // On the chord each distance is below its linear interpolant, so their minimum is
        // below the lower of the two interpolants, which peaks at an end or where they
        // cross (where the nearer segment changes).
        let [(f0, f1), (g0, g1)] = [(prev[0], next[0]), (prev[1], next[1])];
        let mut ub = f0.min(g0).max(f1.min(g1));
        let (df, dg) = (f1 - f0, g1 - g0);
        if df != dg {
            let l = (g0 - f0) / (df - dg);
            if l > 0.0 && l < 1.0 {
                ub = ub.max(f0 + l * df);
            }
        }
        worst = worst.max(ub + gap);
        prev = next;
    }
    worst
}

/// An upper bound of the weighted corridor deviation of the blend with speed `v` and
/// fraction profile `phi`.
///
/// # Behavior
/// [`DEVIATION_SAMPLES`] equally spaced times over the blend and the second-order gap of
/// `sampled_bound`: the blend's joint acceleration is `v·φ'·(e2 − e1)`, so its weighted
/// size is at most `v·max|φ'|·|W (e2 − e1)|`.
pub fn deviation_bound(g: &CornerGeometry, v: f64, phi: &Profile) -> f64 {
    let t_b = phi.duration();
    if v <= 0.0 || t_b <= 0.0 {
        return 0.0;
    }
    let h = t_b / (DEVIATION_SAMPLES - 1) as f64;
    let turn = (g.g11 + g.g22 - 2.0 * g.g12).max(0.0).sqrt();
    let acc = v * phi.peaks()[1] * turn;
    sampled_bound(g, DEVIATION_SAMPLES, h, acc, |i| {
        let tau = i as f64 * h;
        let r = phi.at(tau).p;
        (v * (tau - r - 0.5 * t_b), v * r)
    })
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
/// Three shapes are used:
/// - a **ramp corner** (`t_in = t_out = window`): the two ramps run at the same time, so per
///   joint the acceleration is a convex combination of the two segments' end accelerations
///   and the jerks add;
/// - a **staggered corner** (`window = t_in + t_out`): the outgoing ramp first, while the
///   incoming motion holds its deceleration, then the incoming ramp, while the outgoing one
///   holds its acceleration. The jerks never add; the accelerations do, at full size, when
///   the outgoing ramp ends, so on the joints that reverse `a_in·|e1_k| + a_out·|e2_k|` must
///   fit within amax_k. It overlaps the two motions twice as long as a ramp corner.
/// - a **boosted corner** ([`OverlapCorner::boosted`], `window = t_out + t_in`): the middle
///   state is free instead. Over `t_out` the deceleration ramps from `a_in` to `peaks[0]`
///   while the outgoing acceleration ramps from zero to `peaks[1]`; over `t_in` the first
///   ramps to zero and the second to `a_out`. Per joint the acceleration is linear in each
///   phase, so it stays within amax_k when the middle state does, and the phases are as long
///   as the joint with the largest change of acceleration needs. On a shallow turn the two
///   motions nearly cancel on every joint, so the middle state can lie far beyond either
///   line's own limit (up to 4× in the candidates), which turns the velocity quickly; on a
///   sharp one it lies below the lines' values, as far out on the joint box as it allows.
///   The reference optimum's corners have this shape (docs/otg.md, gap 1).
///
/// All keep the reversing joints' acceleration through the corner instead of ramping it to
/// zero twice, which is the shape of the time-optimal corners the reference optimizer finds
/// (docs/otg.md). Per joint the motion is piecewise cubic with breaks at `window − t_in` and
/// `t_out` ([`TwoMotion::phases`]), so its peaks are exact ([`cubic_peaks`]).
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
    /// Zero, or for a *boosted* corner the peaks (deceleration, acceleration) the two
    /// motions reach inside the window: over `t_out` the incoming deceleration ramps from
    /// `a_in` to `peaks[0]` while the outgoing acceleration ramps from 0 to `peaks[1]`, then
    /// over `t_in` the first ramps to 0 and the second to `a_out`. Where the two nearly
    /// cancel on every joint (a shallow turn) the joint box has room for more than either
    /// line's own limit.
    pub peaks: [f64; 2],
}

/// One phase of a two-motion corner ([`TwoMotion`]): both motions at constant jerk.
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
            peaks: [0.0; 2],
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
            peaks: [0.0; 2],
        }
    }

    /// A boosted corner (see [`OverlapCorner::peaks`]): the first phase lasts `t_first`
    /// (stored as `t_out`), the second `t_second` (stored as `t_in`).
    pub fn boosted(
        a_in: f64,
        a_out: f64,
        peaks: [f64; 2],
        t_first: f64,
        t_second: f64,
    ) -> OverlapCorner {
        OverlapCorner {
            a_in,
            a_out,
            t_in: t_second,
            t_out: t_first,
            window: t_first + t_second,
            peaks,
        }
    }

    fn is_boosted(&self) -> bool {
        self.peaks[0] > 0.0
    }

    /// The incoming motion's speed where the window starts.
    fn entry_speed(&self) -> f64 {
        let (a, t) = (self.a_in, self.t_in);
        if self.is_boosted() {
            let px = self.peaks[0];
            0.5 * (a + px) * self.t_out + 0.5 * px * t
        } else {
            a * (0.5 * t + self.holds().0)
        }
    }

    /// How long the incoming motion holds its deceleration, and the outgoing its acceleration.
    fn holds(&self) -> (f64, f64) {
        (
            (self.window - self.t_in).max(0.0),
            (self.window - self.t_out).max(0.0),
        )
    }
}

impl TwoMotion for OverlapCorner {
    fn window(&self) -> f64 {
        self.window
    }

    /// Distance before the corner, speed and signed acceleration along the incoming segment
    /// where the window starts.
    fn tail(&self) -> [f64; 3] {
        let (h, _) = self.holds();
        let (a, t) = (self.a_in, self.t_in);
        if self.is_boosted() {
            return [self.incoming().last().p, self.entry_speed(), -a];
        }
        [
            a * (t * t / 6.0 + 0.5 * t * h + 0.5 * h * h),
            a * (0.5 * t + h),
            -a,
        ]
    }

    /// Distance after the corner, speed and acceleration along the outgoing segment where
    /// the window ends.
    fn head(&self) -> [f64; 3] {
        if self.is_boosted() {
            let end = self.outgoing().last();
            return [end.p, end.v, end.a];
        }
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
    fn incoming(&self) -> Profile {
        let mut p = Profile::new(Pva {
            p: 0.0,
            v: self.entry_speed(),
            a: -self.a_in,
        });
        // Two pushes into an empty profile cannot exhaust its capacity.
        if self.is_boosted() {
            let peak = self.peaks[0];
            let _ = p.push(-(peak - self.a_in) / self.t_out, self.t_out);
            let _ = p.push(peak / self.t_in, self.t_in);
        } else {
            let _ = p.push(0.0, self.holds().0);
            let _ = p.push(self.a_in / self.t_in, self.t_in);
        }
        p
    }

    /// The outgoing motion over the window as a 1-D profile of the arc length from the
    /// corner: the first ramp from rest, then the hold.
    fn outgoing(&self) -> Profile {
        let mut p = Profile::new(Pva::default());
        // Two pushes into an empty profile cannot exhaust its capacity.
        if self.is_boosted() {
            let peak = self.peaks[1];
            let _ = p.push(peak / self.t_out, self.t_out);
            let _ = p.push(-(peak - self.a_out) / self.t_in, self.t_in);
            return p;
        }
        let _ = p.push(self.a_out / self.t_out, self.t_out);
        let _ = p.push(0.0, self.holds().1);
        p
    }
}

/// Most phases of a two-motion corner. Both kinds break at three times at most: an
/// [`OverlapCorner`] where the incoming ramp starts, where the outgoing ramp ends and at the
/// window's end; an [`AccelBlend`] where g' reaches its peak, where it leaves it and at the
/// end (X and Y change their jerks together).
pub const MAX_PHASES: usize = 3;

/// A corner piece made of two 1-D motions over one window: the incoming segment's arc
/// length X (from the window's start; it comes to rest on the corner) along e1 and the
/// outgoing segment's Y (from rest on the corner) along e2. Relative to the corner the
/// position is `(X − tail)·e1 + Y·e2`. Both are piecewise constant-jerk, so the phases
/// between their breaks are exact pieces of the trajectory, with exact per-joint peaks.
pub trait TwoMotion {
    /// Window duration.
    fn window(&self) -> f64;
    /// Distance before the corner, speed and signed acceleration along the incoming
    /// segment where the window starts.
    fn tail(&self) -> [f64; 3];
    /// Distance after the corner, speed and acceleration along the outgoing segment where
    /// the window ends.
    fn head(&self) -> [f64; 3];
    /// The incoming motion X over the window, from arc length 0 at the window's start.
    fn incoming(&self) -> Profile;
    /// The outgoing motion Y over the window, from rest at arc length 0 on the corner.
    fn outgoing(&self) -> Profile;

    /// The window split where either motion changes its jerk, with the number of phases.
    fn phases(&self) -> ([OverlapPhase; MAX_PHASES], usize) {
        let (inc, out) = (self.incoming(), self.outgoing());
        let w = self.window();
        let mut cuts = [w; 2 * MAX_PHASES];
        let mut nc = 0;
        for p in [&inc, &out] {
            for i in 0..p.len() {
                if let Some((t0, d, _, _)) = p.segment(i)
                    && nc < cuts.len()
                {
                    cuts[nc] = (t0 + d).min(w);
                    nc += 1;
                }
            }
        }
        cuts[..nc].sort_by(f64::total_cmp);
        let mut phases = [OverlapPhase::default(); MAX_PHASES];
        let mut n = 0;
        let mut t0 = 0.0;
        for (i, &cut) in cuts[..nc].iter().enumerate() {
            // Phases shorter than rounding are merged into the next; the last one ends
            // the window.
            let last = i + 1 == nc || n + 1 == MAX_PHASES;
            let t1 = if last { w } else { cut };
            if t1 - t0 <= 1e-12 * w && !(last && n == 0) {
                if last {
                    // The window's end within rounding of a break: the phase before ends it.
                    phases[n - 1].dur = w - phases[n - 1].t0;
                    break;
                }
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
            if last {
                break;
            }
        }
        (phases, n)
    }

    /// The largest `[|v|, |a|, |j|]` over the window of a joint whose unit-direction
    /// components are `e1k`, `e2k` (exact, per phase).
    fn joint_peaks(&self, e1k: f64, e2k: f64) -> [f64; 3] {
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

    /// An upper bound of the weighted corridor deviation over the window:
    /// [`DEVIATION_SAMPLES`] equally spaced times and the second-order gap of
    /// `sampled_bound`, with the weighted joint acceleration bounded by
    /// `max|X''|·|W e1| + max|Y''|·|W e2|`.
    fn deviation_bound(&self, g: &CornerGeometry) -> f64 {
        let (inc, out) = (self.incoming(), self.outgoing());
        let tail = self.tail()[0];
        let h = self.window() / (DEVIATION_SAMPLES - 1) as f64;
        let acc = inc.peaks()[1] * g.g11.sqrt() + out.peaks()[1] * g.g22.sqrt();
        sampled_bound(g, DEVIATION_SAMPLES, h, acc, |i| {
            let tau = i as f64 * h;
            (inc.at(tau).p - tail, out.at(tau).p)
        })
    }
}

/// An *accelerating blend*: the joint velocity turns from `e1` to `e2` while the path speed
/// changes at the constant rate `a` (either sign), so the line pieces on either side keep
/// their acceleration instead of ramping it to zero as a blend's must.
///
/// # Behavior
/// The joint velocity is `c(τ)·e1 + g(τ)·(e2 − e1)`, with the common speed `c = v0 + a·τ`
/// and the turned speed g, which rises from 0 (with g' = 0) to `c(T)` (with g' = a) with
/// the time-optimal trapezoid of g' (jerk +J, hold at the peak, −J). In the oblique
/// coordinates `X' = c − g` and `Y' = g`. Per joint the acceleration is
/// `a·e1_k + g'·Δe_k`, linear in g' (within amax when it is at both ends of g's range,
/// [`AccelBlend::turn_range`]), and the jerk `g''·Δe_k`. With a = 0 it is a blend at v0.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct AccelBlend {
    /// Speed along the incoming segment where the window starts (≥ 0).
    pub v0: f64,
    /// Rate of change of the path speed through the corner.
    pub a: f64,
    /// Peak of g'.
    pub peak: f64,
    /// |g''| on its ramps.
    pub jerk: f64,
    /// How long g' holds its peak.
    pub hold: f64,
}

impl AccelBlend {
    /// The accelerating blend entered at speed `v0` with rate `a`, under g' ≤ `g_acc` and
    /// |g''| ≤ `g_jerk`, or `None` when g cannot end at the common speed with slope `a`
    /// (the common speed would fall below zero first).
    pub fn new(v0: f64, a: f64, g_acc: f64, g_jerk: f64) -> Option<AccelBlend> {
        if !(v0 >= 0.0 && g_acc > a.max(0.0) && g_jerk > 0.0 && g_jerk.is_finite()) {
            return None;
        }
        let j = g_jerk;
        // With the peak P, a hold h and the ramps P/J and (P − a)/J, g(T) = c(T) gives
        // h·(P − a) = v0 − ((P − a)² − a²/2)/J.
        let hold_at = |p: f64| (v0 - ((p - a) * (p - a) - 0.5 * a * a) / j) / (p - a);
        let (peak, hold) = if hold_at(g_acc) >= 0.0 {
            (g_acc, hold_at(g_acc))
        } else {
            (a + (j * v0 + 0.5 * a * a).max(0.0).sqrt(), 0.0)
        };
        let b = AccelBlend {
            v0,
            a,
            peak,
            jerk: j,
            hold,
        };
        let w = b.window();
        (peak >= 0.0 && peak > a && w > 0.0 && w.is_finite() && v0 + a * w >= 0.0).then_some(b)
    }

    /// The turned speed g as a profile (position ∫g, velocity g, acceleration g').
    fn turned(&self) -> Profile {
        let mut p = Profile::new(Pva::default());
        // Three pushes into an empty profile cannot exhaust its capacity.
        let _ = p.push(self.jerk, self.peak / self.jerk);
        let _ = p.push(0.0, self.hold);
        let _ = p.push(-self.jerk, (self.peak - self.a) / self.jerk);
        p
    }

    /// The range of g' over the window: from min(0, a) to the peak.
    pub fn turn_range(&self) -> (f64, f64) {
        (self.a.min(0.0), self.peak)
    }
}

impl TwoMotion for AccelBlend {
    fn window(&self) -> f64 {
        (2.0 * self.peak - self.a) / self.jerk + self.hold
    }

    fn tail(&self) -> [f64; 3] {
        let t = self.window();
        let d = self.v0 * t + 0.5 * self.a * t * t - self.turned().last().p;
        [d, self.v0, self.a]
    }

    fn head(&self) -> [f64; 3] {
        let t = self.window();
        [self.turned().last().p, self.v0 + self.a * t, self.a]
    }

    fn incoming(&self) -> Profile {
        // X'' = a − g', so X''' = −g''.
        let mut p = Profile::new(Pva {
            p: 0.0,
            v: self.v0,
            a: self.a,
        });
        // Three pushes into an empty profile cannot exhaust its capacity.
        let _ = p.push(-self.jerk, self.peak / self.jerk);
        let _ = p.push(0.0, self.hold);
        let _ = p.push(self.jerk, (self.peak - self.a) / self.jerk);
        p
    }

    fn outgoing(&self) -> Profile {
        self.turned()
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

    /// A ramp corner, a staggered one with unequal ramps, two boosted ones and accelerating
    /// blends (speeding up with a hold at the peak of g', slowing down without).
    fn two_motion_corners() -> Vec<Box<dyn TwoMotion>> {
        let mut out: Vec<Box<dyn TwoMotion>> = vec![
            Box::new(OverlapCorner::ramp(2.5, 3.0, 0.25)),
            Box::new(OverlapCorner::staggered(2.0, 1.5, 0.3, 0.2)),
            // Boosted above both lines' values, and with peaks below them.
            Box::new(OverlapCorner::boosted(2.0, 1.5, [3.0, 2.5], 0.2, 0.3)),
            Box::new(OverlapCorner::boosted(2.0, 1.5, [1.0, 0.8], 0.15, 0.25)),
        ];
        let speeding = AccelBlend::new(0.3, 0.8, 2.0, 20.0).unwrap();
        assert!(speeding.hold > 0.0);
        let slowing = AccelBlend::new(0.4, -0.6, 5.0, 15.0).unwrap();
        assert!(slowing.hold == 0.0);
        out.push(Box::new(speeding));
        out.push(Box::new(slowing));
        out
    }

    #[test]
    fn a_two_motion_corner_meets_its_line_pieces_in_their_end_states() {
        for r in two_motion_corners() {
            let (inc, out) = (r.incoming(), r.outgoing());
            // Incoming: from the tail state to rest, exactly the tail's distance on.
            let [d_in, v_in, a_in] = r.tail();
            let (s, e) = (inc.first(), inc.last());
            assert!(s.v == v_in && s.a == a_in);
            assert!((e.p - d_in).abs() < 1e-14 && e.v.abs() < 1e-14 && e.a.abs() < 1e-12);
            // Outgoing: from rest to the head state, over the same window.
            let head = r.head();
            assert!((out.duration() - r.window()).abs() < 1e-14);
            assert!((inc.duration() - r.window()).abs() < 1e-14);
            let e = out.last();
            assert!((e.p - head[0]).abs() < 1e-14);
            assert!((e.v - head[1]).abs() < 1e-14 && (e.a - head[2]).abs() < 1e-12);
            // The phases tile the window, in the two motions' states.
            let (ph, n) = r.phases();
            assert!((1..=MAX_PHASES).contains(&n));
            let mut t = 0.0;
            for p in &ph[..n] {
                assert!((p.t0 - t).abs() < 1e-15);
                assert_eq!(p.inc, inc.at(p.t0));
                assert_eq!(p.out, out.at(p.t0));
                // Constant jerk over the phase.
                for f in [0.01, 0.5, 0.99] {
                    assert_eq!(inc.jerk_at(p.t0 + f * p.dur), p.inc_jerk);
                    assert_eq!(out.jerk_at(p.t0 + f * p.dur), p.out_jerk);
                }
                t += p.dur;
            }
            assert!((t - r.window()).abs() < 1e-15);
        }
    }

    #[test]
    fn an_accelerating_blend_turns_the_velocity_at_a_constant_rate_of_speed() {
        let b = AccelBlend::new(0.3, 0.8, 2.0, 20.0).unwrap();
        let (inc, out) = (b.incoming(), b.outgoing());
        for i in 0..=100 {
            let t = b.window() * i as f64 / 100.0;
            // X' + Y' is the common speed, X'' + Y'' its rate.
            let (x, y) = (inc.at(t), out.at(t));
            assert!((x.v + y.v - (0.3 + 0.8 * t)).abs() < 1e-12);
            assert!((x.a + y.a - 0.8).abs() < 1e-12);
        }
        let (lo, hi) = b.turn_range();
        assert!(lo == 0.0 && hi == 2.0);
        // Slowing down so much that the speed would reach zero first: none.
        assert!(AccelBlend::new(0.01, -3.0, 5.0, 15.0).is_none());
    }

    #[test]
    fn a_two_motion_corners_peaks_and_deviation_bound_cover_dense_samples() {
        // 60° turn, unit weights, unit segments.
        let g = unshifted(&[1.0, 0.0], &[0.5, 0.75f64.sqrt()]);
        for r in two_motion_corners() {
            let (inc, out) = (r.incoming(), r.outgoing());
            let n = 20_000;
            let at = |i: usize| r.window() * i as f64 / n as f64;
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
                // The acceleration peaks at a kink, where a sample may miss it by j·h.
                assert!(seen[1] >= peak[1] * (1.0 - 1e-4), "{e1k} {e2k}: a peak");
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
            // The bound is second order: within the gap of its sample spacing.
            let h = r.window() / (DEVIATION_SAMPLES - 1) as f64;
            let acc = inc.peaks()[1] + out.peaks()[1];
            assert!(bound <= worst + acc * h * h, "{bound} vs {worst}");
        }
    }
}
