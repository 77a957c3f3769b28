//! The step-2 family with a free reversal acceleration: profiles of an exact duration T
//! whose acceleration need not pass through zero in the middle.
//!
//! In the frame mirrored by σ the jerk pattern is (+J, −J, +J, −J): the acceleration goes
//! a0 → a1 → a2 → a3 → af, where a2 (the *reversal acceleration*) is free. The cruise family
//! is the special case a2 = 0 with a cruise at a = 0; without the cruise, a2 ≠ 0 gives the
//! durations between cruise components that the cruise family cannot reach.
//!
//! With S = (T·J + a0 + af)/2 and C = J(vf − v0) + (a0² + af²)/2 (mirrored), the duration and
//! velocity conditions read
//!   a1 + a3 − a2 = S,   a1² + a3² − a2² = C,
//! so for a given a2 the peaks a1, a3 are the two roots of one quadratic
//! (m = S + a2, q = C + a2², D = 2q − m²: a1,3 = (m ± √D)/2). When the larger peak exceeds
//! amax it saturates: that peak is amax with a coast c, and the other is
//! A − √(2A² − 2Am + q), c = 2(m − A − other)/J (continuous with the unsaturated branch at
//! c = 0). What remains is the position, a function of a2 alone: a 1-D root search on
//! [−amax, amax], split at the analytic breakpoints (D = 0, saturation, a1 = a0, a3 = af,
//! 0, a0, af). Every candidate is integrated and checked (end state, duration, acceleration
//! within the limits, velocity at every zero crossing of the acceleration within the limits)
//! before it is accepted, so the family needs no trust in the algebra.
//!
//! The family is closed under "the rest of a profile": a state on its first or second arc
//! lies on a member of the same family (with a shorter first arc, or a1 = a0), which keeps
//! the 1 kHz re-plan loop reproducing itself for a non-limiting joint on such a profile.
//!
//! **The free-coast patterns** ([`Pattern::CoastBack`], [`Pattern::CoastOn`]) are searched too:
//! (+J, [coast at amax], −J, coast at a level c below the limit, ±J), mirrored by σ. Ruckig
//! synchronizes with them where neither the cruise family nor the reversal reaches the
//! duration: a random campaign against Ruckig found 533 of 1.51 M cases up to 5× longer
//! without them, and 9 (up to 1.27×) with them (docs/otg.md). For a given c the duration and velocity conditions give the
//! peak in closed form, a1 = c + √D with D linear (back: the last arc turns, +J) or
//! quadratic (on: it continues, −J) in c. A peak beyond amax saturates with a coast ta from
//! one linear equation. The position is again a function of c alone, and candidates pass the
//! same integration check.
//!
//! Their search runs on its own breakpoints in c, each pattern on its side of af (its last
//! arc rises to af from below for back, falls to it for on): ±amax, a0, af, where a peak
//! reaches amax, and where a peak discriminant vanishes. A vanishing discriminant is a square-root edge of
//! the residual, steep enough that a root beside it and another one further in fall into one
//! sampling interval (re-plan cases 477657, 668755, 924140), so points 10⁻¹ to 10⁻⁴·amax
//! inside each edge are breakpoints too. The members exactly at those edges (the peak is the
//! coast level: +J, coast c, ±J) and the patterns' tails (what remains once the peak has
//! passed: −J to c, the coast, the last arc; or the coast already reached) are isolated
//! durations, so they are tried in closed form: the 1 kHz re-plan loop lands on all of them
//! from its own output.

use super::family::Dof;
use super::profile::{Profile, Pva};
use super::roots::{Param, Roots, Shape, find_roots, find_roots_piecewise};

/// Nothing is known of the reversal family's shape: every piece is sampled, densely. On
/// 1.85 M seeded random cases, 6 intervals missed the shortest common duration in 6 of them
/// (up to 10 % longer), 32 in 2 (up to 24 %), 8 in 1, and 12 and 24 in none (the test
/// `reversal_solves_at_blocked_durations_find_the_shortest_common_duration` keeps two). The
/// path is rare: a joint whose components miss a candidate duration.
const REVERSAL_SHAPE: Shape = Shape {
    samples: 12,
    ..Shape::UNKNOWN
};
/// Sampling intervals of a free-coast piece away from the square-root edges.
const COAST_SAMPLES: usize = 12;
/// Sampling intervals of a free-coast piece between an edge and its refinement points.
const EDGE_SAMPLES: usize = 8;
/// Refinement points inside each square-root edge, in units of amax, outermost first.
const EDGE_REFINEMENT: [f64; 4] = [1e-1, 1e-2, 1e-3, 1e-4];
use super::step1::{pos_tol, touch_tol};

