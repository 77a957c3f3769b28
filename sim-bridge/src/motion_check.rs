//! Checking a motion, state after state, the way it happens: the needle follows the jaws
//! (through the kinematic plant's handover logic), and each state is checked with the
//! contacts its step allows.
//!
//! The controller checks a path's corridor with it before accepting the path, and the tests
//! replay the executed 1 kHz trajectory through it, so both use the same world model and
//! the same allowed-contact rule.

use crate::collision::{AllowedContacts, CheckReport, CheckRequest, World};
use crate::ids::ArmId;
use crate::plant::{Holder, JointState, Joints2, KinematicPlant, KinematicPlantConfig, Plant};

/// A step's contact permissions, as the wire contract's step carries them.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct ContactRule {
    /// The receiving arm's jaw may touch the needle.
    pub receiver_jaw_needle: bool,
    /// The holding arm's jaw may touch the needle.
    pub holder_jaw_needle: bool,
}

impl ContactRule {
    /// The allowed contacts for this rule when `holder` has the needle. The holder's own
    /// jaw always carries it, so its contact is always allowed while it holds.
    pub fn allowed(self, holder: Holder) -> AllowedContacts {
        match holder {
            Holder::Arm(h) => {
                let mut jaw_needle = [false; 2];
                jaw_needle[h.index()] = true;
                jaw_needle[h.other().index()] = self.receiver_jaw_needle;
                AllowedContacts { jaw_needle }
            }
            Holder::Both { .. } => AllowedContacts {
                jaw_needle: [true, true],
            },
            Holder::Free => AllowedContacts::NONE,
        }
    }
}

/// A collision found along a motion.
#[derive(Debug, Clone, PartialEq)]
pub struct MotionCollision {
    /// Index of the offending state in the sequence given.
    pub index: usize,
    /// The joints there.
    pub q: Joints2,
    /// The report (first colliding pair and clearance).
    pub report: CheckReport,
    /// The pair in words, e.g. `"gripper_arm.shaft hits sphere s1 (-1.20 mm)"`.
    pub description: String,
}

/// Checks states in order while tracking the needle.
#[derive(Debug, Clone)]
pub struct MotionChecker<'w> {
    world: &'w World,
    plant: KinematicPlant,
    checked: usize,
}

impl<'w> MotionChecker<'w> {
    /// Starts at `q` with the needle in `holder`'s jaw (`placement` as the plant has it).
    pub fn new(
        world: &'w World,
        q: Joints2,
        holder: ArmId,
        placement: crate::needle::NeedlePlacement,
    ) -> Self {
        let mut plant =
            KinematicPlant::new(&world.robot, q, holder, KinematicPlantConfig::default());
        plant.set_placement(placement);
        Self {
            world,
            plant,
            checked: 0,
        }
    }

    /// Who holds the needle now.
    pub fn holder(&self) -> Holder {
        self.plant.holder()
    }

    /// States checked so far.
    pub fn checked(&self) -> usize {
        self.checked
    }

    /// Checks `q` with the needle where it is now, without moving the tracker (for
    /// refining a check between states already stepped through).
    pub fn peek(
        &self,
        q: &Joints2,
        rule: ContactRule,
        inflate: [f64; 2],
    ) -> Option<MotionCollision> {
        let holder = self.plant.holder();
        let needle = match holder {
            Holder::Free => None,
            _ => Some(*self.plant.placement()),
        };
        let req = CheckRequest {
            needle,
            allowed: rule.allowed(holder),
            inflate,
        };
        if self.world.is_valid(q, &req) {
            return None;
        }
        let report = self.world.check(q, &req);
        let description = report
            .first_collision
            .as_ref()
            .map(|c| self.world.describe(c))
            .unwrap_or_else(|| "collision".into());
        Some(MotionCollision {
            index: self.checked,
            q: *q,
            report,
            description,
        })
    }

    /// Moves to `q`, updates the needle, and checks `q` with `rule` and `inflate` (per arm,
    /// m). Returns the collision if there is one.
    pub fn step(
        &mut self,
        q: &Joints2,
        rule: ContactRule,
        inflate: [f64; 2],
    ) -> Option<MotionCollision> {
        self.plant.write(
            &JointState {
                p: *q,
                ..Default::default()
            },
            0.0,
        );
        let hit = self.peek(q, rule, inflate);
        self.checked += 1;
        hit
    }
}
