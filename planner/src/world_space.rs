//! The sim-bridge world model as a planning space, goals, and scenario planning.
//!
//! # The space
//! The state is the composite joint vector of the moving arms in id order, jaws included
//! (5 values for one arm, 10 for both); the other arm stays at its given joints. Arms that
//! move together are checked together (one call checks both). The metric is the setup's
//! weighted joint metric ([`sim_bridge::metric`]).
//!
//! # The corridor (DESIGN.md §4) and certified edges
//! Each moving arm's capsules (and the needle it carries) are inflated by
//! `cartesian_bound(delta + CERTIFY_MARGIN)`: every configuration within weighted `delta` of
//! a checked one is then covered, with a small margin to spare. Static arms are not inflated
//! (they do not move). The sampling box is the limits shrunk by `delta` per joint (weighted),
//! so the corridor stays within the limits.
//!
//! Edges are not sampled at a fixed step: they are certified continuously
//! ([`crate::space::Checker::certify`]). A state's free radius is the least, over all
//! pairs, of the pair's clearance over the rate at which it can close
//! ([`World::free_radius_geometry`], rates from [`MotionRates`]: per link, and relative
//! within an arm, so a carried needle never approaches its holder's shaft), so
//! every state of the segment is shown free, not only samples. In open space one check
//! covers centimetres of joint motion; near an obstacle the steps shrink with the clearance,
//! down to `MIN_RADIUS_FRACTION × resolution`, below which a state counts as a contact. A
//! tight pose (paper_literal's goal clears the needle arm's shaft by 0.93 mm) is thus planned
//! without a fine fixed step everywhere. `CERTIFY_MARGIN` keeps every certified state clear
//! of the controller's acceptance check, which samples at 0.001 and re-checks contacts of its
//! half-step inflation ten times finer (inflation of 0.00005 weighted).
//!
//! # Goals
//! Joint vectors, tool-tip positions (tool-down closed-form IK by default, choosing among
//! the branches the valid one nearest the start; numerical IK with `any_orientation`), and
//! the needle handoff (pre-grasp and grasp from [`sim_bridge::handoff::handoff_goals`]).

use nalgebra::Vector3;
use sim_bridge::collision::{AllowedContacts, CheckRequest, HandoffStep, World};
use sim_bridge::fk::ArmGeometry;
use sim_bridge::ik::NumericIkOptions;
use sim_bridge::metric::{MotionRates, cartesian_bound};
use sim_bridge::needle::NeedlePlacement;
use sim_bridge::scene::{Scenario, ScenarioGoal};
use sim_bridge::{ArmId, SceneFile};

use crate::error::PlannerError;
use crate::options::{Failure, PlanOutcome, PlannerOptions};
use crate::space::{Space, StateReport};

/// Weighted margin added to the corridor inflation: twice the controller's finest
/// acceptance inflation (0.001 / 20), so a certified path is always accepted.
pub const CERTIFY_MARGIN: f64 = 1e-4;

/// A state whose free radius is below this fraction of the resolution counts as a contact
/// (it bounds the number of steps of a certificate near a touching pose).
pub const MIN_RADIUS_FRACTION: f64 = 0.05;

/// Edge resolution and corridor settings.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct WorldConfig {
    /// Weighted resolution of a leg: its certificate refines down to
    /// `MIN_RADIUS_FRACTION` of it.
    pub resolution: f64,
    /// Resolution of the final approach (pre-grasp to grasp), where clearances are mm.
    pub final_approach_resolution: f64,
    /// Inflate the moving arms by the corridor's Cartesian bound.
    pub corridor: bool,
}

impl Default for WorldConfig {
    fn default() -> Self {
        // 0.001 weighted ≈ 2 mm of capsule motion on the shipped arms, so contacts are
        // resolved to ≈ 0.1 mm (the final approach, where clearances are mm, to 0.02 mm).
        WorldConfig {
            resolution: 0.001,
            final_approach_resolution: 0.0002,
            corridor: true,
        }
    }
}

