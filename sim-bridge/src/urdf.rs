//! A URDF of a setup, for RViz and Foxglove: both arms' DH chains as joints, the capsules
//! as cylinders with spherical end caps.
//!
//! # The model
//! - Joint names are `<arm>_t1`, `<arm>_t2`, `<arm>_t3` (revolute), `<arm>_d` (prismatic)
//!   and `<arm>_jaw`, with the values of the wire joint vector `q = [t1, t2, t3, d, jaw]`,
//!   so a recorded `ArmState` drives the model directly.
//! - One DH step `A = Rz(θ) Tz(d) Tx(a) Rx(α)` moves before its fixed part, but a URDF joint
//!   applies its fixed origin first and its motion after. So each actuated step is a joint
//!   with an identity origin (the motion about or along z) into an intermediate link
//!   `<arm>_t1_motion`, then a fixed joint with origin `Rz(offset) Tz(d) Tx(a) Rx(α)` (the
//!   joint offset folded in) into the DH frame link `<arm>_link1`. Fixed DH steps are
//!   fixed joints. Link `<arm>_link<i>` is exactly frame `i` of [`crate::fk`].
//! - The jaw: a revolute `<arm>_jaw` at the pivot turns a frame by `jaw` about
//!   `n = tool_axis × jaw_dir`; the two halves are mimic joints with multipliers −½ and −3⁄2
//!   on it, so they sit at `+jaw/2` and `−jaw/2` as the collision model has them (both at 0
//!   when the setup's `jaw_opening` is off).
//! - Capsules hang on the link whose frame carries both of their ends. The carriage
//!   (`o5`→`o6`) is the one capsule whose length changes with `d`, which a rigid URDF link
//!   cannot do: it is drawn as its travel envelope, the segment `o5` + z5·[min(0, d_min),
//!   max(0, d_max)] on `<arm>_link5`.
//! - A fixed `<arm>_tool` link marks the tool tip (the jaw grasp centre).

use std::fmt::Write;

use nalgebra::{Matrix3, Rotation3, Vector3};

use crate::description::Setup;
use crate::fk::{ArmKinematics, Pose};
use crate::ids::{ArmId, Link};
use crate::robot::Robot;

/// The kind of one URDF joint.
#[derive(Debug, Clone, PartialEq)]
pub enum JointKind {
    /// No motion.
    Fixed,
    /// Rotation about `axis` (joint frame), within `[lo, hi]`, at most `vmax`.
    Revolute {
        /// Unit axis.
        axis: Vector3<f64>,
        /// Lower limit.
        lo: f64,
        /// Upper limit.
        hi: f64,
        /// Velocity limit.
        vmax: f64,
        /// `(joint, multiplier)` when it mimics another joint.
        mimic: Option<(String, f64)>,
    },
    /// Translation along `axis`.
    Prismatic {
        /// Unit axis.
        axis: Vector3<f64>,
        /// Lower limit.
        lo: f64,
        /// Upper limit.
        hi: f64,
        /// Velocity limit.
        vmax: f64,
    },
}

/// One joint of the model.
#[derive(Debug, Clone, PartialEq)]
pub struct UrdfJoint {
    /// Its name.
    pub name: String,
    /// Parent link.
    pub parent: String,
    /// Child link.
    pub child: String,
    /// Child frame in the parent frame at zero motion.
    pub origin: Pose,
    /// The motion.
    pub kind: JointKind,
}

/// A capsule drawn on one link: segment `a`-`b` in the link frame, radius `r`.
#[derive(Debug, Clone, PartialEq)]
pub struct UrdfCapsule {
    /// The link.
    pub link: String,
    /// Its name (the collision link's).
    pub name: String,
    /// First end, link frame.
    pub a: Vector3<f64>,
    /// Second end, link frame.
    pub b: Vector3<f64>,
    /// Radius.
    pub r: f64,
}

