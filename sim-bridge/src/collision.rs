//! Collision and clearance of the two arms, the needle and the scene.
//!
//! # Model
//! - Each arm is a chain of 9 capsules ([`Link`]); radii may be inflated per arm (corridor).
//! - Obstacles: spheres inflated by the scenario's `needle_margin`, and the floor plane.
//! - The needle: spheres on its arc ([`NeedleModel`]) carried by the holder's tool frame;
//!   they are inflated with the holder's capsules.
//! - Pairs checked: every arm capsule against the floor and each sphere; within an arm every
//!   pair except adjacent capsules (the two jaw halves count as adjacent: they share the
//!   pivot) and the setup's `self_skip` list; every capsule of one arm against every capsule
//!   of the other; every needle sphere against the floor, the spheres and every capsule of
//!   both arms, except the jaw contacts that [`AllowedContacts`] permits at this step.
//!
//! # Bounding volumes first
//! Per arm a box around all capsules, per capsule a bounding ball, and for the needle a ball
//! about its centre. A pair's exact distance is computed only when its bounding volumes are
//! closer than the threshold that matters (0 for a yes/no check, the best clearance so far
//! for a report).
//!
//! # Determinism
//! Pairs are visited in a fixed order (per arm: floor, spheres, self; then arm–arm; then
//! needle), so the first colliding pair of a report is reproducible.

use core::fmt;

use nalgebra::Vector3;

use crate::description::{MAX_NEEDLE_SPHERES, Setup};
use crate::fk::{ArmGeometry, Capsule};
use crate::geometry::{point_segment_dist2, segment_segment_dist2};
use crate::ids::{ArmId, Link, NUM_LINKS};
use crate::metric::{MotionRates, NEEDLE_DEPTH, link_depth};
use crate::needle::{NeedleModel, NeedlePlacement};
use crate::robot::Robot;
use crate::scene::Obstacles;

/// Which jaw–needle contacts are allowed at one step of a task (indexed by arm).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct AllowedContacts {
    /// `jaw_needle[arm]`: that arm's jaw halves may touch the needle.
    pub jaw_needle: [bool; 2],
}

/// The steps of a needle handoff, for [`AllowedContacts::for_step`].
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum HandoffStep {
    /// The holder carries the needle; the receiver moves freely (transit, opening its jaw).
    Transit,
    /// The receiver's final approach, pre-grasp to grasp.
    FinalApproach,
    /// The receiver's jaw closes on the needle and dwells.
    Grasp,
    /// The holder's jaw opens.
    Release,
    /// The receiver retracts with the needle, leaving the holder's open jaw.
    Retract,
    /// After the retract: the receiver is the new holder, the old holder moves freely.
    Done,
}

impl AllowedContacts {
    /// No contact allowed.
    pub const NONE: AllowedContacts = AllowedContacts {
        jaw_needle: [false, false],
    };

    /// Only `arm`'s jaw may touch the needle (the arm carrying it).
    pub const fn holder_only(arm: ArmId) -> AllowedContacts {
        let mut jaw_needle = [false, false];
        jaw_needle[arm.index()] = true;
        AllowedContacts { jaw_needle }
    }

    /// The allowed-contact list of DESIGN.md §3 for one handoff step, with `giver` the arm
    /// that holds the needle when the handoff starts.
    ///
    /// # Behavior
    /// The receiver's jaw may touch the needle on the final approach and after the grasp;
    /// the giver's jaw until the release and the retract that follows.
    pub const fn for_step(step: HandoffStep, giver: ArmId) -> AllowedContacts {
        match step {
            HandoffStep::Transit => AllowedContacts::holder_only(giver),
            HandoffStep::FinalApproach
            | HandoffStep::Grasp
            | HandoffStep::Release
            | HandoffStep::Retract => AllowedContacts {
                jaw_needle: [true, true],
            },
            HandoffStep::Done => AllowedContacts::holder_only(giver.other()),
        }
    }
}

