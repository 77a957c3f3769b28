//! Planner options, budgets and the result of one planning run.

use std::time::Duration;

use shm_types::{FailReason, TerminatedBy};

/// Which search runs.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Algorithm {
    /// The default: RRT-Connect to the first solution, then informed RRT* on the merged
    /// tree for the remaining budget.
    ConnectStar,
    /// RRT-Connect only: stops at the first solution.
    Connect,
    /// RRT* from the start with goal bias and the cost-to-go bias, uniform sampling
    /// throughout (the paper's algorithm, done right).
    Star,
    /// RRT* with goal and cost-to-go bias, informed sampling once a solution exists.
    InformedStar,
}

impl Algorithm {
    /// Parse a name: `default`/`connect-star`, `RRTConnect`, `RRTstar`, `InformedRRTstar`
    /// (case-insensitive, `-`/`_` ignored).
    pub fn from_name(name: &str) -> Option<Algorithm> {
        let n: String = name
            .chars()
            .filter(|c| *c != '-' && *c != '_')
            .collect::<String>()
            .to_lowercase();
        match n.as_str() {
            "default" | "connectstar" | "rrtconnectstar" => Some(Algorithm::ConnectStar),
            "rrtconnect" | "connect" => Some(Algorithm::Connect),
            "rrtstar" | "star" => Some(Algorithm::Star),
            "informedrrtstar" | "informed" => Some(Algorithm::InformedStar),
            _ => None,
        }
    }

    /// The canonical name.
    pub fn name(self) -> &'static str {
        match self {
            Algorithm::ConnectStar => "ConnectRRTstar",
            Algorithm::Connect => "RRTConnect",
            Algorithm::Star => "RRTstar",
            Algorithm::InformedStar => "InformedRRTstar",
        }
    }
}

/// What may end a run. A run ended by iterations or checks is deterministic; the time limit
/// is only a cap.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Budget {
    /// Search iterations (samples drawn).
    pub max_iterations: Option<u64>,
    /// Validity checks.
    pub max_checks: Option<u64>,
    /// Wall-clock cap.
    pub time_limit: Option<Duration>,
}

/// All knobs of a run.
#[derive(Debug, Clone, PartialEq)]
pub struct PlannerOptions {
    /// The search.
    pub algorithm: Algorithm,
    /// The budget.
    pub budget: Budget,
    /// Seed of the ChaCha8 generator (the only randomness).
    pub seed: u64,
    /// Maximum steering step (weighted); `None` = 0.2 × the space's diameter (OMPL's
    /// default range).
    pub range: Option<f64>,
    /// Probability of sampling the goal (RRT* phases without a solution).
    pub goal_bias: f64,
    /// Probability of the cost-to-go step: extend the node nearest the goal towards it.
    pub heuristic_bias: f64,
    /// Multiplier on the Karaman–Frazzoli radius (≥ 1 keeps asymptotic optimality).
    pub rewire_factor: f64,
    /// Stop when the best cost has not improved by more than `stall_tolerance` (relative)
    /// for this many iterations.
    pub stall_iterations: u64,
    /// Relative improvement that counts as progress for the stall rule.
    pub stall_tolerance: f64,
    /// Run shortcutting and pruning on the result.
    pub simplify: bool,
}

impl Default for PlannerOptions {
    fn default() -> Self {
        PlannerOptions {
            algorithm: Algorithm::ConnectStar,
            budget: Budget {
                max_iterations: None,
                max_checks: None,
                time_limit: Some(Duration::from_secs(1)),
            },
            seed: 0,
            range: None,
            goal_bias: 0.05,
            heuristic_bias: 0.05,
            rewire_factor: 1.1,
            stall_iterations: 30_000,
            stall_tolerance: 1e-4,
            simplify: true,
        }
    }
}

/// Why no path was returned, with what a user needs to fix it.
#[derive(Debug, Clone, PartialEq)]
pub enum Failure {
    /// The start state is outside the joint limits.
    StartOutsideLimits {
        /// Joint index in the state.
        joint: usize,
        /// Its value.
        value: f64,
        /// Lower limit.
        lo: f64,
        /// Upper limit.
        hi: f64,
    },
    /// The goal state is outside the joint limits.
    GoalOutsideLimits {
        /// Joint index in the state.
        joint: usize,
        /// Its value.
        value: f64,
        /// Lower limit.
        lo: f64,
        /// Upper limit.
        hi: f64,
    },
    /// The start collides.
    StartInCollision {
        /// The colliding pair.
        detail: String,
    },
    /// The goal collides.
    GoalInCollision {
        /// The colliding pair.
        detail: String,
    },
    /// A Cartesian goal has no IK solution.
    GoalUnreachable {
        /// What the IK said.
        detail: String,
    },
    /// The budget ran out before any path was found.
    NoSolution {
        /// Nodes in the tree(s).
        tree_size: u64,
        /// Least weighted distance from a start-tree node to the goal.
        closest_approach: f64,
    },
}