/// The world with some arms moving.
#[derive(Debug, Clone)]
pub struct WorldSpace<'w> {
    world: &'w World,
    moving: Vec<ArmId>,
    base: [[f64; 5]; 2],
    req: CheckRequest,
    /// Geometry of the static arm (if one arm moves), computed once.
    static_geo: Option<(usize, ArmGeometry)>,
    lo: Vec<f64>,
    hi: Vec<f64>,
    w: Vec<f64>,
    res: f64,
    margin: f64,
    /// How fast the bodies move (0 for the static arm).
    rates: MotionRates,
    min_radius: f64,
}

impl<'w> WorldSpace<'w> {
    /// A space where `moving` arms (1 or 2, any order) move and the others stay at `base`.
    ///
    /// `needle`: where the needle is (`None`: no needle); `allowed`: the contacts allowed
    /// at this step.
    pub fn new(
        world: &'w World,
        moving: &[ArmId],
        base: [[f64; 5]; 2],
        needle: Option<NeedlePlacement>,
        allowed: AllowedContacts,
        resolution: f64,
        corridor: bool,
    ) -> WorldSpace<'w> {
        let mut mv: Vec<ArmId> = moving.to_vec();
        mv.sort();
        mv.dedup();
        let setup = &world.robot.setup;
        let delta = if corridor { setup.corridor.delta } else { 0.0 };
        let mut inflate = [0.0; 2];
        let mut moves = [false; 2];
        let (mut lo, mut hi, mut w) = (Vec::new(), Vec::new(), Vec::new());
        for &a in &mv {
            inflate[a.index()] = cartesian_bound(setup, a, delta + CERTIFY_MARGIN);
            moves[a.index()] = true;
            let l = setup.arm(a).limits;
            lo.extend_from_slice(&l.min);
            hi.extend_from_slice(&l.max);
            w.extend_from_slice(&setup.corridor.joint_weights);
        }
        let req = CheckRequest {
            needle,
            allowed,
            inflate,
        };
        let static_geo = if mv.len() == 1 {
            let s = mv[0].other();
            Some((
                s.index(),
                world.robot.arm(s).geometry(&base[s.index()], 0.0),
            ))
        } else {
            None
        };
        WorldSpace {
            world,
            moving: mv,
            base,
            req,
            static_geo,
            lo,
            hi,
            w,
            res: resolution,
            margin: delta,
            rates: MotionRates::new(setup, moves),
            min_radius: MIN_RADIUS_FRACTION * resolution,
        }
    }

    /// The geometry of both arms at `q` (the static one cached), inflated.
    fn geometry(&self, q: &[f64]) -> [ArmGeometry; 2] {
        let j = self.joints(q);
        match &self.static_geo {
            Some((s, g)) => {
                let m = 1 - s;
                let gm = self.world.robot.arms[m].geometry(&j[m], self.req.inflate[m]);
                if *s == 0 { [*g, gm] } else { [gm, *g] }
            }
            None => self.world.geometry(&j, &self.req),
        }
    }

    /// The moving arms in id order.
    pub fn moving(&self) -> &[ArmId] {
        &self.moving
    }

    /// The check request (needle, contacts, inflation).
    pub fn request(&self) -> &CheckRequest {
        &self.req
    }

    /// Both arms' joints for a state.
    pub fn joints(&self, q: &[f64]) -> [[f64; 5]; 2] {
        let mut j = self.base;
        for (k, a) in self.moving.iter().enumerate() {
            j[a.index()].copy_from_slice(&q[5 * k..5 * k + 5]);
        }
        j
    }

    /// The state of `joints` in this space.
    pub fn state_of(&self, joints: &[[f64; 5]; 2]) -> Vec<f64> {
        self.moving.iter().flat_map(|a| joints[a.index()]).collect()
    }

    /// This space with every moving arm's jaw bounded by its values at `start` and `goal`.
    ///
    /// The jaw is no degree of freedom for going around obstacles: a move opens or closes it
    /// only as far as its ends do, monotonically (the executed trajectory stays within the
    /// range of its waypoints in every joint). Sampled over its whole range, an intermediate
    /// waypoint could open the jaw of the arm holding the needle past the hold value and drop
    /// it: the soak saw that on a 3-waypoint move of the gripper while it held the needle.
    /// States of the wrong length, or ends outside the limits, keep the limits (validation
    /// reports them).
    pub fn with_jaws_between(&self, start: &[f64], goal: &[f64]) -> WorldSpace<'w> {
        let mut s = self.clone();
        if start.len() != self.lo.len() || goal.len() != self.lo.len() {
            return s;
        }
        for k in 0..self.moving.len() {
            let i = 5 * k + 4;
            let (a, b) = (start[i].min(goal[i]), start[i].max(goal[i]));
            if a >= self.lo[i] && b <= self.hi[i] {
                s.lo[i] = a;
                s.hi[i] = b;
            }
        }
        s
    }

    fn within_limits(&self, q: &[f64]) -> Option<usize> {
        (0..q.len()).find(|&i| {
            q[i] < self.lo[i] - crate::rrt::LIMIT_TOLERANCE
                || q[i] > self.hi[i] + crate::rrt::LIMIT_TOLERANCE
        })
    }
}

