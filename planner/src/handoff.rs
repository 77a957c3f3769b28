//! The needle handoff task: from whichever arm holds the needle to the other, as one path.
//!
//! # Steps (DESIGN.md §3, issue #7)
//! 1. `transit`: the receiver goes to the pre-grasp with its jaw opening on the way (the jaw
//!    is part of the composite waypoint). When the holder has to move to the handoff pose,
//!    both arms move in this step and are planned and checked together (10-D).
//! 2. `final_approach`: the receiver, pre-grasp to grasp, jaw open; the receiver's jaw may
//!    touch the needle (`CONTACT_RECEIVER_JAW_NEEDLE`), at the fine resolution.
//! 3. `close`: the receiver's jaw closes to `jaw.hold` and dwells `jaw.dwell_after_close`:
//!    the plant hands the needle over when its success check passes.
//! 4. `release`: the holder's jaw opens to `jaw.open`; the receiver now carries the needle.
//! 5. `escape`: the receiver moves the needle `escape_m` along the down direction, out of
//!    the old holder's open jaw: the wire runs through the jaw tips across the jaw's opening
//!    plane, so moving it away from the pivot is the one direction that cannot drag it
//!    through a jaw half. Both jaws may touch the needle here.
//! 6. `retract`: the receiver moves `retract_m` further, horizontally away from the old
//!    holder, planned with only its own jaw allowed to touch the needle: a drag through the
//!    old holder's jaw is a collision here.
//!
//! # The optimal handoff pose
//! [`plan_handoff`] scores candidate holder poses (see [`crate::handoff_pose`]) by the
//! execution time of the whole plan as the controller times it, and keeps the fastest
//! (ties: the lowest index). With `fixed` only candidate 0 is planned.

use std::time::Instant;

use nalgebra::Vector3;
use shm_types::FailReason;
use shm_types::msg::path::{CONTACT_HOLDER_JAW_NEEDLE, CONTACT_RECEIVER_JAW_NEEDLE};
use sim_bridge::ArmId;
use sim_bridge::collision::{AllowedContacts, HandoffStep, World};
use sim_bridge::description::JointLimits;
use sim_bridge::handoff::{check_success, down_direction, handoff_goals};
use sim_bridge::needle::NeedlePlacement;
use sim_bridge::plant::Joints2;

use crate::daemon_path::{LegReport, PlanStep, TaskPlan, plan_execution_time};
use crate::error::PlannerError;
use crate::handoff_pose::{Candidate, candidate_poses};
use crate::leg::{LegSpec, plan_leg};
use crate::options::PlannerOptions;
use crate::world_space::{Goal, WorldConfig};

/// Settings of the handoff task.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct HandoffConfig {
    /// Keep candidate 0 (the scenario's handoff pose).
    pub fixed: bool,
    /// Candidates on the ring around candidate 0's tool tip.
    pub ring: usize,
    /// Radius of that ring (m).
    pub ring_radius_m: f64,
    /// Candidates above and below candidate 0's tool tip, at this offset (m); 0 = none.
    pub height_m: f64,
    /// How far the receiver moves the needle out of the old holder's jaw (m).
    pub escape_m: f64,
    /// How far the receiver then retracts, away from the old holder (m).
    pub retract_m: f64,
}

impl Default for HandoffConfig {
    fn default() -> Self {
        // 6 ring poses at 30 mm plus one 20 mm above and one below: 9 candidates. The ring
        // stays within the reach where the receiver's tool-down IK has solutions for the
        // shipped arms; the escape clears the 10 mm jaws of the holder with margin for the
        // needle's 1.4 mm spheres and the corridor inflation.
        HandoffConfig {
            fixed: false,
            ring: 6,
            ring_radius_m: 0.03,
            height_m: 0.02,
            escape_m: 0.02,
            retract_m: 0.04,
        }
    }
}

/// Everything a handoff is planned from.
#[derive(Debug, Clone)]
pub struct HandoffContext<'a> {
    /// The world of the scenario.
    pub world: &'a World,
    /// Both arms' setpoints now.
    pub start: Joints2,
    /// The needle in its holder's jaw.
    pub placement: NeedlePlacement,
    /// Candidate 0: the holder's handoff pose.
    pub pose0: [f64; 5],
    /// Search options per leg.
    pub opts: PlannerOptions,
    /// Resolutions and corridor.
    pub world_cfg: WorldConfig,
    /// Handoff settings.
    pub cfg: HandoffConfig,
    /// Joint limits (for the execution time).
    pub limits: [JointLimits; 2],
}

