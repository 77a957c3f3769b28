//! Joint-space RRT* for the needle and gripper arms.
//!
//! # Layout
//! - [`space`]: the [`space::Space`] trait (limits, weighted metric, resolution, the one
//!   counted validity function) and the canonical edge check.
//! - [`rrt`]: [`rrt::plan`], the search (direct edge, RRT-Connect first solution, informed
//!   RRT* improvement) with iteration/check budgets and a wall-clock cap; its informed
//!   samples come from `informed` (the informed set clipped to the sampling box, by the
//!   cheaper of two exact rejection samplers).
//! - [`simplify`]: shortcutting and pruning.
//! - [`world_space`]: the sim-bridge world model as a space (one arm or both, jaws, corridor
//!   inflation), goals from joints, tool-tip IK and the handoff, and scenario planning.
//! - [`bench_geometry`]: the planning fixtures' schema geometry, for `planner bench`.
//! - [`bench`]: one fixture run and its result JSON, and the suite table against OMPL.
//! - [`kdtree`], [`tree`]: nearest neighbours and the search tree.
//!
//! # Entry point
//! `plan(space, start, goal, options) -> PlanOutcome` with the raw and simplified path, the
//! statistics (`terminated_by`, checks, times, cost trace) and a [`options::Failure`] a user
//! can act on. See `docs/planner.md` for the measured figures.
pub mod bench;
pub mod bench_geometry;
pub mod daemon;
pub mod daemon_client;
pub mod daemon_config;
pub mod daemon_path;
pub mod daemon_task;
pub mod error;
pub mod handoff;
pub mod handoff_pose;
mod informed;
pub mod kdtree;
pub mod leg;
pub mod options;
pub mod rrt;
pub mod simplify;
pub mod space;
pub mod tree;
pub mod world_space;

pub use error::PlannerError;
pub use options::{Algorithm, Budget, Failure, PlanOutcome, PlannerOptions, Stats};
pub use rrt::plan;
pub use space::Space;
