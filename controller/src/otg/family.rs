//! The profile families of one joint, parameterized by one velocity-like number.
//!
//! **Cruise family** (parameter v3, the velocity of the middle phase): the time-optimal
//! transfer from the start (v0, a0) to (v3, 0), a cruise at v3 for t3 >= 0, and the
//! time-optimal transfer from (v3, 0) to the target (vf, af). With the start and the target
//! inside the limits (|a| <= amax, |stop velocity| <= vmax), *every* v3 in [−vmax, vmax]
//! gives a profile within the velocity and acceleration limits: the velocity extremes of the
//! transfers are v0, v3, vf and the two stop velocities. So validity is `|v3| <= vmax`,
//! `t3 >= 0`, with no tolerance-laden checks. It contains Ruckig's UDDU and UDUD profiles
//! whose middle passes a = 0 (including all VEL classes, t3 > 0).
//!
//! **Direct branches** (parameter a1, a switching acceleration): the UDDU profiles whose
//! acceleration never crosses zero, jerk (+J, −J, [coast −A], +J) with a1 < 0 ("NF") or
//! (+J, [coast A], −J, +J) with a2 > 0 ("FN"), in both directions. They are needed for
//! starts and targets with same-signed accelerations, and they are what remains of a profile
//! once its middle phase has been passed, which makes the 1 kHz re-plan reproduce itself.

use super::profile::{Profile, Pva};
use super::roots::Param;
use super::transfer::{Transfer, TransferLimits, stop_velocity, transfer_du, transfer_slope};

/// One joint's problem, after the brake pre-phase.
#[derive(Clone, Copy, Debug)]
pub struct Dof {
    /// Start state (after any brake).
    pub start: Pva,
    /// Target state.
    pub target: Pva,
    /// Distance to go.
    pub pd: f64,
    /// Limits.
    pub vmax: f64,
    /// Limits.
    pub amax: f64,
    /// Limits.
    pub jmax: f64,
    /// Stop velocity of the start.
    pub s0: f64,
    /// Stop velocity of the target in reversed time (the velocity its arrival arc leaves a = 0).
    pub s1: f64,
    /// jmax and amax with their reciprocals, for the transfers.
    pub lim: TransferLimits,
}

/// How far a direct branch's computed switching acceleration may pass the start's or the
/// target's at the end of its range: the rounding of `√(a² ± C)` there. Without it a
/// profile tail whose first or last arc has zero length (the re-plan loop near its end)
/// was valid or not by the last bit, and the loop jumped to a profile seconds longer.
#[inline]
fn edge_tol(a: f64, amax: f64) -> f64 {
    1e-12 * (a.abs() + amax)
}

/// A direct-branch profile: direction, branch and parameter.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Direct {
    /// +1 or −1: the profile is built in the frame mirrored by sigma.
    pub sigma: f64,
    /// true: NF (a1 < 0, parameter a1); false: FN (a2 > 0, parameter a2).
    pub nf: bool,
    /// The parameter.
    pub x: f64,
}

impl Dof {
    /// The problem from `start` to `target` under the limits.
    pub fn new(start: Pva, target: Pva, vmax: f64, amax: f64, jmax: f64) -> Dof {
        let s0 = stop_velocity(start.v, start.a, jmax).clamp(-vmax, vmax);
        let mut s1 = stop_velocity(target.v, -target.a, jmax).clamp(-vmax, vmax);
        // A state on its final arc has s0 = s1 up to rounding: make the cusps coincide so the
        // remaining arc is represented exactly (re-plan stability).
        // The snap changes the target velocity by at most 1e-12 relative.
        if (s1 - s0).abs() <= 1e-12 * s0.abs().max(s1.abs()) + 1e-14 * vmax {
            s1 = s0;
        }
        Dof {
            start,
            target,
            pd: target.p - start.p,
            vmax,
            amax,
            jmax,
            s0,
            s1,
            lim: TransferLimits::new(jmax, amax),
        }
    }

    /// Departure transfer to (v3, 0).
    #[inline]
    pub fn dep(&self, v3: Param) -> Transfer {
        let du = (v3.base - self.s0) + v3.off;
        transfer_du(self.start.v, self.start.a, du, &self.lim)
    }

    /// Arrival transfer from (v3, 0), computed in reversed time.
    #[inline]
    pub fn arr(&self, v3: Param) -> Transfer {
        let du = (v3.base - self.s1) + v3.off;
        transfer_du(self.target.v, -self.target.a, du, &self.lim)
    }

    /// Distance and duration of the cruise-family profile with t3 = 0.
    #[inline]
    pub fn cruise(&self, v3: Param) -> (f64, f64) {
        let d = self.dep(v3);
        let a = self.arr(v3);
        (d.dist + a.dist, d.dur + a.dur)
    }

    /// The slopes dP/dv3 and dT/dv3 of the cruise family with t3 = 0, from its departure `d`
    /// and arrival `a` at v3 (the transfers' analytic slopes).
    #[inline]
    pub fn cruise_slopes(&self, d: &Transfer, a: &Transfer) -> (f64, f64) {
        let (p0, t0) = transfer_slope(d, self.start.v, self.start.a, &self.lim);
        let (p1, t1) = transfer_slope(a, self.target.v, -self.target.a, &self.lim);
        (p0 + p1, t0 + t1)
    }

