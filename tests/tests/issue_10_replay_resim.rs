//! Issue #10: deterministic re-simulation and replay equivalence, through the daemons.
//!
//! 1. A daemon pair with plant noise (`--plant-noise`, `--noise-seed`) executes a planned
//!    gripper move (`planner request --seed`) while `sim-bridge record` records it.
//! 2. A fresh pair with the same seeds (the noise seed read back from the first recording's
//!    metadata) executes the same request, recorded again. From each run's `PathAccepted`
//!    tick to its `PathFinished` tick, the setpoints (position, velocity, acceleration, both
//!    arms) are compared bit for bit, tick by tick relative to acceptance.
//! 3. The first recording is replayed (`sim-bridge replay --speed 4`) onto another instance
//!    while a recorder records that instance: the two recordings hold the same messages, in
//!    the same order, with the same content (every field, headers included).
#![allow(clippy::unwrap_used)]

use std::collections::BTreeMap;
use std::path::{Path as FsPath, PathBuf};
use std::process::{Child, Command, Stdio};
use std::time::{Duration, Instant};

use serde_json::Value;
use shm_types::{ArmState, EventKind, Instance, Role};
use sim_bridge::recording::{Channel, Recording};
use tests::stack::{Daemon, bin, client, unique_instance, wait_for_heartbeat};

const NOISE: &str = "0.0002";
const NOISE_SEED: &str = "7";
const PLAN_SEED: &str = "3";
const GOAL: &str = "-1.0,0.30,1.80,0.15";

fn start_recorder(instance: &Instance, out: &FsPath, meta: &[&str]) -> Child {
    let mut cmd = Command::new(bin("sim-bridge").unwrap());
    cmd.args(["record", "--json", "--instance", instance.as_str()])
        .arg("--out")
        .arg(out);
    for m in meta {
        cmd.args(["--meta", m]);
    }
    let child = cmd.stdout(Stdio::piped()).spawn().unwrap();
    let t0 = Instant::now();
    while !out.exists() {
        assert!(
            t0.elapsed() < Duration::from_secs(10),
            "recorder did not start"
        );
        std::thread::sleep(Duration::from_millis(5));
    }
    child
}

fn stop_recorder(child: Child) -> Value {
    // SAFETY: kill with a pid we spawned and a valid signal.
    unsafe { libc::kill(child.id() as i32, libc::SIGTERM) };
    let o = child.wait_with_output().unwrap();
    assert!(o.status.success(), "recorder exit {}", o.status);
    serde_json::from_str(String::from_utf8_lossy(&o.stdout).lines().last().unwrap()).unwrap()
}

/// Runs a fresh pair with the given noise seed, records the request, returns the file.
fn run_recorded(tag: &str, dir: &FsPath, noise_seed: &str) -> PathBuf {
    let instance = unique_instance(tag);
    let out = dir.join(format!("{tag}.mcap"));
    let t = client(&instance, "i10-test").unwrap();
    let mut c = Daemon::spawn(
        "controller",
        &instance,
        &["--plant-noise", NOISE, "--noise-seed", noise_seed],
        None,
    )
    .unwrap();
    wait_for_heartbeat(&t, Role::Controller, Duration::from_secs(10)).unwrap();
    let mut p = Daemon::spawn("planner", &instance, &[], None).unwrap();
    wait_for_heartbeat(&t, Role::Planner, Duration::from_secs(10)).unwrap();
    let rec = start_recorder(
        &instance,
        &out,
        &[
            &format!("noise_seed={noise_seed}"),
            &format!("plant_noise={NOISE}"),
            &format!("plan_seed={PLAN_SEED}"),
        ],
    );
    let o = Command::new(bin("planner").unwrap())
        .args([
            "request",
            "--scenario",
            "free_handoff",
            "--arm",
            "gripper_arm",
        ])
        // `=`: the goal starts with a minus sign.
        .arg(format!("--joints={GOAL}"))
        .args(["--seed", PLAN_SEED, "--json", "--timeout", "30"])
        .args(["--instance", instance.as_str()])
        .output()
        .unwrap();
    let text = String::from_utf8_lossy(&o.stdout);
    assert!(
        o.status.success(),
        "request failed: {text} {}",
        String::from_utf8_lossy(&o.stderr)
    );
    std::thread::sleep(Duration::from_millis(100));
    let summary = stop_recorder(rec);
    assert_eq!(summary["lost"]["event"], 0, "{summary}");
    p.stop(Duration::from_secs(10)).unwrap();
    c.stop(Duration::from_secs(10)).unwrap();
    out
}

/// The tick of the first event of `kind`.
fn event_tick(r: &Recording, kind: EventKind) -> u64 {
    r.events()
        .find(|e| e.kind == kind.tag())
        .unwrap_or_else(|| panic!("no {kind:?} event"))
        .tick
}

/// The tick the path's time counts from: the last executed tick before the one that
/// accepted it (the accepting tick advances the path by the time since that one, which is
/// two periods when the loop missed a tick just then).
fn base_tick(r: &Recording) -> u64 {
    let acc = event_tick(r, EventKind::PathAccepted);
    r.arm_states()
        .map(|s| s.tick)
        .filter(|&t| t < acc)
        .max()
        .unwrap_or(acc.saturating_sub(1))
}

/// The setpoint bits of both arms per tick of path time (ticks since [`base_tick`]), up to
/// the finish; and the finish in path time.
fn setpoints(r: &Recording) -> (u64, BTreeMap<u64, Vec<u64>>) {
    let base = base_tick(r);
    let fin = event_tick(r, EventKind::PathFinished);
    let mut out = BTreeMap::new();
    for s in r
        .arm_states()
        .filter(|s| (base + 1..=fin).contains(&s.tick))
    {
        out.insert(s.tick - base, bits(s));
    }
    (fin - base, out)
}

