//! Accepting a path: every check a `Path` must pass before the arms move along it.
//!
//! In order: the wire validation (with the robot's joint limits), the robot hash, the
//! controller run id (a stale path kept in iceoryx2's history from before a restart is
//! refused), the state machine (idle or holding at rest), the start (equal to the current
//! setpoint) and the continuity of the steps, and a second collision check of the whole
//! corridor with the same world model the planner used.

use core::fmt::Write;

use shm_types::{
    ArmMask, JOINTS_PER_ARM, MAX_STEPS, Path, RobotLimits, ShmError, Text, ValidPath, ValidStep,
    validate_path,
};
use sim_bridge::ArmId;
use sim_bridge::collision::World;
use sim_bridge::metric::cartesian_bound;
use sim_bridge::motion_check::{ContactRule, MotionChecker};
use sim_bridge::needle::NeedlePlacement;
use sim_bridge::plant::{Holder, Joints2};

use crate::machine::Refusal;

/// How far a path's start may lie from the current setpoint (rad or m, per joint).
pub const START_TOLERANCE: f64 = 1e-6;
/// Joint-space resolution of the corridor check, in the weighted metric (the planner's).
pub const CORRIDOR_RESOLUTION: f64 = 0.001;
/// How much finer a stretch is re-checked when a coarse sample fails only by its inflation.
const FINE: f64 = 10.0;

/// Why a path was refused. `code()` goes into `Event::reason`, the detail into `Event::detail`.
#[derive(Debug, Clone, PartialEq)]
pub enum Rejection {
    /// The wire validation failed.
    Invalid(ShmError),
    /// The path was planned for another robot description.
    HashMismatch {
        /// The path's hash.
        got: u64,
        /// Ours.
        want: u64,
    },
    /// The path was planned for another controller run.
    ForeignRun {
        /// The path's controller run id.
        got: u64,
        /// Ours.
        want: u64,
    },
    /// The state machine does not take a path now.
    Busy(Refusal),
    /// A path is already being prepared.
    Pending,
    /// The path does not start where the arms are, or its steps do not join.
    StartMismatch {
        /// The step.
        step: usize,
        /// The arm.
        arm: ArmId,
        /// The joint.
        joint: usize,
        /// The path's value.
        got: f64,
        /// The arm's value there.
        want: f64,
    },
    /// The corridor collides.
    Collision {
        /// The step.
        step: usize,
        /// The pair, e.g. `gripper_arm.shaft hits sphere s1 (-1.20 mm)`.
        pair: String,
    },
    /// The trajectory generator refused the path.
    Trajectory {
        /// The step.
        step: usize,
        /// The generator's message.
        reason: String,
    },
    /// The path opens the jaw that holds the needle past the hold value: the needle would
    /// fall (the plant's own release rule, run along the corridor).
    DropsNeedle {
        /// The step.
        step: usize,
        /// The arm that held it.
        holder: ArmId,
        /// Its jaw where the needle falls.
        jaw: f64,
    },
}

impl Rejection {
    /// A stable code for `Event::reason`: 100 + the wire error's code for validation,
    /// 200.. for the controller's own reasons.
    pub fn code(&self) -> u32 {
        match self {
            Self::Invalid(e) => 100 + e.code(),
            Self::HashMismatch { .. } => 200,
            Self::ForeignRun { .. } => 201,
            Self::Busy(_) => 202,
            Self::Pending => 203,
            Self::StartMismatch { .. } => 204,
            Self::Collision { .. } => 205,
            Self::Trajectory { .. } => 206,
            Self::DropsNeedle { .. } => 207,
        }
    }

    /// The short name of the reason, as events and logs say it.
    pub fn name(&self) -> &'static str {
        match self {
            Self::Invalid(_) => "Invalid",
            Self::HashMismatch { .. } => "HashMismatch",
            Self::ForeignRun { .. } => "ForeignRun",
            Self::Busy(_) => "Busy",
            Self::Pending => "Pending",
            Self::StartMismatch { .. } => "StartMismatch",
            Self::Collision { .. } => "Collision",
            Self::Trajectory { .. } => "Trajectory",
            Self::DropsNeedle { .. } => "DropsNeedle",
        }
    }

    /// Writes `"<Name>: <detail>"` into a wire text, truncated. Allocation-free.
    pub fn write_detail(&self, out: &mut Text<96>) {
        let _ = write!(out, "{}: ", self.name());
        let _ = match self {
            Self::Invalid(e) => write!(out, "{e}"),
            Self::HashMismatch { got, want } => {
                write!(out, "robot hash {got:016x}, ours {want:016x}")
            }
            Self::ForeignRun { got, want } => {
                write!(out, "planned for run {got:016x}, this is {want:016x}")
            }
            Self::Busy(r) => write!(out, "{r}"),
            Self::Pending => write!(out, "another path is being prepared"),
            Self::StartMismatch {
                step,
                arm,
                joint,
                got,
                want,
            } => {
                write!(
                    out,
                    "step {step} {arm}[{joint}] starts at {got:.6}, arm is at {want:.6}"
                )
            }
            Self::Collision { step, pair } => write!(out, "step {step}: {pair}"),
            Self::Trajectory { step, reason } => write!(out, "step {step}: {reason}"),
            Self::DropsNeedle { step, holder, jaw } => write!(
                out,
                "step {step}: {holder}'s jaw at {jaw:.3} drops the needle it holds"
            ),
        };
    }
}