impl Space for WorldSpace<'_> {
    fn dim(&self) -> usize {
        self.lo.len()
    }
    fn lower(&self) -> &[f64] {
        &self.lo
    }
    fn upper(&self) -> &[f64] {
        &self.hi
    }
    fn weights(&self) -> &[f64] {
        &self.w
    }
    fn resolution(&self) -> f64 {
        self.res
    }
    fn limit_margin(&self) -> f64 {
        self.margin
    }
    fn is_valid(&self, q: &[f64]) -> bool {
        self.within_limits(q).is_none()
            && self.world.is_valid_geometry(&self.geometry(q), &self.req)
    }
    fn certifies_edges(&self) -> bool {
        true
    }
    fn free_radius(&self, q: &[f64], cap: f64) -> f64 {
        // The box of limits is convex: a segment between states within it stays within it.
        if self.within_limits(q).is_some() {
            return 0.0;
        }
        let r = self
            .world
            .free_radius_geometry(&self.geometry(q), &self.req, &self.rates, cap);
        if r >= self.min_radius { r } else { 0.0 }
    }
    fn report(&self, q: &[f64]) -> StateReport {
        if let Some(i) = self.within_limits(q) {
            return StateReport {
                valid: false,
                detail: format!(
                    "joint {i} = {:.6} outside [{:.6}, {:.6}]",
                    q[i], self.lo[i], self.hi[i]
                ),
                clearance: f64::NEG_INFINITY,
            };
        }
        let rep = self.world.check(&self.joints(q), &self.req);
        StateReport {
            valid: rep.valid,
            detail: rep
                .first_collision
                .map(|c| self.world.describe(&c))
                .unwrap_or_default(),
            clearance: rep.min_clearance(),
        }
    }
}

/// A goal for one arm.
#[derive(Debug, Clone, PartialEq)]
pub enum Goal {
    /// A joint vector of the space's state.
    Joints(Vec<f64>),
    /// The tool tip of `arm` at `xyz` (world, m), jaw at `jaw` (or kept from the start).
    ToolTip {
        /// The arm.
        arm: ArmId,
        /// Target (world, m).
        xyz: [f64; 3],
        /// Numerical IK without the tool-down constraint.
        any_orientation: bool,
        /// Jaw at the goal.
        jaw: Option<f64>,
    },
}

