//! The re-plan-every-cycle loop at 1 kHz on re-plan cases built (seeded) from the fixture
//! families. Asserts what is measured today; docs/otg.md gives the full --replan figures.
#![allow(clippy::unwrap_used)]

use controller::otg::eval::{Case, replan, replan_cases};

/// Measured: 232 of 232 arrive (seed 4); before the profile-tail start and the piece-end
/// roots, 230.
const KNOWN_NOT_ARRIVED: usize = 0;

#[test]
fn replan_loop_single_joint() {
    let p = format!(
        "{}/../tests/fixtures/otg/cases.jsonl",
        env!("CARGO_MANIFEST_DIR")
    );
    let cases: Vec<Case> = std::fs::read_to_string(&p)
        .unwrap()
        .lines()
        .map(|l| serde_json::from_str(l).unwrap())
        .collect();
    // Single-joint cases of the re-plan selection with T0 <= 3 s keep the test short.
    let sel: Vec<Case> = replan_cases(&cases, 4, 2000)
        .into_iter()
        .filter(|c| c.dofs == 1)
        .collect();
    let mut run = 0;
    let mut arrived = 0;
    let mut consistent = 0;
    for c in &sel {
        let inp = c.input().unwrap();
        let mut t = controller::otg::Trajectory::default();
        controller::otg::calculate(&inp, &mut t).unwrap();
        if t.duration() > 3.0 {
            continue;
        }
        run += 1;
        let r = replan(c.id, &inp, 0.001);
        assert!(r.error.is_none(), "case {}: {:?}", c.id, r.error);
        arrived += usize::from(r.arrived);
        consistent += usize::from(r.arrived && r.max_jump <= 1e-6);
    }
    println!(
        "single-joint re-plan: {run} run, {arrived} arrived, {consistent} with max_jump <= 1e-6"
    );
    assert!(run >= 100);
    assert_eq!(
        run - arrived,
        KNOWN_NOT_ARRIVED,
        "{arrived} of {run} arrived"
    );
    // Every case that arrives reproduced its own trajectory: remaining time shrinks by
    // exactly one cycle (within 1e-6 s).
    assert_eq!(consistent, arrived);
}

/// Multi-joint cases of the seed-4 selection that did not arrive before profile tails got
/// their time slack (`step1::CUSP_TIME_TOL`, `step1::TAIL_SYNC_TOL`): the rounding a state
/// gathers over 64–317 s of re-planning pushed a joint that ends on its own time-optimal
/// tail (a coast at the acceleration limit into the arrival arc, or the arrival arc itself)
/// just beyond it, or the tails of joints synchronized to one duration apart (case 432), or
/// a direct-branch tail out of its root tolerance (case 1831), and the next common duration
/// was a reversal of 15–421 s. Cases 601 and 718 failed (jumps of 98 s and 30 s) when a
/// component's sign was once taken from a cusp root's residual, which can have either sign.
#[test]
fn replan_loop_long_multi_joint_cases() {
    let p = format!(
        "{}/../tests/fixtures/otg/cases.jsonl",
        env!("CARGO_MANIFEST_DIR")
    );
    let text = std::fs::read_to_string(&p).unwrap();
    for id in [48, 98, 191, 247, 432, 601, 718, 1831] {
        let c: Case = text
            .lines()
            .map(|l| serde_json::from_str::<Case>(l).unwrap())
            .find(|c| c.id == id)
            .unwrap();
        assert!(c.dofs > 1);
        let r = replan(c.id, &c.input().unwrap(), 0.001);
        assert!(r.error.is_none(), "case {id}: {:?}", r.error);
        assert!(
            r.arrived,
            "case {id} ({} joints, T0 {} s) did not arrive",
            c.dofs, r.t0
        );
        assert!(r.max_jump <= 1e-6, "case {id}: max_jump {}", r.max_jump);
        let e = r.final_error.unwrap();
        assert!(
            e.p <= 1e-8 && e.v <= 1e-8 && e.a <= 1e-10,
            "case {id}: {e:?}"
        );
    }
}

/// The re-plan loop on synchronized free-coast profiles (tests/fixtures/otg/free_coast_replan
/// .jsonl: random cases padded to 5 joints). Their first versions jumped by up to 3.2 s: a
/// direct branch's zero-length first or last arc was valid or not by the last bit (47200,
/// 723341), a coast whose peak is its own level (+c−, an isolated member) was not searched
/// (452083), and two roots beside a square-root edge of the residual fell in one sampling
/// interval (477657, 668755, 924140).
#[test]
fn replan_loop_free_coast_cases() {
    let p = format!(
        "{}/../tests/fixtures/otg/free_coast_replan.jsonl",
        env!("CARGO_MANIFEST_DIR")
    );
    let text = std::fs::read_to_string(&p).unwrap();
    let mut n = 0;
    for line in text.lines() {
        let c: Case = serde_json::from_str(line).unwrap();
        let r = replan(c.id, &c.input().unwrap(), 0.001);
        assert!(r.error.is_none(), "case {}: {:?}", c.id, r.error);
        assert!(r.arrived, "case {} did not arrive", c.id);
        assert!(r.max_jump <= 1e-6, "case {}: max_jump {}", c.id, r.max_jump);
        let e = r.final_error.unwrap();
        assert!(
            e.p <= 1e-8 && e.v <= 1e-8 && e.a <= 1e-10,
            "case {}: {e:?}",
            c.id
        );
        n += 1;
    }
    assert_eq!(n, 6);
}
