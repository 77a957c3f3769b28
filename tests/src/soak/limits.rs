//! The limits every received `ArmState` must keep, checked on the setpoint the controller
//! commands (the plant follows it):
//!
//! - position within `[min, max]`, `|v| ≤ vmax`, `|a| ≤ amax`, per arm and joint, with
//!   [`SLACK`];
//! - continuity inside one controller run: between two received states `dt` apart (on the
//!   ticks' nominal clock, so lost samples only widen `dt`), the position moves at most
//!   `vmax·dt` and the velocity changes at most `amax·dt`. A new `run_id` is a controller
//!   restart, which resets the plant: the first state of a run is a reset, not a jump. A
//!   scenario `Reset` command also moves the plant to the scenario's start within one run:
//!   the soak announces each one it sends ([`LimitCheck::expect_reset`]), and the first
//!   jump before the announced deadline counts as that reset (once; a second jump is a
//!   violation).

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
    /// Announced scenario resets whose jump was seen.
    pub scenario_resets: u64,
    /// Announced scenario resets whose jump has not been seen yet, each with its deadline
    /// on the ticks' nominal clock (ns).
    pending_resets: Vec<u64>,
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
            scenario_resets: 0,
            pending_resets: Vec::new(),
            first: None,
        }
    }

    /// Announces a scenario `Reset` sent now: one jump until `deadline_ns` (on the ticks'
    /// nominal clock) is that reset, not a violation.
    pub fn expect_reset(&mut self, deadline_ns: u64) {
        self.pending_resets.push(deadline_ns);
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
        // No jump, no violation.
        let jump = self.jump(&prev, s, dt)?;
        // An announced scenario reset moves the plant once: the oldest pending one whose
        // deadline has not passed takes this jump.
        self.pending_resets.retain(|&d| d >= s.t_nominal_ns);
        if !self.pending_resets.is_empty() {
            self.pending_resets.remove(0);
            self.scenario_resets += 1;
            return None;
        }
        Some(jump)
    }

    /// The first continuity violation between `prev` and `s`, `dt` apart, if any.
    fn jump(&self, prev: &ArmState, s: &ArmState, dt: f64) -> Option<String> {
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

#[cfg(test)]
mod tests {
    use super::*;
    use shm_types::{ArmTickState, Header, NeedleHolder, OperatingState};

    fn limits() -> JointLimits {
        JointLimits {
            min: [-3.0; 5],
            max: [3.0; 5],
            vmax: [1.0; 5],
            amax: [10.0; 5],
            jmax: [100.0; 5],
        }
    }

    /// A state of run 7 at tick `tick` (1 ms ticks) with the needle arm's t1 at `p`.
    fn state(tick: u64, p: f64) -> ArmState {
        let mut s = ArmState {
            header: Header {
                run_id: 7,
                ..Header::default()
            },
            tick,
            t_nominal_ns: tick * 1_000_000,
            path_id: 0,
            request_id: 0,
            path_time_s: 0.0,
            path_remaining_s: 0.0,
            step: 0,
            needle_holder: NeedleHolder::NeedleArm.tag(),
            arms: [ArmTickState::default(); 2],
        };
        for a in s.arms.iter_mut() {
            a.operating_state = OperatingState::Enabled.tag();
        }
        s.arms[0].setpoint_p[0] = p;
        s
    }

    #[test]
    fn an_announced_scenario_reset_takes_one_jump_before_its_deadline() {
        let mut c = LimitCheck::new([limits(), limits()]);
        assert_eq!(c.observe(&state(1, 0.0)), None);
        assert_eq!(c.observe(&state(2, 0.0005)), None, "within vmax·dt");
        assert!(
            c.observe(&state(3, 0.5)).is_some(),
            "a jump nobody announced"
        );
        c.expect_reset(10_000_000);
        assert_eq!(c.observe(&state(4, 1.0)), None, "the announced reset");
        assert_eq!(c.scenario_resets, 1);
        assert!(c.observe(&state(5, 1.5)).is_some(), "a second jump");
        c.expect_reset(5_000_000);
        assert!(c.observe(&state(6, 0.0)).is_some(), "past the deadline");
        assert_eq!((c.violations, c.scenario_resets), (3, 1));
    }
}
