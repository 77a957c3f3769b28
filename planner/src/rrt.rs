//! The search: direct connection, RRT-Connect first solution, RRT* improvement.
//!
//! # Behavior
//! 1. Start and goal are checked (limits, then validity); a failure names the cause.
//! 2. The straight start–goal edge is checked; if valid the run ends (`Direct`), since no
//!    path can be shorter.
//! 3. First solution, by the algorithm chosen:
//!    - `ConnectStar`/`Connect`: balanced RRT-Connect (the smaller tree grows next). Each
//!      extension *walks* from the tree node towards the target in steps of
//!      `CONNECT_RANGE × range`: in a
//!      sampled space each step is checked end state first, then its interior in bisection
//!      order, and refused whole at its first invalid state; in a certifying space the walk
//!      advances by free radii (`walk_certified`) and keeps what is certified. Nodes are
//!      placed on walk states only, so each tree edge is exactly an edge of the canonical
//!      check (`n = ceil(L/res)` equal steps) and an independent re-check sees the same
//!      states.
//!    - `Star`/`InformedStar`: RRT* from the start, with goal bias and a cost-to-go bias
//!      (the node nearest the goal is extended towards it).
//! 4. Improvement (not for `Connect`): RRT* on one tree rooted at the start (the goal tree of
//!    RRT-Connect is grafted in through the connecting edge). Choose-parent checks the
//!    candidates in order of cost through them and stops at the first valid one (lazy);
//!    rewiring checks only edges that would lower a cost; with a solution, samples that
//!    cannot improve it (`|s-x| + |x-g| >= c_best`) are skipped, and informed sampling
//!    draws from the prolate hyperspheroid of `c_best` (`ConnectStar`, `InformedStar`).
//! 5. Stop rule: the budget (iterations, checks: deterministic), the wall-clock cap (`Time`),
//!    or `Converged`: the cost is within 1e-9 (relative) of the straight-line lower bound,
//!    or has not improved by more than `stall_tolerance` for `stall_iterations` iterations.

use std::time::Instant;

use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use shm_types::TerminatedBy;

use crate::error::PlannerError;
use crate::informed::InformedSet;
use crate::options::{Algorithm, CostPoint, Failure, PlanOutcome, PlannerOptions, Stats};
use crate::simplify::simplify;
use crate::space::{
    Checker, Exhausted, Space, bisection_order, distance, interpolate, required_radius,
};
use crate::tree::Tree;

/// Tolerance on joint limits for start and goal (the schema's 1e-9).
pub const LIMIT_TOLERANCE: f64 = 1e-9;

/// Walk states are spaced by `res * (1 - WALK_SHRINK)`, so that an edge between walk
/// states `k` steps apart has `ceil(L/res) = k` exactly despite rounding.
const WALK_SHRINK: f64 = 1e-9;

/// The RRT-Connect step as a multiple of `range` (RRT* steers by `range` itself). Measured
/// on the fixture suite (checks to the first solution, median of 105 runs per category):
/// 1.25 gives several_spheres 474 / narrow_passage 257 / handoff_dual 360, against
/// 541 / 239 / 298 at 1.0 and 457 / 301 / 378 at 1.5 (OMPL RRTConnect: 523 / 691 / 491).
const CONNECT_RANGE: f64 = 1.25;

