//! The fixture comparison against Ruckig Community 0.19.4 (tests/fixtures/otg/), with every
//! acceptance figure of issue #4 asserted.
#![allow(clippy::unwrap_used)]

use controller::otg::eval::{Case, CaseResult, evaluate};
use serde_json::Value;

fn fixture(name: &str) -> String {
    let p = format!(
        "{}/../tests/fixtures/otg/{name}",
        env!("CARGO_MANIFEST_DIR")
    );
    std::fs::read_to_string(&p).unwrap_or_else(|e| panic!("{p}: {e}"))
}

#[test]
fn fixtures_match_ruckig() {
    let cases: Vec<Case> = fixture("cases.jsonl")
        .lines()
        .map(|l| serde_json::from_str(l).unwrap())
        .collect();
    let refs: Vec<Value> = fixture("ruckig.jsonl")
        .lines()
        .map(|l| serde_json::from_str(l).unwrap())
        .collect();
    assert_eq!(cases.len(), 2000);
    let mut ratios = Vec::new();
    let mut ruckig_failed_solved = 0;
    for (c, r) in cases.iter().zip(&refs) {
        assert_eq!(c.id, r["id"].as_u64().unwrap());
        let ours: CaseResult = evaluate(c);
        // Every case is solved: the ones Ruckig solves and the exact-boundary ones it fails on.
        assert_eq!(ours.result, "Working", "case {}: {:?}", c.id, ours.error);
        let fe = ours.final_error.unwrap();
        assert!(
            fe.p <= 1e-8 && fe.v <= 1e-8 && fe.a <= 1e-10,
            "case {}: {fe:?}",
            c.id
        );
        let sm = ours.sampled_max.unwrap();
        let lim = 1.0 + 1e-9;
        assert!(
            sm.v <= lim && sm.a <= lim && sm.j <= lim,
            "case {}: {sm:?}",
            c.id
        );
        if r["result"] != "Working" {
            ruckig_failed_solved += 1;
            continue;
        }
        let rd = r["duration"].as_f64().unwrap();
        let od = ours.duration.unwrap();
        let q = if rd > 0.0 {
            od / rd
        } else if od < 1e-12 {
            1.0
        } else {
            f64::INFINITY
        };
        // Ruckig is time-optimal in its family: anything noticeably shorter is a bug.
        assert!(q >= 1.0 - 1e-6, "case {}: ratio {q}", c.id);
        // Never longer either: the free-reversal step-2 family closes the former sync gaps
        // (cases 1026, 1663, 1883 were 1.085, 1.096 and 1.177 before it).
        assert!(q <= 1.0 + 1e-6, "case {}: ratio {q}", c.id);
        ratios.push(q);
    }
    assert_eq!(ruckig_failed_solved, 7);
    ratios.sort_by(|a, b| a.partial_cmp(b).unwrap());
    let n = ratios.len();
    let median = ratios[n / 2];
    let p99 = ratios[(n * 99) / 100];
    println!(
        "duration ratio: n {n} median-1 {:e} p99-1 {:e} max {}",
        median - 1.0,
        p99 - 1.0,
        ratios[n - 1]
    );
    assert!(median <= 1.0 + 1e-9, "median {median}");
    assert!(p99 <= 1.0 + 1e-6, "p99 {p99}");
    assert!(ratios[n - 1] <= 1.0 + 1e-6, "max {}", ratios[n - 1]);
}
