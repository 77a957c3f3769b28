//! From a validated request and the controller's state to a plan the controller will accept.
//!
//! # Behavior
//! - `JointGoal`, `TipGoal`, `ScenarioStart`: one move leg of the arms concerned (both arms
//!   planned together when both move), with only the holder's jaw touching the needle.
//! - `Handoff`: [`crate::handoff::plan_handoff`] from the current holder to the other arm,
//!   candidate 0 being the scenario's `static_joints` when the holder is the scenario's
//!   static arm, else the holder's current setpoint.
//! - A goal that opens the holder's jaw past the hold value is refused: the needle would
//!   drop.
//! - Every plan is checked before it is returned with the controller's own acceptance checks
//!   (`controller::accept`: continuity and the corridor with the needle handed over as the
//!   plant does), so a plan the controller would refuse is reported here, with its reason.

use shm_types::msg::plan_request::ValidPlanRequest;
use shm_types::{FailReason, PlanTask, RobotLimits, TerminatedBy, validate_path};
use sim_bridge::ArmId;
use sim_bridge::collision::{AllowedContacts, World};
use sim_bridge::metric::joint_limits;
use sim_bridge::needle::NeedlePlacement;
use sim_bridge::plant::Joints2;
use sim_bridge::scene::Scenario;

use crate::daemon_config::PlannerConfig;
use crate::daemon_path::{LegReport, PathIds, TaskPlan};
use crate::error::PlannerError;
use crate::handoff::{HandoffConfig, HandoffContext, HandoffPlan, plan_handoff};
use crate::leg::{LegSpec, plan_leg};
use crate::options::{Budget, PlannerOptions};
use crate::world_space::{Goal, WorldConfig};

/// What the planner knows about the arms when it plans.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PlanState {
    /// Both arms' setpoints.
    pub setpoint: Joints2,
    /// The needle in its holder's jaw.
    pub placement: NeedlePlacement,
}

/// A planned task.
#[derive(Debug, Clone)]
pub struct PlannedTask {
    /// The steps (empty when the arms are already at the goal).
    pub plan: TaskPlan,
    /// The handoff details, for a handoff.
    pub handoff: Option<HandoffPlan>,
    /// The execution time (s).
    pub execution_s: f64,
}

/// The outcome of planning one request.
#[derive(Debug, Clone)]
pub enum TaskOutcome {
    /// A plan.
    Planned(Box<PlannedTask>),
    /// No plan: the reason and a line a user can act on.
    Failed {
        /// The wire reason.
        reason: FailReason,
        /// The detail.
        detail: String,
        /// The legs planned (statistics).
        legs: Vec<LegReport>,
    },
}

/// The worlds of one setup.
#[derive(Debug, Clone)]
pub struct SetupWorlds {
    /// Each scenario of the setup with its world.
    pub scenarios: Vec<(Scenario, World)>,
}

impl SetupWorlds {
    /// The scenario and its world.
    pub fn get(&self, name: &str) -> Option<&(Scenario, World)> {
        self.scenarios.iter().find(|(s, _)| s.name == name)
    }
}

/// The planner options of a request: its budget, else the configured defaults.
pub fn options_for(req: &ValidPlanRequest<'_>, cfg: &PlannerConfig) -> PlannerOptions {
    let b = req.budget;
    PlannerOptions {
        budget: Budget {
            max_iterations: (b.iterations > 0).then_some(b.iterations),
            max_checks: Some(if b.checks > 0 {
                b.checks
            } else {
                cfg.budget.max_checks
            }),
            time_limit: Some(std::time::Duration::from_millis(u64::from(
                if b.wall_ms > 0 {
                    b.wall_ms
                } else {
                    cfg.budget.wall_ms
                },
            ))),
        },
        seed: req.seed,
        stall_iterations: cfg.budget.stall_iterations,
        ..PlannerOptions::default()
    }
}

