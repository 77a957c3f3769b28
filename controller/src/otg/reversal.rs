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

use super::family::Dof;
use super::profile::{Profile, Pva};
use super::roots::{Param, Roots, Shape, find_roots_piecewise};

/// Nothing is known of the reversal family's shape: every piece is sampled, densely. On
/// 1.85 M seeded random cases, 6 intervals missed the shortest common duration in 6 of them
/// (up to 10 % longer), 32 in 2 (up to 24 %), 8 in 1, and 12 and 24 in none (the test
/// `reversal_solves_at_blocked_durations_find_the_shortest_common_duration` keeps two). The
/// path is rare: a joint whose components miss a candidate duration.
const REVERSAL_SHAPE: Shape = Shape {
    samples: 12,
    ..Shape::UNKNOWN
};
use super::step1::{pos_tol, touch_tol};

/// A member of the family: direction, branch and reversal acceleration (mirrored frame).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Reversal {
    /// +1 or −1: the frame mirror.
    pub sigma: f64,
    /// true: a1 >= a3 (the first peak is the larger, and the one that saturates).
    pub first_big: bool,
    /// The reversal acceleration a2.
    pub a2: f64,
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
        let mut add = |x: f64| {
            if x.is_finite() && nb < br.len() {
                br[nb] = x.clamp(-am, am);
                nb += 1;
            }
        };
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
        let br = &mut br[..nb];
        // Insertion sort (at most 11 values; the std sorts may allocate scratch space).
        for i in 1..br.len() {
            let mut k = i;
            while k > 0 && br[k - 1] > br[k] {
                br.swap(k - 1, k);
                k -= 1;
            }
        }
        for first_big in [true, false] {
            let mut f = |x: Param| {
                residual(
                    d,
                    Reversal {
                        sigma,
                        first_big,
                        a2: x.x(),
                    },
                    t,
                )
            };
            let mut roots = Roots::default();
            // No monotone part is known: every piece is sampled.
            find_roots_piecewise(&mut f, None, br, &REVERSAL_SHAPE, tol, touch, &mut roots);
            for x in roots.as_slice() {
                let r = Reversal {
                    sigma,
                    first_big,
                    a2: x.x(),
                };
                if check(d, r, t) {
                    return Some(r);
                }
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
