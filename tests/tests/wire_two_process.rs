//! Two processes over the wire contract: one publishes every message type, this one
//! receives and validates them; a `kill -9` and restart of the publisher shows up as a new
//! `run_id`, and no shared-memory file of the instance survives the next start.
#![allow(clippy::unwrap_used, clippy::expect_used)]

use std::collections::HashMap;
use std::process::{Child, Command as Proc, Stdio};
use std::time::{Duration, Instant};

use shm_types::*;
use tests::stack::leftover_files;

fn unique_instance(tag: &str) -> Instance {
    Instance::new(&format!("t{}-{tag}", std::process::id())).unwrap()
}

fn spawn_peer(instance: &Instance) -> Child {
    Proc::new(env!("CARGO_BIN_EXE_wire-peer"))
        .args(["--instance", instance.as_str()])
        .stdout(Stdio::null())
        .spawn()
        .unwrap()
}

struct Subs {
    path: Subscriber<Path>,
    req: Subscriber<PlanRequest>,
    res: Subscriber<PlanResult>,
    state: Subscriber<ArmState>,
    event: Subscriber<Event>,
    stats: Subscriber<LoopStats>,
    cmd: Subscriber<Command>,
    hb: Subscriber<Heartbeat>,
}

impl Subs {
    fn new(t: &Transport) -> Self {
        Self {
            path: t.subscriber(4).unwrap(),
            req: t.subscriber(16).unwrap(),
            res: t.subscriber(16).unwrap(),
            state: t.subscriber(16).unwrap(),
            event: t.subscriber(16).unwrap(),
            stats: t.subscriber(16).unwrap(),
            cmd: t.subscriber(16).unwrap(),
            hb: t.subscriber(16).unwrap(),
        }
    }

    /// Receives and validates everything waiting; returns (type, run_id) pairs seen.
    fn drain(&self, seen: &mut HashMap<&'static str, Vec<u64>>) {
        let mut note =
            |name: &'static str, h: &Header| seen.entry(name).or_default().push(h.run_id);
        while let Some(m) = self.path.receive_copy().unwrap() {
            validate_path(&m, None).unwrap();
            note("Path", &m.header);
        }
        while let Some(m) = self.req.receive_copy().unwrap() {
            validate_plan_request(&m, None).unwrap();
            note("PlanRequest", &m.header);
        }
        while let Some(m) = self.res.receive_copy().unwrap() {
            assert_eq!(
                validate_plan_result(&m).unwrap().detail,
                "gripper_arm.shaft hits sphere s1"
            );
            note("PlanResult", &m.header);
        }
        while let Some(m) = self.state.receive_copy().unwrap() {
            validate_arm_state(&m, None).unwrap();
            note("ArmState", &m.header);
        }
        while let Some(m) = self.event.receive_copy().unwrap() {
            validate_event(&m).unwrap();
            note("Event", &m.header);
        }
        while let Some(m) = self.stats.receive_copy().unwrap() {
            validate_loop_stats(&m).unwrap();
            note("LoopStats", &m.header);
        }
        while let Some(m) = self.cmd.receive_copy().unwrap() {
            validate_command(&m).unwrap();
            note("Command", &m.header);
        }
        while let Some(m) = self.hb.receive_copy().unwrap() {
            validate_heartbeat(&m).unwrap();
            note("Heartbeat", &m.header);
        }
    }
}

const TYPES: [&str; 8] = [
    "Path",
    "PlanRequest",
    "PlanResult",
    "ArmState",
    "Event",
    "LoopStats",
    "Command",
    "Heartbeat",
];

/// Waits until every type has been seen from `run_id` (or from any run if `None`).
fn wait_all(subs: &Subs, seen: &mut HashMap<&'static str, Vec<u64>>, run_id: Option<u64>) -> u64 {
    let deadline = Instant::now() + Duration::from_secs(20);
    loop {
        subs.drain(seen);
        let newest = seen.get("Heartbeat").and_then(|v| v.last().copied());
        let want = run_id.or(newest);
        if let Some(r) = want
            && TYPES
                .iter()
                .all(|t| seen.get(t).is_some_and(|v| v.contains(&r)))
        {
            return r;
        }
        assert!(
            Instant::now() < deadline,
            "not every type arrived: {:?}",
            seen.keys().collect::<Vec<_>>()
        );
        std::thread::sleep(Duration::from_millis(5));
    }
}

