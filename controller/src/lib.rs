//! The 1 kHz controller of the da Vinci motion stack.
//!
//! It turns each accepted `Path` into timed, jerk-limited setpoints, executes explicit jaw
//! steps, drives the in-process kinematic plant, and publishes `ArmState` every tick and
//! `Event`s on change.
//!
//! # Modules
//! - [`otg`]: our jerk-limited online trajectory generator (state-to-state, time-synchronized,
//!   with blocked intervals and a brake pre-phase).
//! - [`motion`]: straight joint-space lines on one jerk-limited profile; braking along them.
//! - [`executor`]: a path's steps as setpoints: moves, jaw steps with dwell, hold, resume.
//! - [`machine`]: the operating-state machine (disabled, enabled, busy, holding, fault,
//!   e-stopped) and which commands each state refuses.
//! - [`accept`]: the acceptance checks and the typed [`accept::Rejection`] reasons.
//! - [`core`]: one tick without transport: `read → update → write`, limit and tracking
//!   checks, events. The in-process tests drive it.
//! - [`daemon`]: the loop on absolute deadlines and its threads ([`prepare`], [`telemetry`],
//!   [`supervisor`], [`watchdog`]), [`ticker`], [`timing`], [`rt`].
//! - [`client`]: operator commands to a running controller.
//!
//! # Real time
//! The tick allocates nothing, takes no lock, does no I/O and never logs. Everything it
//! shares with other threads goes through atomics and bounded lock-free channels of
//! preallocated boxes. `tests/issue_6_no_alloc.rs` counts allocations over ticks that
//! accept a path, run a jaw step, hold, resume and e-stop: zero, apart from iceoryx2 0.10's
//! own one `Rc` per loaned sample (upstream, pinned by the same test).

pub mod accept;
pub mod client;
pub mod config;
pub mod core;
pub mod daemon;
pub mod error;
pub mod executor;
pub mod machine;
pub mod motion;
pub mod otg;
pub mod prepare;
pub mod rt;
pub mod supervisor;
pub mod telemetry;
pub mod ticker;
pub mod timing;
pub mod watchdog;