/// The whole model before it is written as XML.
#[derive(Debug, Clone, PartialEq)]
pub struct UrdfModel {
    /// Robot name.
    pub name: String,
    /// Every link name, the root `world` first.
    pub links: Vec<String>,
    /// Every joint, parents before children.
    pub joints: Vec<UrdfJoint>,
    /// The geometry.
    pub capsules: Vec<UrdfCapsule>,
}

fn dh(theta: f64, d: f64, a: f64, alpha: f64) -> Pose {
    let (st, ct) = theta.sin_cos();
    let (sa, ca) = alpha.sin_cos();
    Pose {
        rot: Matrix3::new(ct, -st * ca, st * sa, st, ct * ca, -ct * sa, 0.0, sa, ca),
        pos: Vector3::new(a * ct, a * st, d),
    }
}

/// Exact fixed DH steps: cosines and sines of the multiples of 90° the chain uses.
fn dh_exact(ct: f64, st: f64, d: f64, a: f64, ca: f64, sa: f64) -> Pose {
    Pose {
        rot: Matrix3::new(ct, -st * ca, st * sa, st, ct * ca, -ct * sa, 0.0, sa, ca),
        pos: Vector3::new(a * ct, a * st, d),
    }
}

fn arm_model(k: &ArmKinematics, jaw_opening: bool, m: &mut UrdfModel) {
    let p = k.id.name();
    let l = &k.lengths;
    let lim = &k.limits;
    let n = |s: &str| format!("{p}_{s}");
    let z = Vector3::z();
    let rev = |j: usize| JointKind::Revolute {
        axis: z,
        lo: lim.min[j],
        hi: lim.max[j],
        vmax: lim.vmax[j],
        mimic: None,
    };
    let mut push = |name: String, parent: String, child: String, origin: Pose, kind: JointKind| {
        m.links.push(child.clone());
        m.joints.push(UrdfJoint {
            name,
            parent,
            child,
            origin,
            kind,
        });
    };
    let id = Pose::identity();
    push(
        n("base"),
        "world".into(),
        n("link0"),
        k.base,
        JointKind::Fixed,
    );
    push(n("t1"), n("link0"), n("t1_motion"), id, rev(0));
    push(
        n("dh1"),
        n("t1_motion"),
        n("link1"),
        dh(k.offsets[0], -l.l1, 0.0, 0.0).mul(&dh_exact(1.0, 0.0, 0.0, 0.0, 0.0, 1.0)),
        JointKind::Fixed,
    );
    push(
        n("dh2"),
        n("link1"),
        n("link2"),
        dh_exact(0.0, -1.0, l.l2, 0.0, -1.0, 0.0),
        JointKind::Fixed,
    );
    push(n("t2"), n("link2"), n("t2_motion"), id, rev(1));
    push(
        n("dh3"),
        n("t2_motion"),
        n("link3"),
        dh(k.offsets[1], 0.0, 0.0, 0.0).mul(&dh_exact(1.0, 0.0, 0.0, l.l4, 0.0, 1.0)),
        JointKind::Fixed,
    );
    push(
        n("dh4"),
        n("link3"),
        n("link4"),
        dh_exact(1.0, 0.0, l.l3, 0.0, 0.0, 1.0),
        JointKind::Fixed,
    );
    push(n("t3"), n("link4"), n("t3_motion"), id, rev(2));
    push(
        n("dh5"),
        n("t3_motion"),
        n("link5"),
        dh(k.offsets[2], 0.0, 0.0, 0.0).mul(&dh_exact(1.0, 0.0, 0.0, l.l5, 0.0, -1.0)),
        JointKind::Fixed,
    );
    push(
        n("d"),
        n("link5"),
        n("d_motion"),
        id,
        JointKind::Prismatic {
            axis: z,
            lo: lim.min[3],
            hi: lim.max[3],
            vmax: lim.vmax[3],
        },
    );
    push(
        n("dh6"),
        n("d_motion"),
        n("link6"),
        dh(0.0, k.offsets[3], 0.0, 0.0),
        JointKind::Fixed,
    );
    push(
        n("tool_tip"),
        n("link6"),
        n("tool"),
        Pose {
            rot: Matrix3::identity(),
            pos: k.tool_tip,
        },
        JointKind::Fixed,
    );
    let axis = k.tool_axis.cross(&k.jaw_dir).normalize();
    let pivot = Pose {
        rot: Matrix3::identity(),
        pos: k.pivot,
    };
    let jaw = |mimic: Option<(String, f64)>| JointKind::Revolute {
        axis,
        lo: lim.min[4],
        hi: lim.max[4],
        vmax: lim.vmax[4],
        mimic,
    };
    push(n("jaw"), n("link6"), n("jaw_frame"), pivot, jaw(None));
    let (left, right) = if jaw_opening {
        (-0.5, -1.5)
    } else {
        (-1.0, -1.0)
    };
    // The mimic limits are those of the halves' own angle range, widened to the product.
    let half = |mult: f64| JointKind::Revolute {
        axis,
        lo: (mult * lim.min[4]).min(mult * lim.max[4]),
        hi: (mult * lim.min[4]).max(mult * lim.max[4]),
        vmax: mult.abs() * lim.vmax[4],
        mimic: Some((n("jaw"), mult)),
    };
    push(
        n("jaw_left_joint"),
        n("jaw_frame"),
        n("jaw_left"),
        id,
        half(left),
    );
    push(
        n("jaw_right_joint"),
        n("jaw_frame"),
        n("jaw_right"),
        id,
        half(right),
    );

    // Capsules: frame i+1 carries the ends o_i and o_{i+1} (see the module docs).
    let q0 = [0.0; 5];
    let fr = k.frames(&q0);
    let o = |i: usize| fr.frames[i].pos;
    let local = |f: usize, w: Vector3<f64>| fr.frames[f].inverse().point(&w);
    let mut cap = |link: String, which: Link, a: Vector3<f64>, b: Vector3<f64>| {
        m.capsules.push(UrdfCapsule {
            link,
            name: format!("{p}_{}", which.name()),
            a,
            b,
            r: k.radii[which.index()],
        });
    };
    let chain = [
        Link::Column,
        Link::Offset,
        Link::LinkL4,
        Link::LinkL3,
        Link::Wrist,
    ];
    for (i, which) in chain.into_iter().enumerate() {
        cap(
            n(&format!("link{}", i + 1)),
            which,
            local(i + 1, o(i)),
            local(i + 1, o(i + 1)),
        );
    }
    let (dlo, dhi) = (lim.min[3] + k.offsets[3], lim.max[3] + k.offsets[3]);
    cap(
        n("link5"),
        Link::Carriage,
        z * dlo.min(0.0),
        z * dhi.max(0.0),
    );
    cap(n("link6"), Link::Shaft, Vector3::zeros(), k.shaft_end);
    let tip = k.tool_axis * k.jaw_length;
    cap(n("jaw_left"), Link::JawLeft, Vector3::zeros(), tip);
    cap(n("jaw_right"), Link::JawRight, Vector3::zeros(), tip);
}

