//! Forward kinematics: frames, tool pose and capsule chain of one arm.
//!
//! The chain is the paper's table in standard DH (`A = Rz(θ) Tz(d) Tx(a) Rx(α)`):
//!
//! | i | θ | d | a | α |
//! |---|---|---|---|---|
//! | 0→1 | θ1 | −l1 | 0 | 90° |
//! | 1→2 | −90° | l2 | 0 | 180° |
//! | 2→3 | θ2 | 0 | l4 | 90° |
//! | 3→4 | 0 | l3 | 0 | 90° |
//! | 4→5 | θ3 | 0 | l5 | −90° |
//! | 5→6 | 0 | d | 0 | 0 |
//!
//! with `[θ1, θ2, θ3, d] = q[0..4] + joint_offsets`. The fixed angles use exact cosines and
//! sines (0, ±1) so that the fixed joints add no rounding. Everything here is stack-only.

use nalgebra::{Matrix3, Quaternion, Rotation3, UnitQuaternion, Vector3};

use crate::description::{ArmDescription, BaseRotation, Corridor, JointLimits, Lengths};
use crate::ids::{ArmId, Link, NUM_LINKS};

/// A rigid transform as a rotation matrix and a translation (cheaper to compose than a
/// quaternion isometry and directly usable for points).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Pose {
    /// Rotation (columns are the frame's axes in the parent frame).
    pub rot: Matrix3<f64>,
    /// Origin in the parent frame.
    pub pos: Vector3<f64>,
}

impl Pose {
    /// The identity.
    pub fn identity() -> Pose {
        Pose {
            rot: Matrix3::identity(),
            pos: Vector3::zeros(),
        }
    }

    /// Compose: `self * other`.
    #[inline]
    pub fn mul(&self, other: &Pose) -> Pose {
        Pose {
            rot: self.rot * other.rot,
            pos: self.pos + self.rot * other.pos,
        }
    }

    /// Map a point of this frame to the parent frame.
    #[inline]
    pub fn point(&self, p: &Vector3<f64>) -> Vector3<f64> {
        self.pos + self.rot * p
    }

    /// Map a direction of this frame to the parent frame.
    #[inline]
    pub fn vector(&self, v: &Vector3<f64>) -> Vector3<f64> {
        self.rot * v
    }

    /// The inverse transform.
    #[inline]
    pub fn inverse(&self) -> Pose {
        let rt = self.rot.transpose();
        Pose {
            rot: rt,
            pos: -(rt * self.pos),
        }
    }

    /// Axis `i` (0 = x, 1 = y, 2 = z) of this frame in the parent frame.
    #[inline]
    pub fn axis(&self, i: usize) -> Vector3<f64> {
        self.rot.column(i).into_owned()
    }

    /// The rotation as a unit quaternion `[x, y, z, w]` with `w >= 0` (deterministic sign).
    pub fn quat_xyzw(&self) -> [f64; 4] {
        let q = UnitQuaternion::from_rotation_matrix(&Rotation3::from_matrix_unchecked(self.rot));
        let c = q.coords; // nalgebra stores [x, y, z, w]
        let s = if c[3] < 0.0 { -1.0 } else { 1.0 };
        [s * c[0], s * c[1], s * c[2], s * c[3]]
    }

    /// From a position and a rotation about z.
    pub fn from_xyz_yaw(xyz: [f64; 3], yaw: f64) -> Pose {
        let (s, c) = yaw.sin_cos();
        Pose {
            rot: Matrix3::new(c, -s, 0.0, s, c, 0.0, 0.0, 0.0, 1.0),
            pos: Vector3::from(xyz),
        }
    }

    /// From a position and a quaternion `[x, y, z, w]` (normalized here).
    pub fn from_xyz_quat(xyz: [f64; 3], q: [f64; 4]) -> Pose {
        let uq = UnitQuaternion::from_quaternion(Quaternion::new(q[3], q[0], q[1], q[2]));
        Pose {
            rot: *uq.to_rotation_matrix().matrix(),
            pos: Vector3::from(xyz),
        }
    }
}

/// One capsule: the segment `a`-`b` swept by a ball of radius `r` (world frame).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Capsule {
    /// First endpoint.
    pub a: Vector3<f64>,
    /// Second endpoint.
    pub b: Vector3<f64>,
    /// Radius.
    pub r: f64,
}

impl Capsule {
    /// Centre and radius of a ball enclosing the capsule (bounding volume).
    #[inline]
    pub fn bounding_sphere(&self) -> (Vector3<f64>, f64) {
        (
            (self.a + self.b) * 0.5,
            (self.b - self.a).norm() * 0.5 + self.r,
        )
    }
}

/// An axis-aligned box.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Aabb {
    /// Lower corner.
    pub min: Vector3<f64>,
    /// Upper corner.
    pub max: Vector3<f64>,
}