/// What a validity check is asked about, besides the joints.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CheckRequest {
    /// Where the needle is; `None` when there is no needle in the scene.
    pub needle: Option<NeedlePlacement>,
    /// Jaw–needle contacts allowed at this step.
    pub allowed: AllowedContacts,
    /// Radius inflation of each arm's capsules (m), e.g. the corridor's Cartesian bound.
    pub inflate: [f64; 2],
}

/// A body in a contact report.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Body {
    /// A capsule of an arm.
    Arm(ArmId, Link),
    /// An obstacle sphere (index into the scenario's spheres).
    Sphere(usize),
    /// The floor plane.
    Floor,
    /// The needle (index of its collision sphere).
    Needle(usize),
}

/// One pair and its signed clearance (m): distance between surfaces, negative when they
/// overlap.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Contact {
    /// First body (the arm capsule, or the needle, when one is involved).
    pub a: Body,
    /// Second body.
    pub b: Body,
    /// Signed clearance (m).
    pub clearance: f64,
}

/// A detailed validity check.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CheckReport {
    /// No pair (outside the allowed contacts) overlaps.
    pub valid: bool,
    /// The first overlapping pair in the fixed check order.
    pub first_collision: Option<Contact>,
    /// The pair of least clearance (exact over all checked pairs).
    pub closest: Option<Contact>,
}

impl CheckReport {
    /// The least signed clearance (m), `+inf` if nothing was checked.
    pub fn min_clearance(&self) -> f64 {
        self.closest.map_or(f64::INFINITY, |c| c.clearance)
    }
}

/// The checker's world: both arms, the needle model and one scenario's obstacles.
#[derive(Debug, Clone)]
pub struct World {
    /// The robot.
    pub robot: Robot,
    /// The needle.
    pub needle: NeedleModel,
    /// Obstacles as given (names for reports).
    pub obstacles: Obstacles,
    /// Sphere centres and inflated radii.
    spheres: Vec<(Vector3<f64>, f64)>,
    /// Self-collision pairs to check (i < j), in a fixed order.
    self_pairs: Vec<(usize, usize)>,
}

/// Receives pairs whose bounding volumes are within the threshold.
trait Sink {
    /// Only pairs whose clearance may be below this matter.
    fn threshold(&self) -> f64;
    /// Whether arm `arm` (index) moves; pairs of bodies that all stay put only matter when
    /// they overlap. Default: every arm moves.
    #[inline(always)]
    fn moves(&self, arm: usize) -> bool {
        let _ = arm;
        true
    }
    /// The threshold for a pair with (`moving`) or without a moving body.
    #[inline(always)]
    fn threshold_for(&self, moving: bool) -> f64 {
        if moving {
            self.threshold()
        } else {
            self.threshold().min(0.0)
        }
    }
    /// A pair with squared core distance `d2` and radius sum `rsum`; `true` stops the check.
    fn pair(&mut self, a: Body, b: Body, d2: f64, rsum: f64) -> bool;
    /// A floor pair with its signed clearance.
    fn floor(&mut self, a: Body, clearance: f64) -> bool;
}

/// Whether a clearance `sqrt(d2) - rsum` may be below `thr`.
#[inline(always)]
fn may_be_below(d2: f64, rsum: f64, thr: f64) -> bool {
    let t = rsum + thr;
    t > 0.0 && d2 < t * t
}

/// Yes/no: stop at the first overlap.
struct Hit(Option<(Body, Body)>);

impl Sink for Hit {
    #[inline(always)]
    fn threshold(&self) -> f64 {
        0.0
    }
    #[inline(always)]
    fn pair(&mut self, a: Body, b: Body, d2: f64, rsum: f64) -> bool {
        if d2 < rsum * rsum {
            self.0 = Some((a, b));
            return true;
        }
        false
    }
    #[inline(always)]
    fn floor(&mut self, a: Body, clearance: f64) -> bool {
        if clearance < 0.0 {
            self.0 = Some((a, Body::Floor));
            return true;
        }
        false
    }
}

/// Full report: first overlap and least clearance.
struct Report {
    first: Option<Contact>,
    closest: Option<Contact>,
}