/// Plan from `start` to `goal` in `space`.
///
/// # Returns
/// A [`PlanOutcome`]: the raw path and its cost, the simplified path, statistics and, when
/// no path is returned, a [`Failure`] naming the cause. `Err` only for malformed input
/// (wrong dimensions, non-finite values, bad options).
///
/// # Behavior
/// Deterministic for a given space, start, goal, options and seed unless the time limit
/// cuts the run (then `stats.terminated_by` is `Time`). See the module docs for the steps.
///
/// # Performance
/// Dominated by validity checks; the tree costs `O(log n)` per nearest query (kd-tree).
pub fn plan<S: Space + ?Sized>(
    space: &S,
    start: &[f64],
    goal: &[f64],
    opts: &PlannerOptions,
) -> Result<PlanOutcome, PlannerError> {
    let dim = space.dim();
    validate_input(space, start, goal, opts)?;
    let t0 = Instant::now();
    let mut s = Search::new(space, start, goal, opts, t0);
    let result = s.run();
    let planning_time = t0.elapsed().as_secs_f64();
    let (path, failure, terminated_by) = result;
    let mut stats = Stats {
        iterations: s.iterations,
        tree_size: s.tree_size,
        validity_checks: s.chk.checks,
        checks_to_first_solution: s.first.map(|f| f.1),
        time_to_first_solution: s.first.map(|f| f.0),
        planning_time,
        terminated_by,
        cost_trace: s.trace,
    };
    if path.is_none() {
        stats.checks_to_first_solution = None;
        stats.time_to_first_solution = None;
    }
    let cost = path
        .as_ref()
        .map(|p| crate::space::path_cost(space.weights(), p));
    let simplified = match (&path, opts.simplify) {
        (Some(p), true) => Some(simplify(space, p, opts.seed ^ 0x5eed_5eed, dim)),
        _ => None,
    };
    Ok(PlanOutcome {
        path,
        cost,
        simplified,
        failure,
        stats,
    })
}

fn validate_input<S: Space + ?Sized>(
    space: &S,
    start: &[f64],
    goal: &[f64],
    opts: &PlannerOptions,
) -> Result<(), PlannerError> {
    let dim = space.dim();
    if dim == 0
        || space.lower().len() != dim
        || space.upper().len() != dim
        || space.weights().len() != dim
    {
        return Err(PlannerError::BadSpace {
            dim,
            reason: "limits and weights must have dim entries".into(),
        });
    }
    if !(space.resolution() > 0.0 && space.resolution().is_finite()) {
        return Err(PlannerError::BadSpace {
            dim,
            reason: format!("resolution {} must be > 0", space.resolution()),
        });
    }
    for i in 0..dim {
        let (lo, hi, w) = (space.lower()[i], space.upper()[i], space.weights()[i]);
        if !(lo.is_finite() && hi.is_finite() && lo <= hi && w > 0.0 && w.is_finite()) {
            return Err(PlannerError::BadSpace {
                dim,
                reason: format!("joint {i}: limits [{lo}, {hi}], weight {w}"),
            });
        }
    }
    for (what, v) in [("start", start), ("goal", goal)] {
        if v.len() != dim {
            return Err(PlannerError::Dimension {
                what,
                expected: dim,
                got: v.len(),
            });
        }
        if let Some(i) = v.iter().position(|x| !x.is_finite()) {
            return Err(PlannerError::NonFinite { what, index: i });
        }
    }
    let bad = |name: &'static str, v: f64, ok: bool| {
        if ok {
            Ok(())
        } else {
            Err(PlannerError::BadOption { name, value: v })
        }
    };
    bad(
        "goal_bias",
        opts.goal_bias,
        (0.0..=1.0).contains(&opts.goal_bias),
    )?;
    bad(
        "heuristic_bias",
        opts.heuristic_bias,
        (0.0..=1.0).contains(&opts.heuristic_bias),
    )?;
    bad(
        "goal_bias + heuristic_bias",
        opts.goal_bias + opts.heuristic_bias,
        opts.goal_bias + opts.heuristic_bias <= 1.0,
    )?;
    bad(
        "rewire_factor",
        opts.rewire_factor,
        opts.rewire_factor > 0.0 && opts.rewire_factor.is_finite(),
    )?;
    if let Some(r) = opts.range {
        bad("range", r, r > 0.0 && r.is_finite())?;
    }
    Ok(())
}

fn outside_limits<S: Space + ?Sized>(space: &S, q: &[f64]) -> Option<(usize, f64, f64, f64)> {
    (0..q.len()).find_map(|i| {
        let (lo, hi) = (space.lower()[i], space.upper()[i]);
        if q[i] < lo - LIMIT_TOLERANCE || q[i] > hi + LIMIT_TOLERANCE {
            Some((i, q[i], lo, hi))
        } else {
            None
        }
    })
}

