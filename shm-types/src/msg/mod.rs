//! The payloads, one module each, and the [`Message`] trait that ties a payload to its
//! service and QoS.

pub mod arm_state;
pub mod command;
pub mod event;
pub mod heartbeat;
pub mod loop_stats;
pub mod path;
pub mod plan_request;
pub mod plan_result;

use core::fmt::Debug;

use iceoryx2::prelude::ZeroCopySend;

use crate::header::Header;

/// The publish-subscribe quality of service of one message type, shared by every process
/// so that `open_or_create` never meets a service created with smaller limits (iceoryx2
/// notes, P2).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Qos {
    /// Samples a late-joining subscriber receives on connect.
    pub history: usize,
    /// The largest buffer a subscriber may ask for.
    pub max_subscriber_buffer: usize,
    /// Samples a subscriber may hold at once.
    pub max_borrowed: usize,
    /// Publishers allowed at once.
    pub max_publishers: usize,
    /// Subscribers allowed at once.
    pub max_subscribers: usize,
    /// Nodes allowed to open the service at once.
    pub max_nodes: usize,
}

impl Qos {
    /// Bytes of shared memory one publisher of a `payload`-byte message pre-allocates.
    ///
    /// The formula follows iceoryx2's static config: every subscriber's buffer and borrowed
    /// samples, the history and the publisher's loans, each sample with its header.
    pub const fn publisher_footprint(&self, payload: usize, loans: usize) -> usize {
        let samples = self.max_subscribers * (self.max_subscriber_buffer + self.max_borrowed)
            + self.history
            + loans;
        samples * (payload + SAMPLE_OVERHEAD) + SEGMENT_OVERHEAD
    }
}

/// iceoryx2's per-sample header and alignment slack, rounded up.
const SAMPLE_OVERHEAD: usize = 128;
/// Management structures of one data segment, rounded up.
const SEGMENT_OVERHEAD: usize = 64 * 1024;

/// A payload that crosses process boundaries.
///
/// # Safety
/// Implementors must be `#[repr(C)]` plain data for which the all-zero bit pattern is a valid
/// value (integers, floats and arrays of them only): the transport initializes loaned
/// samples by zeroing them before the sender fills them in place.
pub unsafe trait Message: ZeroCopySend + Copy + Debug + 'static {
    /// The service name below the instance prefix, for example `"planner/path"`.
    const SERVICE: &'static str;
    /// The QoS every process uses for this service.
    const QOS: Qos;
    /// The header.
    fn header(&self) -> &Header;
    /// The header, to stamp.
    fn header_mut(&mut self) -> &mut Header;
}

/// Implements [`Message`] for a payload whose first field is `header: Header`.
macro_rules! message {
    ($ty:ty, $service:expr, $qos:expr) => {
        // SAFETY: the payload is #[repr(C)] and made of integers, floats and arrays of them,
        // so the all-zero pattern is valid (checked by the layout test).
        unsafe impl $crate::msg::Message for $ty {
            const SERVICE: &'static str = $service;
            const QOS: $crate::msg::Qos = $qos;
            fn header(&self) -> &$crate::header::Header {
                &self.header
            }
            fn header_mut(&mut self) -> &mut $crate::header::Header {
                &mut self.header
            }
        }
    };
}
pub(crate) use message;

/// A zeroed payload: the starting point for building a message on the stack.
pub fn zeroed<T: Message>() -> T {
    // SAFETY: `Message` guarantees that the all-zero bit pattern is a valid `T`.
    unsafe { core::mem::zeroed() }
}
