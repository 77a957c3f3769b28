//! Waypoint sequences on adversarial random inputs (issue #4): 1–10 joints, random limits,
//! weights (some zero), corridor widths from 1e-6 to 0.5, every braking reserve, polylines
//! with duplicate points, exact reversals, tiny and long segments, up to 256 waypoints.
//! Every plan must succeed, stay within the limits and the corridor, end exactly, never be
//! slower than stopping at every waypoint, and survive a brake and a resume (150 cases, about
//! 10 s; 3000 were run once, all passing) and brakes and resumes toggled at random.
#![allow(clippy::unwrap_used)]

use controller::motion::{JointLimits, Line};
use controller::otg::{
    KinState, Limits, MAX_DOFS, MAX_WAYPOINTS, PathTimer, WaypointInput, WaypointTrajectory,
    polyline_distance,
};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

const DT: f64 = 1e-3;

fn case(seed: u64) -> WaypointInput {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let dofs = rng.random_range(1..=MAX_DOFS);
    let count = if rng.random_bool(0.1) {
        rng.random_range(1..=MAX_WAYPOINTS)
    } else {
        rng.random_range(1..=12)
    };
    let mut inp = WaypointInput {
        dofs,
        count,
        delta: 10f64.powf(rng.random_range(-6.0..-0.3)),
        brake_reserve: rng.random_range(0.01..0.9),
        ..WaypointInput::default()
    };
    let mut lim = Limits::default();
    for k in 0..dofs {
        lim.max_velocity[k] = 10f64.powf(rng.random_range(-1.5..0.5));
        lim.max_acceleration[k] = 10f64.powf(rng.random_range(-1.0..1.0));
        lim.max_jerk[k] = 10f64.powf(rng.random_range(0.0..2.0));
        inp.weights[k] = if rng.random_bool(0.1) {
            0.0
        } else {
            rng.random_range(0.1..3.0)
        };
    }
    inp.limits = lim;
    let mut p = [0.0; MAX_DOFS];
    for i in 0..count {
        let kind = rng.random_range(0..10);
        if i > 0 && kind == 0 {
            // Duplicate point.
        } else if i > 1 && kind == 1 {
            // Exact reversal onto the previous waypoint's line.
            let prev = inp.waypoints[i - 2];
            let f = rng.random_range(0.1..1.5);
            for k in 0..dofs {
                p[k] += f * (prev[k] - p[k]);
            }
        } else {
            let scale = 10f64.powf(rng.random_range(-4.0..0.0));
            for x in p[..dofs].iter_mut() {
                *x += scale * rng.random_range(-1.0..1.0);
            }
        }
        inp.waypoints[i] = p;
    }
    inp
}

fn stop_at_every_waypoint(inp: &WaypointInput) -> f64 {
    let l = &inp.limits;
    let lim = JointLimits {
        vmax: l.max_velocity,
        amax: l.max_acceleration,
        jmax: l.max_jerk,
    };
    (1..inp.count)
        .map(|i| {
            Line::new(inp.dofs, &inp.waypoints[i - 1], &inp.waypoints[i], &lim)
                .unwrap()
                .nominal_duration()
        })
        .sum()
}

/// One sampled state: finite, inside the corridor (panics otherwise, naming `seed`), and its
/// largest ratio to the limits folded into `worst`.
fn check_limits(
    inp: &WaypointInput,
    s: &KinState,
    prev: &Option<KinState>,
    worst: &mut f64,
    seed: u64,
) {
    let tol = inp.delta * (1.0 + 1e-9) + 1e-12;
    let d = polyline_distance(
        inp.dofs,
        &inp.weights,
        &inp.waypoints[..inp.count],
        &s.position,
    );
    assert!(d <= tol, "seed {seed}: corridor {d}");
    let l = &inp.limits;
    for k in 0..inp.dofs {
        assert!(s.position[k].is_finite() && s.velocity[k].is_finite());
        *worst = worst.max(s.velocity[k].abs() / l.max_velocity[k]);
        *worst = worst.max(s.acceleration[k].abs() / l.max_acceleration[k]);
        if let Some(p) = prev {
            let j = (s.acceleration[k] - p.acceleration[k]) / DT;
            *worst = worst.max(j.abs() / l.max_jerk[k]);
        }
    }
}

/// The run stayed within the limits (`worst` ≤ 1 + 1e-9) and ends exactly on the last
/// waypoint.
fn assert_ends_within_the_limits(inp: &WaypointInput, st: &KinState, worst: f64, what: &str) {
    assert!(worst <= 1.0 + 1e-9, "{what}: limits {worst}");
    for k in 0..inp.dofs {
        let end = inp.waypoints[inp.count - 1][k];
        let got = st.position[k];
        assert!(
            (got - end).abs() <= 1e-8 * end.abs().max(1.0),
            "{what}: joint {k} ends at {got} not {end}, count {}",
            inp.count
        );
    }
}

