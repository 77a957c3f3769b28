//! FK: DESIGN.md regression points and agreement with a plain 4x4 DH product.
#![allow(clippy::unwrap_used, clippy::needless_range_loop)]

use nalgebra::{Matrix4, Quaternion, UnitQuaternion, Vector3};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use sim_bridge::{ArmId, BaseRotation, Robot, SceneFile};

fn robot(name: &str) -> Robot {
    Robot::new(SceneFile::default_scene().unwrap().setup(name).unwrap())
}

#[test]
fn design_regression_points_within_0_1_mm() {
    let r = robot("paper_gazebo");
    let p = r
        .arm(ArmId::Needle)
        .frames(&[0.617, -0.35, -0.0225, -0.15, 0.0])
        .frames[6]
        .pos;
    assert!(
        (p - Vector3::new(1.2078, -1.1132, 0.7138)).norm() < 1e-4,
        "{p:?}"
    );
    let p = r
        .arm(ArmId::Gripper)
        .frames(&[0.92, -0.70, -0.42, -0.25, 0.0])
        .frames[6]
        .pos;
    assert!(
        (p - Vector3::new(1.1220, -1.0136, 0.8947)).norm() < 1e-4,
        "{p:?}"
    );
}

/// Standard DH `Rz(θ) Tz(d) Tx(a) Rx(α)` as a plain 4x4 product, written from the table.
fn dh(theta: f64, d: f64, a: f64, alpha: f64) -> Matrix4<f64> {
    let (st, ct) = theta.sin_cos();
    let (sa, ca) = alpha.sin_cos();
    Matrix4::new(
        ct,
        -st * ca,
        st * sa,
        a * ct, //
        st,
        ct * ca,
        -ct * sa,
        a * st, //
        0.0,
        sa,
        ca,
        d, //
        0.0,
        0.0,
        0.0,
        1.0,
    )
}

#[test]
fn fk_matches_plain_dh_product_on_random_joints() {
    let f = SceneFile::default_scene().unwrap();
    let mut rng = ChaCha8Rng::seed_from_u64(3);
    let h = std::f64::consts::FRAC_PI_2;
    for setup in &f.setups {
        let r = Robot::new(setup);
        for id in ArmId::ALL {
            let desc = setup.arm(id);
            let l = desc.lengths;
            let base = match desc.base_rotation {
                BaseRotation::Yaw(y) => {
                    let mut m = Matrix4::new_rotation(Vector3::z() * y);
                    m[(0, 3)] = desc.base_xyz[0];
                    m[(1, 3)] = desc.base_xyz[1];
                    m[(2, 3)] = desc.base_xyz[2];
                    m
                }
                BaseRotation::Quat(q) => {
                    let uq =
                        UnitQuaternion::from_quaternion(Quaternion::new(q[3], q[0], q[1], q[2]));
                    let mut m = uq.to_homogeneous();
                    m[(0, 3)] = desc.base_xyz[0];
                    m[(1, 3)] = desc.base_xyz[1];
                    m[(2, 3)] = desc.base_xyz[2];
                    m
                }
            };
            for _ in 0..500 {
                let mut q = [0.0; 5];
                for (i, qi) in q.iter_mut().enumerate() {
                    *qi = rng.random_range(desc.limits.min[i]..=desc.limits.max[i]);
                }
                let o = desc.joint_offsets;
                let (t1, t2, t3, d) = (q[0] + o[0], q[1] + o[1], q[2] + o[2], q[3] + o[3]);
                let a = [
                    dh(t1, -l.l1, 0.0, h),
                    dh(-h, l.l2, 0.0, std::f64::consts::PI),
                    dh(t2, 0.0, l.l4, h),
                    dh(0.0, l.l3, 0.0, h),
                    dh(t3, 0.0, l.l5, -h),
                    dh(0.0, d, 0.0, 0.0),
                ];
                let fr = r.arm(id).frames(&q);
                let mut t = base;
                for (i, ai) in a.iter().enumerate() {
                    t *= ai;
                    let p = fr.frames[i + 1].pos;
                    let pt = Vector3::new(t[(0, 3)], t[(1, 3)], t[(2, 3)]);
                    assert!(
                        (p - pt).norm() < 1e-6,
                        "frame {} of {id}: {p:?} vs {pt:?}",
                        i + 1
                    );
                    for c in 0..3 {
                        for rr in 0..3 {
                            assert!((fr.frames[i + 1].rot[(rr, c)] - t[(rr, c)]).abs() < 1e-9);
                        }
                    }
                }
                let tt = desc.tool_tip;
                let tip = t * nalgebra::Vector4::new(tt[0], tt[1], tt[2], 1.0);
                assert!((fr.tool.pos - Vector3::new(tip[0], tip[1], tip[2])).norm() < 1e-6);
            }
        }
    }
}

#[test]
fn fk_is_deterministic() {
    let r = robot("canonical");
    let q = [0.3, -0.2, 1.1, 0.05, 0.4];
    let a = r.arm(ArmId::Gripper).geometry(&q, 0.001);
    let b = r.arm(ArmId::Gripper).geometry(&q, 0.001);
    assert_eq!(format!("{a:?}"), format!("{b:?}"));
}

#[test]
fn capsule_chain_connects_frames_and_jaws_open() {
    let r = robot("canonical");
    let arm = r.arm(ArmId::Gripper);
    let q = [0.3, -0.2, 1.1, 0.05, 1.0];
    let fr = arm.frames(&q);
    let g = arm.geometry(&q, 0.0);
    for i in 0..6 {
        assert_eq!(g.capsules[i].a, fr.frames[i].pos);
        assert_eq!(g.capsules[i].b, fr.frames[i + 1].pos);
    }
    // The jaw pivot is 10 mm above the tip along the tool axis (-z6); the shaft capsule
    // starts at o6 and ends one shaft radius (4 mm) short of the pivot.
    let pivot = g.capsules[7].a;
    assert_eq!(g.capsules[8].a, pivot);
    let z6 = fr.tool.rot.column(2).into_owned();
    assert!((pivot - (fr.tool.pos + z6 * 0.010)).norm() < 1e-12);
    assert_eq!(g.capsules[6].a, fr.frames[6].pos);
    assert!((g.capsules[6].b - (pivot + z6 * 0.004)).norm() < 1e-12);
    // Jaw halves: length jaw_length, opened by jaw/2 each side, symmetric about the axis.
    let (l, r_) = (g.capsules[7], g.capsules[8]);
    assert!(((l.b - l.a).norm() - 0.010).abs() < 1e-12);
    let axis = (fr.tool.pos - pivot).normalize();
    let ang = ((l.b - l.a).normalize().dot(&axis)).acos();
    assert!((ang - 0.5).abs() < 1e-9);
    assert!(((r_.b - r_.a).normalize().dot(&axis).acos() - 0.5).abs() < 1e-9);
    assert!(((l.b + r_.b) * 0.5 - (pivot + axis * 0.010 * 0.5f64.cos())).norm() < 1e-12);
    // Closed jaws end at the tool tip.
    let g0 = arm.geometry(&[0.3, -0.2, 1.1, 0.05, 0.0], 0.0);
    assert!((g0.capsules[7].b - fr.tool.pos).norm() < 1e-12);
}