    /// The distance residual pd − P(v3) of the cruise family with t3 = 0, with its slope in
    /// v3.
    #[inline]
    pub fn residual_slope(&self, v3: Param) -> (f64, f64) {
        let d = self.dep(v3);
        let a = self.arr(v3);
        let (dp, _) = self.cruise_slopes(&d, &a);
        (self.pd - (d.dist + a.dist), -dp)
    }

    /// Pushes the cruise-family profile made of the transfers `d` (departure) and `a`
    /// (arrival) with a cruise of `t3` onto `prof`.
    pub fn push_cruise(d: &Transfer, a: &Transfer, t3: f64, prof: &mut Profile) -> bool {
        let mut ok = prof.push(d.j, d.t[0]) && prof.push(0.0, d.t[1]) && prof.push(-d.j, d.t[2]);
        ok = ok && prof.push(0.0, t3);
        // Arrival: reversed order, same jerk signs.
        ok && prof.push(-a.j, a.t[2]) && prof.push(0.0, a.t[1]) && prof.push(a.j, a.t[0])
    }

    /// The mirrored quantities (v0, a0, vf, af, pd) for direction sigma.
    #[inline]
    fn mirrored(&self, sigma: f64) -> (f64, f64, f64, f64, f64) {
        (
            sigma * self.start.v,
            sigma * self.start.a,
            sigma * self.target.v,
            sigma * self.target.a,
            sigma * self.pd,
        )
    }

    /// The constant C = J(vf − v0) + (a0² − af²)/2 of the direct branches, mirrored.
    #[inline]
    pub fn direct_c(&self, sigma: f64) -> f64 {
        let (v0, a0, vf, af, _) = self.mirrored(sigma);
        self.jmax * (vf - v0) + 0.5 * (a0 * a0 - af * af)
    }

    /// Parameter range of a direct branch, if it exists.
    pub fn direct_range(&self, sigma: f64, nf: bool) -> Option<(f64, f64)> {
        let (_, a0, _, af, _) = self.mirrored(sigma);
        let c = self.direct_c(sigma);
        if nf {
            // a1 in [a0, 0]; the arrival arc needs a2 = −√(a1² − C) <= af, i.e. for af < 0
            // |a1| >= √(af² + C).
            if !(a0 < 0.0 && c < 0.0) {
                return None;
            }
            let hi = if af < 0.0 {
                -(af * af + c).max(0.0).sqrt()
            } else {
                0.0
            };
            (hi >= a0).then_some((a0, hi))
        } else {
            // a2 in [0, af]; the departure arc needs a1 = √(a2² + C) >= a0, i.e. for a0 > 0
            // a2 >= √(a0² − C).
            if !(af > 0.0 && c > 0.0) {
                return None;
            }
            let lo = if a0 > 0.0 {
                (a0 * a0 - c).max(0.0).sqrt()
            } else {
                0.0
            };
            (af >= lo).then_some((lo, af))
        }
    }

    /// The phases (jerk in the mirrored frame, duration) of a direct-branch profile, or None
    /// when the parameter gives no valid profile.
    #[inline]
    pub fn direct_phases(&self, d: Direct) -> Option<[(f64, f64); 4]> {
        let (j, am) = (self.jmax, self.amax);
        let (_, a0, _, af, _) = self.mirrored(d.sigma);
        let c = self.direct_c(d.sigma);
        if d.nf {
            let a1 = d.x;
            let k2 = a1 * a1 - c;
            let (a2, c2) = if k2 <= am * am {
                (-(k2.max(0.0)).sqrt(), 0.0)
            } else {
                (-am, (k2 - am * am) / (j * am))
            };
            // At the range end a2 = af up to rounding: a final arc of zero length.
            if af < a2 - edge_tol(af, am) {
                return None;
            }
            Some([
                (j, ((a1 - a0) / j).max(0.0)),
                (-j, ((a1 - a2) / j).max(0.0)),
                (0.0, c2),
                (j, ((af - a2) / j).max(0.0)),
            ])
        } else {
            let a2 = d.x;
            let k = a2 * a2 + c;
            let (a1, c1) = if k <= am * am {
                ((k.max(0.0)).sqrt(), 0.0)
            } else {
                (am, (k - am * am) / (j * am))
            };
            // At the range end a1 = a0 up to rounding: a first arc of zero length.
            if a1 < a0 - edge_tol(a0, am) {
                return None;
            }
            Some([
                (j, ((a1 - a0) / j).max(0.0)),
                (0.0, c1),
                (-j, ((a1 - a2) / j).max(0.0)),
                (j, ((af - a2) / j).max(0.0)),
            ])
        }
    }

    /// Distance (in the real frame) and duration of a direct-branch profile.
    #[inline]
    pub fn direct_eval(&self, d: Direct) -> Option<(f64, f64)> {
        let ph = self.direct_phases(d)?;
        let (mut p, mut v, mut a, mut t) =
            (0.0, d.sigma * self.start.v, d.sigma * self.start.a, 0.0);
        for (jj, tt) in ph {
            p += tt * (v + tt * (0.5 * a + tt * (jj / 6.0)));
            v += tt * (a + tt * (0.5 * jj));
            a += jj * tt;
            t += tt;
        }
        Some((d.sigma * p, t))
    }

    /// Builds a direct-branch profile onto `prof`.
    pub fn build_direct(&self, d: Direct, prof: &mut Profile) -> bool {
        match self.direct_phases(d) {
            Some(ph) => ph.iter().all(|&(jj, tt)| prof.push(d.sigma * jj, tt)),
            None => false,
        }
    }
}