/// Which jerk pattern a member follows.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Pattern {
    /// (+J, −J, +J, −J) with the reversal acceleration a2.
    Reversal,
    /// (+J, \[amax\], −J, coast at c, +J): the last arc turns back.
    CoastBack,
    /// (+J, \[amax\], −J, coast at c, −J): the last arc goes on.
    CoastOn,
    /// What remains of [`Pattern::CoastBack`] once its peak has passed: (−J, coast at c, +J)
    /// from a0 itself, c fixed by the duration and velocity conditions (a profile tail).
    TailBack,
    /// What remains of [`Pattern::CoastOn`] once its peak has passed: (−J, coast at c, −J).
    TailOn,
}

/// A member of the family: direction, branch and free acceleration (mirrored frame).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Reversal {
    /// +1 or −1: the frame mirror.
    pub sigma: f64,
    /// For [`Pattern::Reversal`]: a1 >= a3 (the first peak is the larger, and the one that
    /// saturates). Unused by the coast shapes.
    pub first_big: bool,
    /// The reversal acceleration a2, or the coast level c.
    pub a2: f64,
    /// The jerk pattern.
    pub shape: Pattern,
}

/// Appends `x`, clamped to [−am, am], when finite and there is room.
fn push_clamped(buf: &mut [f64], n: &mut usize, x: f64, am: f64) {
    if x.is_finite() && *n < buf.len() {
        buf[*n] = x.clamp(-am, am);
        *n += 1;
    }
}

/// Sorts a few values in place (insertion sort; the std sorts may allocate scratch space).
fn sort_small(v: &mut [f64]) -> &[f64] {
    for i in 1..v.len() {
        let mut k = i;
        while k > 0 && v[k - 1] > v[k] {
            v.swap(k - 1, k);
            k -= 1;
        }
    }
    v
}

/// Up to six phases (jerk in the mirrored frame, duration): arc, coast, arc, arc, coast, arc.
type Phases = [(f64, f64); 6];

/// The mirrored constants (v0, a0, vf, af, pd).
#[inline]
fn mirrored(d: &Dof, sigma: f64) -> (f64, f64, f64, f64, f64) {
    (
        sigma * d.start.v,
        sigma * d.start.a,
        sigma * d.target.v,
        sigma * d.target.a,
        sigma * d.pd,
    )
}

/// The phases of the member (sigma, first_big, a2) of duration `t`. Out-of-domain parameters
/// give clamped (continuous, but inconsistent) phases; [`check`] rejects those.
#[inline]
fn phases(d: &Dof, r: Reversal, t: f64) -> Phases {
    if r.shape != Pattern::Reversal {
        return coast_phases(d, r, t);
    }
    let (j, am) = (d.jmax, d.amax);
    let (_, a0, _, af, _) = mirrored(d, r.sigma);
    let (v0, vf) = (r.sigma * d.start.v, r.sigma * d.target.v);
    let c = j * (vf - v0) + 0.5 * (a0 * a0 + af * af);
    let s = 0.5 * (t * j + a0 + af);
    let a2 = r.a2;
    let m = s + a2;
    let q = c + a2 * a2;
    let root = (2.0 * q - m * m).max(0.0).sqrt();
    let (mut big, mut small) = (0.5 * (m + root), 0.5 * (m - root));
    let mut coast = 0.0;
    if big > am {
        big = am;
        small = am - (2.0 * am * am - 2.0 * am * m + q).max(0.0).sqrt();
        coast = (2.0 * (m - am - small) / j).max(0.0);
    }
    let (a1, a3, c1, c3) = if r.first_big {
        (big, small, coast, 0.0)
    } else {
        (small, big, 0.0, coast)
    };
    let pos = |x: f64| x.max(0.0);
    [
        (j, pos((a1 - a0) / j)),
        (0.0, c1),
        (-j, pos((a1 - a2) / j)),
        (j, pos((a3 - a2) / j)),
        (0.0, c3),
        (-j, pos((a3 - af) / j)),
    ]
}