/// Volume of the unit ball in `d` dimensions.
pub(crate) fn unit_ball_volume(d: usize) -> f64 {
    // V_0 = 1, V_1 = 2, V_d = 2π/d V_{d-2}.
    let mut v = [1.0, 2.0];
    for k in 2..=d {
        v[k % 2] *= 2.0 * std::f64::consts::PI / k as f64;
    }
    v[d % 2]
}

type RunResult = (Option<Vec<Vec<f64>>>, Option<Failure>, TerminatedBy);

/// The state of one run.
struct Search<'a, S: Space + ?Sized> {
    space: &'a S,
    chk: Checker<'a, S>,
    opts: &'a PlannerOptions,
    rng: ChaCha8Rng,
    w: Vec<f64>,
    /// Sampling box (limits shrunk by the margin).
    slo: Vec<f64>,
    shi: Vec<f64>,
    start: Vec<f64>,
    goal: Vec<f64>,
    range: f64,
    /// The RRT-Connect step ([`CONNECT_RANGE`] × `range`).
    connect_range: f64,
    res: f64,
    t0: Instant,
    iterations: u64,
    tree_size: u64,
    /// (seconds, checks) at the first solution.
    first: Option<(f64, u64)>,
    trace: Vec<CostPoint>,
    /// Karaman–Frazzoli γ (already multiplied by the rewire factor).
    gamma: f64,
    /// The informed sets' geometry (`None` when start and goal coincide).
    informed_set: Option<InformedSet>,
}

impl<'a, S: Space + ?Sized> Search<'a, S> {
    fn new(
        space: &'a S,
        start: &[f64],
        goal: &[f64],
        opts: &'a PlannerOptions,
        t0: Instant,
    ) -> Self {
        let dim = space.dim();
        let w = space.weights().to_vec();
        let margin = space.limit_margin();
        let mut slo = space.lower().to_vec();
        let mut shi = space.upper().to_vec();
        for i in 0..dim {
            let m = margin / w[i];
            if shi[i] - slo[i] > 2.0 * m {
                slo[i] += m;
                shi[i] -= m;
            }
        }
        let diameter = (0..dim)
            .map(|i| (w[i] * (shi[i] - slo[i])).powi(2))
            .sum::<f64>()
            .sqrt();
        let range = opts.range.unwrap_or(0.2 * diameter).max(space.resolution());
        let d = dim as f64;
        let measure: f64 = (0..dim)
            .map(|i| (w[i] * (shi[i] - slo[i])).max(1e-12))
            .product();
        let gamma = opts.rewire_factor
            * 2.0
            * (1.0 + 1.0 / d).powf(1.0 / d)
            * (measure / unit_ball_volume(dim)).powf(1.0 / d);
        let informed_set = InformedSet::new(start, goal, &w, &slo, &shi);
        Search {
            informed_set,
            space,
            chk: Checker::new(space, opts.budget.max_checks),
            opts,
            rng: ChaCha8Rng::seed_from_u64(opts.seed),
            w,
            slo,
            shi,
            start: start.to_vec(),
            goal: goal.to_vec(),
            range,
            connect_range: CONNECT_RANGE * range,
            res: space.resolution(),
            t0,
            iterations: 0,
            tree_size: 0,
            first: None,
            trace: Vec::new(),
            gamma,
        }
    }

    fn d(&self, a: &[f64], b: &[f64]) -> f64 {
        distance(&self.w, a, b)
    }

    /// What ends the run now, if anything (checked once per iteration).
    fn stop(&self) -> Option<TerminatedBy> {
        if self.chk.exhausted() {
            return Some(TerminatedBy::Checks);
        }
        if self
            .opts
            .budget
            .max_iterations
            .is_some_and(|m| self.iterations >= m)
        {
            return Some(TerminatedBy::Iterations);
        }
        // A termination signal (SIGTERM to the daemon) cuts planning like the wall clock,
        // so that the daemon exits promptly.
        if shm_types::shutdown::requested()
            || self
                .opts
                .budget
                .time_limit
                .is_some_and(|t| self.t0.elapsed() >= t)
        {
            return Some(TerminatedBy::Time);
        }
        None
    }

