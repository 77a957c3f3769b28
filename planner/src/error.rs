//! The one error type of the planner library.

/// Malformed input to the planner (a failed plan is not an error: see
/// [`crate::options::Failure`]).
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum PlannerError {
    /// The space is inconsistent (limits, weights, resolution).
    #[error("bad space of dimension {dim}: {reason}")]
    BadSpace {
        /// Its dimension.
        dim: usize,
        /// What is wrong.
        reason: String,
    },
    /// A state of the wrong length.
    #[error("{what} has {got} values, the space has {expected} dimensions")]
    Dimension {
        /// `start` or `goal`.
        what: &'static str,
        /// The space's dimension.
        expected: usize,
        /// The length given.
        got: usize,
    },
    /// A NaN or infinite value.
    #[error("{what}[{index}] is not finite")]
    NonFinite {
        /// `start` or `goal`.
        what: &'static str,
        /// The index.
        index: usize,
    },
    /// An option out of range.
    #[error("option {name} = {value} is out of range")]
    BadOption {
        /// The option.
        name: &'static str,
        /// The value.
        value: f64,
    },
    /// A planning problem file could not be read or is invalid.
    #[error("problem {path}: {reason}")]
    Problem {
        /// Where it came from.
        path: String,
        /// What is wrong.
        reason: String,
    },
    /// The world model refused a request (unknown scenario, IK failure, ...).
    #[error("world model: {0}")]
    World(#[from] sim_bridge::Error),
}