/// One row of the candidate table.
#[derive(Debug, Clone, PartialEq)]
pub struct CandidateRow {
    /// The candidate index (0 = the scenario's pose).
    pub index: usize,
    /// The holder's tool tip there (world, m).
    pub tip: [f64; 3],
    /// The execution time of the whole plan (s), when it was planned.
    pub execution_s: Option<f64>,
    /// Waypoints of the plan.
    pub waypoints: usize,
    /// Planning wall time (ms).
    pub planning_ms: f64,
    /// `ok`, or why it was dropped.
    pub status: String,
}

/// A planned handoff.
#[derive(Debug, Clone)]
pub struct HandoffPlan {
    /// The steps.
    pub plan: TaskPlan,
    /// The arm that held the needle.
    pub holder: ArmId,
    /// The arm that takes it.
    pub receiver: ArmId,
    /// The holder's pose during the handoff.
    pub holder_pose: [f64; 5],
    /// The receiver's grasp joints (jaw at hold).
    pub grasp: [f64; 5],
    /// The needle placement in the receiver's jaw after the handover.
    pub new_placement: NeedlePlacement,
    /// Execution time of the plan (s).
    pub execution_s: f64,
    /// The candidate table.
    pub candidates: Vec<CandidateRow>,
    /// The chosen row.
    pub chosen: usize,
}

/// Why no handoff was planned.
#[derive(Debug, Clone)]
pub struct HandoffFailure {
    /// The wire reason.
    pub reason: FailReason,
    /// One line a user can act on.
    pub detail: String,
    /// The legs planned before the failure (statistics).
    pub legs: Vec<LegReport>,
    /// The candidate table.
    pub candidates: Vec<CandidateRow>,
}

/// Plans the handoff at every candidate pose and keeps the fastest.
///
/// # Returns
/// The plan, or a failure naming the reason of candidate 0 (or of the first candidate
/// that got furthest) when none could be planned. `Err` only for malformed input.
///
/// # Behavior
/// Deterministic for a given context: each candidate is planned with the same seed and a
/// check budget; candidates are visited in index order.
pub fn plan_handoff(
    ctx: &HandoffContext<'_>,
) -> Result<Result<HandoffPlan, HandoffFailure>, PlannerError> {
    let holder = ctx.placement.holder;
    let robot = &ctx.world.robot;
    let mut cands: Vec<Candidate> = candidate_poses(robot, holder, &ctx.pose0, &ctx.cfg);
    if ctx.cfg.fixed {
        cands.truncate(1);
    }
    let mut rows = Vec::new();
    let mut best: Option<HandoffPlan> = None;
    let mut first_failure: Option<HandoffFailure> = None;
    for c in &cands {
        let t0 = Instant::now();
        let mut row = CandidateRow {
            index: c.index,
            tip: c.tip,
            execution_s: None,
            waypoints: 0,
            planning_ms: 0.0,
            status: String::new(),
        };
        let q = match &c.q {
            Ok(q) => *q,
            Err(e) => {
                row.status = e.clone();
                rows.push(row);
                continue;
            }
        };
        match plan_at(ctx, &q)? {
            Ok(p) => {
                row.execution_s = Some(p.execution_s);
                row.waypoints = p.plan.n_waypoints();
                row.status = "ok".into();
                let better = best.as_ref().is_none_or(|b| p.execution_s < b.execution_s);
                if better {
                    let mut p = p;
                    p.chosen = c.index;
                    best = Some(p);
                }
            }
            Err(f) => {
                row.status = format!("{:?}: {}", f.reason, f.detail);
                if first_failure.is_none() {
                    first_failure = Some(f);
                }
            }
        }
        row.planning_ms = t0.elapsed().as_secs_f64() * 1e3;
        rows.push(row);
    }
    Ok(match best {
        Some(mut b) => {
            b.candidates = rows;
            Ok(b)
        }
        None => {
            let mut f = first_failure.unwrap_or(HandoffFailure {
                reason: FailReason::GoalUnreachable,
                detail: "no candidate handoff pose is reachable".into(),
                legs: Vec::new(),
                candidates: Vec::new(),
            });
            f.candidates = rows;
            Err(f)
        }
    })
}

