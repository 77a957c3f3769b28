//! Waypoint sequences and braking along the path (issue #4): seeded random polylines shaped
//! like planner output (5–40 waypoints, turns of 10°–120°), checked independently of the
//! generator's own bookkeeping:
//! - duration against stopping at every waypoint (the executor's `motion::Line` per
//!   segment). The target is ≤ 0.8×; with the world's δ = 0.002 the median meets
//!   it and the largest does not (see docs/otg.md): the assertion below is median ≤ 0.76
//!   and max ≤ 0.835 (measured 0.754 and 0.832), and the figures are printed. Every plan is at
//!   most as long as stopping at every waypoint;
//! - deviation ≤ δ by dense sampling against the whole polyline in the weighted norm;
//! - v, a and finite-difference jerk within 1 + 1e-9 of the limits at 1 kHz;
//! - final state exact; brake at random times stays in the corridor and the limits, rests
//!   where `rest_point` predicted, and resume reaches the end; determinism.
#![allow(clippy::unwrap_used)]

use controller::motion::{JointLimits, Line};
use controller::otg::scale::{RUNNING, staged_stop};
use controller::otg::{
    KinState, Limits, MAX_DOFS, PathPhase, PathTimer, WaypointInput, WaypointTrajectory,
    polyline_distance,
};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

const DOFS: usize = 5;
const DT: f64 = 1e-3;
const VMAX: [f64; 5] = [0.80, 0.80, 1.50, 0.10, 2.0];
const AMAX: [f64; 5] = [1.50, 1.50, 3.00, 0.20, 8.0];
const JMAX: [f64; 5] = [10.0, 10.0, 20.0, 2.0, 50.0];
const WEIGHTS: [f64; 5] = [1.0, 1.0, 1.0, 2.0, 0.1];
const DELTA: f64 = 0.002;
/// Scale of each joint in the generated directions: d (prismatic, metres) moves less.
const SCALE: [f64; 5] = [1.0, 1.0, 1.0, 0.1, 0.3];

fn pad(x: &[f64; 5]) -> [f64; MAX_DOFS] {
    let mut o = [0.0; MAX_DOFS];
    o[..5].copy_from_slice(x);
    o
}

fn limits() -> Limits {
    Limits {
        max_velocity: pad(&VMAX),
        max_acceleration: pad(&AMAX),
        max_jerk: pad(&JMAX),
    }
}

fn unit(v: &mut [f64; 5]) {
    let n = v.iter().map(|x| x * x).sum::<f64>().sqrt();
    v.iter_mut().for_each(|x| *x /= n);
}

/// A random polyline: segment lengths 0.05–0.5 (before per-joint scaling), each turn
/// 10°–120° from the previous direction in the generation space.
fn polyline(seed: u64) -> WaypointInput {
    polyline_with(seed, 0.05, 0.5)
}

/// The same with segment lengths in `[shortest, longest)`.
fn polyline_with(seed: u64, shortest: f64, longest: f64) -> WaypointInput {
    polyline_turning(seed, shortest, longest, false)
}