    fn record(&mut self, cost: f64) {
        let t = self.t0.elapsed().as_secs_f64();
        if self.first.is_none() {
            self.first = Some((t, self.chk.checks));
        }
        self.trace.push(CostPoint {
            t,
            checks: self.chk.checks,
            cost,
        });
    }

    fn uniform(&mut self, out: &mut [f64]) {
        for (i, o) in out.iter_mut().enumerate() {
            *o = if self.shi[i] > self.slo[i] {
                self.rng.random_range(self.slo[i]..=self.shi[i])
            } else {
                self.slo[i]
            };
        }
    }

    fn steer(&self, from: &[f64], to: &[f64], max: f64, out: &mut [f64]) {
        let l = self.d(from, to);
        if l <= max {
            out.copy_from_slice(to);
        } else {
            interpolate(from, to, max / l, out);
        }
    }

    fn run(&mut self) -> RunResult {
        let space = self.space;
        if let Some((joint, value, lo, hi)) = outside_limits(space, &self.start) {
            return (
                None,
                Some(Failure::StartOutsideLimits {
                    joint,
                    value,
                    lo,
                    hi,
                }),
                TerminatedBy::NotRun,
            );
        }
        if let Some((joint, value, lo, hi)) = outside_limits(space, &self.goal) {
            return (
                None,
                Some(Failure::GoalOutsideLimits {
                    joint,
                    value,
                    lo,
                    hi,
                }),
                TerminatedBy::NotRun,
            );
        }
        let start = self.start.clone();
        let goal = self.goal.clone();
        // The direct edge: start, goal, then the interior (n + 1 checks in all).
        match self.chk.state(&start) {
            Ok(true) => {}
            Ok(false) => {
                let detail = space.report(&start).detail;
                return (
                    None,
                    Some(Failure::StartInCollision { detail }),
                    TerminatedBy::NotRun,
                );
            }
            Err(_) => return self.no_solution(None, TerminatedBy::Checks),
        }
        match self.chk.state(&goal) {
            Ok(true) => {}
            Ok(false) => {
                let detail = space.report(&goal).detail;
                return (
                    None,
                    Some(Failure::GoalInCollision { detail }),
                    TerminatedBy::NotRun,
                );
            }
            Err(_) => return self.no_solution(None, TerminatedBy::Checks),
        }
        match self.chk.rest(&start, &goal) {
            Ok(true) => {
                let c = self.d(&start, &goal);
                self.record(c);
                self.tree_size = 2;
                return (Some(vec![start, goal]), None, TerminatedBy::Direct);
            }
            Ok(false) => {}
            Err(_) => return self.no_solution(None, TerminatedBy::Checks),
        }
        let tree = match self.opts.algorithm {
            Algorithm::ConnectStar | Algorithm::Connect => match self.connect() {
                Ok((tree, goal_id)) => {
                    if self.opts.algorithm == Algorithm::Connect {
                        self.tree_size = tree.len() as u64;
                        return (Some(tree.states(goal_id)), None, TerminatedBy::Converged);
                    }
                    (tree, Some(goal_id))
                }
                Err((tree, why)) => return self.no_solution(Some(&tree), why),
            },
            Algorithm::Star | Algorithm::InformedStar => (Tree::new(&start, &self.w), None),
        };
        let informed = matches!(
            self.opts.algorithm,
            Algorithm::ConnectStar | Algorithm::InformedStar
        );
        let (tree, goal_id, why) = self.star(tree.0, tree.1, informed);
        self.tree_size = tree.len() as u64;
        match goal_id {
            Some(g) => (Some(tree.states(g)), None, why),
            None => self.no_solution(Some(&tree), why),
        }
    }

