//! Evaluation against the fixture format (fixtures/otg/cases.jsonl): sampled limit checks,
//! final-state errors and the re-plan-every-cycle loop. Shared by `controller otg-eval`
//! and the tests. Not real-time code (it allocates for JSON).

use rand::SeedableRng;
use rand::seq::SliceRandom;
use rand_chacha::ChaCha8Rng;
use serde::{Deserialize, Serialize};

use super::sync::{Trajectory, calculate};
use super::types::{Input, KinState, MAX_DOFS, OtgError};

/// One case of fixtures/otg/cases.jsonl.
#[derive(Clone, Debug, Deserialize, Serialize)]
pub struct Case {
    /// Case id.
    pub id: u64,
    /// Family.
    #[serde(default)]
    pub kind: String,
    /// Joint count.
    pub dofs: usize,
    /// Start position.
    pub p0: Vec<f64>,
    /// Start velocity.
    pub v0: Vec<f64>,
    /// Start acceleration.
    pub a0: Vec<f64>,
    /// Target position.
    pub p1: Vec<f64>,
    /// Target velocity.
    pub v1: Vec<f64>,
    /// Target acceleration.
    pub a1: Vec<f64>,
    /// Velocity limit.
    pub vmax: Vec<f64>,
    /// Acceleration limit.
    pub amax: Vec<f64>,
    /// Jerk limit.
    pub jmax: Vec<f64>,
    /// Sampling period for the checks.
    #[serde(default = "default_dt")]
    pub sample_dt: f64,
}

fn default_dt() -> f64 {
    0.001
}

/// Errors of turning a case into an input.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum CaseError {
    /// dofs out of range or an array of the wrong length.
    #[error("case {id}: {what}")]
    Shape {
        /// Case id.
        id: u64,
        /// What is wrong.
        what: String,
    },
}

impl Case {
    /// The generator input of this case.
    pub fn input(&self) -> Result<Input, CaseError> {
        let n = self.dofs;
        if n == 0 || n > MAX_DOFS {
            return Err(CaseError::Shape {
                id: self.id,
                what: format!("dofs = {n} outside 1..={MAX_DOFS}"),
            });
        }
        let arrays = [
            &self.p0, &self.v0, &self.a0, &self.p1, &self.v1, &self.a1, &self.vmax, &self.amax,
            &self.jmax,
        ];
        if arrays.iter().any(|a| a.len() != n) {
            return Err(CaseError::Shape {
                id: self.id,
                what: "array length differs from dofs".into(),
            });
        }
        let fill = |v: &Vec<f64>| {
            let mut a = [0.0; MAX_DOFS];
            a[..n].copy_from_slice(v);
            a
        };
        let mut inp = Input {
            dofs: n,
            ..Input::default()
        };
        inp.current.position = fill(&self.p0);
        inp.current.velocity = fill(&self.v0);
        inp.current.acceleration = fill(&self.a0);
        inp.target.position = fill(&self.p1);
        inp.target.velocity = fill(&self.v1);
        inp.target.acceleration = fill(&self.a1);
        inp.limits.max_velocity = fill(&self.vmax);
        inp.limits.max_acceleration = fill(&self.amax);
        inp.limits.max_jerk = fill(&self.jmax);
        Ok(inp)
    }
}

/// Final-state error {p, v, a}: max over joints of |state(duration) − target|.
#[derive(Clone, Copy, Debug, Default, Serialize, Deserialize, PartialEq)]
pub struct Pva3 {
    /// Position.
    pub p: f64,
    /// Velocity.
    pub v: f64,
    /// Acceleration.
    pub a: f64,
}

/// Largest sampled limit ratios {v, a, j}.
#[derive(Clone, Copy, Debug, Default, Serialize, Deserialize, PartialEq)]
pub struct Vaj {
    /// max(|v|/vmax, |Δp/Δt|/vmax).
    pub v: f64,
    /// max(|a|/amax, |Δv/Δt|/amax).
    pub a: f64,
    /// |Δa/Δt|/jmax.
    pub j: f64,
}

