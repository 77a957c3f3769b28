//! Step 2: a profile of exactly a given duration for one joint.
//!
//! Within a cruise component [v_lo, v_hi] the residual
//! H_T(v3) = P(v3) + v3·(T − T(v3)) − pd  (the position error of "transfer to v3, cruise for
//! the rest of T, arrive") equals v3·(T − G(v3)), and G is monotone on the component, so H_T
//! changes sign exactly once there: H_T(v_lo) <= 0 <= H_T(v_hi), values known from the
//! component's durations without an evaluation. Newton's method inside that bracket, with
//! the transfers' analytic slopes, finds it without dividing by v3 (well conditioned at
//! v3 = 0), and t3 = T − T(v3) keeps the duration exact. The transfers of the last
//! evaluations are kept, so the profile is built without evaluating the root again. The shape of a non-limiting joint is not unique; this one is the
//! lowest-velocity-change profile of the family, a natural choice for a robot.

use super::family::Dof;
use super::profile::Profile;
use super::roots::{Param, newton_between};
use super::step1::{Component, Kind, pos_tol};
use super::transfer::Transfer;

/// Appends to `prof` the profile of component `c` with duration `t` (relative to the start
/// of `d`). Returns false only on an internal construction failure.
pub fn build(d: &Dof, c: &Component, t: f64, prof: &mut Profile) -> bool {
    match c.kind {
        Kind::Wait => {
            let (dep, arr) = (d.dep(Param::at(0.0)), d.arr(Param::at(0.0)));
            Dof::push_cruise(&dep, &arr, t - dep.dur - arr.dur, prof)
        }
        Kind::Direct(dir) => d.build_direct(dir, prof),
        Kind::Arc { j } => prof.push(j, c.t_lo),
        Kind::Cruise { v_lo, v_hi } => {
            let positive = v_lo.x() + v_hi.x() > 0.0;
            // The parameter end that realizes the shortest / longest duration.
            let (v_short, v_long) = if positive { (v_hi, v_lo) } else { (v_lo, v_hi) };
            let eps = 1e-15 * (1.0 + t);
            let mut seen = Seen::default();
            let v3 = if t <= c.t_lo + eps {
                v_short
            } else if c.t_hi.is_finite() && t >= c.t_hi - eps {
                v_long
            } else {
                let (lo, hi) = (v_lo.x(), v_hi.x());
                // H and its slope H' = P' + (T − T(v3)) − v3·T', in v3 itself: H is close to
                // linear there (Newton takes 3–4 steps), and the smoothstep map of the root
                // search would only add curvature.
                let mut h = |v: Param| {
                    let (dep, arr) = (d.dep(v), d.arr(v));
                    seen.push(v, dep, arr);
                    let (dp, dt) = d.cruise_slopes(&dep, &arr);
                    let rest = t - dep.dur - arr.dur;
                    let slope = dp + rest - v.x() * dt;
                    (dep.dist + arr.dist + v.x() * rest - d.pd, slope)
                };
                // H = v3·(T − G(v3)), and the component's ends are where G is t_lo and
                // t_hi: its end values need no evaluation (except at v3 = 0, where G is
                // infinite and H is the distance residual of the wait). At a cusp root,
                // accepted with a residual up to `cusp_tol`, the true H differs from this
                // by that residual; a sign it flips only puts the root on that end, within
                // the same tolerance (the 2.1 M random cases end within 1e-8).
                let (g_lo, g_hi) = if positive {
                    (c.t_hi, c.t_lo)
                } else {
                    (c.t_lo, c.t_hi)
                };
                let end = |h: &mut dyn FnMut(Param) -> (f64, f64), x: f64, g: f64| {
                    if x != 0.0 && g.is_finite() {
                        x * (t - g)
                    } else {
                        h(Param::at(x)).0
                    }
                };
                let ha = end(&mut h, lo, g_lo);
                let hb = end(&mut h, hi, g_hi);
                if ha >= 0.0 {
                    v_lo
                } else if hb <= 0.0 {
                    v_hi
                } else {
                    let tol = pos_tol(d);
                    newton_between(&mut h, (lo, ha), (hi, hb), tol)
                }
            };
            // A duration past an isolated component (accepted within the synchronization's
            // tolerance) is not stretched by a cruise: that would add v3·Δt of distance,
            // hidden at the end by the target snap but carried by every later state of a
            // re-plan loop. The profile ends at its own duration instead, and the joint
            // continues with the target's motion for the remaining Δt.
            let (dep, arr) = seen.get(v3).unwrap_or_else(|| (d.dep(v3), d.arr(v3)));
            let tt = dep.dur + arr.dur;
            Dof::push_cruise(&dep, &arr, (t.min(c.t_hi) - tt).max(0.0), prof)
        }
    }
}

/// The last few transfers a solve evaluated, so that the profile at its root is built
/// without evaluating the family again.
#[derive(Default)]
struct Seen {
    at: [(Param, Transfer, Transfer); 4],
    n: usize,
}

impl Seen {
    fn push(&mut self, v: Param, dep: Transfer, arr: Transfer) {
        self.at[self.n % 4] = (v, dep, arr);
        self.n += 1;
    }

    fn get(&self, v: Param) -> Option<(Transfer, Transfer)> {
        self.at[..self.n.min(4)]
            .iter()
            .find(|(x, _, _)| *x == v)
            .map(|&(_, dep, arr)| (dep, arr))
    }
}
