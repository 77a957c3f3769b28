//! The plant: what the controller drives. A [`Plant`] trait that a real robot or an
//! external simulator could implement, and the in-process [`KinematicPlant`].
//!
//! # Behavior of the kinematic plant
//! - Measured follows commanded: exactly, or through a first-order lag of time constant
//!   `lag_s` (discretized exactly per tick), plus seeded Gaussian measurement noise, so runs
//!   repeat.
//! - Injectable faults: a stuck joint (its true position freezes), an encoder jump (its
//!   reading is offset from then on) and a needle slip (the needle moves in the holder's jaw).
//! - It owns the needle. When the receiver's jaw closes to the hold value with its jaw
//!   centre on the grasp point (the handoff success check), both jaws hold it; when the
//!   holder's jaw then opens, the receiver carries it. A holder that opens its jaw with no
//!   receiver drops the needle.
//!
//! # Performance
//! `write` runs once per control tick: FK of both arms only while a jaw could change the
//! needle's holder, no allocation.

use nalgebra::Vector3;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

use crate::fk::Pose;
use crate::handoff::check_success;
use crate::ids::ArmId;
use crate::needle::{NeedleModel, NeedlePlacement};
use crate::robot::Robot;

/// Joint vectors of both arms, `[θ1, θ2, θ3, d, jaw]` each.
pub type Joints2 = [[f64; 5]; 2];

/// Position, velocity and acceleration of both arms.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct JointState {
    /// Positions.
    pub p: Joints2,
    /// Velocities.
    pub v: Joints2,
    /// Accelerations.
    pub a: Joints2,
}

/// Who holds the needle.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Holder {
    /// One arm's jaw.
    Arm(ArmId),
    /// Both jaws, during the handoff: `from` still holds, `to` has closed on it.
    Both {
        /// The arm that held it.
        from: ArmId,
        /// The arm that closed on it.
        to: ArmId,
    },
    /// Nobody: dropped.
    Free,
}

/// A fault injected into the kinematic plant.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum PlantFault {
    /// The joint's true position freezes where it is.
    StuckJoint {
        /// The arm.
        arm: ArmId,
        /// The joint index (0..5).
        joint: usize,
    },
    /// The joint's reading jumps by `offset` and stays offset.
    EncoderJump {
        /// The arm.
        arm: ArmId,
        /// The joint index (0..5).
        joint: usize,
        /// The jump, in rad or m.
        offset: f64,
    },
    /// The needle moves by `offset` (m, in the holder's tool frame) in the holder's jaw.
    NeedleSlip {
        /// The displacement.
        offset: [f64; 3],
    },
}

/// What a plant must do for the controller: `read → (controller update) → write`.
pub trait Plant {
    /// The measured state now.
    fn read(&mut self) -> JointState;
    /// Commands `setpoint` and advances the plant by `dt` seconds.
    fn write(&mut self, setpoint: &JointState, dt: f64);
    /// Who holds the needle.
    fn holder(&self) -> Holder;
    /// A fault the plant itself detected, if any (a real robot's amplifier fault, say).
    fn fault(&self) -> Option<&'static str>;
}

/// Settings of the kinematic plant.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct KinematicPlantConfig {
    /// First-order lag time constant of measured behind commanded, in s (0: none).
    pub lag_s: f64,
    /// Measurement noise standard deviation per joint (rad or m).
    pub noise_std: [f64; 5],
    /// Seed of the noise.
    pub noise_seed: u64,
}

impl Default for KinematicPlantConfig {
    fn default() -> Self {
        Self {
            lag_s: 0.0,
            noise_std: [0.0; 5],
            noise_seed: 0,
        }
    }
}

/// Jaw angle above the hold value below which a jaw counts as closed on the needle.
const CLOSED_EPS: f64 = 0.02;
/// Jaw opening beyond the hold value at which a jaw lets go.
const RELEASE_MARGIN: f64 = 0.05;

/// The in-process kinematic plant.
#[derive(Debug, Clone)]
pub struct KinematicPlant {
    robot: Robot,
    needle: NeedleModel,
    config: KinematicPlantConfig,
    rng: ChaCha8Rng,
    /// The true state of the arms.
    truth: JointState,
    /// Reading offsets (encoder jumps).
    offset: Joints2,
    stuck: [[bool; 5]; 2],
    holder: Holder,
    placement: NeedlePlacement,
    /// Where the receiver holds the needle during `Holder::Both`.
    incoming: Option<NeedlePlacement>,
    /// The needle's world pose once dropped.
    dropped: Option<Pose>,
}

impl KinematicPlant {
    /// A plant at `start` with the needle in `holder`'s jaw (the description's grasp rule).
    pub fn new(robot: &Robot, start: Joints2, holder: ArmId, config: KinematicPlantConfig) -> Self {
        let needle = NeedleModel::new(&robot.setup.needle);
        let mut placement = needle.initial_placement();
        placement.holder = holder;
        Self {
            robot: robot.clone(),
            needle,
            config,
            rng: ChaCha8Rng::seed_from_u64(config.noise_seed),
            truth: JointState {
                p: start,
                ..Default::default()
            },
            offset: [[0.0; 5]; 2],
            stuck: [[false; 5]; 2],
            holder: Holder::Arm(holder),
            placement,
            incoming: None,
            dropped: None,
        }
    }

