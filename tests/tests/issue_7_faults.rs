//! Fault tests of the daemon pair: a killed planner, a hung planner, a killed controller
//! whose stale path waits in iceoryx2's history, and requests that must fail cleanly.
#![allow(clippy::unwrap_used, clippy::expect_used)]

use std::time::{Duration, Instant};

use planner::daemon_client::PlannerClient;
use shm_types::{
    ArmMask, ArmState, Event, EventKind, FailReason, PlanStatus, Role, TaskKind, Text,
    validate_event,
};
use tests::stack::{Daemon, client, leftover_files, unique_instance, wait_for_heartbeat};

const HOLD: f64 = 0.30;

fn pair(tag: &str) -> (shm_types::Instance, Daemon, Daemon) {
    let instance = unique_instance(tag);
    let c = Daemon::spawn("controller", &instance, &[], None).unwrap();
    let p = Daemon::spawn("planner", &instance, &[], None).unwrap();
    let t = client(&instance, "fault_probe").unwrap();
    wait_for_heartbeat(&t, Role::Controller, Duration::from_secs(20)).unwrap();
    wait_for_heartbeat(&t, Role::Planner, Duration::from_secs(20)).unwrap();
    (instance, c, p)
}

fn wait_event(
    sub: &shm_types::Subscriber<Event>,
    kind: EventKind,
    timeout: Duration,
) -> Option<Event> {
    let deadline = Instant::now() + timeout;
    while Instant::now() < deadline {
        while let Some(e) = sub.receive_copy().unwrap() {
            if validate_event(&e).map(|v| v.kind) == Ok(kind) {
                return Some(e);
            }
        }
        std::thread::sleep(Duration::from_millis(1));
    }
    None
}

/// A gripper joint goal 0.3 rad away about the base axis (free space in free_handoff).
fn joint_goal(state: &ArmState, sign: f64) -> impl FnOnce(&mut shm_types::PlanRequest) {
    let mut goal = state.arms[1].setpoint_p;
    goal[0] += sign * 0.3;
    move |r| {
        r.task = TaskKind::JointGoal.tag();
        r.arm_mask = ArmMask::GRIPPER.bits();
        r.scenario = Text::from_str_truncated("free_handoff");
        r.joint_goal[1] = goal;
        r.seed = 3;
    }
}

#[test]
fn a_killed_planner_leaves_the_controller_finishing_and_a_restarted_one_serves() {
    let (instance, mut c, mut p) = pair("flt-kill-pl");
    let t = client(&instance, "fault_client").unwrap();
    let events = t.subscriber::<Event>(256).unwrap();
    let mut pc = PlannerClient::new(&t).unwrap();
    let s = pc.state(Duration::from_secs(5)).unwrap();
    // Send, and kill the planner as soon as its path is accepted.
    let mut requests = t.publisher::<shm_types::PlanRequest>().unwrap();
    std::thread::sleep(Duration::from_millis(20));
    requests
        .publish_with(|r| {
            joint_goal(&s, 1.0)(r);
            r.request_id = 77;
        })
        .unwrap();
    wait_event(&events, EventKind::PathAccepted, Duration::from_secs(10)).expect("accepted");
    p.kill9().unwrap();
    let done = wait_event(&events, EventKind::PathFinished, Duration::from_secs(10));
    assert!(done.is_some(), "the controller finishes the path");
    let mut p = Daemon::spawn("planner", &instance, &[], None).unwrap();
    wait_for_heartbeat(&t, Role::Planner, Duration::from_secs(20)).unwrap();
    let s = pc.state(Duration::from_secs(5)).unwrap();
    let rep = pc
        .request(joint_goal(&s, -1.0), HOLD, Duration::from_secs(30))
        .unwrap();
    assert_eq!(
        rep.status(),
        Some(PlanStatus::Planned),
        "{:?}",
        rep.failure()
    );
    assert!(rep.finished);
    drop((events, requests, pc, t));
    p.stop(Duration::from_secs(10)).unwrap();
    c.stop(Duration::from_secs(10)).unwrap();
    // The killed planner's leftovers go with the next start of any node of the instance.
    drop(client(&instance, "cleaner").unwrap());
    let left = leftover_files(&instance);
    assert!(left.is_empty(), "{left:#?}");
}

#[test]
fn a_hung_planner_is_reported_lost_within_250ms() {
    let (instance, mut c, mut p) = pair("flt-stop-pl");
    let t = client(&instance, "fault_client").unwrap();
    let events = t.subscriber::<Event>(256).unwrap();
    std::thread::sleep(Duration::from_millis(300));
    while events.receive().unwrap().is_some() {}
    p.signal(libc::SIGSTOP);
    let t0 = shm_types::monotonic_ns();
    let lost =
        wait_event(&events, EventKind::PlannerLost, Duration::from_secs(3)).expect("PlannerLost");
    let after_ms = (lost.t_ns.saturating_sub(t0)) as f64 * 1e-6;
    // 250 ms without a heartbeat, plus up to one heartbeat period (50 ms) and polling.
    assert!(
        after_ms < 250.0 + 50.0 + 50.0,
        "reported after {after_ms} ms"
    );
    p.signal(libc::SIGCONT);
    assert!(wait_event(&events, EventKind::PlannerBack, Duration::from_secs(3)).is_some());
    drop((events, t));
    p.stop(Duration::from_secs(10)).unwrap();
    c.stop(Duration::from_secs(10)).unwrap();
}

