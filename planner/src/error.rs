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
    /// A plan does not fit the wire capacity of a `Path`.
    #[error("the plan has {steps} steps and {waypoints} waypoints, beyond the Path capacity")]
    PathTooLong {
        /// Steps in the plan.
        steps: usize,
        /// Waypoints in the plan.
        waypoints: usize,
    },
    /// The controller's program timing refused a plan.
    #[error("timing the plan: {reason}")]
    Timing {
        /// What the executor said.
        reason: String,
    },
    /// The wire contract or the transport failed.
    #[error("transport: {0}")]
    Transport(#[from] shm_types::ShmError),
    /// The daemon configuration is invalid.
    #[error("config {key}: {reason}")]
    Config {
        /// The key (`budget.wall_ms`, `scene`, ...).
        key: String,
        /// What is wrong.
        reason: String,
    },
    /// Talking to the controller failed.
    #[error("controller: {0}")]
    Controller(String),
    /// Nothing answered in time.
    #[error("no {what} within {after_ms} ms")]
    Timeout {
        /// What was awaited.
        what: &'static str,
        /// The timeout.
        after_ms: u64,
    },
}
