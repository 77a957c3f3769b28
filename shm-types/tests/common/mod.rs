//! Valid sample payloads that tests corrupt one field at a time.
#![allow(dead_code, clippy::unwrap_used, clippy::expect_used)]

use shm_types::msg::path::CONTACT_RECEIVER_JAW_NEEDLE;
use shm_types::*;

pub fn limits() -> RobotLimits {
    let min = [-2.9671, -1.30, -2.80, -0.20, 0.0];
    let max = [2.9671, 1.30, 2.80, 0.25, 1.20];
    RobotLimits {
        min: [min; 2],
        max: [max; 2],
    }
}

pub fn header() -> Header {
    Header {
        run_id: 0x1234,
        seq: 7,
        stamp_ns: 99,
    }
}

/// A two-step path: a two-arm move of 3 waypoints, then a gripper jaw close.
pub fn path() -> Path {
    let mut p: Path = zeroed();
    p.header = header();
    p.path_id = 1;
    p.request_id = 2;
    p.controller_run_id = 3;
    p.planned_from_tick = 4;
    p.robot_hash = 5;
    p.scenario = Text::from_str_truncated("free_handoff");
    p.n_steps = 2;
    p.n_waypoints = 3;
    p.steps[0] = Step {
        kind: StepKind::Move.tag(),
        arm_mask: 3,
        first: 0,
        count: 3,
        ..Default::default()
    };
    p.steps[1] = Step {
        kind: StepKind::Jaw.tag(),
        jaw_arm: 1,
        jaw_target: 0.3,
        dwell_s: 0.5,
        contacts: CONTACT_RECEIVER_JAW_NEEDLE,
        ..Default::default()
    };
    for w in 0..3 {
        for j in 0..10 {
            p.waypoints[w][j] = 0.01 * (w + j) as f64;
        }
    }
    p
}

pub fn plan_request() -> PlanRequest {
    let mut r: PlanRequest = zeroed();
    r.header = header();
    r.request_id = 11;
    r.client_id = 12;
    r.seed = 13;
    r.task = TaskKind::JointGoal.tag();
    r.arm_mask = 2;
    r.scenario = Text::from_str_truncated("free_handoff");
    r.joint_goal[1] = [-0.9, -0.35, -0.4, -0.1, 0.0];
    r
}

pub fn plan_result() -> PlanResult {
    let mut r: PlanResult = zeroed();
    r.header = header();
    r.request_id = 11;
    r.status = PlanStatus::Planned.tag();
    r.reason = FailReason::None.tag();
    r.stats.terminated_by = TerminatedBy::Iterations.tag();
    r.stats.cost = 1.5;
    r
}

pub fn arm_state() -> ArmState {
    let mut s: ArmState = zeroed();
    s.header = header();
    s.tick = 1000;
    s.needle_holder = NeedleHolder::NeedleArm.tag();
    for a in &mut s.arms {
        a.operating_state = OperatingState::Enabled.tag();
        a.setpoint_p = [0.1, 0.2, 0.3, 0.05, 0.3];
        a.measured_p = a.setpoint_p;
        a.rest_p = a.setpoint_p;
    }
    s
}

pub fn event() -> Event {
    let mut e: Event = zeroed();
    e.header = header();
    e.kind = EventKind::PathAccepted.tag();
    e.arm = NO_ARM;
    e.detail = Text::from_str_truncated("ok");
    e
}

pub fn loop_stats() -> LoopStats {
    let mut l: LoopStats = zeroed();
    l.header = header();
    l.nominal_period_ns = 1_000_000;
    l.window_ticks = 1000;
    l.total_ticks = 5000;
    l.period_ns = Percentiles {
        p50: 1_000_000,
        p90: 1_000_100,
        p99: 1_050_000,
        p999: 1_200_000,
        max: 1_500_000,
    };
    l
}

pub fn command() -> Command {
    let mut c: Command = zeroed();
    c.header = header();
    c.kind = CommandKind::Hold.tag();
    c
}

pub fn heartbeat() -> Heartbeat {
    let mut h: Heartbeat = zeroed();
    h.header = header();
    h.role = Role::Controller.tag();
    h
}
