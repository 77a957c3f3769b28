//! The soak's building blocks: the continuous checks and the resource probes, kept apart
//! from the `soak` binary's orchestration so that they can be unit-tested.
//!
//! - [`seq`]: `seq` order per `run_id` on one stream (gaps, reorderings, restarts).
//! - [`limits`]: position, velocity and acceleration limits at every received `ArmState`,
//!   and continuity between consecutive states of one controller run.
//! - [`resources`]: resident memory and file descriptors of a process, the instance's shared
//!   memory files, and a baseline-and-growth tracker.
//! - [`load`]: one busy, lowest-priority thread per core.
//! - [`steal`]: hypervisor steal time on the control loop's CPU.
//! - [`verdict`]: named pass/fail checks and their JSON.

pub mod limits;
pub mod load;
pub mod resources;
pub mod seq;
pub mod steal;
pub mod verdict;
