//! Step 1: one joint's set of feasible durations, with its extremal profiles.
//!
//! Let f(v3) = pd − P(v3), P the distance of the cruise family with t3 = 0. A cruise
//! profile with velocity v3 exists iff t3 = f(v3)/v3 >= 0. On each side of v3 = 0 the
//! parameter set where this holds is a union of intervals bounded by roots of f, by ±vmax
//! and by 0. Along such an interval the duration G(v3) = T(v3) + t3(v3) is monotone
//! (faster cruise, shorter duration: the position reached in a fixed time is monotone in
//! v3 because the whole velocity curve rises pointwise with v3), so each interval contributes
//! one closed duration interval [G(far end), G(near end)], and the one touching v3 = 0 is
//! unbounded. Those are the *components*. The gaps between them are the blocked intervals of
//! the Ruckig paper; here they fall out of the construction instead of being paired up.
//!
//! The direct branches add isolated durations (profiles that never reach a = 0).
//!
//! The minimum duration is the smallest component start, and every component end is the
//! duration of an extremal profile (t3 = 0 or |v3| = vmax), as in Ruckig's step 1.

use super::family::{Direct, Dof};
use super::roots::{MAX_ROOTS, Param, Roots, SAMPLES, Shape, find_roots, find_roots_piecewise};

/// Sampling intervals per piece of the cruise family's middle region. Measured against 24
/// and 32 on 1.85 M seeded random cases (1 to 10 joints, states at and near the limits,
/// moves from 1e-8 to 3): the same minimum and synchronized durations in every case; 4
/// saves a third of the middle region's evaluations over the 6 used before.
const STEP1_SAMPLES: usize = 4;

/// Capacity of one joint's component list.
pub const MAX_COMPONENTS: usize = 16;

/// How a component realizes a duration.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Kind {
    /// Cruise family on the parameter interval [v_lo, v_hi] (one sign).
    Cruise {
        /// Parameter interval, lower end.
        v_lo: Param,
        /// Parameter interval, upper end.
        v_hi: Param,
    },
    /// Cruise at v3 = 0 (the distance matches with t3 = 0 at zero velocity): any duration.
    Wait,
    /// One direct-branch profile (an isolated duration).
    Direct(Direct),
    /// A single constant-jerk arc straight onto the target (what remains of any profile on
    /// its last arc).
    Arc {
        /// Jerk.
        j: f64,
    },
}

/// A closed interval of feasible durations and how to realize it.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Component {
    /// Shortest duration.
    pub t_lo: f64,
    /// Longest duration (infinite when unbounded).
    pub t_hi: f64,
    /// How.
    pub kind: Kind,
}

/// The feasible durations of one joint (relative to the end of its brake pre-phase).
#[derive(Clone, Copy, Debug)]
pub struct Feasible {
    /// Components.
    pub comps: [Component; MAX_COMPONENTS],
    /// How many are valid.
    pub n: usize,
    /// The minimum duration.
    pub t_min: f64,
}

impl Feasible {
    /// An empty set.
    pub fn empty() -> Feasible {
        Feasible {
            comps: [Component {
                t_lo: 0.0,
                t_hi: 0.0,
                kind: Kind::Wait,
            }; MAX_COMPONENTS],
            n: 0,
            t_min: f64::INFINITY,
        }
    }

    /// Adds a component. When the list is full, the component that starts latest makes room
    /// for an earlier one: the minimum duration is never the one lost.
    pub fn push(&mut self, c: Component) {
        if !c.t_lo.is_finite() {
            return;
        }
        if self.n < MAX_COMPONENTS {
            self.comps[self.n] = c;
            self.n += 1;
        } else {
            let mut latest = 0;
            for (i, o) in self.comps.iter().enumerate() {
                if o.t_lo > self.comps[latest].t_lo {
                    latest = i;
                }
            }
            if c.t_lo >= self.comps[latest].t_lo {
                return;
            }
            self.comps[latest] = c;
        }
        if c.t_lo < self.t_min {
            self.t_min = c.t_lo;
        }
    }