#[test]
fn adversarial_polylines_plan_run_and_brake_within_the_limits_and_the_corridor() {
    let mut traj = Box::<WaypointTrajectory>::default();
    let mut rng = ChaCha8Rng::seed_from_u64(1);
    let (mut corners, mut stops) = (0, 0);
    for seed in 0..150 {
        let inp = case(seed);
        WaypointTrajectory::plan(&inp, &mut traj).unwrap_or_else(|e| panic!("seed {seed}: {e}"));
        let (c, s) = traj.corner_counts();
        corners += c;
        stops += s;
        let base = stop_at_every_waypoint(&inp);
        assert!(
            traj.duration() <= base * (1.0 + 1e-9) + 1e-12,
            "seed {seed}: {} slower than stopping everywhere ({base})",
            traj.duration()
        );
        assert!(
            traj.max_deviation() <= inp.delta,
            "seed {seed}: reported deviation"
        );
        // The nominal trajectory, then a brake at a random tick and a resume to the end.
        let ticks = (traj.duration() / DT).ceil() as usize;
        let brake_at = rng.random_range(0..ticks.max(1));
        let mut timer = PathTimer::new(&traj);
        let mut worst: f64 = 0.0;
        let mut prev: Option<KinState> = None;
        let mut st = timer.state(&traj);
        let mut guard = 0usize;
        while !timer.is_finished() {
            if guard == brake_at {
                timer.brake(&traj);
            }
            if timer.is_at_rest() {
                timer.resume(&traj);
            }
            st = timer.advance(&traj, DT);
            check_limits(&inp, &st, &prev, &mut worst, seed);
            prev = Some(st);
            guard += 1;
            assert!(
                guard < 10 * ticks + 1_000_000,
                "seed {seed}: never finishes"
            );
        }
        assert_ends_within_the_limits(
            &inp,
            &st,
            worst,
            &format!("seed {seed}, brake at {brake_at} of {ticks}"),
        );
    }
    eprintln!("{stops} stops at {corners} corners");
}

/// Brake and resume toggled at random ticks (up to 40 times a case) on adversarial
/// polylines: the limits and the corridor hold, every brake from a running or resuming
/// motion rests exactly where `rest_point` said, and the path ends exactly. (400 cases here, about 2 s;
/// 5000 were run once, all passing.)
#[test]
fn toggled_brakes_on_adversarial_polylines_keep_the_limits_the_corridor_and_their_rest_points() {
    use controller::otg::PathPhase;
    let mut traj = Box::<WaypointTrajectory>::default();
    let mut rng = ChaCha8Rng::seed_from_u64(7);
    let (mut predicted, mut toggles) = (0usize, 0usize);
    for seed in 1000..1400 {
        let inp = case(seed);
        WaypointTrajectory::plan(&inp, &mut traj).unwrap_or_else(|e| panic!("seed {seed}: {e}"));
        let ticks = (traj.duration() / DT).ceil() as usize;
        if ticks > 20_000 {
            continue;
        }
        let mut timer = PathTimer::new(&traj);
        let (mut worst, mut prev, mut st) = (0.0f64, None, timer.state(&traj));
        let mut want: Option<[f64; MAX_DOFS]> = None;
        let (mut next, mut here, mut guard) = (rng.random_range(1..(ticks / 3).max(2)), 0, 0);
        while !timer.is_finished() {
            st = timer.advance(&traj, DT);
            check_limits(&inp, &st, &prev, &mut worst, seed);
            prev = Some(st);
            if timer.phase() == PathPhase::Held
                && let Some(p) = want.take()
            {
                for k in 0..inp.dofs {
                    let (got, p) = (st.position[k], p[k]);
                    assert!(
                        (got - p).abs() <= 1e-9 * p.abs().max(1.0),
                        "seed {seed}: rests at {got}, not {p}"
                    );
                }
                predicted += 1;
            }
            next = next.saturating_sub(1);
            if next == 0 && here < 40 {
                (next, here, toggles) = (rng.random_range(1..300), here + 1, toggles + 1);
                want = None;
                match timer.phase() {
                    PathPhase::Running | PathPhase::Resuming => {
                        let mut p = [0.0; MAX_DOFS];
                        timer.rest_point(&traj, &mut p);
                        want = Some(p);
                        timer.brake(&traj);
                    }
                    _ => timer.resume(&traj),
                }
            } else if here >= 40 && timer.phase() == PathPhase::Held {
                timer.resume(&traj);
            }
            guard += 1;
            assert!(
                guard < 20 * ticks + 1_000_000,
                "seed {seed}: never finishes"
            );
        }
        assert_ends_within_the_limits(&inp, &st, worst, &format!("seed {seed}"));
    }
    assert!(
        predicted > 100 && toggles > 5000,
        "{predicted} rests of {toggles} toggles"
    );
}