/// One result line of `otg-eval`.
#[derive(Clone, Debug, Default, Serialize, Deserialize)]
pub struct CaseResult {
    /// Case id.
    pub id: u64,
    /// "Working" when solved, "Error" otherwise.
    pub result: String,
    /// Synchronized duration.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub duration: Option<f64>,
    /// Per-joint minimum durations.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub independent_min_durations: Option<Vec<f64>>,
    /// Final-state error.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub final_error: Option<Pva3>,
    /// Sampled limit ratios.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub sampled_max: Option<Vaj>,
    /// Calculation time in µs (min over repeats), with `--time`.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub calc_us: Option<f64>,
    /// The error message, if any.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub error: Option<String>,
}

/// The final-state error of `traj` against the input's target.
pub fn final_error(traj: &Trajectory, inp: &Input) -> Pva3 {
    let mut s = KinState::default();
    traj.at_time(traj.duration(), &mut s);
    let mut e = Pva3::default();
    for k in 0..inp.dofs {
        e.p = e.p.max((s.position[k] - inp.target.position[k]).abs());
        e.v = e.v.max((s.velocity[k] - inp.target.velocity[k]).abs());
        e.a =
            e.a.max((s.acceleration[k] - inp.target.acceleration[k]).abs());
    }
    e
}

/// |x1 − x0| / h with the rounding of the samples taken off: of the two values, and of the
/// interval, whose ends at time t are only known to an ulp of t.
///
/// The last interval of a sampling (duration − k·dt) can be microseconds long. There a few
/// ulps of each value (the cubic evaluated on different segments), or an ulp of t times the
/// jerk (2.5e-10 of acceleration at t = 493 s and 4460 rad/s³), divided by h read as a
/// limit excess of 1e-9 (measured: 1.4e-9 on fixture case 1568 with h = 1.7 µs, 1.2e-9 on
/// case 1517 with h = 5.4 µs). At h = dt both allowances are far below any real excess (the
/// values' 2e-11 relative at the fixtures' limits; the interval's 4ε·t/dt, 4e-10 at 500 s).
fn quotient(x1: f64, x0: f64, h: f64, t: f64) -> f64 {
    let rounding = 8.0 * f64::EPSILON * (x1.abs() + x0.abs());
    ((x1 - x0).abs() - rounding).max(0.0) / (h + 4.0 * f64::EPSILON * t)
}

/// The sampled limit ratios at t = 0, dt, ..., duration (see fixtures/README.md), with the
/// finite-difference quotients' rounding taken off (see [`quotient`]).
pub fn sampled_max(traj: &Trajectory, inp: &Input, dt: f64) -> Vaj {
    let mut m = Vaj::default();
    let l = &inp.limits;
    let n = inp.dofs;
    let mut prev = KinState::default();
    let mut cur = KinState::default();
    let dur = traj.duration();
    let steps = (dur / dt).floor() as u64;
    let mut t_prev = 0.0;
    traj.at_time(0.0, &mut prev);
    let check_state = |s: &KinState, m: &mut Vaj| {
        for k in 0..n {
            m.v = m.v.max(s.velocity[k].abs() / l.max_velocity[k]);
            m.a = m.a.max(s.acceleration[k].abs() / l.max_acceleration[k]);
        }
    };
    check_state(&prev, &mut m);
    for i in 1..=steps + 1 {
        let t = if i <= steps { i as f64 * dt } else { dur };
        let h = t - t_prev;
        if h <= 1e-12 {
            continue;
        }
        traj.at_time(t, &mut cur);
        check_state(&cur, &mut m);
        for k in 0..n {
            m.v =
                m.v.max(quotient(cur.position[k], prev.position[k], h, t) / l.max_velocity[k]);
            m.a =
                m.a.max(quotient(cur.velocity[k], prev.velocity[k], h, t) / l.max_acceleration[k]);
            m.j =
                m.j.max(quotient(cur.acceleration[k], prev.acceleration[k], h, t) / l.max_jerk[k]);
        }
        prev = cur;
        t_prev = t;
    }
    m
}