/// What the checks compare against.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct AcceptContext {
    /// Our robot-description hash.
    pub robot_hash: u64,
    /// Our run id.
    pub run_id: u64,
    /// The robot's joint limits.
    pub limits: RobotLimits,
}

/// The wire validation, the hash and the run id: the checks that need no state.
pub fn check_identity<'a>(path: &'a Path, ctx: &AcceptContext) -> Result<ValidPath<'a>, Rejection> {
    let vp = validate_path(path, Some(&ctx.limits)).map_err(Rejection::Invalid)?;
    if path.robot_hash != ctx.robot_hash {
        return Err(Rejection::HashMismatch {
            got: path.robot_hash,
            want: ctx.robot_hash,
        });
    }
    if path.controller_run_id != ctx.run_id {
        return Err(Rejection::ForeignRun {
            got: path.controller_run_id,
            want: ctx.run_id,
        });
    }
    Ok(vp)
}

/// Writes a move step's composite waypoint into both arms' joints.
pub fn scatter(arms: ArmMask, w: &[f64], q: &mut Joints2) {
    for (k, arm) in arms.arms().enumerate() {
        q[arm.index()].copy_from_slice(&w[k * JOINTS_PER_ARM..(k + 1) * JOINTS_PER_ARM]);
    }
}

/// The path must start at `setpoint`, and every move step must start where the steps
/// before it leave the arms.
pub fn check_continuity(vp: &ValidPath<'_>, setpoint: &Joints2) -> Result<(), Rejection> {
    let mut q = *setpoint;
    for (si, step) in vp.steps().enumerate() {
        match step {
            ValidStep::Move { arms, count, .. } => {
                let Some(w0) = vp.waypoint(&step, 0) else {
                    continue;
                };
                for (k, arm) in arms.arms().enumerate() {
                    for j in 0..JOINTS_PER_ARM {
                        let got = w0[k * JOINTS_PER_ARM + j];
                        let want = q[arm.index()][j];
                        if (got - want).abs() > START_TOLERANCE {
                            return Err(Rejection::StartMismatch {
                                step: si,
                                arm,
                                joint: j,
                                got,
                                want,
                            });
                        }
                    }
                }
                if let Some(last) = vp.waypoint(&step, count - 1) {
                    scatter(arms, last, &mut q);
                }
            }
            ValidStep::Jaw { arm, target, .. } => q[arm.index()][shm_types::JAW] = target,
        }
    }
    Ok(())
}

/// The rule of a validated step.
pub fn contact_rule(step: &ValidStep) -> ContactRule {
    let c = match step {
        ValidStep::Move { contacts, .. } | ValidStep::Jaw { contacts, .. } => contacts,
    };
    ContactRule {
        receiver_jaw_needle: c.receiver_jaw_needle,
        holder_jaw_needle: c.holder_jaw_needle,
    }
}

fn weighted(weights: &[f64; 5], a: &Joints2, b: &Joints2) -> f64 {
    let mut s = 0.0;
    for arm in 0..2 {
        for j in 0..5 {
            let d = weights[j] * (a[arm][j] - b[arm][j]);
            s += d * d;
        }
    }
    s.sqrt()
}

/// What the corridor check cleared.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Clearance {
    /// Per step, how far its executed trajectory may leave its polyline, in the weighted
    /// metric: the setup's corridor δ for a move whose corridor is free when inflated by
    /// it, else 0 (the move then runs exactly along its polyline, stopping at each corner,
    /// and jaw steps always do).
    pub deviation: [f64; MAX_STEPS],
    /// The number of states checked (of the checks that cleared).
    pub checked: usize,
}