/// Turn a goal into a state of `space`, from `start`.
///
/// # Returns
/// The goal state, or the [`Failure`] a user can act on: unreachable (IK), outside the
/// limits (every branch), or in collision (every branch within the limits; the nearest is
/// reported).
pub fn resolve_goal(
    space: &WorldSpace<'_>,
    start: &[f64],
    goal: &Goal,
) -> Result<Vec<f64>, Failure> {
    match goal {
        Goal::Joints(q) => Ok(q.clone()),
        Goal::ToolTip {
            arm,
            xyz,
            any_orientation,
            jaw,
        } => {
            let Some(k) = space.moving.iter().position(|a| a == arm) else {
                return Err(Failure::GoalUnreachable {
                    detail: format!("{arm} is not a moving arm of this request"),
                });
            };
            let kin = space.world.robot.arm(*arm);
            let mut seed = [0.0; 5];
            seed.copy_from_slice(&start[5 * k..5 * k + 5]);
            if let Some(j) = jaw {
                seed[4] = *j;
            }
            let target = Vector3::from(*xyz);
            let with = |q: [f64; 5]| {
                let mut s = start.to_vec();
                s[5 * k..5 * k + 5].copy_from_slice(&q);
                s
            };
            if *any_orientation {
                return match kin.ik_position(&target, &seed, &NumericIkOptions::default()) {
                    Ok(q) => Ok(with(q)),
                    Err(e) => Err(ik_failure(e)),
                };
            }
            let sols = kin
                .ik_tool_down_all(&target, &seed, seed[4])
                .map_err(ik_failure)?;
            let mut inside: Vec<(f64, Vec<f64>)> = sols
                .iter()
                .filter(|b| b.within_limits)
                .map(|b| {
                    let s = with(b.q);
                    (crate::space::distance(space.weights(), start, &s), s)
                })
                .collect();
            if inside.is_empty() {
                // Let sim-bridge name the smallest violation.
                return match kin.ik_tool_down(&target, &seed) {
                    Err(e) => Err(ik_failure(e)),
                    Ok(q) => Ok(with(q)),
                };
            }
            inside.sort_by(|a, b| a.0.total_cmp(&b.0));
            if let Some((_, s)) = inside.iter().find(|(_, s)| space.is_valid(s)) {
                return Ok(s.clone());
            }
            let detail = space.report(&inside[0].1).detail;
            Err(Failure::GoalInCollision {
                detail: format!("every tool-down branch collides; nearest: {detail}"),
            })
        }
    }
}

fn ik_failure(e: sim_bridge::Error) -> Failure {
    match e {
        sim_bridge::Error::OutsideLimits {
            joint,
            value,
            min,
            max,
            ..
        } => Failure::GoalOutsideLimits {
            joint,
            value,
            lo: min,
            hi: max,
        },
        other => Failure::GoalUnreachable {
            detail: other.to_string(),
        },
    }
}

/// Plan from `start` to a goal in `space`.
///
/// # Returns
/// As [`crate::rrt::plan`]; an IK failure comes back as an outcome with that failure.
pub fn plan_to(
    space: &WorldSpace<'_>,
    start: &[f64],
    goal: &Goal,
    opts: &PlannerOptions,
) -> Result<PlanOutcome, PlannerError> {
    match resolve_goal(space, start, goal) {
        Ok(g) => crate::rrt::plan(&space.with_jaws_between(start, &g), start, &g, opts),
        Err(f) => Ok(failed(f)),
    }
}

/// An outcome that failed before planning (IK, lookups).
pub fn failed(f: Failure) -> PlanOutcome {
    PlanOutcome {
        path: None,
        cost: None,
        simplified: None,
        failure: Some(f),
        stats: crate::options::Stats {
            iterations: 0,
            tree_size: 0,
            validity_checks: 0,
            checks_to_first_solution: None,
            time_to_first_solution: None,
            planning_time: 0.0,
            terminated_by: shm_types::TerminatedBy::NotRun,
            cost_trace: Vec::new(),
        },
    }
}

/// One leg of a scenario plan.
#[derive(Debug, Clone)]
pub struct Leg {
    /// `transit`, `final_approach` or `move`.
    pub name: &'static str,
    /// The moving arm.
    pub arm: ArmId,
    /// Contacts allowed on this leg.
    pub allowed: AllowedContacts,
    /// Resolution it was checked at.
    pub resolution: f64,
    /// Start state.
    pub start: Vec<f64>,
    /// Goal state.
    pub goal: Vec<f64>,
    /// The planner's outcome.
    pub outcome: PlanOutcome,
}

