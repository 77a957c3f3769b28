//! `Command`: an operator command to the controller.

use iceoryx2::prelude::ZeroCopySend;

use crate::check::{self, wire_enum};
use crate::error::{Result, ShmError};
use crate::field::{Field, Text};
use crate::header::Header;
use crate::ids::ArmMask;
use crate::msg::{Qos, message};

wire_enum! {
    /// The operator commands (dVRK/CRTK vocabulary).
    CommandKind {
        /// Enable the arms (from Disabled).
        Enable = 1,
        /// Disable the arms (from rest).
        Disable = 2,
        /// Brake along the current path and hold.
        Hold = 3,
        /// Continue a held path.
        Resume = 4,
        /// Emergency stop: the fastest stop along the path, then refuse motion.
        EStop = 5,
        /// Clear a fault or e-stop (back to Enabled at rest).
        ClearFault = 6,
        /// Kinematic plant only: place arms and needle at `scenario`'s start.
        Reset = 7,
    }
}

/// One command.
#[repr(C)]
#[derive(Debug, Clone, Copy, ZeroCopySend)]
#[type_name("davinci.Command.v1")]
pub struct Command {
    /// Sender header.
    pub header: Header,
    /// The sender's id for this command; echoed in events.
    pub command_id: u64,
    /// The sending client.
    pub client_id: u64,
    /// A [`CommandKind`] tag.
    pub kind: u32,
    /// The arms concerned (bit i = arm tag i); 0 means both.
    pub arm_mask: u32,
    /// For `Reset`: the scenario.
    pub scenario: Text<32>,
}

message!(
    Command,
    "controller/command",
    Qos {
        history: 0,
        max_subscriber_buffer: 32,
        max_borrowed: 2,
        max_publishers: 8,
        max_subscribers: 4,
        max_nodes: 24,
    }
);

/// A validated command.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ValidCommand<'a> {
    /// The kind.
    pub kind: CommandKind,
    /// The arms.
    pub arms: ArmMask,
    /// The scenario (for `Reset`; empty otherwise).
    pub scenario: &'a str,
}

/// Validates a command: kind, arms, and a scenario name for `Reset`.
pub fn validate_command(m: &Command) -> Result<ValidCommand<'_>> {
    let kind = CommandKind::from_tag(Field::new("kind"), m.kind)?;
    let arms = if m.arm_mask == 0 {
        ArmMask::BOTH
    } else {
        ArmMask::from_bits(Field::new("arm_mask"), m.arm_mask)?
    };
    let scenario = check::text(Field::new("scenario"), &m.scenario)?;
    if kind == CommandKind::Reset && scenario.is_empty() {
        return Err(ShmError::Invalid {
            field: Field::new("scenario"),
            reason: "reset needs a scenario",
        });
    }
    Ok(ValidCommand {
        kind,
        arms,
        scenario,
    })
}