#[test]
fn every_type_crosses_and_a_killed_publisher_restarts_cleanly() {
    let instance = unique_instance("wire");
    let t = Transport::open(&instance, "wire_test", TransportOptions::default()).unwrap();
    let subs = Subs::new(&t);
    let mut seen = HashMap::new();

    let mut peer = spawn_peer(&instance);
    let first = wait_all(&subs, &mut seen, None);

    // kill -9: no destructor runs, the peer's shared memory goes stale.
    peer.kill().unwrap();
    peer.wait().unwrap();
    seen.clear();
    let mut peer = spawn_peer(&instance);
    let deadline = Instant::now() + Duration::from_secs(20);
    let second = loop {
        subs.drain(&mut seen);
        if let Some(r) = seen
            .get("Heartbeat")
            .and_then(|v| v.iter().copied().find(|r| *r != first))
        {
            break r;
        }
        assert!(
            Instant::now() < deadline,
            "no message from the restarted publisher"
        );
        std::thread::sleep(Duration::from_millis(5));
    };
    assert_ne!(first, second, "a restarted publisher has a new run_id");
    wait_all(&subs, &mut seen, Some(second));

    // Kill it again: its node is left dead, with stale files, until a start cleans up.
    peer.kill().unwrap();
    peer.wait().unwrap();
    let mut dead = 0;
    iceoryx2::node::Node::<iceoryx2::prelude::ipc::Service>::list(t.config(), |state| {
        if matches!(state, iceoryx2::node::NodeState::Dead(_)) {
            dead += 1;
        }
        iceoryx2::prelude::CallbackProgression::Continue
    })
    .unwrap();
    assert_eq!(dead, 1, "the killed peer is a dead node (sanity)");
    assert!(!leftover_files(&instance).is_empty());
    drop(subs);
    drop(t);
    let cleaner = Transport::open(&instance, "wire_cleaner", TransportOptions::default()).unwrap();
    drop(cleaner);
    let left = leftover_files(&instance);
    assert!(left.is_empty(), "files left behind: {left:#?}");
}

#[test]
fn sequence_numbers_are_gapless_within_a_run() {
    let instance = unique_instance("seq");
    let t = Transport::open(&instance, "seq_test", TransportOptions::default()).unwrap();
    let sub = t.subscriber::<Event>(256).unwrap();
    let peer_t = Transport::open(&instance, "seq_pub", TransportOptions::default()).unwrap();
    let mut publ = peer_t.publisher::<Event>().unwrap();
    let mut tracker = SeqTracker::default();
    for i in 0..200u64 {
        publ.publish_with(|e| {
            e.kind = EventKind::StepStarted.tag();
            e.arm = NO_ARM;
            e.step = (i % 16) as u32;
        })
        .unwrap();
        while let Some(e) = sub.receive_copy().unwrap() {
            validate_event(&e).unwrap();
            let s = tracker.observe(&e.header);
            assert!(matches!(s, SeqStatus::First | SeqStatus::InOrder), "{s:?}");
        }
    }
    assert_eq!(tracker.received, 200);
    assert_eq!(tracker.run_id(), Some(publ.run_id()));
    // Two stacks never see each other.
    let other = Transport::open(
        &unique_instance("other"),
        "seq_other",
        TransportOptions::default(),
    )
    .unwrap();
    let other_sub = other.subscriber::<Event>(16).unwrap();
    publ.publish_with(|e| {
        e.kind = EventKind::Held.tag();
        e.arm = NO_ARM;
    })
    .unwrap();
    assert!(other_sub.receive().unwrap().is_none());
}