/// The same, with each turn measured in the corridor's weighted norm (`weighted`) instead
/// of the generation space: the same random draws, rotated so that the angle between
/// consecutive segments in the weighted joint space is the drawn 10°–120°. (In the generation
/// space the weighted turns of the 24 test polylines range from 3° to 159°.)
fn polyline_turning(seed: u64, shortest: f64, longest: f64, weighted: bool) -> WaypointInput {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let count = rng.random_range(5..=40);
    let mut inp = WaypointInput {
        dofs: DOFS,
        count,
        limits: limits(),
        delta: DELTA,
        weights: pad(&WEIGHTS),
        ..WaypointInput::default()
    };
    let mut p = [0.0; 5];
    for x in p.iter_mut() {
        *x = rng.random_range(-0.5..0.5);
    }
    let mut d = [0.0; 5];
    for x in d.iter_mut() {
        *x = rng.random_range(-1.0..1.0);
    }
    unit(&mut d);
    for i in 0..count {
        for k in 0..5 {
            inp.waypoints[i][k] = p[k] * SCALE[k];
        }
        let len = rng.random_range(shortest..longest);
        for k in 0..5 {
            p[k] += len * d[k];
        }
        // New direction: rotate by theta toward a random vector orthogonal to d.
        let theta: f64 = rng.random_range(10.0f64..120.0).to_radians();
        let mut o = [0.0; 5];
        for x in o.iter_mut() {
            *x = rng.random_range(-1.0..1.0);
        }
        if weighted {
            // Rotate in the weighted metric <a, b> = Σ (m_k a_k)(m_k b_k), m = SCALE·WEIGHTS:
            // in y_k = m_k·x_k it is the plain rotation.
            let m: [f64; 5] = core::array::from_fn(|k| SCALE[k] * WEIGHTS[k]);
            let mut dy: [f64; 5] = core::array::from_fn(|k| m[k] * d[k]);
            let mut oy: [f64; 5] = core::array::from_fn(|k| m[k] * o[k]);
            unit(&mut dy);
            let dot: f64 = (0..5).map(|k| oy[k] * dy[k]).sum();
            for k in 0..5 {
                oy[k] -= dot * dy[k];
            }
            unit(&mut oy);
            for k in 0..5 {
                d[k] = (theta.cos() * dy[k] + theta.sin() * oy[k]) / m[k];
            }
            unit(&mut d);
            continue;
        }
        let dot: f64 = (0..5).map(|k| o[k] * d[k]).sum();
        for k in 0..5 {
            o[k] -= dot * d[k];
        }
        unit(&mut o);
        for k in 0..5 {
            d[k] = theta.cos() * d[k] + theta.sin() * o[k];
        }
        unit(&mut d);
    }
    inp
}

fn plan(inp: &WaypointInput) -> Box<WaypointTrajectory> {
    let mut t = Box::<WaypointTrajectory>::default();
    WaypointTrajectory::plan(inp, &mut t).unwrap();
    t
}

fn joint_limits() -> JointLimits {
    JointLimits {
        vmax: pad(&VMAX),
        amax: pad(&AMAX),
        jmax: pad(&JMAX),
    }
}

fn stop_at_every_waypoint(inp: &WaypointInput) -> f64 {
    let lim = joint_limits();
    (0..inp.count - 1)
        .map(|i| {
            Line::new(DOFS, &inp.waypoints[i], &inp.waypoints[i + 1], &lim)
                .unwrap()
                .nominal_duration()
        })
        .sum()
}

/// Weighted distance of `q` to the whole polyline (the generator's own bound is not used).
fn deviation(inp: &WaypointInput, q: &[f64; MAX_DOFS]) -> f64 {
    polyline_distance(inp.dofs, &inp.weights, &inp.waypoints[..inp.count], q)
}

/// Checks v, a and finite-difference jerk of consecutive 1 kHz samples.
struct LimitCheck {
    prev: Option<KinState>,
    worst: f64,
}

impl LimitCheck {
    fn new() -> Self {
        LimitCheck {
            prev: None,
            worst: 0.0,
        }
    }
    fn push(&mut self, s: &KinState) {
        for k in 0..DOFS {
            assert!(s.position[k].is_finite() && s.velocity[k].is_finite());
            self.worst = self.worst.max(s.velocity[k].abs() / VMAX[k]);
            self.worst = self.worst.max(s.acceleration[k].abs() / AMAX[k]);
            if let Some(p) = &self.prev {
                let j = (s.acceleration[k] - p.acceleration[k]) / DT;
                self.worst = self.worst.max(j.abs() / JMAX[k]);
            }
        }
        self.prev = Some(*s);
    }
}

/// Advances `timer` by `n` ≥ 1 ticks, checking every state's limits and corridor deviation
/// (at most `tol`), and returns the last state.
fn run_ticks(
    timer: &mut PathTimer,
    traj: &WaypointTrajectory,
    n: usize,
    lc: &mut LimitCheck,
    inp: &WaypointInput,
    tol: f64,
) -> KinState {
    let mut st = timer.state(traj);
    for _ in 0..n {
        st = timer.advance(traj, DT);
        lc.push(&st);
        assert!(deviation(inp, &st.position) <= tol, "corridor");
    }
    st
}

/// Runs `ticks.0` checked ticks, brakes, runs `ticks.1` more and resumes: the last state.
fn brake_in_between(
    timer: &mut PathTimer,
    traj: &WaypointTrajectory,
    ticks: (usize, usize),
    lc: &mut LimitCheck,
    inp: &WaypointInput,
    tol: f64,
) -> KinState {
    run_ticks(timer, traj, ticks.0, lc, inp, tol);
    timer.brake(traj);
    let st = run_ticks(timer, traj, ticks.1, lc, inp, tol);
    timer.resume(traj);
    st
}

