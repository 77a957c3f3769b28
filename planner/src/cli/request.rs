//! `planner request`: ask the running planner for a task, wait for the plan and its
//! execution, print the events and a summary (`--json`: one object on the last line).
//!
//! - `--scenario S`: first the arms go to S's start (a planned move) if they are not there,
//!   then S's task: the needle handoff, or S's joint goal.
//! - `--arm A --joints q1,q2,q3,q4[,jaw]` or `--arm A --tool-tip x,y,z`: one move in S's
//!   world (S defaults to the scene's default scenario).
//!
//! Exit codes: 0 success, 1 the task failed (planning, execution or the handoff check),
//! 2 bad input or no answer within `--timeout`.
use std::path::PathBuf;
use std::time::Duration;

use anyhow::{Context, bail};
use clap::Args;
use planner::daemon_client::{
    PlannerClient, RequestReport, holder_of, judge_handoff, measured_execution_s, wire_path_length,
};
use serde_json::{Value, json};
use shm_types::cli::CommonArgs;
use shm_types::msg::plan_request::{FLAG_ANY_ORIENTATION, FLAG_FIXED_HANDOFF};
use shm_types::{ArmState, EventKind, TaskKind, Text, Transport, TransportOptions};
use sim_bridge::needle::NeedleModel;
use sim_bridge::scene::ScenarioGoal;
use sim_bridge::{ArmId, Robot, SceneFile};

/// Arguments of `planner request`.
#[derive(Debug, Args)]
pub struct RequestArgs {
    /// The scenario: its task, or the world of an `--arm` goal.
    #[arg(long)]
    pub scenario: Option<String>,
    /// The arm of a joint or tool-tip goal (`needle_arm`, `gripper_arm`).
    #[arg(long)]
    pub arm: Option<String>,
    /// A joint goal `q1,q2,q3,q4[,jaw]` (the jaw is kept when omitted).
    #[arg(long, requires = "arm", conflicts_with = "tool_tip")]
    pub joints: Option<String>,
    /// A tool-tip goal `x,y,z` in the world frame (m).
    #[arg(long, requires = "arm")]
    pub tool_tip: Option<String>,
    /// Solve the tool-tip goal without the tool-down constraint.
    #[arg(long)]
    pub any_orientation: bool,
    /// Keep the scenario's handoff pose (no optimization).
    #[arg(long)]
    pub fixed_handoff: bool,
    /// The planner's seed.
    #[arg(long, default_value_t = 1)]
    pub seed: u64,
    /// Give up after this many seconds (per request).
    #[arg(long, default_value_t = 60.0)]
    pub timeout: f64,
    /// The scene file the daemons run (for the scenario's start and the handoff check).
    #[arg(long)]
    pub scene: Option<PathBuf>,
    /// The shared flags.
    #[command(flatten)]
    pub common: CommonArgs,
}

fn parse_list(s: &str, what: &str) -> anyhow::Result<Vec<f64>> {
    s.split(',')
        .map(|x| {
            x.trim()
                .parse::<f64>()
                .with_context(|| format!("{what}: {x:?} is not a number"))
        })
        .collect()
}

fn print_events(rep: &RequestReport, json: bool) {
    if json {
        return;
    }
    for e in &rep.events {
        let kind = shm_types::EventKind::from_tag(shm_types::Field::new("kind"), e.kind)
            .map(|k| format!("{k:?}"))
            .unwrap_or_else(|_| format!("kind {}", e.kind));
        println!(
            "  tick {:>8} {:<18} step {:>2} {}",
            e.tick,
            kind,
            e.step,
            e.detail.display()
        );
    }
}

fn at(state: &ArmState, q: &[[f64; 5]; 2]) -> bool {
    ArmId::ALL.iter().all(|a| {
        state.arms[a.index()]
            .setpoint_p
            .iter()
            .zip(&q[a.index()])
            .all(|(x, y)| (x - y).abs() <= 1e-6)
    })
}

