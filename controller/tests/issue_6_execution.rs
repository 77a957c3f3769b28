//! In-process execution of paths with jaw steps through the controller core, against the
//! kinematic plant: limits at every tick, the corridor, a collision replay of the executed
//! 1 kHz trajectory, the final state, hold/resume, e-stop, rejections and determinism.
#![allow(clippy::unwrap_used, clippy::expect_used)]

mod common;

use common::*;
use controller::accept::{
    AcceptContext, Rejection, check_continuity, check_corridor, check_identity,
};
use controller::core::{ControllerCore, CoreEvent};
use shm_types::{ArmMask, CommandKind, EventKind, OperatingState, RobotLimits, validate_path};
use sim_bridge::ArmId;
use sim_bridge::metric::joint_limits;
use sim_bridge::motion_check::{ContactRule, MotionChecker};
use sim_bridge::plant::{Holder, JointState, KinematicPlantConfig};

const DT: f64 = 1e-3;

struct Run {
    states: Vec<JointState>,
    events: Vec<CoreEvent>,
    steps: Vec<u32>,
}

fn run(
    core: &mut ControllerCore,
    ticks: usize,
    mut at: impl FnMut(usize, &mut ControllerCore),
) -> Run {
    let mut out = Run {
        states: Vec::new(),
        events: Vec::new(),
        steps: Vec::new(),
    };
    for k in 0..ticks {
        at(k, core);
        core.step(DT, k as u64, k as u64 * 1_000_000);
        out.states.push(*core.executor().setpoint());
        out.steps.push(core.executor().step() as u32);
        core.events().drain(|e| out.events.push(*e));
    }
    out
}

fn kinds(r: &Run) -> Vec<EventKind> {
    r.events.iter().map(|e| e.kind).collect()
}

fn assert_limits(r: &Rig, states: &[JointState]) {
    let lim = joint_limits(&r.robot.setup);
    for (k, s) in states.iter().enumerate() {
        for arm in 0..2 {
            for j in 0..5 {
                let l = &lim[arm];
                assert!(
                    s.p[arm][j] >= l.min[j] - 1e-9 && s.p[arm][j] <= l.max[j] + 1e-9,
                    "tick {k} p[{arm}][{j}]"
                );
                assert!(
                    s.v[arm][j].abs() <= l.vmax[j] * (1.0 + 1e-9),
                    "tick {k} v[{arm}][{j}] = {}",
                    s.v[arm][j]
                );
                assert!(
                    s.a[arm][j].abs() <= l.amax[j] * (1.0 + 1e-9),
                    "tick {k} a[{arm}][{j}] = {}",
                    s.a[arm][j]
                );
            }
        }
        if k > 0 {
            let prev = &states[k - 1];
            for arm in 0..2 {
                for j in 0..5 {
                    let jerk = (s.a[arm][j] - prev.a[arm][j]).abs() / DT;
                    assert!(
                        jerk <= lim[arm].jmax[j] * (1.0 + 1e-6),
                        "tick {k} jerk[{arm}][{j}] = {jerk}"
                    );
                }
            }
        }
    }
}

/// The largest distance of any executed state from the path's polyline (both arms, in the
/// corridor's weighted joint metric).
fn corridor_deviation(
    r: &Rig,
    path: &shm_types::Path,
    start: &sim_bridge::plant::Joints2,
    states: &[JointState],
) -> f64 {
    let vp = validate_path(path, None).unwrap();
    let mut segs: Vec<(sim_bridge::plant::Joints2, sim_bridge::plant::Joints2)> = Vec::new();
    let mut q = *start;
    for step in vp.steps() {
        match step {
            shm_types::ValidStep::Move { arms, count, .. } => {
                for i in 0..count - 1 {
                    let mut a = q;
                    controller::accept::scatter(arms, vp.waypoint(&step, i).unwrap(), &mut a);
                    let mut b = q;
                    controller::accept::scatter(arms, vp.waypoint(&step, i + 1).unwrap(), &mut b);
                    segs.push((a, b));
                    q = b;
                }
            }
            shm_types::ValidStep::Jaw { arm, target, .. } => {
                let a = q;
                q[arm.index()][4] = target;
                segs.push((a, q));
            }
        }
    }
    let w = r.robot.setup.corridor.joint_weights;
    let flat = |x: &[[f64; 5]; 2]| -> Vec<f64> {
        x.iter()
            .flat_map(|arm| arm.iter().zip(&w).map(|(q, w)| q * w))
            .collect()
    };
    let mut worst: f64 = 0.0;
    for s in states {
        let p = flat(&s.p);
        let mut best = f64::INFINITY;
        for (a, b) in &segs {
            let (a, b) = (flat(a), flat(b));
            let ab: Vec<f64> = a.iter().zip(&b).map(|(x, y)| y - x).collect();
            let len2: f64 = ab.iter().map(|x| x * x).sum();
            let t = if len2 > 0.0 {
                (p.iter()
                    .zip(&a)
                    .zip(&ab)
                    .map(|((p, a), d)| (p - a) * d)
                    .sum::<f64>()
                    / len2)
                    .clamp(0.0, 1.0)
            } else {
                0.0
            };
            let d2: f64 = p
                .iter()
                .zip(&a)
                .zip(&ab)
                .map(|((p, a), d)| (p - a - t * d).powi(2))
                .sum();
            best = best.min(d2.sqrt());
        }
        worst = worst.max(best);
    }
    worst
}