fn failed(reason: FailReason, detail: impl Into<String>) -> TaskOutcome {
    TaskOutcome::Failed {
        reason,
        detail: detail.into(),
        legs: Vec::new(),
    }
}

/// Plans `req` in `scenario`'s world from `state`.
///
/// # Returns
/// The plan or the failure; `Err` only for internal errors.
pub fn plan_task(
    req: &ValidPlanRequest<'_>,
    scenario: &Scenario,
    world: &World,
    state: &PlanState,
    cfg: &PlannerConfig,
) -> Result<TaskOutcome, PlannerError> {
    let setup = &world.robot.setup;
    let limits = joint_limits(setup);
    let opts = options_for(req, cfg);
    let wcfg = WorldConfig::default();
    let holder = state.placement.holder;
    let start = state.setpoint;
    let single_move = |arms: Vec<ArmId>, goal: Goal| LegSpec {
        name: "move",
        world,
        arms,
        start,
        goal,
        needle: Some(state.placement),
        allowed: AllowedContacts::holder_only(holder),
        contacts: shm_types::msg::path::CONTACT_HOLDER_JAW_NEEDLE,
        resolution: wcfg.resolution,
    };
    let drop_limit = setup.jaw.hold + 0.05;
    let spec = match req.task {
        PlanTask::Handoff { fixed_pose } => {
            let pose0 = if holder == scenario.moving_arm.other() {
                let mut q = scenario.static_joints;
                // The holder keeps its jaw as it is: it holds the needle.
                q[4] = start[holder.index()][4];
                q
            } else {
                start[holder.index()]
            };
            let ctx = HandoffContext {
                world,
                start,
                placement: state.placement,
                pose0,
                opts,
                world_cfg: wcfg,
                cfg: HandoffConfig {
                    fixed: fixed_pose || cfg.handoff.fixed,
                    ..cfg.handoff
                },
                limits,
            };
            return Ok(match plan_handoff(&ctx)? {
                Ok(h) => {
                    log_candidates(&h);
                    match self_check(&h.plan, world, state, &limits) {
                        Ok(()) => TaskOutcome::Planned(Box::new(PlannedTask {
                            execution_s: h.execution_s,
                            plan: h.plan.clone(),
                            handoff: Some(h),
                        })),
                        Err(detail) => failed(FailReason::Internal, detail),
                    }
                }
                Err(f) => TaskOutcome::Failed {
                    reason: f.reason,
                    detail: f.detail,
                    legs: f.legs,
                },
            });
        }
        PlanTask::JointGoal { arms, goal } => {
            let arms: Vec<ArmId> = arms.arms().collect();
            for a in &arms {
                if *a == holder && goal[a.index()][4] > drop_limit {
                    return Ok(failed(
                        FailReason::InvalidRequest,
                        format!(
                            "{a} holds the needle: a jaw goal of {:.3} rad (> {drop_limit:.3}) would drop it",
                            goal[a.index()][4]
                        ),
                    ));
                }
            }
            let state_goal: Vec<f64> = arms.iter().flat_map(|a| goal[a.index()]).collect();
            single_move(arms, Goal::Joints(state_goal))
        }
        PlanTask::TipGoal {
            arm,
            xyz,
            any_orientation,
        } => single_move(
            vec![arm],
            Goal::ToolTip {
                arm,
                xyz,
                any_orientation,
                jaw: None,
            },
        ),
        PlanTask::ScenarioStart => {
            let target = scenario.start_joints();
            let arms: Vec<ArmId> = ArmId::ALL
                .into_iter()
                .filter(|a| {
                    start[a.index()]
                        .iter()
                        .zip(&target[a.index()])
                        .any(|(x, y)| (x - y).abs() > 1e-9)
                })
                .collect();
            if arms.is_empty() {
                return Ok(TaskOutcome::Planned(Box::new(PlannedTask {
                    plan: TaskPlan::default(),
                    handoff: None,
                    execution_s: 0.0,
                })));
            }
            if arms.contains(&holder) && target[holder.index()][4] > drop_limit {
                return Ok(failed(
                    FailReason::InvalidRequest,
                    format!(
                        "{holder} holds the needle: the start's jaw would drop it; reset the scenario"
                    ),
                ));
            }
            let g: Vec<f64> = arms.iter().flat_map(|a| target[a.index()]).collect();
            single_move(arms, Goal::Joints(g))
        }
    };
    Ok(match plan_leg(&spec, &opts, &wcfg)? {
        Ok(solved) => {
            let mut plan = TaskPlan::default();
            plan.push(solved.step);
            plan.legs.push(solved.report);
            let execution_s = crate::daemon_path::plan_execution_time(
                &plan,
                &limits,
                &world.robot.setup.corridor,
                &start,
            )?;
            match self_check(&plan, world, state, &limits) {
                Ok(()) => TaskOutcome::Planned(Box::new(PlannedTask {
                    plan,
                    handoff: None,
                    execution_s,
                })),
                Err(detail) => failed(FailReason::Internal, detail),
            }
        }
        Err((f, report)) => TaskOutcome::Failed {
            reason: f.reason(),
            detail: f.describe(),
            legs: vec![report],
        },
    })
}

