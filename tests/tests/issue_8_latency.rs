//! The latency harness runs end to end on its own daemon pair and reports every section
//! with data and the ratios to its floors. (No timing bounds: the machine is shared.)
#![allow(clippy::unwrap_used, clippy::expect_used)]

use std::process::Command;

#[test]
fn the_harness_measures_ours_and_the_floors() {
    let json = std::env::temp_dir().join(format!("latency-{}.json", std::process::id()));
    let svg = json.with_extension("svg");
    let out = Command::new(env!("CARGO_BIN_EXE_latency"))
        .args([
            "--duration",
            "3",
            "--samples",
            "2000",
            "--path-every",
            "0.3",
        ])
        .arg("--json")
        .arg(&json)
        .arg("--svg")
        .arg(&svg)
        .env("RUST_BACKTRACE", "0")
        .output()
        .unwrap();
    let stdout = String::from_utf8_lossy(&out.stdout);
    assert!(
        out.status.success(),
        "{stdout}\n{}",
        String::from_utf8_lossy(&out.stderr)
    );
    for section in ["1. IPC", "2. Control loop", "ratios (p99)"] {
        assert!(stdout.contains(section), "{section} missing:\n{stdout}");
    }
    let v: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&json).unwrap()).unwrap();
    let count = |name: &str| {
        v["series"]
            .as_array()
            .unwrap()
            .iter()
            .find(|s| s["name"].as_str().unwrap().starts_with(name))
            .map(|s| s["count"].as_u64().unwrap())
            .unwrap_or(0)
    };
    assert!(count("ArmState delivery") > 1000);
    assert!(count("raw iceoryx2 one-way, 656") == 4000);
    assert!(count("bare deadline loop") > 1000);
    assert!(count("controller wakeup lateness") > 1000);
    assert!(count("Path published → accepting tick") >= 1);
    assert!(
        v["ratios_p99"]["arm_state_ours_over_raw"]
            .as_f64()
            .is_some()
    );
    assert!(
        v["ratios_p99"]["loop_lateness_ours_over_bare"]
            .as_f64()
            .is_some()
    );
    let plot = std::fs::read_to_string(&svg).unwrap();
    assert!(plot.starts_with("<svg") && plot.contains("polyline"));
}