impl Report {
    fn record(&mut self, c: Contact) {
        if c.clearance < 0.0 && self.first.is_none() {
            self.first = Some(c);
        }
        if self.closest.is_none_or(|b| c.clearance < b.clearance) {
            self.closest = Some(c);
        }
    }
}

impl Sink for Report {
    fn threshold(&self) -> f64 {
        self.closest.map_or(f64::INFINITY, |c| c.clearance)
    }
    fn pair(&mut self, a: Body, b: Body, d2: f64, rsum: f64) -> bool {
        self.record(Contact {
            a,
            b,
            clearance: d2.sqrt() - rsum,
        });
        false
    }
    fn floor(&mut self, a: Body, clearance: f64) -> bool {
        self.record(Contact {
            a,
            b: Body::Floor,
            clearance,
        });
        false
    }
}

/// Free radius: how far (in weighted joint units) the configuration can move before any
/// pair may touch, from each pair's clearance over the rate at which it can close.
struct Reach<'r> {
    rates: &'r MotionRates,
    /// The needle's holder (the needle moves with it).
    holder: usize,
    /// The least radius so far (0: a pair overlaps).
    best: f64,
}

impl Reach<'_> {
    /// The arm and depth of a moving body; `None` for the floor and the spheres.
    fn place(&self, b: Body) -> Option<(usize, usize)> {
        match b {
            Body::Arm(arm, link) => Some((arm.index(), link_depth(link))),
            Body::Needle(_) => Some((self.holder, NEEDLE_DEPTH)),
            Body::Sphere(_) | Body::Floor => None,
        }
    }

    fn record(&mut self, a: Body, b: Body, clearance: f64) -> bool {
        if clearance < 0.0 {
            self.best = 0.0;
            return true;
        }
        let rate = match (self.place(a), self.place(b)) {
            (Some(x), Some(y)) => self.rates.pair(x, y),
            (Some((arm, k)), None) | (None, Some((arm, k))) => self.rates.single(arm, k),
            (None, None) => 0.0,
        };
        if rate > 0.0 {
            self.best = self.best.min(clearance / rate);
        }
        false
    }
}

impl Sink for Reach<'_> {
    #[inline(always)]
    fn moves(&self, arm: usize) -> bool {
        self.rates.moves(arm)
    }
    #[inline(always)]
    fn threshold(&self) -> f64 {
        // A pair of clearance c and rate k lowers the radius only if c < best·k ≤ best·k_max.
        let k_max = self.rates.max_pair();
        if k_max > 0.0 { self.best * k_max } else { 0.0 }
    }
    #[inline(always)]
    fn pair(&mut self, a: Body, b: Body, d2: f64, rsum: f64) -> bool {
        self.record(a, b, d2.sqrt() - rsum)
    }
    #[inline(always)]
    fn floor(&mut self, a: Body, clearance: f64) -> bool {
        self.record(a, Body::Floor, clearance)
    }
}

/// Bounding balls of the capsules of one arm.
#[inline(always)]
fn balls(g: &ArmGeometry) -> [(Vector3<f64>, f64); NUM_LINKS] {
    let mut out = [(Vector3::zeros(), 0.0); NUM_LINKS];
    for (o, c) in out.iter_mut().zip(g.capsules.iter()) {
        *o = c.bounding_sphere();
    }
    out
}

/// Whether two boxes may hold a pair with clearance below `thr` (box distance is a lower
/// bound of every contained pair's clearance).
#[inline(always)]
fn boxes_may(d2: f64, thr: f64) -> bool {
    if thr <= 0.0 {
        d2 == 0.0
    } else {
        d2 < thr * thr
    }
}