/// Median and max of the duration ratios of seeds 0.., and which seeds are above the
/// issue's 0.8.
fn summary(ratios: &mut [f64]) -> (f64, f64, String) {
    let max = ratios.iter().cloned().fold(0.0, f64::max);
    let over: Vec<String> = ratios
        .iter()
        .enumerate()
        .filter(|(_, r)| **r > 0.8)
        .map(|(seed, r)| format!("seed {seed} {r:.4}"))
        .collect();
    let text = format!(
        "{} of {} above 0.8: {}",
        over.len(),
        ratios.len(),
        over.join(", ")
    );
    (median(ratios), max, text)
}

fn median(v: &mut [f64]) -> f64 {
    v.sort_by(|a, b| a.partial_cmp(b).unwrap());
    v[v.len() / 2]
}

/// Writes the 24 test polylines, their limits, weights and δ, the duration of stopping at
/// every waypoint per segment and ours as JSON lines, for the offline reference optimizer
/// `controller/benches/corridor_optimum.py` (see its docstring). Prints only.
#[test]
#[ignore]
fn export_test_polylines() {
    let lim = joint_limits();
    let list = |x: &[f64]| {
        let v: Vec<String> = x.iter().map(|x| format!("{x:e}")).collect();
        format!("[{}]", v.join(","))
    };
    for seed in 0..24 {
        let inp = polyline(seed);
        let traj = plan(&inp);
        let wp: Vec<String> = (0..inp.count)
            .map(|i| list(&inp.waypoints[i][..DOFS]))
            .collect();
        let stop: Vec<f64> = (0..inp.count - 1)
            .map(|i| {
                Line::new(DOFS, &inp.waypoints[i], &inp.waypoints[i + 1], &lim)
                    .unwrap()
                    .nominal_duration()
            })
            .collect();
        println!(
            "{{\"seed\":{seed},\"delta\":{DELTA:e},\"weights\":{},\"vmax\":{},\"amax\":{},\
             \"jmax\":{},\"wp\":[{}],\"stop\":{},\"ours\":{:e}}}",
            list(&WEIGHTS),
            list(&VMAX),
            list(&AMAX),
            list(&JMAX),
            wp.join(","),
            list(&stop),
            traj.duration()
        );
    }
}

#[test]
fn random_polylines_stay_inside_the_corridor_and_the_limits_and_end_exactly() {
    let mut ratios = Vec::new();
    let mut dev_ratio: f64 = 0.0;
    let mut stops = 0;
    let mut corners = 0;
    for seed in 0..24 {
        let inp = polyline(seed);
        let traj = plan(&inp);
        let (c, s) = traj.corner_counts();
        corners += c;
        stops += s;
        let base = stop_at_every_waypoint(&inp);
        ratios.push(traj.duration() / base);
        // Rest at every corner is one of the choices the corner speeds are chosen from, and
        // line pieces from rest to rest keep no reserve, so the plan is never slower than
        // stopping at every waypoint.
        assert!(
            traj.duration() <= base * (1.0 + 1e-12),
            "seed {seed}: {} slower than stopping everywhere ({base})",
            traj.duration()
        );
        assert!(traj.max_deviation() <= DELTA, "reported deviation");
        // Limits at 1 kHz.
        let mut lc = LimitCheck::new();
        let n = (traj.duration() / DT).ceil() as usize + 2;
        let mut st = KinState::default();
        for i in 0..=n {
            traj.at_time(i as f64 * DT, &mut st);
            lc.push(&st);
        }
        assert!(lc.worst <= 1.0 + 1e-9, "seed {seed}: limits {}", lc.worst);
        // Final state exact.
        traj.at_time(traj.duration(), &mut st);
        for k in 0..DOFS {
            assert!((st.position[k] - inp.waypoints[inp.count - 1][k]).abs() <= 1e-8);
            assert!(st.velocity[k].abs() <= 1e-8 && st.acceleration[k].abs() <= 1e-8);
        }
        // Just before the end the state converges to the end too (no jump).
        traj.at_time(traj.duration() - 1e-9, &mut st);
        for k in 0..DOFS {
            assert!((st.position[k] - inp.waypoints[inp.count - 1][k]).abs() <= 1e-8);
        }
        // Deviation, independently, at 0.2 ms.
        let m = (traj.duration() / 2e-4).ceil() as usize;
        let mut worst: f64 = 0.0;
        for i in 0..=m {
            traj.at_time(i as f64 * 2e-4, &mut st);
            worst = worst.max(deviation(&inp, &st.position));
        }
        assert!(
            worst <= DELTA * (1.0 + 1e-9),
            "seed {seed}: deviation {worst}"
        );
        assert!(worst <= traj.max_deviation() + 1e-12, "the bound bounds");
        dev_ratio = dev_ratio.max(worst / DELTA);
    }
    let (med, max, over) = summary(&mut ratios);
    eprintln!(
        "duration ratio to stop-at-every-waypoint: median {med:.3}, max {max:.3}; \
         max sampled deviation / delta {dev_ratio:.3}; {stops} stops at {corners} corners; \
         {over}"
    );
    // Regression bounds over the measured 0.747 (median; the target is 0.8) and
    // 0.823 (max, seed 12; every other polyline is within 0.8): 0.8 is not met on every
    // polyline at this δ (docs/otg.md). Before: 0.754 / 0.832 at the reserve 0.05, 0.754 /
    // 0.834 with the departing line pieces at the reserve, 0.771 / 0.840 without boosted
    // corners, 0.772 / 0.842 with the landing line pieces at the reserve, 0.788 / 0.855
    // without the leading and trailing staggered corners, 0.843 / 0.887 with ramp corners,
    // 0.922 / 1.000 with blends and stops only.
    assert!(med <= 0.75 && max <= 0.825, "ratio median {med}, max {max}");
}

