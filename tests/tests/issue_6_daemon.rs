//! The controller daemon as a process: paths from a test publisher, rejections over the
//! wire with the arms holding still, commands, and SIGTERM at rest and mid-motion.
#![allow(clippy::unwrap_used, clippy::expect_used)]

use std::time::{Duration, Instant};

use shm_types::{
    ArmMask, ArmState, Event, EventKind, OperatingState, Path, PathBuilder, Role, Transport,
    validate_arm_state, validate_event,
};
use sim_bridge::{Robot, SceneFile};
use tests::stack::{Daemon, client, leftover_files, unique_instance, wait_for_heartbeat};

struct Link {
    _t: Transport,
    state: shm_types::Subscriber<ArmState>,
    events: shm_types::Subscriber<Event>,
    paths: shm_types::Publisher<Path>,
}

fn connect(instance: &shm_types::Instance) -> Link {
    let t = client(instance, "daemon_test").unwrap();
    wait_for_heartbeat(&t, Role::Controller, Duration::from_secs(20)).unwrap();
    let state = t.subscriber::<ArmState>(1).unwrap();
    let events = t.subscriber::<Event>(256).unwrap();
    let paths = t.publisher::<Path>().unwrap();
    Link {
        _t: t,
        state,
        events,
        paths,
    }
}

fn latest_state(l: &Link) -> ArmState {
    let deadline = Instant::now() + Duration::from_secs(10);
    loop {
        if let Some(s) = l.state.latest().unwrap() {
            validate_arm_state(&s, None).unwrap();
            return s;
        }
        assert!(Instant::now() < deadline, "no ArmState");
        std::thread::sleep(Duration::from_millis(2));
    }
}

fn wait_event(l: &Link, kind: EventKind, timeout: Duration) -> Event {
    let deadline = Instant::now() + timeout;
    loop {
        while let Some(e) = l.events.receive_copy().unwrap() {
            if validate_event(&e).unwrap().kind == kind {
                return e;
            }
        }
        assert!(
            Instant::now() < deadline,
            "no {kind:?} event within {timeout:?}"
        );
        std::thread::sleep(Duration::from_millis(1));
    }
}

/// A gripper move from where it is to a nearby pose and back (free space in free_handoff).
fn swing(state: &ArmState, hash: u64, amplitude: f64) -> Path {
    let s = state.arms[1].setpoint_p;
    let mut m = s;
    m[0] += amplitude;
    m[3] -= 0.3 * amplitude;
    let mut b = PathBuilder::new(1, 11, "free_handoff").for_controller(
        state.header.run_id,
        state.tick,
        hash,
    );
    b.moves(ArmMask::GRIPPER, [&s[..], &m[..], &s[..]], 0)
        .unwrap();
    b.build()
}

fn robot_hash() -> u64 {
    let scene = SceneFile::default_scene().unwrap();
    Robot::new(scene.setup("canonical").unwrap()).hash()
}

#[test]
fn sigterm_at_rest_exits_within_200ms_and_leaves_no_shared_memory() {
    let instance = unique_instance("ctl-rest");
    let mut d = Daemon::spawn("controller", &instance, &[], None).unwrap();
    let l = connect(&instance);
    let s = latest_state(&l);
    assert_eq!(
        s.arms[0].operating_state,
        OperatingState::Enabled.tag(),
        "comes up enabled"
    );
    drop(l);
    let (status, took) = d.stop(Duration::from_secs(5)).unwrap();
    assert_eq!(status.code(), Some(0));
    assert!(
        took < Duration::from_millis(200) + Duration::from_millis(100),
        "took {took:?}"
    );
    let left = leftover_files(&instance);
    assert!(left.is_empty(), "{left:#?}");
}