impl World {
    /// Build the world of one setup and scenario obstacles.
    pub fn new(setup: &Setup, obstacles: &Obstacles) -> World {
        let robot = Robot::new(setup);
        let needle = NeedleModel::new(&setup.needle);
        let spheres = obstacles
            .spheres
            .iter()
            .map(|s| (Vector3::from(s.center), s.radius + obstacles.needle_margin))
            .collect();
        let mut self_pairs = Vec::new();
        for i in 0..NUM_LINKS {
            for j in (i + 1)..NUM_LINKS {
                let (li, lj) = (Link::ALL[i], Link::ALL[j]);
                let chain_adjacent = j == i + 1 && !(li == Link::JawLeft && lj == Link::JawRight);
                let jaw_on_shaft = li == Link::Shaft && lj.is_jaw();
                let jaw_pair = li == Link::JawLeft && lj == Link::JawRight;
                let listed = setup.self_skip.contains(&(li, lj));
                if !(chain_adjacent || jaw_on_shaft || jaw_pair || listed) {
                    self_pairs.push((i, j));
                }
            }
        }
        World {
            robot,
            needle,
            obstacles: obstacles.clone(),
            spheres,
            self_pairs,
        }
    }

    /// The needle placement at the start of every scenario (held by the setup's holder).
    pub fn initial_needle(&self) -> NeedlePlacement {
        self.needle.initial_placement()
    }

    /// A request for the start of a handoff: needle in its initial holder, only that jaw may
    /// touch it, no inflation.
    pub fn transit_request(&self) -> CheckRequest {
        let needle = self.initial_needle();
        CheckRequest {
            needle: Some(needle),
            allowed: AllowedContacts::holder_only(needle.holder),
            inflate: [0.0; 2],
        }
    }

    /// The self-collision pairs checked per arm (link indices, fixed order).
    pub fn self_pairs(&self) -> &[(usize, usize)] {
        &self.self_pairs
    }

    /// Geometry of both arms for a request (inflation applied).
    #[inline]
    pub fn geometry(&self, q: &[[f64; 5]; 2], req: &CheckRequest) -> [ArmGeometry; 2] {
        self.robot.geometry(q, req.inflate)
    }

    /// Whether both arms at `q` are free of collision.
    ///
    /// # Performance
    /// FK of both arms and the bounding-volume-first check; no allocation. See the crate
    /// docs for measured figures.
    #[inline]
    pub fn is_valid(&self, q: &[[f64; 5]; 2], req: &CheckRequest) -> bool {
        let g = self.geometry(q, req);
        self.is_valid_geometry(&g, req)
    }

    /// As [`World::is_valid`] on geometry already computed (e.g. a static arm cached by the
    /// planner).
    pub fn is_valid_geometry(&self, g: &[ArmGeometry; 2], req: &CheckRequest) -> bool {
        let mut hit = Hit(None);
        self.visit(g, req, &mut hit);
        hit.0.is_none()
    }

    /// A detailed check: validity, first overlapping pair and the least clearance.
    pub fn check(&self, q: &[[f64; 5]; 2], req: &CheckRequest) -> CheckReport {
        let g = self.geometry(q, req);
        self.check_geometry(&g, req)
    }

    /// As [`World::check`] on geometry already computed.
    pub fn check_geometry(&self, g: &[ArmGeometry; 2], req: &CheckRequest) -> CheckReport {
        let mut rep = Report {
            first: None,
            closest: None,
        };
        self.visit(g, req, &mut rep);
        CheckReport {
            valid: rep.first.is_none(),
            first_collision: rep.first,
            closest: rep.closest,
        }
    }

    /// The free radius of a configuration: every configuration within weighted joint
    /// distance `r` of the one of `g` is free (with the request's inflation), where `r` is
    /// the returned value.
    ///
    /// # Behavior
    /// `rates` bound how fast each pair's distance can change per weighted joint unit
    /// ([`MotionRates`]: 0 for bodies that stay put). A pair of clearance `c` and rate `k`
    /// cannot close before the configuration has moved `c / k`; the radius is the least of
    /// these over all pairs (at most `cap`). 0 when a pair already overlaps: then the
    /// configuration itself is invalid, exactly as [`World::is_valid_geometry`] says.
    ///
    /// # Performance
    /// Pairs farther than `cap` allows are pruned by their bounding volumes: pass the radius
    /// that would be enough (the rest of an edge); the result is then at most `cap`.
    pub fn free_radius_geometry(
        &self,
        g: &[ArmGeometry; 2],
        req: &CheckRequest,
        rates: &MotionRates,
        cap: f64,
    ) -> f64 {
        let mut reach = Reach {
            rates,
            holder: req.needle.map_or(0, |n| n.holder.index()),
            best: cap,
        };
        self.visit(g, req, &mut reach);
        reach.best
    }

