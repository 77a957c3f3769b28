//! One move leg of a task: a planning problem in the world space, solved, with the
//! pass-through fallback.
//!
//! # The pass-through fallback
//! The controller blends a move's corners within the corridor δ when the move's polyline is
//! free with the moving arms inflated by δ's Cartesian bound (DESIGN.md §4, first option),
//! and otherwise runs it exactly along the polyline, stopping at each corner (the second
//! option). Corridor inflation (the default) plans for the first. When a start or a goal is
//! only invalid *because of* that inflation (paper_literal's goal clears the needle arm's
//! shaft by 0.93 mm, less than the ≈ 5 mm inflation), the leg is planned again with the
//! deviation bound 0, inflated only by the bound of half a resolution step (what the
//! controller's acceptance check uses), and says so (`pass_through`): the controller's check
//! then falls back to the exact polyline for that move. A start or goal that collides then
//! is reported as it is.

use sim_bridge::ArmId;
use sim_bridge::collision::{AllowedContacts, World};
use sim_bridge::needle::NeedlePlacement;
use sim_bridge::plant::Joints2;

use crate::daemon_path::{LegReport, PlanStep};
use crate::error::PlannerError;
use crate::options::{Failure, PlannerOptions};
use crate::world_space::{Goal, WorldConfig, WorldSpace, plan_to};

/// A move leg to plan.
#[derive(Debug, Clone)]
pub struct LegSpec<'a> {
    /// The step name.
    pub name: &'static str,
    /// The world.
    pub world: &'a World,
    /// The moving arms (any order; planned in id order).
    pub arms: Vec<ArmId>,
    /// Both arms' joints at the start of the leg.
    pub start: Joints2,
    /// The goal.
    pub goal: Goal,
    /// The needle.
    pub needle: Option<NeedlePlacement>,
    /// Contacts allowed by the planner's checks.
    pub allowed: AllowedContacts,
    /// The `CONTACT_*` bits of the step.
    pub contacts: u32,
    /// Weighted edge resolution.
    pub resolution: f64,
}

/// A solved leg: the step and its report.
#[derive(Debug, Clone)]
pub struct SolvedLeg {
    /// The move step (simplified path).
    pub step: PlanStep,
    /// The search report.
    pub report: LegReport,
    /// Both arms' joints at the end.
    pub end: Joints2,
}

/// Plans one leg.
///
/// # Returns
/// The solved leg, or the failure (with the outcome for its statistics).
pub fn plan_leg(
    spec: &LegSpec<'_>,
    opts: &PlannerOptions,
    cfg: &WorldConfig,
) -> Result<Result<SolvedLeg, (Failure, LegReport)>, PlannerError> {
    let mut arms = spec.arms.clone();
    arms.sort();
    arms.dedup();
    // The pass-through world: the executed deviation is 0, so only the states between two
    // checked samples are covered (inflation by the bound of `resolution / 2`), exactly as
    // the controller's acceptance check covers them.
    let mut exact = spec.world.clone();
    exact.robot.setup.corridor.delta = 0.0;
    let attempt = |corridor: bool| {
        let world = if corridor && cfg.corridor {
            spec.world
        } else {
            &exact
        };
        let space = WorldSpace::new(
            world,
            &arms,
            spec.start,
            spec.needle,
            spec.allowed,
            spec.resolution,
            true,
        );
        let start = space.state_of(&spec.start);
        plan_to(&space, &start, &spec.goal, opts).map(|o| (o, space.joints(&start)))
    };
    let (mut outcome, _) = attempt(cfg.corridor)?;
    let mut pass_through = false;
    let inflation_only = matches!(
        outcome.failure,
        Some(Failure::GoalInCollision { .. } | Failure::StartInCollision { .. })
    );
    if cfg.corridor && inflation_only {
        let (o, _) = attempt(false)?;
        if o.solved() {
            tracing::warn!(
                leg = spec.name,
                first = %outcome.failure.as_ref().map(Failure::describe).unwrap_or_default(),
                "planned in pass-through mode: valid only without corridor inflation"
            );
            outcome = o;
            pass_through = true;
        }
    }
    let report = LegReport {
        name: spec.name,
        outcome,
        pass_through,
    };
    let Some(path) = report.outcome.best_path().cloned() else {
        let f = report
            .outcome
            .failure
            .clone()
            .unwrap_or(Failure::NoSolution {
                tree_size: 0,
                closest_approach: f64::INFINITY,
            });
        return Ok(Err((f, report)));
    };
    let mut end = spec.start;
    if let Some(last) = path.last() {
        for (k, a) in arms.iter().enumerate() {
            end[a.index()].copy_from_slice(&last[5 * k..5 * k + 5]);
        }
    }
    Ok(Ok(SolvedLeg {
        step: PlanStep::Move {
            name: spec.name,
            arms,
            waypoints: path,
            contacts: spec.contacts,
        },
        report,
        end,
    }))
}