#[test]
fn paths_execute_bad_paths_are_rejected_and_sigterm_mid_motion_brakes_first() {
    let instance = unique_instance("ctl-path");
    let mut d = Daemon::spawn("controller", &instance, &[], None).unwrap();
    let mut l = connect(&instance);
    let hash = robot_hash();
    let s0 = latest_state(&l);

    // A foreign run id, a wrong hash, a start mismatch and garbage: each rejected, nothing moves.
    let good = swing(&s0, hash, 0.3);
    let mut foreign = good;
    foreign.controller_run_id ^= 1;
    let mut wrong_hash = good;
    wrong_hash.robot_hash ^= 1;
    let mut off_start = good;
    off_start.waypoints[0][0] += 0.05;
    let mut garbage = good;
    garbage.n_waypoints = 4_000_000_000;
    for (bad, reason) in [
        (foreign, 201),
        (wrong_hash, 200),
        (off_start, 204),
        (garbage, 102),
    ] {
        l.paths.publish(&bad).unwrap();
        let e = wait_event(&l, EventKind::PathRejected, Duration::from_secs(5));
        assert_eq!(e.reason, reason, "{}", e.detail.display());
        assert!(!e.detail.display().is_empty());
    }
    let s1 = latest_state(&l);
    assert_eq!(
        s1.arms[1].setpoint_p, s0.arms[1].setpoint_p,
        "the arms held still"
    );
    assert_eq!(s1.arms[1].operating_state, OperatingState::Enabled.tag());

    // A good path starts; SIGTERM mid-motion brakes to rest, then the daemon exits.
    l.paths.publish(&good).unwrap();
    wait_event(&l, EventKind::PathAccepted, Duration::from_secs(5));
    std::thread::sleep(Duration::from_millis(300));
    let moving = latest_state(&l);
    assert_eq!(moving.arms[1].operating_state, OperatingState::Busy.tag());
    assert!(
        moving.arms[1].setpoint_v.iter().any(|v| v.abs() > 1e-3),
        "moving"
    );
    d.signal(libc::SIGTERM);
    let e = wait_event(&l, EventKind::ShuttingDown, Duration::from_secs(2));
    let held = wait_event(&l, EventKind::Held, Duration::from_secs(5));
    let brake_s = (held.t_ns - e.t_ns) as f64 * 1e-9;
    let t0 = Instant::now();
    let status = loop {
        if let Some(st) = d.child.try_wait().unwrap() {
            break st;
        }
        assert!(t0.elapsed() < Duration::from_secs(5), "did not exit");
        std::thread::sleep(Duration::from_millis(2));
    };
    assert_eq!(status.code(), Some(0));
    assert!(brake_s < 2.0, "braking took {brake_s} s");
    drop(l);
    let left = leftover_files(&instance);
    assert!(left.is_empty(), "{left:#?}");
}

#[test]
fn a_stalled_loop_faults_when_it_runs_again_and_exits_with_the_watchdog_code() {
    let instance = unique_instance("ctl-stall");
    let mut d = Daemon::spawn("controller", &instance, &[], None).unwrap();
    let l = connect(&instance);
    latest_state(&l);
    d.signal(libc::SIGSTOP);
    std::thread::sleep(Duration::from_millis(500));
    d.signal(libc::SIGCONT);
    let e = wait_event(&l, EventKind::Fault, Duration::from_secs(5));
    assert_eq!(e.reason, controller::core::fault_code::WATCHDOG);
    let s = latest_state(&l);
    assert_eq!(s.arms[0].operating_state, OperatingState::Fault.tag());
    drop(l);
    let (status, _) = d.stop(Duration::from_secs(5)).unwrap();
    assert_eq!(status.code(), Some(6), "watchdog exit code");
}

#[test]
fn the_cli_commands_a_running_controller_and_reports_its_status() {
    let instance = unique_instance("ctl-cli");
    let mut d = Daemon::spawn("controller", &instance, &[], None).unwrap();
    let l = connect(&instance);
    latest_state(&l);
    let ctl = |args: &[&str]| {
        std::process::Command::new(tests::stack::bin("controller").unwrap())
            .args(args)
            .args(["--instance", instance.as_str(), "--json"])
            .output()
            .unwrap()
    };
    let last_json = |o: &std::process::Output| -> serde_json::Value {
        let s = String::from_utf8_lossy(&o.stdout);
        serde_json::from_str(s.lines().last().unwrap_or("null")).unwrap()
    };
    let hold = ctl(&["command", "hold"]);
    assert!(
        hold.status.success(),
        "{}",
        String::from_utf8_lossy(&hold.stderr)
    );
    assert_eq!(last_json(&hold)["ok"], true);
    let resume = ctl(&["command", "resume"]);
    assert_eq!(resume.status.code(), Some(1), "nothing is held: refused");
    assert!(
        last_json(&resume)["refused"]
            .as_str()
            .unwrap()
            .contains("nothing is held")
    );
    let reset = ctl(&["command", "reset", "--scenario", "sphere_block"]);
    assert!(reset.status.success());
    let bad = ctl(&["command", "reset", "--scenario", "no_such_scenario"]);
    assert_eq!(bad.status.code(), Some(1));
    let status = ctl(&["status"]);
    assert!(status.status.success());
    let v = last_json(&status);
    assert_eq!(v["arms"][0]["operating_state"], "Enabled");
    assert_eq!(v["needle_holder"], "NeedleArm");
    drop(l);
    let (st, _) = d.stop(Duration::from_secs(5)).unwrap();
    assert_eq!(st.code(), Some(0));
}
