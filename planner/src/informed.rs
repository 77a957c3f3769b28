//! Uniform samples of the informed set clipped to the sampling box (Gammell et al.'s
//! informed RRT*).
//!
//! The informed set of a solution of cost `c` holds the states `x` with
//! `d(start, x) + d(x, goal) ≤ c`: only they can lie on a shorter path. In the scaled
//! coordinates `y = w q` the metric is Euclidean and the set is a prolate hyperspheroid
//! with foci at start and goal, semi-axes `c / 2` along the focal axis and
//! `√(c² − c_min²) / 2` across it.
//!
//! Two exact uniform samplers of (set ∩ box) exist, both by rejection, and their costs
//! differ by orders of magnitude depending on the shape:
//! - sample the hyperspheroid and reject what leaves the box: the acceptance is
//!   vol(set ∩ box) / vol(set), poor when the box is narrow in some joint (a jaw sampled only
//!   between its two ends, a joint near its limit). On the handoff legs it took 41–65 tries a
//!   sample;
//! - sample the box clipped to the hyperspheroid's axis-aligned bounding box and reject what
//!   lies outside the set: the acceptance is vol(set ∩ box) / vol(clipped box), poor when
//!   the set is a thin needle along a diagonal (a solution near the straight line).
//!
//! Both share the numerator, so each sample takes the one whose proposal region has the
//! smaller volume. A joint the box does not let move (a fixed jaw) keeps its value and does
//! not count as a dimension.

use rand::Rng;
use rand_chacha::ChaCha8Rng;

/// Tries of one sampler before the caller falls back to a uniform sample of the box.
const TRIES: usize = 100;

/// The fixed geometry of one search's informed sets (start, goal, weights and box).
pub(crate) struct InformedSet {
    /// The joints the box lets move.
    free: Vec<usize>,
    /// Weights of the free joints.
    w: Vec<f64>,
    /// Foci and their midpoint, in scaled coordinates (free joints only).
    ys: Vec<f64>,
    yg: Vec<f64>,
    centre: Vec<f64>,
    /// The unit focal axis.
    axis: Vec<f64>,
    /// The Householder vector mapping the first coordinate axis onto `axis`, and its
    /// squared norm (0 when they already agree).
    v: Vec<f64>,
    vn2: f64,
    /// The box in scaled coordinates.
    lo: Vec<f64>,
    hi: Vec<f64>,
    /// The start-goal distance (the smallest possible cost).
    c_min: f64,
    /// The unit-ball volume in the free dimensions.
    ball: f64,
    /// Scratch: a proposal, and the clipped bounding box.
    y: Vec<f64>,
    blo: Vec<f64>,
    bhi: Vec<f64>,
}

impl InformedSet {
    /// The informed-set geometry of a search from `start` to `goal` in the box
    /// `[lo, hi]` (a joint with `hi <= lo` is fixed at `lo`). `None` when start and goal
    /// coincide in the free joints (there is no focal axis).
    pub(crate) fn new(
        start: &[f64],
        goal: &[f64],
        weights: &[f64],
        lo: &[f64],
        hi: &[f64],
    ) -> Option<Self> {
        let free: Vec<usize> = (0..start.len()).filter(|&i| hi[i] > lo[i]).collect();
        let w: Vec<f64> = free.iter().map(|&i| weights[i]).collect();
        let ys: Vec<f64> = free.iter().zip(&w).map(|(&i, w)| start[i] * w).collect();
        let yg: Vec<f64> = free.iter().zip(&w).map(|(&i, w)| goal[i] * w).collect();
        let c_min = ys
            .iter()
            .zip(&yg)
            .map(|(a, b)| (b - a) * (b - a))
            .sum::<f64>()
            .sqrt();
        if c_min <= 0.0 || !c_min.is_finite() {
            return None;
        }
        let axis: Vec<f64> = ys.iter().zip(&yg).map(|(a, b)| (b - a) / c_min).collect();
        let mut v: Vec<f64> = axis.iter().map(|x| -x).collect();
        v[0] += 1.0;
        let vn2 = v.iter().map(|x| x * x).sum();
        let n = free.len();
        Some(Self {
            centre: ys.iter().zip(&yg).map(|(a, b)| 0.5 * (a + b)).collect(),
            lo: free.iter().zip(&w).map(|(&i, w)| lo[i] * w).collect(),
            hi: free.iter().zip(&w).map(|(&i, w)| hi[i] * w).collect(),
            ball: crate::rrt::unit_ball_volume(n),
            y: vec![0.0; n],
            blo: vec![0.0; n],
            bhi: vec![0.0; n],
            free,
            w,
            ys,
            yg,
            axis,
            v,
            vn2,
            c_min,
        })
    }

