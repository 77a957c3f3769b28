//! The time-optimal velocity transfer: from (v, a) to (v_t, 0) under |a| <= A, |j| <= J.
//!
//! In the (v, a) plane a constant-jerk arc is the parabola v = c ± a²/(2J). From (v0, a0),
//! jerking the acceleration to zero at once ends at the *stop velocity*
//! `s = v0 + a0·|a0|/(2J)`. Any other velocity is reached time-optimally by one bang-coast-bang
//! of jerk (σJ, 0, −σJ) with σ = sign(v_t − s): the peak acceleration a_p solves
//! a_p² = J·|v_t − s| + max(σ·a0, 0)², and saturates at A with a coast of
//! (a_p² − A²)/(J·A). The formulas are written relative to `s`, so a target exactly on the
//! boundary (the 1 kHz re-plan case) is a normal, exact case: a zero-length first phase.
//!
//! The arrival transfer (v_t, 0) -> (v_f, a_f) is the same problem in reversed time: run the
//! transfer from (v_f, −a_f) to v_t and play its phases backwards with unchanged jerk signs.

/// The three phases (jerk σJ for `t[0]`, 0 for `t[1]`, −σJ for `t[2]`) of one transfer, with
/// the distance it covers and its duration.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Transfer {
    /// Jerk of the first phase (σJ); the third phase has −σJ.
    pub j: f64,
    /// Phase durations.
    pub t: [f64; 3],
    /// Distance covered.
    pub dist: f64,
    /// Duration.
    pub dur: f64,
}

/// The stop velocity: where (v, a) ends when jerking a to zero at once.
#[inline]
pub fn stop_velocity(v: f64, a: f64, jmax: f64) -> f64 {
    v + a * a.abs() / (2.0 * jmax)
}

/// The limits of a transfer with the reciprocals it needs, computed once per joint: a
/// transfer is evaluated dozens of times per calculation, and divisions dominated it.
#[derive(Clone, Copy, Debug)]
pub struct TransferLimits {
    /// Jerk limit J.
    pub j: f64,
    /// Acceleration limit A.
    pub a: f64,
    /// 1 / J.
    inv_j: f64,
    /// A².
    a_sq: f64,
    /// 1 / (J·A).
    inv_ja: f64,
}

impl TransferLimits {
    /// The limits J and A.
    #[inline]
    pub fn new(jmax: f64, amax: f64) -> TransferLimits {
        TransferLimits {
            j: jmax,
            a: amax,
            inv_j: 1.0 / jmax,
            a_sq: amax * amax,
            inv_ja: 1.0 / (jmax * amax),
        }
    }
}

/// The time-optimal transfer from (v0, a0) to (vt, 0). Requires |a0| <= amax (up to
/// rounding, which is clamped).
#[inline]
pub fn transfer(v0: f64, a0: f64, vt: f64, jmax: f64, amax: f64) -> Transfer {
    let lim = TransferLimits::new(jmax, amax);
    transfer_du(v0, a0, vt - stop_velocity(v0, a0, jmax), &lim)
}

/// The transfer with the target given as its offset `du = vt − s` from the stop velocity
/// (exact for targets a rounding error away from the cusp at s).
#[inline]
pub fn transfer_du(v0: f64, a0: f64, du: f64, lim: &TransferLimits) -> Transfer {
    let sigma = if du >= 0.0 { 1.0 } else { -1.0 };
    let u = du.abs();
    let a1 = sigma * a0; // the start acceleration in the mirrored (upward) frame
    let ap0 = if a1 > 0.0 { a1 } else { 0.0 };
    let ap2 = lim.j * u + ap0 * ap0;
    // Both cases computed and one selected, without a branch: which one applies changes
    // from one evaluation to the next during a root search, and a mispredicted branch
    // costs more than the few operations of the other case.
    let saturated = ap2 > lim.a_sq;
    let ap = if saturated { lim.a } else { ap2.sqrt() };
    let coast = ((ap2 - lim.a_sq) * lim.inv_ja).max(0.0);
    let tc = if saturated { coast } else { 0.0 };
    let ta = ((ap - a1) * lim.inv_j).max(0.0);
    let tb = ap * lim.inv_j;
    let j = sigma * lim.j;
    // The distance in closed form: the start state carried over T, plus each jerk phase's
    // j·((T − t_start)³ − (T − t_end)³)/6, with the difference of cubes factored so that a
    // short first phase loses nothing to cancellation. Short dependency chains: this runs
    // dozens of times per calculation (the phase-by-phase integration was latency-bound).
    let t = ta + tc + tb;
    let w = tc + tb;
    let cubes = ta * (t * t + t * w + w * w) - tb * tb * tb;
    let dist = t * (v0 + 0.5 * a0 * t) + j * (1.0 / 6.0) * cubes;
    Transfer {
        j,
        t: [ta, tc, tb],
        dist,
        dur: t,
    }
}

