//! Time-scale motions of the path timer ([`super::path_timer`]) and their limits.
//!
//! The timer plays the nominal trajectory `q(s)` at path time `s(t)` with the time-scale
//! `σ = ds/dt`. The joint acceleration is `q''·σ² + q'·σ'` and the jerk
//! `q'''·σ³ + 3·q''·σ·σ' + q'·σ''`, so with the peaks `V_k`, `A_k`, `J_k` of `|q'_k|`,
//! `|q''_k|`, `|q'''_k|` over the stretch of path a transfer of σ covers, every joint keeps its
//! limits while `σ ≤ h`, `|σ'| ≤ D` and `|σ''| ≤ E` whenever
//! `A_k·h² + V_k·D ≤ amax_k` and `J_k·h³ + 3·A_k·h·D + V_k·E ≤ jmax_k`.
//!
//! At σ = 1 (h = 1) only the planning's braking reserve r is left for D and E, so a brake
//! that kept its first limits to rest would be slow: without the jerk limit, from a
//! trajectory at 1 − r of its acceleration limits, 1/r times a direct stop (20× at r = 0.05).
//! But the nominal terms shrink with σ² and σ³ as the brake slows down, so a **staged stop**
//! re-fits the limits at falling levels of σ ([`STAGE_AT`]): each stage runs the time-optimal
//! transfer of σ to rest under the limits valid for σ at or below where the stage starts,
//! until σ reaches the next level. In the same model its stop takes about 3× a direct stop;
//! with the jerk limit the first percent of σ is the slow part (the jerk reserve is small).
//! docs/otg.md has the measured brakes.

use super::profile::Pva;
use super::roots::newton_root;
use super::transfer::{Transfer, transfer};
use super::types::{Limits, MAX_DOFS};

/// Most stages of a time-scale motion.
pub const STAGES: usize = 7;

/// The levels of σ at which a staged stop hands over to its next stage, closer together
/// near 1 where the headroom grows fastest. Chosen by measurement (the whole path's staged
/// stop from σ = 1 on the 24 test polylines at the reserve 0.02, over one transfer's time,
/// median / max): these 0.104 / 0.116; the five levels that minimize the stop time without
/// the jerk limit (0.978 … 0.487 at r = 0.05, 0.988 … 0.553 at r = 0.02) 0.112 / 0.126 and
/// 0.109 / 0.119; eight levels from 0.995 to 0.35, 0.101 / 0.107.
pub const STAGE_AT: [f64; STAGES - 1] = [0.99, 0.97, 0.93, 0.86, 0.75, 0.55];

/// Running at σ = 1, σ' = 0 (at path time 0): where a brake from the nominal trajectory
/// starts.
pub const RUNNING: Pva = Pva {
    p: 0.0,
    v: 1.0,
    a: 0.0,
};

/// A time-scale motion: position = path time since its start, velocity = σ, acceleration
/// = σ'. One transfer (a resume, or a brake under one set of limits), or the stages of a
/// staged stop, each a transfer played from its start time until the next stage starts.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Scale {
    /// Each stage's start state and transfer.
    start: [Pva; STAGES],
    tr: [Transfer; STAGES],
    /// Start time of each stage.
    t0: [f64; STAGES],
    /// Number of stages (none in a default motion, which rests at 0).
    n: usize,
}

impl Scale {
    /// One transfer from `start`.
    pub fn single(start: Pva, tr: Transfer) -> Scale {
        let mut s = Scale::default();
        s.push(0.0, start, tr);
        s
    }

    fn push(&mut self, t0: f64, start: Pva, tr: Transfer) {
        // The stage count is bounded by the callers' loops (at most STAGES).
        if self.n < STAGES {
            let i = self.n;
            self.start[i] = start;
            self.tr[i] = tr;
            self.t0[i] = t0;
            self.n += 1;
        }
    }

    /// The state at time `t`, extended after the end with the final acceleration.
    pub fn at(&self, t: f64) -> Pva {
        if self.n == 0 {
            return Pva::default();
        }
        // The stages start in increasing order; the first one at 0.
        let i = self.t0[1..self.n].partition_point(|&t0| t0 <= t);
        transfer_at(self.start[i], &self.tr[i], t - self.t0[i])
    }

    /// Duration.
    pub fn duration(&self) -> f64 {
        match self.n {
            0 => 0.0,
            n => self.t0[n - 1] + self.tr[n - 1].dur,
        }
    }

    /// The end state.
    pub fn last(&self) -> Pva {
        self.at(self.duration())
    }

    /// Number of stages.
    pub fn stages(&self) -> usize {
        self.n
    }
}

/// The jerk and duration of each of the three phases of the transfer `tr` (jerk `tr.j`, 0,
/// `−tr.j`), rounding's negative durations as zero.
fn phases(tr: &Transfer) -> [(f64, f64); 3] {
    [(tr.j, tr.t[0]), (0.0, tr.t[1]), (-tr.j, tr.t[2])].map(|(j, d)| (j, d.max(0.0)))
}