    fn no_solution(&mut self, tree: Option<&Tree>, why: TerminatedBy) -> RunResult {
        let closest = tree.map_or(self.d(&self.start, &self.goal), |t| {
            (0..t.len() as u32)
                .map(|i| self.d(t.q(i), &self.goal))
                .fold(f64::INFINITY, f64::min)
        });
        if let Some(t) = tree {
            self.tree_size = self.tree_size.max(t.len() as u64);
        }
        let failure = Failure::NoSolution {
            tree_size: self.tree_size,
            closest_approach: closest,
        };
        (None, Some(failure), why)
    }

    /// Walk from node `from` of `tree` towards `target`, checking states spaced by the
    /// resolution and keeping the valid prefix; a node is placed at least every `range`.
    ///
    /// `to_node`: the target is a node of the other tree (valid, counted when it was added):
    /// it is not checked again and does not become a node of this tree. Otherwise a reached
    /// target becomes a node and `last` is it.
    ///
    /// # Returns
    /// `(last, reached)`: the last node of the walk (or `from`) and whether `target` itself
    /// was reached (the edge `last`–`target` is then valid and shorter than the resolution).
    fn walk(
        &mut self,
        tree: &mut Tree,
        from: u32,
        target: &[f64],
        to_node: bool,
    ) -> Result<(u32, bool), Exhausted> {
        if self.chk.space.certifies_edges() {
            return self.walk_certified(tree, from, target, !to_node);
        }
        let a = tree.q(from).to_vec();
        let len = self.d(&a, target);
        let h = self.res * (1.0 - WALK_SHRINK);
        // Interior walk states p_1..p_m, then the target.
        let m = if len <= h {
            0
        } else {
            ((len / h).ceil() as usize).saturating_sub(1)
        };
        let every = ((self.connect_range / h).floor() as usize).max(1);
        // States 1..=m are the interior walk states, state m + 1 is the target. They are
        // checked in steps of `every` states (one node spacing), as OMPL's RRT-Connect grows
        // by steps of its range: a step's last state first, then its interior in bisection
        // order, and a step with an invalid state is refused whole. Most refused steps are
        // refused by their end or their mid-point, for one or two checks. Measured on
        // several_spheres (checks to the first solution, before balancing and the 1.25
        // step): median 605 over 105 runs, where a walk that checked in order and kept the
        // valid prefix had per-problem medians of 230 / 1039 / 1897 / 1534 / 686.
        // The start state is a tree node, valid and counted when it was added.
        let mut last = from;
        let mut p = vec![0.0; a.len()];
        let mut order = Vec::new();
        let state = |i: usize, p: &mut [f64]| {
            if i > m {
                p.copy_from_slice(target);
            } else {
                interpolate(&a, target, (i as f64 * h) / len, p);
            }
        };
        let mut i = 1;
        loop {
            let end = (i + every - 1).min(m + 1);
            state(end, &mut p);
            // The target of a walk to the other tree's node is known to be valid.
            let valid = (end > m && to_node) || self.chk.state(&p)?;
            if !valid {
                return Ok((last, false));
            }
            // The step runs from state i - 1 (the node `last`) to `end`.
            bisection_order(end + 1 - i, &mut order);
            for &k in &order {
                state(i - 1 + k, &mut p);
                if !self.chk.state(&p)? {
                    return Ok((last, false));
                }
            }
            if end > m {
                // The target is reached. Without it as a node, the last interior state is
                // one, so that the edge from `last` to the target is shorter than `res`.
                if !to_node {
                    last = tree.add(target, last);
                } else if end > i {
                    state(m, &mut p);
                    last = tree.add(&p, last);
                }
                return Ok((last, true));
            }
            state(end, &mut p);
            last = tree.add(&p, last);
            i = end + 1;
        }
    }

