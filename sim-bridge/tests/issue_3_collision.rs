//! Collision: distance primitives vs analytic values and sampling, the full check vs a
//! brute-force reference, scenarios, allowed contacts, reports and the corridor bound.
#![allow(clippy::unwrap_used, clippy::needless_range_loop)]

use nalgebra::Vector3;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use sim_bridge::collision::{AllowedContacts, Body, CheckRequest, HandoffStep, World};
use sim_bridge::geometry::{point_segment_dist2, segment_segment_dist2};
use sim_bridge::handoff::handoff_goals;
use sim_bridge::metric::{cartesian_bound, weighted_distance};
use sim_bridge::scene::{Obstacles, Scenario, ScenarioGoal, Sphere};
use sim_bridge::{ArmId, Link, NUM_LINKS, SceneFile};

fn v(rng: &mut ChaCha8Rng, s: f64) -> Vector3<f64> {
    Vector3::new(
        rng.random_range(-s..s),
        rng.random_range(-s..s),
        rng.random_range(-s..s),
    )
}

fn unit_perp(rng: &mut ChaCha8Rng, d: &Vector3<f64>) -> Vector3<f64> {
    loop {
        let r = v(rng, 1.0);
        let p = r - d * (r.dot(d) / d.norm_squared());
        if p.norm() > 1e-3 {
            return p.normalize();
        }
    }
}

#[test]
fn point_segment_matches_analytic_distances() {
    let mut rng = ChaCha8Rng::seed_from_u64(1);
    for _ in 0..2000 {
        let a = v(&mut rng, 1.0);
        let b = a + v(&mut rng, 1.0);
        let d = b - a;
        let n = unit_perp(&mut rng, &d);
        let h = rng.random_range(0.0..0.5);
        // Foot inside the segment: distance h.
        let t = rng.random_range(0.0..1.0);
        let p = a + d * t + n * h;
        assert!((point_segment_dist2(&p, &a, &b).sqrt() - h).abs() < 1e-12);
        // Beyond the end b by e along the axis: distance sqrt(e² + h²).
        let e = rng.random_range(0.0..0.5);
        let p = b + d.normalize() * e + n * h;
        assert!((point_segment_dist2(&p, &a, &b).sqrt() - (e * e + h * h).sqrt()).abs() < 1e-12);
    }
    // Degenerate segment = point.
    let a = Vector3::new(1.0, 2.0, 3.0);
    assert!((point_segment_dist2(&Vector3::zeros(), &a, &a) - a.norm_squared()).abs() < 1e-12);
}

#[test]
fn segment_segment_matches_analytic_distances() {
    let mut rng = ChaCha8Rng::seed_from_u64(2);
    for _ in 0..2000 {
        // Two segments in parallel planes a distance h apart, each crossing the common
        // perpendicular through the origin: the distance is exactly h.
        let n = v(&mut rng, 1.0).normalize();
        let u = unit_perp(&mut rng, &n);
        let w = unit_perp(&mut rng, &n);
        let h = rng.random_range(0.0..0.5);
        let c = v(&mut rng, 1.0);
        let (s0, s1) = (rng.random_range(-1.0..-0.01), rng.random_range(0.01..1.0));
        let (t0, t1) = (rng.random_range(-1.0..-0.01), rng.random_range(0.01..1.0));
        let (p1, q1) = (c + u * s0, c + u * s1);
        let (p2, q2) = (c + n * h + w * t0, c + n * h + w * t1);
        let d = segment_segment_dist2(&p1, &q1, &p2, &q2).sqrt();
        // Parallel segments in those planes also have distance h where they overlap.
        assert!((d - h).abs() < 1e-9, "{d} vs {h}");
        let d = segment_segment_dist2(&p1, &q1, &(p1 + n * h), &(q1 + n * h)).sqrt();
        assert!((d - h).abs() < 1e-9);
        // Collinear disjoint: distance is the gap.
        let g = rng.random_range(0.0..0.5);
        let dir = (q1 - p1).normalize();
        let d = segment_segment_dist2(&p1, &q1, &(q1 + dir * g), &(q1 + dir * (g + 0.3))).sqrt();
        assert!((d - g).abs() < 1e-9);
    }
}