/// The slopes d(dist)/d(du) and d(dur)/d(du) of the transfer `tr` from (v0, a0) (the
/// one-sided slopes where a phase starts or stops saturating). Infinite where the peak
/// acceleration is zero (the cusp at the stop velocity, where the phases grow like √du).
#[inline]
pub fn transfer_slope(tr: &Transfer, v0: f64, a0: f64, lim: &TransferLimits) -> (f64, f64) {
    let sigma = if tr.j >= 0.0 { 1.0 } else { -1.0 };
    let [ta, tc, tb] = tr.t;
    // Phase-length slopes per unit of du: saturated, only the coast grows, by 1/A; otherwise
    // the peak a_p = √(J·|du| + ap0²) lengthens each jerk phase by 1/(2·a_p) (the first one
    // only while it has a length).
    let (dta, dtc, dtb) = if tc > 0.0 {
        (0.0, sigma / lim.a, 0.0)
    } else {
        let k = sigma * 0.5 / (tb * lim.j);
        (if ta > 0.0 { k } else { 0.0 }, 0.0, k)
    };
    let t = ta + tc + tb;
    let w = tc + tb;
    let dt = dta + dtc + dtb;
    let dw = dtc + dtb;
    let dcubes = dta * (t * t + t * w + w * w)
        + ta * (2.0 * t * dt + dt * w + t * dw + 2.0 * w * dw)
        - 3.0 * tb * tb * dtb;
    let ddist = dt * (v0 + a0 * t) + tr.j * (1.0 / 6.0) * dcubes;
    (ddist, dt)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn slopes_match_finite_differences() {
        let lim = TransferLimits::new(3.0, 1.0);
        for &(v0, a0) in &[(0.0, 0.0), (0.5, 0.3), (0.5, -0.3), (-1.0, 0.9)] {
            for &du in &[0.05, -0.05, 0.2, -0.2, 1.5, -1.5] {
                let h = 1e-6;
                let tr = transfer_du(v0, a0, du, &lim);
                let (p, m) = (
                    transfer_du(v0, a0, du + h, &lim),
                    transfer_du(v0, a0, du - h, &lim),
                );
                let (sd, st) = transfer_slope(&tr, v0, a0, &lim);
                let fd = (p.dist - m.dist) / (2.0 * h);
                let ft = (p.dur - m.dur) / (2.0 * h);
                assert!(
                    (sd - fd).abs() <= 1e-6 * (1.0 + fd.abs()),
                    "{v0} {a0} {du}: {sd} {fd}"
                );
                assert!(
                    (st - ft).abs() <= 1e-6 * (1.0 + ft.abs()),
                    "{v0} {a0} {du}: {st} {ft}"
                );
            }
        }
    }

    #[test]
    fn reaches_target_velocity() {
        for &(v0, a0, vt) in &[
            (0.0, 0.0, 1.0),
            (0.5, 0.3, -0.2),
            (0.5, -0.3, 0.9),
            (-1.0, 0.9, -1.0),
            (0.2, 0.0, 0.2),
        ] {
            let (jm, am) = (3.0, 1.0);
            let tr = transfer(v0, a0, vt, jm, am);
            let (mut v, mut a) = (v0, a0);
            for (jj, tt) in [(tr.j, tr.t[0]), (0.0, tr.t[1]), (-tr.j, tr.t[2])] {
                v += tt * (a + tt * (0.5 * jj));
                a += jj * tt;
                assert!(a.abs() <= am + 1e-12);
            }
            assert!((v - vt).abs() < 1e-12, "{v0} {a0} {vt}: {v}");
            assert!(a.abs() < 1e-12);
        }
    }
}