    /// Human-readable name of a body: `gripper_arm.shaft`, `sphere s1`, `floor`, `needle`.
    pub fn body_name(&self, b: &Body) -> String {
        match b {
            Body::Arm(arm, link) => format!("{arm}.{link}"),
            Body::Sphere(i) => format!(
                "sphere {}",
                self.obstacles
                    .spheres
                    .get(*i)
                    .map_or("?", |s| s.name.as_str())
            ),
            Body::Floor => "floor".to_string(),
            Body::Needle(_) => "needle".to_string(),
        }
    }

    /// `gripper_arm.shaft hits sphere s1 (-2.31 mm)` or `... clears ... by 4.10 mm`.
    pub fn describe(&self, c: &Contact) -> String {
        let (a, b) = (self.body_name(&c.a), self.body_name(&c.b));
        if c.clearance < 0.0 {
            format!("{a} hits {b} ({:.2} mm)", c.clearance * 1e3)
        } else {
            format!("{a} clears {b} by {:.2} mm", c.clearance * 1e3)
        }
    }

    fn visit<S: Sink>(&self, g: &[ArmGeometry; 2], req: &CheckRequest, sink: &mut S) {
        let floor_z = self.obstacles.floor_z;
        let bl = [balls(&g[0]), balls(&g[1])];
        // 1. Each arm against the floor, the spheres and itself.
        for (ai, arm) in ArmId::ALL.iter().enumerate() {
            let geo = &g[ai];
            let mv = sink.moves(ai);
            if geo.aabb.min.z - floor_z < sink.threshold_for(mv) {
                for (k, c) in geo.capsules.iter().enumerate() {
                    let clear = c.a.z.min(c.b.z) - c.r - floor_z;
                    if clear < sink.threshold_for(mv)
                        && sink.floor(Body::Arm(*arm, Link::ALL[k]), clear)
                    {
                        return;
                    }
                }
            }
            for (si, (sc, sr)) in self.spheres.iter().enumerate() {
                if !boxes_may(geo.aabb.dist2_point(sc), sink.threshold_for(mv) + sr) {
                    continue;
                }
                for (k, c) in geo.capsules.iter().enumerate() {
                    let (bc, br) = bl[ai][k];
                    if !may_be_below((bc - sc).norm_squared(), br + sr, sink.threshold_for(mv)) {
                        continue;
                    }
                    let d2 = point_segment_dist2(sc, &c.a, &c.b);
                    if may_be_below(d2, c.r + sr, sink.threshold_for(mv))
                        && sink.pair(
                            Body::Arm(*arm, Link::ALL[k]),
                            Body::Sphere(si),
                            d2,
                            c.r + sr,
                        )
                    {
                        return;
                    }
                }
            }
            for &(i, j) in &self.self_pairs {
                let (ci, cj) = (&geo.capsules[i], &geo.capsules[j]);
                if self.capsule_pair(sink, mv, (*arm, i, ci, bl[ai][i]), (*arm, j, cj, bl[ai][j])) {
                    return;
                }
            }
        }
        // 2. Arm against arm.
        let mv2 = sink.moves(0) || sink.moves(1);
        if boxes_may(g[0].aabb.dist2(&g[1].aabb), sink.threshold_for(mv2)) {
            for i in 0..NUM_LINKS {
                let ci = &g[0].capsules[i];
                let (bc, br) = bl[0][i];
                if !boxes_may(g[1].aabb.dist2_point(&bc), sink.threshold_for(mv2) + br) {
                    continue;
                }
                for j in 0..NUM_LINKS {
                    let cj = &g[1].capsules[j];
                    if self.capsule_pair(
                        sink,
                        mv2,
                        (ArmId::Needle, i, ci, bl[0][i]),
                        (ArmId::Gripper, j, cj, bl[1][j]),
                    ) {
                        return;
                    }
                }
            }
        }
        // 3. The needle against the floor, the spheres and both arms.
        let Some(placement) = req.needle else { return };
        let holder = placement.holder.index();
        let nm = sink.moves(holder);
        let pose = self.needle.world_pose(&placement, &g[holder].tool);
        let nr = self.needle.sphere_radius + req.inflate[holder];
        let nb = self.needle.bound_radius + req.inflate[holder];
        let nc = pose.pos;
        let n = self.needle.count;
        let mut pts = [Vector3::zeros(); MAX_NEEDLE_SPHERES];
        let mut have_pts = false;
        let mut points = |pts: &mut [Vector3<f64>; MAX_NEEDLE_SPHERES]| {
            if !have_pts {
                for k in 0..n {
                    pts[k] = pose.point(&self.needle.centers[k]);
                }
                have_pts = true;
            }
        };
        if nc.z - nb - floor_z < sink.threshold_for(nm) {
            points(&mut pts);
            for (k, p) in pts.iter().enumerate().take(n) {
                let clear = p.z - nr - floor_z;
                if clear < sink.threshold_for(nm) && sink.floor(Body::Needle(k), clear) {
                    return;
                }
            }
        }
        for (si, (sc, sr)) in self.spheres.iter().enumerate() {
            if !may_be_below((nc - sc).norm_squared(), nb + sr, sink.threshold_for(nm)) {
                continue;
            }
            points(&mut pts);
            for (k, p) in pts.iter().enumerate().take(n) {
                let d2 = (p - sc).norm_squared();
                if may_be_below(d2, nr + sr, sink.threshold_for(nm))
                    && sink.pair(Body::Needle(k), Body::Sphere(si), d2, nr + sr)
                {
                    return;
                }
            }
        }
        for (ai, arm) in ArmId::ALL.iter().enumerate() {
            let geo = &g[ai];
            let nma = nm || sink.moves(ai);
            if !boxes_may(geo.aabb.dist2_point(&nc), sink.threshold_for(nma) + nb) {
                continue;
            }
            for (k, c) in geo.capsules.iter().enumerate() {
                let link = Link::ALL[k];
                if link.is_jaw() && req.allowed.jaw_needle[ai] {
                    continue;
                }
                let (bc, br) = bl[ai][k];
                if !may_be_below((bc - nc).norm_squared(), br + nb, sink.threshold_for(nma)) {
                    continue;
                }
                points(&mut pts);
                for (m, p) in pts.iter().enumerate().take(n) {
                    let d2 = point_segment_dist2(p, &c.a, &c.b);
                    if may_be_below(d2, c.r + nr, sink.threshold_for(nma))
                        && sink.pair(Body::Arm(*arm, link), Body::Needle(m), d2, c.r + nr)
                    {
                        return;
                    }
                }
            }
        }
    }

