//! The simulated world of the da Vinci motion stack: the robot description, kinematics,
//! the scene, collision and the needle handoff geometry.
//!
//! # The model
//! - **Two arms**, [`ArmId::Needle`] (wire tag 0, `needle_arm`) and [`ArmId::Gripper`] (tag 1,
//!   `gripper_arm`), each with joints `q = [t1, t2, t3, d, jaw]` (`[f64; 5]`): the paper's
//!   DH chain in standard DH (see [`fk`]) with `q_dh = q[0..4] + joint_offsets`, a base pose
//!   in the world (xyz + yaw or quaternion) and a tool tip (the jaw grasp centre) in frame 6.
//! - **Capsules**: 9 per arm ([`Link`]): column, offset, link_l4, link_l3, wrist, carriage,
//!   shaft and two jaw halves that open by `jaw/2` each (when the setup's
//!   `collision.jaw_opening` is on). The shaft capsule ends one radius short of the jaw pivot
//!   so that its end cap does not reach into the jaw that holds the needle.
//! - **Scene**: spheres inflated by the scenario's `needle_margin`, a floor plane, and the
//!   needle: a circular arc modelled by spheres that cover the wire, carried by its holder's
//!   tool frame ([`needle`]).
//! - **Corridor** (DESIGN.md §4): the setup's `corridor.delta` (0.002) in the weighted joint
//!   metric `|Δq|_W = sqrt(Σ (w_i Δq_i)²)`, `w = [1, 1, 1, 2 rad/m, 0.1]`. Its conservative
//!   Cartesian bound ([`metric::cartesian_bound`]) is 3.9 mm for the canonical arms.
//!
//! # The API
//! - Loading: [`SceneFile::default_scene`] (the shipped `scenes/default.toml`, embedded),
//!   [`SceneFile::from_toml_str`], [`SceneFile::from_path`]; errors ([`Error::Parse`],
//!   [`Error::Invalid`]) name the key path, e.g. `setup[0].arm[1].capsule_radii[3]`.
//! - Hash: [`hash::robot_hash`] (`u64`, SHA-256 of a canonical encoding of the setup only).
//! - Limits and metric as plain arrays: [`metric::joint_limits`] (`min`, `max`, `vmax`,
//!   `amax`, `jmax`, each `[f64; 5]`), [`metric::weighted_distance`],
//!   [`metric::cartesian_bound`], [`metric::lever_bounds`].
//! - Kinematics: [`Robot`] holds both [`fk::ArmKinematics`]: `frames`, `tool_pose`,
//!   `geometry` (FK, allocation-free), `ik_tool_down_all` / `ik_tool_down` (closed form,
//!   all 4 branches, nearest the seed within limits), `ik_position` (damped least squares);
//!   errors [`Error::Unreachable`], [`Error::OutsideLimits`], [`Error::NotConverged`].
//! - Collision: [`collision::World`] for a setup and a scenario's obstacles;
//!   `is_valid` / `is_valid_geometry` (yes/no, early exit), `check` / `check_geometry`
//!   ([`collision::CheckReport`]: first colliding pair, closest pair, signed clearance;
//!   `describe` gives "gripper_arm.shaft hits sphere s1 (-1.05 mm)"). A
//!   [`collision::CheckRequest`] carries the needle placement, the allowed contacts of the
//!   step ([`collision::AllowedContacts::for_step`]) and per-arm inflation. Planners can
//!   cache a static arm's [`fk::ArmGeometry`] and call `is_valid_geometry`.
//! - Handoff: [`handoff::grasp_target`], [`handoff::handoff_goals`] (pre-grasp and grasp
//!   through tool-down IK), [`handoff::check_success`] (mm and degrees against the setup's
//!   tolerances); [`needle::NeedleModel::transfer`] moves the needle to the receiver.
//! - Recordings ([`recording`]): MCAP files with one JSON channel and JSON Schema per recorded
//!   service; [`recording::RecordingWriter`] (`create`, `write`, `finish`),
//!   [`recording::Recording::read`] (metadata, entries in file order, `canonical` order,
//!   `arm_states`, `events`, `paths`), and the lossless codec [`recording::codec`].
//! - Plots ([`plot::write_plots`], hand-written SVG): joints against their limits with
//!   finite-difference jerk, the jaws, the tool-tip paths among the obstacles with the needle,
//!   the handoff moment. [`urdf::UrdfModel`]: the setup as URDF, checked against [`fk`].
//! - The `sim-bridge` binary: `fk`, `ik`, `check`, `record`, `replay`, `export` (CSV), `plot`
//!   and `urdf`, each printing JSON (`--json`: one line).
//!
//! # Measured (this machine, `cargo bench -p sim-bridge --bench kinematics`, criterion)
//! Median times, 2 shared cores, other builds running:
//!
//! | call | time |
//! |---|---|
//! | `frames` (FK of one arm, 7 frames + tool) | 51 ns |
//! | `geometry` (FK + 9 capsules + box) | 123 ns |
//! | `is_valid`, two arms + needle + 5 spheres, a valid state at the grasp (no early exit) | 0.88 µs |
//! | `is_valid`, same scene, 64 states along start → grasp (some collide, early exit) | 0.61 µs |
//! | `check` (full report, exact least clearance), same 64 states | 0.91 µs |
//! | `ik_tool_down` (4 branches, nearest within limits) | 1.2 µs |
//! | `ik_position` (damped least squares, from the scenario start) | 2.6 µs |
//!
//! The counting-allocator test (`tests/issue_3_no_alloc.rs`) shows that none of these
//! allocate.
// Joint loops index several parallel `[f64; 5]` arrays (q, limits, weights) by joint number,
// as the formulas do; iterator chains would hide that.
#![allow(clippy::needless_range_loop)]

pub mod collision;
pub mod description;
pub mod error;
pub mod fk;
pub mod geometry;
pub mod handoff;
pub mod hash;
pub mod ids;
pub mod ik;
mod keypath;
pub mod metric;
pub mod motion_check;
pub mod needle;
pub mod plant;
pub mod plot;
pub mod recording;
pub mod robot;
pub mod scene;
pub mod urdf;

pub use description::*;
pub use error::{Error, Result};
pub use ids::{ArmId, Link, NUM_LINKS};
pub use robot::Robot;
