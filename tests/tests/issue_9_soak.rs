//! The soak in CI (issue #9): a 60 s run of the `soak` binary with both cores loaded (and
//! `--rt` as root) must exit 0 with every check passed and every fault survived; `--self-test`
//! must fail, on exactly the two checks it corrupts.
//!
//! Needs the daemons built (`cargo build --release -p controller -p planner`), as
//! `cargo test --workspace --release` does.
#![allow(clippy::unwrap_used, clippy::expect_used)]

use std::process::Command;

use serde_json::Value;

fn soak(args: &[&str], json: &std::path::Path) -> (Option<i32>, Value) {
    let out = Command::new(env!("CARGO_BIN_EXE_soak"))
        .args(args)
        .arg("--json")
        .arg(json)
        .arg("--log-dir")
        .arg(json.with_extension("logs"))
        .output()
        .expect("running soak");
    let stdout = String::from_utf8_lossy(&out.stdout);
    eprintln!("{stdout}\n{}", String::from_utf8_lossy(&out.stderr));
    let v: Value = serde_json::from_str(&std::fs::read_to_string(json).expect("soak JSON"))
        .expect("soak JSON parses");
    (out.status.code(), v)
}

fn failed(v: &Value) -> Vec<String> {
    v["checks"]
        .as_array()
        .unwrap()
        .iter()
        .filter(|c| c["passed"] != Value::Bool(true))
        .map(|c| format!("{}: {}", c["name"], c["detail"]))
        .collect()
}

fn root() -> bool {
    // SAFETY: geteuid has no preconditions.
    unsafe { libc::geteuid() == 0 }
}

#[test]
fn a_60_s_soak_under_load_passes_every_check() {
    let dir = std::env::temp_dir().join(format!("soak-ci-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let json = dir.join("soak60.json");
    let mut args = vec!["--duration", "60", "--load"];
    if root() {
        args.push("--rt");
    }
    let (code, v) = soak(&args, &json);
    assert_eq!(failed(&v), Vec::<String>::new());
    assert_eq!(code, Some(0));
    assert_eq!(v["passed"], Value::Bool(true));
    // Every fault ran at least once and was survived.
    let faults = v["faults"].as_array().unwrap();
    for name in [
        "kill9_planner",
        "kill9_controller",
        "sigstop_planner",
        "garbage_paths",
        "stall_controller",
        "shm_exhausted",
    ] {
        assert!(
            faults
                .iter()
                .any(|f| f["fault"] == name && f["survived"] == Value::Bool(true)),
            "fault {name} not survived: {faults:?}"
        );
    }
    assert!(v["arm_state"]["received"].as_u64().unwrap() > 30_000);
}

#[test]
fn the_self_test_fails_on_the_injected_violation_and_loss() {
    let dir = std::env::temp_dir().join(format!("soak-self-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let json = dir.join("self.json");
    let (code, v) = soak(&["--duration", "10", "--self-test"], &json);
    assert_eq!(code, Some(1));
    assert_eq!(v["passed"], Value::Bool(false));
    let names: Vec<String> = failed(&v);
    assert!(
        names.iter().any(|n| n.starts_with("\"limits\"")),
        "{names:?}"
    );
    assert!(
        names.iter().any(|n| n.starts_with("\"seq.event\"")),
        "{names:?}"
    );
}