/// The duration ratio on a second population: the same draws with each turn of 10°–120°
/// measured in the corridor's weighted norm (`polyline_turning`), at the world's δ and the
/// default reserve. Prints only (docs/otg.md, "Not done / known gaps", 1).
#[test]
#[ignore]
fn weighted_turn_polylines() {
    let mut ratios = Vec::new();
    let mut worst_dev: f64 = 0.0;
    for seed in 0..24 {
        let inp = polyline_turning(seed, 0.05, 0.5, true);
        for i in 1..inp.count - 1 {
            let seg = |a: usize| -> [f64; 5] {
                core::array::from_fn(|k| {
                    (inp.waypoints[a + 1][k] - inp.waypoints[a][k]) * WEIGHTS[k]
                })
            };
            let (a, b) = (seg(i - 1), seg(i));
            let norm = |v: &[f64; 5]| v.iter().map(|x| x * x).sum::<f64>().sqrt();
            let cos = (0..5).map(|k| a[k] * b[k]).sum::<f64>() / (norm(&a) * norm(&b));
            let turn = cos.clamp(-1.0, 1.0).acos().to_degrees();
            assert!(
                (9.999..=120.001).contains(&turn),
                "seed {seed}: a turn of {turn}°"
            );
        }
        let traj = plan(&inp);
        worst_dev = worst_dev.max(traj.max_deviation() / DELTA);
        ratios.push(traj.duration() / stop_at_every_waypoint(&inp));
    }
    let (med, max, over) = summary(&mut ratios);
    eprintln!(
        "turns in the weighted norm: median {med:.3}, max {max:.3}, reported deviation / delta \
         {worst_dev:.3}; {over}"
    );
}

/// The figures of docs/otg.md's waypoint table: the duration ratio over corridor widths,
/// braking reserves and segment lengths. Prints only (`cargo test --release -p controller
/// --test otg_waypoints -- --ignored --nocapture`).
#[test]
#[ignore]
fn duration_ratio_sweep() {
    let cases = [
        ((0.05, 0.5), &[0.002, 0.005, 0.01, 0.02, 0.2][..]),
        ((0.02, 0.2), &[0.002][..]),
        ((0.01, 0.1), &[0.002][..]),
    ];
    for ((shortest, longest), deltas) in cases {
        for &delta in deltas {
            for reserve in [0.2, 0.1, 0.05, 0.02, 0.01] {
                let mut ratios = Vec::new();
                let (mut corners, mut stops) = (0, 0);
                for seed in 0..24 {
                    let mut inp = polyline_with(seed, shortest, longest);
                    inp.delta = delta;
                    inp.brake_reserve = reserve;
                    let traj = plan(&inp);
                    let (c, s) = traj.corner_counts();
                    corners += c;
                    stops += s;
                    ratios.push(traj.duration() / stop_at_every_waypoint(&inp));
                }
                let max = ratios.iter().cloned().fold(0.0, f64::max);
                let med = median(&mut ratios);
                eprintln!(
                    "segments {shortest}-{longest}, delta {delta}, reserve {reserve}: \
                     median {med:.3}, max {max:.3}, {stops} stops at {corners} corners"
                );
            }
        }
    }
}

