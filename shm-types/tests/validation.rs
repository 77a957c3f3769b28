//! One test per corruption class: each is rejected with the field it names.
#![allow(clippy::unwrap_used, clippy::expect_used)]

mod common;

use common::*;
use shm_types::*;

fn field_of(e: &ShmError) -> String {
    e.field().map(|f| f.to_string()).unwrap_or_default()
}

#[test]
fn valid_samples_pass() {
    let p = path();
    let v = validate_path(&p, Some(&limits())).unwrap();
    assert_eq!(v.len(), 2);
    let steps: Vec<_> = v.steps().collect();
    assert_eq!(v.waypoint(&steps[0], 2).unwrap().len(), 10);
    assert!(v.waypoint(&steps[0], 3).is_none());
    assert!(matches!(
        steps[1],
        ValidStep::Jaw {
            arm: ArmId::Gripper,
            ..
        }
    ));
    let r = plan_request();
    let vr = validate_plan_request(&r, Some(&limits())).unwrap();
    assert_eq!(vr.scenario, "free_handoff");
    assert!(matches!(vr.task, PlanTask::JointGoal { arms, .. } if arms == ArmMask::GRIPPER));
    validate_plan_result(&plan_result()).unwrap();
    validate_arm_state(&arm_state(), Some(&limits())).unwrap();
    validate_event(&event()).unwrap();
    validate_loop_stats(&loop_stats()).unwrap();
    validate_command(&command()).unwrap();
    validate_heartbeat(&heartbeat()).unwrap();
}

#[test]
fn nan_is_rejected_with_its_field() {
    let mut p = path();
    p.waypoints[1][7] = f64::NAN;
    let e = validate_path(&p, None).unwrap_err();
    assert!(matches!(e, ShmError::NonFinite { .. }), "{e}");
    assert_eq!(field_of(&e), "waypoints[1][7]");

    let mut r = plan_request();
    r.joint_goal[1][3] = f64::INFINITY;
    let e = validate_plan_request(&r, None).unwrap_err();
    assert_eq!(field_of(&e), "joint_goal[1][3]");

    let mut s = arm_state();
    s.arms[0].setpoint_v[2] = f64::NAN;
    let e = validate_arm_state(&s, None).unwrap_err();
    assert_eq!(field_of(&e), "arms[0].setpoint_v[2]");

    let mut p = path();
    p.steps[1].dwell_s = f64::NAN;
    assert_eq!(
        field_of(&validate_path(&p, None).unwrap_err()),
        "steps[1].dwell_s"
    );
}

#[test]
fn out_of_range_lengths_are_rejected_not_indexed() {
    let mut p = path();
    p.n_waypoints = 4_000_000_000;
    let e = validate_path(&p, None).unwrap_err();
    assert!(
        matches!(
            e,
            ShmError::Length {
                len: 4_000_000_000,
                max: 256,
                ..
            }
        ),
        "{e}"
    );
    assert_eq!(field_of(&e), "n_waypoints");

    let mut p = path();
    p.n_steps = u32::MAX;
    assert_eq!(field_of(&validate_path(&p, None).unwrap_err()), "n_steps");

    let mut p = path();
    p.steps[0].count = u32::MAX;
    p.steps[0].first = u32::MAX;
    let e = validate_path(&p, None).unwrap_err();
    assert!(matches!(e, ShmError::Length { .. }), "{e}");
    assert_eq!(field_of(&e), "steps[0].count");

    let mut p = path();
    p.steps[0].count = 1;
    assert_eq!(
        field_of(&validate_path(&p, None).unwrap_err()),
        "steps[0].count"
    );

    let mut p = path();
    p.n_steps = 0;
    assert!(matches!(
        validate_path(&p, None).unwrap_err(),
        ShmError::Invalid { .. }
    ));

    let mut r = plan_request();
    r.budget.wall_ms = u32::MAX;
    assert_eq!(
        field_of(&validate_plan_request(&r, None).unwrap_err()),
        "budget.wall_ms"
    );
}

#[test]
fn bad_tags_are_rejected() {
    let mut p = path();
    p.steps[1].kind = 9;
    let e = validate_path(&p, None).unwrap_err();
    assert!(matches!(e, ShmError::BadTag { value: 9, .. }), "{e}");
    assert_eq!(field_of(&e), "steps[1].kind");

    let mut p = path();
    p.steps[0].contacts = 0x80;
    assert_eq!(
        field_of(&validate_path(&p, None).unwrap_err()),
        "steps[0].contacts"
    );

    let mut r = plan_request();
    r.task = 0;
    assert_eq!(
        field_of(&validate_plan_request(&r, None).unwrap_err()),
        "task"
    );
    let mut r = plan_request();
    r.flags = 1 << 9;
    assert_eq!(
        field_of(&validate_plan_request(&r, None).unwrap_err()),
        "flags"
    );

    let mut s = arm_state();
    s.arms[1].operating_state = 77;
    assert_eq!(
        field_of(&validate_arm_state(&s, None).unwrap_err()),
        "arms[1].operating_state"
    );
    let mut s = arm_state();
    s.needle_holder = 0;
    assert_eq!(
        field_of(&validate_arm_state(&s, None).unwrap_err()),
        "needle_holder"
    );

    let mut e = event();
    e.kind = 1000;
    assert_eq!(field_of(&validate_event(&e).unwrap_err()), "kind");
    let mut c = command();
    c.kind = 0;
    assert_eq!(field_of(&validate_command(&c).unwrap_err()), "kind");
    let mut h = heartbeat();
    h.role = 42;
    assert_eq!(field_of(&validate_heartbeat(&h).unwrap_err()), "role");
    let mut r = plan_result();
    r.status = 4;
    assert_eq!(field_of(&validate_plan_result(&r).unwrap_err()), "status");
}

