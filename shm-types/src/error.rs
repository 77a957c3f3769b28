//! The one error type of this crate.

use iceoryx2::port::{LoanError, ReceiveError, SendError};

use crate::field::Field;

/// Everything that can go wrong in the wire contract: a payload that fails validation, or a
/// transport operation that fails.
///
/// Validation variants are `Copy`-cheap and allocation-free, because receivers validate on
/// the real-time path. Setup-time variants (node and service creation) carry owned strings.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum ShmError {
    /// A float field is NaN or infinite.
    #[error("{field}: not a finite number")]
    NonFinite {
        /// The offending field.
        field: Field,
    },
    /// A length or count read from shared memory exceeds the capacity (or is otherwise out of
    /// range).
    #[error("{field}: length {len} outside 0..={max}")]
    Length {
        /// The offending field.
        field: Field,
        /// The value read.
        len: u64,
        /// The largest allowed value.
        max: u64,
    },
    /// An enum tag that names no variant.
    #[error("{field}: tag {value} is not a known variant")]
    BadTag {
        /// The offending field.
        field: Field,
        /// The value read.
        value: u64,
    },
    /// An arm id or arm mask that names no arm.
    #[error("{field}: {value} names no arm")]
    UnknownArm {
        /// The offending field.
        field: Field,
        /// The value read.
        value: u64,
    },
    /// A joint value outside the robot's limits.
    #[error("{field}: {value} outside the joint limits [{min}, {max}]")]
    JointLimit {
        /// The offending field.
        field: Field,
        /// The value read.
        value: f64,
        /// The lower limit.
        min: f64,
        /// The upper limit.
        max: f64,
    },
    /// A field whose value is inconsistent in another way.
    #[error("{field}: {reason}")]
    Invalid {
        /// The offending field.
        field: Field,
        /// What is wrong with it.
        reason: &'static str,
    },
    /// An instance or node name that cannot be used.
    #[error("name {name:?}: {reason}")]
    Name {
        /// The name given.
        name: String,
        /// Why it is refused.
        reason: String,
    },
    /// Creating the iceoryx2 node failed.
    #[error("creating node {node:?}: {detail}")]
    Node {
        /// The node name.
        node: String,
        /// iceoryx2's error.
        detail: String,
    },
    /// Opening or creating a service failed, after retries.
    #[error("opening service {service:?} after {attempts} attempts: {detail}")]
    Service {
        /// The full service name.
        service: String,
        /// How many attempts were made.
        attempts: u32,
        /// iceoryx2's last error.
        detail: String,
    },
    /// Creating a publisher or subscriber failed.
    #[error("creating a {port} on {service:?}: {detail}")]
    Port {
        /// `"publisher"` or `"subscriber"`.
        port: &'static str,
        /// The full service name.
        service: String,
        /// iceoryx2's error.
        detail: String,
    },
    /// `/dev/shm` has too little room; iceoryx2 would die with SIGBUS instead of failing.
    #[error(
        "{path} has {free} bytes free but {needed} are needed for {service:?}; \
         enlarge it (for example `mount -o remount,size=256M /dev/shm`) or stop other users"
    )]
    ShmTooSmall {
        /// The shared-memory mount point.
        path: &'static str,
        /// The free bytes.
        free: u64,
        /// The bytes needed.
        needed: u64,
        /// The service being created.
        service: String,
    },
    /// `statvfs` on the shared-memory mount point failed.
    #[error("statvfs({path}) failed with errno {errno}")]
    ShmStat {
        /// The path.
        path: &'static str,
        /// The OS error number.
        errno: i32,
    },
    /// Loaning a sample failed.
    #[error("loan on {service}: {source:?}")]
    Loan {
        /// The service suffix.
        service: &'static str,
        /// iceoryx2's error.
        source: LoanError,
    },
    /// Sending a sample failed.
    #[error("send on {service}: {source:?}")]
    Send {
        /// The service suffix.
        service: &'static str,
        /// iceoryx2's error.
        source: SendError,
    },
    /// Receiving a sample failed.
    #[error("receive on {service}: {source:?}")]
    Receive {
        /// The service suffix.
        service: &'static str,
        /// iceoryx2's error.
        source: ReceiveError,
    },
}

impl ShmError {
    /// The field a validation error names, if it is one.
    pub fn field(&self) -> Option<Field> {
        match self {
            Self::NonFinite { field }
            | Self::Length { field, .. }
            | Self::BadTag { field, .. }
            | Self::UnknownArm { field, .. }
            | Self::JointLimit { field, .. }
            | Self::Invalid { field, .. } => Some(*field),
            _ => None,
        }
    }

    /// A stable numeric code for the error class, carried in `Event::reason` on the wire.
    pub fn code(&self) -> u32 {
        match self {
            Self::NonFinite { .. } => 1,
            Self::Length { .. } => 2,
            Self::BadTag { .. } => 3,
            Self::UnknownArm { .. } => 4,
            Self::JointLimit { .. } => 5,
            Self::Invalid { .. } => 6,
            Self::Name { .. } => 20,
            Self::Node { .. } => 21,
            Self::Service { .. } => 22,
            Self::Port { .. } => 23,
            Self::ShmTooSmall { .. } => 24,
            Self::ShmStat { .. } => 25,
            Self::Loan { .. } => 30,
            Self::Send { .. } => 31,
            Self::Receive { .. } => 32,
        }
    }
}

/// This crate's result type.
pub type Result<T, E = ShmError> = core::result::Result<T, E>;
