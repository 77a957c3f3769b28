//! Zero allocation: a counting global allocator around fresh calculations (including a
//! brake pre-phase and multi-joint synchronization) and per-cycle online updates.
//! (Waypoint sequences and the path brake are not implemented yet: see docs/otg.md.)
#![allow(clippy::unwrap_used)]

use std::alloc::{GlobalAlloc, Layout, System};
use std::sync::atomic::{AtomicBool, AtomicUsize, Ordering};

use controller::otg::{Input, Otg, Output, Trajectory, calculate};

struct Counting;
static ACTIVE: AtomicBool = AtomicBool::new(false);
static COUNT: AtomicUsize = AtomicUsize::new(0);

// SAFETY: forwards to the system allocator; only counts.
unsafe impl GlobalAlloc for Counting {
    unsafe fn alloc(&self, l: Layout) -> *mut u8 {
        if ACTIVE.load(Ordering::Relaxed) {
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
        if ACTIVE.load(Ordering::Relaxed) {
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

#[test]
fn calculations_and_cycles_do_not_allocate() {
    let inputs: Vec<Input> = (0..50)
        .map(|s| input(1 + s % 10, s as f64 * 0.37))
        .collect();
    let mut traj = Trajectory::default();
    let mut otg = Otg::new(0.001);
    let mut out = Output::default();
    COUNT.store(0, Ordering::SeqCst);
    ACTIVE.store(true, Ordering::SeqCst);
    let mut ok = 0;
    for inp in &inputs {
        ok += usize::from(calculate(inp, &mut traj).is_ok());
        let mut i = *inp;
        for _ in 0..200 {
            let _ = otg.update(&i, &mut out);
            out.pass_to_input(&mut i);
        }
    }
    ACTIVE.store(false, Ordering::SeqCst);
    assert_eq!(ok, inputs.len());
    assert_eq!(
        COUNT.load(Ordering::SeqCst),
        0,
        "allocations inside the window"
    );
}
