//! Inverse kinematics: the closed-form tool-down solution (all branches) and a damped
//! least-squares solver for position targets without the orientation constraint.
//!
//! # Closed form (DESIGN.md §3, with the paper's five defects fixed)
//! For the frame-6 origin `p = (x, y, z)` in the arm base frame and a vertical tool,
//! `s = -1` meaning `z6 = +z0` (tool body along `-z6` points down, `θ3 = θ2 + π/2`):
//! ```text
//! R  = ±sqrt(x² + y² - l2²)                       reach branch
//! θ1 = atan2(y, x) - atan2(-l2, R)
//! L  = sqrt(l3² + l4²),  g = atan2(l4, l3),  c = (R + s l5) / L   (|c| <= 1)
//! b  = ±acos(c)                                  elbow branch
//! θ2 = b - g,  θ3 = θ2 - s π/2,  d = s (-z - l1 - L sin b)
//! ```
//! A tool-tip target is turned into a frame-6 target by subtracting `R6 · tool_tip`; `R6`
//! depends only on `θ1` for a vertical tool, so a fixed-point iteration on `θ1` converges
//! (in one step when the tip lies on the tool axis, as in both shipped setups).
//! The joints are `q = q_dh - offsets`, each revolute joint shifted by a multiple of 2π
//! to lie inside its limits, as near the seed as possible.

use core::f64::consts::{PI, TAU};

use nalgebra::{Matrix3x4, Matrix4, Vector3, Vector4};

use crate::error::{Error, Result};
use crate::fk::ArmKinematics;
use crate::metric::weighted_distance4;

/// Number of closed-form branches (reach × elbow).
pub const NUM_BRANCHES: usize = 4;

/// One closed-form IK branch.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct IkBranch {
    /// The joints `[t1, t2, t3, d, jaw]` (jaw copied from the request).
    pub q: [f64; 5],
    /// `+1` or `-1`: the sign of the planar reach `R`.
    pub reach: i8,
    /// `+1` or `-1`: the sign of the elbow angle `b`.
    pub elbow: i8,
    /// Whether all four kinematic joints lie within the limits.
    pub within_limits: bool,
}

/// All real branches of a closed-form solve, in the order (reach, elbow) = (+,+), (+,-),
/// (-,+), (-,-); a branch is `None` where it has no real solution.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct IkSolutions {
    /// The branches.
    pub branches: [Option<IkBranch>; NUM_BRANCHES],
}

impl IkSolutions {
    /// Iterate over the branches that exist.
    pub fn iter(&self) -> impl Iterator<Item = &IkBranch> {
        self.branches.iter().flatten()
    }
}

/// Options of the numerical (damped least squares) IK.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct NumericIkOptions {
    /// Stop when the tool-tip position error is below this (m).
    pub tolerance: f64,
    /// Iteration cap.
    pub max_iterations: usize,
    /// Initial damping λ (m): regularizes near singularities; adapted per step.
    pub damping: f64,
}

impl Default for NumericIkOptions {
    fn default() -> Self {
        // 1e-10 m is far below any tolerance the stack uses and still reached in a few
        // iterations near the solution (quadratic convergence once the damping is negligible).
        NumericIkOptions {
            tolerance: 1e-10,
            max_iterations: 200,
            damping: 1e-3,
        }
    }
}

/// Residual above which a closed-form branch is discarded (numerical breakdown).
const BRANCH_RESIDUAL: f64 = 1e-9;

/// Wrap a revolute angle by multiples of 2π into `[lo, hi]`, nearest to `seed`; if no
/// multiple fits, the one nearest to the interval.
fn wrap_into(v: f64, lo: f64, hi: f64, seed: f64) -> f64 {
    let mut best = v;
    let mut best_key = (f64::INFINITY, f64::INFINITY);
    // Limits are finite and validated; search the few multiples that can matter.
    let k0 = ((seed - v) / TAU).round();
    for dk in -3..=3 {
        let c = v + (k0 + dk as f64) * TAU;
        let outside = if c < lo {
            lo - c
        } else if c > hi {
            c - hi
        } else {
            0.0
        };
        let key = (outside, (c - seed).abs());
        if key < best_key {
            best_key = key;
            best = c;
        }
    }
    best
}