#[test]
fn segment_segment_matches_brute_force_sampling() {
    let mut rng = ChaCha8Rng::seed_from_u64(3);
    let n = 400;
    for _ in 0..300 {
        let (p1, q1, p2, q2) = (
            v(&mut rng, 1.0),
            v(&mut rng, 1.0),
            v(&mut rng, 1.0),
            v(&mut rng, 1.0),
        );
        let d = segment_segment_dist2(&p1, &q1, &p2, &q2).sqrt();
        let mut best = f64::INFINITY;
        for i in 0..=n {
            let a = p1 + (q1 - p1) * (i as f64 / n as f64);
            // For a fixed point the exact point-segment distance; only one side is sampled.
            best = best.min(point_segment_dist2(&a, &p2, &q2).sqrt());
        }
        // Sampling overestimates by at most half the step on the first segment.
        let step = (q1 - p1).norm() / n as f64;
        assert!(
            d <= best + 1e-12,
            "exact {d} must not exceed sampled {best}"
        );
        assert!(
            best - d <= 0.5 * step + 1e-12,
            "exact {d} vs sampled {best}"
        );
    }
}

fn scene() -> SceneFile {
    SceneFile::default_scene().unwrap()
}

fn world_of(f: &SceneFile, sc: &Scenario) -> World {
    World::new(f.setup(&sc.setup).unwrap(), &sc.obstacles)
}

fn goal_of(w: &World, sc: &Scenario) -> [f64; 5] {
    match sc.goal {
        ScenarioGoal::Joints(g) => g,
        ScenarioGoal::Handoff { jaw, .. } => {
            handoff_goals(
                &w.robot,
                &w.needle,
                &w.initial_needle(),
                &sc.static_joints,
                &sc.start,
                jaw,
            )
            .unwrap()
            .grasp
        }
    }
}

/// Brute-force reference: every pair of the model by dense sampling of the capsule cores.
fn brute_min_clearance(w: &World, q: &[[f64; 5]; 2], req: &CheckRequest) -> (f64, f64) {
    let g = w.geometry(q, req);
    let samples = 60;
    let mut pts: Vec<Vec<(Vector3<f64>, f64, Body)>> = Vec::new();
    let mut max_step: f64 = 0.0;
    for (ai, arm) in ArmId::ALL.iter().enumerate() {
        for k in 0..NUM_LINKS {
            let c = g[ai].capsules[k];
            max_step = max_step.max((c.b - c.a).norm() / samples as f64);
            pts.push(
                (0..=samples)
                    .map(|i| {
                        (
                            c.a + (c.b - c.a) * (i as f64 / samples as f64),
                            c.r,
                            Body::Arm(*arm, Link::ALL[k]),
                        )
                    })
                    .collect(),
            );
        }
    }
    let placement = req.needle.unwrap();
    let h = placement.holder.index();
    let pose = w.needle.world_pose(&placement, &g[h].tool);
    let needle: Vec<_> = (0..w.needle.count)
        .map(|k| pose.point(&w.needle.centers[k]))
        .collect();
    let nr = w.needle.sphere_radius + req.inflate[h];
    let mut best = f64::INFINITY;
    let pair_ok = |a: &Body, b: &Body| -> bool {
        match (a, b) {
            (Body::Arm(x, i), Body::Arm(y, j)) if x == y => {
                let (i, j) = (i.index().min(j.index()), i.index().max(j.index()));
                w.self_pairs().contains(&(i, j))
            }
            _ => true,
        }
    };
    for i in 0..pts.len() {
        let bi = pts[i][0].2;
        // Floor and spheres.
        for &(p, r, _) in &pts[i] {
            best = best.min(p.z - r - w.obstacles.floor_z);
            for s in &w.obstacles.spheres {
                best = best.min(
                    (p - Vector3::from(s.center)).norm() - r - s.radius - w.obstacles.needle_margin,
                );
            }
            // Needle.
            let jaw_allowed =
                matches!(bi, Body::Arm(a, l) if l.is_jaw() && req.allowed.jaw_needle[a.index()]);
            if !jaw_allowed {
                for n in &needle {
                    best = best.min((p - n).norm() - r - nr);
                }
            }
        }
        for j in (i + 1)..pts.len() {
            if !pair_ok(&bi, &pts[j][0].2) {
                continue;
            }
            for &(p, r, _) in &pts[i] {
                for &(pp, rr, _) in &pts[j] {
                    best = best.min((p - pp).norm() - r - rr);
                }
            }
        }
    }
    for n in &needle {
        best = best.min(n.z - nr - w.obstacles.floor_z);
        for s in &w.obstacles.spheres {
            best = best.min(
                (n - Vector3::from(s.center)).norm() - nr - s.radius - w.obstacles.needle_margin,
            );
        }
    }
    // Sampling both cores overestimates a distance by at most one step.
    (best, max_step)
}

