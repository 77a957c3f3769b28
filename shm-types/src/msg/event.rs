//! `Event`: something changed in the controller, published once when it happens.

use iceoryx2::prelude::ZeroCopySend;

use crate::check::{self, wire_enum};
use crate::error::{Result, ShmError};
use crate::field::{Field, Text};
use crate::header::Header;
use crate::ids::ArmId;
use crate::msg::{Qos, message};

/// `Event::arm` when the event concerns no single arm.
pub const NO_ARM: u32 = u32::MAX;

wire_enum! {
    /// What happened.
    EventKind {
        /// A path passed every check and starts executing.
        PathAccepted = 1,
        /// A path was refused (`reason`, `detail`); the arms hold.
        PathRejected = 2,
        /// A step started.
        StepStarted = 3,
        /// A step finished.
        StepFinished = 4,
        /// A jaw closed on its target (on the needle, for a grasp).
        JawClosed = 5,
        /// A jaw opened to its target.
        JawOpened = 6,
        /// The whole path finished.
        PathFinished = 7,
        /// The arms came to rest after a hold.
        Held = 8,
        /// Execution resumed after a hold.
        Resumed = 9,
        /// A fault stopped the arms (`reason`, `detail`).
        Fault = 10,
        /// An emergency stop.
        EStop = 11,
        /// The needle changed hands.
        NeedleTransferred = 12,
        /// A command was refused in the current state (`detail`).
        CommandRejected = 13,
        /// The arms were enabled.
        Enabled = 14,
        /// The arms were disabled.
        Disabled = 15,
        /// A fault or e-stop was cleared.
        FaultCleared = 16,
        /// The simulated world was reset to a scenario's start.
        Reset = 17,
        /// A hold began braking along the path.
        HoldStarted = 18,
        /// No planner heartbeat for the supervision bound (250 ms): the current path
        /// finishes, then the arms hold.
        PlannerLost = 19,
        /// The planner's heartbeat is back.
        PlannerBack = 20,
        /// The controller is shutting down; the arms brake to rest.
        ShuttingDown = 21,
        /// The handoff success check on the plant's measured state, at the end of a
        /// grasp's dwell: `value` the position error (mm), `limit` the tolerance (mm),
        /// `reason` 1 for success and 0 for failure, the angles in `detail`.
        HandoffChecked = 22,
    }
}

/// One event.
#[repr(C)]
#[derive(Debug, Clone, Copy, ZeroCopySend)]
#[type_name("davinci.Event.v1")]
pub struct Event {
    /// Sender header.
    pub header: Header,
    /// The path concerned (0 if none).
    pub path_id: u64,
    /// The request concerned (0 if none).
    pub request_id: u64,
    /// The controller tick.
    pub tick: u64,
    /// `CLOCK_MONOTONIC` when it happened, in ns.
    pub t_ns: u64,
    /// A value that goes with the reason, e.g. the offending joint value.
    pub value: f64,
    /// The limit it broke, if any.
    pub limit: f64,
    /// An [`EventKind`] tag.
    pub kind: u32,
    /// The step index concerned.
    pub step: u32,
    /// The arm tag concerned, or [`NO_ARM`].
    pub arm: u32,
    /// A reason code: an `ShmError::code` for validation, or a controller reason code.
    pub reason: u32,
    /// Human-readable detail, e.g. `"waypoints[3][1]: 2.1 outside the joint limits"`.
    pub detail: Text<96>,
}

message!(
    Event,
    "controller/event",
    Qos {
        history: 0,
        max_subscriber_buffer: 256,
        max_borrowed: 2,
        max_publishers: 2,
        max_subscribers: 8,
        max_nodes: 24,
    }
);

/// A validated event.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ValidEvent<'a> {
    /// The kind.
    pub kind: EventKind,
    /// The arm, if one.
    pub arm: Option<ArmId>,
    /// The detail text.
    pub detail: &'a str,
}

/// Validates an event: tags, arm, the detail text. `value` and `limit` may be NaN when
/// unused, so they are not checked.
pub fn validate_event(m: &Event) -> Result<ValidEvent<'_>> {
    let kind = EventKind::from_tag(Field::new("kind"), m.kind)?;
    let arm = if m.arm == NO_ARM {
        None
    } else {
        let tag = u8::try_from(m.arm).map_err(|_| ShmError::UnknownArm {
            field: Field::new("arm"),
            value: u64::from(m.arm),
        })?;
        Some(ArmId::from_tag(Field::new("arm"), tag)?)
    };
    let detail = check::text(Field::new("detail"), &m.detail)?;
    Ok(ValidEvent { kind, arm, detail })
}
