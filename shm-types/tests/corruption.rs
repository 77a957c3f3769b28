//! Random corruption of valid payloads never panics a validator.
//!
//! Every payload is plain integers and floats, so any byte pattern is a valid value of the
//! Rust type; the validators must turn every one of them into Ok or a typed error.
#![allow(clippy::unwrap_used, clippy::expect_used)]

mod common;

use common::*;
use proptest::prelude::*;
use shm_types::*;

/// Overwrites `n` random bytes of `msg` with random values.
fn corrupt<T: Message>(mut msg: T, edits: &[(usize, u8)]) -> T {
    let size = core::mem::size_of::<T>();
    // SAFETY: `Message` types are plain data for which every byte pattern is valid, and the
    // slice covers exactly the value's bytes.
    let bytes = unsafe { core::slice::from_raw_parts_mut((&mut msg as *mut T).cast::<u8>(), size) };
    for &(pos, val) in edits {
        bytes[pos % size] = val;
    }
    msg
}

/// Writes a hostile 32-bit value into a random aligned word.
fn corrupt_word<T: Message>(mut msg: T, word: usize, val: u32) -> T {
    let words = core::mem::size_of::<T>() / 4;
    // SAFETY: as above; u32 words are 4-aligned inside the 8-aligned payload.
    let w = unsafe { core::slice::from_raw_parts_mut((&mut msg as *mut T).cast::<u32>(), words) };
    w[word % words] = val;
    msg
}

fn edits() -> impl Strategy<Value = Vec<(usize, u8)>> {
    prop::collection::vec((any::<usize>(), any::<u8>()), 1..64)
}

fn hostile() -> impl Strategy<Value = u32> {
    prop_oneof![
        Just(0),
        Just(1),
        Just(2),
        Just(u32::MAX),
        Just(4_000_000_000),
        Just(0x7ff8_0000),
        any::<u32>()
    ]
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 2000, ..ProptestConfig::default() })]

    #[test]
    fn validators_never_panic_on_random_bytes(e in edits()) {
        let l = limits();
        let _ = validate_path(&corrupt(path(), &e), Some(&l));
        let _ = validate_path(&corrupt(path(), &e), None);
        let _ = validate_plan_request(&corrupt(plan_request(), &e), Some(&l));
        let _ = validate_plan_result(&corrupt(plan_result(), &e));
        let _ = validate_arm_state(&corrupt(arm_state(), &e), Some(&l));
        let _ = validate_event(&corrupt(event(), &e));
        let _ = validate_loop_stats(&corrupt(loop_stats(), &e));
        let _ = validate_command(&corrupt(command(), &e));
        let _ = validate_heartbeat(&corrupt(heartbeat(), &e));
    }

    #[test]
    fn validators_never_panic_on_hostile_words(word in any::<usize>(), val in hostile()) {
        let l = limits();
        if let Ok(v) = validate_path(&corrupt_word(path(), word, val), Some(&l)) {
            // Whatever passed must be safely indexable.
            for s in v.steps() {
                let mut i = 0;
                while let Some(w) = v.waypoint(&s, i) { prop_assert!(w.iter().all(|x| x.is_finite())); i += 1; }
            }
        }
        let _ = validate_plan_request(&corrupt_word(plan_request(), word, val), Some(&l));
        let _ = validate_arm_state(&corrupt_word(arm_state(), word, val), Some(&l));
        let _ = validate_event(&corrupt_word(event(), word, val));
        let _ = validate_command(&corrupt_word(command(), word, val));
        if let Err(err) = validate_path(&corrupt_word(path(), word, val), None) {
            // Errors display without panicking and name a field.
            prop_assert!(err.field().is_some());
            let _ = err.to_string();
        }
    }
}