#[test]
fn full_check_matches_brute_force_reference() {
    let f = scene();
    let mut rng = ChaCha8Rng::seed_from_u64(4);
    let mut disagreements_possible = 0;
    let mut collided = 0;
    for sc in &f.scenarios {
        let w = world_of(&f, sc);
        let start = sc.start_joints();
        let lim = [w.robot.arms[0].limits, w.robot.arms[1].limits];
        for it in 0..12 {
            let mut q = start;
            // Half the cases near the scenario start (close arms), half anywhere.
            for a in 0..2 {
                for i in 0..5 {
                    q[a][i] = if it % 2 == 0 {
                        (q[a][i] + rng.random_range(-0.3..0.3)).clamp(lim[a].min[i], lim[a].max[i])
                    } else {
                        rng.random_range(lim[a].min[i]..=lim[a].max[i])
                    };
                }
            }
            let mut req = w.transit_request();
            req.inflate = [rng.random_range(0.0..0.004), rng.random_range(0.0..0.004)];
            let rep = w.check(&q, &req);
            let (brute, step) = brute_min_clearance(&w, &q, &req);
            let exact = rep.min_clearance();
            assert!(
                exact <= brute + 1e-12,
                "{}: exact {exact} above sampled {brute}",
                sc.name
            );
            assert!(
                brute - exact <= step + 1e-9,
                "{}: exact {exact} vs sampled {brute} (step {step})",
                sc.name
            );
            assert_eq!(rep.valid, exact >= 0.0);
            assert_eq!(w.is_valid(&q, &req), rep.valid);
            if rep.valid != (brute >= 0.0) {
                disagreements_possible += 1;
            }
            collided += usize::from(!rep.valid);
        }
    }
    assert!(
        collided > 5,
        "the random cases include collisions ({collided})"
    );
    assert!(disagreements_possible <= 2);
}

#[test]
fn scenarios_start_goal_and_blocked_paths() {
    let f = scene();
    for sc in &f.scenarios {
        let w = world_of(&f, sc);
        let transit = w.transit_request();
        let approach = CheckRequest {
            allowed: AllowedContacts::for_step(HandoffStep::FinalApproach, ArmId::Needle),
            ..transit
        };
        let start = sc.start_joints();
        let rep = w.check(&start, &transit);
        assert!(
            rep.valid,
            "{}: start collides: {}",
            sc.name,
            w.describe(&rep.first_collision.unwrap())
        );
        let goal = goal_of(&w, sc);
        let mut qg = start;
        qg[sc.moving_arm.index()] = goal;
        assert!(w.is_valid(&qg, &approach), "{}: goal collides", sc.name);
        // The straight joint path, checked every 1/400 of the way.
        let mut blocked = None;
        for k in 0..=400 {
            let t = k as f64 / 400.0;
            let mut q = start;
            for i in 0..5 {
                q[sc.moving_arm.index()][i] = sc.start[i] + t * (goal[i] - sc.start[i]);
            }
            let rep = w.check(&q, &approach);
            if !rep.valid {
                blocked = Some(rep.first_collision.unwrap());
                break;
            }
        }
        assert_eq!(
            blocked.is_some(),
            sc.expect_blocked,
            "{}: {:?}",
            sc.name,
            blocked.map(|c| w.describe(&c))
        );
        if let Some(c) = blocked {
            // Blocked by an obstacle sphere, and the report says which.
            assert!(
                matches!(c.b, Body::Sphere(_)),
                "{}: {}",
                sc.name,
                w.describe(&c)
            );
            assert!(
                w.describe(&c).contains(" hits sphere "),
                "{}",
                w.describe(&c)
            );
        }
    }
    // The example wording.
    let sc = f.scenario("sphere_block").unwrap();
    let w = world_of(&f, sc);
    let goal = goal_of(&w, sc);
    let req = CheckRequest {
        allowed: AllowedContacts::for_step(HandoffStep::FinalApproach, ArmId::Needle),
        ..w.transit_request()
    };
    let mut q = sc.start_joints();
    for i in 0..5 {
        q[1][i] = sc.start[i] + 0.4 * (goal[i] - sc.start[i]);
    }
    let rep = w.check(&q, &req);
    assert!(
        w.describe(&rep.first_collision.unwrap())
            .starts_with("gripper_arm.shaft hits sphere s1")
    );
}