#[test]
fn a_restarted_controller_refuses_the_stale_path_and_the_planner_recovers() {
    let (instance, mut c, mut p) = pair("flt-kill-ctl");
    let t = client(&instance, "fault_client").unwrap();
    let mut pc = PlannerClient::new(&t).unwrap();
    let s = pc.state(Duration::from_secs(5)).unwrap();
    let rep = pc
        .request(joint_goal(&s, 1.0), HOLD, Duration::from_secs(30))
        .unwrap();
    assert_eq!(rep.status(), Some(PlanStatus::Planned));
    // The planner's last path stays in the service's history (history 1).
    c.kill9().unwrap();
    let events = t.subscriber::<Event>(256).unwrap();
    let mut c = Daemon::spawn("controller", &instance, &[], None).unwrap();
    wait_for_heartbeat(&t, Role::Controller, Duration::from_secs(20)).unwrap();
    // The client's ring may still end with the killed run's last state: wait for the new
    // run's (its heartbeat can come a moment before its first state reaches the client).
    let deadline = Instant::now() + Duration::from_secs(10);
    let s2 = loop {
        let s2 = pc.state(Duration::from_secs(5)).unwrap();
        if s2.header.run_id != s.header.run_id || Instant::now() > deadline {
            break s2;
        }
        std::thread::sleep(Duration::from_millis(5));
    };
    assert_ne!(s2.header.run_id, s.header.run_id, "a new controller run");
    assert_eq!(
        s2.arms[1].setpoint_p, s.arms[1].setpoint_p,
        "the new run starts at the scenario start, unmoved"
    );
    // The next path connects the new controller to the planner's publisher, which first
    // delivers the stale path from its history: refused, then the new one runs.
    let rep = pc
        .request(joint_goal(&s2, -1.0), HOLD, Duration::from_secs(30))
        .unwrap();
    assert_eq!(
        rep.status(),
        Some(PlanStatus::Planned),
        "{:?}",
        rep.failure()
    );
    assert!(rep.finished, "{:?}", rep.execution_failure);
    let mut stale = None;
    while let Some(e) = events.receive_copy().unwrap() {
        if validate_event(&e).map(|v| v.kind) == Ok(EventKind::PathRejected) {
            stale = Some(e);
        }
    }
    let stale = stale.expect("the stale path is refused");
    assert_eq!(stale.reason, 201, "ForeignRun: {}", stale.detail.display());
    drop((events, pc, t));
    p.stop(Duration::from_secs(10)).unwrap();
    c.stop(Duration::from_secs(10)).unwrap();
}

#[test]
fn bad_requests_fail_clearly_and_nothing_moves() {
    let (instance, mut c, mut p) = pair("flt-bad-req");
    let t = client(&instance, "fault_client").unwrap();
    let mut pc = PlannerClient::new(&t).unwrap();
    let s = pc.state(Duration::from_secs(5)).unwrap();
    let unreachable = |r: &mut shm_types::PlanRequest| {
        r.task = TaskKind::TipGoal.tag();
        r.arm_mask = ArmMask::GRIPPER.bits();
        r.scenario = Text::from_str_truncated("free_handoff");
        r.tip_goal = [3.0, 3.0, 0.5];
    };
    let rep = pc
        .request(unreachable, HOLD, Duration::from_secs(30))
        .unwrap();
    assert_ne!(rep.status(), Some(PlanStatus::Planned));
    assert_eq!(
        rep.result.reason,
        FailReason::GoalUnreachable.tag(),
        "{:?}",
        rep.failure()
    );
    // The gripper straight into the needle arm's column.
    let into = |r: &mut shm_types::PlanRequest| {
        r.task = TaskKind::JointGoal.tag();
        r.arm_mask = ArmMask::GRIPPER.bits();
        r.scenario = Text::from_str_truncated("free_handoff");
        r.joint_goal[1] = [0.1874, 0.1746, 1.7454, 0.0357, 0.30];
    };
    let rep = pc.request(into, HOLD, Duration::from_secs(30)).unwrap();
    assert_eq!(
        rep.result.reason,
        FailReason::GoalInCollision.tag(),
        "{:?}",
        rep.failure()
    );
    assert!(!rep.result.detail.display().is_empty());
    let malformed = |r: &mut shm_types::PlanRequest| {
        r.task = 99;
        r.scenario = Text::from_str_truncated("free_handoff");
    };
    let rep = pc
        .request(malformed, HOLD, Duration::from_secs(30))
        .unwrap();
    assert_eq!(rep.status(), Some(PlanStatus::Rejected));
    assert_eq!(rep.result.reason, FailReason::InvalidRequest.tag());
    assert!(
        rep.result.detail.display().contains("task"),
        "{}",
        rep.result.detail.display()
    );
    let after = pc.state(Duration::from_secs(5)).unwrap();
    assert_eq!(
        after.arms[1].setpoint_p, s.arms[1].setpoint_p,
        "nothing moved"
    );
    assert_eq!(after.path_id, 0);
    drop((pc, t));
    p.stop(Duration::from_secs(10)).unwrap();
    c.stop(Duration::from_secs(10)).unwrap();
}
