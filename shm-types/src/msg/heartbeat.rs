//! `Heartbeat`: each daemon says it is alive, at about 20 Hz.

use iceoryx2::prelude::ZeroCopySend;

use crate::check::wire_enum;
use crate::error::Result;
use crate::field::Field;
use crate::header::Header;
use crate::msg::{Qos, message};

/// The heartbeat rate daemons aim for.
pub const HEARTBEAT_HZ: u32 = 20;

wire_enum! {
    /// Which daemon sends.
    Role {
        /// The planner daemon.
        Planner = 1,
        /// The controller daemon.
        Controller = 2,
        /// A replay of a recording.
        Replay = 3,
    }
}

/// One heartbeat.
#[repr(C)]
#[derive(Debug, Clone, Copy, ZeroCopySend)]
#[type_name("davinci.Heartbeat.v1")]
pub struct Heartbeat {
    /// Sender header.
    pub header: Header,
    /// Time since the sender started, in ns.
    pub uptime_ns: u64,
    /// The sender's robot-description hash.
    pub robot_hash: u64,
    /// The controller's latest tick, or the planner's requests served.
    pub progress: u64,
    /// A [`Role`] tag.
    pub role: u32,
    /// The sender's process id.
    pub pid: u32,
}

message!(
    Heartbeat,
    "heartbeat",
    Qos {
        history: 1,
        max_subscriber_buffer: 16,
        max_borrowed: 2,
        max_publishers: 4,
        max_subscribers: 8,
        max_nodes: 24,
    }
);

/// Validates a heartbeat: the role tag.
pub fn validate_heartbeat(m: &Heartbeat) -> Result<Role> {
    Role::from_tag(Field::new("role"), m.role)
}