#[test]
fn braking_at_random_times_rests_on_the_path_where_predicted_and_resume_finishes() {
    let mut rng = ChaCha8Rng::seed_from_u64(99);
    for seed in 100..140 {
        let inp = polyline(seed);
        let traj = plan(&inp);
        let mut timer = PathTimer::new(&traj);
        let mut lc = LimitCheck::new();
        let t_brake = rng.random_range(0.0..traj.duration());
        let mut ticks = 0usize;
        let mut st = KinState::default();
        while (ticks as f64) * DT < t_brake {
            st = timer.advance(&traj, DT);
            lc.push(&st);
            ticks += 1;
        }
        let mut predicted = [0.0; MAX_DOFS];
        timer.rest_point(&traj, &mut predicted);
        timer.brake(&traj);
        let mut guard = 0;
        while !timer.is_at_rest() {
            st = timer.advance(&traj, DT);
            lc.push(&st);
            assert!(deviation(&inp, &st.position) <= DELTA * (1.0 + 1e-9));
            guard += 1;
            assert!(guard < 100_000, "brake never rests");
        }
        for k in 0..DOFS {
            assert!(
                (st.position[k] - predicted[k]).abs() < 1e-9,
                "seed {seed}: rest point"
            );
            assert_eq!(st.velocity[k], 0.0);
        }
        // A few held ticks, then resume to the end.
        for _ in 0..5 {
            st = timer.advance(&traj, DT);
            lc.push(&st);
        }
        timer.resume(&traj);
        // Brake once more during the resume, then resume again.
        let ticks = (rng.random_range(1..400), rng.random_range(1..600));
        let tol = DELTA * (1.0 + 1e-9);
        st = brake_in_between(&mut timer, &traj, ticks, &mut lc, &inp, tol);
        let mut guard = 0;
        while !timer.is_finished() {
            st = timer.advance(&traj, DT);
            lc.push(&st);
            assert!(deviation(&inp, &st.position) <= DELTA * (1.0 + 1e-9));
            guard += 1;
            assert!(guard < 200_000, "resume never finishes");
        }
        assert_eq!(timer.phase(), PathPhase::Finished);
        assert!(timer.remaining(&traj) == 0.0);
        for k in 0..DOFS {
            assert!((st.position[k] - inp.waypoints[inp.count - 1][k]).abs() <= 1e-8);
        }
        assert!(lc.worst <= 1.0 + 1e-9, "seed {seed}: limits {}", lc.worst);
    }
}