impl Aabb {
    /// Squared distance between two boxes (0 when they overlap).
    #[inline]
    pub fn dist2(&self, o: &Aabb) -> f64 {
        let mut d2 = 0.0;
        for i in 0..3 {
            let g = (o.min[i] - self.max[i]).max(self.min[i] - o.max[i]);
            if g > 0.0 {
                d2 += g * g;
            }
        }
        d2
    }

    /// Squared distance from a point to the box (0 inside).
    #[inline]
    pub fn dist2_point(&self, p: &Vector3<f64>) -> f64 {
        let mut d2 = 0.0;
        for i in 0..3 {
            let g = (self.min[i] - p[i]).max(p[i] - self.max[i]);
            if g > 0.0 {
                d2 += g * g;
            }
        }
        d2
    }
}

/// All frames of one arm in the world: `frames[0]` is the base, `frames[6]` the last DH frame.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ArmFrames {
    /// World poses of DH frames 0..=6.
    pub frames: [Pose; 7],
    /// Tool pose: frame 6's rotation at the tool tip (jaw grasp centre).
    pub tool: Pose,
}

/// The collision geometry of one arm at one configuration.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ArmGeometry {
    /// Capsules indexed by [`Link::index`], radii possibly inflated.
    pub capsules: [Capsule; NUM_LINKS],
    /// Tool pose in the world (carries the needle when this arm holds it).
    pub tool: Pose,
    /// Box around all capsules (radii included).
    pub aabb: Aabb,
}

/// The precomputed kinematic model of one arm (from its [`ArmDescription`]).
#[derive(Debug, Clone, PartialEq)]
pub struct ArmKinematics {
    /// Which arm.
    pub id: ArmId,
    /// Base pose in the world.
    pub base: Pose,
    /// DH lengths.
    pub lengths: Lengths,
    /// `q_dh = q + offsets`.
    pub offsets: [f64; 4],
    /// Limits.
    pub limits: JointLimits,
    /// Tool tip in frame 6.
    pub tool_tip: Vector3<f64>,
    /// Jaw half length.
    pub jaw_length: f64,
    /// Capsule radii per link (both jaw halves use the file's last radius).
    pub radii: [f64; NUM_LINKS],
    /// Unit tool axis in frame 6 (o6 towards the tool tip).
    pub tool_axis: Vector3<f64>,
    /// Jaw pivot in frame 6 (`tool_tip - jaw_length * tool_axis`).
    pub pivot: Vector3<f64>,
    /// Unit jaw opening direction in frame 6 (y6 made orthogonal to the tool axis).
    pub jaw_dir: Vector3<f64>,
    /// Weights of the setup's joint metric (used to pick IK branches near a seed).
    pub weights: [f64; 5],
    /// Whether the jaw halves open with `q[4]` (the setup's `collision.jaw_opening`).
    pub jaw_opening: bool,
    /// Shaft capsule end in frame 6: the pivot moved back by the shaft radius, so that the
    /// capsule's end cap ends at the pivot instead of overshooting into the jaw (where the
    /// holder carries the needle) by one radius.
    pub shaft_end: Vector3<f64>,
}

/// One DH step `T * Rz(θ) Tz(d) Tx(a) Rx(α)` with precomputed sines and cosines.
#[inline(always)]
fn dh_step(t: &Pose, ct: f64, st: f64, d: f64, a: f64, ca: f64, sa: f64) -> Pose {
    let r = Matrix3::new(ct, -st * ca, st * sa, st, ct * ca, -ct * sa, 0.0, sa, ca);
    let p = Vector3::new(a * ct, a * st, d);
    Pose {
        rot: t.rot * r,
        pos: t.pos + t.rot * p,
    }
}

impl ArmKinematics {
    /// Precompute the model of one arm.
    pub fn new(desc: &ArmDescription, corridor: &Corridor, jaw_opening: bool) -> ArmKinematics {
        let base = match desc.base_rotation {
            BaseRotation::Yaw(y) => Pose::from_xyz_yaw(desc.base_xyz, y),
            BaseRotation::Quat(q) => Pose::from_xyz_quat(desc.base_xyz, q),
        };
        let tool_tip = Vector3::from(desc.tool_tip);
        // Validation guarantees |tool_tip| > jaw_length > 0 and a tool axis not parallel to y6.
        let tool_axis = tool_tip / tool_tip.norm();
        let y6 = Vector3::y();
        let jaw_dir = (y6 - tool_axis * tool_axis.dot(&y6)).normalize();
        let mut radii = [0.0; NUM_LINKS];
        radii[..8].copy_from_slice(&desc.capsule_radii);
        radii[Link::JawRight.index()] = desc.capsule_radii[7];
        let pivot = tool_tip - tool_axis * desc.jaw_length;
        let shaft_back = radii[Link::Shaft.index()].min(pivot.norm());
        ArmKinematics {
            id: desc.id,
            base,
            lengths: desc.lengths,
            offsets: desc.joint_offsets,
            limits: desc.limits,
            tool_tip,
            jaw_length: desc.jaw_length,
            radii,
            tool_axis,
            pivot,
            jaw_dir,
            weights: corridor.joint_weights,
            jaw_opening,
            shaft_end: pivot - tool_axis * shaft_back,
        }
    }

