//! The free radius (`World::free_radius_geometry` with `MotionRates`), which the planner's
//! certified edges rest on: every configuration within the radius is valid, tested by
//! sampling around random configurations of every scenario, one arm or both moving.
#![allow(clippy::unwrap_used)]

use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use sim_bridge::collision::{AllowedContacts, CheckRequest, World};
use sim_bridge::metric::{MotionRates, NEEDLE_DEPTH, link_depth};
use sim_bridge::{ArmId, Link, SceneFile};

/// A random configuration within the limits of both arms.
fn random_q(world: &World, rng: &mut ChaCha8Rng) -> [[f64; 5]; 2] {
    let mut q = [[0.0; 5]; 2];
    for arm in ArmId::ALL {
        let l = world.robot.setup.arm(arm).limits;
        for j in 0..5 {
            q[arm.index()][j] = rng.random_range(l.min[j]..=l.max[j]);
        }
    }
    q
}

/// A point at weighted distance `r` from `q` in a random direction of the moving arms.
fn around(
    world: &World,
    q: &[[f64; 5]; 2],
    moving: [bool; 2],
    r: f64,
    rng: &mut ChaCha8Rng,
) -> [[f64; 5]; 2] {
    let w = world.robot.setup.corridor.joint_weights;
    let mut u = [[0.0; 5]; 2];
    let mut n2: f64 = 0.0;
    for a in 0..2 {
        if moving[a] {
            for j in 0..5 {
                u[a][j] = rng.random_range(-1.0..1.0);
                n2 += u[a][j] * u[a][j];
            }
        }
    }
    let s = r / n2.sqrt();
    let mut out = *q;
    for a in 0..2 {
        for j in 0..5 {
            out[a][j] += s * u[a][j] / w[j];
        }
    }
    out
}

#[test]
fn every_configuration_within_the_free_radius_is_valid() {
    let scene = SceneFile::default_scene().unwrap();
    let mut rng = ChaCha8Rng::seed_from_u64(7);
    let mut positive = 0;
    let mut tight = 0;
    for sc in &scene.scenarios {
        let setup = scene.setup(&sc.setup).unwrap();
        let world = World::new(setup, &sc.obstacles);
        let needle = world.initial_needle();
        for moving in [[true, false], [false, true], [true, true]] {
            let rates = MotionRates::new(setup, moving);
            let req = CheckRequest {
                needle: Some(needle),
                allowed: AllowedContacts::holder_only(needle.holder),
                inflate: [0.002, 0.001],
            };
            for _ in 0..300 {
                let q = random_q(&world, &mut rng);
                let g = world.geometry(&q, &req);
                let r = world.free_radius_geometry(&g, &req, &rates, f64::INFINITY);
                assert_eq!(r > 0.0, world.is_valid(&q, &req), "{}", sc.name);
                if r <= 0.0 {
                    continue;
                }
                positive += 1;
                if r < 0.01 {
                    tight += 1;
                }
                for k in 0..40 {
                    // The boundary itself and points inside.
                    let d = if k < 20 {
                        r * 0.999_999
                    } else {
                        r * rng.random::<f64>()
                    };
                    let p = around(&world, &q, moving, d, &mut rng);
                    assert!(
                        world.is_valid(&p, &req),
                        "{} {moving:?}: radius {r} at {q:?}, invalid at {d} ({p:?}): {:?}",
                        sc.name,
                        world
                            .check(&p, &req)
                            .first_collision
                            .map(|c| world.describe(&c))
                    );
                }
            }
        }
    }
    // The sample must include radii that matter (near contacts), or the test proves little.
    assert!(
        positive > 1000 && tight > 50,
        "{positive} positive, {tight} tight"
    );
}

#[test]
fn a_carried_needle_never_approaches_its_holders_shaft() {
    let scene = SceneFile::default_scene().unwrap();
    let setup = scene.setup(&scene.scenarios[0].setup).unwrap();
    let rates = MotionRates::new(setup, [true, false]);
    let shaft = (0, link_depth(Link::Shaft));
    let needle = (0, NEEDLE_DEPTH);
    assert_eq!(rates.pair(needle, shaft), 0.0);
    // The jaws turn about the tool frame: the needle may approach them.
    assert!(rates.pair(needle, (0, link_depth(Link::JawLeft))) > 0.0);
    // A static arm does not move; the column lies on the first axis.
    assert_eq!(rates.single(1, link_depth(Link::Shaft)), 0.0);
    assert_eq!(rates.single(0, link_depth(Link::Column)), 0.0);
    // Across arms, rates add.
    let both = MotionRates::new(setup, [true, true]);
    let s0 = both.single(0, 4);
    let s1 = both.single(1, 4);
    assert!((both.pair((0, 4), (1, 4)) - (s0 + s1)).abs() < 1e-12);
}
