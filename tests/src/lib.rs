//! Multi-process tests, the latency harness and the soak of the da Vinci motion stack.
//!
//! - [`floor`]: the raw iceoryx2 and bare-loop floors of the latency harness.
//! - [`stack`]: start and stop a daemon pair on its own instance.
//! - [`soak`]: the soak's checks and resource probes.

pub mod floor;
pub mod report;
pub mod soak;
pub mod stack;