    /// Writes a uniform sample of (informed set of `c_best`) ∩ box into the free joints of
    /// `out` (the fixed ones are left alone). `false` when neither sampler found one within
    /// its tries; then `out` is unspecified.
    pub(crate) fn sample(&mut self, rng: &mut ChaCha8Rng, c_best: f64, out: &mut [f64]) -> bool {
        let n = self.free.len();
        let r1 = 0.5 * c_best;
        let r2 = 0.5 * (c_best * c_best - self.c_min * self.c_min).max(0.0).sqrt();
        // The set's bounding box along coordinate k: its support in ±e_k.
        let mut boxed = 1.0;
        for k in 0..n {
            let a = self.axis[k];
            let e = (r1 * r1 * a * a + r2 * r2 * (1.0 - a * a).max(0.0)).sqrt();
            self.blo[k] = self.lo[k].max(self.centre[k] - e);
            self.bhi[k] = self.hi[k].min(self.centre[k] + e);
            if self.blo[k] > self.bhi[k] {
                return false; // the set misses the box
            }
            boxed *= self.bhi[k] - self.blo[k];
        }
        let spheroid = self.ball * r1 * r2.powi(n as i32 - 1);
        let found = if boxed <= spheroid {
            self.sample_box(rng, c_best)
        } else {
            self.sample_spheroid(rng, r1, r2)
        };
        if found {
            for (k, &i) in self.free.iter().enumerate() {
                out[i] = self.y[k] / self.w[k];
            }
        }
        found
    }

    /// Uniform in the clipped bounding box, kept when inside the set.
    fn sample_box(&mut self, rng: &mut ChaCha8Rng, c_best: f64) -> bool {
        for _ in 0..TRIES {
            let (mut ds, mut dg) = (0.0, 0.0);
            for k in 0..self.y.len() {
                let y = self.blo[k] + rng.random::<f64>() * (self.bhi[k] - self.blo[k]);
                self.y[k] = y;
                ds += (y - self.ys[k]) * (y - self.ys[k]);
                dg += (y - self.yg[k]) * (y - self.yg[k]);
            }
            if ds.sqrt() + dg.sqrt() <= c_best {
                return true;
            }
        }
        false
    }

    /// Uniform in the set (a unit-ball sample stretched and rotated onto the focal axis),
    /// kept when inside the box.
    fn sample_spheroid(&mut self, rng: &mut ChaCha8Rng, r1: f64, r2: f64) -> bool {
        let n = self.y.len();
        for _ in 0..TRIES {
            // Uniform in the unit ball: a Gaussian direction, radius U^(1/n).
            let mut n2 = 0.0;
            for y in self.y.iter_mut() {
                let g = gaussian(rng);
                *y = g;
                n2 += g * g;
            }
            let rad = rng.random::<f64>().powf(1.0 / n as f64) / n2.sqrt().max(1e-300);
            for (k, y) in self.y.iter_mut().enumerate() {
                *y *= rad * if k == 0 { r1 } else { r2 };
            }
            // The reflection H = I − 2 v vᵀ / |v|² maps e1 onto the focal axis (a reflection
            // will do: the ball is symmetric).
            let dot = if self.vn2 > 1e-24 {
                self.v.iter().zip(&self.y).map(|(a, b)| a * b).sum::<f64>() / self.vn2
            } else {
                0.0
            };
            let mut inside = true;
            for k in 0..n {
                let y = self.centre[k] + self.y[k] - 2.0 * dot * self.v[k];
                self.y[k] = y;
                inside &= y >= self.lo[k] && y <= self.hi[k];
            }
            if inside {
                return true;
            }
        }
        false
    }
}

