//! The limits every received `ArmState` must keep, checked on the setpoint the controller
//! commands (the plant follows it):
//!
//! - position within `[min, max]`, `|v| ≤ vmax`, `|a| ≤ amax`, per arm and joint, with
//!   [`SLACK`];
//! - continuity inside one controller run: between two received states `dt` apart (on the
//!   ticks' nominal clock, so lost samples only widen `dt`), the position moves at most
//!   `vmax·dt` and the velocity changes at most `amax·dt`. A new `run_id` is a controller
//!   restart, which resets the plant: the first state of a run is a reset, not a jump.

use shm_types::{ArmState, validate_arm_state};
use sim_bridge::JointLimits;

/// Numerical slack on every bound.
pub const SLACK: f64 = 1e-9;

/// Limit and continuity checks over a stream of states.
#[derive(Debug, Clone)]
pub struct LimitCheck {
    limits: [JointLimits; 2],
    prev: Option<ArmState>,
    /// States checked.
    pub checked: u64,
    /// States that broke a limit or jumped.
    pub violations: u64,
    /// Controller runs seen (resets).
    pub resets: u64,
    /// The first violation, in words.
    pub first: Option<String>,
}

const JOINTS: [&str; 5] = ["t1", "t2", "t3", "d", "jaw"];

impl LimitCheck {
    /// Checks against `limits`, indexed by arm id.
    pub fn new(limits: [JointLimits; 2]) -> Self {
        Self {
            limits,
            prev: None,
            checked: 0,
            violations: 0,
            resets: 0,
            first: None,
        }
    }

    /// Checks one state; returns the violation, if any.
    pub fn observe(&mut self, s: &ArmState) -> Option<String> {
        self.checked += 1;
        let problem = self.problem(s);
        if let Some(p) = &problem {
            self.violations += 1;
            self.first.get_or_insert_with(|| p.clone());
        }
        problem
    }

    fn problem(&mut self, s: &ArmState) -> Option<String> {
        let prev = self.prev.replace(*s);
        if let Err(e) = validate_arm_state(s, None) {
            return Some(format!("tick {}: invalid state: {e}", s.tick));
        }
        for arm in 0..2 {
            let l = &self.limits[arm];
            let a = &s.arms[arm];
            for j in 0..5 {
                let (p, v, acc) = (a.setpoint_p[j], a.setpoint_v[j], a.setpoint_a[j]);
                let joint = JOINTS[j];
                if p < l.min[j] - SLACK || p > l.max[j] + SLACK {
                    return Some(format!(
                        "tick {}: arm {arm} {joint} p {p:.9} outside [{}, {}]",
                        s.tick, l.min[j], l.max[j]
                    ));
                }
                if v.abs() > l.vmax[j] + SLACK {
                    return Some(format!(
                        "tick {}: arm {arm} {joint} |v| {:.9} > vmax {}",
                        s.tick,
                        v.abs(),
                        l.vmax[j]
                    ));
                }
                if acc.abs() > l.amax[j] + SLACK {
                    return Some(format!(
                        "tick {}: arm {arm} {joint} |a| {:.9} > amax {}",
                        s.tick,
                        acc.abs(),
                        l.amax[j]
                    ));
                }
            }
        }
        let Some(prev) = prev.filter(|p| p.header.run_id == s.header.run_id) else {
            self.resets += 1;
            return None;
        };
        if s.tick <= prev.tick {
            return Some(format!("tick {} after tick {}", s.tick, prev.tick));
        }
        let dt = s.t_nominal_ns.saturating_sub(prev.t_nominal_ns) as f64 * 1e-9;
        for arm in 0..2 {
            let l = &self.limits[arm];
            let (a, b) = (&prev.arms[arm], &s.arms[arm]);
            for j in 0..5 {
                let dp = (b.setpoint_p[j] - a.setpoint_p[j]).abs();
                if dp > l.vmax[j] * dt + SLACK {
                    return Some(format!(
                        "tick {}: arm {arm} {} jumped {dp:.9} in {dt:.6} s (vmax {})",
                        s.tick, JOINTS[j], l.vmax[j]
                    ));
                }
                let dv = (b.setpoint_v[j] - a.setpoint_v[j]).abs();
                if dv > l.amax[j] * dt + SLACK {
                    return Some(format!(
                        "tick {}: arm {arm} {} velocity jumped {dv:.9} in {dt:.6} s (amax {})",
                        s.tick, JOINTS[j], l.amax[j]
                    ));
                }
            }
        }
        None
    }
}