/// Brake and resume toggled at random ticks until the end: every state within the limits and
/// the corridor, every uninterrupted brake rests where `rest_point` predicted when it began,
/// a brake at a rest point holds at once, and the motion always reaches the end.
#[test]
fn brake_and_resume_toggled_at_random_keep_the_limits_and_the_corridor() {
    let mut rng = ChaCha8Rng::seed_from_u64(17);
    let (mut predicted_ok, mut toggles) = (0usize, 0usize);
    for seed in 300..330 {
        let inp = polyline(seed);
        let traj = plan(&inp);
        let mut timer = PathTimer::new(&traj);
        // Braked before it moves: held at the first waypoint, as predicted.
        let mut p = [0.0; MAX_DOFS];
        timer.rest_point(&traj, &mut p);
        assert_eq!(p[..DOFS], inp.waypoints[0][..DOFS], "seed {seed}");
        timer.brake(&traj);
        let mut st = timer.advance(&traj, DT);
        assert!(timer.is_at_rest());
        for k in 0..DOFS {
            assert_eq!(st.position[k], inp.waypoints[0][k]);
        }
        timer.resume(&traj);
        let mut lc = LimitCheck::new();
        let mut braking_from: Option<[f64; MAX_DOFS]> = None;
        let mut guard = 0usize;
        while !timer.is_finished() {
            // Up to 0.8 s: long enough for most brakes from a running motion (p50 0.39 s)
            // to rest before the next toggle, so that their rest points are checked.
            let wait = rng.random_range(1..800);
            for _ in 0..wait {
                st = timer.advance(&traj, DT);
                lc.push(&st);
                assert!(
                    deviation(&inp, &st.position) <= DELTA * (1.0 + 1e-9),
                    "seed {seed}: corridor"
                );
                if timer.is_at_rest() {
                    break;
                }
            }
            if let (Some(p), true) = (braking_from, timer.phase() == PathPhase::Held) {
                for k in 0..DOFS {
                    assert!(
                        (st.position[k] - p[k]).abs() < 1e-9,
                        "seed {seed}: rest point"
                    );
                }
                predicted_ok += 1;
            }
            braking_from = None;
            toggles += 1;
            match timer.phase() {
                PathPhase::Running => {
                    let mut p = [0.0; MAX_DOFS];
                    timer.rest_point(&traj, &mut p);
                    braking_from = Some(p);
                    timer.brake(&traj);
                }
                PathPhase::Resuming => timer.brake(&traj),
                PathPhase::Braking | PathPhase::Held => timer.resume(&traj),
                PathPhase::Finished => {}
            }
            guard += 1;
            assert!(guard < 100_000, "seed {seed}: never finishes");
        }
        for k in 0..DOFS {
            assert!((st.position[k] - inp.waypoints[inp.count - 1][k]).abs() <= 1e-8);
        }
        assert!(lc.worst <= 1.0 + 1e-9, "seed {seed}: limits {}", lc.worst);
    }
    eprintln!("{predicted_ok} uninterrupted brakes rested as predicted, {toggles} toggles");
    assert!(
        predicted_ok > 30 && toggles > 300,
        "{predicted_ok} of {toggles}"
    );
}

/// A path of two waypoints is one line piece from rest to rest at the full limits: it takes
/// exactly as long as the executor's `motion::Line`, and brakes as that does, along the line
/// as fast as the limits allow, with no reserve.
#[test]
fn a_straight_path_times_and_brakes_like_a_line_without_a_reserve() {
    let mut rng = ChaCha8Rng::seed_from_u64(5);
    for case in 0..40 {
        let mut inp = polyline(200 + case);
        inp.count = 2;
        let traj = plan(&inp);
        let (a, b) = (inp.waypoints[0], inp.waypoints[1]);
        let mut line = Line::new(DOFS, &a, &b, &joint_limits()).unwrap();
        let d = line.nominal_duration();
        assert!((traj.duration() - d).abs() <= 1e-12 * d, "case {case}");
        let mut timer = PathTimer::new(&traj);
        let mut lc = LimitCheck::new();
        let ticks = rng.random_range(0..(traj.duration() / DT) as usize);
        let mut st = KinState::default();
        for _ in 0..ticks {
            st = timer.advance(&traj, DT);
            lc.push(&st);
            line.advance(DT);
        }
        let mut predicted = [0.0; MAX_DOFS];
        timer.rest_point(&traj, &mut predicted);
        timer.brake(&traj);
        line.brake().unwrap();
        let mut line_rest = [0.0; MAX_DOFS];
        line.rest_point(&mut line_rest);
        // Resume while still braking: taken up once at rest.
        let early = rng.random_bool(0.5);
        let mut guard = 0;
        while !timer.is_at_rest() {
            st = timer.advance(&traj, DT);
            lc.push(&st);
            guard += 1;
            if early && guard == 3 {
                timer.resume(&traj);
            }
            assert!(guard < 100_000, "brake never rests");
        }
        if !early {
            for k in 0..DOFS {
                assert!((st.position[k] - predicted[k]).abs() < 1e-9, "case {case}");
                assert!((st.position[k] - line_rest[k]).abs() < 1e-9, "case {case}");
            }
            timer.resume(&traj);
        }
        assert!(deviation(&inp, &st.position) < 1e-12);
        // Brake during the resume, then resume again to the end.
        let ticks = (rng.random_range(1..300), rng.random_range(1..300));
        st = brake_in_between(&mut timer, &traj, ticks, &mut lc, &inp, 1e-12);
        let mut guard = 0;
        while !timer.is_finished() {
            st = timer.advance(&traj, DT);
            lc.push(&st);
            assert!(deviation(&inp, &st.position) < 1e-12);
            guard += 1;
            assert!(guard < 100_000, "resume never finishes");
        }
        for k in 0..DOFS {
            assert!((st.position[k] - b[k]).abs() <= 1e-8);
        }
        assert!(lc.worst <= 1.0 + 1e-9, "case {case}: limits {}", lc.worst);
    }
}

