//! Zero allocation: a counting global allocator around fresh calculations (including a
//! brake pre-phase and multi-joint synchronization) and per-cycle online updates.
//! A second window covers a waypoint-sequence plan, its evaluation and a path brake.
#![allow(clippy::unwrap_used)]

use std::alloc::{GlobalAlloc, Layout, System};
use std::cell::Cell;
use std::sync::atomic::{AtomicUsize, Ordering};

use controller::otg::{
    Input, KinState, MAX_DOFS, Otg, Output, PathTimer, Trajectory, WaypointInput,
    WaypointTrajectory, calculate,
};

struct Counting;
thread_local! {
    /// The window is open on this thread. Per thread, so that the test harness's own
    /// allocations on other threads (reporting a finished test) are not counted.
    static ACTIVE: Cell<bool> = const { Cell::new(false) };
}

fn active() -> bool {
    ACTIVE.with(Cell::get)
}

fn set_active(on: bool) {
    ACTIVE.with(|a| a.set(on));
}
static COUNT: AtomicUsize = AtomicUsize::new(0);
/// The counter is global: the tests of this file take turns.
static SERIAL: std::sync::Mutex<()> = std::sync::Mutex::new(());

// SAFETY: forwards to the system allocator; only counts.
unsafe impl GlobalAlloc for Counting {
    unsafe fn alloc(&self, l: Layout) -> *mut u8 {
        if active() {
            COUNT.fetch_add(1, Ordering::Relaxed);
        }
        // SAFETY: same contract as the caller's.
        unsafe { System.alloc(l) }
    }
    unsafe fn dealloc(&self, p: *mut u8, l: Layout) {
        // SAFETY: same contract as the caller's.
        unsafe { System.dealloc(p, l) }
    }
    unsafe fn realloc(&self, p: *mut u8, l: Layout, n: usize) -> *mut u8 {
        if active() {
            COUNT.fetch_add(1, Ordering::Relaxed);
        }
        // SAFETY: same contract as the caller's.
        unsafe { System.realloc(p, l, n) }
    }
}

#[global_allocator]
static A: Counting = Counting;

fn input(dofs: usize, seed: f64) -> Input {
    let mut i = Input {
        dofs,
        ..Input::default()
    };
    for k in 0..dofs {
        let x = seed + k as f64;
        i.current.position[k] = (x * 0.7).sin();
        i.current.velocity[k] = 0.3 * (x * 1.3).cos();
        i.current.acceleration[k] = 0.5 * (x * 2.1).sin();
        i.target.position[k] = (x * 0.4).cos() * 2.0;
        i.target.velocity[k] = 0.2 * (x * 0.9).sin();
        i.target.acceleration[k] = 0.1 * (x * 1.7).cos();
        i.limits.max_velocity[k] = 1.0 + 0.1 * k as f64;
        i.limits.max_acceleration[k] = 2.0;
        i.limits.max_jerk[k] = 20.0;
    }
    // One joint beyond its limits: exercises the brake pre-phase.
    i.current.velocity[0] = 1.8;
    i
}

/// Fixture case 1026: its second joint can only take the synchronized duration with a
/// free-reversal profile, so the window covers that solver too.
fn reversal_case() -> Input {
    let mut i = Input {
        dofs: 2,
        ..Input::default()
    };
    let rows: [[f64; 9]; 2] = [
        [
            0.44914466761897964,
            1.3259876742576173,
            -5.674414740278266,
            1.1872687644822295,
            1.8574751379366714,
            8.210037118881878,
            2.414487579759307,
            9.145606954368656,
            660.6453684035564,
        ],
        [
            -3.034109821798885,
            1.590719215544131,
            -4.712381011400204,
            -2.88797483108487,
            -0.9170241027979098,
            0.0,
            2.9881466296265264,
            29.310376870157125,
            110.01634492551217,
        ],
    ];
    for (k, r) in rows.iter().enumerate() {
        i.current.position[k] = r[0];
        i.current.velocity[k] = r[1];
        i.current.acceleration[k] = r[2];
        i.target.position[k] = r[3];
        i.target.velocity[k] = r[4];
        i.target.acceleration[k] = r[5];
        i.limits.max_velocity[k] = r[6];
        i.limits.max_acceleration[k] = r[7];
        i.limits.max_jerk[k] = r[8];
    }
    i
}

#[test]
fn calculations_and_cycles_do_not_allocate() {
    let _turn = SERIAL.lock().unwrap_or_else(|e| e.into_inner());
    let mut inputs: Vec<Input> = (0..50)
        .map(|s| input(1 + s % 10, s as f64 * 0.37))
        .collect();
    inputs.push(reversal_case());
    let mut traj = Trajectory::default();
    let mut otg = Otg::new(0.001);
    let mut out = Output::default();
    COUNT.store(0, Ordering::SeqCst);
    set_active(true);
    let mut ok = 0;
    for inp in &inputs {
        ok += usize::from(calculate(inp, &mut traj).is_ok());
        let mut i = *inp;
        for _ in 0..200 {
            let _ = otg.update(&i, &mut out);
            out.pass_to_input(&mut i);
        }
    }
    set_active(false);
    assert_eq!(ok, inputs.len());
    assert_eq!(
        COUNT.load(Ordering::SeqCst),
        0,
        "allocations inside the window"
    );
}

#[test]
fn a_waypoint_plan_its_evaluation_and_a_path_brake_do_not_allocate() {
    let _turn = SERIAL.lock().unwrap_or_else(|e| e.into_inner());
    let mut inp = WaypointInput {
        dofs: 5,
        count: 40,
        delta: 0.002,
        ..WaypointInput::default()
    };
    inp.weights[..5].copy_from_slice(&[1.0, 1.0, 1.0, 2.0, 0.1]);
    for k in 0..5 {
        inp.limits.max_velocity[k] = [0.8, 0.8, 1.5, 0.1, 2.0][k];
        inp.limits.max_acceleration[k] = [1.5, 1.5, 3.0, 0.2, 8.0][k];
        inp.limits.max_jerk[k] = [10.0, 10.0, 20.0, 2.0, 50.0][k];
    }
    for i in 0..40 {
        let x = i as f64;
        for k in 0..5 {
            inp.waypoints[i][k] =
                0.1 * x * (k as f64 * 0.3 + 0.2) + 0.08 * (x * 1.7 + k as f64).sin();
        }
        inp.waypoints[i][3] *= 0.1;
    }
    let mut traj = Box::<WaypointTrajectory>::default();
    let mut rest = [0.0; MAX_DOFS];
    let mut st = KinState::default();
    COUNT.store(0, Ordering::SeqCst);
    set_active(true);
    let planned = WaypointTrajectory::plan(&inp, &mut traj).is_ok();
    let mut timer = PathTimer::new(&traj);
    for i in 0..3000 {
        st = timer.advance(&traj, 0.001);
        timer.rest_point(&traj, &mut rest);
        traj.at_time(i as f64 * 0.002, &mut st);
        if i == 1500 {
            timer.brake(&traj);
        }
    }
    timer.resume(&traj);
    for _ in 0..2000 {
        st = timer.advance(&traj, 0.001);
    }
    set_active(false);
    assert!(planned && traj.duration() > 1.0);
    assert!(st.position[0].is_finite() && rest[0].is_finite());
    assert_eq!(
        COUNT.load(Ordering::SeqCst),
        0,
        "allocations inside the window"
    );
}
