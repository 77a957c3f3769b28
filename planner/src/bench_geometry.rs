//! The geometry of the planning fixtures (`tests/fixtures/planning/README-schema.md`).
//!
//! # Why a separate checker
//! The fixture schema differs from sim-bridge's world model in ways that world model does
//! not express directly: bases with arbitrary roll–pitch–yaw, one radius for every link,
//! capsules only between consecutive DH frame origins (no shaft or jaw), one or more than
//! two arms, and *no* self-collision, floor, needle or inflation. Expressing that with
//! sim-bridge would take a dummy far-away arm, a floor at −∞, every self pair on the skip
//! list and a fake tool; so this module holds a small FK and capsule checker of its own,
//! written from the schema text. Distances use sim-bridge's primitives.
//!
//! # Validity (the schema)
//! A state is invalid iff a joint is outside its limits (tolerance 1e-9), a capsule of any
//! arm (active or fixed) is closer to a sphere's centre than `r_sphere + r_link`, or (with
//! `arm_arm_collision`) two capsules of different arms are closer than the sum of radii.

use nalgebra::{Matrix3, Vector3};
use serde::Deserialize;
use sim_bridge::geometry::{point_segment_dist2, segment_segment_dist2};

use crate::error::PlannerError;
use crate::rrt::LIMIT_TOLERANCE;
use crate::space::{Space, StateReport};

/// A base pose in the problem file.
#[derive(Debug, Clone, Deserialize)]
pub struct BaseSpec {
    /// Position (m).
    pub xyz: [f64; 3],
    /// Roll, pitch, yaw (rad): `R = Rz(yaw) Ry(pitch) Rx(roll)`.
    pub rpy: [f64; 3],
}

/// One arm in the problem file.
#[derive(Debug, Clone, Deserialize)]
pub struct ArmSpec {
    /// Name.
    pub name: String,
    /// Planned, or fixed at `start`.
    pub active: bool,
    /// `[l1, l2, l3, l4, l5]`.
    pub link_lengths: [f64; 5],
    /// Base pose.
    pub base: BaseSpec,
    /// `[lo, hi]` per joint (4, or 5 with the jaw).
    pub joint_limits: Vec<[f64; 2]>,
    /// Whether the arm has a 5th (jaw) joint.
    #[serde(default)]
    pub jaw: bool,
    /// Capsule radius of this arm (falls back to the problem's).
    pub link_radius: Option<f64>,
    /// Start joints.
    pub start: Vec<f64>,
    /// Goal joints (ignored for inactive arms).
    pub goal: Vec<f64>,
}

/// A sphere obstacle.
#[derive(Debug, Clone, Deserialize)]
pub struct SphereSpec {
    /// Centre (m).
    pub center: [f64; 3],
    /// Radius (m).
    pub radius: f64,
}

/// A planning problem in the fixture schema.
#[derive(Debug, Clone, Deserialize)]
pub struct Problem {
    /// Name.
    pub name: String,
    /// Category (`easy`, `narrow_passage`, ...), if given.
    #[serde(default)]
    pub category: Option<String>,
    /// Arms.
    pub arms: Vec<ArmSpec>,
    /// Sphere obstacles.
    #[serde(default)]
    pub obstacles: Vec<SphereSpec>,
    /// Default capsule radius.
    pub link_radius: f64,
    /// Whether arms collide with each other.
    #[serde(default)]
    pub arm_arm_collision: bool,
    /// Absolute joint-space L2 step between checked states.
    pub motion_resolution: f64,
    /// Goal radius (unused: the planner reaches the goal exactly).
    #[serde(default)]
    pub goal_tolerance: f64,
    /// Time limit (s).
    #[serde(default)]
    pub time_limit: Option<f64>,
    /// Seed.
    #[serde(default)]
    pub seed: Option<u64>,
    /// Whether to report a simplified path.
    #[serde(default)]
    pub simplify: bool,
}