    /// [`Self::walk`] in a certifying space: conservative advancement from node `from`
    /// towards `target` (each state's free radius says how far the next may be), nodes
    /// every `range` of certified length. On a failed state the walk keeps what is
    /// certified, backing off a quarter of `range` from the failure (a node right at the
    /// boundary faces it, and extensions from it fail at once).
    fn walk_certified(
        &mut self,
        tree: &mut Tree,
        from: u32,
        target: &[f64],
        add_target: bool,
    ) -> Result<(u32, bool), Exhausted> {
        let a = tree.q(from).to_vec();
        let len = self.d(&a, target);
        let mut p = vec![0.0; a.len()];
        let mut last = from;
        let mut last_s = 0.0;
        // Covered (certified) arc length from `a`.
        let mut s: f64 = 0.0;
        loop {
            // Nodes every `range` of what is certified (not at the target: it is added below).
            while last_s + self.connect_range < s.min(len) {
                last_s += self.connect_range;
                interpolate(&a, target, last_s / len, &mut p);
                last = tree.add(&p, last);
            }
            if s >= len {
                break;
            }
            interpolate(&a, target, s / len, &mut p);
            let r = self.chk.radius(&p, len - s)?;
            if r <= 0.0 || r < required_radius(s.min(len - s), self.res) {
                let back = s - 0.25 * self.connect_range;
                if back > last_s {
                    interpolate(&a, target, back / len, &mut p);
                    last = tree.add(&p, last);
                }
                return Ok((last, false));
            }
            s += r;
        }
        if add_target {
            last = tree.add(target, last);
        }
        Ok((last, true))
    }

    /// RRT-Connect. On success, the merged tree rooted at the start and the goal's node id.
    #[allow(clippy::result_large_err)] // internal, called once per run
    fn connect(&mut self) -> Result<(Tree, u32), (Tree, TerminatedBy)> {
        let mut trees = [
            Tree::new(&self.start, &self.w),
            Tree::new(&self.goal, &self.w),
        ];
        let dim = self.start.len();
        let mut x = vec![0.0; dim];
        let mut target = vec![0.0; dim];
        let mut a = 0usize;
        loop {
            if let Some(why) = self.stop() {
                let [t0, t1] = trees;
                self.tree_size = (t0.len() + t1.len()) as u64;
                return Err((t0, why));
            }
            self.iterations += 1;
            self.uniform(&mut x);
            let b = 1 - a;
            let Some((near, _)) = trees[a].kd.nearest(&x) else {
                continue;
            };
            self.steer(trees[a].q(near), &x, self.connect_range, &mut target);
            let step = self.walk(&mut trees[a], near, &target, false);
            let (last, _) = match step {
                Ok(v) => v,
                Err(_) => continue, // the stop check above ends the run
            };
            if last != near {
                let xnew = trees[a].q(last).to_vec();
                let Some((nb, _)) = trees[b].kd.nearest(&xnew) else {
                    continue;
                };
                if let Ok((lb, true)) = self.walk(&mut trees[b], nb, &xnew, true) {
                    {
                        let [mut t0, t1] = trees;
                        // Join through the edge (a: last) – (b: lb).
                        let (s_node, g_node) = if a == 0 { (last, lb) } else { (lb, last) };
                        self.tree_size = (t0.len() + t1.len()) as u64;
                        let map = t0.graft(s_node, &t1, g_node);
                        let goal_id = map[0];
                        let c = t0.cost[goal_id as usize];
                        self.record(c);
                        return Ok((t0, goal_id));
                    }
                }
            }
            // Grow the smaller tree next (balanced RRT-Connect): measured on several_spheres,
            // 541 checks to the first solution (median of 105 runs) against 605 alternating.
            a = usize::from(trees[1].len() < trees[0].len());
        }
    }

    /// A uniform sample of the informed set of `c_best` within the sampling box
    /// ([`InformedSet`]), or of the whole box when there is no focal axis or no sampler
    /// found one.
    fn informed(&mut self, c_best: f64, out: &mut [f64]) {
        let found = c_best.is_finite()
            && self.informed_set.as_mut().is_some_and(|set| {
                // The fixed joints stay at their one value; `sample` writes the free ones.
                out.copy_from_slice(&self.slo);
                set.sample(&mut self.rng, c_best, out)
            });
        if !found {
            self.uniform(out);
        }
    }