#[test]
fn allowed_contacts_gate_the_jaw_needle_pairs() {
    let f = scene();
    let sc = f.scenario("free_handoff").unwrap();
    let w = world_of(&f, sc);
    let goal = goal_of(&w, sc);
    let mut q = sc.start_joints();
    q[1] = goal;
    let base = w.transit_request();
    // Transit: only the holder's jaw may touch: the receiver's jaw at the grasp collides.
    let rep = w.check(&q, &base);
    let c = rep.first_collision.unwrap();
    assert!(
        matches!(c.a, Body::Arm(ArmId::Gripper, l) if l.is_jaw()) && matches!(c.b, Body::Needle(_)),
        "{c:?}"
    );
    for step in [
        HandoffStep::FinalApproach,
        HandoffStep::Grasp,
        HandoffStep::Release,
        HandoffStep::Retract,
    ] {
        let req = CheckRequest {
            allowed: AllowedContacts::for_step(step, ArmId::Needle),
            ..base
        };
        assert!(w.is_valid(&q, &req), "{step:?}");
    }
    // Without any allowed contact even the holder's own jaw collides with the needle.
    let req = CheckRequest {
        allowed: AllowedContacts::NONE,
        ..base
    };
    let rep = w.check(&sc.start_joints(), &req);
    assert!(matches!(rep.first_collision.unwrap().a, Body::Arm(ArmId::Needle, l) if l.is_jaw()));
    // After the handoff the receiver holds the needle and only its jaw may touch it.
    let tool = w.robot.arm(ArmId::Gripper).tool_pose(&goal);
    let holder_tool = w.robot.arm(ArmId::Needle).tool_pose(&sc.static_joints);
    let needle_world = w.needle.world_pose(&w.initial_needle(), &holder_tool);
    let moved = w.needle.transfer(&needle_world, ArmId::Gripper, &tool);
    let done = CheckRequest {
        needle: Some(moved),
        allowed: AllowedContacts::for_step(HandoffStep::Done, ArmId::Needle),
        ..base
    };
    let rep = w.check(&q, &done);
    let c = rep.first_collision.unwrap();
    assert!(
        matches!(c.a, Body::Arm(ArmId::Needle, l) if l.is_jaw()),
        "{c:?}"
    );
    // The transferred needle has not moved in the world.
    let again = w.needle.world_pose(&moved, &tool);
    assert!(
        (again.pos - needle_world.pos).norm() < 1e-12
            && (again.rot - needle_world.rot).norm() < 1e-12
    );
}

