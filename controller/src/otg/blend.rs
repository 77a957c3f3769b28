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

/// The weighted geometry of one corner: Gram matrix of `W·e1`, `W·e2` and the segment
/// lengths (Euclidean, the unit of the path parameter).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct CornerGeometry {
    /// |W e1|².
    pub g11: f64,
    /// (W e1)·(W e2).
    pub g12: f64,
    /// |W e2|².
    pub g22: f64,
    /// Length of the incoming segment.
    pub len_in: f64,
    /// Length of the outgoing segment.
    pub len_out: f64,
}

/// The blend fraction φ as a 1-D profile: position r = ∫φ, velocity φ, acceleration φ'.
/// `a_lim`, `j_lim` are φ's limits (per second² and per second³).
///
/// # Returns
/// The profile from (0, 0, 0) to (T/2, 1, 0); its duration is T.
pub fn fraction_profile(a_lim: f64, j_lim: f64) -> Profile {
    Profile::of_transfer(Pva::default(), &transfer(0.0, 0.0, 1.0, j_lim, a_lim))
}

/// Weighted distance of the planar point `x·e1 + y·e2` (relative to the corner, x ≤ 0 ≤ y)
/// to the union of the incoming segment {t·e1, t ∈ [−len_in, 0]} and the outgoing segment
/// {t·e2, t ∈ [0, len_out]}.
#[inline]
pub fn planar_distance(g: &CornerGeometry, x: f64, y: f64) -> f64 {
    // Incoming segment: minimize |(x − t) f1 + y f2|² over t.
    let t1 = if g.g11 > 0.0 {
        (x + y * g.g12 / g.g11).clamp(-g.len_in, 0.0)
    } else {
        x
    };
    let dx = x - t1;
    let d1 = dx * dx * g.g11 + 2.0 * dx * y * g.g12 + y * y * g.g22;
    // Outgoing segment: minimize |x f1 + (y − t) f2|² over t.
    let t2 = if g.g22 > 0.0 {
        (y + x * g.g12 / g.g22).clamp(0.0, g.len_out)
    } else {
        y
    };
    let dy = y - t2;
    let d2 = x * x * g.g11 + 2.0 * x * dy * g.g12 + dy * dy * g.g22;
    d1.min(d2).max(0.0).sqrt()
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
        worst = worst.max(planar_distance(g, x.min(0.0), y.max(0.0)));
    }
    let speed = v * g.g11.max(g.g22).sqrt();
    worst + speed * h * 0.5
}

/// A *ramp corner*: the incoming segment's last jerk ramp and the outgoing segment's first
/// run at the same time.
///
/// # Behavior
/// Over the window `τ ∈ [0, T]` the position is `c + X(τ)·e1 + Y(τ)·e2` (relative to the
/// corner c). X is the incoming motion's final ramp: its acceleration rises linearly from
/// `−a_in` to 0 and it comes to rest exactly on the corner; Y is the outgoing motion's
/// first ramp: from rest on the corner, its acceleration rises linearly from 0 to `a_out`.
/// With `λ = τ/T`: `X = −a_in·T²·(1 − λ)³/6` and `Y = a_out·T²·λ³/6`. So per joint:
/// - acceleration `(1 − λ)·(−a_in·e1_k) + λ·(a_out·e2_k)`: a convex combination of the two
///   segments' end accelerations, within amax whenever each is;
/// - jerk `(a_in·e1_k + a_out·e2_k)/T`, constant: T is chosen to keep it within jmax;
/// - velocity `(a_in·T/2)(1 − λ)²·e1_k + (a_out·T/2)·λ²·e2_k`, checked against vmax.
///
/// Where the corridor allows it this turns a sharp corner much faster than a blend at
/// constant speed: the reversing joints keep their acceleration through the corner instead
/// of ramping it to zero twice, which is the shape of the time-optimal corners the reference
/// optimizer finds (docs/otg.md).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct RampCorner {
    /// Deceleration of the incoming segment when the window starts (> 0).
    pub a_in: f64,
    /// Acceleration of the outgoing segment when the window ends (> 0).
    pub a_out: f64,
    /// Window duration T (> 0).
    pub t: f64,
}

impl RampCorner {
    /// Distance before the corner, speed and signed acceleration along the incoming segment
    /// where the window starts.
    pub fn tail(&self) -> [f64; 3] {
        [
            self.a_in * self.t * self.t / 6.0,
            0.5 * self.a_in * self.t,
            -self.a_in,
        ]
    }

    /// Distance after the corner, speed and acceleration along the outgoing segment where
    /// the window ends.
    pub fn head(&self) -> [f64; 3] {
        [
            self.a_out * self.t * self.t / 6.0,
            0.5 * self.a_out * self.t,
            self.a_out,
        ]
    }

    /// The incoming motion over the window as a 1-D profile of the arc length from the
    /// window's start: one segment of constant jerk ending at rest.
    pub fn incoming(&self) -> Profile {
        let [_, v, a] = self.tail();
        let mut p = Profile::new(Pva { p: 0.0, v, a });
        // One push into an empty profile cannot exhaust its capacity.
        let _ = p.push(self.a_in / self.t, self.t);
        p
    }

    /// The outgoing motion's start state (at rest) and its constant jerk.
    pub fn outgoing_jerk(&self) -> f64 {
        self.a_out / self.t
    }

