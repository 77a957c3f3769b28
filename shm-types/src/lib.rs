//! The wire contract of the da Vinci motion stack.
//!
//! Every message the planner, the controller, the clients and the tests exchange over
//! iceoryx2 is defined here, with its validation and its service QoS.
//!
//! # The rules every payload follows
//! - `#[repr(C)]`, `#[derive(ZeroCopySend)]`, fixed capacity, no heap.
//! - No Rust `enum`, `bool` or `char` fields: an invalid bit pattern in one of those is
//!   undefined behaviour before any validator runs. Tags are `u32` (or `u8`) and the
//!   `validate_*` functions convert them into Rust enums.
//! - A [`Header`] first: `run_id` (a nonce drawn at the sender's start-up) and a per-sender
//!   `seq`, so receivers detect restarts and gaps ([`SeqTracker`]).
//! - A versioned type name (`davinci.Path.v1`). iceoryx2 compares only the name, size and
//!   alignment, so the layout test pins every field offset: change the layout, bump the
//!   version.
//!
//! # Modules
//! - [`msg`]: the payloads ([`PlanRequest`], [`PlanResult`], [`Path`], [`ArmState`],
//!   [`Event`], [`LoopStats`], [`Command`], [`Heartbeat`]) and their validators.
//! - [`transport`]: node, service, publisher and subscriber creation with one QoS.
//! - [`instance`]: the instance name (`davinci`, `--instance`, `DAVINCI_INSTANCE`) that
//!   prefixes every service.
//! - [`shutdown`]: the SIGINT/SIGTERM flag the daemons poll.
//!
//! # Validation
//! Receivers copy a message out of shared memory and validate the copy. Validators are pure,
//! allocation-free functions that return an [`ShmError`] naming the field
//! (`steps[2].waypoints[17][3]`), so the controller can reject a path inside its 1 kHz loop.

mod check;
pub mod error;
pub mod field;
pub mod header;
pub mod ids;
pub mod instance;
pub mod msg;
pub mod shutdown;
pub mod transport;

#[cfg(feature = "cli")]
pub mod cli;

pub use error::{Result, ShmError};
pub use field::{Field, Text};
pub use header::{Header, SeqStatus, SeqTracker, Stamper, monotonic_ns, new_run_id};
pub use ids::{ArmId, ArmJoints, ArmMask, JAW, JOINTS_PER_ARM, MAX_COMPOSITE, N_ARMS, RobotLimits};
pub use instance::Instance;
pub use msg::arm_state::{
    ArmState, ArmTickState, NeedleHolder, OperatingState, validate_arm_state,
};
pub use msg::command::{Command, CommandKind, validate_command};
pub use msg::event::{Event, EventKind, NO_ARM, validate_event};
pub use msg::heartbeat::{Heartbeat, Role, validate_heartbeat};
pub use msg::loop_stats::{LoopStats, Percentiles, validate_loop_stats};
pub use msg::path::{
    MAX_STEPS, MAX_WAYPOINTS, Path, PathBuilder, Step, StepKind, ValidPath, ValidStep,
    validate_path,
};
pub use msg::plan_request::{Budget, PlanRequest, PlanTask, TaskKind, validate_plan_request};
pub use msg::plan_result::{
    FailReason, PlanResult, PlanStats, PlanStatus, TerminatedBy, validate_plan_result,
};
pub use msg::{Message, Qos, zeroed};
pub use transport::{Publisher, Subscriber, Transport, TransportOptions};
