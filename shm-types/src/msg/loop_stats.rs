//! `LoopStats`: the control loop's timing, published once a second.

use iceoryx2::prelude::ZeroCopySend;

use crate::error::{Result, ShmError};
use crate::field::Field;
use crate::header::Header;
use crate::msg::{Qos, message};

/// `rt_flags` bit: SCHED_FIFO is in force.
pub const RT_FIFO: u32 = 1;
/// `rt_flags` bit: memory is locked (mlockall).
pub const RT_MLOCK: u32 = 2;
/// `rt_flags` bit: the loop thread is pinned to a CPU.
pub const RT_AFFINITY: u32 = 4;

/// Percentiles of one timing quantity, in ns.
#[repr(C)]
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, ZeroCopySend)]
pub struct Percentiles {
    /// Median.
    pub p50: u64,
    /// 90th percentile.
    pub p90: u64,
    /// 99th percentile.
    pub p99: u64,
    /// 99.9th percentile.
    pub p999: u64,
    /// Maximum.
    pub max: u64,
}

/// Loop timing over the last window and since start.
#[repr(C)]
#[derive(Debug, Clone, Copy, ZeroCopySend)]
#[type_name("davinci.LoopStats.v1")]
pub struct LoopStats {
    /// Sender header.
    pub header: Header,
    /// Ticks in this window.
    pub window_ticks: u64,
    /// Ticks since start.
    pub total_ticks: u64,
    /// Missed ticks in this window.
    pub window_missed: u64,
    /// Missed ticks since start.
    pub total_missed: u64,
    /// Ticks whose compute time exceeded the period, since start.
    pub total_overruns: u64,
    /// The nominal period, in ns.
    pub nominal_period_ns: u64,
    /// Measured period in this window.
    pub period_ns: Percentiles,
    /// Wakeup lateness against the absolute schedule in this window.
    pub lateness_ns: Percentiles,
    /// Compute time per tick in this window.
    pub compute_ns: Percentiles,
    /// `RT_*` bits in force.
    pub rt_flags: u32,
    /// Padding, kept zero.
    pub reserved: u32,
}

message!(
    LoopStats,
    "controller/loop_stats",
    Qos {
        history: 1,
        max_subscriber_buffer: 16,
        max_borrowed: 2,
        max_publishers: 2,
        max_subscribers: 8,
        max_nodes: 24,
    }
);

/// Validates loop statistics: a non-zero period, ordered percentiles, counts that add up.
pub fn validate_loop_stats(m: &LoopStats) -> Result<()> {
    if m.nominal_period_ns == 0 {
        return Err(ShmError::Invalid {
            field: Field::new("nominal_period_ns"),
            reason: "is zero",
        });
    }
    for (name, p) in [
        ("period_ns", &m.period_ns),
        ("lateness_ns", &m.lateness_ns),
        ("compute_ns", &m.compute_ns),
    ] {
        if !(p.p50 <= p.p90 && p.p90 <= p.p99 && p.p99 <= p.p999 && p.p999 <= p.max) {
            return Err(ShmError::Invalid {
                field: Field::new(name),
                reason: "percentiles not ordered",
            });
        }
    }
    if m.window_missed > m.total_missed || m.window_ticks > m.total_ticks {
        return Err(ShmError::Invalid {
            field: Field::new("window_ticks"),
            reason: "window exceeds total",
        });
    }
    if m.rt_flags & !(RT_FIFO | RT_MLOCK | RT_AFFINITY) != 0 {
        return Err(ShmError::BadTag {
            field: Field::new("rt_flags"),
            value: u64::from(m.rt_flags),
        });
    }
    Ok(())
}