/// The phases of a free-coast member (coast level `r.a2`) of duration `t`: arc to the peak
/// a1, coast ta at amax (when a1 saturates), arc to c, coast at c, arc to af. Out-of-domain
/// levels give clamped phases; [`check`] rejects those.
#[inline]
fn coast_phases(d: &Dof, r: Reversal, t: f64) -> Phases {
    let (j, am) = (d.jmax, d.amax);
    let (v0, a0, vf, af, _) = mirrored(d, r.sigma);
    let (dv, c) = (vf - v0, r.a2);
    let back = matches!(r.shape, Pattern::CoastBack | Pattern::TailBack);
    if matches!(r.shape, Pattern::TailBack | Pattern::TailOn) {
        let t2 = (a0 - c) / j;
        let t4 = if back { af - c } else { c - af } / j;
        let pos = |x: f64| x.max(0.0);
        return [
            (-j, pos(t2)),
            (0.0, pos(t - pos(t2) - pos(t4))),
            (if back { j } else { -j }, pos(t4)),
            (0.0, 0.0),
            (0.0, 0.0),
            (0.0, 0.0),
        ];
    }
    // a1² − 2c·a1 + B = 0 from the duration and velocity conditions (docs above); the peak is
    // the root above c.
    let disc = if back {
        j * dv - j * c * t - c * (a0 - af) - 0.5 * (af * af - a0 * a0)
    } else {
        c * c - j * c * t - c * (a0 + af) + 0.5 * (a0 * a0 + af * af) + j * dv
    };
    let mut a1 = c + disc.max(0.0).sqrt();
    let mut ta = 0.0;
    if a1 > am && am > c {
        a1 = am;
        // The same conditions with the peak held at amax for ta.
        ta = if back {
            dv - (2.0 * am * am - a0 * a0 + af * af) / (2.0 * j) - c * c / j - c * t
                + c * (2.0 * am - a0 + af) / j
        } else {
            dv - (2.0 * am * am - a0 * a0 - af * af) / (2.0 * j) - c * t
                + c * (2.0 * am - a0 - af) / j
        } / (am - c);
    }
    let (t1, t2) = ((a1 - a0) / j, (a1 - c) / j);
    let t4 = if back { af - c } else { c - af } / j;
    let pos = |x: f64| x.max(0.0);
    let tc = t - pos(t1) - pos(ta) - pos(t2) - pos(t4);
    [
        (j, pos(t1)),
        (0.0, pos(ta)),
        (-j, pos(t2)),
        (0.0, pos(tc)),
        (if back { j } else { -j }, pos(t4)),
        (0.0, 0.0),
    ]
}

/// Integrates the phases in the mirrored frame from (0, v0, a0): (end state, duration,
/// velocity extremes at the acceleration's zero crossings within the phases).
#[inline]
fn integrate(d: &Dof, sigma: f64, ph: &Phases) -> (Pva, f64, f64) {
    let mut s = Pva {
        p: 0.0,
        v: sigma * d.start.v,
        a: sigma * d.start.a,
    };
    let mut t = 0.0;
    let mut vext = 0.0f64;
    for &(jj, tt) in ph {
        if tt <= 0.0 {
            continue;
        }
        // A zero crossing of a inside a jerk phase is a velocity extremum.
        if jj != 0.0 {
            let tz = -s.a / jj;
            if tz > 0.0 && tz < tt {
                vext = vext.max(s.advance(jj, tz).v.abs());
            }
        }
        s = s.advance(jj, tt);
        t += tt;
    }
    (s, t, vext)
}

/// Position residual (real frame) of the member, for root finding.
#[inline]
fn residual(d: &Dof, r: Reversal, t: f64) -> f64 {
    let ph = phases(d, r, t);
    let (e, _, _) = integrate(d, r.sigma, &ph);
    r.sigma * e.p - d.pd
}

/// Whether the member is a valid profile of duration `t` onto the target.
fn check(d: &Dof, r: Reversal, t: f64) -> bool {
    let ph = phases(d, r, t);
    let (e, dur, vext) = integrate(d, r.sigma, &ph);
    let (_, _, vf, af, _) = mirrored(d, r.sigma);
    let vs = d.vmax + d.start.v.abs() + d.target.v.abs();
    let ok_p = (r.sigma * e.p - d.pd).abs() <= touch_tol(d);
    let ok_v = (e.v - vf).abs() <= 1e-12 * vs;
    let ok_a = (e.a - af).abs() <= 1e-12 * d.amax;
    let ok_t = (dur - t).abs() <= 1e-12 * (1.0 + t);
    let ok_lim = vext <= d.vmax * (1.0 + 1e-12) && r.a2.abs() <= d.amax * (1.0 + 1e-12);
    ok_p && ok_v && ok_a && ok_t && ok_lim
}

