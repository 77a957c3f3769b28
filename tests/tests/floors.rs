//! The harness floors measure what they claim: every ping-pong leg and every tick is
//! recorded, on the shared monotonic clock. (No timing bounds: this machine is shared.)
#![allow(clippy::unwrap_used)]

use std::time::Duration;

use tests::floor::{bare_loop, raw_pingpong};
use tests::stack::unique_instance;

#[test]
fn raw_pingpong_records_both_legs() {
    let h = raw_pingpong(&unique_instance("floor"), 656, 500, None, false).unwrap();
    assert_eq!(h.len(), 1000);
    assert!(h.min() > 0);
}

#[test]
fn bare_loop_records_every_tick_it_runs() {
    let h = bare_loop(Duration::from_millis(1), 100, None, false).unwrap();
    assert!(!h.is_empty() && h.len() <= 100, "{}", h.len());
}