    /// World poses of all DH frames and the tool.
    ///
    /// # Performance
    /// Three `sin_cos` and six 3×3 products; no allocation.
    pub fn frames(&self, q: &[f64; 5]) -> ArmFrames {
        let l = &self.lengths;
        let (s1, c1) = (q[0] + self.offsets[0]).sin_cos();
        let (s2, c2) = (q[1] + self.offsets[1]).sin_cos();
        let (s3, c3) = (q[2] + self.offsets[2]).sin_cos();
        let d = q[3] + self.offsets[3];
        let f0 = self.base;
        let f1 = dh_step(&f0, c1, s1, -l.l1, 0.0, 0.0, 1.0);
        let f2 = dh_step(&f1, 0.0, -1.0, l.l2, 0.0, -1.0, 0.0);
        let f3 = dh_step(&f2, c2, s2, 0.0, l.l4, 0.0, 1.0);
        let f4 = dh_step(&f3, 1.0, 0.0, l.l3, 0.0, 0.0, 1.0);
        let f5 = dh_step(&f4, c3, s3, 0.0, l.l5, 0.0, -1.0);
        let f6 = Pose {
            rot: f5.rot,
            pos: f5.pos + f5.rot.column(2) * d,
        };
        let tool = Pose {
            rot: f6.rot,
            pos: f6.point(&self.tool_tip),
        };
        ArmFrames {
            frames: [f0, f1, f2, f3, f4, f5, f6],
            tool,
        }
    }

    /// The tool pose only.
    #[inline]
    pub fn tool_pose(&self, q: &[f64; 5]) -> Pose {
        self.frames(q).tool
    }

    /// Capsules, tool pose and bounding box at `q`, every radius grown by `inflate` (m).
    ///
    /// # Performance
    /// FK plus 9 capsules and a box; no allocation (runs in the planner's inner loop).
    pub fn geometry(&self, q: &[f64; 5], inflate: f64) -> ArmGeometry {
        let fr = self.frames(q);
        self.geometry_from_frames(&fr, q[4], inflate)
    }

    /// As [`ArmKinematics::geometry`], from frames already computed.
    pub fn geometry_from_frames(&self, fr: &ArmFrames, jaw: f64, inflate: f64) -> ArmGeometry {
        let f = &fr.frames;
        let o: [Vector3<f64>; 7] = [
            f[0].pos, f[1].pos, f[2].pos, f[3].pos, f[4].pos, f[5].pos, f[6].pos,
        ];
        let pivot = f[6].point(&self.pivot);
        let half = if self.jaw_opening { 0.5 * jaw } else { 0.0 };
        let (sa, ca) = half.sin_cos();
        let along = f[6].vector(&self.tool_axis) * (self.jaw_length * ca);
        let side = f[6].vector(&self.jaw_dir) * (self.jaw_length * sa);
        let ends = [
            (o[0], o[1]),
            (o[1], o[2]),
            (o[2], o[3]),
            (o[3], o[4]),
            (o[4], o[5]),
            (o[5], o[6]),
            (o[6], f[6].point(&self.shaft_end)),
            (pivot, pivot + along + side),
            (pivot, pivot + along - side),
        ];
        let mut capsules = [Capsule {
            a: Vector3::zeros(),
            b: Vector3::zeros(),
            r: 0.0,
        }; NUM_LINKS];
        let mut min = Vector3::repeat(f64::INFINITY);
        let mut max = Vector3::repeat(f64::NEG_INFINITY);
        for (i, (a, b)) in ends.into_iter().enumerate() {
            let r = self.radii[i] + inflate;
            capsules[i] = Capsule { a, b, r };
            let rv = Vector3::repeat(r);
            min = min.inf(&(a.inf(&b) - rv));
            max = max.sup(&(a.sup(&b) + rv));
        }
        ArmGeometry {
            capsules,
            tool: fr.tool,
            aabb: Aabb { min, max },
        }
    }

    /// The DH joint values `[θ1, θ2, θ3, d]` of `q`.
    #[inline]
    pub fn dh_joints(&self, q: &[f64; 5]) -> [f64; 4] {
        [
            q[0] + self.offsets[0],
            q[1] + self.offsets[1],
            q[2] + self.offsets[2],
            q[3] + self.offsets[3],
        ]
    }
}
