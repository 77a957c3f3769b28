//! `Path`: the planner's waypoint path for the controller, as an ordered list of steps.

use iceoryx2::prelude::ZeroCopySend;

use crate::check::{self, wire_enum};
use crate::error::{Result, ShmError};
use crate::field::{Field, Text};
use crate::header::Header;
use crate::ids::{ArmId, ArmMask, JAW, JOINTS_PER_ARM, MAX_COMPOSITE, RobotLimits};
use crate::msg::{Qos, message};

/// Waypoint capacity of one path, over all its steps.
pub const MAX_WAYPOINTS: usize = 256;
/// Step capacity of one path.
pub const MAX_STEPS: usize = 16;
/// The longest jaw dwell a step may ask for, in s.
pub const MAX_DWELL_S: f64 = 60.0;

/// Contact bit: the receiving arm's jaw may touch the needle during this step.
pub const CONTACT_RECEIVER_JAW_NEEDLE: u32 = 1;
/// Contact bit: the holding arm's jaw may touch the needle during this step.
pub const CONTACT_HOLDER_JAW_NEEDLE: u32 = 2;
const KNOWN_CONTACTS: u32 = CONTACT_RECEIVER_JAW_NEEDLE | CONTACT_HOLDER_JAW_NEEDLE;

wire_enum! {
    /// The kind of a step.
    StepKind {
        /// Move the arms of `arm_mask` through waypoints `first..first + count`.
        Move = 1,
        /// Drive `jaw_arm`'s jaw to `jaw_target`, then dwell `dwell_s`.
        Jaw = 2,
    }
}

/// One step of a path.
#[repr(C)]
#[derive(Debug, Clone, Copy, Default, PartialEq, ZeroCopySend)]
pub struct Step {
    /// A [`StepKind`] tag.
    pub kind: u32,
    /// Move: the moving arms (bit i = arm tag i).
    pub arm_mask: u32,
    /// Move: the index of the first waypoint in `Path::waypoints`.
    pub first: u32,
    /// Move: the number of waypoints, at least 2 (the first is the start state).
    pub count: u32,
    /// Jaw: the arm tag.
    pub jaw_arm: u32,
    /// `CONTACT_*` bits: the contacts allowed during this step.
    pub contacts: u32,
    /// Jaw: the target opening, in rad.
    pub jaw_target: f64,
    /// Jaw: the dwell after reaching the target, in s.
    pub dwell_s: f64,
}

/// A planned path.
///
/// A waypoint is the composite joint vector of the step's moving arms in id order, jaws
/// included: 5 values for one arm, 10 for both. Entries past that length are ignored.
#[repr(C)]
#[derive(Debug, Clone, Copy, ZeroCopySend)]
#[type_name("davinci.Path.v2")]
pub struct Path {
    /// Sender header.
    pub header: Header,
    /// The path id (unique per planner run).
    pub path_id: u64,
    /// The request this path answers.
    pub request_id: u64,
    /// The controller run this path was planned for; another run rejects it.
    pub controller_run_id: u64,
    /// The controller tick whose setpoint state the path starts from.
    pub planned_from_tick: u64,
    /// The robot-description hash the planner used.
    pub robot_hash: u64,
    /// The scenario whose obstacles the path was planned among; the controller checks the
    /// corridor in the same world.
    pub scenario: Text<32>,
    /// Number of steps in use.
    pub n_steps: u32,
    /// Number of waypoints in use.
    pub n_waypoints: u32,
    /// The steps.
    pub steps: [Step; MAX_STEPS],
    /// The waypoints.
    pub waypoints: [[f64; MAX_COMPOSITE]; MAX_WAYPOINTS],
}

message!(
    Path,
    "planner/path",
    Qos {
        history: 1,
        max_subscriber_buffer: 4,
        max_borrowed: 1,
        max_publishers: 4,
        max_subscribers: 8,
        max_nodes: 24,
    }
);

/// The contacts a step allows.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct Contacts {
    /// The receiver's jaw may touch the needle.
    pub receiver_jaw_needle: bool,
    /// The holder's jaw may touch the needle.
    pub holder_jaw_needle: bool,
}

/// A validated step.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum ValidStep {
    /// Move `arms` through `Path::waypoints[first..first + count]`.
    Move {
        /// The moving arms.
        arms: ArmMask,
        /// First waypoint index.
        first: usize,
        /// Number of waypoints (>= 2).
        count: usize,
        /// Allowed contacts.
        contacts: Contacts,
    },
    /// Drive `arm`'s jaw to `target` and dwell.
    Jaw {
        /// The arm.
        arm: ArmId,
        /// The target opening.
        target: f64,
        /// The dwell, in s.
        dwell_s: f64,
        /// Allowed contacts.
        contacts: Contacts,
    },
}

/// A path that passed validation: its steps converted, every index proven in range.
#[derive(Debug, Clone, Copy)]
pub struct ValidPath<'a> {
    path: &'a Path,
    steps: [Option<ValidStep>; MAX_STEPS],
    n_steps: usize,
}

