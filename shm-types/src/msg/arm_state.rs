//! `ArmState`: the controller's state, published every tick.

use iceoryx2::prelude::ZeroCopySend;

use crate::check::{self, wire_enum};
use crate::error::{Result, ShmError};
use crate::field::Field;
use crate::header::Header;
use crate::ids::{ArmId, ArmJoints, N_ARMS, RobotLimits};
use crate::msg::{Qos, message};

wire_enum! {
    /// An arm's operating state, after dVRK's (CRTK `operating_state`).
    OperatingState {
        /// Powered off or not yet enabled; refuses motion.
        Disabled = 1,
        /// Ready and at rest; accepts paths.
        Enabled = 2,
        /// Executing a path.
        Busy = 3,
        /// Braked along its path and holding; `resume` continues.
        Holding = 4,
        /// A fault stopped the arm; needs `clear fault`.
        Fault = 5,
        /// Emergency-stopped; needs `clear fault`.
        EStopped = 6,
    }
}

wire_enum! {
    /// Who holds the needle.
    NeedleHolder {
        /// The needle arm's jaw.
        NeedleArm = 1,
        /// The gripper arm's jaw.
        GripperArm = 2,
        /// Both jaws, during a handoff.
        Both = 3,
        /// Nobody: the needle was dropped.
        Free = 4,
    }
}

impl NeedleHolder {
    /// The single arm holding the needle, if exactly one does.
    pub fn arm(self) -> Option<ArmId> {
        match self {
            Self::NeedleArm => Some(ArmId::Needle),
            Self::GripperArm => Some(ArmId::Gripper),
            Self::Both | Self::Free => None,
        }
    }

    /// The holder value for one arm.
    pub fn of(arm: ArmId) -> Self {
        match arm {
            ArmId::Needle => Self::NeedleArm,
            ArmId::Gripper => Self::GripperArm,
        }
    }
}

/// One arm's part of the state. Joint vectors include the jaw as their last entry.
#[repr(C)]
#[derive(Debug, Clone, Copy, Default, PartialEq, ZeroCopySend)]
pub struct ArmTickState {
    /// Measured position (CRTK `measured_js`).
    pub measured_p: ArmJoints,
    /// Measured velocity.
    pub measured_v: ArmJoints,
    /// Measured acceleration.
    pub measured_a: ArmJoints,
    /// Setpoint position (CRTK `setpoint_js`); the planner plans from this.
    pub setpoint_p: ArmJoints,
    /// Setpoint velocity.
    pub setpoint_v: ArmJoints,
    /// Setpoint acceleration.
    pub setpoint_a: ArmJoints,
    /// Where the setpoint comes to rest if told to hold now (braking along the path).
    pub rest_p: ArmJoints,
    /// An [`OperatingState`] tag.
    pub operating_state: u32,
    /// Padding, kept zero.
    pub reserved: u32,
}

/// The controller's state at one tick.
#[repr(C)]
#[derive(Debug, Clone, Copy, ZeroCopySend)]
#[type_name("davinci.ArmState.v1")]
pub struct ArmState {
    /// Sender header.
    pub header: Header,
    /// The tick index since the controller started.
    pub tick: u64,
    /// The tick's nominal time on `CLOCK_MONOTONIC`, in ns.
    pub t_nominal_ns: u64,
    /// The active path (0 if none).
    pub path_id: u64,
    /// The request of the active path (0 if none).
    pub request_id: u64,
    /// Time into the active path, in s.
    pub path_time_s: f64,
    /// Time left in the active path, in s.
    pub path_remaining_s: f64,
    /// The active step index.
    pub step: u32,
    /// A [`NeedleHolder`] tag.
    pub needle_holder: u32,
    /// Per arm, in id order.
    pub arms: [ArmTickState; N_ARMS],
}

message!(
    ArmState,
    "controller/state",
    Qos {
        history: 1,
        max_subscriber_buffer: 64,
        max_borrowed: 2,
        max_publishers: 2,
        max_subscribers: 8,
        max_nodes: 24,
    }
);

/// A validated state.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ValidArmState {
    /// Operating state per arm.
    pub operating: [OperatingState; N_ARMS],
    /// The needle holder.
    pub needle_holder: NeedleHolder,
}

/// Validates a state: tags, finite values and, with `limits`, setpoints within limits.
pub fn validate_arm_state(m: &ArmState, limits: Option<&RobotLimits>) -> Result<ValidArmState> {
    let needle_holder = NeedleHolder::from_tag(Field::new("needle_holder"), m.needle_holder)?;
    check::finite(Field::new("path_time_s"), m.path_time_s)?;
    check::finite(Field::new("path_remaining_s"), m.path_remaining_s)?;
    let mut operating = [OperatingState::Disabled; N_ARMS];
    for arm in ArmId::ALL {
        let a = &m.arms[arm.index()];
        let i = u32::from(arm.tag());
        operating[arm.index()] = OperatingState::from_tag(
            Field::at("arms[].operating_state", [i, 0, 0]),
            a.operating_state,
        )?;
        let vectors: [(&'static str, &ArmJoints); 7] = [
            ("arms[].measured_p[]", &a.measured_p),
            ("arms[].measured_v[]", &a.measured_v),
            ("arms[].measured_a[]", &a.measured_a),
            ("arms[].setpoint_p[]", &a.setpoint_p),
            ("arms[].setpoint_v[]", &a.setpoint_v),
            ("arms[].setpoint_a[]", &a.setpoint_a),
            ("arms[].rest_p[]", &a.rest_p),
        ];
        for (name, v) in vectors {
            check::all_finite(Field::at(name, [i, 0, 0]), v, 1)?;
        }
        if let Some(l) = limits {
            l.check_arm(
                arm,
                &a.setpoint_p,
                Field::at("arms[].setpoint_p[]", [i, 0, 0]),
                1,
            )?;
        }
    }
    if m.step as usize > crate::msg::path::MAX_STEPS {
        return Err(ShmError::Length {
            field: Field::new("step"),
            len: u64::from(m.step),
            max: crate::msg::path::MAX_STEPS as u64,
        });
    }
    Ok(ValidArmState {
        operating,
        needle_holder,
    })
}