impl ArmKinematics {
    /// Closed-form IK of the frame-6 origin `p6` (arm base frame) with a vertical tool:
    /// `s = -1` is tool down (`z6 = +z0`), `s = +1` tool up. Returns the 4 DH joint sets.
    pub(crate) fn ik_vertical_dh(
        &self,
        p6: &Vector3<f64>,
        s: f64,
    ) -> [Option<[f64; 4]>; NUM_BRANCHES] {
        let l = &self.lengths;
        let mut out = [None; NUM_BRANCHES];
        let rho2 = p6.x * p6.x + p6.y * p6.y;
        let r2 = rho2 - l.l2 * l.l2;
        if r2 < 0.0 {
            return out;
        }
        let big_l = (l.l3 * l.l3 + l.l4 * l.l4).sqrt();
        let g = l.l4.atan2(l.l3);
        let base_angle = p6.y.atan2(p6.x);
        for (ri, reach) in [1.0, -1.0].into_iter().enumerate() {
            let r = reach * r2.sqrt();
            let t1 = base_angle - (-l.l2).atan2(r);
            let mut c = (r + s * l.l5) / big_l;
            if c.abs() > 1.0 {
                // Tolerate rounding right at the workspace boundary only.
                if c.abs() > 1.0 + 1e-12 {
                    continue;
                }
                c = c.signum();
            }
            let b0 = c.acos();
            for (ei, elbow) in [1.0, -1.0].into_iter().enumerate() {
                let b = elbow * b0;
                let t2 = b - g;
                let t3 = t2 - s * PI / 2.0;
                let d = s * (-p6.z - l.l1 - big_l * b.sin());
                out[ri * 2 + ei] = Some([t1, t2, t3, d]);
            }
        }
        out
    }

    fn dh_to_q(&self, dh: &[f64; 4], seed: &[f64; 5], jaw: f64) -> [f64; 5] {
        let lim = &self.limits;
        let mut q = [0.0; 5];
        for i in 0..3 {
            q[i] = wrap_into(dh[i] - self.offsets[i], lim.min[i], lim.max[i], seed[i]);
        }
        q[3] = dh[3] - self.offsets[3];
        q[4] = jaw;
        q
    }

    fn within4(&self, q: &[f64; 5]) -> bool {
        (0..4).all(|i| q[i] >= self.limits.min[i] && q[i] <= self.limits.max[i])
    }

    fn unreachable(&self, target: &Vector3<f64>, reason: &'static str) -> Error {
        Error::Unreachable {
            arm: self.id,
            x: target.x,
            y: target.y,
            z: target.z,
            reason,
        }
    }