impl<'a> ValidPath<'a> {
    /// The validated steps, in order.
    pub fn steps(&self) -> impl Iterator<Item = ValidStep> + '_ {
        self.steps[..self.n_steps].iter().flatten().copied()
    }

    /// Number of steps.
    pub fn len(&self) -> usize {
        self.n_steps
    }

    /// Always false: a valid path has at least one step.
    pub fn is_empty(&self) -> bool {
        self.n_steps == 0
    }

    /// Waypoint `i` of a move step as its composite vector (5 or 10 values).
    ///
    /// # Returns
    /// `None` for a jaw step or `i >= count`.
    pub fn waypoint(&self, step: &ValidStep, i: usize) -> Option<&'a [f64]> {
        match *step {
            ValidStep::Move {
                arms, first, count, ..
            } if i < count => Some(&self.path.waypoints[first + i][..arms.composite_len()]),
            _ => None,
        }
    }

    /// The raw path.
    pub fn raw(&self) -> &'a Path {
        self.path
    }

    /// The scenario the path was planned in.
    pub fn scenario(&self) -> &'a str {
        self.path.scenario.display()
    }
}

fn contacts(field: Field, bits: u32) -> Result<Contacts> {
    if bits & !KNOWN_CONTACTS != 0 {
        return Err(ShmError::BadTag {
            field,
            value: u64::from(bits),
        });
    }
    Ok(Contacts {
        receiver_jaw_needle: bits & CONTACT_RECEIVER_JAW_NEEDLE != 0,
        holder_jaw_needle: bits & CONTACT_HOLDER_JAW_NEEDLE != 0,
    })
}

/// Validates a path: counts within capacity, step tags and arms, waypoint ranges in order
/// and inside `n_waypoints`, finite values, and with `limits` every joint within limits.
///
/// # Behavior
/// Every length read from shared memory is checked before it is used as an index, so a
/// hostile `n_waypoints = 4_000_000_000` is an error, not a crash. Allocation-free.
pub fn validate_path<'a>(m: &'a Path, limits: Option<&RobotLimits>) -> Result<ValidPath<'a>> {
    let n_steps = check::length(Field::new("n_steps"), m.n_steps, MAX_STEPS)?;
    if n_steps == 0 {
        return Err(ShmError::Invalid {
            field: Field::new("n_steps"),
            reason: "a path has no steps",
        });
    }
    let n_waypoints = check::length(Field::new("n_waypoints"), m.n_waypoints, MAX_WAYPOINTS)?;
    let scenario = check::text(Field::new("scenario"), &m.scenario)?;
    if scenario.is_empty() {
        return Err(ShmError::Invalid {
            field: Field::new("scenario"),
            reason: "is empty",
        });
    }
    let mut steps = [None; MAX_STEPS];
    let mut next_free = 0usize;
    for (si, s) in m.steps[..n_steps].iter().enumerate() {
        // si < MAX_STEPS, so it fits in u32.
        let i = si as u32;
        let at = |t: &'static str| Field::at(t, [i, 0, 0]);
        let kind = StepKind::from_tag(at("steps[].kind"), s.kind)?;
        let allowed = contacts(at("steps[].contacts"), s.contacts)?;
        steps[si] = Some(match kind {
            StepKind::Move => {
                let arms = ArmMask::from_bits(at("steps[].arm_mask"), s.arm_mask)?;
                let first = s.first as usize;
                let count = s.count as usize;
                if count < 2 {
                    return Err(ShmError::Length {
                        field: at("steps[].count"),
                        len: u64::from(s.count),
                        max: MAX_WAYPOINTS as u64,
                    });
                }
                if first < next_free {
                    return Err(ShmError::Invalid {
                        field: at("steps[].first"),
                        reason: "overlaps the previous step's waypoints",
                    });
                }
                // Both are u32, so the sum cannot overflow u64.
                let end = u64::from(s.first) + u64::from(s.count);
                if end > n_waypoints as u64 {
                    return Err(ShmError::Length {
                        field: at("steps[].count"),
                        len: u64::from(s.count),
                        max: (n_waypoints.saturating_sub(first)) as u64,
                    });
                }
                next_free = first + count;
                for wi in first..first + count {
                    let w = &m.waypoints[wi][..arms.composite_len()];
                    // wi < MAX_WAYPOINTS, so it fits in u32.
                    let field = Field::at("waypoints[][]", [wi as u32, 0, 0]);
                    check::all_finite(field, w, 1)?;
                    if let Some(l) = limits {
                        for (k, arm) in arms.arms().enumerate() {
                            let mut q = [0.0; JOINTS_PER_ARM];
                            q.copy_from_slice(&w[k * JOINTS_PER_ARM..(k + 1) * JOINTS_PER_ARM]);
                            l.check_arm(arm, &q, field, 1).map_err(|e| match e {
                                // Report the index into the composite vector.
                                ShmError::JointLimit {
                                    mut field,
                                    value,
                                    min,
                                    max,
                                } => {
                                    field.index[1] += (k * JOINTS_PER_ARM) as u32;
                                    ShmError::JointLimit {
                                        field,
                                        value,
                                        min,
                                        max,
                                    }
                                }
                                other => other,
                            })?;
                        }
                    }
                }
                ValidStep::Move {
                    arms,
                    first,
                    count,
                    contacts: allowed,
                }
            }
            StepKind::Jaw => {
                let arm_tag = u8::try_from(s.jaw_arm).unwrap_or(u8::MAX);
                let arm = ArmId::from_tag(at("steps[].jaw_arm"), arm_tag)?;
                let target = check::finite(at("steps[].jaw_target"), s.jaw_target)?;
                if let Some(l) = limits {
                    let (lo, hi) = (l.min[arm.index()][JAW], l.max[arm.index()][JAW]);
                    if !(lo..=hi).contains(&target) {
                        return Err(ShmError::JointLimit {
                            field: at("steps[].jaw_target"),
                            value: target,
                            min: lo,
                            max: hi,
                        });
                    }
                }
                let dwell_s = check::non_negative(at("steps[].dwell_s"), s.dwell_s)?;
                if dwell_s > MAX_DWELL_S {
                    return Err(ShmError::Invalid {
                        field: at("steps[].dwell_s"),
                        reason: "longer than MAX_DWELL_S",
                    });
                }
                ValidStep::Jaw {
                    arm,
                    target,
                    dwell_s,
                    contacts: allowed,
                }
            }
        });
    }
    Ok(ValidPath {
        path: m,
        steps,
        n_steps,
    })
}