impl Problem {
    /// Parse and validate a problem from JSON text.
    pub fn from_json(text: &str, origin: &str) -> Result<Problem, PlannerError> {
        let p: Problem = serde_json::from_str(text).map_err(|e| PlannerError::Problem {
            path: origin.to_string(),
            reason: e.to_string(),
        })?;
        let err = |reason: String| PlannerError::Problem {
            path: origin.to_string(),
            reason,
        };
        if p.arms.is_empty() {
            return Err(err("no arms".into()));
        }
        if !(p.motion_resolution > 0.0 && p.motion_resolution.is_finite()) {
            return Err(err(format!(
                "motion_resolution {} must be > 0",
                p.motion_resolution
            )));
        }
        for (k, a) in p.arms.iter().enumerate() {
            let n = if a.jaw { 5 } else { 4 };
            if a.joint_limits.len() != n || a.start.len() != n || (a.active && a.goal.len() != n) {
                return Err(err(format!(
                    "arms[{k}] ({}): expected {n} limits, start and goal values",
                    a.name
                )));
            }
            let finite = a
                .link_lengths
                .iter()
                .chain(&a.base.xyz)
                .chain(&a.base.rpy)
                .chain(&a.start)
                .all(|v| v.is_finite());
            if !finite
                || a.joint_limits
                    .iter()
                    .any(|l| !(l[0].is_finite() && l[1].is_finite() && l[0] <= l[1]))
            {
                return Err(err(format!(
                    "arms[{k}] ({}): non-finite value or limit lo > hi",
                    a.name
                )));
            }
        }
        if !p.arms.iter().any(|a| a.active) {
            return Err(err("no active arm".into()));
        }
        Ok(p)
    }

    /// Read a problem file.
    pub fn from_path(path: &std::path::Path) -> Result<Problem, PlannerError> {
        let text = std::fs::read_to_string(path).map_err(|e| PlannerError::Problem {
            path: path.display().to_string(),
            reason: e.to_string(),
        })?;
        Problem::from_json(&text, &path.display().to_string())
    }

    /// The planning state at the start: active arms' joints concatenated.
    pub fn start_state(&self) -> Vec<f64> {
        self.arms
            .iter()
            .filter(|a| a.active)
            .flat_map(|a| a.start.iter().copied())
            .collect()
    }

    /// The planning state at the goal.
    pub fn goal_state(&self) -> Vec<f64> {
        self.arms
            .iter()
            .filter(|a| a.active)
            .flat_map(|a| a.goal.iter().copied())
            .collect()
    }

    /// `[arm, joint]` names of the state's entries.
    pub fn state_layout(&self) -> Vec<[String; 2]> {
        const NAMES: [&str; 5] = ["theta1", "theta2", "theta3", "d", "jaw"];
        let mut out = Vec::new();
        for a in self.arms.iter().filter(|a| a.active) {
            for j in NAMES.iter().take(a.joint_limits.len()) {
                out.push([a.name.clone(), (*j).to_string()]);
            }
        }
        out
    }
}

/// One arm's precomputed kinematics.
#[derive(Debug, Clone)]
struct BenchArm {
    name: String,
    base_rot: Matrix3<f64>,
    base_pos: Vector3<f64>,
    l: [f64; 5],
    radius: f64,
    /// Offset of this arm's joints in the planning state, if active.
    offset: Option<usize>,
    /// Joints of a fixed arm.
    fixed: [f64; 4],
}

impl BenchArm {
    /// World positions of frame origins o0..o6 (standard DH, schema table).
    fn origins(&self, q: &[f64]) -> [Vector3<f64>; 7] {
        let [l1, l2, l3, l4, l5] = self.l;
        let (s1, c1) = q[0].sin_cos();
        let (s2, c2) = q[1].sin_cos();
        let (s3, c3) = q[2].sin_cos();
        let d = q[3];
        let mut r = self.base_rot;
        let mut p = self.base_pos;
        let mut out = [p; 7];
        // (cos θ, sin θ, d, a, cos α, sin α) per step.
        let steps = [
            (c1, s1, -l1, 0.0, 0.0, 1.0),
            (0.0, -1.0, l2, 0.0, -1.0, 0.0),
            (c2, s2, 0.0, l4, 0.0, 1.0),
            (1.0, 0.0, l3, 0.0, 0.0, 1.0),
            (c3, s3, 0.0, l5, 0.0, -1.0),
            (1.0, 0.0, d, 0.0, 1.0, 0.0),
        ];
        for (k, &(ct, st, dd, a, ca, sa)) in steps.iter().enumerate() {
            let local = Matrix3::new(ct, -st * ca, st * sa, st, ct * ca, -ct * sa, 0.0, sa, ca);
            p += r * Vector3::new(a * ct, a * st, dd);
            r *= local;
            out[k + 1] = p;
        }
        out
    }
}

/// The fixture problem as a [`Space`]: unweighted metric, the problem's resolution.
#[derive(Debug, Clone)]
pub struct BenchSpace {
    arms: Vec<BenchArm>,
    spheres: Vec<(Vector3<f64>, f64)>,
    arm_arm: bool,
    lo: Vec<f64>,
    hi: Vec<f64>,
    w: Vec<f64>,
    res: f64,
}

