//! The planner's inner-loop calls allocate nothing: FK, geometry, validity checks (yes/no
//! and report), IK and the handoff check, counted by a global allocator.
#![allow(clippy::unwrap_used, clippy::needless_range_loop)]

use std::alloc::{GlobalAlloc, Layout, System};
use std::cell::Cell;
use std::hint::black_box;
use std::sync::atomic::{AtomicUsize, Ordering};

use nalgebra::Vector3;
use sim_bridge::collision::{AllowedContacts, CheckRequest, HandoffStep, World};
use sim_bridge::handoff::{check_success, grasp_target, handoff_goals};
use sim_bridge::ik::NumericIkOptions;
use sim_bridge::metric::{cartesian_bound, weighted_distance};
use sim_bridge::{ArmId, SceneFile};

struct Counting;

static ALLOCS: AtomicUsize = AtomicUsize::new(0);

thread_local! {
    static COUNTING: Cell<bool> = const { Cell::new(false) };
}

fn note() {
    if COUNTING.try_with(Cell::get).unwrap_or(false) {
        ALLOCS.fetch_add(1, Ordering::SeqCst);
    }
}

// SAFETY: forwards every call to the system allocator unchanged; only counts.
unsafe impl GlobalAlloc for Counting {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        note();
        // SAFETY: same contract as the caller's.
        unsafe { System.alloc(layout) }
    }
    unsafe fn alloc_zeroed(&self, layout: Layout) -> *mut u8 {
        note();
        // SAFETY: same contract as the caller's.
        unsafe { System.alloc_zeroed(layout) }
    }
    unsafe fn realloc(&self, ptr: *mut u8, layout: Layout, new_size: usize) -> *mut u8 {
        note();
        // SAFETY: same contract as the caller's.
        unsafe { System.realloc(ptr, layout, new_size) }
    }
    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
        // SAFETY: same contract as the caller's.
        unsafe { System.dealloc(ptr, layout) }
    }
}

#[global_allocator]
static GLOBAL: Counting = Counting;

fn counted<R>(f: impl FnOnce() -> R) -> (R, usize) {
    ALLOCS.store(0, Ordering::SeqCst);
    COUNTING.with(|c| c.set(true));
    let r = f();
    COUNTING.with(|c| c.set(false));
    (r, ALLOCS.load(Ordering::SeqCst))
}

#[test]
fn hot_path_calls_do_not_allocate() {
    let f = SceneFile::default_scene().unwrap();
    let sc = f.scenario("narrow_gap").unwrap();
    let setup = f.setup(&sc.setup).unwrap();
    let w = World::new(setup, &sc.obstacles);
    let transit = w.transit_request();
    let approach = CheckRequest {
        allowed: AllowedContacts::for_step(HandoffStep::FinalApproach, ArmId::Needle),
        ..transit
    };
    let q = sc.start_joints();
    let placement = w.initial_needle();

    // Sanity: the counter works.
    let (_, n) = counted(|| black_box(vec![1u8; 16]));
    assert_eq!(n, 1);

    let (_, n) = counted(|| {
        let mut acc = 0.0;
        for k in 0..200 {
            let mut qq = q;
            qq[1][0] += k as f64 * 0.01;
            let fr = w.robot.arm(ArmId::Gripper).frames(&qq[1]);
            acc += fr.tool.pos.x;
            let g = w.geometry(&qq, &approach);
            acc += g[1].aabb.min.z;
            acc += f64::from(u8::from(w.is_valid(&qq, &transit)));
            acc += f64::from(u8::from(w.is_valid_geometry(&g, &approach)));
            let rep = w.check(&qq, &approach);
            acc += rep.min_clearance();
            acc += weighted_distance(&setup.corridor.joint_weights, &qq[0], &qq[1]);
        }
        acc += cartesian_bound(setup, ArmId::Gripper, setup.corridor.delta);
        let arm = w.robot.arm(ArmId::Gripper);
        let target = grasp_target(&w.robot, &w.needle, &placement, &sc.static_joints);
        let ik = arm.ik_tool_down(&target.point, &sc.start).unwrap();
        acc += ik[0];
        acc += arm
            .ik_tool_down_all(&target.point, &sc.start, 0.3)
            .unwrap()
            .branches
            .len() as f64;
        acc += arm
            .ik_position(&target.point, &sc.start, &NumericIkOptions::default())
            .unwrap()[1];
        // Error paths too.
        acc += f64::from(u8::from(
            arm.ik_tool_down(&Vector3::new(9.0, 0.0, 0.0), &sc.start)
                .is_err(),
        ));
        let goals = handoff_goals(
            &w.robot,
            &w.needle,
            &placement,
            &sc.static_joints,
            &sc.start,
            0.3,
        )
        .unwrap();
        acc += check_success(
            &w.robot,
            &w.needle,
            &placement,
            &sc.static_joints,
            &goals.grasp,
        )
        .position_error_mm;
        black_box(acc)
    });
    assert_eq!(n, 0, "allocations in the hot path");
}