#[test]
fn a_reversal_stops_or_turns_on_the_line_and_duplicates_are_harmless() {
    let mut inp = WaypointInput {
        dofs: 2,
        count: 5,
        limits: limits(),
        delta: DELTA,
        weights: pad(&WEIGHTS),
        ..WaypointInput::default()
    };
    inp.waypoints[0][0] = 0.0;
    inp.waypoints[1][0] = 0.4;
    inp.waypoints[2][0] = 0.4; // duplicate
    inp.waypoints[3][0] = 0.1; // exact reversal
    inp.waypoints[4][0] = 0.1;
    inp.waypoints[4][1] = 0.3;
    let traj = plan(&inp);
    assert!(traj.max_deviation() <= DELTA);
    let mut st = KinState::default();
    let n = (traj.duration() / 1e-4) as usize + 1;
    let mut max_x: f64 = 0.0;
    for i in 0..=n {
        traj.at_time(i as f64 * 1e-4, &mut st);
        max_x = max_x.max(st.position[0]);
        // The 90° corner at (0.1, 0) is moved outward (below y = 0), within the corridor.
        assert!(st.position[1] >= -DELTA);
    }
    assert!(
        max_x <= 0.4 + 1e-12,
        "never beyond the reversal point: {max_x}"
    );
    traj.at_time(traj.duration(), &mut st);
    assert!((st.position[0] - 0.1).abs() < 1e-8 && (st.position[1] - 0.3).abs() < 1e-8);
}

#[test]
fn planning_and_sampling_are_deterministic() {
    let inp = polyline(7);
    let (a, b) = (plan(&inp), plan(&inp));
    assert_eq!(a.duration().to_bits(), b.duration().to_bits());
    let mut sa = KinState::default();
    let mut sb = KinState::default();
    let n = (a.duration() / DT) as usize;
    for i in 0..=n {
        a.at_time(i as f64 * DT, &mut sa);
        b.at_time(i as f64 * DT, &mut sb);
        for k in 0..DOFS {
            assert_eq!(sa.position[k].to_bits(), sb.position[k].to_bits());
            assert_eq!(sa.velocity[k].to_bits(), sb.velocity[k].to_bits());
            assert_eq!(sa.acceleration[k].to_bits(), sb.acceleration[k].to_bits());
        }
    }
}

#[test]
fn invalid_input_is_a_clean_error() {
    let mut t = Box::<WaypointTrajectory>::default();
    let mut inp = polyline(3);
    inp.waypoints[2][1] = f64::NAN;
    assert!(WaypointTrajectory::plan(&inp, &mut t).is_err());
    let mut inp = polyline(3);
    inp.count = 300;
    assert!(WaypointTrajectory::plan(&inp, &mut t).is_err());
    let mut inp = polyline(3);
    inp.delta = -1.0;
    assert!(WaypointTrajectory::plan(&inp, &mut t).is_err());
    let mut inp = polyline(3);
    inp.limits.max_jerk[1] = 0.0;
    assert!(WaypointTrajectory::plan(&inp, &mut t).is_err());
}