/// A standard normal sample (Box–Muller; deterministic given the generator).
fn gaussian(rng: &mut ChaCha8Rng) -> f64 {
    let u1: f64 = rng.random::<f64>().max(1e-300);
    let u2: f64 = rng.random();
    (-2.0 * u1.ln()).sqrt() * (2.0 * std::f64::consts::PI * u2).cos()
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::SeedableRng;

    fn inside(set: &InformedSet, c: f64, q: &[f64]) -> bool {
        let y: Vec<f64> = set
            .free
            .iter()
            .zip(&set.w)
            .map(|(&i, w)| q[i] * w)
            .collect();
        let d = |f: &[f64]| {
            y.iter()
                .zip(f)
                .map(|(a, b)| (a - b) * (a - b))
                .sum::<f64>()
                .sqrt()
        };
        d(&set.ys) + d(&set.yg) <= c * (1.0 + 1e-12)
            && (0..y.len()).all(|k| y[k] >= set.lo[k] - 1e-12 && y[k] <= set.hi[k] + 1e-12)
    }

    /// Both samplers give points of (set ∩ box), with the same distribution: the share of
    /// samples with joint 0 beyond the foci's midpoint matches across samplers to 0.03, for
    /// a tight, a middling and a loose cost.
    #[test]
    fn both_samplers_stay_in_the_set_and_the_box_and_agree() {
        let start = [0.1, 0.2, 0.5, 0.3];
        let goal = [0.7, -0.1, 0.5, 0.35];
        let w = [1.0, 2.0, 1.0, 0.5];
        // Joint 2 is fixed; joint 3's box is narrow (the spheroid sampler rejects a lot).
        let lo = [-1.0, -1.0, 0.5, 0.28];
        let hi = [1.0, 1.0, 0.5, 0.4];
        let mut set = InformedSet::new(&start, &goal, &w, &lo, &hi).unwrap();
        let mut rng = ChaCha8Rng::seed_from_u64(3);
        for c in [0.95, 1.2, 3.0] {
            let mut shares = Vec::new();
            for use_box in [true, false] {
                let (mut hits, mut upper) = (0, 0);
                for _ in 0..20_000 {
                    let mut q = start;
                    let r1 = 0.5 * c;
                    let r2 = 0.5 * (c * c - set.c_min * set.c_min).sqrt();
                    // `sample` sets the clipped bounding box for `c` (its own draw is not
                    // used here).
                    assert!(set.sample(&mut rng, c, &mut q));
                    let found = if use_box {
                        set.sample_box(&mut rng, c)
                    } else {
                        set.sample_spheroid(&mut rng, r1, r2)
                    };
                    if !found {
                        continue;
                    }
                    for (k, &i) in set.free.iter().enumerate() {
                        q[i] = set.y[k] / set.w[k];
                    }
                    assert_eq!(q[2], 0.5, "the fixed joint moved");
                    assert!(inside(&set, c, &q), "c {c}: {q:?} outside");
                    hits += 1;
                    upper += usize::from(q[0] > 0.4);
                }
                assert!(hits > 1000, "c {c}: only {hits} samples");
                shares.push(upper as f64 / hits as f64);
            }
            assert!(
                (shares[0] - shares[1]).abs() < 0.03,
                "c {c}: shares {shares:?} differ"
            );
        }
    }

    #[test]
    fn coincident_foci_have_no_set() {
        let p = [0.1, 0.2];
        assert!(InformedSet::new(&p, &p, &[1.0, 1.0], &[-1.0, -1.0], &[1.0, 1.0]).is_none());
    }
}
