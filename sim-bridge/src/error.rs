//! The one error type of this crate.

use crate::ids::ArmId;

/// Every failure of sim-bridge: description loading and validation, lookups and IK.
///
/// Description errors always carry the TOML key path (`setup[0].arm[1].capsule_radii[3]`), so
/// a user can find the offending entry without reading code.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum Error {
    /// The file is not valid TOML, or a key is missing, unknown or of the wrong type.
    #[error("scene file: key `{path}`: {message}")]
    Parse {
        /// Dotted key path with array indices, e.g. `setup[1].arm[0].base_xyz`.
        path: String,
        /// What the parser said.
        message: String,
    },
    /// A value parsed but is not acceptable (negative radius, min > max, NaN, ...).
    #[error("scene file: key `{path}`: {message}")]
    Invalid {
        /// Dotted key path with array indices.
        path: String,
        /// Why the value is rejected.
        message: String,
    },
    /// A setup name that the scene file does not define.
    #[error("unknown setup `{name}` (known: {known})")]
    UnknownSetup {
        /// The requested name.
        name: String,
        /// Comma-separated known names.
        known: String,
    },
    /// A scenario name that the scene file does not define.
    #[error("unknown scenario `{name}` (known: {known})")]
    UnknownScenario {
        /// The requested name.
        name: String,
        /// Comma-separated known names.
        known: String,
    },
    /// An arm name other than `needle_arm` / `gripper_arm`.
    #[error("unknown arm `{name}` (expected `needle_arm` or `gripper_arm`)")]
    UnknownArm {
        /// The requested name.
        name: String,
    },
    /// IK: the target lies outside the arm's workspace (no real solution).
    #[error("{arm}: target ({x:.4}, {y:.4}, {z:.4}) is unreachable: {reason}")]
    Unreachable {
        /// The arm asked.
        arm: ArmId,
        /// Target x in the world (m).
        x: f64,
        /// Target y in the world (m).
        y: f64,
        /// Target z in the world (m).
        z: f64,
        /// Which condition failed.
        reason: &'static str,
    },
    /// IK: real solutions exist but every branch violates a joint limit.
    #[error(
        "{arm}: all {branches} IK branches violate limits; nearest: joint {joint} = {value:.5} not in [{min:.5}, {max:.5}]"
    )]
    OutsideLimits {
        /// The arm asked.
        arm: ArmId,
        /// How many real branches were found.
        branches: usize,
        /// Joint index (0..4) of the smallest violation among branches.
        joint: usize,
        /// The violating value.
        value: f64,
        /// Its lower limit.
        min: f64,
        /// Its upper limit.
        max: f64,
    },
    /// Numerical IK stopped before the residual fell below the tolerance.
    #[error(
        "{arm}: numerical IK did not converge, residual {residual:.3e} m after {iterations} iterations"
    )]
    NotConverged {
        /// The arm asked.
        arm: ArmId,
        /// Final position residual (m).
        residual: f64,
        /// Iterations run.
        iterations: usize,
    },
    /// A recording could not be written, read or decoded (MCAP, JSON or a field).
    #[error("recording {path}: {message}")]
    Recording {
        /// The file, or the field path inside a message (`ArmState.arms[1].setpoint_p`).
        path: String,
        /// What went wrong.
        message: String,
    },
}

/// Result alias of this crate.
pub type Result<T> = core::result::Result<T, Error>;