/// Checks the corridor of every step: each straight joint segment sampled at
/// [`CORRIDOR_RESOLUTION`], the moving arms inflated by the Cartesian bound of the step's
/// deviation plus `resolution / 2` (every point of the segment lies within half a step of a
/// sample), the needle following the jaws. A move is checked with the setup's corridor δ
/// first, so the executor may blend its corners; when that inflated corridor collides, it is
/// checked again with deviation 0 and runs exactly along its polyline (the planner's
/// pass-through legs). A state where the needle falls out of its holder's jaw is refused as
/// [`Rejection::DropsNeedle`]: no task lets go of it.
pub fn check_corridor(
    vp: &ValidPath<'_>,
    world: &World,
    setpoint: &Joints2,
    placement: NeedlePlacement,
) -> Result<Clearance, Rejection> {
    let delta = world.robot.setup.corridor.delta;
    let mut checker = MotionChecker::new(world, *setpoint, placement.holder, placement);
    if let Some(c) = checker.step(setpoint, ContactRule::default(), [0.0; 2]) {
        return Err(Rejection::Collision {
            step: 0,
            pair: c.description,
        });
    }
    let mut out = Clearance {
        deviation: [0.0; MAX_STEPS],
        checked: 0,
    };
    let mut q = *setpoint;
    for (si, step) in vp.steps().enumerate() {
        if matches!(step, ValidStep::Move { .. }) && delta > 0.0 {
            let before = checker.clone();
            match check_step(world, &mut checker, vp, si, &step, &q, delta) {
                Ok(to) => {
                    out.deviation[si] = delta;
                    q = to;
                    continue;
                }
                Err(Rejection::Collision { .. }) => checker = before,
                Err(e) => return Err(e),
            }
        }
        q = check_step(world, &mut checker, vp, si, &step, &q, 0.0)?;
    }
    out.checked = checker.checked();
    Ok(out)
}

/// Checks one step's corridor from `q` with the executed `deviation`; returns where the
/// step leaves the arms.
fn check_step(
    world: &World,
    checker: &mut MotionChecker<'_>,
    vp: &ValidPath<'_>,
    si: usize,
    step: &ValidStep,
    q: &Joints2,
    deviation: f64,
) -> Result<Joints2, Rejection> {
    let setup = &world.robot.setup;
    let weights = setup.corridor.joint_weights;
    let res = CORRIDOR_RESOLUTION;
    let coarse = |arm: ArmId| cartesian_bound(setup, arm, deviation + 0.5 * res);
    let fine = |arm: ArmId| cartesian_bound(setup, arm, deviation + 0.5 * res / FINE);
    let collide = |c: sim_bridge::motion_check::MotionCollision| Rejection::Collision {
        step: si,
        pair: c.description,
    };
    let rule = contact_rule(step);
    let mut inflate = [0.0; 2];
    let mut fine_inflate = [0.0; 2];
    let segments: usize = match *step {
        ValidStep::Move { arms, count, .. } => {
            for arm in arms.arms() {
                inflate[arm.index()] = coarse(arm);
                fine_inflate[arm.index()] = fine(arm);
            }
            count - 1
        }
        ValidStep::Jaw { arm, .. } => {
            inflate[arm.index()] = coarse(arm);
            fine_inflate[arm.index()] = fine(arm);
            1
        }
    };
    let mut from = *q;
    let mut to = *q;
    for seg in 0..segments {
        match *step {
            ValidStep::Move { arms, .. } => {
                if let Some(w) = vp.waypoint(step, seg + 1) {
                    scatter(arms, w, &mut to);
                }
            }
            ValidStep::Jaw {
                arm, target: jaw, ..
            } => to[arm.index()][shm_types::JAW] = jaw,
        }
        let n = ((weighted(&weights, &from, &to) / res).ceil() as usize).max(1);
        for k in 1..=n {
            let s = k as f64 / n as f64;
            let x = lerp(&from, &to, s);
            let held = checker.holder();
            let hit = checker.step(&x, rule, inflate);
            if let (Holder::Arm(h), Holder::Free) = (held, checker.holder()) {
                return Err(Rejection::DropsNeedle {
                    step: si,
                    holder: h,
                    jaw: x[h.index()][shm_types::JAW],
                });
            }
            if let Some(c) = hit {
                // The inflation covers half a step on each side and may be the only
                // contact (a pose that clears by less than it): cover that stretch again
                // with ten times finer samples and a tenth of the sampling part.
                let h = 1.0 / n as f64;
                for m in 0..=FINE as usize {
                    let t = (s - 0.5 * h + h * m as f64 / FINE).clamp(0.0, 1.0);
                    if checker
                        .peek(&lerp(&from, &to, t), rule, fine_inflate)
                        .is_some()
                    {
                        return Err(collide(c));
                    }
                }
            }
        }
        from = to;
    }
    Ok(to)
}

fn lerp(from: &Joints2, to: &Joints2, s: f64) -> Joints2 {
    let mut x = *from;
    for arm in 0..2 {
        for j in 0..5 {
            x[arm][j] = from[arm][j] + s * (to[arm][j] - from[arm][j]);
        }
    }
    x
}
