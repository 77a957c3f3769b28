//! `PlanResult`: the planner's answer to one request.

use iceoryx2::prelude::ZeroCopySend;

use crate::check::{self, wire_enum};
use crate::error::{Result, ShmError};
use crate::field::{Field, Text};
use crate::header::Header;
use crate::msg::{Qos, message};

wire_enum! {
    /// The outcome of a request.
    PlanStatus {
        /// A path was published (`path_id`).
        Planned = 1,
        /// The request was valid but planning failed (`reason`).
        Failed = 2,
        /// The request was refused before planning (`reason`).
        Rejected = 3,
    }
}

wire_enum! {
    /// Why a request failed or was refused; each names something a user can act on.
    FailReason {
        /// No failure.
        None = 0,
        /// The budget ran out before any collision-free path was found.
        NoSolution = 1,
        /// The start state collides (see `detail`).
        StartInCollision = 2,
        /// The goal state collides (see `detail`).
        GoalInCollision = 3,
        /// The Cartesian goal is out of reach.
        GoalUnreachable = 4,
        /// The goal lies outside the joint limits.
        GoalOutsideLimits = 5,
        /// The request failed validation (see `detail`).
        InvalidRequest = 6,
        /// The scenario is not in the planner's scene.
        UnknownScenario = 7,
        /// The scenario belongs to another setup than the planner's.
        WrongSetup = 8,
        /// The controller runs another robot description.
        RobotHashMismatch = 9,
        /// No controller state has been received.
        ControllerUnavailable = 10,
        /// The controller is in fault or e-stop, or disabled.
        ControllerNotReady = 11,
        /// The controller did not come to rest after a hold.
        HoldTimeout = 12,
        /// The path does not fit the wire capacity.
        PathTooLong = 13,
        /// A bug or an unexpected condition (see `detail`).
        Internal = 14,
    }
}

wire_enum! {
    /// What ended a planning run.
    TerminatedBy {
        /// Not applicable (refused before planning).
        NotRun = 0,
        /// The iteration budget.
        Iterations = 1,
        /// The validity-check budget.
        Checks = 2,
        /// The wall-clock cap (a non-deterministic cut).
        Time = 3,
        /// The path could not improve any more.
        Converged = 4,
        /// A direct connection was valid; no search was needed.
        Direct = 5,
    }
}

/// Planning statistics.
#[repr(C)]
#[derive(Debug, Clone, Copy, Default, PartialEq, ZeroCopySend)]
pub struct PlanStats {
    /// Wall time of planning, in ns.
    pub time_ns: u64,
    /// Wall time to the first solution, in ns (0 if none).
    pub first_solution_ns: u64,
    /// Iterations run.
    pub iterations: u64,
    /// Nodes in the tree(s).
    pub tree_size: u64,
    /// Validity checks made.
    pub validity_checks: u64,
    /// Cost of the returned path in the weighted joint metric (0 if none).
    pub cost: f64,
    /// Execution time of the returned path as the controller's generator times it, in s.
    pub execution_s: f64,
    /// A [`TerminatedBy`] tag.
    pub terminated_by: u32,
    /// Padding, kept zero.
    pub reserved: u32,
}

/// The planner's answer to one request.
#[repr(C)]
#[derive(Debug, Clone, Copy, ZeroCopySend)]
#[type_name("davinci.PlanResult.v1")]
pub struct PlanResult {
    /// Sender header.
    pub header: Header,
    /// The request answered.
    pub request_id: u64,
    /// The requesting client.
    pub client_id: u64,
    /// The path published, if `status` is Planned.
    pub path_id: u64,
    /// A [`PlanStatus`] tag.
    pub status: u32,
    /// A [`FailReason`] tag.
    pub reason: u32,
    /// Statistics.
    pub stats: PlanStats,
    /// Human-readable detail, e.g. `"gripper_arm.shaft hits sphere s1"`.
    pub detail: Text<96>,
}

message!(
    PlanResult,
    "planner/result",
    Qos {
        history: 0,
        max_subscriber_buffer: 64,
        max_borrowed: 2,
        max_publishers: 4,
        max_subscribers: 8,
        max_nodes: 24,
    }
);

/// A validated result.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ValidPlanResult<'a> {
    /// The status.
    pub status: PlanStatus,
    /// The reason.
    pub reason: FailReason,
    /// What ended planning.
    pub terminated_by: TerminatedBy,
    /// The detail text.
    pub detail: &'a str,
}

/// Validates a result: tags, finite statistics and the detail text.
pub fn validate_plan_result(m: &PlanResult) -> Result<ValidPlanResult<'_>> {
    let status = PlanStatus::from_tag(Field::new("status"), m.status)?;
    let reason = FailReason::from_tag(Field::new("reason"), m.reason)?;
    let terminated_by =
        TerminatedBy::from_tag(Field::new("stats.terminated_by"), m.stats.terminated_by)?;
    if (status == PlanStatus::Planned) != (reason == FailReason::None) {
        return Err(ShmError::Invalid {
            field: Field::new("reason"),
            reason: "must be None exactly when the status is Planned",
        });
    }
    check::non_negative(Field::new("stats.cost"), m.stats.cost)?;
    check::non_negative(Field::new("stats.execution_s"), m.stats.execution_s)?;
    let detail = check::text(Field::new("detail"), &m.detail)?;
    Ok(ValidPlanResult {
        status,
        reason,
        terminated_by,
        detail,
    })
}