    /// The corner's oblique coordinates `(X, Y)` at `λ = τ/T`.
    fn at(&self, lambda: f64) -> (f64, f64) {
        let k = self.t * self.t / 6.0;
        let m = 1.0 - lambda;
        (
            -self.a_in * k * m * m * m,
            self.a_out * k * lambda * lambda * lambda,
        )
    }

    /// An upper bound of the weighted corridor deviation over the window: the planar
    /// distance at [`DEVIATION_SAMPLES`] times plus the Lipschitz margin, with the weighted
    /// speed bounded by `|X'|·|W e1| + |Y'|·|W e2|` at their largest (the window's ends).
    pub fn deviation_bound(&self, g: &CornerGeometry) -> f64 {
        let h = 1.0 / (DEVIATION_SAMPLES - 1) as f64;
        let mut worst: f64 = 0.0;
        for i in 0..DEVIATION_SAMPLES {
            let (x, y) = self.at(i as f64 * h);
            worst = worst.max(planar_distance(g, x, y));
        }
        let speed = 0.5 * self.t * (self.a_in * g.g11.sqrt() + self.a_out * g.g22.sqrt());
        worst + speed * self.t * h * 0.5
    }

    /// The largest `|velocity_k|` over the window for a joint whose unit-direction
    /// components are `e1k`, `e2k`: at an end or where the quadratic turns.
    pub fn peak_velocity(&self, e1k: f64, e2k: f64) -> f64 {
        let (u, w) = (
            0.5 * self.a_in * self.t * e1k,
            0.5 * self.a_out * self.t * e2k,
        );
        let v = |l: f64| (u * (1.0 - l) * (1.0 - l) + w * l * l).abs();
        let mut out = v(0.0).max(v(1.0));
        if u + w != 0.0 {
            let l = u / (u + w);
            if l > 0.0 && l < 1.0 {
                out = out.max(v(l));
            }
        }
        out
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
        // Right angle, unit weights.
        let g = CornerGeometry {
            g11: 1.0,
            g12: 0.0,
            g22: 1.0,
            len_in: 1.0,
            len_out: 1.0,
        };
        assert!(planar_distance(&g, -0.5, 0.0) < 1e-15);
        assert!(planar_distance(&g, 0.0, 0.5) < 1e-15);
        assert!((planar_distance(&g, -0.1, 0.3) - 0.1).abs() < 1e-15);
    }

    #[test]
    fn a_ramp_corner_meets_its_line_pieces_in_their_end_states() {
        let r = RampCorner {
            a_in: 2.0,
            a_out: 1.5,
            t: 0.3,
        };
        // Incoming: from the tail state to rest, exactly the tail's distance on.
        let end = r.incoming().last();
        let [d_in, _, _] = r.tail();
        assert!((end.p - d_in).abs() < 1e-15 && end.v.abs() < 1e-15 && end.a.abs() < 1e-15);
        // Outgoing: from rest to the head state.
        let out = Pva::default().advance(r.outgoing_jerk(), r.t);
        let head = r.head();
        assert!((out.p - head[0]).abs() < 1e-15);
        assert!((out.v - head[1]).abs() < 1e-15 && (out.a - head[2]).abs() < 1e-15);
    }

    #[test]
    fn a_ramp_corners_velocity_peak_and_deviation_bound_cover_dense_samples() {
        let r = RampCorner {
            a_in: 2.5,
            a_out: 3.0,
            t: 0.25,
        };
        // 60° turn, unit weights, long segments.
        let g = CornerGeometry {
            g11: 1.0,
            g12: 0.5,
            g22: 1.0,
            len_in: 1.0,
            len_out: 1.0,
        };
        let bound = r.deviation_bound(&g);
        let (x_in, y_out) = (r.incoming(), r.outgoing_jerk());
        for (e1k, e2k) in [(0.6, 0.5), (-0.5, 0.7), (0.3, -0.9), (0.0, 1.0)] {
            let peak = r.peak_velocity(e1k, e2k);
            let mut seen: f64 = 0.0;
            for i in 0..=10_000 {
                let tau = r.t * i as f64 / 10_000.0;
                let v = x_in.at(tau).v * e1k + Pva::default().advance(y_out, tau).v * e2k;
                assert!(v.abs() <= peak * (1.0 + 1e-12), "{e1k} {e2k}: {v} > {peak}");
                seen = seen.max(v.abs());
            }
            assert!(
                seen >= peak * (1.0 - 1e-6),
                "{e1k} {e2k}: peak {peak} not reached"
            );
        }
        let mut worst: f64 = 0.0;
        for i in 0..=10_000 {
            let tau = r.t * i as f64 / 10_000.0;
            // Oblique coordinates relative to the corner: X ≤ 0 on the incoming segment.
            let x = x_in.at(tau).p - r.tail()[0];
            let y = Pva::default().advance(y_out, tau).p;
            worst = worst.max(planar_distance(&g, x, y));
        }
        assert!(worst > 0.0 && worst <= bound, "{worst} > {bound}");
        // The bound is tight to within its Lipschitz margin.
        let margin = 0.5 * r.t * (r.a_in + r.a_out) * r.t / (DEVIATION_SAMPLES - 1) as f64 * 0.5;
        assert!(
            bound <= worst + margin + 1e-12,
            "{bound} vs {worst} + {margin}"
        );
    }
}