impl UrdfModel {
    /// The model of `setup`: both arms under one `world` link.
    pub fn of(setup: &Setup) -> UrdfModel {
        let robot = Robot::new(setup);
        let mut m = UrdfModel {
            name: format!("davinci_{}", setup.name),
            links: vec!["world".into()],
            joints: Vec::new(),
            capsules: Vec::new(),
        };
        for arm in ArmId::ALL {
            arm_model(robot.arm(arm), setup.jaw_opening, &mut m);
        }
        m
    }

    /// The world pose of every link for joint vectors `q` (wire order per arm), by composing
    /// the joints as a URDF consumer does: `child = parent · origin · motion`.
    pub fn link_poses(&self, q: &[[f64; 5]; 2]) -> Vec<(String, Pose)> {
        let mut out: Vec<(String, Pose)> = vec![("world".into(), Pose::identity())];
        let value = |name: &str| -> f64 {
            for arm in ArmId::ALL {
                for (j, s) in ["t1", "t2", "t3", "d", "jaw"].iter().enumerate() {
                    if name == format!("{}_{s}", arm.name()) {
                        return q[arm.index()][j];
                    }
                }
            }
            0.0
        };
        for j in &self.joints {
            let parent = out
                .iter()
                .find(|(n, _)| *n == j.parent)
                .map_or(Pose::identity(), |(_, p)| *p);
            let motion = match &j.kind {
                JointKind::Fixed => Pose::identity(),
                JointKind::Revolute { axis, mimic, .. } => {
                    let v = match mimic {
                        Some((src, mult)) => mult * value(src),
                        None => value(&j.name),
                    };
                    Pose {
                        rot: *Rotation3::from_axis_angle(&nalgebra::Unit::new_normalize(*axis), v)
                            .matrix(),
                        pos: Vector3::zeros(),
                    }
                }
                JointKind::Prismatic { axis, .. } => Pose {
                    rot: Matrix3::identity(),
                    pos: axis * value(&j.name),
                },
            };
            out.push((j.child.clone(), parent.mul(&j.origin).mul(&motion)));
        }
        out
    }

