//! Issue #7, multi-process: one daemon pair (`controller run`, `planner run`) per setup on
//! its own instance, every scenario of the default scene through `planner request --json`,
//! the handoff judged on the measured state, then SIGTERM, exit 0 and no shared memory left.
//!
//! Needs the workspace's binaries (`cargo test --workspace --release` builds them).
#![allow(clippy::unwrap_used)]

use std::process::Command;
use std::time::Duration;

use controller::client::{Ack, CommandClient};
use serde_json::Value;
use shm_types::{CommandKind, Role};
use sim_bridge::SceneFile;
use sim_bridge::scene::ScenarioGoal;
use tests::stack::{Daemon, bin, client, leftover_files, unique_instance, wait_for_heartbeat};

fn request(instance: &str, args: &[&str]) -> (i32, Value) {
    let out = Command::new(bin("planner").unwrap())
        .arg("request")
        .args(args)
        .args(["--json", "--timeout", "60", "--instance", instance])
        .output()
        .unwrap();
    let text = String::from_utf8_lossy(&out.stdout).to_string();
    let last = text.lines().last().unwrap_or("{}").to_string();
    let v: Value = serde_json::from_str(&last).unwrap_or_else(|e| {
        panic!(
            "no JSON on the last line ({e}): {text}\n{}",
            String::from_utf8_lossy(&out.stderr)
        )
    });
    (out.status.code().unwrap_or(-1), v)
}

#[test]
fn issue_7_every_scenario_of_the_default_scene() {
    let scene = SceneFile::default_scene().unwrap();
    for setup in &scene.setups {
        let instance = unique_instance("i7sc");
        let logdir = std::env::temp_dir();
        let clog = logdir.join(format!("{instance}-controller.log"));
        let plog = logdir.join(format!("{instance}-planner.log"));
        let t = client(&instance, "i7_test").unwrap();
        let mut c = Daemon::spawn(
            "controller",
            &instance,
            &["--setup", &setup.name],
            Some(&clog),
        )
        .unwrap();
        wait_for_heartbeat(&t, Role::Controller, Duration::from_secs(10)).unwrap();
        let mut p =
            Daemon::spawn("planner", &instance, &["--setup", &setup.name], Some(&plog)).unwrap();
        wait_for_heartbeat(&t, Role::Planner, Duration::from_secs(10)).unwrap();
        let mut commands = CommandClient::new(&t).unwrap();
        for sc in scene.scenarios.iter().filter(|s| s.setup == setup.name) {
            // A fresh start (sim-only reset), then the scenario's task in fixed-pose mode.
            let ack = commands
                .send(CommandKind::Reset, &sc.name, Duration::from_secs(5))
                .unwrap();
            assert!(matches!(ack, Ack::Done(_)), "reset {}: {ack:?}", sc.name);
            let (code, v) = request(
                instance.as_str(),
                &["--scenario", &sc.name, "--fixed-handoff"],
            );
            assert_eq!(
                v["success"],
                Value::Bool(true),
                "{}: {v}\nlogs: {} {}",
                sc.name,
                clog.display(),
                plog.display()
            );
            assert_eq!(code, 0, "{}: {v}", sc.name);
            assert!(v["planning_time_ms"].as_f64().unwrap() > 0.0);
            assert!(v["execution_time_s"].as_f64().unwrap() > 0.0);
            assert!(v["path_length"].as_f64().unwrap() > 0.0);
            let measured = v["measured_execution_s"].as_f64().unwrap();
            let planned = v["execution_time_s"].as_f64().unwrap();
            // The controller runs on nominal time: planned and executed agree to a few ticks.
            assert!(
                (measured - planned).abs() < 0.05,
                "{}: {measured} vs {planned}",
                sc.name
            );
            match sc.goal {
                ScenarioGoal::Handoff { .. } => {
                    let tol = &setup.handoff;
                    assert!(
                        v["handoff_position_error_mm"].as_f64().unwrap() <= tol.pos_tol * 1e3,
                        "{v}"
                    );
                    assert!(
                        v["handoff_axis_error_deg"].as_f64().unwrap() <= tol.axis_tol_deg,
                        "{v}"
                    );
                    assert!(
                        v["handoff_tangent_error_deg"].as_f64().unwrap() <= tol.tangent_tol_deg,
                        "{v}"
                    );
                    assert_eq!(v["needle_holder"], Value::from("gripper_arm"), "{v}");
                }
                ScenarioGoal::Joints(_) => {
                    assert!(v["handoff_position_error_mm"].is_null(), "{v}");
                    assert_eq!(v["needle_holder"], Value::from("needle_arm"), "{v}");
                }
            }
        }
        // A scenario of the other setup is refused early, and nothing moves.
        let other = scene
            .scenarios
            .iter()
            .find(|s| s.setup != setup.name)
            .unwrap();
        let (code, v) = request(
            instance.as_str(),
            &[
                "--scenario",
                &other.name,
                "--arm",
                "gripper_arm",
                "--joints",
                "0,0,0,0",
            ],
        );
        assert_eq!(code, 1, "{v}");
        assert!(
            v["failure_reason"].as_str().unwrap().contains("WrongSetup"),
            "{v}"
        );
        drop(commands);
        let (ps, _) = p.stop(Duration::from_secs(10)).unwrap();
        let (cs, _) = c.stop(Duration::from_secs(10)).unwrap();
        assert!(
            ps.success() && cs.success(),
            "planner {ps}, controller {cs}"
        );
        drop(t);
        assert_eq!(leftover_files(&instance), Vec::<String>::new());
    }
}