    /// The first component containing `t` within `eps` (an isolated duration within
    /// `eps` + [`TAIL_SYNC_TOL`]), if any.
    pub fn find(&self, t: f64, eps: f64) -> Option<&Component> {
        // Prefer a component that contains t strictly, then one within the tolerance.
        let inside = self.comps[..self.n]
            .iter()
            .find(|c| t >= c.t_lo && t <= c.t_hi);
        inside.or_else(|| {
            self.comps[..self.n].iter().find(|c| {
                let e = if c.t_lo == c.t_hi {
                    eps + TAIL_SYNC_TOL
                } else {
                    eps
                };
                t >= c.t_lo - e && t <= c.t_hi + e
            })
        })
    }
}

/// Position tolerance of a root: relative to the scale of the move.
#[inline]
pub fn pos_tol(d: &Dof) -> f64 {
    // Relative to the move itself (tiny moves need tiny absolute tolerances), and to the
    // rounding of the absolute position.
    1e-15 * d.pd.abs() + 1e-300
}

/// Tolerance for touching (double) roots: an extremum of the distance that reaches the
/// target within this is a root (targets exactly on the edge of the feasible set).
#[inline]
pub fn touch_tol(d: &Dof) -> f64 {
    // The absolute part is the rounding noise of a state sampled from a long trajectory
    // (measured up to 6e-14 on the re-plan loop); it is far below the 1e-8 final tolerance.
    1e-10 * d.pd.abs() + 4e-13 * (1.0 + d.start.p.abs())
}

/// Time tolerance of a profile tail, in seconds: what remains of a profile once its middle
/// phase has passed (a root of the cruise family at a cusp, such as a coast at the
/// acceleration limit straight into the arrival arc; a direct-branch root; the single arc).
///
/// A state sampled from a long trajectory carries the rounding of every earlier cycle: the
/// velocity's rounding times the remaining time, summed over the cycles, measured at 6.6e-11
/// (1.1e-11 s at 5.8 rad/s) after 79 s of 1 kHz re-planning. That pushes the state a little
/// beyond its own time-optimal profile, where no profile of about the same duration reaches
/// the target exactly, and the next one is a reversal hundreds of seconds long. Accepting
/// the tail with this time slack (a final position error of at most |v3|·slack, far below
/// the 1e-8 final tolerance) keeps the loop on its trajectory. It is a time, so it never
/// applies at v3 = 0: a tiny rest-to-rest move is not mistaken for a wait.
pub const CUSP_TIME_TOL: f64 = 1e-10;

/// Synchronization tolerance of an isolated duration (a profile tail), in seconds.
///
/// Joints whose tails were synchronized to one duration drift apart by the same rounding
/// ([`CUSP_TIME_TOL`]): measured 6.4e-11 s between three joints after 316 s of 1 kHz
/// re-planning (10 joints, fixture case 432). An isolated duration cannot stretch, so
/// without this the synchronization skipped to a 421 s reversal. Step 2 builds such a joint
/// at its own duration and lets it continue with the target's motion for the difference.
pub const TAIL_SYNC_TOL: f64 = 1e-9;

/// The touch tolerance at a cusp with cruise velocity `v3`.
#[inline]
pub fn cusp_tol(d: &Dof, v3: f64) -> f64 {
    touch_tol(d) + v3.abs() * CUSP_TIME_TOL
}

/// The single constant-jerk arc onto the target, if the state lies on one (velocity and
/// distance match up to rounding). This is also valid from states whose stop velocity is
/// beyond vmax (the tail of a profile towards a target with |a| > 0), so it is checked
/// before any brake.
pub fn single_arc(d: &Dof) -> Option<Component> {
    let (a0, af) = (d.start.a, d.target.a);
    let ta = (af - a0).abs() / d.jmax;
    let ja = if af >= a0 { d.jmax } else { -d.jmax };
    let dv = d.target.v - (d.start.v + a0 * ta + 0.5 * ja * ta * ta);
    if dv.abs() > 1e-12 * (d.vmax + d.start.v.abs()) {
        return None;
    }
    let dist = ta * (d.start.v + ta * (0.5 * a0 + ta * ja / 6.0));
    // An arc is a profile tail: the same time slack as at a cusp.
    let tol = cusp_tol(d, d.start.v.abs().max(d.target.v.abs()));
    ((d.pd - dist).abs() <= tol).then_some(Component {
        t_lo: ta,
        t_hi: ta,
        kind: Kind::Arc { j: ja },
    })
}

