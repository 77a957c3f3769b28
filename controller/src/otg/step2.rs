//! Step 2: a profile of exactly a given duration for one joint.
//!
//! Within a cruise component [v_lo, v_hi] the residual
//! H_T(v3) = P(v3) + v3·(T − T(v3)) − pd  (the position error of "transfer to v3, cruise for
//! the rest of T, arrive") equals v3·(T − G(v3)), and G is monotone on the component, so H_T
//! changes sign exactly once there: H_T(v_lo) <= 0 <= H_T(v_hi). A bracketed solve finds it
//! without dividing by v3 (well conditioned at v3 = 0), and t3 = T − T(v3) keeps the
//! duration exact. The shape of a non-limiting joint is not unique; this one is the
//! lowest-velocity-change profile of the family, a natural choice for a robot.

use super::family::Dof;
use super::profile::Profile;
use super::roots::{Param, bracketed_root, map};
use super::step1::{Component, Kind, pos_tol};

/// Appends to `prof` the profile of component `c` with duration `t` (relative to the start
/// of `d`). Returns false only on an internal construction failure.
pub fn build(d: &Dof, c: &Component, t: f64, prof: &mut Profile) -> bool {
    match c.kind {
        Kind::Wait => {
            let (_, t0) = d.cruise(Param::at(0.0));
            d.build_cruise(Param::at(0.0), t - t0, prof)
        }
        Kind::Direct(dir) => d.build_direct(dir, prof),
        Kind::Arc { j } => prof.push(j, c.t_lo),
        Kind::Cruise { v_lo, v_hi } => {
            let positive = v_lo.x() + v_hi.x() > 0.0;
            // The parameter end that realizes the shortest / longest duration.
            let (v_short, v_long) = if positive { (v_hi, v_lo) } else { (v_lo, v_hi) };
            let eps = 1e-15 * (1.0 + t);
            let v3 = if t <= c.t_lo + eps {
                v_short
            } else if c.t_hi.is_finite() && t >= c.t_hi - eps {
                v_long
            } else {
                let (lo, hi) = (v_lo.x(), v_hi.x());
                let mut h = |th: f64| {
                    let v = map(lo, hi, th);
                    let (p, tt) = d.cruise(v);
                    p + v.x() * (t - tt) - d.pd
                };
                let (ha, hb) = (h(0.0), h(1.0));
                if ha >= 0.0 {
                    v_lo
                } else if hb <= 0.0 {
                    v_hi
                } else {
                    let tol = pos_tol(d);
                    map(lo, hi, bracketed_root(&mut h, 0.0, ha, 1.0, hb, tol))
                }
            };
            // A duration past an isolated component (accepted within the synchronization's
            // tolerance) is not stretched by a cruise: that would add v3·Δt of distance,
            // hidden at the end by the target snap but carried by every later state of a
            // re-plan loop. The profile ends at its own duration instead, and the joint
            // continues with the target's motion for the remaining Δt.
            let (_, tt) = d.cruise(v3);
            d.build_cruise(v3, (t.min(c.t_hi) - tt).max(0.0), prof)
        }
    }
}
