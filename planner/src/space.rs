//! The state space the search runs in: dimensions, limits, metric, and state validity.
//!
//! The RRT* core knows nothing about robots. Everything it needs about the world goes
//! through [`Space`]: the box it samples, the weighted metric it measures with, the
//! resolution at which edges are validated and the one state-validity function whose calls
//! are counted. Two spaces implement it: [`crate::world_space::WorldSpace`] (the sim-bridge
//! world model: one arm or both arms, jaws included, corridor inflation) and
//! [`crate::bench_geometry::BenchSpace`] (the capsule geometry of the planning fixtures).

/// What a detailed validity check found about one state.
#[derive(Debug, Clone, PartialEq)]
pub struct StateReport {
    /// Whether the state is valid.
    pub valid: bool,
    /// Human-readable cause when invalid (the colliding pair, or the violated limit), e.g.
    /// `gripper_arm.shaft hits sphere s1 (-2.31 mm)`.
    pub detail: String,
    /// Least signed clearance (m) over the checked pairs, `+inf` when nothing was checked.
    pub clearance: f64,
}

/// A joint space with a validity checker.
///
/// # Behavior
/// `is_valid` must be a pure function of `q` (no hidden state), so that a plan is a pure
/// function of the problem, the seed and the budget. It must include the joint-limit test.
pub trait Space {
    /// Number of dimensions.
    fn dim(&self) -> usize;
    /// Lower joint limits (`dim` values).
    fn lower(&self) -> &[f64];
    /// Upper joint limits (`dim` values).
    fn upper(&self) -> &[f64];
    /// Metric weights (`dim` values, > 0): `d(a, b) = sqrt(Σ (w_i (a_i - b_i))²)`.
    fn weights(&self) -> &[f64];
    /// Largest weighted distance between consecutive checked states of an edge (> 0).
    fn resolution(&self) -> f64;
    /// Weighted margin by which sampling stays inside the limits (the corridor's δ, so that
    /// the executed trajectory near a sampled waypoint stays within the limits). Default 0.
    fn limit_margin(&self) -> f64 {
        0.0
    }
    /// The one state-validity function (limits and collision). The planner counts its calls.
    fn is_valid(&self, q: &[f64]) -> bool;
    /// Whether edges are certified continuously with [`Space::free_radius`] instead of being
    /// sampled at [`Space::resolution`]. Default `false`.
    fn certifies_edges(&self) -> bool {
        false
    }
    /// A weighted radius `r` such that every state within `r` of `q` is free of collision
    /// (the limits are a box, convex, so a segment between valid states stays within them);
    /// `0` when `q` is invalid or too close to a contact to certify. A positive radius is at
    /// least a fixed floor, so that a certificate ends. Only called when
    /// [`Space::certifies_edges`]; it is then the counted validity function of edges (one
    /// call, one check) and `free_radius(q, _) > 0` must imply `is_valid(q)`. A radius of
    /// `cap` is enough for the caller: the result may stop there (at most `cap`, or 0).
    fn free_radius(&self, q: &[f64], cap: f64) -> f64 {
        let _ = (q, cap);
        0.0
    }
    /// A detailed check for failure reports (not counted). The default only says valid or
    /// not.
    fn report(&self, q: &[f64]) -> StateReport {
        let valid = self.is_valid(q);
        StateReport {
            valid,
            detail: if valid {
                String::new()
            } else {
                "in collision".to_string()
            },
            clearance: f64::INFINITY,
        }
    }
}

/// Weighted distance between two states.
#[inline]
pub fn distance(w: &[f64], a: &[f64], b: &[f64]) -> f64 {
    let mut s = 0.0;
    for i in 0..a.len() {
        let d = w[i] * (a[i] - b[i]);
        s += d * d;
    }
    s.sqrt()
}

/// `out = a + t (b - a)`.
#[inline]
pub fn interpolate(a: &[f64], b: &[f64], t: f64, out: &mut [f64]) {
    for i in 0..a.len() {
        out[i] = a[i] + t * (b[i] - a[i]);
    }
}

/// Number of equal steps an edge of length `len` is checked with: `ceil(len / res)`, at
/// least 1 (the endpoints are always checked).
#[inline]
pub fn edge_steps(len: f64, res: f64) -> usize {
    let n = (len / res).ceil();
    if n.is_finite() && n >= 1.0 {
        // Lengths are bounded by the space's diameter over its resolution; a value beyond
        // usize would be a degenerate space and is saturated.
        n.min(1e12) as usize
    } else {
        1
    }
}

