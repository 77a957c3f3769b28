//! The handoff is judged on the plant's measured state with its own needle: a clean handoff
//! passes, and a needle that slipped 5 mm in the holder's jaw after planning fails the check
//! and says so.
#![allow(clippy::unwrap_used, clippy::expect_used)]

mod common;

use common::*;
use controller::core::CoreEvent;
use shm_types::EventKind;
use sim_bridge::ArmId;
use sim_bridge::plant::{Holder, KinematicPlantConfig, PlantFault};

fn run_handoff(slip: Option<[f64; 3]>) -> (Vec<CoreEvent>, Holder) {
    let r = rig();
    let mut core = core(&r, KinematicPlantConfig::default());
    let prog = handoff_path(&r, 1).program(&r, &r.start);
    let ticks = (prog.duration / 1e-3) as u64 + 50;
    core.offer(prog, &r.start).unwrap();
    let mut events = Vec::new();
    for k in 0..ticks {
        if k == 10
            && let Some(offset) = slip
        {
            core.plant_mut().inject(PlantFault::NeedleSlip { offset });
        }
        core.step(1e-3, k, k * 1_000_000);
        core.events().drain(|e| events.push(*e));
    }
    (events, core.holder())
}

#[test]
fn a_clean_handoff_passes_the_check_on_the_measured_state() {
    let (events, holder) = run_handoff(None);
    let check = events
        .iter()
        .find(|e| e.kind == EventKind::HandoffChecked)
        .expect("a handoff check");
    assert_eq!(check.reason, 1, "{}", check.detail.display());
    assert!(check.value < 0.01, "position error {} mm", check.value);
    assert_eq!(check.limit, 2.0);
    assert_eq!(check.arm, u32::from(ArmId::Gripper.tag()));
    assert!(check.detail.display().ends_with("success"));
    assert_eq!(holder, Holder::Arm(ArmId::Gripper));
}

#[test]
fn a_needle_shifted_5mm_after_planning_fails_the_check_and_says_so() {
    let (events, holder) = run_handoff(Some([0.005, 0.0, 0.0]));
    let check = events
        .iter()
        .find(|e| e.kind == EventKind::HandoffChecked)
        .expect("a handoff check");
    assert_eq!(check.reason, 0);
    assert!(
        (check.value - 5.0).abs() < 0.5,
        "position error {} mm",
        check.value
    );
    assert!(
        check.detail.display().contains("failed"),
        "{}",
        check.detail.display()
    );
    assert_ne!(
        holder,
        Holder::Arm(ArmId::Gripper),
        "the gripper did not get the needle"
    );
    // The interlock: the failed check faults before the release, so the needle is not dropped.
    let fault = events
        .iter()
        .find(|e| e.kind == EventKind::Fault)
        .expect("a fault");
    assert_eq!(fault.reason, controller::core::fault_code::HANDOFF);
    assert_eq!(
        holder,
        Holder::Arm(ArmId::Needle),
        "the holder keeps the needle"
    );
}
