//! The 1 kHz controller of the da Vinci motion stack.
pub mod machine;
pub mod rt;
pub mod ticker;
pub mod timing;
pub mod watchdog;
