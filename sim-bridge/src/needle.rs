//! The suture needle: a circular arc, its collision spheres and its placement on the holder.
//!
//! # Needle frame
//! Origin at the arc centre, arc in the x-y plane, `z` its normal. The point at arc fraction
//! `s` (0 = swage, 1 = point) is `radius (cos sθ, sin sθ, 0)` with `θ = arc`; the tangent
//! (direction of increasing `s`) is `(-sin sθ, cos sθ, 0)`.
//!
//! # Grasp by the holder (the scene file's rule)
//! The holder's tool tip is the point at `hold_s`; the needle plane is ⟂ the holder's tool
//! axis; the tangent there is the holder's `+x6`; the centre is at `tip + curl·radius·y6`.
//! This gives needle axes, in the holder's tool frame, `u = -curl·y6`, `v = x6`,
//! `x_N = cos(θh) u - sin(θh) v`, `y_N = sin(θh) u + cos(θh) v`, `z_N = curl·z6`.
//!
//! # Collision model
//! `n` spheres centred on the arc at equal arc spacing `h = arc·radius/(n-1)`, each of radius
//! `wire_diameter/2 + h/2`: every point of the wire is within `h/2` (chord ≤ arc) of a centre,
//! so the spheres contain the whole wire. 24 spheres on the shipped needle give 1.37 mm.

use nalgebra::{Matrix3, Vector3};

use crate::description::{MAX_NEEDLE_SPHERES, NeedleDescription};
use crate::fk::Pose;
use crate::ids::ArmId;

/// Where the needle is: which arm holds it and the needle frame in that arm's tool frame.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct NeedlePlacement {
    /// The arm carrying the needle.
    pub holder: ArmId,
    /// Needle frame expressed in the holder's tool frame.
    pub tool_from_needle: Pose,
}

/// The needle's geometry, precomputed.
#[derive(Debug, Clone, PartialEq)]
pub struct NeedleModel {
    /// The description it was built from.
    pub desc: NeedleDescription,
    /// Collision sphere centres in the needle frame (first `count` used).
    pub centers: [Vector3<f64>; MAX_NEEDLE_SPHERES],
    /// Number of spheres.
    pub count: usize,
    /// Radius of every collision sphere (covers the wire between centres).
    pub sphere_radius: f64,
    /// Radius of a ball about the needle origin containing all spheres.
    pub bound_radius: f64,
}

impl NeedleModel {
    /// Build from the description.
    pub fn new(desc: &NeedleDescription) -> NeedleModel {
        let n = desc.spheres.clamp(2, MAX_NEEDLE_SPHERES);
        let mut centers = [Vector3::zeros(); MAX_NEEDLE_SPHERES];
        for (k, c) in centers.iter_mut().enumerate().take(n) {
            *c = Self::point_local_of(desc, k as f64 / (n - 1) as f64);
        }
        let h = desc.arc * desc.radius / (n - 1) as f64;
        let sphere_radius = 0.5 * desc.wire_diameter + 0.5 * h;
        NeedleModel {
            desc: *desc,
            centers,
            count: n,
            sphere_radius,
            bound_radius: desc.radius + sphere_radius,
        }
    }

    fn point_local_of(d: &NeedleDescription, s: f64) -> Vector3<f64> {
        let (sn, cs) = (s * d.arc).sin_cos();
        Vector3::new(d.radius * cs, d.radius * sn, 0.0)
    }

    /// Arc point at fraction `s` in the needle frame.
    pub fn point_local(&self, s: f64) -> Vector3<f64> {
        Self::point_local_of(&self.desc, s)
    }

    /// Unit tangent (increasing `s`) at fraction `s` in the needle frame.
    pub fn tangent_local(&self, s: f64) -> Vector3<f64> {
        let (sn, cs) = (s * self.desc.arc).sin_cos();
        Vector3::new(-sn, cs, 0.0)
    }

    /// The needle frame in the holder's tool frame by the grasp rule (see module docs).
    pub fn hold_transform(&self) -> Pose {
        let d = &self.desc;
        let th = d.hold_s * d.arc;
        let (sh, ch) = th.sin_cos();
        let u = Vector3::new(0.0, -d.curl, 0.0);
        let v = Vector3::x();
        let xn = u * ch - v * sh;
        let yn = u * sh + v * ch;
        let zn = Vector3::new(0.0, 0.0, d.curl);
        Pose {
            rot: Matrix3::from_columns(&[xn, yn, zn]),
            pos: Vector3::new(0.0, d.curl * d.radius, 0.0),
        }
    }

    /// The placement at the start of every scenario: held by `held_by` with the grasp rule.
    pub fn initial_placement(&self) -> NeedlePlacement {
        NeedlePlacement {
            holder: self.desc.held_by,
            tool_from_needle: self.hold_transform(),
        }
    }

    /// The needle frame in the world, from the holder's tool pose.
    #[inline]
    pub fn world_pose(&self, placement: &NeedlePlacement, holder_tool: &Pose) -> Pose {
        holder_tool.mul(&placement.tool_from_needle)
    }

    /// The placement after `receiver` has grasped the needle at its tool pose: the needle
    /// keeps its world pose and is now carried by the receiver.
    pub fn transfer(
        &self,
        needle_world: &Pose,
        receiver: ArmId,
        receiver_tool: &Pose,
    ) -> NeedlePlacement {
        NeedlePlacement {
            holder: receiver,
            tool_from_needle: receiver_tool.inverse().mul(needle_world),
        }
    }
}