    /// The URDF XML.
    pub fn to_xml(&self) -> String {
        let mut x = String::new();
        let _ = writeln!(x, r#"<?xml version="1.0"?>"#);
        let _ = writeln!(
            x,
            "<!-- Generated by `sim-bridge urdf` from the setup's DH chain and capsules. -->"
        );
        let _ = writeln!(x, r#"<robot name="{}">"#, self.name);
        let _ = writeln!(
            x,
            r#"  <material name="capsule"><color rgba="0.6 0.65 0.75 1"/></material>"#
        );
        for link in &self.links {
            let caps: Vec<&UrdfCapsule> =
                self.capsules.iter().filter(|c| &c.link == link).collect();
            if caps.is_empty() {
                let _ = writeln!(x, r#"  <link name="{link}"/>"#);
                continue;
            }
            let _ = writeln!(x, r#"  <link name="{link}">"#);
            for c in caps {
                for (tag, extra) in [
                    ("visual", r#"<material name="capsule"/>"#),
                    ("collision", ""),
                ] {
                    for (origin, geom) in capsule_parts(c) {
                        let _ = writeln!(
                            x,
                            r#"    <{tag} name="{}"><origin {}/><geometry>{geom}</geometry>{extra}</{tag}>"#,
                            c.name,
                            origin_attrs(&origin)
                        );
                    }
                }
            }
            let _ = writeln!(x, "  </link>");
        }
        for j in &self.joints {
            let (kind, body) = match &j.kind {
                JointKind::Fixed => ("fixed", String::new()),
                JointKind::Revolute {
                    axis,
                    lo,
                    hi,
                    vmax,
                    mimic,
                } => {
                    let mut b = format!(
                        r#"<axis xyz="{} {} {}"/><limit lower="{lo}" upper="{hi}" velocity="{vmax}" effort="0"/>"#,
                        axis.x, axis.y, axis.z
                    );
                    if let Some((src, mult)) = mimic {
                        let _ = write!(
                            b,
                            r#"<mimic joint="{src}" multiplier="{mult}" offset="0"/>"#
                        );
                    }
                    ("revolute", b)
                }
                JointKind::Prismatic { axis, lo, hi, vmax } => (
                    "prismatic",
                    format!(
                        r#"<axis xyz="{} {} {}"/><limit lower="{lo}" upper="{hi}" velocity="{vmax}" effort="0"/>"#,
                        axis.x, axis.y, axis.z
                    ),
                ),
            };
            let _ = writeln!(
                x,
                r#"  <joint name="{}" type="{kind}"><parent link="{}"/><child link="{}"/><origin {}/>{body}</joint>"#,
                j.name,
                j.parent,
                j.child,
                origin_attrs(&j.origin)
            );
        }
        let _ = writeln!(x, "</robot>");
        x
    }
}

/// `xyz="…" rpy="…"` of a pose; URDF's rpy is `R = Rz(yaw) Ry(pitch) Rx(roll)`.
fn origin_attrs(p: &Pose) -> String {
    let (r, pi, y) = Rotation3::from_matrix_unchecked(p.rot).euler_angles();
    format!(
        r#"xyz="{} {} {}" rpy="{r} {pi} {y}""#,
        p.pos.x, p.pos.y, p.pos.z
    )
}

/// A capsule as a cylinder along its segment plus a sphere at each end.
fn capsule_parts(c: &UrdfCapsule) -> Vec<(Pose, String)> {
    let at = |p: Vector3<f64>| Pose {
        rot: Matrix3::identity(),
        pos: p,
    };
    let sphere = format!(r#"<sphere radius="{}"/>"#, c.r);
    let mut parts = vec![(at(c.a), sphere.clone())];
    let d = c.b - c.a;
    let len = d.norm();
    if len > 1e-9 {
        let rot = Rotation3::rotation_between(&Vector3::z(), &d)
            // Exactly opposite to z: a half turn about x.
            .unwrap_or_else(|| {
                Rotation3::from_axis_angle(&Vector3::x_axis(), std::f64::consts::PI)
            });
        parts.push((
            Pose {
                rot: *rot.matrix(),
                pos: (c.a + c.b) * 0.5,
            },
            format!(r#"<cylinder radius="{}" length="{len}"/>"#, c.r),
        ));
        parts.push((at(c.b), sphere));
    }
    parts
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::SceneFile;

    #[test]
    fn the_urdf_chain_reproduces_the_forward_kinematics_and_the_capsules() {
        let scene = SceneFile::default_scene().unwrap();
        for setup in &scene.setups {
            let robot = Robot::new(setup);
            let model = UrdfModel::of(setup);
            let qs = [
                [[0.1, -0.2, 0.3, 0.02, 0.4], [-1.3, 0.33, 1.9, 0.16, 0.2]],
                [[0.0; 5], [0.5, 0.1, -0.2, -0.05, 0.0]],
            ];
            for q in &qs {
                let poses = model.link_poses(q);
                let pose = |n: &str| poses.iter().find(|(l, _)| l == n).unwrap().1;
                for arm in ArmId::ALL {
                    let k = robot.arm(arm);
                    let fr = k.frames(&q[arm.index()]);
                    for i in 0..7 {
                        let p = pose(&format!("{}_link{i}", arm.name()));
                        assert!(
                            (p.pos - fr.frames[i].pos).norm() < 1e-12,
                            "{} link{i}",
                            setup.name
                        );
                        assert!(
                            (p.rot - fr.frames[i].rot).norm() < 1e-12,
                            "{} link{i}",
                            setup.name
                        );
                    }
                    let tool = pose(&format!("{}_tool", arm.name()));
                    assert!((tool.pos - fr.tool.pos).norm() < 1e-12);
                    // Every capsule except the carriage (drawn as its travel envelope) lands
                    // where the collision model puts it.
                    let g = k.geometry(&q[arm.index()], 0.0);
                    for c in model
                        .capsules
                        .iter()
                        .filter(|c| c.name.starts_with(arm.name()))
                    {
                        let which = Link::from_name(&c.name[arm.name().len() + 1..]).unwrap();
                        if which == Link::Carriage {
                            continue;
                        }
                        let lp = pose(&c.link);
                        let want = g.capsules[which.index()];
                        assert!((lp.point(&c.a) - want.a).norm() < 1e-12, "{}", c.name);
                        assert!((lp.point(&c.b) - want.b).norm() < 1e-12, "{}", c.name);
                        assert_eq!(c.r, want.r);
                    }
                }
            }
            let xml = model.to_xml();
            assert_eq!(xml.matches("<joint ").count(), model.joints.len());
            assert_eq!(xml.matches("<link ").count(), model.links.len());
            assert!(xml.contains(r#"<joint name="gripper_arm_jaw" type="revolute">"#));
        }
    }
}
