//! The 1 kHz controller of the da Vinci motion stack.
//!
//! - [`otg`]: the jerk-limited online trajectory generator (state-to-state, waypoint
//!   sequences within a corridor, braking along the path).

pub mod accept;
pub mod client;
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