    /// All closed-form tool-down branches placing the tool tip at `target` (world frame).
    ///
    /// # Returns
    /// The branches (some may be outside the limits; see [`IkBranch::within_limits`]), or
    /// [`Error::Unreachable`] when none exists. `seed` only chooses the 2π representative of
    /// each revolute joint; `jaw` is copied into `q[4]`.
    pub fn ik_tool_down_all(
        &self,
        target: &Vector3<f64>,
        seed: &[f64; 5],
        jaw: f64,
    ) -> Result<IkSolutions> {
        let base_inv = self.base.inverse();
        let p_tip = base_inv.point(target);
        let s = -1.0;
        // Reach/elbow branches are solved for the tip as if it were o6 first, then each is
        // refined by moving the target to o6 = tip - R6(θ1) tool_tip with its own θ1.
        let mut sols = IkSolutions {
            branches: [None; NUM_BRANCHES],
        };
        let first = self.ik_vertical_dh(&p_tip, s);
        let mut any_real = false;
        for (k, f) in first.iter().enumerate() {
            let Some(mut dh) = *f else { continue };
            for _ in 0..50 {
                let q = self.dh_to_q(&dh, seed, jaw);
                let r6 = base_inv.rot * self.frames(&q).frames[6].rot;
                let p6 = p_tip - r6 * self.tool_tip;
                let Some(next) = self.ik_vertical_dh(&p6, s)[k] else {
                    break;
                };
                let moved = (next[0] - dh[0]).abs();
                dh = next;
                if moved < 1e-15 {
                    break;
                }
            }
            let q = self.dh_to_q(&dh, seed, jaw);
            let residual = (self.frames(&q).tool.pos - target).norm();
            if residual > BRANCH_RESIDUAL {
                continue;
            }
            any_real = true;
            sols.branches[k] = Some(IkBranch {
                q,
                reach: if k < 2 { 1 } else { -1 },
                elbow: if k % 2 == 0 { 1 } else { -1 },
                within_limits: self.within4(&q),
            });
        }
        if !any_real {
            return Err(self.unreachable(
                target,
                "no real tool-down branch (outside the reach annulus)",
            ));
        }
        Ok(sols)
    }

    /// Tool-down IK: the branch within the limits nearest `seed` in the weighted metric.
    ///
    /// # Returns
    /// `q` with `q[4] = seed[4]`; [`Error::Unreachable`] if no branch exists,
    /// [`Error::OutsideLimits`] if every branch violates a limit (the smallest violation is
    /// reported).
    pub fn ik_tool_down(&self, target: &Vector3<f64>, seed: &[f64; 5]) -> Result<[f64; 5]> {
        let sols = self.ik_tool_down_all(target, seed, seed[4])?;
        let best = sols
            .iter()
            .filter(|b| b.within_limits)
            .map(|b| (weighted_distance4(&self.weights, &b.q, seed), b.q))
            .min_by(|a, b| a.0.total_cmp(&b.0));
        if let Some((_, q)) = best {
            return Ok(q);
        }
        let mut worst = (f64::INFINITY, 0usize, 0.0);
        let mut n = 0;
        for b in sols.iter() {
            n += 1;
            let mut viol = (0.0, 0usize, 0.0);
            for i in 0..4 {
                let v = (self.limits.min[i] - b.q[i]).max(b.q[i] - self.limits.max[i]);
                if v > viol.0 {
                    viol = (v, i, b.q[i]);
                }
            }
            if viol.0 < worst.0 {
                worst = viol;
            }
        }
        let (_, joint, value) = worst;
        Err(Error::OutsideLimits {
            arm: self.id,
            branches: n,
            joint,
            value,
            min: self.limits.min[joint],
            max: self.limits.max[joint],
        })
    }