/// The ticks the controller skipped during the execution: `(path time of the state before
/// the gap, ticks skipped)` for consecutive states (by `seq`) more ticks apart than their
/// sequence numbers. A gap in `seq` is samples the recorder lost, not skipped ticks.
fn skips(r: &Recording) -> Vec<(u64, u64)> {
    let base = base_tick(r);
    let fin = event_tick(r, EventKind::PathFinished);
    let states: Vec<&ArmState> = r
        .arm_states()
        .filter(|s| (base..=fin).contains(&s.tick))
        .collect();
    states
        .windows(2)
        .map(|w| {
            let seq = w[1].header.seq.saturating_sub(w[0].header.seq);
            (
                w[0].tick - base,
                (w[1].tick - w[0].tick).saturating_sub(seq),
            )
        })
        .filter(|&(_, n)| n > 0)
        .collect()
}

/// The first path time at which the controller had skipped a tick, `u64::MAX` if none.
fn first_missed(r: &Recording) -> u64 {
    skips(r).first().map_or(u64::MAX, |&(t, _)| t)
}

/// How many ticks of the execution the controller skipped.
fn skipped(r: &Recording) -> u64 {
    skips(r).iter().map(|&(_, n)| n).sum()
}

fn bits(s: &ArmState) -> Vec<u64> {
    s.arms
        .iter()
        .flat_map(|a| {
            a.setpoint_p
                .iter()
                .chain(&a.setpoint_v)
                .chain(&a.setpoint_a)
        })
        .map(|x| x.to_bits())
        .collect()
}

#[test]
fn resimulation_reproduces_the_setpoints_and_replay_reproduces_the_recording() {
    let dir = std::env::temp_dir().join(format!("i10-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();

    // 1 and 2: two fresh pairs with the same seeds.
    let first = run_recorded("i10a", &dir, NOISE_SEED);
    let r1 = Recording::read(&first).unwrap();
    let seed = r1.metadata["noise_seed"].clone();
    let second = run_recorded("i10b", &dir, &seed);
    let r2 = Recording::read(&second).unwrap();
    let (len1, s1) = setpoints(&r1);
    let (len2, s2) = setpoints(&r2);
    // A tick the loop missed (it woke more than a period late, which a loaded 2-core
    // machine does now and then) is made up by one step of two periods: the same nominal
    // time, but float sums taken in another order, so from there on the setpoints agree to
    // rounding only, and the finish may fall one tick either side.
    let missed = first_missed(&r1).min(first_missed(&r2));
    if missed == u64::MAX {
        assert_eq!(len1, len2, "execution lengths differ");
    } else {
        assert!(
            len1.abs_diff(len2) <= 1,
            "execution lengths {len1} vs {len2}"
        );
    }
    assert!(len1 > 200, "a move of only {len1} ticks");
    let mut compared = 0;
    for (k, v) in &s1 {
        if let Some(w) = s2.get(k) {
            if *k < missed {
                assert_eq!(v, w, "setpoints differ at path time {k} ticks");
            } else {
                for (a, b) in v.iter().zip(w) {
                    let (a, b) = (f64::from_bits(*a), f64::from_bits(*b));
                    assert!(
                        (a - b).abs() <= 1e-9 * (1.0 + a.abs()),
                        "setpoints differ at path time {k} ticks (after a missed tick at {missed}): {a} vs {b}"
                    );
                }
            }
            compared += 1;
        }
    }
    // A tick the controller skipped has no state, and the recorder may lose a sample on a
    // loaded machine (counted as `lost`); nearly every tick both controllers executed must
    // still be compared.
    let executed = (len1 + 1).saturating_sub(skipped(&r1) + skipped(&r2));
    assert!(
        compared as u64 * 100 >= executed * 95 && compared > 200,
        "only {compared} of {executed} ticks executed by both ({} and {} skipped) are in both recordings",
        skipped(&r1),
        skipped(&r2)
    );
    // The plant noise was on: measured positions differ from the setpoints.
    assert!(
        r1.arm_states()
            .any(|s| s.arms[1].measured_p[0] != s.arms[1].setpoint_p[0])
    );

    // 3: replay the first recording onto its own instance while recording that.
    let target = unique_instance("i10r");
    let replayed = dir.join("replayed.mcap");
    let rec = start_recorder(&target, &replayed, &[]);
    let o = Command::new(bin("sim-bridge").unwrap())
        .args([
            "replay",
            "--json",
            "--speed",
            "4",
            "--instance",
            target.as_str(),
        ])
        .arg(&first)
        .output()
        .unwrap();
    assert!(
        o.status.success(),
        "replay failed: {}",
        String::from_utf8_lossy(&o.stdout)
    );
    let summary = stop_recorder(rec);
    let r3 = Recording::read(&replayed).unwrap();
    assert_eq!(r3.instance(), Some(target.as_str()), "{summary}");
    for c in Channel::ALL {
        let a: Vec<String> = r1.channel(c).map(|e| e.msg.to_json().to_string()).collect();
        let b: Vec<String> = r3.channel(c).map(|e| e.msg.to_json().to_string()).collect();
        assert_eq!(a.len(), b.len(), "{c:?}: {summary}");
        assert!(a == b, "{c:?}: replayed messages differ");
    }
    let order = |r: &Recording| -> Vec<(u64, String)> {
        r.canonical()
            .iter()
            .map(|e| (e.log_time, e.msg.to_json().to_string()))
            .collect()
    };
    assert!(order(&r1) == order(&r3), "the merged order differs");
    assert!(r1.paths().count() >= 1 && r1.events().count() >= 3);
    std::fs::remove_dir_all(&dir).unwrap();
}