fn rpy_matrix(rpy: [f64; 3]) -> Matrix3<f64> {
    let (sr, cr) = rpy[0].sin_cos();
    let (sp, cp) = rpy[1].sin_cos();
    let (sy, cy) = rpy[2].sin_cos();
    let rz = Matrix3::new(cy, -sy, 0.0, sy, cy, 0.0, 0.0, 0.0, 1.0);
    let ry = Matrix3::new(cp, 0.0, sp, 0.0, 1.0, 0.0, -sp, 0.0, cp);
    let rx = Matrix3::new(1.0, 0.0, 0.0, 0.0, cr, -sr, 0.0, sr, cr);
    rz * ry * rx
}

impl BenchSpace {
    /// Build from a validated problem.
    pub fn new(p: &Problem) -> BenchSpace {
        let mut lo = Vec::new();
        let mut hi = Vec::new();
        let mut arms = Vec::new();
        for a in &p.arms {
            let offset = if a.active { Some(lo.len()) } else { None };
            if a.active {
                for l in &a.joint_limits {
                    lo.push(l[0]);
                    hi.push(l[1]);
                }
            }
            arms.push(BenchArm {
                name: a.name.clone(),
                base_rot: rpy_matrix(a.base.rpy),
                base_pos: Vector3::from(a.base.xyz),
                l: a.link_lengths,
                radius: a.link_radius.unwrap_or(p.link_radius),
                offset,
                fixed: [a.start[0], a.start[1], a.start[2], a.start[3]],
            });
        }
        let w = vec![1.0; lo.len()];
        BenchSpace {
            arms,
            spheres: p
                .obstacles
                .iter()
                .map(|s| (Vector3::from(s.center), s.radius))
                .collect(),
            arm_arm: p.arm_arm_collision,
            lo,
            hi,
            w,
            res: p.motion_resolution,
        }
    }

    fn arm_q<'q>(&'q self, k: usize, q: &'q [f64]) -> &'q [f64] {
        match self.arms[k].offset {
            Some(o) => &q[o..o + 4],
            None => &self.arms[k].fixed,
        }
    }

    /// Visit every colliding pair (or, with `all`, every pair with its clearance); returns
    /// early at the first collision when `f` returns true.
    fn visit(&self, q: &[f64], f: &mut dyn FnMut(String, String, f64) -> bool) {
        let mut caps: Vec<[Vector3<f64>; 7]> = Vec::with_capacity(self.arms.len());
        for k in 0..self.arms.len() {
            caps.push(self.arms[k].origins(self.arm_q(k, q)));
        }
        for (k, o) in caps.iter().enumerate() {
            let r = self.arms[k].radius;
            for (si, (c, rs)) in self.spheres.iter().enumerate() {
                for s in 0..6 {
                    let d = point_segment_dist2(c, &o[s], &o[s + 1]).sqrt() - (r + rs);
                    if f(
                        format!("{}.link{}", self.arms[k].name, s),
                        format!("sphere {si}"),
                        d,
                    ) {
                        return;
                    }
                }
            }
        }
        if self.arm_arm {
            for i in 0..caps.len() {
                for j in i + 1..caps.len() {
                    let rsum = self.arms[i].radius + self.arms[j].radius;
                    for a in 0..6 {
                        for b in 0..6 {
                            let d = segment_segment_dist2(
                                &caps[i][a],
                                &caps[i][a + 1],
                                &caps[j][b],
                                &caps[j][b + 1],
                            )
                            .sqrt()
                                - rsum;
                            if f(
                                format!("{}.link{a}", self.arms[i].name),
                                format!("{}.link{b}", self.arms[j].name),
                                d,
                            ) {
                                return;
                            }
                        }
                    }
                }
            }
        }
    }

    #[inline]
    fn within_limits(&self, q: &[f64]) -> Option<usize> {
        (0..q.len())
            .find(|&i| q[i] < self.lo[i] - LIMIT_TOLERANCE || q[i] > self.hi[i] + LIMIT_TOLERANCE)
    }