/// Builds a [`Path`] step by step, refusing what does not fit the capacity.
#[derive(Debug, Clone)]
pub struct PathBuilder {
    path: Path,
}

impl PathBuilder {
    /// An empty path answering `request_id` in `scenario`.
    pub fn new(path_id: u64, request_id: u64, scenario: &str) -> Self {
        let mut path: Path = crate::msg::zeroed();
        path.path_id = path_id;
        path.request_id = request_id;
        path.scenario = Text::from_str_truncated(scenario);
        Self { path }
    }

    /// Stamps what the controller checks: its run id, the tick planned from, the robot hash.
    pub fn for_controller(
        mut self,
        controller_run_id: u64,
        planned_from_tick: u64,
        robot_hash: u64,
    ) -> Self {
        self.path.controller_run_id = controller_run_id;
        self.path.planned_from_tick = planned_from_tick;
        self.path.robot_hash = robot_hash;
        self
    }

    fn push_step(&mut self, step: Step) -> Result<()> {
        let n = self.path.n_steps as usize;
        let slot = self.path.steps.get_mut(n).ok_or(ShmError::Length {
            field: Field::new("n_steps"),
            len: n as u64 + 1,
            max: MAX_STEPS as u64,
        })?;
        *slot = step;
        self.path.n_steps += 1;
        Ok(())
    }

    /// Appends a move of `arms` through `waypoints` (composite vectors of the arms in id
    /// order, jaws included; the first is where the step starts).
    pub fn moves<'a>(
        &mut self,
        arms: ArmMask,
        waypoints: impl IntoIterator<Item = &'a [f64]>,
        contacts: u32,
    ) -> Result<&mut Self> {
        let first = self.path.n_waypoints as usize;
        let width = arms.composite_len();
        let mut count = 0usize;
        for w in waypoints {
            let i = first + count;
            let row = self.path.waypoints.get_mut(i).ok_or(ShmError::Length {
                field: Field::new("n_waypoints"),
                len: i as u64 + 1,
                max: MAX_WAYPOINTS as u64,
            })?;
            if w.len() != width {
                return Err(ShmError::Invalid {
                    field: Field::at("waypoints[]", [i as u32, 0, 0]),
                    reason: "width differs from the arms' composite",
                });
            }
            row[..width].copy_from_slice(w);
            count += 1;
        }
        // first + count <= MAX_WAYPOINTS here, so both fit in u32.
        self.push_step(Step {
            kind: StepKind::Move.tag(),
            arm_mask: arms.bits(),
            first: first as u32,
            count: count as u32,
            contacts,
            ..Default::default()
        })?;
        self.path.n_waypoints = (first + count) as u32;
        Ok(self)
    }

    /// Appends a jaw step.
    pub fn jaw(
        &mut self,
        arm: ArmId,
        target: f64,
        dwell_s: f64,
        contacts: u32,
    ) -> Result<&mut Self> {
        self.push_step(Step {
            kind: StepKind::Jaw.tag(),
            jaw_arm: u32::from(arm.tag()),
            jaw_target: target,
            dwell_s,
            contacts,
            ..Default::default()
        })?;
        Ok(self)
    }

    /// The path.
    pub fn build(&self) -> Path {
        self.path
    }
}