fn fail(reason: FailReason, detail: String, legs: Vec<LegReport>) -> HandoffFailure {
    HandoffFailure {
        reason,
        detail,
        legs,
        candidates: Vec::new(),
    }
}

/// Plans the handoff with the holder at `holder_pose`.
pub fn plan_at(
    ctx: &HandoffContext<'_>,
    holder_pose: &[f64; 5],
) -> Result<Result<HandoffPlan, HandoffFailure>, PlannerError> {
    let world = ctx.world;
    let robot = &world.robot;
    let setup = &robot.setup;
    let jaw = setup.jaw;
    let holder = ctx.placement.holder;
    let receiver = holder.other();
    let (h, r) = (holder.index(), receiver.index());
    let mut legs = Vec::new();
    let mut plan = TaskPlan::default();

    let goals = match handoff_goals(
        robot,
        &world.needle,
        &ctx.placement,
        holder_pose,
        &ctx.start[r],
        jaw.open,
    ) {
        Ok(g) => g,
        Err(e) => {
            return Ok(Err(fail(
                FailReason::GoalUnreachable,
                format!("handoff goals: {e}"),
                legs,
            )));
        }
    };

    // The grasp must pass the success check as planned, or the holder would let go of a
    // needle nobody holds.
    let planned = check_success(
        robot,
        &world.needle,
        &ctx.placement,
        holder_pose,
        &goals.grasp,
    );
    if !planned.success {
        return Ok(Err(fail(
            FailReason::GoalUnreachable,
            format!(
                "no grasp within tolerance from this handoff pose: position {:.2} mm, axis {:.1} deg, tangent {:.1} deg",
                planned.position_error_mm, planned.axis_error_deg, planned.tangent_error_deg
            ),
            legs,
        )));
    }

    // 1. transit: receiver to the pre-grasp (jaw opening), the holder to its pose if needed.
    let holder_moves = ctx.start[h]
        .iter()
        .zip(holder_pose)
        .any(|(a, b)| (a - b).abs() > 1e-9);
    let mut target = ctx.start;
    target[h] = *holder_pose;
    target[r] = goals.pregrasp;
    let arms = if holder_moves {
        vec![holder, receiver]
    } else {
        vec![receiver]
    };
    let mut sorted = arms.clone();
    sorted.sort();
    let goal_state: Vec<f64> = sorted.iter().flat_map(|a| target[a.index()]).collect();
    let transit = LegSpec {
        name: "transit",
        world,
        arms,
        start: ctx.start,
        goal: Goal::Joints(goal_state),
        needle: Some(ctx.placement),
        allowed: AllowedContacts::for_step(HandoffStep::Transit, holder),
        contacts: CONTACT_HOLDER_JAW_NEEDLE,
        resolution: ctx.world_cfg.resolution,
    };
    let mut q = match leg(&transit, ctx, &mut legs)? {
        Ok((step, end)) => {
            plan.push(step);
            end
        }
        Err(f) => return Ok(Err(f.with_legs(legs))),
    };

    // 2. final approach.
    let approach = LegSpec {
        name: "final_approach",
        world,
        arms: vec![receiver],
        start: q,
        goal: Goal::Joints(goals.grasp.to_vec()),
        needle: Some(ctx.placement),
        allowed: AllowedContacts::for_step(HandoffStep::FinalApproach, holder),
        contacts: CONTACT_RECEIVER_JAW_NEEDLE | CONTACT_HOLDER_JAW_NEEDLE,
        resolution: ctx.world_cfg.final_approach_resolution,
    };
    q = match leg(&approach, ctx, &mut legs)? {
        Ok((step, end)) => {
            plan.push(step);
            end
        }
        Err(f) => return Ok(Err(f.with_legs(legs))),
    };

    // 3. close and dwell; 4. release.
    let both = CONTACT_RECEIVER_JAW_NEEDLE | CONTACT_HOLDER_JAW_NEEDLE;
    plan.push(PlanStep::Jaw {
        name: "close",
        arm: receiver,
        target: jaw.hold,
        dwell_s: jaw.dwell_after_close,
        contacts: both,
    });
    q[r][4] = jaw.hold;
    let grasp = q[r];
    plan.push(PlanStep::Jaw {
        name: "release",
        arm: holder,
        target: jaw.open,
        dwell_s: 0.0,
        contacts: both,
    });
    q[h][4] = jaw.open;

    // The needle as the plant hands it over: same world pose, now in the receiver's jaw.
    let needle_world = world
        .needle
        .world_pose(&ctx.placement, &robot.arm(holder).tool_pose(&q[h]));
    let new_placement = world.needle.transfer(
        &needle_world,
        receiver,
        &robot.arm(receiver).tool_pose(&q[r]),
    );

    // 5. escape: along the down direction, out of the old holder's open jaw.
    let down = down_direction(robot, holder);
    let tip = robot.arm(receiver).tool_pose(&q[r]).pos;
    let escape_tip = tip + down * ctx.cfg.escape_m;
    let escape_q = match robot.arm(receiver).ik_tool_down(&escape_tip, &q[r]) {
        Ok(v) => v,
        Err(e) => {
            return Ok(Err(fail(
                FailReason::GoalUnreachable,
                format!("escape pose: {e}"),
                legs,
            )));
        }
    };
    let escape = LegSpec {
        name: "escape",
        world,
        arms: vec![receiver],
        start: q,
        goal: Goal::Joints(escape_q.to_vec()),
        needle: Some(new_placement),
        allowed: AllowedContacts::for_step(HandoffStep::Retract, holder),
        // After the handover the old holder is the "other" arm: its jaw may touch here.
        contacts: both,
        resolution: ctx.world_cfg.final_approach_resolution,
    };
    q = match leg(&escape, ctx, &mut legs)? {
        Ok((step, end)) => {
            plan.push(step);
            end
        }
        Err(f) => return Ok(Err(f.with_legs(legs))),
    };

    // 6. retract: horizontally away from the old holder's tool tip, strict contacts.
    let holder_tip = robot.arm(holder).tool_pose(&q[h]).pos;
    let mut away: Vector3<f64> = escape_tip - holder_tip;
    away -= down * away.dot(&down);
    if away.norm() < 1e-6 {
        away = -robot.arm(receiver).base.axis(0);
    }
    let away = away.normalize();
    let mut retract_q = None;
    let mut last_err = String::new();
    // The direction away from the holder first; then tilted down, then straight down.
    for dir in [away, (away + down).normalize(), down] {
        let t = escape_tip + dir * ctx.cfg.retract_m;
        match robot.arm(receiver).ik_tool_down(&t, &q[r]) {
            Ok(v) => {
                retract_q = Some(v);
                break;
            }
            Err(e) => last_err = e.to_string(),
        }
    }
    let Some(retract_q) = retract_q else {
        return Ok(Err(fail(
            FailReason::GoalUnreachable,
            format!("retract pose: {last_err}"),
            legs,
        )));
    };
    let retract = LegSpec {
        name: "retract",
        world,
        arms: vec![receiver],
        start: q,
        goal: Goal::Joints(retract_q.to_vec()),
        needle: Some(new_placement),
        allowed: AllowedContacts::for_step(HandoffStep::Done, holder),
        contacts: 0,
        resolution: ctx.world_cfg.resolution,
    };
    match leg(&retract, ctx, &mut legs)? {
        Ok((step, _)) => plan.push(step),
        Err(f) => return Ok(Err(f.with_legs(legs))),
    }
    plan.legs = legs;
    let execution_s =
        plan_execution_time(&plan, &ctx.limits, &world.robot.setup.corridor, &ctx.start)?;
    Ok(Ok(HandoffPlan {
        plan,
        holder,
        receiver,
        holder_pose: *holder_pose,
        grasp,
        new_placement,
        execution_s,
        candidates: Vec::new(),
        chosen: 0,
    }))
}

impl HandoffFailure {
    fn with_legs(mut self, legs: Vec<LegReport>) -> Self {
        self.legs = legs;
        self
    }
}

type LegResult = Result<(PlanStep, Joints2), HandoffFailure>;

fn leg(
    spec: &LegSpec<'_>,
    ctx: &HandoffContext<'_>,
    legs: &mut Vec<LegReport>,
) -> Result<LegResult, PlannerError> {
    Ok(match plan_leg(spec, &ctx.opts, &ctx.world_cfg)? {
        Ok(s) => {
            legs.push(s.report);
            Ok((s.step, s.end))
        }
        Err((f, report)) => {
            legs.push(report);
            Err(fail(
                f.reason(),
                format!("{}: {}", spec.name, f.describe()),
                Vec::new(),
            ))
        }
    })
}
