//! Validation, time synchronization and the synchronized [`Trajectory`].
//!
//! Synchronization: every joint's feasible duration set is a union of closed intervals
//! (its components, see [`super::step1`]). The smallest duration common to all joints is
//! either the largest joint minimum or the start of some joint's component; so candidates
//! are scanned upward from the largest minimum and the first one every joint contains
//! (within a relative 1e-11) is the synchronized duration. The joint owning it is the
//! limiting joint and keeps its extremal profile; the others get step-2 profiles.

use super::brake::brake;
use super::family::Dof;
use super::profile::{Profile, Pva};
use super::reversal::{self, Reversal};
use super::step1::{Feasible, Kind, feasible, single_arc};
use super::step2::build;
use super::transfer::stop_velocity;
use super::types::{Field, Input, KinState, MAX_DOFS, OtgError};

/// The longest synchronized duration accepted, in seconds.
pub const MAX_DURATION: f64 = 1.0e5;

/// Relative slack on the target-validity checks (a target computed by our own profiles
/// sits exactly on the limits up to rounding).
const TARGET_SLACK: f64 = 1e-12;

/// A synchronized multi-joint trajectory.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Trajectory {
    dofs: usize,
    duration: f64,
    profiles: [Profile; MAX_DOFS],
    independent_min: [f64; MAX_DOFS],
    limiting: Option<usize>,
}

impl Default for Trajectory {
    fn default() -> Self {
        Trajectory {
            dofs: 0,
            duration: 0.0,
            profiles: [Profile::default(); MAX_DOFS],
            independent_min: [0.0; MAX_DOFS],
            limiting: None,
        }
    }
}

impl Trajectory {
    /// Number of joints.
    #[inline]
    pub fn dofs(&self) -> usize {
        self.dofs
    }

    /// Synchronized duration.
    #[inline]
    pub fn duration(&self) -> f64 {
        self.duration
    }

    /// The joint that determines the duration (None when all joints are disabled or the
    /// minimum duration dominates).
    #[inline]
    pub fn limiting_dof(&self) -> Option<usize> {
        self.limiting
    }

    /// Each joint's own minimum duration (including its brake pre-phase).
    #[inline]
    pub fn independent_min_durations(&self) -> &[f64] {
        &self.independent_min[..self.dofs]
    }

    /// Joint `k`'s profile.
    #[inline]
    pub fn profile(&self, k: usize) -> &Profile {
        &self.profiles[k.min(MAX_DOFS - 1)]
    }

    /// The state at time `t`.
    ///
    /// # Performance
    /// One segment scan and one cubic per joint; no allocation.
    #[inline]
    pub fn at_time(&self, t: f64, out: &mut KinState) {
        for k in 0..self.dofs {
            let s = self.profiles[k].at(t);
            out.position[k] = s.p;
            out.velocity[k] = s.v;
            out.acceleration[k] = s.a;
        }
    }

    /// Joint `k`'s jerk at time `t`.
    pub fn jerk_at(&self, k: usize, t: f64) -> f64 {
        self.profiles[k.min(MAX_DOFS - 1)].jerk_at(t)
    }
}

fn finite(joint: usize, field: Field, value: f64) -> Result<(), OtgError> {
    if value.is_finite() {
        Ok(())
    } else {
        Err(OtgError::NotFinite {
            joint,
            field,
            value,
        })
    }
}

fn positive(joint: usize, field: Field, value: f64) -> Result<(), OtgError> {
    finite(joint, field, value)?;
    if value > 0.0 {
        Ok(())
    } else {
        Err(OtgError::NonPositiveLimit {
            joint,
            field,
            value,
        })
    }
}