    /// One capsule pair: bounding balls first, then the segment distance.
    #[inline(always)]
    fn capsule_pair<S: Sink>(
        &self,
        sink: &mut S,
        moving: bool,
        (arm_i, i, ci, (bci, bri)): (ArmId, usize, &Capsule, (Vector3<f64>, f64)),
        (arm_j, j, cj, (bcj, brj)): (ArmId, usize, &Capsule, (Vector3<f64>, f64)),
    ) -> bool {
        if !may_be_below(
            (bci - bcj).norm_squared(),
            bri + brj,
            sink.threshold_for(moving),
        ) {
            return false;
        }
        let d2 = segment_segment_dist2(&ci.a, &ci.b, &cj.a, &cj.b);
        let rsum = ci.r + cj.r;
        may_be_below(d2, rsum, sink.threshold_for(moving))
            && sink.pair(
                Body::Arm(arm_i, Link::ALL[i]),
                Body::Arm(arm_j, Link::ALL[j]),
                d2,
                rsum,
            )
    }
}

impl fmt::Display for Body {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Body::Arm(a, l) => write!(f, "{a}.{l}"),
            Body::Sphere(i) => write!(f, "sphere #{i}"),
            Body::Floor => f.write_str("floor"),
            Body::Needle(_) => f.write_str("needle"),
        }
    }
}
