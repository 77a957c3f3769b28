//! The robot-description hash.
//!
//! SHA-256 over a canonical byte encoding of one [`Setup`], truncated to its first 8 bytes
//! read big-endian as a `u64` (the width the wire contract carries). It covers the setup only:
//! scenarios and obstacles do not change it.
//!
//! # Encoding (version 1)
//! The domain tag `sim-bridge/robot-description/v1`, then the fields in the fixed order of
//! the code below. An `f64` is its IEEE-754 bit pattern, little-endian; an integer is a
//! little-endian `u64`; a string is its UTF-8 length (u64) and bytes; a bool one byte; an
//! enum a one-byte tag then its payload. Floats are the validated values (a base quaternion
//! after normalization), so the hash identifies what the kinematics computes with. Rust
//! parses decimal literals with correct rounding, so the same file gives the same bits on
//! every machine and build.

use sha2::{Digest, Sha256};

use crate::description::{ArmDescription, BaseRotation, Setup};

struct Enc(Sha256);

impl Enc {
    fn f(&mut self, v: f64) {
        self.0.update(v.to_bits().to_le_bytes());
    }
    fn fs(&mut self, v: &[f64]) {
        self.u(v.len() as u64);
        for &x in v {
            self.f(x);
        }
    }
    fn u(&mut self, v: u64) {
        self.0.update(v.to_le_bytes());
    }
    fn b(&mut self, v: bool) {
        self.0.update([u8::from(v)]);
    }
    fn s(&mut self, v: &str) {
        self.u(v.len() as u64);
        self.0.update(v.as_bytes());
    }
}

fn arm(e: &mut Enc, a: &ArmDescription) {
    e.u(a.id as u64);
    e.fs(&a.base_xyz);
    match a.base_rotation {
        BaseRotation::Yaw(y) => {
            e.u(0);
            e.f(y);
        }
        BaseRotation::Quat(q) => {
            e.u(1);
            e.fs(&q);
        }
    }
    let l = &a.lengths;
    e.fs(&[l.l1, l.l2, l.l3, l.l4, l.l5]);
    e.fs(&a.joint_offsets);
    e.fs(&a.limits.min);
    e.fs(&a.limits.max);
    e.fs(&a.limits.vmax);
    e.fs(&a.limits.amax);
    e.fs(&a.limits.jmax);
    e.fs(&a.tool_tip);
    e.f(a.jaw_length);
    e.fs(&a.capsule_radii);
}

/// The full 32-byte digest of the canonical encoding.
pub fn robot_digest(s: &Setup) -> [u8; 32] {
    let mut e = Enc(Sha256::new());
    e.s("sim-bridge/robot-description/v1");
    e.s(&s.name);
    for a in &s.arms {
        arm(&mut e, a);
    }
    let j = &s.jaw;
    e.fs(&[j.closed, j.open, j.hold]);
    e.b(j.open_before_final_approach);
    e.f(j.dwell_after_close);
    let n = &s.needle;
    e.u(n.held_by as u64);
    e.fs(&[n.radius, n.arc, n.wire_diameter, n.hold_s, n.curl]);
    e.u(n.spheres as u64);
    let h = &s.handoff;
    e.fs(&[h.grasp_s, h.pos_tol, h.axis_tol_deg, h.tangent_tol_deg]);
    e.b(h.check_orientation);
    e.f(h.pregrasp_offset);
    e.f(s.corridor.delta);
    e.fs(&s.corridor.joint_weights);
    e.u(s.self_skip.len() as u64);
    for (a, b) in &s.self_skip {
        e.u(*a as u64);
        e.u(*b as u64);
    }
    e.b(s.jaw_opening);
    e.0.finalize().into()
}

/// The robot-description hash: the first 8 bytes of [`robot_digest`], big-endian.
pub fn robot_hash(s: &Setup) -> u64 {
    let d = robot_digest(s);
    u64::from_be_bytes([d[0], d[1], d[2], d[3], d[4], d[5], d[6], d[7]])
}

/// The hash as 16 lowercase hex digits (for logs and JSON).
pub fn robot_hash_hex(s: &Setup) -> String {
    format!("{:016x}", robot_hash(s))
}