    /// Places the arms at `start` with the needle in `holder`'s jaw, clears faults and
    /// reseeds the noise (sim-only `reset`).
    pub fn reset(&mut self, start: Joints2, holder: ArmId) {
        *self = Self::new(&self.robot, start, holder, self.config);
    }

    /// Puts the needle in its holder's jaw at `placement` (its holder becomes the holder).
    pub fn set_placement(&mut self, placement: NeedlePlacement) {
        self.placement = placement;
        self.holder = Holder::Arm(placement.holder);
        self.incoming = None;
        self.dropped = None;
    }

    /// Injects a fault.
    pub fn inject(&mut self, fault: PlantFault) {
        match fault {
            PlantFault::StuckJoint { arm, joint } => {
                if let Some(s) = self.stuck[arm.index()].get_mut(joint) {
                    *s = true;
                }
            }
            PlantFault::EncoderJump { arm, joint, offset } => {
                if let Some(o) = self.offset[arm.index()].get_mut(joint) {
                    *o += offset;
                }
            }
            PlantFault::NeedleSlip { offset } => {
                let shift = Pose {
                    rot: nalgebra::Matrix3::identity(),
                    pos: Vector3::from(offset),
                };
                self.placement.tool_from_needle = shift.mul(&self.placement.tool_from_needle);
            }
        }
    }

    /// The true (noise-free) joint state.
    pub fn truth(&self) -> &JointState {
        &self.truth
    }

    /// The needle's placement in its (single) holder's jaw.
    pub fn placement(&self) -> &NeedlePlacement {
        &self.placement
    }

    /// The needle model.
    pub fn needle_model(&self) -> &NeedleModel {
        &self.needle
    }

    /// The robot.
    pub fn robot(&self) -> &Robot {
        &self.robot
    }

    /// The needle's world pose.
    pub fn needle_world(&self) -> Pose {
        if let Some(p) = self.dropped {
            return p;
        }
        let h = self.placement.holder;
        let tool = self.robot.arm(h).tool_pose(&self.truth.p[h.index()]);
        self.needle.world_pose(&self.placement, &tool)
    }

    fn gaussian(&mut self) -> f64 {
        // Box–Muller from two uniforms in (0, 1].
        let u1: f64 = 1.0 - self.rng.random::<f64>();
        let u2: f64 = self.rng.random::<f64>();
        (-2.0 * u1.ln()).sqrt() * (core::f64::consts::TAU * u2).cos()
    }

    fn update_needle(&mut self) {
        let hold = self.robot.setup.jaw.hold;
        let jaw = |s: &Self, a: ArmId| s.truth.p[a.index()][4];
        match self.holder {
            Holder::Arm(h) => {
                let r = h.other();
                if jaw(self, h) > hold + RELEASE_MARGIN {
                    self.dropped = Some(self.needle_world());
                    self.holder = Holder::Free;
                } else if jaw(self, r) <= hold + CLOSED_EPS {
                    let check = check_success(
                        &self.robot,
                        &self.needle,
                        &self.placement,
                        &self.truth.p[h.index()],
                        &self.truth.p[r.index()],
                    );
                    if check.success {
                        let world = self.needle_world();
                        let tool = self.robot.arm(r).tool_pose(&self.truth.p[r.index()]);
                        self.incoming = Some(self.needle.transfer(&world, r, &tool));
                        self.holder = Holder::Both { from: h, to: r };
                    }
                }
            }
            Holder::Both { from, to } => {
                if jaw(self, to) > hold + RELEASE_MARGIN {
                    self.incoming = None;
                    self.holder = Holder::Arm(from);
                } else if jaw(self, from) > hold + RELEASE_MARGIN
                    && let Some(p) = self.incoming.take()
                {
                    self.placement = p;
                    self.holder = Holder::Arm(to);
                }
            }
            Holder::Free => {}
        }
    }
}

impl Plant for KinematicPlant {
    fn read(&mut self) -> JointState {
        let mut m = self.truth;
        for arm in 0..2 {
            for j in 0..5 {
                let std = self.config.noise_std[j];
                let noise = if std > 0.0 {
                    std * self.gaussian()
                } else {
                    0.0
                };
                m.p[arm][j] += self.offset[arm][j] + noise;
            }
        }
        m
    }

    fn write(&mut self, setpoint: &JointState, dt: f64) {
        let prev = self.truth;
        let lagged = self.config.lag_s > 0.0 && dt > 0.0;
        // Exact discretization of x' = (u − x)/τ over one tick with u held.
        let alpha = if lagged {
            1.0 - (-dt / self.config.lag_s).exp()
        } else {
            1.0
        };
        for arm in 0..2 {
            for j in 0..5 {
                if self.stuck[arm][j] {
                    self.truth.v[arm][j] = 0.0;
                    self.truth.a[arm][j] = 0.0;
                    continue;
                }
                let p = prev.p[arm][j] + alpha * (setpoint.p[arm][j] - prev.p[arm][j]);
                self.truth.p[arm][j] = p;
                if lagged {
                    let v = (p - prev.p[arm][j]) / dt;
                    self.truth.a[arm][j] = (v - prev.v[arm][j]) / dt;
                    self.truth.v[arm][j] = v;
                } else {
                    self.truth.v[arm][j] = setpoint.v[arm][j];
                    self.truth.a[arm][j] = setpoint.a[arm][j];
                }
            }
        }
        self.update_needle();
    }

    fn holder(&self) -> Holder {
        self.holder
    }

    fn fault(&self) -> Option<&'static str> {
        None
    }
}
