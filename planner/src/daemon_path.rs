//! A task plan as steps, its wire `Path`, and its execution time as the controller times it.
//!
//! # Behavior
//! A [`TaskPlan`] is a list of [`PlanStep`]s: moves (the composite waypoints of the moving
//! arms in id order, jaws included) and jaw steps. [`TaskPlan::to_wire`] packs it into the
//! fixed-capacity `Path` the controller accepts; [`execution_time`] runs the controller's own
//! program timing (`controller::executor::Program`) on that `Path`, so the planner scores
//! candidates with exactly the durations the controller will execute.

use std::cell::RefCell;

use controller::executor::{Program, Timing};
use shm_types::{
    JOINTS_PER_ARM, MAX_STEPS, MAX_WAYPOINTS, Path, StepKind, Text, validate_path, zeroed,
};
use sim_bridge::ArmId;
use sim_bridge::description::{Corridor, JointLimits};
use sim_bridge::plant::Joints2;

use crate::error::PlannerError;
use crate::options::PlanOutcome;

/// One step of a task plan.
#[derive(Debug, Clone, PartialEq)]
pub enum PlanStep {
    /// Move `arms` (id order) through `waypoints` (composite vectors, the first is the start).
    Move {
        /// What the step does, for logs (`transit`, `final_approach`, ...).
        name: &'static str,
        /// The moving arms, in id order.
        arms: Vec<ArmId>,
        /// Composite waypoints (5 values per arm).
        waypoints: Vec<Vec<f64>>,
        /// `CONTACT_*` bits.
        contacts: u32,
    },
    /// Drive `arm`'s jaw to `target`, then dwell.
    Jaw {
        /// What the step does (`close`, `release`).
        name: &'static str,
        /// The arm.
        arm: ArmId,
        /// The jaw target (rad).
        target: f64,
        /// The dwell after reaching it (s).
        dwell_s: f64,
        /// `CONTACT_*` bits.
        contacts: u32,
    },
}

impl PlanStep {
    /// The step's name.
    pub fn name(&self) -> &'static str {
        match self {
            PlanStep::Move { name, .. } | PlanStep::Jaw { name, .. } => name,
        }
    }
}

/// One planned leg (a move step) and what the search reported.
#[derive(Debug, Clone)]
pub struct LegReport {
    /// The step it became.
    pub name: &'static str,
    /// The outcome (statistics, failure).
    pub outcome: PlanOutcome,
    /// Planned without corridor inflation (pass-through fallback).
    pub pass_through: bool,
}

/// A task as the controller will run it.
#[derive(Debug, Clone, Default)]
pub struct TaskPlan {
    /// The steps, in order.
    pub steps: Vec<PlanStep>,
    /// The legs planned for the move steps.
    pub legs: Vec<LegReport>,
}

/// Identity fields stamped into a wire path.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct PathIds {
    /// The path id.
    pub path_id: u64,
    /// The request answered.
    pub request_id: u64,
    /// The controller run planned for.
    pub controller_run_id: u64,
    /// The `ArmState` tick planned from.
    pub planned_from_tick: u64,
    /// The robot hash.
    pub robot_hash: u64,
}

fn arm_bits(arms: &[ArmId]) -> u32 {
    arms.iter().fold(0, |m, a| m | (1u32 << a.tag()))
}

impl TaskPlan {
    /// Appends a step.
    pub fn push(&mut self, s: PlanStep) {
        self.steps.push(s);
    }

    /// Number of waypoints over every move step.
    pub fn n_waypoints(&self) -> usize {
        self.steps
            .iter()
            .map(|s| match s {
                PlanStep::Move { waypoints, .. } => waypoints.len(),
                PlanStep::Jaw { .. } => 0,
            })
            .sum()
    }

    /// The joints of both arms after every step, from `start`.
    pub fn end_state(&self, start: &Joints2) -> Joints2 {
        let mut q = *start;
        for s in &self.steps {
            match s {
                PlanStep::Move {
                    arms, waypoints, ..
                } => {
                    if let Some(last) = waypoints.last() {
                        for (k, a) in arms.iter().enumerate() {
                            q[a.index()].copy_from_slice(
                                &last[k * JOINTS_PER_ARM..(k + 1) * JOINTS_PER_ARM],
                            );
                        }
                    }
                }
                PlanStep::Jaw { arm, target, .. } => q[arm.index()][shm_types::JAW] = *target,
            }
        }
        q
    }

    /// Total weighted joint-space length of the move steps.
    pub fn path_length(&self, weights: &[f64; 5]) -> f64 {
        let mut total = 0.0;
        for s in &self.steps {
            if let PlanStep::Move { waypoints, .. } = s {
                for w in waypoints.windows(2) {
                    let mut acc = 0.0;
                    for (i, (a, b)) in w[0].iter().zip(&w[1]).enumerate() {
                        let d = weights[i % JOINTS_PER_ARM] * (a - b);
                        acc += d * d;
                    }
                    total += acc.sqrt();
                }
            }
        }
        total
    }