#[test]
fn unknown_arms_are_rejected() {
    let mut p = path();
    p.steps[0].arm_mask = 4;
    let e = validate_path(&p, None).unwrap_err();
    assert!(matches!(e, ShmError::UnknownArm { value: 4, .. }), "{e}");
    assert_eq!(field_of(&e), "steps[0].arm_mask");

    let mut p = path();
    p.steps[0].arm_mask = 0;
    assert!(matches!(
        validate_path(&p, None).unwrap_err(),
        ShmError::UnknownArm { value: 0, .. }
    ));

    let mut p = path();
    p.steps[1].jaw_arm = 2;
    assert_eq!(
        field_of(&validate_path(&p, None).unwrap_err()),
        "steps[1].jaw_arm"
    );
    let mut p = path();
    p.steps[1].jaw_arm = 0x1_00;
    assert_eq!(
        field_of(&validate_path(&p, None).unwrap_err()),
        "steps[1].jaw_arm"
    );

    let mut e = event();
    e.arm = 5;
    assert!(matches!(
        validate_event(&e).unwrap_err(),
        ShmError::UnknownArm { .. }
    ));
    let mut r = plan_request();
    r.task = TaskKind::TipGoal.tag();
    r.arm_mask = 3;
    assert_eq!(
        field_of(&validate_plan_request(&r, None).unwrap_err()),
        "arm_mask"
    );
}

#[test]
fn joints_outside_limits_are_rejected_only_with_a_robot() {
    let mut p = path();
    // Composite index 6 is the gripper arm's θ2 (limit ±1.30).
    p.waypoints[2][6] = 2.1;
    assert!(validate_path(&p, None).is_ok());
    let e = validate_path(&p, Some(&limits())).unwrap_err();
    match e {
        ShmError::JointLimit {
            value, min, max, ..
        } => {
            assert_eq!((value, min, max), (2.1, -1.30, 1.30));
        }
        other => panic!("{other}"),
    }
    assert_eq!(field_of(&e), "waypoints[2][6]");

    let mut p = path();
    p.steps[1].jaw_target = 1.5;
    assert_eq!(
        field_of(&validate_path(&p, Some(&limits())).unwrap_err()),
        "steps[1].jaw_target"
    );

    let mut r = plan_request();
    r.joint_goal[1][0] = -3.5;
    assert_eq!(
        field_of(&validate_plan_request(&r, Some(&limits())).unwrap_err()),
        "joint_goal[1][0]"
    );

    let mut s = arm_state();
    s.arms[0].setpoint_p[3] = 0.3;
    assert_eq!(
        field_of(&validate_arm_state(&s, Some(&limits())).unwrap_err()),
        "arms[0].setpoint_p[3]"
    );
}

#[test]
fn overlapping_steps_and_bad_text_are_rejected() {
    let mut p = path();
    p.n_steps = 3;
    p.n_waypoints = 5;
    p.steps[2] = Step {
        kind: StepKind::Move.tag(),
        arm_mask: 1,
        first: 1,
        count: 3,
        ..Default::default()
    };
    assert_eq!(
        field_of(&validate_path(&p, None).unwrap_err()),
        "steps[2].first"
    );

    let mut r = plan_request();
    r.scenario.bytes[20] = b'x';
    assert_eq!(
        field_of(&validate_plan_request(&r, None).unwrap_err()),
        "scenario"
    );
    let mut r = plan_request();
    r.scenario = Text::default();
    assert_eq!(
        field_of(&validate_plan_request(&r, None).unwrap_err()),
        "scenario"
    );

    let mut c = command();
    c.kind = CommandKind::Reset.tag();
    assert_eq!(field_of(&validate_command(&c).unwrap_err()), "scenario");
}

#[test]
fn error_messages_name_the_field() {
    let mut p = path();
    p.waypoints[2][6] = 2.1;
    let msg = validate_path(&p, Some(&limits())).unwrap_err().to_string();
    assert_eq!(
        msg,
        "waypoints[2][6]: 2.1 outside the joint limits [-1.3, 1.3]"
    );
}