/// Checks the input; errors name the joint and the field.
pub fn validate(input: &Input) -> Result<(), OtgError> {
    if input.dofs == 0 || input.dofs > MAX_DOFS {
        return Err(OtgError::DofsOutOfRange {
            dofs: input.dofs,
            max: MAX_DOFS,
        });
    }
    if let Some(m) = input.minimum_duration
        && !(m.is_finite() && m >= 0.0)
    {
        return Err(OtgError::InvalidMinimumDuration { value: m });
    }
    for k in 0..input.dofs {
        let c = &input.current;
        finite(k, Field::CurrentPosition, c.position[k])?;
        finite(k, Field::CurrentVelocity, c.velocity[k])?;
        finite(k, Field::CurrentAcceleration, c.acceleration[k])?;
        if !input.enabled(k) {
            continue;
        }
        let t = &input.target;
        finite(k, Field::TargetPosition, t.position[k])?;
        finite(k, Field::TargetVelocity, t.velocity[k])?;
        finite(k, Field::TargetAcceleration, t.acceleration[k])?;
        let l = &input.limits;
        let (vm, am, jm) = (l.max_velocity[k], l.max_acceleration[k], l.max_jerk[k]);
        positive(k, Field::MaxVelocity, vm)?;
        positive(k, Field::MaxAcceleration, am)?;
        positive(k, Field::MaxJerk, jm)?;
        let beyond = |field, value| OtgError::TargetBeyondLimits {
            joint: k,
            field,
            value,
        };
        let (vf, af) = (t.velocity[k], t.acceleration[k]);
        if vf.abs() > vm * (1.0 + TARGET_SLACK) {
            return Err(beyond(Field::TargetVelocity, vf));
        }
        if af.abs() > am * (1.0 + TARGET_SLACK) {
            return Err(beyond(Field::TargetAcceleration, af));
        }
        // The arrival arc passes a = 0 at this velocity (reversed-time stop velocity).
        if stop_velocity(vf, -af, jm).abs() > vm * (1.0 + TARGET_SLACK) {
            return Err(beyond(Field::TargetAcceleration, af));
        }
        if let Some(pl) = &input.position_limits {
            finite(k, Field::MinPosition, pl.min[k])?;
            finite(k, Field::MaxPosition, pl.max[k])?;
            let p = t.position[k];
            if p < pl.min[k] {
                return Err(OtgError::PositionLimit {
                    joint: k,
                    field: Field::MinPosition,
                    value: pl.min[k],
                });
            }
            if p > pl.max[k] {
                return Err(OtgError::PositionLimit {
                    joint: k,
                    field: Field::MaxPosition,
                    value: pl.max[k],
                });
            }
        }
    }
    Ok(())
}

/// Working memory of one calculation (kept off the caller's way; lives on the stack).
struct Work {
    dof: [Option<Dof>; MAX_DOFS],
    feas: [Option<Feasible>; MAX_DOFS],
    t_brake: [f64; MAX_DOFS],
    /// A free-reversal profile found for the current candidate (joint, duration).
    rev: [Option<(f64, Reversal)>; MAX_DOFS],
}

impl Work {
    /// Whether joint `k` can take duration `t` (absolute, including its brake): one of its
    /// components contains it, or a free-reversal profile of exactly that duration exists
    /// (remembered for step 2).
    fn contains(&mut self, k: usize, t: f64, eps: f64) -> bool {
        let (Some(f), Some(d)) = (&self.feas[k], &self.dof[k]) else {
            return true;
        };
        let tk = t - self.t_brake[k];
        if f.find(tk, eps).is_some() {
            return true;
        }
        if let Some((tr, _)) = self.rev[k]
            && tr == tk
        {
            return true;
        }
        match reversal::solve(d, tk) {
            Some(r) => {
                self.rev[k] = Some((tk, r));
                true
            }
            None => false,
        }
    }
}

/// Calculates the time-optimal synchronized trajectory for `input` into `out`.
///
/// # Behavior
/// Validates, brakes joints whose state violates the limits, computes each joint's
/// feasible durations, synchronizes, and builds every joint's profile of the common
/// duration. `out` is only meaningful when `Ok` is returned.
///
/// # Returns
/// `Ok(())`, or an [`OtgError`] naming the joint and field for invalid input.
///
/// # Performance
/// No allocation; a few µs per joint (see docs/otg.md for measured figures).
pub fn calculate(input: &Input, out: &mut Trajectory) -> Result<(), OtgError> {
    validate(input)?;
    match calculate_with(input, out, true) {
        // Following profile tails (below) restricts a joint to isolated durations; if the
        // joints then have no common duration, brake those joints instead.
        Err(OtgError::Internal { .. }) => calculate_with(input, out, false),
        r => r,
    }
}

/// The profiles from `d`'s start that never bring the acceleration to zero (direct
/// branches, a single arc), or None. A state whose stop velocity is beyond vmax but whose
/// target has a non-zero acceleration can lie on such a tail (the last arcs of a profile
/// towards that target): its velocity is monotone between v0 and vf, so within the limits,
/// and braking would throw the rest of the trajectory away.
fn profile_tail(d: &Dof) -> Option<Feasible> {
    let slack = 1.0 + TARGET_SLACK;
    if d.start.a.abs() > d.amax * slack || d.start.v.abs() > d.vmax * slack {
        return None;
    }
    let all = feasible(d);
    let mut f = Feasible::empty();
    for c in &all.comps[..all.n] {
        if matches!(c.kind, Kind::Direct(_) | Kind::Arc { .. }) {
            f.push(*c);
        }
    }
    (f.n > 0).then_some(f)
}