/// The state `t` after `start` of the transfer `tr`, extended after its end with the final
/// acceleration.
fn transfer_at(start: Pva, tr: &Transfer, t: f64) -> Pva {
    let mut st = start;
    let mut left = t.max(0.0);
    for (j, d) in phases(tr) {
        if left <= d {
            return st.advance(j, left);
        }
        st = st.advance(j, d);
        left -= d;
    }
    st.advance(0.0, left)
}

/// The limits `(D, E)` of σ' and σ'' for a transfer of σ from `from` (σ, σ') to rest that
/// hold while σ ≤ `h`, for the peaks `[V_k, A_k, J_k]` of joint k (see the module doc).
///
/// The jerk budget is shared between D and E: of the splits that give D 50–95 % of its
/// largest value (and `prev`, the previous stage's D, which keeps a later stage at least as
/// quick as running on under the previous stage's limits), the one with the quickest
/// transfer is taken. A split must keep `|σ'|` within D and must not make the transfer pass
/// below σ = 0 (`σ ≥ σ'²/2E`). `None` when no split does (E = 0: no reserve).
pub fn stage_limits(
    limits: &Limits,
    dofs: usize,
    peaks: impl Fn(usize) -> [f64; 3],
    h: f64,
    from: Pva,
    prev: Option<f64>,
) -> Option<(f64, f64)> {
    let (h2, h3) = (h * h, h * h * h);
    let dofs = dofs.min(MAX_DOFS);
    let mut d_max = f64::INFINITY;
    for k in 0..dofs {
        let [v, a, j] = peaks(k);
        if v > 0.0 {
            d_max = d_max.min(((limits.max_acceleration[k] - a * h2) / v).max(0.0));
        }
        if a > 0.0 && h > 0.0 {
            d_max = d_max.min(((limits.max_jerk[k] - j * h3) / (3.0 * a * h)).max(0.0));
        }
    }
    // No time-scaled piece, or one that never moves: any finite scale limits will do.
    let cap = 1e6;
    let d_max = if d_max.is_finite() {
        d_max.min(cap)
    } else {
        cap
    };
    let e_for = |d: f64| {
        let mut e = f64::INFINITY;
        for k in 0..dofs {
            let [v, a, j] = peaks(k);
            if v > 0.0 {
                e = e.min(((limits.max_jerk[k] - j * h3 - 3.0 * a * h * d) / v).max(0.0));
            }
        }
        if e.is_finite() { e.min(cap) } else { cap }
    };
    let prev = prev.filter(|&d| d <= d_max);
    let splits = [0.5, 0.6, 0.7, 0.8, 0.9, 0.95].map(|f| f * d_max);
    let mut best: Option<((f64, f64), f64)> = None;
    for d in splits.into_iter().chain(prev) {
        // A state cut in a stage's coast has |σ'| = D within rounding.
        let d = if from.a.abs() <= d * (1.0 + 1e-12) {
            d.max(from.a.abs())
        } else {
            d
        };
        let e = e_for(d);
        let above_zero = from.a >= 0.0 || from.v >= from.a * from.a / (2.0 * e);
        if !(e > 0.0 && from.a.abs() <= d && above_zero) {
            continue;
        }
        let t = transfer(from.v, from.a, 0.0, e, d).dur;
        if best.is_none_or(|(_, bt)| t < bt) {
            best = Some(((d, e), t));
        }
    }
    best.map(|(de, _)| de)
}

/// The staged stop (see the module doc) from σ = `from.v` (at most 1), σ' = `from.a` (at
/// most 0) for the peaks `[V_k, A_k, J_k]` of joint k over the stretch it covers, with its
/// first stage's limits. `None` when the first stage has no limits. A later stage always has
/// some in exact arithmetic (the previous stage's D stays valid as σ falls); should rounding
/// leave it none, the stage before it runs to rest, valid under its own limits.
pub fn staged_stop(
    limits: &Limits,
    dofs: usize,
    peaks: impl Fn(usize) -> [f64; 3],
    from: Pva,
) -> Option<(Scale, (f64, f64))> {
    if !(from.v <= 1.0 && from.a <= 0.0) {
        return None;
    }
    let mut out = Scale::default();
    let mut st = Pva { p: 0.0, ..from };
    // σ falls monotonically in every stage (σ' ≤ 0 and the transfer does not pass below 0),
    // so σ stays at or below where the stage starts.
    let first = stage_limits(limits, dofs, &peaks, st.v, st, None)?;
    let ((mut d, mut e), mut t) = (first, 0.0);
    for _ in 0..STAGES {
        let tr = transfer(st.v, st.a, 0.0, e, d);
        out.push(t, st, tr);
        // The next level below σ; none left: this stage runs to rest.
        let Some(&level) = STAGE_AT.iter().find(|&&l| l < st.v * (1.0 - 1e-9)) else {
            break;
        };
        let Some(tc) = time_to_speed(st, &tr, level) else {
            break;
        };
        let mut next = transfer_at(st, &tr, tc);
        next.v = level;
        // The next stage takes over where it has limits; else this one runs to rest.
        let Some(de) = stage_limits(limits, dofs, &peaks, level, next, Some(d)) else {
            break;
        };
        (st, t, (d, e)) = (next, t + tc, de);
    }
    Some((out, first))
}