/// The cruise family's (distance, duration) at the breakpoints, each evaluated once: the
/// range ends, 0 and the cusps are breakpoints of the root search and roots of the
/// component construction too.
#[derive(Default)]
struct Memo {
    x: [f64; 12],
    pt: [(f64, f64); 12],
    n: usize,
}

impl Memo {
    /// `d.cruise(v)`, remembered for plain values (no offset from a breakpoint).
    fn cruise(&mut self, d: &Dof, v: Param) -> (f64, f64) {
        if v.off != 0.0 {
            return d.cruise(v);
        }
        if let Some(i) = self.x[..self.n].iter().position(|&x| x == v.base) {
            return self.pt[i];
        }
        let pt = d.cruise(v);
        if self.n < self.x.len() {
            self.x[self.n] = v.base;
            self.pt[self.n] = pt;
            self.n += 1;
        }
        pt
    }
}

/// Step 1 for one joint.
pub fn feasible(d: &Dof) -> Feasible {
    let mut out = Feasible::empty();
    let tol = pos_tol(d);
    let touch = touch_tol(d);
    let vmax = d.vmax;
    let mut memo = Memo::default();

    // Roots of f on [−vmax, vmax], piecewise between the cusps s0 and s1.
    // Breakpoints: the cusps s0, s1, where each transfer starts to saturate at ±amax (the
    // distance changes character within amax²/J of the cusp, often far below the sampling
    // step of the whole range), and 0.
    let (j, am) = (d.jmax, d.amax);
    let sat = |ap0: f64| ((am * am - ap0 * ap0) / j).max(0.0);
    let (a0, af) = (d.start.a, d.target.a);
    let mut br = [
        -vmax,
        d.s0,
        d.s1,
        d.s0 + sat(a0.max(0.0)),
        d.s0 - sat((-a0).max(0.0)),
        d.s1 + sat((-af).max(0.0)),
        d.s1 - sat(af.max(0.0)),
        0.0,
        vmax,
    ];
    for b in br.iter_mut() {
        *b = b.clamp(-vmax, vmax);
    }
    // Sort (insertion: 9 values).
    for i in 1..br.len() {
        let mut k = i;
        while k > 0 && br[k - 1] > br[k] {
            br.swap(k - 1, k);
            k -= 1;
        }
    }
    let mut roots = Roots::default();
    // Beyond every cusp and 0, f is strictly monotone: both transfers then run in the
    // direction of the cruise, so each one's velocity curve rises pointwise with v3 and its
    // duration grows, while it adds distance of the cruise's sign.
    // Beyond where both transfers saturate at amax, each one's coast grows linearly with
    // v3 while its arcs stay fixed, so its distance is quadratic in v3, and so is f.
    let shape = Shape {
        monotone_outside: (d.s0.min(d.s1).min(0.0), d.s0.max(d.s1).max(0.0)),
        quadratic_outside: (
            (d.s0 - sat((-a0).max(0.0))).min(d.s1 - sat(af.max(0.0))),
            (d.s0 + sat(a0.max(0.0))).max(d.s1 + sat((-af).max(0.0))),
        ),
        min_width: 1e-15 * vmax,
        samples: STEP1_SAMPLES,
    };
    let mut f = |v: Param| d.pd - memo.cruise(d, v).0;
    let mut fs = |v: Param| d.residual_slope(v);
    find_roots_piecewise(&mut f, Some(&mut fs), &br, &shape, tol, touch, &mut roots);
    roots.push(Param::at(-vmax));
    roots.push(Param::at(vmax));
    roots.push(Param::at(0.0));
    // The cusps themselves, with the time slack of a profile tail (see [`CUSP_TIME_TOL`]).
    for c in [d.s0, d.s1] {
        let fc = d.pd - memo.cruise(d, Param::at(c)).0;
        if c != 0.0 && fc.abs() > touch && fc.abs() <= cusp_tol(d, c) {
            roots.push(Param::at(c));
        }
    }
    roots.sort();

    // Each root's extremal profile (t3 = 0), evaluated once: its distance residual and its
    // duration G (infinite at v3 = 0, where the cruise never ends).
    let xs = roots.as_slice();
    let mut res = [0.0; MAX_ROOTS];
    let mut dur = [0.0; MAX_ROOTS];
    for (i, &r) in xs.iter().enumerate() {
        let (p, t) = memo.cruise(d, r);
        res[i] = d.pd - p;
        dur[i] = if r.x() == 0.0 {
            f64::INFINITY
        } else {
            let t3 = res[i] / r.x();
            t + if t3 > 0.0 { t3 } else { 0.0 }
        };
    }
    for (i, w) in xs.windows(2).enumerate() {
        let (l, h) = (w[0], w[1]);
        let (lx, hx) = (l.x(), h.x());
        if hx <= lx || (lx < 0.0 && hx > 0.0) {
            continue;
        }
        let mid = 0.5 * (lx + hx);
        // f keeps one sign between consecutive roots, so an end that is no root of any kind
        // (a range end such as ±vmax or 0; a cusp root's residual can be as large as
        // `cusp_tol`, of either sign) gives it; only a window between two roots is evaluated.
        let fm = if res[i].abs() > cusp_tol(d, lx) {
            res[i]
        } else if res[i + 1].abs() > cusp_tol(d, hx) {
            res[i + 1]
        } else {
            d.pd - d.cruise(Param::at(mid)).0
        };
        if mid > 0.0 && fm >= 0.0 {
            out.push(Component {
                t_lo: dur[i + 1],
                t_hi: dur[i],
                kind: Kind::Cruise { v_lo: l, v_hi: h },
            });
        } else if mid < 0.0 && fm <= 0.0 {
            out.push(Component {
                t_lo: dur[i],
                t_hi: dur[i + 1],
                kind: Kind::Cruise { v_lo: l, v_hi: h },
            });
        }
    }
    // Every root is an extremal profile (t3 = 0) even where both neighbours have t3 < 0
    // (f touching zero from the wrong side): an isolated duration. This is the remaining
    // tail of a profile whose middle phase has passed, the common re-plan case.
    for (i, &r) in xs.iter().enumerate() {
        if r.x() != 0.0 && res[i].abs() <= cusp_tol(d, r.x()) {
            out.push(Component {
                t_lo: dur[i],
                t_hi: dur[i],
                kind: Kind::Cruise { v_lo: r, v_hi: r },
            });
        }
    }
    let (p0, t0) = memo.cruise(d, Param::at(0.0));
    if (d.pd - p0).abs() <= touch {
        out.push(Component {
            t_lo: t0,
            t_hi: f64::INFINITY,
            kind: Kind::Wait,
        });
    }

    if let Some(c) = single_arc(d) {
        out.push(c);
    }

    // Direct branches in both directions. They are profile tails too (what remains once a
    // profile's middle phase has passed): the same time slack as at a cusp.
    let touch_direct = cusp_tol(d, d.start.v.abs().max(d.target.v.abs()));
    for sigma in [1.0, -1.0] {
        for nf in [true, false] {
            let Some((lo, hi)) = d.direct_range(sigma, nf) else {
                continue;
            };
            let mut fd = |x: Param| match d.direct_eval(Direct {
                sigma,
                nf,
                x: x.x(),
            }) {
                Some((p, _)) => d.pd - p,
                None => f64::NAN,
            };
            let mut r = Roots::default();
            find_roots(&mut fd, lo, hi, SAMPLES, tol, touch_direct, &mut r, None);
            for &x in r.as_slice() {
                let dir = Direct {
                    sigma,
                    nf,
                    x: x.x(),
                };
                if let Some((p, t)) = d.direct_eval(dir)
                    && (d.pd - p).abs() <= touch_direct
                {
                    out.push(Component {
                        t_lo: t,
                        t_hi: t,
                        kind: Kind::Direct(dir),
                    });
                }
            }
        }
    }
    out
}