/// Runs the request; returns the exit code.
pub fn run(a: &RequestArgs) -> anyhow::Result<i32> {
    a.common.init_tracing();
    let scene = match &a.scene {
        Some(p) => SceneFile::from_path(p).with_context(|| format!("scene {}", p.display()))?,
        None => SceneFile::default_scene()?,
    };
    let name = a
        .scenario
        .clone()
        .unwrap_or_else(|| scene.default_scenario.clone());
    let sc = scene.scenario(&name)?.clone();
    let setup = scene.setup(&sc.setup)?.clone();
    let robot = Robot::new(&setup);
    let needle = NeedleModel::new(&setup.needle);
    let timeout = Duration::from_secs_f64(a.timeout.max(0.001));
    let t = Transport::open(
        &a.common.instance()?,
        "planner_request",
        TransportOptions::default(),
    )?;
    let mut client = PlannerClient::new(&t)?;
    let hold = setup.jaw.hold;
    let state = match client.state(Duration::from_secs(2)) {
        Ok(s) => s,
        Err(e) => {
            finish(
                a,
                &json!({"success": false, "failure_reason": format!("ControllerUnavailable: {e}")}),
            );
            return Ok(2);
        }
    };
    let scen = Text::<32>::from_str_truncated(&name);
    let seed = a.seed;
    let mut out = serde_json::Map::new();
    out.insert("scenario".into(), json!(name));

    // The task.
    enum Task {
        Handoff,
        Joints(ArmId, [f64; 5]),
        Tip(ArmId, [f64; 3]),
    }
    let task = if let Some(arm) = &a.arm {
        let Some(arm) = ArmId::from_name(arm) else {
            bail!("--arm {arm:?}: not needle_arm or gripper_arm");
        };
        if let Some(j) = &a.joints {
            let v = parse_list(j, "--joints")?;
            let mut q = state.arms[arm.index()].setpoint_p;
            match v.len() {
                4 | 5 => q[..v.len()].copy_from_slice(&v),
                n => bail!("--joints: 4 or 5 values, got {n}"),
            }
            Task::Joints(arm, q)
        } else if let Some(x) = &a.tool_tip {
            let v = parse_list(x, "--tool-tip")?;
            let [x, y, z] = v[..] else {
                bail!("--tool-tip: 3 values, got {}", v.len());
            };
            Task::Tip(arm, [x, y, z])
        } else {
            bail!("--arm needs --joints or --tool-tip");
        }
    } else {
        // S's own task, from S's start.
        if !at(&state, &sc.start_joints()) {
            let rep = client.request(
                |r| {
                    r.task = TaskKind::ScenarioStart.tag();
                    r.scenario = scen;
                    r.seed = seed;
                },
                hold,
                timeout,
            );
            let rep = match rep {
                Ok(r) => r,
                Err(e) => {
                    finish(
                        a,
                        &json!({"success": false, "failure_reason": format!("start move: {e}")}),
                    );
                    return Ok(2);
                }
            };
            if !a.common.json {
                println!(
                    "start move to {name}'s start: {}",
                    rep.result.detail.display()
                );
            }
            print_events(&rep, a.common.json);
            out.insert(
                "start_move".into(),
                summary_of(&rep, &setup.corridor.joint_weights),
            );
            if let Some(f) = rep.failure() {
                out.insert("success".into(), json!(false));
                out.insert("failure_reason".into(), json!(format!("start move: {f}")));
                finish(a, &Value::Object(out));
                return Ok(1);
            }
        }
        match sc.goal {
            ScenarioGoal::Handoff { .. } => Task::Handoff,
            ScenarioGoal::Joints(g) => Task::Joints(sc.moving_arm, g),
        }
    };
    let state = client.state(Duration::from_secs(2))?;
    let holder = holder_of(&state);
    let flags = if a.fixed_handoff {
        FLAG_FIXED_HANDOFF
    } else {
        0
    } | if a.any_orientation {
        FLAG_ANY_ORIENTATION
    } else {
        0
    };
    let rep = client.request(
        |r| {
            r.scenario = scen;
            r.seed = seed;
            r.flags = flags;
            match task {
                Task::Handoff => r.task = TaskKind::Handoff.tag(),
                Task::Joints(arm, q) => {
                    r.task = TaskKind::JointGoal.tag();
                    r.arm_mask = 1 << arm.tag();
                    r.joint_goal[arm.index()] = q;
                }
                Task::Tip(arm, x) => {
                    r.task = TaskKind::TipGoal.tag();
                    r.arm_mask = 1 << arm.tag();
                    r.tip_goal = x;
                }
            }
        },
        hold,
        timeout,
    );
    let rep = match rep {
        Ok(r) => r,
        Err(e) => {
            out.insert("success".into(), json!(false));
            out.insert("failure_reason".into(), json!(e.to_string()));
            finish(a, &Value::Object(out));
            return Ok(2);
        }
    };
    if !a.common.json {
        println!("{}: {}", name, rep.result.detail.display());
    }
    print_events(&rep, a.common.json);
    for (k, v) in summary_of(&rep, &setup.corridor.joint_weights)
        .as_object()
        .cloned()
        .unwrap_or_default()
    {
        out.insert(k, v);
    }
    let mut success = rep.executed();
    let mut failure = rep.failure();
    let final_holder = rep.final_state.as_ref().and_then(holder_of);
    out.insert(
        "needle_holder".into(),
        json!(final_holder.map(|h| h.name())),
    );
    let (mut pos, mut axis, mut tangent) = (Value::Null, Value::Null, Value::Null);
    if matches!(task, Task::Handoff) {
        out.insert("task".into(), json!("handoff"));
        match (holder, rep.close_state) {
            (Some(h), Some(cs)) => {
                // The needle as the judge knows it: the description's grasp rule in the
                // holder's jaw (the wire state does not carry the needle's pose).
                let mut placement = needle.initial_placement();
                placement.holder = h;
                let check = judge_handoff(&robot, &needle, &placement, &cs);
                pos = json!(check.position_error_mm);
                axis = json!(check.axis_error_deg);
                tangent = json!(check.tangent_error_deg);
                out.insert("handoff_check_tick".into(), json!(cs.tick));
                if !check.success && failure.is_none() {
                    failure = Some(format!(
                        "handoff check failed: position {:.3} mm (ok {}), axis {:.2} deg (ok {}), tangent {:.2} deg (ok {})",
                        check.position_error_mm,
                        check.position_ok,
                        check.axis_error_deg,
                        check.axis_ok,
                        check.tangent_error_deg,
                        check.tangent_ok
                    ));
                }
                success &= check.success;
                if final_holder != Some(h.other()) {
                    success = false;
                    if failure.is_none() {
                        failure = Some(format!(
                            "after the retract the needle is held by {:?}, not the receiver {}",
                            final_holder.map(|x| x.name()),
                            h.other()
                        ));
                    }
                }
            }
            _ => {
                success = false;
                if failure.is_none() {
                    failure = Some("the close step's end was not observed".into());
                }
            }
        }
    } else {
        out.insert("task".into(), json!("move"));
    }
    out.insert("handoff_position_error_mm".into(), pos);
    out.insert("handoff_axis_error_deg".into(), axis);
    out.insert("handoff_tangent_error_deg".into(), tangent);
    out.insert("success".into(), json!(success));
    out.insert("failure_reason".into(), json!(failure));
    finish(a, &Value::Object(out));
    Ok(if success { 0 } else { 1 })
}

fn summary_of(rep: &RequestReport, weights: &[f64; 5]) -> Value {
    let accepted = rep
        .events
        .iter()
        .any(|e| e.kind == EventKind::PathAccepted.tag());
    json!({
        "request_id": rep.request_id,
        "path_id": rep.result.path_id,
        "status": rep.status().map(|s| format!("{s:?}")),
        "planning_time_ms": rep.planning_time_ms,
        "execution_time_s": rep.result.stats.execution_s,
        "measured_execution_s": measured_execution_s(&rep.events),
        "path_length": rep.path.as_ref().map(|p| wire_path_length(p, weights)),
        "steps": rep.path.as_ref().map(|p| p.n_steps),
        "waypoints": rep.path.as_ref().map(|p| p.n_waypoints),
        "validity_checks": rep.result.stats.validity_checks,
        "accepted": accepted,
        "finished": rep.finished,
        "detail": rep.result.detail.display(),
    })
}

fn finish(a: &RequestArgs, v: &Value) {
    if a.common.json {
        shm_types::cli::print_json(v);
    } else {
        println!("{}", serde_json::to_string_pretty(v).unwrap_or_default());
    }
}
