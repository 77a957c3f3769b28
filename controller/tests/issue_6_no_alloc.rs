//! Zero allocations per tick in the steady state, counted by a global allocator.
//!
//! The counted window covers path acceptance, a move, a jaw step, a hold and resume, an
//! e-stop with its brake, event draining, publishing `ArmState` and `Event` in place over
//! iceoryx2, and the loop's timing histograms. Only this thread's allocations count (other
//! test threads may run).
#![allow(clippy::unwrap_used, clippy::expect_used)]

mod common;

use std::alloc::{GlobalAlloc, Layout, System};
use std::cell::Cell;

use common::*;
use shm_types::{ArmState, CommandKind, Event, EventKind, Instance, Transport, TransportOptions};
use sim_bridge::plant::KinematicPlantConfig;

struct Counting;

thread_local! {
    static COUNTING: Cell<bool> = const { Cell::new(false) };
    /// Allocations, frees and reallocations of this thread inside its windows. Per thread:
    /// a global counter also counted the other test's window when both ran at once (seen
    /// failing once in a full `cargo test`).
    static ALLOCS: Cell<u64> = const { Cell::new(0) };
    /// Allocations (not frees) inside the window, to pin iceoryx2's per-loan allocation.
    static ALLOCS_ONLY: Cell<u64> = const { Cell::new(0) };
}

fn bump(c: &'static std::thread::LocalKey<Cell<u64>>) {
    let _ = c.try_with(|c| c.set(c.get() + 1));
}

fn get(c: &'static std::thread::LocalKey<Cell<u64>>) -> u64 {
    c.with(|c| c.get())
}

// SAFETY: delegates to the system allocator; only counts.
unsafe impl GlobalAlloc for Counting {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        if COUNTING.try_with(|c| c.get()).unwrap_or(false) {
            bump(&ALLOCS);
            bump(&ALLOCS_ONLY);
        }
        unsafe { System.alloc(layout) }
    }
    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
        if COUNTING.try_with(|c| c.get()).unwrap_or(false) {
            bump(&ALLOCS);
        }
        unsafe { System.dealloc(ptr, layout) }
    }
    unsafe fn realloc(&self, ptr: *mut u8, layout: Layout, new: usize) -> *mut u8 {
        if COUNTING.try_with(|c| c.get()).unwrap_or(false) {
            bump(&ALLOCS);
        }
        unsafe { System.realloc(ptr, layout, new) }
    }
}

#[global_allocator]
static GLOBAL: Counting = Counting;

fn counted<R>(f: impl FnOnce() -> R) -> (R, u64) {
    let before = get(&ALLOCS);
    COUNTING.with(|c| c.set(true));
    let r = f();
    COUNTING.with(|c| c.set(false));
    (r, get(&ALLOCS) - before)
}

#[test]
fn the_control_tick_allocates_nothing() {
    let r = rig();
    let mut core = core(
        &r,
        KinematicPlantConfig {
            lag_s: 0.002,
            noise_std: [1e-6; 5],
            noise_seed: 3,
        },
    );
    let instance = Instance::new(&format!("noalloc-{}", std::process::id())).unwrap();
    let t = Transport::open(&instance, "noalloc", TransportOptions::default()).unwrap();
    let mut state = t.publisher::<ArmState>().unwrap();
    let mut events = t.publisher::<Event>().unwrap();
    let sub = t.subscriber::<Event>(256).unwrap();
    let (mut rec, _collector) = controller::timing::channel(1_000_000, 1000);
    // Everything the tick uses is built before the window: the program boxes too.
    let first = handoff_path(&r, 1).program(&r, &r.start);
    let mut seen = Vec::with_capacity(1024);
    let published = Cell::new(0u64);
    let publish_allocs = Cell::new(0u64);
    let mut tick = |core: &mut controller::core::ControllerCore, k: u64| {
        core.step(1e-3, k, k * 1_000_000);
        let sp = *core.executor().setpoint();
        let before = get(&ALLOCS_ONLY);
        let (a_before, _) = (get(&ALLOCS), ());
        state
            .publish_with(|s| {
                s.tick = k;
                s.arms[0].setpoint_p = sp.p[0];
                s.arms[1].setpoint_p = sp.p[1];
            })
            .unwrap();
        published.set(published.get() + 1);
        core.events().drain(|e| {
            events
                .publish_with(|m| {
                    m.kind = e.kind.tag();
                    m.detail = e.detail;
                    m.arm = e.arm;
                })
                .unwrap();
            published.set(published.get() + 1);
        });
        // Take the publishing's own (alloc + free) pairs out of the tick's count.
        publish_allocs.set(publish_allocs.get() + get(&ALLOCS_ONLY) - before);
        let pub_ops = get(&ALLOCS) - a_before;
        ALLOCS.with(|c| c.set(c.get() - pub_ops));
        rec.record(k * 1_000_000, 20_000, 1_000, 0);
    };
    // Warm-up outside the window (first connections, lazy statics): a state and an event.
    core.command(CommandKind::Hold, 0, "");
    tick(&mut core, 0);
    let ((), n) = counted(|| {
        published.set(0);
        publish_allocs.set(0);
        core.offer(first, &r.start).unwrap();
        for k in 1..3000 {
            if k == 600 {
                core.command(CommandKind::Hold, 1, "");
            }
            if k == 1600 {
                core.command(CommandKind::Resume, 2, "");
            }
            tick(&mut core, k);
        }
        // Past the jaw steps by now; e-stop mid-retract or at the end.
        for k in 3000..9500 {
            if k == 7300 {
                core.command(CommandKind::EStop, 3, "");
            }
            tick(&mut core, k);
        }
    });
    while let Some(e) = sub.receive_copy().unwrap() {
        seen.push(shm_types::validate_event(&e).unwrap().kind);
    }
    assert_eq!(
        n, 0,
        "allocations inside the control ticks (publishing excluded)"
    );
    let (published, publish_allocs) = (published.get(), publish_allocs.get());
    assert!(published > 9000);
    assert_eq!(
        publish_allocs, published,
        "iceoryx2: one allocation per loaned sample"
    );
    for k in [
        EventKind::PathAccepted,
        EventKind::Held,
        EventKind::Resumed,
        EventKind::JawClosed,
        EventKind::EStop,
    ] {
        assert!(seen.contains(&k), "{k:?} not in {seen:?}");
    }
}

#[test]
fn the_counter_counts() {
    let ((), n) = counted(|| {
        let v: Vec<u8> = Vec::with_capacity(10);
        drop(v);
    });
    assert!(n >= 1, "the counting allocator must see a Vec");
}