/// Finds a member of duration `t` (relative to the start of `d`), if one exists.
///
/// # Performance
/// Two directions × two branches × up to 11 pieces of sampled root finding: tens of µs in
/// the worst case. It runs only for a joint whose cruise components miss the candidate.
pub fn solve(d: &Dof, t: f64) -> Option<Reversal> {
    if !(t > 0.0 && t.is_finite()) {
        return None;
    }
    let (j, am) = (d.jmax, d.amax);
    let tol = pos_tol(d);
    let touch = touch_tol(d);
    for sigma in [1.0, -1.0] {
        let (v0, a0, vf, af, _) = mirrored(d, sigma);
        let c = j * (vf - v0) + 0.5 * (a0 * a0 + af * af);
        let s = 0.5 * (t * j + a0 + af);
        // Breakpoints in a2 where the branch structure changes.
        let mut br = [0.0f64; 11];
        let mut nb = 0;
        let mut add = |x: f64| push_clamped(&mut br, &mut nb, x, am);
        add(-am);
        add(am);
        add(0.0);
        add(a0);
        add(af);
        let disc = 2.0 * (s * s - c);
        if disc >= 0.0 {
            add(s - disc.sqrt());
            add(s + disc.sqrt());
        }
        // Where a peak equals the level l (saturation at amax, a1 = a0, a3 = af): linear in a2.
        for l in [am, a0, af] {
            let den = 2.0 * (s - l);
            if den != 0.0 {
                add((c - l * l - (s - l) * (s - l)) / den);
            }
        }
        let br = sort_small(&mut br[..nb]);
        // The coast patterns' kinks in the level c: the ends, a0 and af; where the back
        // pattern's peak discriminant vanishes (linear) and its peak reaches amax
        // (quadratic); where the on pattern's discriminant vanishes (quadratic) and its peak
        // reaches amax (linear).
        let dv = vf - v0;
        let (wb, won) = (t * j + a0 - af, t * j + a0 + af);
        let mut brc = [0.0f64; 24];
        let mut nc = 0;
        let mut addc = |x: f64| push_clamped(&mut brc, &mut nc, x, am);
        for x in [-am, am, a0, af] {
            addc(x);
        }
        // A discriminant's zero is a square-root edge of the residual, steep enough to hide
        // two roots within one sampling interval: (edge, side of the domain).
        let mut edges = [(f64::NAN, 0.0); 3];
        if wb != 0.0 {
            edges[0] = ((j * dv - 0.5 * (af * af - a0 * a0)) / wb, -wb.signum());
        }
        let qon = won * won - 2.0 * (a0 * a0 + af * af + 2.0 * j * dv);
        if qon >= 0.0 {
            edges[1] = (0.5 * (won - qon.sqrt()), -1.0);
            edges[2] = (0.5 * (won + qon.sqrt()), 1.0);
        }
        if 2.0 * am != won {
            addc((am * am - 0.5 * (a0 * a0 + af * af) - j * dv) / (2.0 * am - won));
        }
        let pb = wb - 2.0 * am;
        let db = pb * pb - 4.0 * (am * am + 0.5 * (af * af - a0 * a0) - j * dv);
        if db >= 0.0 {
            addc(0.5 * (-pb - db.sqrt()));
            addc(0.5 * (-pb + db.sqrt()));
        }
        // Each edge, and points ever closer to it inside its domain.
        for (e, side) in edges {
            if e.is_finite() && e.abs() < am {
                addc(e);
                for off in EDGE_REFINEMENT {
                    let x = e + side * off * am;
                    if x.abs() < am {
                        addc(x);
                    }
                }
            }
        }
        let brc = sort_small(&mut brc[..nc]);
        let members = [
            (Pattern::Reversal, true),
            (Pattern::Reversal, false),
            (Pattern::CoastBack, true),
            (Pattern::CoastOn, true),
        ];
        for (shape, first_big) in members {
            let mut f = |x: Param| {
                residual(
                    d,
                    Reversal {
                        sigma,
                        first_big,
                        a2: x.x(),
                        shape,
                    },
                    t,
                )
            };
            let mut roots = Roots::default();
            if shape == Pattern::Reversal {
                // No monotone part is known: every piece is sampled.
                find_roots_piecewise(&mut f, None, br, &REVERSAL_SHAPE, tol, touch, &mut roots);
            } else {
                // The pieces between an edge and its refinement points are narrow and the
                // residual there is close to a + b·√(distance): a few samples do.
                let near = |x: f64| {
                    edges
                        .iter()
                        .any(|&(e, _)| (x - e).abs() <= EDGE_REFINEMENT[0] * am * (1.0 + 1e-9))
                };
                // The last arc runs from c to af: up for the back pattern (c <= af), down for
                // the on pattern (c >= af). Beyond that its phases are clamped and
                // inconsistent, so the search stays on its side of af (a breakpoint).
                let afc = af.clamp(-am, am);
                let mut f_end = None;
                for w in brc.windows(2) {
                    let (lo, hi) = (w[0], w[1]);
                    let side = if shape == Pattern::CoastBack {
                        hi <= afc
                    } else {
                        lo >= afc
                    };
                    if hi <= lo || !side {
                        f_end = None;
                        continue;
                    }
                    let n = if near(lo) && near(hi) {
                        EDGE_SAMPLES
                    } else {
                        COAST_SAMPLES
                    };
                    f_end = Some(find_roots(&mut f, lo, hi, n, tol, touch, &mut roots, f_end));
                }
            }
            for x in roots.as_slice() {
                let r = Reversal {
                    sigma,
                    first_big,
                    a2: x.x(),
                    shape,
                };
                if check(d, r, t) {
                    return Some(r);
                }
            }
        }
        // The coast patterns' tails, in closed form: with the first arc −J from a0 to c and
        // the coast tc the rest of T, the velocity condition is quadratic in c (back) or
        // linear (on). The re-plan loop lands on these from its own output.
        let qb = t * j - a0 - af;
        let cb = 0.5 * (a0 * a0 + af * af) - j * dv;
        let disc = qb * qb - 4.0 * cb;
        let den = t - (a0 - af) / j;
        let tails = [
            (Pattern::TailBack, 0.5 * (-qb + disc.max(0.0).sqrt())),
            (Pattern::TailBack, 0.5 * (-qb - disc.max(0.0).sqrt())),
            (
                Pattern::TailOn,
                (dv - (a0 * a0 - af * af) / (2.0 * j)) / den,
            ),
            // Already in the coast: c is a0 itself (the solved c differs by rounding).
            (Pattern::TailBack, a0),
            (Pattern::TailOn, a0),
        ];
        // Coast patterns whose peak is the coast level itself (D = 0: +J, coast c, ±J): the
        // edges above, isolated members that a search only brackets by luck.
        let level_peaks = [
            (Pattern::CoastBack, edges[0].0),
            (Pattern::CoastOn, edges[1].0),
            (Pattern::CoastOn, edges[2].0),
        ];
        for (shape, c) in tails.into_iter().chain(level_peaks) {
            let r = Reversal {
                sigma,
                first_big: true,
                a2: c,
                shape,
            };
            if c.is_finite() && check(d, r, t) {
                return Some(r);
            }
        }
    }
    None
}