/// The first time at which the velocity of the transfer `tr` from `start`, nonincreasing,
/// falls to `level` (within 1e-15), or `None` when it stays above it.
fn time_to_speed(start: Pva, tr: &Transfer, level: f64) -> Option<f64> {
    let (mut st, mut t0) = (start, 0.0);
    for (j, d) in phases(tr) {
        let end = st.advance(j, d);
        if st.v <= level {
            return Some(t0);
        }
        if end.v <= level {
            // v(τ) = st.v + st.a·τ + j·τ²/2 falls through `level` once in [0, d]: safeguarded
            // Newton on v − level, whose slope is the acceleration.
            let mut g = |tau: f64| {
                let s = st.advance(j, tau);
                (s.v - level, s.a)
            };
            let tau = newton_root(&mut g, 0.0, st.v - level, d, end.v - level, 1e-15);
            return Some(t0 + tau.clamp(0.0, d));
        }
        st = end;
        t0 += d;
    }
    None
}

#[cfg(test)]
mod tests {
    use super::*;

    fn limits() -> Limits {
        let mut l = Limits::default();
        l.max_velocity[0] = 1.0;
        l.max_acceleration[0] = 1.0;
        l.max_jerk[0] = 10.0;
        l
    }

    /// One joint whose nominal motion is at 95 % of its acceleration and jerk limits, at
    /// speed 0.5.
    fn peaks(_: usize) -> [f64; 3] {
        [0.5, 0.95, 9.5]
    }

    /// Samples `sc`: σ falls to 0 and stays at or above it, and the joint's acceleration and
    /// jerk bounds hold with the nominal `peaks` at the sampled σ (the physical bound).
    fn check(sc: &Scale, peaks: [f64; 3]) {
        let [v, a, j] = peaks;
        let n = 20_000;
        let h = sc.duration() / n as f64;
        let mut prev = sc.at(0.0);
        for i in 1..=n {
            let t = h * i as f64;
            let s = sc.at(t);
            assert!(s.v <= prev.v + 1e-12 && s.v >= -1e-12, "σ monotone at {t}");
            let acc = a * s.v * s.v + v * s.a.abs();
            assert!(acc <= 1.0 + 1e-9, "acceleration {acc} at {t}");
            let sdd = (s.a - prev.a) / h;
            let jerk = j * s.v.powi(3) + 3.0 * a * s.v * s.a.abs() + v * sdd.abs();
            assert!(jerk <= 10.0 * (1.0 + 1e-3), "jerk {jerk} at {t}");
            prev = s;
        }
        assert!(sc.last().v.abs() < 1e-9 && sc.last().a.abs() < 1e-9);
    }

    #[test]
    fn a_staged_stop_keeps_each_stage_within_the_limits_valid_where_it_runs_and_is_quicker() {
        let l = limits();
        let from = RUNNING;
        let (sc, (d0, e0)) = staged_stop(&l, 1, peaks, from).unwrap();
        let single = transfer(1.0, 0.0, 0.0, e0, d0).dur;
        assert!(sc.stages() == STAGES, "{} stages", sc.stages());
        assert!(
            sc.duration() < 0.25 * single,
            "staged {} against one stage {single}",
            sc.duration()
        );
        check(&sc, peaks(0));
    }

    /// From a state already braking (σ' < 0), and with a joint whose acceleration bound does
    /// not grow as σ falls (A = 0: D's largest value stays the same, so a stage cut in its
    /// coast, where |σ'| = D, goes on with the previous stage's D or none larger).
    #[test]
    fn a_staged_stop_from_a_braking_state_and_with_a_fixed_acceleration_bound() {
        let l = limits();
        let braking = Pva {
            p: 0.0,
            v: 0.8,
            a: -0.05,
        };
        let (sc, _) = staged_stop(&l, 1, peaks, braking).unwrap();
        assert!(sc.stages() > 1, "{} stages", sc.stages());
        assert!((sc.at(0.0).v - 0.8).abs() < 1e-15 && (sc.at(0.0).a + 0.05).abs() < 1e-15);
        check(&sc, peaks(0));
        let fixed = |_: usize| [0.5, 0.0, 9.5];
        let from = RUNNING;
        let (sc, (d0, _)) = staged_stop(&l, 1, fixed, from).unwrap();
        assert!(sc.stages() > 1, "{} stages", sc.stages());
        assert!(d0 <= 2.0, "D {d0} beyond amax / V");
        check(&sc, fixed(0));
    }

    #[test]
    fn without_a_reserve_there_are_no_limits() {
        let full = |_: usize| [0.5, 1.0, 10.0];
        let from = RUNNING;
        assert!(staged_stop(&limits(), 1, full, from).is_none());
        // Moving up, or faster than the path: not a staged stop.
        let up = Pva { a: 0.1, ..from };
        assert!(staged_stop(&limits(), 1, peaks, up).is_none());
        let fast = Pva { v: 1.1, ..from };
        assert!(staged_stop(&limits(), 1, peaks, fast).is_none());
    }
}