/// The `i`-th index of a bisection order over `1..n` (interior states of an edge with `n`
/// steps): mid-point first, then the quarter points, ... Each index appears once.
///
/// Collisions are usually in the interior, so this order finds them with few checks.
pub(crate) fn bisection_order(n: usize, out: &mut Vec<usize>) {
    out.clear();
    if n < 2 {
        return;
    }
    // Breadth-first over intervals (lo, hi) of indices, checking their mid-points.
    let mut queue: std::collections::VecDeque<(usize, usize)> = std::collections::VecDeque::new();
    queue.push_back((0, n));
    while let Some((lo, hi)) = queue.pop_front() {
        if hi - lo < 2 {
            continue;
        }
        let mid = lo + (hi - lo) / 2;
        out.push(mid);
        queue.push_back((lo, mid));
        queue.push_back((mid, hi));
    }
}

/// How fast the least admissible free radius grows with the arc length from the nearer end of
/// an edge (see [`required_radius`]).
pub const NEAR_END_SLOPE: f64 = 0.05;

/// The least free radius a state of a certified edge must have, at weighted arc length `e`
/// from the nearer end of the edge: `min(NEAR_END_SLOPE · e, res / 2)`.
///
/// The interior of an edge must clear by the bound of half a resolution step, as a sampled
/// check at `res` would require of every sample. Only near its ends, where a waypoint may be
/// a deliberately tight pose (a grasp, paper_literal's goal), may it come closer. Without
/// this floor an edge that slides along an obstacle at a tiny clearance would need steps of
/// that tiny size all the way.
#[inline]
pub fn required_radius(e: f64, res: f64) -> f64 {
    (NEAR_END_SLOPE * e).min(res)
}

/// Why a counted check could not complete.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Exhausted {
    /// The validity-check budget is spent.
    Checks,
}

/// A [`Space`] with a counter on its validity function and an optional budget.
#[derive(Debug)]
pub struct Checker<'a, S: Space + ?Sized> {
    /// The space.
    pub space: &'a S,
    /// Validity checks made so far.
    pub checks: u64,
    /// Stop after this many checks.
    pub budget: Option<u64>,
    buf: Vec<f64>,
    order: Vec<usize>,
    gaps: Vec<(f64, f64)>,
}

impl<'a, S: Space + ?Sized> Checker<'a, S> {
    /// A counter starting at zero.
    pub fn new(space: &'a S, budget: Option<u64>) -> Self {
        Checker {
            space,
            checks: 0,
            budget,
            buf: vec![0.0; space.dim()],
            order: Vec::new(),
            gaps: Vec::new(),
        }
    }

    /// Whether the budget is spent. A termination signal (SIGTERM to the daemon) counts as
    /// spent too, so that every search and shortcut loop ends promptly.
    #[inline]
    pub fn exhausted(&self) -> bool {
        self.budget.is_some_and(|b| self.checks >= b) || shm_types::shutdown::requested()
    }

    /// One counted state check; `Err` when the budget is spent (the state is not checked).
    #[inline]
    pub fn state(&mut self, q: &[f64]) -> Result<bool, Exhausted> {
        if self.exhausted() {
            return Err(Exhausted::Checks);
        }
        self.checks += 1;
        Ok(self.space.is_valid(q))
    }

    /// One counted free-radius query (see [`Space::free_radius`]).
    #[inline]
    pub fn radius(&mut self, q: &[f64], cap: f64) -> Result<f64, Exhausted> {
        if self.exhausted() {
            return Err(Exhausted::Checks);
        }
        self.checks += 1;
        Ok(self.space.free_radius(q, cap))
    }

    /// Check the straight edge `a`–`b`.
    ///
    /// - Sampled spaces: at the space's resolution, `n = ceil(L/res)` equal steps, all
    ///   `n + 1` states including both endpoints, `b` first, then `a`, then the interior in
    ///   bisection order. Stops at the first invalid state.
    /// - Certifying spaces: [`Checker::certify`].
    ///
    /// # Returns
    /// `Ok(true)` if every state is valid, `Ok(false)` at the first invalid one, `Err` if the
    /// budget ran out first (treat as "unknown": do not use the edge).
    pub fn edge(&mut self, a: &[f64], b: &[f64]) -> Result<bool, Exhausted> {
        if self.space.certifies_edges() {
            return self.certify(a, b);
        }
        let len = distance(self.space.weights(), a, b);
        let n = edge_steps(len, self.space.resolution());
        if !self.state(b)? || !self.state(a)? {
            return Ok(false);
        }
        self.interior(a, b, n)
    }

    /// The rest of an edge whose endpoints were checked as states: the interior at the
    /// resolution (sampled spaces), or the whole certificate (certifying spaces).
    pub fn rest(&mut self, a: &[f64], b: &[f64]) -> Result<bool, Exhausted> {
        if self.space.certifies_edges() {
            return self.certify(a, b);
        }
        let n = edge_steps(
            distance(self.space.weights(), a, b),
            self.space.resolution(),
        );
        self.interior(a, b, n)
    }

