//! The kinematic model of one setup: both arms, ready for FK and IK.

use crate::description::Setup;
use crate::fk::{ArmGeometry, ArmKinematics};
use crate::ids::ArmId;

/// Both arms of a setup, precomputed from its description.
#[derive(Debug, Clone, PartialEq)]
pub struct Robot {
    /// The setup this was built from.
    pub setup: Setup,
    /// Per-arm kinematics indexed by [`ArmId::index`].
    pub arms: [ArmKinematics; 2],
}

impl Robot {
    /// Build from a validated setup.
    pub fn new(setup: &Setup) -> Robot {
        Robot {
            setup: setup.clone(),
            arms: [
                ArmKinematics::new(&setup.arms[0], &setup.corridor, setup.jaw_opening),
                ArmKinematics::new(&setup.arms[1], &setup.corridor, setup.jaw_opening),
            ],
        }
    }

    /// One arm.
    #[inline]
    pub fn arm(&self, id: ArmId) -> &ArmKinematics {
        &self.arms[id.index()]
    }

    /// Geometry of both arms, radii inflated per arm.
    #[inline]
    pub fn geometry(&self, q: &[[f64; 5]; 2], inflate: [f64; 2]) -> [ArmGeometry; 2] {
        [
            self.arms[0].geometry(&q[0], inflate[0]),
            self.arms[1].geometry(&q[1], inflate[1]),
        ]
    }

    /// The robot-description hash of this setup (see [`crate::hash`]).
    pub fn hash(&self) -> u64 {
        crate::hash::robot_hash(&self.setup)
    }
}