/// [`calculate`] after validation; `tails` allows following a profile tail instead of
/// braking.
fn calculate_with(input: &Input, out: &mut Trajectory, tails: bool) -> Result<(), OtgError> {
    let n = input.dofs;
    let mut w = Work {
        dof: [None; MAX_DOFS],
        feas: [None; MAX_DOFS],
        t_brake: [0.0; MAX_DOFS],
        rev: [None; MAX_DOFS],
    };
    out.dofs = n;
    out.limiting = None;
    let mut lower = input.minimum_duration.unwrap_or(0.0);
    for k in 0..n {
        let cur = Pva {
            p: input.current.position[k],
            v: input.current.velocity[k],
            a: input.current.acceleration[k],
        };
        out.profiles[k] = Profile::new(cur);
        out.independent_min[k] = 0.0;
        if !input.enabled(k) {
            continue;
        }
        let l = &input.limits;
        let (vm, am, jm) = (l.max_velocity[k], l.max_acceleration[k], l.max_jerk[k]);
        let target = Pva {
            p: input.target.position[k],
            v: input.target.velocity[k],
            a: input.target.acceleration[k],
        };
        let after = brake(cur, vm, am, jm, &mut out.profiles[k]);
        let (d, f) = if out.profiles[k].is_empty() {
            let d = Dof::new(after, target, vm, am, jm);
            (d, feasible(&d))
        } else {
            // A state beyond the stop-velocity limit that lies on a single arc onto the
            // target needs no brake: follow the arc.
            let d0 = Dof::new(cur, target, vm, am, jm);
            match single_arc(&d0) {
                Some(c) => {
                    out.profiles[k] = Profile::new(cur);
                    let mut f = Feasible::empty();
                    f.push(c);
                    (d0, f)
                }
                None => match tails.then(|| profile_tail(&d0)).flatten() {
                    Some(f) => {
                        out.profiles[k] = Profile::new(cur);
                        (d0, f)
                    }
                    None => {
                        let d = Dof::new(after, target, vm, am, jm);
                        (d, feasible(&d))
                    }
                },
            }
        };
        w.t_brake[k] = out.profiles[k].duration();
        if f.n == 0 || !f.t_min.is_finite() {
            return Err(OtgError::Internal {
                joint: k,
                what: "no feasible profile in step 1",
            });
        }
        let tmin = w.t_brake[k] + f.t_min;
        out.independent_min[k] = tmin;
        if tmin > lower {
            lower = tmin;
            out.limiting = Some(k);
        }
        w.dof[k] = Some(d);
        w.feas[k] = Some(f);
    }

    // Scan candidates upward from the largest minimum.
    let mut t = lower;
    let mut found = false;
    for _ in 0..(MAX_DOFS * super::step1::MAX_COMPONENTS + 2) {
        let eps = 1e-11 * (1.0 + t);
        // Cheap test first (components of every joint), then the free-reversal solve only for
        // the joints that miss.
        let all = (0..n).all(|k| w.contains(k, t, eps));
        if all {
            found = true;
            break;
        }
        let mut next = f64::INFINITY;
        let mut owner = None;
        for k in 0..n {
            if let Some(f) = &w.feas[k] {
                for c in &f.comps[..f.n] {
                    let tc = c.t_lo + w.t_brake[k];
                    if tc > t + eps && tc < next {
                        next = tc;
                        owner = Some(k);
                    }
                }
            }
        }
        if !next.is_finite() {
            break;
        }
        t = next;
        out.limiting = owner;
    }
    if !found {
        return Err(OtgError::Internal {
            joint: out.limiting.unwrap_or(0),
            what: "synchronization found no common duration",
        });
    }
    if t > MAX_DURATION {
        return Err(OtgError::DurationTooLong {
            duration: t,
            cap: MAX_DURATION,
        });
    }
    out.duration = t;

    // Step 2 for every joint.
    let eps = 1e-11 * (1.0 + t);
    for k in 0..n {
        let (Some(d), Some(f)) = (&w.dof[k], &w.feas[k]) else {
            continue;
        };
        let tk = t - w.t_brake[k];
        let ok = match f.find(tk, eps) {
            Some(c) => build(d, c, tk, &mut out.profiles[k]),
            None => match w.rev[k] {
                Some((tr, r)) if tr == tk => reversal::build(d, r, tk, &mut out.profiles[k]),
                _ => match reversal::solve(d, tk) {
                    Some(r) => reversal::build(d, r, tk, &mut out.profiles[k]),
                    None => false,
                },
            },
        };
        if !ok {
            return Err(OtgError::Internal {
                joint: k,
                what: "step 2 failed",
            });
        }
        out.profiles[k].snap_end(d.target);
        // A profile may end a rounding error after t; the trajectory ends with the last one.
        if out.profiles[k].duration() > out.duration {
            out.duration = out.profiles[k].duration();
        }
        if let Some(pl) = &input.position_limits {
            let (lo, hi) = out.profiles[k].position_range();
            let slack = 1e-12 * (1.0 + pl.min[k].abs().max(pl.max[k].abs()));
            if lo < pl.min[k] - slack {
                return Err(OtgError::PositionLimit {
                    joint: k,
                    field: Field::MinPosition,
                    value: pl.min[k],
                });
            }
            if hi > pl.max[k] + slack {
                return Err(OtgError::PositionLimit {
                    joint: k,
                    field: Field::MaxPosition,
                    value: pl.max[k],
                });
            }
        }
    }
    Ok(())
}
