//! Value types in and out of the generator, and its error.

use thiserror::Error;

/// Compile-time maximum number of joints (two arms of 4 joints + jaw each).
pub const MAX_DOFS: usize = 10;

/// One value per joint.
pub type Joints = [f64; MAX_DOFS];

/// Position, velocity and acceleration of every joint.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct KinState {
    /// Positions.
    pub position: Joints,
    /// Velocities.
    pub velocity: Joints,
    /// Accelerations.
    pub acceleration: Joints,
}

/// Symmetric kinematic limits (min = −max), per joint.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Limits {
    /// Maximum |velocity|.
    pub max_velocity: Joints,
    /// Maximum |acceleration|.
    pub max_acceleration: Joints,
    /// Maximum |jerk|.
    pub max_jerk: Joints,
}

/// Optional position limits, per joint. The generator checks its trajectory against them
/// and returns [`OtgError::PositionLimit`] when it would leave them (it does not plan around
/// them).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct PositionLimits {
    /// Lower bounds.
    pub min: Joints,
    /// Upper bounds.
    pub max: Joints,
}

/// The input of one calculation: current state, target, limits and options.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Input {
    /// Number of active joints, 1..=[`MAX_DOFS`].
    pub dofs: usize,
    /// Current state.
    pub current: KinState,
    /// Target state.
    pub target: KinState,
    /// Limits.
    pub limits: Limits,
    /// Joints to plan; a disabled joint keeps its current acceleration (`p + v t + a t²/2`)
    /// and takes no part in the synchronization. `None` enables all.
    pub disabled: Option<[bool; MAX_DOFS]>,
    /// A lower bound for the synchronized duration.
    pub minimum_duration: Option<f64>,
    /// Position limits to check.
    pub position_limits: Option<PositionLimits>,
}

impl Input {
    /// True when joint `k` is planned.
    #[inline]
    pub fn enabled(&self, k: usize) -> bool {
        match &self.disabled {
            Some(d) => !d[k],
            None => true,
        }
    }
}

/// Which input field an error refers to.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Field {
    /// `current.position`
    CurrentPosition,
    /// `current.velocity`
    CurrentVelocity,
    /// `current.acceleration`
    CurrentAcceleration,
    /// `target.position`
    TargetPosition,
    /// `target.velocity`
    TargetVelocity,
    /// `target.acceleration`
    TargetAcceleration,
    /// `limits.max_velocity`
    MaxVelocity,
    /// `limits.max_acceleration`
    MaxAcceleration,
    /// `limits.max_jerk`
    MaxJerk,
    /// `position_limits.min`
    MinPosition,
    /// `position_limits.max`
    MaxPosition,
    /// a waypoint coordinate
    Waypoint,
    /// the corridor tolerance
    Tolerance,
}

impl std::fmt::Display for Field {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(match self {
            Field::CurrentPosition => "current.position",
            Field::CurrentVelocity => "current.velocity",
            Field::CurrentAcceleration => "current.acceleration",
            Field::TargetPosition => "target.position",
            Field::TargetVelocity => "target.velocity",
            Field::TargetAcceleration => "target.acceleration",
            Field::MaxVelocity => "limits.max_velocity",
            Field::MaxAcceleration => "limits.max_acceleration",
            Field::MaxJerk => "limits.max_jerk",
            Field::MinPosition => "position_limits.min",
            Field::MaxPosition => "position_limits.max",
            Field::Waypoint => "waypoint",
            Field::Tolerance => "tolerance",
        })
    }
}

/// Errors of the trajectory generator. Every one names what was wrong.
#[derive(Clone, Copy, Debug, PartialEq, Error)]
pub enum OtgError {
    /// `dofs` is 0 or above [`MAX_DOFS`].
    #[error("dofs = {dofs} is outside 1..={max}")]
    DofsOutOfRange {
        /// The value given.
        dofs: usize,
        /// The capacity.
        max: usize,
    },
    /// A value is NaN or infinite.
    #[error("joint {joint}: {field} is not finite ({value})")]
    NotFinite {
        /// Joint index.
        joint: usize,
        /// Field.
        field: Field,
        /// The value.
        value: f64,
    },
    /// A limit is zero or negative.
    #[error("joint {joint}: {field} = {value} must be positive")]
    NonPositiveLimit {
        /// Joint index.
        joint: usize,
        /// Field.
        field: Field,
        /// The value.
        value: f64,
    },
    /// The target cannot be held within the limits (|v| > vmax, |a| > amax, or its arrival
    /// arc would have to exceed vmax).
    #[error("joint {joint}: {field} = {value} is beyond the limits")]
    TargetBeyondLimits {
        /// Joint index.
        joint: usize,
        /// Field.
        field: Field,
        /// The value.
        value: f64,
    },
    /// The minimum duration is negative or not finite.
    #[error("minimum_duration = {value} is invalid")]
    InvalidMinimumDuration {
        /// The value.
        value: f64,
    },
    /// The trajectory (or a given state) leaves the position limits.
    #[error("joint {joint}: {field} {value} is violated")]
    PositionLimit {
        /// Joint index.
        joint: usize,
        /// Which bound.
        field: Field,
        /// The bound.
        value: f64,
    },
    /// The synchronized duration exceeds the cap.
    #[error("duration {duration} s exceeds the cap of {cap} s")]
    DurationTooLong {
        /// The duration found.
        duration: f64,
        /// The cap.
        cap: f64,
    },
    /// No profile could be built (a bug: tests cover this never happening on valid input).
    #[error("joint {joint}: internal calculation failure ({what})")]
    Internal {
        /// Joint index.
        joint: usize,
        /// What failed.
        what: &'static str,
    },
    /// Invalid waypoint-sequence input.
    #[error("waypoint {index}, joint {joint}: {field} invalid ({value})")]
    InvalidPath {
        /// Waypoint index.
        index: usize,
        /// Joint index.
        joint: usize,
        /// Field.
        field: Field,
        /// The value.
        value: f64,
    },
    /// Too many waypoints for the fixed capacity.
    #[error("{count} waypoints exceed the capacity of {max}")]
    TooManyWaypoints {
        /// Count given.
        count: usize,
        /// Capacity.
        max: usize,
    },
}

/// Result status of an online update.
#[must_use]
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Status {
    /// The trajectory is still running.
    Working,
    /// The target has been reached.
    Finished,
}
