//! `otg`: our jerk-limited, time-optimal online trajectory generator.
//!
//! Written from the mathematics (see docs/otg.md): per joint, the time-optimal profile from
//! any (p, v, a) to any (p, v, a) under |v| <= vmax, |a| <= amax, |j| <= jmax; the set of
//! feasible durations with its blocked intervals; time synchronization across up to
//! [`MAX_DOFS`] joints; fixed-duration profiles for the non-limiting joints; a brake
//! pre-phase for states beyond the limits; waypoint sequences inside a corridor; and
//! braking along such a path.
//!
//! Everything is a fixed-capacity value type; no calculation or evaluation allocates or
//! panics.
//!
//! # Modules
//! - [`types`]: inputs, outputs, errors.
//! - [`profile`]: one joint's constant-jerk segments and their evaluation.
//! - [`transfer`]: the time-optimal velocity transfer, the building block of all profiles.
//! - [`family`]: the profile families of one joint.
//! - [`roots`]: allocation-free root finding for them.
//! - [`step1`]: one joint's feasible durations; [`step2`]: a profile of a given duration;
//!   [`reversal`]: the fixed-duration family with a free reversal acceleration.
//! - [`brake`]: the brake pre-phase.
//! - [`sync`]: validation, synchronization, [`Trajectory`].
//! - [`online`]: the per-cycle [`Otg`] interface.
//! - [`waypoints`]: trajectories through waypoints inside a corridor; [`blend`]: their
//!   corner blends; [`path_timer`]: executing them with braking along the path; [`scale`]:
//!   its time-scale motions and their limits (the staged stop).
//! - [`eval`]: fixture-format evaluation and the re-plan loop (not real-time; allocates).

pub mod blend;
pub mod brake;
pub mod eval;
pub mod family;
pub mod online;
pub mod path_timer;
pub mod profile;
pub mod reversal;
pub mod roots;
pub mod scale;
pub mod step1;
pub mod step2;
pub mod sync;
pub mod transfer;
pub mod types;
pub mod waypoints;

pub use online::{Otg, Output};
pub use path_timer::{PathPhase, PathTimer};
pub use profile::{Profile, Pva};
pub use sync::{MAX_DURATION, Trajectory, calculate, validate};
pub use types::{
    Field, Input, Joints, KinState, Limits, MAX_DOFS, OtgError, PositionLimits, Status,
};
pub use waypoints::{MAX_WAYPOINTS, WaypointInput, WaypointTrajectory, polyline_distance};