    /// The index of the first step called `name`.
    pub fn step_index(&self, name: &str) -> Option<usize> {
        self.steps.iter().position(|s| s.name() == name)
    }

    /// Packs the plan into a wire `Path` for `scenario`.
    ///
    /// # Returns
    /// [`PlannerError::PathTooLong`] when the steps or waypoints exceed the wire capacity.
    pub fn to_wire(&self, ids: PathIds, scenario: &str) -> Result<Box<Path>, PlannerError> {
        let n_wp = self.n_waypoints();
        if self.steps.len() > MAX_STEPS || n_wp > MAX_WAYPOINTS || self.steps.is_empty() {
            return Err(PlannerError::PathTooLong {
                steps: self.steps.len(),
                waypoints: n_wp,
            });
        }
        let mut p: Box<Path> = Box::new(zeroed());
        p.path_id = ids.path_id;
        p.request_id = ids.request_id;
        p.controller_run_id = ids.controller_run_id;
        p.planned_from_tick = ids.planned_from_tick;
        p.robot_hash = ids.robot_hash;
        p.scenario = Text::from_str_truncated(scenario);
        let mut next = 0usize;
        for (si, s) in self.steps.iter().enumerate() {
            let st = &mut p.steps[si];
            match s {
                PlanStep::Move {
                    arms,
                    waypoints,
                    contacts,
                    ..
                } => {
                    st.kind = StepKind::Move.tag();
                    st.arm_mask = arm_bits(arms);
                    // Both bounded by MAX_WAYPOINTS (checked above), so they fit in u32.
                    st.first = next as u32;
                    st.count = waypoints.len() as u32;
                    st.contacts = *contacts;
                    for w in waypoints {
                        p.waypoints[next][..w.len()].copy_from_slice(w);
                        next += 1;
                    }
                }
                PlanStep::Jaw {
                    arm,
                    target,
                    dwell_s,
                    contacts,
                    ..
                } => {
                    st.kind = StepKind::Jaw.tag();
                    st.jaw_arm = u32::from(arm.tag());
                    st.jaw_target = *target;
                    st.dwell_s = *dwell_s;
                    st.contacts = *contacts;
                }
            }
        }
        // Bounded by MAX_STEPS / MAX_WAYPOINTS above.
        p.n_steps = self.steps.len() as u32;
        p.n_waypoints = n_wp as u32;
        Ok(p)
    }
}

/// The execution time of `path` from `start`, as the controller's executor times it
/// (moves through their waypoints within each step's allowed deviation, jaw moves and
/// dwells).
///
/// A program holds a trajectory slot per possible step (5.8 MB), and the handoff times one
/// program per candidate pose, so each thread keeps one program and refills it.
pub fn execution_time(path: &Path, timing: &Timing, start: &Joints2) -> Result<f64, PlannerError> {
    thread_local! {
        static PROGRAM: RefCell<Option<Box<Program>>> = const { RefCell::new(None) };
    }
    let vp = validate_path(path, None).map_err(|e| PlannerError::Timing {
        reason: e.to_string(),
    })?;
    PROGRAM.with_borrow_mut(|slot| {
        let prog = slot.get_or_insert_with(|| Program::blank(path));
        prog.fill(path, &vp, timing, start)
            .map_err(|(step, e)| PlannerError::Timing {
                reason: format!("step {step}: {e}"),
            })?;
        Ok(prog.duration)
    })
}

/// The execution time of a plan (packed with placeholder ids). Each move is timed as the
/// controller runs it when its corridor inflated by `corridor.delta` is free: blended
/// within δ, or exactly along its polyline for a pass-through leg.
pub fn plan_execution_time(
    plan: &TaskPlan,
    limits: &[JointLimits; 2],
    corridor: &Corridor,
    start: &Joints2,
) -> Result<f64, PlannerError> {
    let ids = PathIds {
        path_id: 0,
        request_id: 0,
        controller_run_id: 0,
        planned_from_tick: 0,
        robot_hash: 0,
    };
    let p = plan.to_wire(ids, "timing")?;
    let mut timing = Timing::uniform(*limits, corridor.joint_weights, 0.0);
    let mut legs = plan.legs.iter();
    for (d, step) in timing.deviation.iter_mut().zip(&plan.steps) {
        if let PlanStep::Move { .. } = step {
            let exact = legs.next().is_some_and(|l| l.pass_through);
            *d = if exact { 0.0 } else { corridor.delta };
        }
    }
    execution_time(&p, &timing, start)
}
