//! Arms, joint counts and the robot limits a receiver validates joints against.

use crate::error::{Result, ShmError};
use crate::field::Field;

/// Number of arms in the stack.
pub const N_ARMS: usize = 2;
/// Joints per arm on the wire: `[θ1, θ2, θ3, d, jaw]` (four kinematic joints and the jaw).
pub const JOINTS_PER_ARM: usize = 5;
/// Index of the jaw joint in an arm's joint vector.
pub const JAW: usize = 4;
/// The largest composite joint vector: both arms with their jaws.
pub const MAX_COMPOSITE: usize = N_ARMS * JOINTS_PER_ARM;

/// One arm's joint vector on the wire.
pub type ArmJoints = [f64; JOINTS_PER_ARM];

/// The two arms, with their wire tags.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord)]
#[repr(u8)]
pub enum ArmId {
    /// The arm that brings the needle (tag 0).
    Needle = 0,
    /// The arm that receives the needle (tag 1).
    Gripper = 1,
}

impl ArmId {
    /// Both arms, in id order.
    pub const ALL: [ArmId; N_ARMS] = [ArmId::Needle, ArmId::Gripper];

    /// The arm with wire tag `tag`.
    pub fn from_tag(field: Field, tag: u8) -> Result<Self> {
        match tag {
            0 => Ok(Self::Needle),
            1 => Ok(Self::Gripper),
            _ => Err(ShmError::UnknownArm {
                field,
                value: u64::from(tag),
            }),
        }
    }

    /// The wire tag.
    pub const fn tag(self) -> u8 {
        self as u8
    }

    /// The index into per-arm arrays.
    pub const fn index(self) -> usize {
        self as usize
    }

    /// The other arm.
    pub const fn other(self) -> Self {
        match self {
            Self::Needle => Self::Gripper,
            Self::Gripper => Self::Needle,
        }
    }

    /// The name used in scene files and messages.
    pub const fn name(self) -> &'static str {
        match self {
            Self::Needle => "needle_arm",
            Self::Gripper => "gripper_arm",
        }
    }

    /// The arm called `name` in scene files.
    pub fn from_name(name: &str) -> Option<Self> {
        Self::ALL.into_iter().find(|a| a.name() == name)
    }
}

impl core::fmt::Display for ArmId {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        f.write_str(self.name())
    }
}

/// A non-empty set of arms: bit `i` is the arm with tag `i`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub struct ArmMask(u8);

impl ArmMask {
    /// Only the needle arm.
    pub const NEEDLE: ArmMask = ArmMask(1);
    /// Only the gripper arm.
    pub const GRIPPER: ArmMask = ArmMask(2);
    /// Both arms.
    pub const BOTH: ArmMask = ArmMask(3);

    /// The mask read from the wire; empty masks and unknown bits are refused.
    pub fn from_bits(field: Field, bits: u32) -> Result<Self> {
        if bits == 0 || bits > 3 {
            return Err(ShmError::UnknownArm {
                field,
                value: u64::from(bits),
            });
        }
        // bits is 1..=3 here, so it fits in u8.
        Ok(Self(bits as u8))
    }

    /// The mask of one arm.
    pub const fn single(arm: ArmId) -> Self {
        Self(1 << arm.tag())
    }

    /// The wire bits.
    pub const fn bits(self) -> u32 {
        self.0 as u32
    }

    /// True if `arm` is in the set.
    pub const fn contains(self, arm: ArmId) -> bool {
        self.0 & (1 << arm.tag()) != 0
    }

    /// Number of arms in the set (1 or 2).
    pub const fn count(self) -> usize {
        self.0.count_ones() as usize
    }

    /// The arms in the set, in id order.
    pub fn arms(self) -> impl Iterator<Item = ArmId> {
        ArmId::ALL.into_iter().filter(move |a| self.contains(*a))
    }

    /// Length of the composite joint vector of these arms.
    pub const fn composite_len(self) -> usize {
        self.count() * JOINTS_PER_ARM
    }
}

/// Joint position limits of both arms, as a receiver checks them.
///
/// The robot description lives in sim-bridge; it fills this plain struct so that the wire
/// contract does not depend on the world model.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RobotLimits {
    /// Lower limits per arm and joint.
    pub min: [ArmJoints; N_ARMS],
    /// Upper limits per arm and joint.
    pub max: [ArmJoints; N_ARMS],
}

impl RobotLimits {
    /// Checks one arm's joint vector against the limits; `field` names the vector and gets
    /// the joint index appended as its last placeholder.
    pub fn check_arm(&self, arm: ArmId, q: &ArmJoints, field: Field, slot: usize) -> Result<()> {
        for (j, &v) in q.iter().enumerate() {
            let (lo, hi) = (self.min[arm.index()][j], self.max[arm.index()][j]);
            if !(lo..=hi).contains(&v) {
                let mut f = field;
                if let Some(s) = f.index.get_mut(slot) {
                    // j < JOINTS_PER_ARM, so it fits in u32.
                    *s = j as u32;
                }
                return Err(ShmError::JointLimit {
                    field: f,
                    value: v,
                    min: lo,
                    max: hi,
                });
            }
        }
        Ok(())
    }
}