    /// Numerical IK for a tool-tip position (any orientation): damped least squares
    /// (Levenberg–Marquardt) with a fading pull towards `seed`, joints kept within the
    /// limits by an active set.
    ///
    /// # Behavior
    /// The chain is redundant for a position (4 joints, 3 coordinates). Each step minimizes
    /// `|e - J dq|² + μ² |q + dq - seed|² + λ² |dq|²`, i.e. solves
    /// `(JᵀJ + (μ² + λ²) I) dq = Jᵀe + μ² (seed - q)`. The seed term keeps the iterate in the
    /// seed's neighbourhood (without it Gauss–Newton steps can run along the redundant
    /// direction into a limit); `μ` shrinks geometrically so it does not bias the converged
    /// solution. A joint at a limit that the step pushes outwards is locked for that step.
    /// A step that does not reduce the objective is rejected and λ raised; an accepted one
    /// lowers λ, so the last steps are Gauss–Newton (quadratic convergence).
    ///
    /// # Returns
    /// `q` with `q[4] = seed[4]`, or [`Error::Unreachable`] (target beyond the maximal
    /// reach) or [`Error::NotConverged`] with the final residual.
    pub fn ik_position(
        &self,
        target: &Vector3<f64>,
        seed: &[f64; 5],
        opts: &NumericIkOptions,
    ) -> Result<[f64; 5]> {
        let l = &self.lengths;
        let lim = &self.limits;
        let d_max = (lim.min[3] + self.offsets[3])
            .abs()
            .max((lim.max[3] + self.offsets[3]).abs());
        let reach = l.l2 + (l.l3 * l.l3 + l.l4 * l.l4).sqrt() + l.l5 + d_max + self.tool_tip.norm();
        let o1 = self.frames(seed).frames[1].pos;
        if (target - o1).norm() > reach {
            return Err(
                self.unreachable(target, "farther from the shoulder than the maximal reach")
            );
        }
        let mut q = *seed;
        for i in 0..4 {
            q[i] = q[i].clamp(lim.min[i], lim.max[i]);
        }
        let seed4 = Vector4::new(seed[0], seed[1], seed[2], seed[3]);
        let objective = |q: &[f64; 5], res: f64, mu: f64| {
            let dq = Vector4::new(q[0], q[1], q[2], q[3]) - seed4;
            res * res + mu * mu * dq.norm_squared()
        };
        let mut fr = self.frames(&q);
        let mut residual = (target - fr.tool.pos).norm();
        let mut lam = opts.damping;
        // 5 cm of position error weighs like 1 rad of distance from the seed at the start.
        let mut mu = 0.05;
        for _ in 0..opts.max_iterations {
            if residual < opts.tolerance {
                return Ok(q);
            }
            let p = fr.tool.pos;
            let e = target - p;
            let f = &fr.frames;
            let mut j = Matrix3x4::<f64>::zeros();
            j.set_column(0, &f[0].axis(2).cross(&(p - f[0].pos)));
            j.set_column(1, &f[2].axis(2).cross(&(p - f[2].pos)));
            j.set_column(2, &f[4].axis(2).cross(&(p - f[4].pos)));
            j.set_column(3, &f[5].axis(2));
            let qv = Vector4::new(q[0], q[1], q[2], q[3]);
            let g = j.transpose() * e + (seed4 - qv) * (mu * mu);
            let h = j.transpose() * j + Matrix4::identity() * (mu * mu + lam * lam);
            let mut locked = [false; 4];
            let mut dq = Vector4::zeros();
            for _pass in 0..4 {
                let mut hh = h;
                let mut gg = g;
                for i in 0..4 {
                    if locked[i] {
                        for k in 0..4 {
                            hh[(i, k)] = 0.0;
                            hh[(k, i)] = 0.0;
                        }
                        hh[(i, i)] = 1.0;
                        gg[i] = 0.0;
                    }
                }
                let Some(sol) = hh.cholesky().map(|c| c.solve(&gg)) else {
                    break;
                };
                dq = sol;
                let mut changed = false;
                for i in 0..4 {
                    let out =
                        (q[i] <= lim.min[i] && dq[i] < 0.0) || (q[i] >= lim.max[i] && dq[i] > 0.0);
                    if !locked[i] && out {
                        locked[i] = true;
                        changed = true;
                    }
                }
                if !changed {
                    break;
                }
            }
            let n = dq.norm();
            if n > 0.2 {
                dq *= 0.2 / n;
            }
            let mut trial = q;
            for i in 0..4 {
                trial[i] = (q[i] + dq[i]).clamp(lim.min[i], lim.max[i]);
            }
            let tfr = self.frames(&trial);
            let tres = (target - tfr.tool.pos).norm();
            if objective(&trial, tres, mu) < objective(&q, residual, mu) {
                q = trial;
                fr = tfr;
                residual = tres;
                lam = (lam / 3.0).max(1e-12);
                mu *= 0.5;
            } else {
                lam = (lam * 10.0).min(1e3);
            }
        }
        if residual < opts.tolerance {
            return Ok(q);
        }
        Err(Error::NotConverged {
            arm: self.id,
            residual,
            iterations: opts.max_iterations,
        })
    }
}