/// The controller's acceptance checks on `plan`, run here first.
fn self_check(
    plan: &TaskPlan,
    world: &World,
    state: &PlanState,
    limits: &[sim_bridge::description::JointLimits; 2],
) -> Result<(), String> {
    let ids = PathIds {
        path_id: 0,
        request_id: 0,
        controller_run_id: 0,
        planned_from_tick: 0,
        robot_hash: 0,
    };
    let wire = plan.to_wire(ids, "self-check").map_err(|e| e.to_string())?;
    let wl = RobotLimits {
        min: [limits[0].min, limits[1].min],
        max: [limits[0].max, limits[1].max],
    };
    let vp =
        validate_path(&wire, Some(&wl)).map_err(|e| format!("the plan fails validation: {e}"))?;
    let named = |r: controller::accept::Rejection| {
        let mut t = shm_types::Text::<96>::default();
        r.write_detail(&mut t);
        format!(
            "the controller's check would refuse the plan: {}",
            t.display()
        )
    };
    controller::accept::check_continuity(&vp, &state.setpoint).map_err(named)?;
    controller::accept::check_corridor(&vp, world, &state.setpoint, state.placement)
        .map_err(named)?;
    Ok(())
}

fn log_candidates(h: &HandoffPlan) {
    tracing::info!(
        holder = %h.holder,
        receiver = %h.receiver,
        candidates = h.candidates.len(),
        chosen = h.chosen,
        "handoff pose candidates (execution time of the whole plan)"
    );
    for r in &h.candidates {
        tracing::info!(
            "  candidate {:>2}{} tip=({:+.4}, {:+.4}, {:+.4}) exec={} waypoints={:>3} plan={:>7.1} ms {}",
            r.index,
            if r.index == h.chosen { "*" } else { " " },
            r.tip[0],
            r.tip[1],
            r.tip[2],
            r.execution_s
                .map_or("   -   ".to_string(), |t| format!("{t:7.3} s")),
            r.waypoints,
            r.planning_ms,
            r.status
        );
    }
}

/// The most limiting stop reason over the legs (time > checks > iterations > converged >
/// direct).
pub fn terminated_by(legs: &[LegReport]) -> TerminatedBy {
    let rank = |t: TerminatedBy| match t {
        TerminatedBy::Time => 5,
        TerminatedBy::Checks => 4,
        TerminatedBy::Iterations => 3,
        TerminatedBy::Converged => 2,
        TerminatedBy::Direct => 1,
        TerminatedBy::NotRun => 0,
    };
    legs.iter()
        .map(|l| l.outcome.stats.terminated_by)
        .max_by_key(|t| rank(*t))
        .unwrap_or(TerminatedBy::NotRun)
}
