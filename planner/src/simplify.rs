//! Post-processing: shortcutting and pruning, every new edge validated.
//!
//! # Behavior
//! 1. *Vertex shortcuts*: random pairs of waypoints `i < j - 1`; if the straight edge is
//!    valid, the waypoints between are dropped.
//! 2. *Partial shortcuts*: two random points along the path (by arc length) on different
//!    segments; if the straight edge between them is shorter and valid, and the two partial
//!    segments that now end at those points are valid too (re-checked in a sampled space: a
//!    sub-segment is checked at other states than its parent edge; a certified edge's
//!    sub-segments are free already), the part between is replaced.
//! 3. *Pruning*: one greedy pass dropping each waypoint whose neighbours connect directly.
//!
//! Every edge of the result passed the canonical check ([`crate::space::Checker::edge`]), so
//! the result passes an independent re-check at the same resolution. Deterministic given the
//! seed. The checks are counted apart from the search's.

use std::time::Instant;

use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

use crate::options::Simplified;
use crate::space::{Checker, Space, distance, interpolate, path_cost};

/// A partial shortcut that shortens the path by less than this fraction of its length does
/// not count as progress.
const MARKED_GAIN: f64 = 1e-3;

/// Upper bound on the checks one simplification may spend.
const CHECK_CAP: u64 = 400_000;

/// Shortcut and prune `path`.
pub fn simplify<S: Space + ?Sized>(
    space: &S,
    path: &[Vec<f64>],
    seed: u64,
    dim: usize,
) -> Simplified {
    let t0 = Instant::now();
    let w = space.weights().to_vec();
    let mut chk = Checker::new(space, Some(CHECK_CAP));
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let mut p: Vec<Vec<f64>> = path.to_vec();
    let ok = |chk: &mut Checker<'_, S>, a: &[f64], b: &[f64]| chk.edge(a, b).unwrap_or(false);

    // 1. Vertex shortcuts. A pair that failed is not tried again until the path changes.
    let mut failures = 0usize;
    let mut failed: Vec<(usize, usize)> = Vec::new();
    while p.len() > 2 && failures < 2 * p.len() + 10 && !chk.exhausted() {
        let pairs = (p.len() - 1) * (p.len() - 2) / 2;
        if failed.len() >= pairs {
            break;
        }
        let i = rng.random_range(0..p.len() - 2);
        let j = rng.random_range(i + 2..p.len());
        if failed.contains(&(i, j)) {
            failures += 1;
            continue;
        }
        if ok(&mut chk, &p[i], &p[j]) {
            p.drain(i + 1..j);
            failed.clear();
            failures = 0;
        } else {
            failed.push((i, j));
            failures += 1;
        }
    }

    // 2. Partial shortcuts.
    let certified = space.certifies_edges();
    let mut failures = 0usize;
    let mut a = vec![0.0; dim];
    let mut b = vec![0.0; dim];
    while p.len() > 2 && failures < 2 * p.len() + 10 && !chk.exhausted() {
        let seg: Vec<f64> = p.windows(2).map(|s| distance(&w, &s[0], &s[1])).collect();
        let total: f64 = seg.iter().sum();
        if total <= 0.0 {
            break;
        }
        let (mut s1, mut s2) = (rng.random::<f64>() * total, rng.random::<f64>() * total);
        if s1 > s2 {
            std::mem::swap(&mut s1, &mut s2);
        }
        let locate = |s: f64| {
            let mut acc = 0.0;
            for (k, l) in seg.iter().enumerate() {
                if s <= acc + l || k == seg.len() - 1 {
                    return (
                        k,
                        if *l > 0.0 {
                            ((s - acc) / l).clamp(0.0, 1.0)
                        } else {
                            0.0
                        },
                    );
                }
                acc += l;
            }
            (seg.len() - 1, 1.0)
        };
        let (k1, t1) = locate(s1);
        let (k2, t2) = locate(s2);
        if k1 == k2 {
            failures += 1;
            continue;
        }
        interpolate(&p[k1], &p[k1 + 1], t1, &mut a);
        interpolate(&p[k2], &p[k2 + 1], t2, &mut b);
        let old: f64 = (1.0 - t1) * seg[k1] + seg[k1 + 1..k2].iter().sum::<f64>() + t2 * seg[k2];
        let new = distance(&w, &a, &b);
        if new >= old - 1e-9 * old.max(1.0) {
            failures += 1;
            continue;
        }
        // A sub-segment of a certified edge is certified (every state of it was shown free);
        // a sampled one is checked at other states than its parent and must be re-checked.
        let sub = |chk: &mut Checker<'_, S>, x: &[f64], y: &[f64]| certified || ok(chk, x, y);
        if ok(&mut chk, &a, &b) && sub(&mut chk, &p[k1], &a) && sub(&mut chk, &b, &p[k2 + 1]) {
            let mut q: Vec<Vec<f64>> = Vec::with_capacity(p.len());
            q.extend_from_slice(&p[..=k1]);
            q.push(a.clone());
            q.push(b.clone());
            q.extend_from_slice(&p[k2 + 1..]);
            // Drop zero-length edges made by t = 0 or t = 1.
            q.dedup();
            p = q;
            // A shortcut that gains little (it hugs an obstacle ever closer) is kept but does
            // not restart the count: the phase ends once the path stops improving markedly.
            if old - new >= MARKED_GAIN * total {
                failures = 0;
            } else {
                failures += 1;
            }
        } else {
            failures += 1;
        }
    }

    // 3. Pruning.
    let mut i = 1;
    while i + 1 < p.len() && !chk.exhausted() {
        if ok(&mut chk, &p[i - 1], &p[i + 1]) {
            p.remove(i);
        } else {
            i += 1;
        }
    }
    let cost = path_cost(&w, &p);
    Simplified {
        path: p,
        cost,
        time: t0.elapsed().as_secs_f64(),
        checks: chk.checks,
    }
}