/// Replays the executed trajectory through the collision checker with each step's contacts.
fn replay_collisions(r: &Rig, path: &shm_types::Path, run: &Run) -> Option<String> {
    let vp = validate_path(path, None).unwrap();
    let steps: Vec<_> = vp.steps().collect();
    let needle = sim_bridge::needle::NeedleModel::new(&r.robot.setup.needle);
    let mut checker =
        MotionChecker::new(&r.world, r.start, ArmId::Needle, needle.initial_placement());
    for (k, s) in run.states.iter().enumerate() {
        let rule = steps
            .get(run.steps[k] as usize)
            .map(controller::accept::contact_rule)
            .unwrap_or(ContactRule::default());
        if let Some(c) = checker.step(&s.p, rule, [0.0; 2]) {
            return Some(format!("tick {k}: {}", c.description));
        }
    }
    None
}

#[test]
fn a_handoff_path_executes_within_limits_on_the_polyline_without_contact() {
    let r = rig();
    let mut core = core(&r, KinematicPlantConfig::default());
    let b = handoff_path(&r, 1);
    // The acceptance check passes it: continuity and the corridor with the needle tracked.
    let vp = validate_path(&b.path, None).unwrap();
    check_continuity(&vp, &r.start).unwrap();
    let placement = sim_bridge::needle::NeedleModel::new(&r.robot.setup.needle).initial_placement();
    let clearance = check_corridor(&vp, &r.world, &r.start, placement).unwrap();
    assert!(clearance.checked > 100, "{clearance:?}");
    let delta = r.robot.setup.corridor.delta;
    // Every move's corridor is free when inflated by δ: the executor may blend them all.
    assert_eq!(&clearance.deviation[..5], &[delta, delta, 0.0, 0.0, delta]);
    let prog = b.program(&r, &r.start);
    let duration = prog.duration;
    // Blending the corner of the first move beats stopping there.
    let exact = {
        let limits = sim_bridge::metric::joint_limits(&r.robot.setup);
        let w = r.robot.setup.corridor.joint_weights;
        let t = controller::executor::Timing::uniform(limits, w, 0.0);
        controller::executor::Program::new(&b.path, &vp, &t, &r.start).unwrap()
    };
    assert!(
        duration < exact.duration - 0.01 && prog.step_durations[0] < exact.step_durations[0],
        "blended {duration} s, exact {} s",
        exact.duration
    );
    assert!(prog.deviations[0] > 0.0 && prog.deviations[0] <= delta);
    core.offer(prog, &r.start).unwrap();
    let ticks = (duration / DT) as usize + 50;
    let out = run(&mut core, ticks, |_, _| {});
    let k = kinds(&out);
    assert_eq!(k.first(), Some(&EventKind::PathAccepted));
    assert!(k.contains(&EventKind::JawClosed) && k.contains(&EventKind::JawOpened));
    assert_eq!(
        k.iter().filter(|e| **e == EventKind::StepFinished).count(),
        5
    );
    assert!(k.contains(&EventKind::PathFinished), "{k:?}");
    let fin = out
        .events
        .iter()
        .find(|e| e.kind == EventKind::PathFinished)
        .unwrap();
    assert_eq!(
        (fin.path_id, fin.request_id),
        (1, 101),
        "the finish names its path"
    );
    assert!(k.contains(&EventKind::NeedleTransferred));
    assert_eq!(
        core.holder(),
        Holder::Arm(ArmId::Gripper),
        "the gripper carries the needle after the retract"
    );
    assert_eq!(core.mode(), OperatingState::Enabled);
    // Final state: the last waypoint, at rest.
    let last = out.states.last().unwrap();
    let vp = validate_path(&b.path, None).unwrap();
    let steps: Vec<_> = vp.steps().collect();
    let end = vp.waypoint(steps.last().unwrap(), 1).unwrap();
    for j in 0..5 {
        assert!((last.p[1][j] - end[j]).abs() < 1e-9);
        assert_eq!(last.v[1][j], 0.0);
    }
    assert_limits(&r, &out.states);
    let dev = corridor_deviation(&r, &b.path, &r.start, &out.states);
    assert!(dev > 1e-6 && dev <= delta + 1e-9, "deviation {dev}");
    assert_eq!(replay_collisions(&r, &b.path, &out), None);
}