    /// The fast validity test (no strings): limits, spheres, arm–arm.
    fn valid_fast(&self, q: &[f64]) -> bool {
        if self.within_limits(q).is_some() {
            return false;
        }
        let n = self.arms.len();
        let mut o: [[Vector3<f64>; 7]; 4] = [[Vector3::zeros(); 7]; 4];
        if n > 4 {
            // More arms than the stack array: the general (allocating) path.
            let mut hit = false;
            self.visit(q, &mut |_, _, d| {
                hit = d < 0.0;
                hit
            });
            return !hit;
        }
        for (k, ok) in o.iter_mut().enumerate().take(n) {
            *ok = self.arms[k].origins(self.arm_q(k, q));
        }
        for (k, ok) in o.iter().enumerate().take(n) {
            let r = self.arms[k].radius;
            for (c, rs) in &self.spheres {
                let t = r + rs;
                let t2 = t * t;
                for s in 0..6 {
                    if point_segment_dist2(c, &ok[s], &ok[s + 1]) < t2 {
                        return false;
                    }
                }
            }
        }
        if self.arm_arm {
            for i in 0..n {
                for j in i + 1..n {
                    let t = self.arms[i].radius + self.arms[j].radius;
                    let t2 = t * t;
                    for a in 0..6 {
                        for b in 0..6 {
                            if segment_segment_dist2(&o[i][a], &o[i][a + 1], &o[j][b], &o[j][b + 1])
                                < t2
                            {
                                return false;
                            }
                        }
                    }
                }
            }
        }
        true
    }
}

impl Space for BenchSpace {
    fn dim(&self) -> usize {
        self.lo.len()
    }
    fn lower(&self) -> &[f64] {
        &self.lo
    }
    fn upper(&self) -> &[f64] {
        &self.hi
    }
    fn weights(&self) -> &[f64] {
        &self.w
    }
    fn resolution(&self) -> f64 {
        self.res
    }
    fn is_valid(&self, q: &[f64]) -> bool {
        self.valid_fast(q)
    }
    fn report(&self, q: &[f64]) -> StateReport {
        if let Some(i) = self.within_limits(q) {
            return StateReport {
                valid: false,
                detail: format!(
                    "joint {i} = {} outside [{}, {}]",
                    q[i], self.lo[i], self.hi[i]
                ),
                clearance: f64::NEG_INFINITY,
            };
        }
        let mut first: Option<String> = None;
        let mut least = f64::INFINITY;
        self.visit(q, &mut |a, b, d| {
            least = least.min(d);
            if d < 0.0 && first.is_none() {
                first = Some(format!("{a} hits {b} ({:.2} mm)", d * 1e3));
            }
            false
        });
        StateReport {
            valid: first.is_none(),
            detail: first.unwrap_or_default(),
            clearance: least,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use sim_bridge::description::{ArmDescription, BaseRotation, Corridor, JointLimits, Lengths};
    use sim_bridge::fk::ArmKinematics;

    /// The fixture FK agrees with sim-bridge's FK (same DH table) for a yaw-only base.
    #[test]
    fn fk_matches_sim_bridge() {
        let l = [0.3, 0.4, 0.3, 0.5, 0.4];
        let desc = ArmDescription {
            id: sim_bridge::ArmId::Needle,
            base_xyz: [0.6, -1.0, 1.8],
            base_rotation: BaseRotation::Yaw(0.7),
            lengths: Lengths {
                l1: l[0],
                l2: l[1],
                l3: l[2],
                l4: l[3],
                l5: l[4],
            },
            joint_offsets: [0.0; 4],
            limits: JointLimits {
                min: [-3.0; 5],
                max: [3.0; 5],
                vmax: [1.0; 5],
                amax: [1.0; 5],
                jmax: [1.0; 5],
            },
            tool_tip: [0.0, 0.0, -0.1],
            jaw_length: 0.01,
            capsule_radii: [0.03; 8],
        };
        let kin = ArmKinematics::new(
            &desc,
            &Corridor {
                delta: 0.0,
                joint_weights: [1.0; 5],
            },
            false,
        );
        let arm = BenchArm {
            name: "a".into(),
            base_rot: rpy_matrix([0.0, 0.0, 0.7]),
            base_pos: Vector3::new(0.6, -1.0, 1.8),
            l,
            radius: 0.03,
            offset: Some(0),
            fixed: [0.0; 4],
        };
        for q in [
            [0.1, -0.4, 0.9, -0.2],
            [1.2, 0.3, -1.1, -0.05],
            [-1.5, 1.5, 0.0, 0.0],
        ] {
            let o = arm.origins(&q);
            let f = kin.frames(&[q[0], q[1], q[2], q[3], 0.0]);
            for (k, ok) in o.iter().enumerate() {
                assert!((ok - f.frames[k].pos).norm() < 1e-12, "frame {k} at {q:?}");
            }
        }
    }
}
