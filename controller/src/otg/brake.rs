//! The brake pre-phase: back into the valid set when the current state violates the limits.
//!
//! A state (v, a) is *valid* when |a| <= amax and its stop velocity s = v + a|a|/(2J) lies in
//! [−vmax, vmax]: then jerking the acceleration to zero never leaves the velocity limits,
//! and every profile of the families stays within them. (A state with |v| > vmax but the
//! acceleration already pulling it back, and s inside, is valid in this sense: the profile
//! itself is the braking.)
//!
//! Otherwise, at most two segments restore validity as fast as the jerk allows:
//! - s > vmax: jerk −J (s is constant while a > 0 and falls at rate 2|a| once a < 0) until
//!   s = vmax at a_b = −√(J(E − vmax)), E = v + a²/(2J) the apex of the current −J parabola;
//!   if that would pass −amax, jerk to −amax and coast there until s = vmax.
//! - |s| within limits but a > amax: jerk −J down to amax.
//! - s < −vmax with a > amax: jerk down to amax, then coast (s rises at rate amax).
//!
//! and the mirror images. The state on the boundary itself (s = ±vmax exactly, the
//! re-plan case) is valid: no brake, no tolerance games.

use super::profile::{Profile, Pva};
use super::transfer::stop_velocity;

/// Relative slack for "on the limit" (rounding of a state computed by our own profiles).
const SLACK: f64 = 1e-12;

/// Appends the brake segments for `s` to `prof` (none when valid). Returns the state after
/// braking.
pub fn brake(s: Pva, vmax: f64, amax: f64, jmax: f64, prof: &mut Profile) -> Pva {
    // Mirror so that the violation (if any) is on the positive side.
    let sv = stop_velocity(s.v, s.a, jmax);
    let too_fast = sv > vmax * (1.0 + SLACK);
    let too_slow = sv < -vmax * (1.0 + SLACK);
    let acc_hi = s.a > amax * (1.0 + SLACK);
    let acc_lo = s.a < -amax * (1.0 + SLACK);
    if !(too_fast || too_slow || acc_hi || acc_lo) {
        return s;
    }
    // sigma = +1: the "positive" violation case (s too high, or a too high without s too low).
    let sigma = if too_fast || (acc_hi && !too_slow) {
        1.0
    } else if too_slow || acc_lo {
        -1.0
    } else {
        1.0
    };
    let (v, a) = (sigma * s.v, sigma * s.a);
    let sv = sigma * sv;
    let mut segs = [(0.0f64, 0.0f64); 2];
    if sv > vmax * (1.0 + SLACK) && a < -amax {
        // Acceleration below −amax: +J up to −amax keeps s constant (a < 0), then coast.
        segs[0] = (jmax, (-amax - a) / jmax);
        segs[1] = (0.0, ((sv - vmax) / amax).max(0.0));
    } else if sv > vmax * (1.0 + SLACK) {
        // Jerk down until s = vmax.
        let e = v + a * a / (2.0 * jmax);
        let ab2 = jmax * (e - vmax);
        let ab = -ab2.max(0.0).sqrt();
        if ab >= -amax {
            segs[0] = (-jmax, (a - ab) / jmax);
        } else {
            segs[0] = (-jmax, (a + amax) / jmax);
            let s_at = e - amax * amax / jmax;
            segs[1] = (0.0, ((s_at - vmax) / amax).max(0.0));
        }
    } else if a > amax {
        // Acceleration too high; s may be fine or too low.
        segs[0] = (-jmax, (a - amax) / jmax);
        if sv < -vmax {
            segs[1] = (0.0, ((-vmax - sv) / amax).max(0.0));
        }
    }
    let mut st = s;
    for (j, t) in segs {
        if t > 0.0 {
            prof.push(sigma * j, t);
            st = st.advance(sigma * j, t);
        }
    }
    st
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn brake_restores_validity() {
        let (vm, am, jm) = (1.0, 2.0, 10.0);
        for &(v, a) in &[
            (1.5, 0.0),
            (0.9, 1.5),
            (-1.4, 3.0),
            (0.0, 3.0),
            (2.0, -1.0),
            (-3.0, -5.0),
            (3.0, -5.0),
        ] {
            let mut p = Profile::new(Pva { p: 0.0, v, a });
            let e = brake(Pva { p: 0.0, v, a }, vm, am, jm, &mut p);
            assert!(e.a.abs() <= am * (1.0 + 1e-9), "{v} {a} -> {e:?}");
            let s = stop_velocity(e.v, e.a, jm);
            assert!(s.abs() <= vm * (1.0 + 1e-9), "{v} {a} -> {e:?} s={s}");
            assert!(p.len() <= 2);
        }
    }
}
