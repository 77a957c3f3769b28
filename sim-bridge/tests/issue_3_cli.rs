//! The `sim-bridge` binary: fk, ik and check print JSON, from any working directory.
#![allow(clippy::unwrap_used, clippy::needless_range_loop)]

use std::process::Command;

use serde_json::Value;

fn run(args: &[&str]) -> (i32, String, String) {
    let out = Command::new(env!("CARGO_BIN_EXE_sim-bridge"))
        .args(args)
        .current_dir(std::env::temp_dir())
        .output()
        .unwrap();
    (
        out.status.code().unwrap_or(-1),
        String::from_utf8(out.stdout).unwrap(),
        String::from_utf8(out.stderr).unwrap(),
    )
}

fn last_json(stdout: &str) -> Value {
    serde_json::from_str(stdout.lines().last().unwrap()).unwrap()
}

fn xyz(v: &Value) -> [f64; 3] {
    let a = v.as_array().unwrap();
    [
        a[0].as_f64().unwrap(),
        a[1].as_f64().unwrap(),
        a[2].as_f64().unwrap(),
    ]
}

#[test]
fn fk_prints_frames_tool_tip_and_capsules() {
    let args = [
        "fk",
        "--setup",
        "paper_gazebo",
        "--arm",
        "needle_arm",
        "--q",
        "0.617,-0.35,-0.0225,-0.15",
        "--json",
    ];
    let (code, out, err) = run(&args);
    assert_eq!(code, 0, "{err}");
    let v = last_json(&out);
    let frames = v["frames"].as_array().unwrap();
    assert_eq!(frames.len(), 7);
    let p = xyz(&frames[6]["xyz"]);
    let want = [1.2078, -1.1132, 0.7138];
    assert!((0..3).all(|i| (p[i] - want[i]).abs() < 1e-4), "{p:?}");
    assert_eq!(frames[6]["quat_xyzw"].as_array().unwrap().len(), 4);
    assert!(v["tool_tip"]["xyz"].is_array());
    let caps = v["capsules"].as_array().unwrap();
    assert_eq!(caps.len(), 9);
    assert_eq!(caps[6]["link"], "shaft");
    // Deterministic: byte-identical output.
    assert_eq!(run(&args).1, out);
}

#[test]
fn ik_round_trips_through_fk() {
    // A tool-down configuration (t3 = t2 + pi/2) near the free-handoff goal.
    let t3 = 0.1870 + std::f64::consts::FRAC_PI_2;
    let qs = format!("0.1068,0.1870,{t3},0.0370");
    let (code, out, err) = run(&["fk", "--arm", "gripper_arm", "--q", &qs, "--json"]);
    assert_eq!(code, 0, "{err}");
    let tip = xyz(&last_json(&out)["tool_tip"]["xyz"]);
    let target = format!("{},{},{}", tip[0], tip[1], tip[2]);
    let (code, out, err) = run(&[
        "ik",
        "--arm",
        "gripper_arm",
        "--xyz",
        &target,
        "--q",
        "-1.321,0.337,1.908,0.166",
        "--json",
    ]);
    assert_eq!(code, 0, "{err}");
    let v = last_json(&out);
    assert_eq!(v["ok"], true);
    let q: Vec<f64> = v["q"]
        .as_array()
        .unwrap()
        .iter()
        .map(|x| x.as_f64().unwrap())
        .collect();
    let want = [0.1068, 0.1870, t3, 0.0370];
    assert!((0..4).all(|i| (q[i] - want[i]).abs() < 1e-9), "{q:?}");
    assert_eq!(v["branches"].as_array().unwrap().len(), 4);
    // Numerical mode reaches the same point.
    let (code, out, _) = run(&[
        "ik",
        "--arm",
        "gripper_arm",
        "--xyz",
        &target,
        "--any-orientation",
        "--json",
    ]);
    assert_eq!(code, 0);
    assert!(last_json(&out)["residual_m"].as_f64().unwrap() < 1e-9);
    // Unreachable: a typed failure and a non-zero exit.
    let (code, out, _) = run(&["ik", "--arm", "gripper_arm", "--xyz", "5,0,0", "--json"]);
    assert_eq!(code, 1);
    assert_eq!(last_json(&out)["error_kind"], "unreachable");
}

#[test]
fn check_names_the_colliding_pair() {
    let (code, out, err) = run(&[
        "check",
        "--scenario",
        "sphere_block",
        "--arm",
        "gripper_arm",
        "--q",
        "-0.7037,0.2953,1.8543,0.1165,0.12",
        "--step",
        "final-approach",
        "--json",
    ]);
    assert_eq!(code, 0, "{err}");
    let v = last_json(&out);
    assert_eq!(v["valid"], false);
    assert_eq!(v["first_collision"]["a"], "gripper_arm.shaft");
    assert_eq!(v["first_collision"]["b"], "sphere s1");
    assert!(v["min_clearance_m"].as_f64().unwrap() < 0.0);
    // The scenario start is free.
    let (_, out, _) = run(&["check", "--setup", "paper_gazebo", "--json"]);
    let v = last_json(&out);
    assert_eq!(v["scenario"], "paper_literal");
    assert_eq!(v["valid"], true);
    assert!(v["min_clearance_m"].as_f64().unwrap() > 0.0);
}

#[test]
fn bad_input_gives_clear_errors() {
    let dir = std::env::temp_dir().join(format!("sim-bridge-cli-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let file = dir.join("bad.toml");
    let src = sim_bridge::DEFAULT_SCENE_TOML.replacen("radius = 0.030 }", "radius = -0.030 }", 1);
    std::fs::write(&file, src).unwrap();
    let (code, out, err) = run(&[
        "fk",
        "--scene",
        file.to_str().unwrap(),
        "--arm",
        "needle_arm",
        "--q",
        "0,0,0,0",
        "--json",
    ]);
    assert_eq!(code, 2);
    assert!(err.contains("scenario[1].scene.spheres[0].radius"), "{err}");
    assert_eq!(last_json(&out)["ok"], false);
    let (code, _, err) = run(&["fk", "--arm", "needle_arm", "--q", "0,0,x,0"]);
    assert_eq!(code, 2);
    assert!(err.contains("`x` is not a number"), "{err}");
    let (code, _, err) = run(&[
        "fk",
        "--setup",
        "nope",
        "--arm",
        "needle_arm",
        "--q",
        "0,0,0,0",
    ]);
    assert_eq!(code, 2);
    assert!(err.contains("unknown setup `nope`"), "{err}");
    std::fs::remove_dir_all(&dir).unwrap();
}