#[test]
fn report_is_deterministic_and_named() {
    let f = scene();
    let sc = f.scenario("narrow_gap").unwrap();
    let w = world_of(&f, sc);
    let req = w.transit_request();
    let q = sc.start_joints();
    let a = w.check(&q, &req);
    let b = w.check(&q, &req);
    assert_eq!(format!("{a:?}"), format!("{b:?}"));
    let name = w.describe(&a.closest.unwrap());
    assert!(name.contains(" clears "), "{name}");
    // A sphere placed on the gripper shaft is named.
    let tool = w.robot.arm(ArmId::Gripper).tool_pose(&sc.start);
    let mut obs = Obstacles::floor_only(0.0);
    obs.spheres.push(Sphere {
        name: "probe".into(),
        center: (tool.pos + tool.axis(2) * 0.1).into(),
        radius: 0.01,
    });
    let w2 = World::new(f.setup("canonical").unwrap(), &obs);
    let rep = w2.check(&q, &req);
    assert_eq!(
        w2.describe(&rep.first_collision.unwrap())
            .split(" (")
            .next()
            .unwrap(),
        "gripper_arm.shaft hits sphere probe"
    );
    assert!(rep.min_clearance() < -0.01);
}

#[test]
fn corridor_bound_covers_every_capsule_point() {
    let f = scene();
    let mut rng = ChaCha8Rng::seed_from_u64(5);
    for setup in &f.setups {
        let w = World::new(setup, &Obstacles::floor_only(0.0));
        let delta = setup.corridor.delta;
        for arm in ArmId::ALL {
            let k = w.robot.arm(arm);
            let bound = cartesian_bound(setup, arm, delta);
            assert!(bound > 0.0 && bound < 0.01, "{bound}");
            let mut worst: f64 = 0.0;
            for _ in 0..2000 {
                let mut q = [0.0; 5];
                for i in 0..5 {
                    q[i] = rng.random_range(k.limits.min[i]..=k.limits.max[i]);
                }
                // A deviation of weighted length exactly delta in a random direction.
                let dir: [f64; 5] = core::array::from_fn(|_| rng.random_range(-1.0..1.0));
                let mut q2 = q;
                let n = weighted_distance(&setup.corridor.joint_weights, &dir, &[0.0; 5]);
                for i in 0..5 {
                    q2[i] += dir[i] / n * delta;
                }
                assert!(
                    (weighted_distance(&setup.corridor.joint_weights, &q, &q2) - delta).abs()
                        < 1e-12
                );
                let (g1, g2) = (k.geometry(&q, 0.0), k.geometry(&q2, 0.0));
                for c in 0..NUM_LINKS {
                    for (p1, p2) in [
                        (g1.capsules[c].a, g2.capsules[c].a),
                        (g1.capsules[c].b, g2.capsules[c].b),
                    ] {
                        worst = worst.max((p1 - p2).norm());
                    }
                }
                // Needle sphere centres carried by this arm.
                let pl = w.needle.initial_placement();
                let (n1, n2) = (
                    w.needle.world_pose(&pl, &g1.tool),
                    w.needle.world_pose(&pl, &g2.tool),
                );
                for m in 0..w.needle.count {
                    worst = worst.max(
                        (n1.point(&w.needle.centers[m]) - n2.point(&w.needle.centers[m])).norm(),
                    );
                }
            }
            assert!(
                worst <= bound,
                "{} {arm}: moved {worst} > bound {bound}",
                setup.name
            );
            // Conservative but not absurdly so.
            assert!(
                worst > 0.2 * bound,
                "{} {arm}: bound {bound} vs worst {worst}",
                setup.name
            );
        }
    }
}

#[test]
fn needle_spheres_cover_the_wire() {
    let f = scene();
    for setup in &f.setups {
        let w = World::new(setup, &Obstacles::floor_only(0.0));
        let nm = &w.needle;
        let wire_r = 0.5 * setup.needle.wire_diameter;
        for k in 0..=5000 {
            let p = nm.point_local(k as f64 / 5000.0);
            let d = (0..nm.count)
                .map(|m| (nm.centers[m] - p).norm())
                .fold(f64::INFINITY, f64::min);
            assert!(d + wire_r <= nm.sphere_radius + 1e-12);
        }
        // The grasp rule: hold point at the tool tip, tangent along x6, plane ⟂ z6.
        let t = nm.hold_transform();
        assert!(t.point(&nm.point_local(setup.needle.hold_s)).norm() < 1e-12);
        assert!((t.vector(&nm.tangent_local(setup.needle.hold_s)) - Vector3::x()).norm() < 1e-12);
        assert!(t.axis(2).cross(&Vector3::z()).norm() < 1e-12);
    }
}
