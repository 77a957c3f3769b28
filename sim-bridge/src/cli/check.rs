//! `sim-bridge check`: collision check of both arms in a scenario's scene.

use anyhow::{Result, bail};
use clap::{Args, ValueEnum};
use serde_json::{Value, json};

use sim_bridge::collision::{AllowedContacts, CheckRequest, Contact, HandoffStep, World};

use super::{Common, parse_arm, parse_q};

/// The task step whose allowed contacts apply.
#[derive(Debug, Clone, Copy, ValueEnum)]
pub enum Step {
    /// The holder carries the needle; only its jaw may touch it.
    Transit,
    /// The receiver's final approach: both jaws may touch the needle.
    FinalApproach,
    /// Jaw closing and dwell.
    Grasp,
    /// Holder's jaw opening.
    Release,
    /// Receiver's retract.
    Retract,
    /// No contact allowed at all.
    None,
}

/// Arguments of `check`.
#[derive(Debug, Args)]
pub struct CheckArgs {
    /// Shared flags.
    #[command(flatten)]
    pub common: Common,
    /// Scenario whose obstacles and start joints are used. Default: the scene's default
    /// scenario, or the first scenario of `--setup`.
    #[arg(long, value_name = "NAME")]
    pub scenario: Option<String>,
    /// Arm whose joints `--q` sets (the other arm keeps the scenario start).
    #[arg(long, value_name = "NAME", requires = "q")]
    pub arm: Option<String>,
    /// Joints `t1,t2,t3,d[,jaw]` of `--arm` (jaw defaults to the scenario start's).
    #[arg(long, value_name = "Q", allow_hyphen_values = true, requires = "arm")]
    pub q: Option<String>,
    /// Joints of the other arm (default: the scenario start).
    #[arg(long, value_name = "Q", allow_hyphen_values = true, requires = "arm")]
    pub other_q: Option<String>,
    /// Allowed-contact list of this task step.
    #[arg(long, value_enum, default_value = "transit")]
    pub step: Step,
    /// Inflate both arms' capsules by this much (m), e.g. the corridor bound.
    #[arg(long, default_value_t = 0.0)]
    pub inflate: f64,
}

/// Run `check`.
pub fn run(a: &CheckArgs) -> Result<Value> {
    let (scene, setup) = a.common.load()?;
    let scenario = match (&a.scenario, &a.common.setup) {
        (Some(name), _) => scene.scenario(name)?.clone(),
        (None, Some(_)) => match scene.scenarios.iter().find(|s| s.setup == setup.name) {
            Some(s) => s.clone(),
            None => bail!(
                "setup `{}` has no scenario; name one with --scenario",
                setup.name
            ),
        },
        (None, None) => scene.scenario(&scene.default_scenario)?.clone(),
    };
    if scenario.setup != setup.name {
        bail!(
            "scenario `{}` belongs to setup `{}`, not `{}`",
            scenario.name,
            scenario.setup,
            setup.name
        );
    }
    if !(a.inflate.is_finite() && a.inflate >= 0.0) {
        bail!("--inflate must be a finite number >= 0");
    }
    let world = World::new(&setup, &scenario.obstacles);
    let mut q = scenario.start_joints();
    if let (Some(arm), Some(qs)) = (&a.arm, &a.q) {
        let arm = parse_arm(arm)?;
        q[arm.index()] = parse_q(qs, q[arm.index()][4])?;
        if let Some(o) = &a.other_q {
            let other = arm.other().index();
            q[other] = parse_q(o, q[other][4])?;
        }
    }
    let needle = world.initial_needle();
    let allowed = match a.step {
        Step::Transit => AllowedContacts::for_step(HandoffStep::Transit, needle.holder),
        Step::FinalApproach => AllowedContacts::for_step(HandoffStep::FinalApproach, needle.holder),
        Step::Grasp => AllowedContacts::for_step(HandoffStep::Grasp, needle.holder),
        Step::Release => AllowedContacts::for_step(HandoffStep::Release, needle.holder),
        Step::Retract => AllowedContacts::for_step(HandoffStep::Retract, needle.holder),
        Step::None => AllowedContacts::NONE,
    };
    let req = CheckRequest {
        needle: Some(needle),
        allowed,
        inflate: [a.inflate; 2],
    };
    let rep = world.check(&q, &req);
    let contact = |c: &Contact| {
        json!({
            "a": world.body_name(&c.a), "b": world.body_name(&c.b),
            "clearance_m": c.clearance, "text": world.describe(c),
        })
    };
    let within: Vec<bool> = (0..2)
        .map(|i| world.robot.arms[i].limits.contains(&q[i]))
        .collect();
    Ok(json!({
        "setup": setup.name,
        "scenario": scenario.name,
        "q": { "needle_arm": q[0], "gripper_arm": q[1] },
        "within_limits": { "needle_arm": within[0], "gripper_arm": within[1] },
        "valid": rep.valid && within.iter().all(|w| *w),
        "collision_free": rep.valid,
        "first_collision": rep.first_collision.as_ref().map(contact),
        "closest": rep.closest.as_ref().map(contact),
        "min_clearance_m": rep.closest.map(|c| c.clearance),
    }))
}