/// How long a brake along the path takes, against the quickest stop of each joint on its
/// own from the same state (which leaves the path). Prints the figures with `--nocapture`,
/// with those of the brake before the 1-D stops on every line piece and the fitted
/// time-scale limits: time-scaling under limits that hold over the whole path, wherever it
/// was the brake.
#[test]
fn brake_time_sweep() {
    let mut rng = ChaCha8Rng::seed_from_u64(5);
    let (mut ratios, mut global_ratios, mut times) = (Vec::new(), Vec::new(), Vec::new());
    let mut staged = Vec::new();
    let mut lost = Vec::new();
    for seed in 0..24 {
        let inp = polyline(seed);
        let traj = plan(&inp);
        let (dg, eg) = PathTimer::new(&traj).scale_limits();
        let global = controller::otg::transfer::transfer(1.0, 0.0, 0.0, eg, dg).dur;
        let peaks = |k: usize| traj.scaled_peaks(k);
        if let Some((sc, _)) = staged_stop(traj.limits(), traj.dofs(), peaks, RUNNING) {
            staged.push(sc.duration() / global);
        }
        let (corners, stops) = traj.corner_counts();
        let blends = corners > stops;
        for _ in 0..50 {
            let mut timer = PathTimer::new(&traj);
            let t_brake = rng.random_range(0.0..traj.duration());
            let mut st = KinState::default();
            let mut t = 0.0;
            while t < t_brake {
                st = timer.advance(&traj, DT);
                t += DT;
            }
            // The quickest stop of each joint on its own from this state.
            let mut bound: f64 = 0.0;
            for k in 0..DOFS {
                let (v, a) = (st.velocity[k], st.acceleration[k]);
                bound =
                    bound.max(controller::otg::transfer::transfer(v, a, 0.0, JMAX[k], AMAX[k]).dur);
            }
            timer.brake(&traj);
            let mut took = 0.0;
            while !timer.is_at_rest() {
                timer.advance(&traj, DT);
                took += DT;
            }
            // Resume: the time lost against the nominal trajectory from the rest point on.
            let left = traj.duration() - timer.path_time(&traj);
            timer.resume(&traj);
            let mut back = 0.0;
            while !timer.is_finished() {
                timer.advance(&traj, DT);
                back += DT;
            }
            lost.push(back - left);
            if bound > 0.05 {
                ratios.push(took / bound);
                if blends {
                    global_ratios.push(global.max(took) / bound);
                }
            }
            times.push(took);
        }
    }
    let pct = |v: &mut Vec<f64>, q: f64| {
        v.sort_by(f64::total_cmp);
        v[((v.len() - 1) as f64 * q) as usize]
    };
    eprintln!(
        "{} brakes: time to rest p50 {:.3} s, p90 {:.3}, max {:.3}; over the per-joint stop \
         p50 {:.2}, p90 {:.2}, max {:.2} (with one limit for the whole path: p50 {:.2}, p90 {:.2})",
        times.len(),
        pct(&mut times, 0.5),
        pct(&mut times, 0.9),
        pct(&mut times, 1.0),
        pct(&mut ratios, 0.5),
        pct(&mut ratios, 0.9),
        pct(&mut ratios, 1.0),
        pct(&mut global_ratios, 0.5),
        pct(&mut global_ratios, 0.9),
    );
    eprintln!(
        "resume after them: time lost p50 {:.3} s, p90 {:.3}, max {:.3}",
        pct(&mut lost, 0.5),
        pct(&mut lost, 0.9),
        pct(&mut lost, 1.0)
    );
    // Every path has a staged stop under its whole peaks (the reserve leaves room).
    assert_eq!(staged.len(), 24);
    let (p50, max) = (pct(&mut staged, 0.5), pct(&mut staged, 1.0));
    eprintln!(
        "the whole path's staged stop from sigma = 1 over one transfer's: p50 {p50:.3}, \
         max {max:.3}"
    );
    // Measured 0.104 and 0.116 at the reserve 0.02.
    assert!(max < 0.2, "staged stop {max} of one transfer");
    // Measured 1.00 and 2.20, and 0.44 s (at the reserve 0.02; 1.00 and 1.51, and 0.27 s at
    // 0.2 before the two-motion corners).
    assert!(pct(&mut ratios, 0.5) < 1.2 && pct(&mut ratios, 0.9) < 2.5);
    assert!(pct(&mut lost, 0.9) < 0.6);
}

/// Planning keeps its fixed-capacity working arrays on the stack (about 0.6 MiB, measured
/// with 24 candidates per corner): it must fit well within a spawned thread's default 2 MiB,
/// such as the executor's preparer. A stack overflow aborts the test binary.
#[test]
fn planning_fits_in_a_one_mib_thread_stack() {
    let duration = std::thread::Builder::new()
        .stack_size(1 << 20)
        .spawn(|| {
            let inp = polyline(12);
            plan(&inp).duration()
        })
        .unwrap()
        .join()
        .unwrap();
    assert!(duration > 0.0);
}