#[test]
fn hold_brakes_along_the_path_and_resume_finishes_it() {
    let r = rig();
    let mut core = core(&r, KinematicPlantConfig::default());
    let b = handoff_path(&r, 2);
    core.offer(b.program(&r, &r.start), &r.start).unwrap();
    let mut predicted = None;
    let out = run(&mut core, 12_000, |k, c| {
        if k == 900 {
            predicted = Some(c.executor().rest_point());
            c.command(CommandKind::Hold, 77, "");
        }
        if k == 2500 {
            assert_eq!(c.mode(), OperatingState::Holding);
            assert!(c.at_rest());
            let rest = c.executor().setpoint().p;
            let want = predicted.unwrap();
            for a in 0..2 {
                for j in 0..5 {
                    assert!(
                        (rest[a][j] - want[a][j]).abs() < 1e-9,
                        "rest {rest:?} vs predicted {want:?}"
                    );
                }
            }
            c.command(CommandKind::Resume, 78, "");
        }
    });
    let k = kinds(&out);
    let held = out
        .events
        .iter()
        .find(|e| e.kind == EventKind::Held)
        .unwrap();
    assert_eq!(held.request_id, 77, "the hold is acknowledged at rest");
    assert!(k.contains(&EventKind::HoldStarted) && k.contains(&EventKind::Resumed));
    assert!(k.contains(&EventKind::PathFinished));
    assert_limits(&r, &out.states);
    assert!(
        corridor_deviation(&r, &b.path, &r.start, &out.states)
            <= r.robot.setup.corridor.delta + 1e-9
    );
    assert_eq!(replay_collisions(&r, &b.path, &out), None);
}

#[test]
fn estop_brakes_in_the_corridor_latches_and_needs_clear_then_enable() {
    let r = rig();
    let mut core = core(&r, KinematicPlantConfig::default());
    let b = handoff_path(&r, 3);
    core.offer(b.program(&r, &r.start), &r.start).unwrap();
    let out = run(&mut core, 3000, |k, c| {
        if k == 800 {
            c.command(CommandKind::EStop, 5, "");
        }
        if k == 2000 {
            c.command(CommandKind::Enable, 6, "");
            c.command(CommandKind::Resume, 7, "");
        }
    });
    let k = kinds(&out);
    assert!(k.contains(&EventKind::EStop) && k.contains(&EventKind::Held));
    assert_eq!(
        k.iter()
            .filter(|e| **e == EventKind::CommandRejected)
            .count(),
        2
    );
    assert!(!k.contains(&EventKind::PathFinished));
    assert_eq!(core.mode(), OperatingState::EStopped);
    assert!(!core.executor().has_path(), "the path is abandoned");
    assert!(
        corridor_deviation(&r, &b.path, &r.start, &out.states)
            <= r.robot.setup.corridor.delta + 1e-9
    );
    assert_limits(&r, &out.states);
    core.command(CommandKind::ClearFault, 8, "");
    core.command(CommandKind::Enable, 9, "");
    assert_eq!(core.mode(), OperatingState::Enabled);
}