    /// Certify the edge `a`–`b` with free balls: a state at arc length `s` with free radius
    /// `r` covers `[s - r, s + r]`. The ends first, then the middle of each stretch not yet
    /// covered (breadth-first, so that a collision in the middle is found early), until
    /// nothing is left. Every state of the segment, not only samples, is then valid. A
    /// radius of 0 (a contact, or too close to one to certify) fails, and so does one below
    /// [`required_radius`] unless it covers its stretch.
    pub fn certify(&mut self, a: &[f64], b: &[f64]) -> Result<bool, Exhausted> {
        let len = distance(self.space.weights(), a, b);
        let res = self.space.resolution();
        let rb = self.radius(b, len)?;
        if rb <= 0.0 {
            return Ok(false);
        }
        let ra = self.radius(a, len - rb)?;
        if ra <= 0.0 {
            return Ok(false);
        }
        let mut gaps = std::mem::take(&mut self.gaps);
        let mut buf = std::mem::take(&mut self.buf);
        gaps.clear();
        if ra < len - rb {
            gaps.push((ra, len - rb));
        }
        let mut result = Ok(true);
        let mut next = 0;
        while next < gaps.len() {
            let (lo, hi) = gaps[next];
            next += 1;
            let (mid, half) = (0.5 * (lo + hi), 0.5 * (hi - lo));
            interpolate(a, b, mid / len, &mut buf);
            match self.radius(&buf, half) {
                Ok(r) if r >= half => {}
                Ok(r) if r > 0.0 && r >= required_radius(mid.min(len - mid), res) => {
                    gaps.push((lo, mid - r));
                    gaps.push((mid + r, hi));
                }
                Ok(_) => {
                    result = Ok(false);
                    break;
                }
                Err(e) => {
                    result = Err(e);
                    break;
                }
            }
        }
        gaps.clear();
        self.gaps = gaps;
        self.buf = buf;
        result
    }

    /// The interior states of the edge `a`–`b` checked with `n` steps (indices `1..n`), in
    /// bisection order; the endpoints are not checked here.
    pub fn interior(&mut self, a: &[f64], b: &[f64], n: usize) -> Result<bool, Exhausted> {
        let mut order = std::mem::take(&mut self.order);
        bisection_order(n, &mut order);
        let mut result = Ok(true);
        let mut buf = std::mem::take(&mut self.buf);
        for &i in &order {
            interpolate(a, b, i as f64 / n as f64, &mut buf);
            match self.state(&buf) {
                Ok(true) => {}
                Ok(false) => {
                    result = Ok(false);
                    break;
                }
                Err(e) => {
                    result = Err(e);
                    break;
                }
            }
        }
        self.buf = buf;
        self.order = order;
        result
    }
}

/// An uncounted canonical edge check (for re-checks and reports): the same states as
/// [`Checker::edge`], in index order (a sampled space), or a certificate walked forwards
/// (a certifying space). The certificate here shows that every state is free; it does not
/// apply the search's [`required_radius`] policy, so sub-segments of certified edges pass.
pub fn edge_valid<S: Space + ?Sized>(space: &S, a: &[f64], b: &[f64]) -> bool {
    let len = distance(space.weights(), a, b);
    if space.certifies_edges() {
        let mut buf = a.to_vec();
        let mut s: f64 = 0.0;
        loop {
            let r = space.free_radius(&buf, (len - s).max(0.0));
            if r <= 0.0 {
                return false;
            }
            if s >= len {
                return true;
            }
            s = (s + r).min(len);
            interpolate(a, b, s / len, &mut buf);
        }
    }
    let n = edge_steps(len, space.resolution());
    let mut buf = vec![0.0; a.len()];
    (0..=n).all(|i| {
        interpolate(a, b, i as f64 / n as f64, &mut buf);
        space.is_valid(&buf)
    })
}

/// Whether every edge of `path` passes [`edge_valid`].
pub fn path_valid<S: Space + ?Sized>(space: &S, path: &[Vec<f64>]) -> bool {
    !path.is_empty()
        && path.windows(2).all(|w| edge_valid(space, &w[0], &w[1]))
        && space.is_valid(&path[0])
}

/// Sum of weighted segment lengths.
pub fn path_cost(w: &[f64], path: &[Vec<f64>]) -> f64 {
    path.windows(2).map(|s| distance(w, &s[0], &s[1])).sum()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn bisection_visits_every_interior_index_once() {
        for n in 0..40 {
            let mut o = Vec::new();
            bisection_order(n, &mut o);
            let mut s = o.clone();
            s.sort_unstable();
            let want: Vec<usize> = if n >= 2 { (1..n).collect() } else { Vec::new() };
            assert_eq!(s, want, "n = {n}");
        }
    }

    #[test]
    fn edge_steps_is_ceil_with_minimum_one() {
        assert_eq!(edge_steps(0.0, 0.02), 1);
        assert_eq!(edge_steps(0.02, 0.02), 1);
        assert_eq!(edge_steps(0.0201, 0.02), 2);
        assert_eq!(edge_steps(1.0, 0.02), 50);
    }
}