impl Failure {
    /// The wire reason.
    pub fn reason(&self) -> FailReason {
        match self {
            Failure::StartOutsideLimits { .. } => FailReason::InvalidRequest,
            Failure::GoalOutsideLimits { .. } => FailReason::GoalOutsideLimits,
            Failure::StartInCollision { .. } => FailReason::StartInCollision,
            Failure::GoalInCollision { .. } => FailReason::GoalInCollision,
            Failure::GoalUnreachable { .. } => FailReason::GoalUnreachable,
            Failure::NoSolution { .. } => FailReason::NoSolution,
        }
    }

    /// A snake_case name for reports and JSON.
    pub fn name(&self) -> &'static str {
        match self {
            Failure::StartOutsideLimits { .. } => "start_outside_limits",
            Failure::GoalOutsideLimits { .. } => "goal_outside_limits",
            Failure::StartInCollision { .. } => "start_in_collision",
            Failure::GoalInCollision { .. } => "goal_in_collision",
            Failure::GoalUnreachable { .. } => "goal_unreachable",
            Failure::NoSolution { .. } => "no_solution",
        }
    }

    /// One line a user can act on.
    pub fn describe(&self) -> String {
        match self {
            Failure::StartOutsideLimits {
                joint,
                value,
                lo,
                hi,
            } => {
                format!("start joint {joint} = {value:.6} is outside [{lo:.6}, {hi:.6}]")
            }
            Failure::GoalOutsideLimits {
                joint,
                value,
                lo,
                hi,
            } => {
                format!("goal joint {joint} = {value:.6} is outside [{lo:.6}, {hi:.6}]")
            }
            Failure::StartInCollision { detail } => format!("start in collision: {detail}"),
            Failure::GoalInCollision { detail } => format!("goal in collision: {detail}"),
            Failure::GoalUnreachable { detail } => format!("goal unreachable: {detail}"),
            Failure::NoSolution {
                tree_size,
                closest_approach,
            } => format!(
                "no path within the budget: {tree_size} nodes, closest approach {closest_approach:.4} to the goal"
            ),
        }
    }
}

/// The snake_case name of a [`TerminatedBy`] (`"time"`, `"checks"`, ...).
pub fn terminated_name(t: TerminatedBy) -> &'static str {
    match t {
        TerminatedBy::NotRun => "not_run",
        TerminatedBy::Iterations => "iterations",
        TerminatedBy::Checks => "checks",
        TerminatedBy::Time => "time",
        TerminatedBy::Converged => "converged",
        TerminatedBy::Direct => "direct",
    }
}

/// One improvement of the best cost.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CostPoint {
    /// Seconds since the start of planning.
    pub t: f64,
    /// Validity checks made by then.
    pub checks: u64,
    /// The new best cost.
    pub cost: f64,
}

/// Statistics of a run.
#[derive(Debug, Clone, PartialEq)]
pub struct Stats {
    /// Iterations (samples) run.
    pub iterations: u64,
    /// Nodes in the tree(s) at the end.
    pub tree_size: u64,
    /// Validity checks of the search (simplification excluded).
    pub validity_checks: u64,
    /// Validity checks made before the first solution.
    pub checks_to_first_solution: Option<u64>,
    /// Wall time to the first solution (s).
    pub time_to_first_solution: Option<f64>,
    /// Wall time of the search (s), simplification excluded.
    pub planning_time: f64,
    /// What ended the run.
    pub terminated_by: TerminatedBy,
    /// Every improvement of the best cost.
    pub cost_trace: Vec<CostPoint>,
}

/// A path after shortcutting and pruning.
#[derive(Debug, Clone, PartialEq)]
pub struct Simplified {
    /// The waypoints.
    pub path: Vec<Vec<f64>>,
    /// Its weighted cost.
    pub cost: f64,
    /// Wall time of the simplification (s).
    pub time: f64,
    /// Validity checks it made.
    pub checks: u64,
}

/// The result of one run.
#[derive(Debug, Clone, PartialEq)]
pub struct PlanOutcome {
    /// The raw planner path (start and goal exactly at its ends), if solved.
    pub path: Option<Vec<Vec<f64>>>,
    /// Weighted cost of the raw path.
    pub cost: Option<f64>,
    /// The simplified path, if asked for and solved.
    pub simplified: Option<Simplified>,
    /// Why it failed, if it did.
    pub failure: Option<Failure>,
    /// Statistics.
    pub stats: Stats,
}

impl PlanOutcome {
    /// Whether a path was found.
    pub fn solved(&self) -> bool {
        self.path.is_some()
    }

    /// The path to execute: the simplified one if present, else the raw one.
    pub fn best_path(&self) -> Option<&Vec<Vec<f64>>> {
        self.simplified
            .as_ref()
            .map(|s| &s.path)
            .or(self.path.as_ref())
    }

    /// The wire reason (`None` when solved).
    pub fn fail_reason(&self) -> FailReason {
        self.failure
            .as_ref()
            .map_or(FailReason::None, Failure::reason)
    }
}