/// Appends the member `r` of duration `t` to `prof`. Returns false when the capacity is
/// exhausted.
pub fn build(d: &Dof, r: Reversal, t: f64, prof: &mut Profile) -> bool {
    let ph = phases(d, r, t);
    ph.iter().all(|&(jj, tt)| prof.push(r.sigma * jj, tt))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::otg::step1::feasible;

    /// Fixture case 1026, joint 1, at the synchronized duration of joint 0 (Ruckig's
    /// 0.3540254074247563 s): the cruise components miss it, the free-reversal family hits it.
    #[test]
    fn covers_a_duration_the_cruise_family_misses() {
        let start = Pva {
            p: -3.034109821798885,
            v: 1.590719215544131,
            a: -4.712381011400204,
        };
        let target = Pva {
            p: -2.88797483108487,
            v: -0.9170241027979098,
            a: 0.0,
        };
        let d = Dof::new(
            start,
            target,
            2.9881466296265264,
            29.310376870157125,
            110.01634492551217,
        );
        let t = 0.3540254074247563;
        let f = feasible(&d);
        assert!(
            f.find(t, 1e-9).is_none(),
            "the cruise components now contain it"
        );
        let r = solve(&d, t).unwrap();
        let mut prof = Profile::new(start);
        assert!(build(&d, r, t, &mut prof));
        assert!((prof.duration() - t).abs() < 1e-12);
        let e = prof.last();
        assert!((e.p - target.p).abs() < 1e-10 && (e.v - target.v).abs() < 1e-10);
        assert!((e.a - target.a).abs() < 1e-10);
        // A slightly different duration has its own member: a continuum, not an isolated point.
        assert!(solve(&d, t * 1.001).is_some());
    }
}