/// A scenario's plan: one leg for a joint goal, two for a handoff (transit to the
/// pre-grasp, then the final approach to the grasp).
#[derive(Debug, Clone)]
pub struct ScenarioPlan {
    /// The scenario.
    pub scenario: Scenario,
    /// The legs, in order (planning stops at the first failed one).
    pub legs: Vec<Leg>,
}

impl ScenarioPlan {
    /// Whether every leg found a path.
    pub fn solved(&self) -> bool {
        !self.legs.is_empty() && self.legs.iter().all(|l| l.outcome.solved())
    }
}

/// The world of a scenario.
pub fn scenario_world(
    scene: &SceneFile,
    scenario: &str,
) -> Result<(World, Scenario), PlannerError> {
    let sc = scene.scenario(scenario)?.clone();
    let setup = scene.setup(&sc.setup)?;
    Ok((World::new(setup, &sc.obstacles), sc))
}

/// Plan a scenario of the scene file on `world` (from [`scenario_world`]).
pub fn plan_scenario(
    world: &World,
    sc: &Scenario,
    opts: &PlannerOptions,
    cfg: &WorldConfig,
) -> Result<ScenarioPlan, PlannerError> {
    let placement = world.initial_needle();
    let holder = placement.holder;
    let mover = sc.moving_arm;
    let base = sc.start_joints();
    let mut legs = Vec::new();
    let leg = |name: &'static str,
               allowed: AllowedContacts,
               res: f64,
               start: Vec<f64>,
               goal: Vec<f64>,
               legs: &mut Vec<Leg>| {
        let space = WorldSpace::new(
            world,
            &[mover],
            base,
            Some(placement),
            allowed,
            res,
            cfg.corridor,
        );
        let outcome =
            crate::rrt::plan(&space.with_jaws_between(&start, &goal), &start, &goal, opts)?;
        let ok = outcome.solved();
        legs.push(Leg {
            name,
            arm: mover,
            allowed,
            resolution: res,
            start,
            goal,
            outcome,
        });
        Ok::<bool, PlannerError>(ok)
    };
    match sc.goal {
        ScenarioGoal::Joints(g) => {
            let allowed = AllowedContacts::holder_only(holder);
            leg(
                "move",
                allowed,
                cfg.resolution,
                sc.start.to_vec(),
                g.to_vec(),
                &mut legs,
            )?;
        }
        ScenarioGoal::Handoff { jaw, .. } => {
            let goals = sim_bridge::handoff::handoff_goals(
                &world.robot,
                &world.needle,
                &placement,
                &base[holder.index()],
                &sc.start,
                jaw,
            );
            let goals = match goals {
                Ok(g) => g,
                Err(e) => {
                    let o = failed(ik_failure(e));
                    legs.push(Leg {
                        name: "transit",
                        arm: mover,
                        allowed: AllowedContacts::holder_only(holder),
                        resolution: cfg.resolution,
                        start: sc.start.to_vec(),
                        goal: Vec::new(),
                        outcome: o,
                    });
                    return Ok(ScenarioPlan {
                        scenario: sc.clone(),
                        legs,
                    });
                }
            };
            let transit = AllowedContacts::for_step(HandoffStep::Transit, holder);
            let approach = AllowedContacts::for_step(HandoffStep::FinalApproach, holder);
            let ok = leg(
                "transit",
                transit,
                cfg.resolution,
                sc.start.to_vec(),
                goals.pregrasp.to_vec(),
                &mut legs,
            )?;
            if ok {
                leg(
                    "final_approach",
                    approach,
                    cfg.final_approach_resolution,
                    goals.pregrasp.to_vec(),
                    goals.grasp.to_vec(),
                    &mut legs,
                )?;
            }
        }
    }
    Ok(ScenarioPlan {
        scenario: sc.clone(),
        legs,
    })
}