#[test]
fn bad_paths_are_rejected_with_a_reason_and_the_arms_keep_still() {
    let r = rig();
    let limits = joint_limits(&r.robot.setup);
    let ctx = AcceptContext {
        robot_hash: r.robot.hash(),
        run_id: 42,
        limits: RobotLimits {
            min: [limits[0].min, limits[1].min],
            max: [limits[0].max, limits[1].max],
        },
    };
    let mut good = handoff_path(&r, 4).path;
    good.robot_hash = ctx.robot_hash;
    good.controller_run_id = 42;
    assert!(check_identity(&good, &ctx).is_ok());
    let mut p = good;
    p.robot_hash ^= 1;
    assert!(matches!(
        check_identity(&p, &ctx),
        Err(Rejection::HashMismatch { .. })
    ));
    let mut p = good;
    p.controller_run_id = 41;
    assert!(matches!(
        check_identity(&p, &ctx),
        Err(Rejection::ForeignRun { .. })
    ));
    let mut p = good;
    p.n_waypoints = 4_000_000_000;
    assert!(matches!(
        check_identity(&p, &ctx),
        Err(Rejection::Invalid(_))
    ));
    let mut p = good;
    p.waypoints[1][1] = 9.0;
    assert!(matches!(
        check_identity(&p, &ctx),
        Err(Rejection::Invalid(shm_types::ShmError::JointLimit { .. }))
    ));
    // A start away from the arms.
    let mut p = good;
    p.waypoints[0][0] += 0.01;
    let vp = validate_path(&p, None).unwrap();
    assert!(matches!(
        check_continuity(&vp, &r.start),
        Err(Rejection::StartMismatch { step: 0, .. })
    ));
    // A corridor through the needle arm's shaft.
    let bad = single_move(
        5,
        ArmMask::GRIPPER,
        &[r.start[1].to_vec(), r.start[0].to_vec()],
    );
    let vp = validate_path(&bad.path, None).unwrap();
    let placement = sim_bridge::needle::NeedleModel::new(&r.robot.setup.needle).initial_placement();
    match check_corridor(&vp, &r.world, &r.start, placement) {
        Err(Rejection::Collision { pair, .. }) => assert!(pair.contains("hits"), "{pair}"),
        other => panic!("{other:?}"),
    }
    // A move that opens the holder's jaw: the needle would fall.
    let holder = placement.holder;
    let mut open = r.start[holder.index()].to_vec();
    open[shm_types::JAW] = r.robot.setup.jaw.open;
    let mask = match holder {
        sim_bridge::ArmId::Needle => ArmMask::NEEDLE,
        sim_bridge::ArmId::Gripper => ArmMask::GRIPPER,
    };
    let drop = single_move(8, mask, &[r.start[holder.index()].to_vec(), open]);
    let vp = validate_path(&drop.path, None).unwrap();
    match check_corridor(&vp, &r.world, &r.start, placement) {
        Err(e @ Rejection::DropsNeedle { step: 0, .. }) => {
            assert_eq!(e.code(), 207);
            let mut t = shm_types::Text::<96>::default();
            e.write_detail(&mut t);
            let text = t.as_str().unwrap_or_default();
            assert!(text.contains("drops the needle"), "{text}");
        }
        other => panic!("{other:?}"),
    }
    // While busy, a second path is refused and the first goes on.
    let mut core = core(&r, KinematicPlantConfig::default());
    core.offer(handoff_path(&r, 6).program(&r, &r.start), &r.start)
        .unwrap();
    core.step(DT, 0, 0);
    let before = *core.executor().setpoint();
    let refused = core.offer(handoff_path(&r, 7).program(&r, &r.start), &r.start);
    assert!(matches!(refused, Err((_, Rejection::Busy(_)))));
    core.step(DT, 1, 1_000_000);
    assert_ne!(
        before.p,
        core.executor().setpoint().p,
        "the first path goes on"
    );
    // Every rejection has a code and says its name.
    let mut t = shm_types::Text::<96>::default();
    Rejection::Pending.write_detail(&mut t);
    assert!(t.display().starts_with("Pending"));
}

#[test]
fn the_same_path_and_noise_seed_give_byte_identical_setpoints() {
    let r = rig();
    let cfg = KinematicPlantConfig {
        lag_s: 0.005,
        noise_std: [1e-5; 5],
        noise_seed: 11,
    };
    let go = || {
        let mut c = core(&r, cfg);
        c.offer(handoff_path(&r, 8).program(&r, &r.start), &r.start)
            .unwrap();
        let out = run(&mut c, 4000, |_, _| {});
        let bytes: Vec<u64> = out
            .states
            .iter()
            .flat_map(|s| {
                s.p.iter()
                    .chain(&s.v)
                    .chain(&s.a)
                    .flatten()
                    .map(|x| x.to_bits())
                    .collect::<Vec<_>>()
            })
            .collect();
        (bytes, c.measured().p)
    };
    let (a, ma) = go();
    let (b, mb) = go();
    assert_eq!(a, b);
    assert_eq!(ma, mb, "measured with the same noise seed");
}

