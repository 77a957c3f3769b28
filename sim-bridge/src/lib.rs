//! The simulated world of the da Vinci motion stack.
pub mod description;
pub mod error;
pub mod fk;
pub mod hash;
pub mod ids;
pub mod ik;
mod keypath;
pub mod metric;
pub mod robot;
pub mod scene;

pub use description::*;
pub use error::{Error, Result};
pub use ids::{ArmId, Link, NUM_LINKS};
pub use robot::Robot;
pub mod collision;
pub mod geometry;
pub mod handoff;
pub mod needle;
