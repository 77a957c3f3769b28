//! An incremental kd-tree for nearest and radius queries over the weighted metric.
//!
//! Points are stored pre-scaled by the metric weights, so the weighted distance is the plain
//! Euclidean one here. Insertion descends to a leaf and attaches the point there, splitting
//! on the dimensions in turn. The tree is not rebalanced: RRT inserts points in an order that
//! is random in space, which keeps the expected depth logarithmic (the same argument as a
//! random binary search tree). Queries are exact (branch and bound).

/// Index of a point = its insertion order.
pub type PointId = u32;

const NONE: u32 = u32::MAX;

/// The tree.
#[derive(Debug, Clone)]
pub struct KdTree {
    dim: usize,
    weights: Vec<f64>,
    /// Scaled coordinates, `dim` per point.
    pts: Vec<f64>,
    left: Vec<u32>,
    right: Vec<u32>,
    axis: Vec<u8>,
}

impl KdTree {
    /// An empty tree for `dim`-dimensional points with metric `weights`.
    pub fn new(weights: &[f64]) -> KdTree {
        KdTree {
            dim: weights.len(),
            weights: weights.to_vec(),
            pts: Vec::new(),
            left: Vec::new(),
            right: Vec::new(),
            axis: Vec::new(),
        }
    }

    /// Number of points.
    #[inline]
    pub fn len(&self) -> usize {
        self.left.len()
    }

    /// Whether the tree is empty.
    #[inline]
    pub fn is_empty(&self) -> bool {
        self.left.is_empty()
    }

    #[inline]
    fn p(&self, i: u32) -> &[f64] {
        let s = i as usize * self.dim;
        &self.pts[s..s + self.dim]
    }

    fn scale(&self, q: &[f64], out: &mut [f64]) {
        for i in 0..self.dim {
            out[i] = q[i] * self.weights[i];
        }
    }

    /// Insert `q` (unscaled); returns its id (= the number of points before).
    pub fn insert(&mut self, q: &[f64]) -> PointId {
        let id = self.len() as u32;
        let mut s = vec![0.0; self.dim];
        self.scale(q, &mut s);
        self.pts.extend_from_slice(&s);
        self.left.push(NONE);
        self.right.push(NONE);
        if id == 0 {
            self.axis.push(0);
            return id;
        }
        let mut cur = 0u32;
        let mut depth = 0usize;
        loop {
            let ax = self.axis[cur as usize] as usize;
            let go_left = s[ax] < self.p(cur)[ax];
            let next = if go_left {
                self.left[cur as usize]
            } else {
                self.right[cur as usize]
            };
            depth += 1;
            if next == NONE {
                if go_left {
                    self.left[cur as usize] = id;
                } else {
                    self.right[cur as usize] = id;
                }
                // dim <= 255 for every space of this crate (at most 10 joints).
                self.axis.push((depth % self.dim) as u8);
                return id;
            }
            cur = next;
        }
    }

    #[inline]
    fn d2(&self, i: u32, s: &[f64]) -> f64 {
        let p = self.p(i);
        let mut acc = 0.0;
        for k in 0..self.dim {
            let d = p[k] - s[k];
            acc += d * d;
        }
        acc
    }

    /// The nearest point to `q` and its distance; `None` when empty. Ties go to the lower id.
    pub fn nearest(&self, q: &[f64]) -> Option<(PointId, f64)> {
        if self.is_empty() {
            return None;
        }
        let mut s = vec![0.0; self.dim];
        self.scale(q, &mut s);
        let mut best = (NONE, f64::INFINITY);
        let mut stack: Vec<(u32, f64)> = vec![(0, 0.0)];
        while let Some((node, bound)) = stack.pop() {
            if bound > best.1 {
                continue;
            }
            let d2 = self.d2(node, &s);
            if d2 < best.1 || (d2 == best.1 && node < best.0) {
                best = (node, d2);
            }
            let ax = self.axis[node as usize] as usize;
            let diff = s[ax] - self.p(node)[ax];
            let (near, far) = if diff < 0.0 {
                (self.left[node as usize], self.right[node as usize])
            } else {
                (self.right[node as usize], self.left[node as usize])
            };
            // Push the far side first so the near side is explored first.
            if far != NONE {
                stack.push((far, bound.max(diff * diff)));
            }
            if near != NONE {
                stack.push((near, bound));
            }
        }
        Some((best.0, best.1.sqrt()))
    }

    /// All points within distance `r` of `q` (inclusive), appended to `out` in ascending id
    /// order.
    pub fn within(&self, q: &[f64], r: f64, out: &mut Vec<PointId>) {
        out.clear();
        if self.is_empty() {
            return;
        }
        let mut s = vec![0.0; self.dim];
        self.scale(q, &mut s);
        let r2 = r * r;
        let mut stack: Vec<u32> = vec![0];
        while let Some(node) = stack.pop() {
            if self.d2(node, &s) <= r2 {
                out.push(node);
            }
            let ax = self.axis[node as usize] as usize;
            let diff = s[ax] - self.p(node)[ax];
            let l = self.left[node as usize];
            let rt = self.right[node as usize];
            if l != NONE && (diff < 0.0 || diff * diff <= r2) {
                stack.push(l);
            }
            if rt != NONE && (diff >= 0.0 || diff * diff <= r2) {
                stack.push(rt);
            }
        }
        out.sort_unstable();
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::{Rng, SeedableRng};
    use rand_chacha::ChaCha8Rng;

    #[test]
    fn matches_linear_scan() {
        let w = [1.0, 2.0, 0.5, 1.0];
        let mut rng = ChaCha8Rng::seed_from_u64(3);
        let mut t = KdTree::new(&w);
        let mut pts: Vec<[f64; 4]> = Vec::new();
        for _ in 0..2000 {
            let p: [f64; 4] = std::array::from_fn(|_| rng.random_range(-1.0..1.0));
            t.insert(&p);
            pts.push(p);
        }
        let dist = |a: &[f64; 4], b: &[f64; 4]| crate::space::distance(&w, a, b);
        let mut out = Vec::new();
        for _ in 0..200 {
            let q: [f64; 4] = std::array::from_fn(|_| rng.random_range(-1.2..1.2));
            let (id, d) = t.nearest(&q).unwrap();
            let (bi, bd) = pts
                .iter()
                .enumerate()
                .map(|(i, p)| (i, dist(p, &q)))
                .min_by(|a, b| a.1.total_cmp(&b.1))
                .unwrap();
            assert_eq!(id as usize, bi);
            assert!((d - bd).abs() < 1e-12);
            t.within(&q, 0.4, &mut out);
            let want: Vec<u32> = (0..pts.len())
                .filter(|&i| dist(&pts[i], &q) <= 0.4)
                .map(|i| i as u32)
                .collect();
            assert_eq!(out, want);
        }
    }
}