#[test]
fn a_stuck_joint_faults_on_tracking_and_brakes() {
    let r = rig();
    let mut core = core(&r, KinematicPlantConfig::default());
    core.offer(handoff_path(&r, 9).program(&r, &r.start), &r.start)
        .unwrap();
    core.plant_mut()
        .inject(sim_bridge::plant::PlantFault::StuckJoint {
            arm: ArmId::Gripper,
            joint: 0,
        });
    let out = run(&mut core, 3000, |_, _| {});
    let fault = out
        .events
        .iter()
        .find(|e| e.kind == EventKind::Fault)
        .expect("a fault");
    assert_eq!(fault.reason, controller::core::fault_code::TRACKING);
    assert!(
        fault.detail.display().contains("tracking error"),
        "{}",
        fault.detail.display()
    );
    assert_eq!(core.mode(), OperatingState::Fault);
    assert!(kinds(&out).contains(&EventKind::Held));
    assert_limits(&r, &out.states);
}

#[test]
fn an_estop_anywhere_on_the_first_move_rests_within_one_and_a_half_seconds_where_predicted() {
    // The first move blends one corner; an e-stop at any tick of it (every 37th) brakes
    // along the path (a 1-D stop on a line piece, deferred through the corner if need be),
    // rests where `rest_point` said one tick before, and within 1.5 s. Measured: 1.273 s
    // at worst with boosted corners, whose windows are longer and faster to run on
    // through (1.0 s before them; 1.287 s with the first line piece at the reserve;
    // docs/otg.md, "Landing pieces" and gap 1).
    let r = rig();
    let b = handoff_path(&r, 11);
    let first = b.program(&r, &r.start).step_durations[0];
    let mut worst = 0usize;
    for at in (1..(first / DT) as usize).step_by(37) {
        let mut core = core(&r, KinematicPlantConfig::default());
        core.offer(b.program(&r, &r.start), &r.start).unwrap();
        let mut predicted = None;
        let mut stopped = None;
        let out = run(&mut core, at + 1500, |k, c| {
            if k == at {
                predicted = Some(c.executor().rest_point());
                c.command(CommandKind::EStop, 5, "");
            }
            if k > at && stopped.is_none() && c.at_rest() {
                stopped = Some(k - at);
            }
        });
        let took = stopped.unwrap_or_else(|| panic!("e-stop at tick {at} never rests"));
        worst = worst.max(took);
        let rest = out.states.last().unwrap().p;
        let want = predicted.unwrap();
        for a in 0..2 {
            for j in 0..5 {
                assert!(
                    (rest[a][j] - want[a][j]).abs() < 1e-9,
                    "e-stop at tick {at}"
                );
            }
        }
        assert!(
            corridor_deviation(&r, &b.path, &r.start, &out.states)
                <= r.robot.setup.corridor.delta + 1e-9
        );
        assert_limits(&r, &out.states);
    }
    eprintln!("slowest e-stop: {worst} ticks");
    assert!(worst <= 1500, "an e-stop took {worst} ticks to rest");
}

#[test]
fn a_path_of_many_steps_that_take_no_time_reports_every_step_and_its_end() {
    // Sixteen jaw steps to where the jaw already is, without dwell: they all start and end
    // in the first tick, and none of their events is lost.
    let r = rig();
    let mut core = core(&r, KinematicPlantConfig::default());
    let jaw = r.start[1][shm_types::JAW];
    let mut b = shm_types::PathBuilder::new(12, 112, "free_handoff");
    for _ in 0..shm_types::MAX_STEPS {
        b.jaw(ArmId::Gripper, jaw, 0.0, 0).unwrap();
    }
    let path = TestPath { path: b.build() };
    core.offer(path.program(&r, &r.start), &r.start).unwrap();
    let out = run(&mut core, 3, |_, _| {});
    let k = kinds(&out);
    let count = |kind: EventKind| k.iter().filter(|e| **e == kind).count();
    assert_eq!(
        count(EventKind::StepFinished),
        shm_types::MAX_STEPS,
        "{k:?}"
    );
    assert_eq!(count(EventKind::PathFinished), 1, "{k:?}");
}