/// Evaluates one case: calculate, check final state and sampled limits.
pub fn evaluate(case: &Case) -> CaseResult {
    let mut r = CaseResult {
        id: case.id,
        ..CaseResult::default()
    };
    let inp = match case.input() {
        Ok(i) => i,
        Err(e) => {
            r.result = "Error".into();
            r.error = Some(e.to_string());
            return r;
        }
    };
    let mut traj = Trajectory::default();
    match calculate(&inp, &mut traj) {
        Ok(()) => {
            r.result = "Working".into();
            r.duration = Some(traj.duration());
            r.independent_min_durations = Some(traj.independent_min_durations().to_vec());
            r.final_error = Some(final_error(&traj, &inp));
            r.sampled_max = Some(sampled_max(&traj, &inp, case.sample_dt));
        }
        Err(e) => {
            r.result = "Error".into();
            r.error = Some(e.to_string());
        }
    }
    r
}

/// Result of the re-plan-every-cycle loop for one case.
#[derive(Clone, Debug, Default, Serialize, Deserialize)]
pub struct ReplanResult {
    /// Case id.
    pub id: u64,
    /// Finished within 20·T0 + 0.1 s.
    pub arrived: bool,
    /// max over k of T_k − (T_0 − k·dt), seconds.
    pub max_jump: f64,
    /// The first planned duration.
    pub t0: f64,
    /// Cycles run.
    pub cycles: u64,
    /// Final-state error at arrival.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub final_error: Option<Pva3>,
    /// An error, if one occurred.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub error: Option<String>,
}

/// Runs the loop: at cycle k, calculate from the previous output with the target
/// unchanged (always recalculating, as after a reset), record T_k, step one cycle.
pub fn replan(id: u64, input: &Input, dt: f64) -> ReplanResult {
    let mut r = ReplanResult {
        id,
        ..ReplanResult::default()
    };
    let mut inp = *input;
    let mut traj = Trajectory::default();
    let mut next = KinState::default();
    let mut t0 = None;
    let mut k: u64 = 0;
    loop {
        if let Err(e) = calculate(&inp, &mut traj) {
            r.error = Some(format!("cycle {k}: {e}"));
            return r;
        }
        let tk = traj.duration();
        let base = *t0.get_or_insert(tk);
        r.t0 = base;
        let jump = tk - (base - k as f64 * dt);
        if jump > r.max_jump {
            r.max_jump = jump;
        }
        traj.at_time(dt, &mut next);
        r.cycles = k + 1;
        if tk <= dt {
            r.arrived = true;
            let fe = final_error(&traj, &inp);
            r.final_error = Some(fe);
            return r;
        }
        if (k + 1) as f64 * dt > 20.0 * base + 0.1 {
            return r;
        }
        // Joints beyond dofs stay zero; the target is unchanged.
        inp.current = next;
        k += 1;
    }
}

/// The families used for the re-plan cases.
pub const REPLAN_KINDS: [&str; 5] = [
    "rest_to_rest",
    "moving_start",
    "moving_target",
    "static_joints",
    "mixed_limits",
];

/// The joint counts used for the re-plan cases.
pub const REPLAN_DOFS: [usize; 3] = [1, 5, 10];

/// Deterministic re-plan cases: the fixture cases of [`REPLAN_KINDS`] × [`REPLAN_DOFS`],
/// shuffled with `seed`, taking up to `count` (balanced over the families by round-robin).
pub fn replan_cases(cases: &[Case], seed: u64, count: usize) -> Vec<Case> {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let mut pools: Vec<Vec<&Case>> = REPLAN_KINDS
        .iter()
        .map(|k| {
            let mut v: Vec<&Case> = cases
                .iter()
                .filter(|c| c.kind == *k && REPLAN_DOFS.contains(&c.dofs))
                .collect();
            v.shuffle(&mut rng);
            v
        })
        .collect();
    let mut out = Vec::with_capacity(count);
    'outer: loop {
        let mut any = false;
        for p in pools.iter_mut() {
            if out.len() >= count {
                break 'outer;
            }
            if let Some(c) = p.pop() {
                out.push(c.clone());
                any = true;
            }
        }
        if !any {
            break;
        }
    }
    out.sort_by_key(|c| c.id);
    out
}

/// Maps a calculation error to text (for result lines).
pub fn error_text(e: &OtgError) -> String {
    e.to_string()
}