    /// The Karaman–Frazzoli radius for `n` nodes. With a solution of cost `c_best`, the
    /// measure of the space is replaced by that of the informed set when smaller (Gammell
    /// et al.): the tree's nodes concentrate there, and the box measure would give a radius
    /// holding most of the tree.
    fn radius(&self, n: usize, c_best: f64) -> f64 {
        let n = n.max(2) as f64;
        let dim = self.start.len();
        let d = dim as f64;
        let mut gamma = self.gamma;
        let c_min = self.d(&self.start, &self.goal);
        if c_best.is_finite() && c_min > 0.0 {
            let r1 = 0.5 * c_best;
            let r2 = 0.5 * (c_best * c_best - c_min * c_min).max(0.0).sqrt();
            // (ζ_d r1 r2^(d-1) / ζ_d)^(1/d): the unit-ball volume cancels.
            let inf = (r1 * r2.powi(dim as i32 - 1)).powf(1.0 / d);
            let boxed =
                self.gamma / (self.opts.rewire_factor * 2.0 * (1.0 + 1.0 / d).powf(1.0 / d));
            if inf < boxed {
                gamma *= inf / boxed;
            }
        }
        (gamma * (n.ln() / n).powf(1.0 / d)).min(self.range)
    }

    /// RRT* improvement (or search, without an initial solution).
    fn star(
        &mut self,
        mut tree: Tree,
        mut goal_id: Option<u32>,
        informed: bool,
    ) -> (Tree, Option<u32>, TerminatedBy) {
        let dim = self.start.len();
        let c_min = self.d(&self.start, &self.goal);
        let mut x_rand = vec![0.0; dim];
        let mut x_new = vec![0.0; dim];
        let mut near: Vec<u32> = Vec::new();
        let mut cands: Vec<(f64, u32)> = Vec::new();
        let mut closest: (f64, u32) = (self.d(tree.q(0), &self.goal), 0);
        for i in 1..tree.len() as u32 {
            let dg = self.d(tree.q(i), &self.goal);
            if dg < closest.0 {
                closest = (dg, i);
            }
        }
        let mut best = goal_id.map_or(f64::INFINITY, |g| tree.cost[g as usize]);
        let mut last_progress_iter = self.iterations;
        let mut progress_ref = best;
        loop {
            if let Some(why) = self.stop() {
                return (tree, goal_id, why);
            }
            if goal_id.is_some() {
                if best <= c_min * (1.0 + 1e-9) {
                    return (tree, goal_id, TerminatedBy::Converged);
                }
                if self.iterations - last_progress_iter >= self.opts.stall_iterations {
                    return (tree, goal_id, TerminatedBy::Converged);
                }
            }
            self.iterations += 1;
            // Sample.
            let mut heuristic_step = false;
            if goal_id.is_some() && informed {
                self.informed(best, &mut x_rand);
            } else {
                let u: f64 = self.rng.random();
                if goal_id.is_none() && u < self.opts.goal_bias {
                    x_rand.copy_from_slice(&self.goal);
                } else if goal_id.is_none() && u < self.opts.goal_bias + self.opts.heuristic_bias {
                    // Cost-to-go bias: extend the node nearest the goal towards the goal.
                    x_rand.copy_from_slice(&self.goal);
                    heuristic_step = true;
                } else {
                    self.uniform(&mut x_rand);
                }
            }
            let nearest = if heuristic_step {
                closest.1
            } else {
                match tree.kd.nearest(&x_rand) {
                    Some((i, _)) => i,
                    None => continue,
                }
            };
            self.steer(tree.q(nearest), &x_rand, self.range, &mut x_new);
            if self.d(tree.q(nearest), &x_new) < 1e-12 {
                continue;
            }
            let is_goal = x_new == self.goal;
            let h_new = self.d(&x_new, &self.goal);
            let g_new = self.d(&self.start, &x_new);
            if best.is_finite() && g_new + h_new >= best {
                continue; // cannot lie on a better path
            }
            // Choose parent: candidates by cost through them, first valid edge wins.
            let r = self.radius(tree.len() + 1, best);
            tree.kd.within(&x_new, r, &mut near);
            if !near.contains(&nearest) {
                near.push(nearest);
            }
            cands.clear();
            for &c in &near {
                let cost = tree.cost[c as usize] + self.d(tree.q(c), &x_new);
                cands.push((cost, c));
            }
            cands.sort_by(|a, b| a.0.total_cmp(&b.0).then(a.1.cmp(&b.1)));
            let existing_goal = if is_goal { goal_id } else { None };
            let mut parent = None;
            for &(cost, c) in &cands {
                if let Some(g) = existing_goal {
                    if cost >= tree.cost[g as usize] {
                        break; // sorted: no later candidate improves the goal either
                    }
                    if tree.is_ancestor(g, c) {
                        continue;
                    }
                }
                if best.is_finite() && cost + h_new >= best {
                    break; // sorted: no later candidate can help either
                }
                match self.chk.state(&x_new) {
                    Ok(true) => {}
                    Ok(false) | Err(_) => break,
                }
                let q_c = tree.q(c).to_vec();
                // The edge: x_new (just checked), the candidate, then the rest.
                match self.chk.state(&q_c).and_then(|ok| {
                    if ok {
                        self.chk.rest(&q_c, &x_new)
                    } else {
                        Ok(false)
                    }
                }) {
                    Ok(true) => {
                        parent = Some((c, cost));
                        break;
                    }
                    Ok(false) => {}
                    Err(_) => break,
                }
            }
            let Some((p, cost_new)) = parent else {
                continue;
            };
            let new_id = match existing_goal {
                Some(g) => {
                    tree.reparent(g, p, cost_new);
                    g
                }
                None => tree.add_with_cost(&x_new, p, cost_new),
            };
            if existing_goal.is_none() {
                if is_goal {
                    goal_id = Some(new_id);
                }
                if h_new < closest.0 {
                    closest = (h_new, new_id);
                }
                // Rewire the neighbours through the new node.
                for &nb in &near {
                    if nb == p {
                        continue;
                    }
                    let q_nb = tree.q(nb).to_vec();
                    let via = cost_new + self.d(&x_new, &q_nb);
                    // (An ancestor of the new node cannot pass this test: costs only grow
                    // along a branch.)
                    if via >= tree.cost[nb as usize] - 1e-12 {
                        continue;
                    }
                    match self.chk.edge(&x_new, &q_nb) {
                        Ok(true) => tree.reparent(nb, new_id, via),
                        Ok(false) => {}
                        Err(_) => break,
                    }
                }
                // Without a solution, try the goal from the new node.
                let goal = self.goal.clone();
                if goal_id.is_none()
                    && !is_goal
                    && h_new <= self.range
                    && let Ok(true) = self.chk.edge(&x_new, &goal)
                {
                    goal_id = Some(tree.add_with_cost(&goal, new_id, cost_new + h_new));
                }
            }
            if let Some(g) = goal_id {
                let c = tree.cost[g as usize];
                if c < best {
                    best = c;
                    self.record(c);
                    if c < progress_ref * (1.0 - self.opts.stall_tolerance)
                        || !progress_ref.is_finite()
                    {
                        progress_ref = c;
                        last_progress_iter = self.iterations;
                    }
                }
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn unit_ball_volumes() {
        assert!((unit_ball_volume(2) - std::f64::consts::PI).abs() < 1e-12);
        assert!((unit_ball_volume(3) - 4.0 / 3.0 * std::f64::consts::PI).abs() < 1e-12);
        assert!((unit_ball_volume(4) - std::f64::consts::PI.powi(2) / 2.0).abs() < 1e-12);
    }
}
