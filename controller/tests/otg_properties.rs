//! Seeded random property tests, input validation, determinism and the brake pre-phase.
#![allow(clippy::unwrap_used)]

use controller::otg::eval::{final_error, sampled_max};
use controller::otg::{
    Input, KinState, MAX_DOFS, Otg, OtgError, Output, Status, Trajectory, calculate,
};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

fn log_uniform(rng: &mut ChaCha8Rng, lo: f64, hi: f64) -> f64 {
    (rng.random_range(lo.ln()..hi.ln())).exp()
}

/// A random valid input: limits log-uniform, states inside the valid set (|a| <= amax and
/// the stop velocity within ±vmax), some joints at rest or static.
fn random_input(rng: &mut ChaCha8Rng, dofs: usize) -> Input {
    let mut inp = Input {
        dofs,
        ..Input::default()
    };
    for k in 0..dofs {
        let vm = log_uniform(rng, 0.05, 5.0);
        let am = log_uniform(rng, 0.2, 50.0);
        let jm = log_uniform(rng, 2.0, 2000.0);
        inp.limits.max_velocity[k] = vm;
        inp.limits.max_acceleration[k] = am;
        inp.limits.max_jerk[k] = jm;
        let state = |rng: &mut ChaCha8Rng, moving: bool, target: bool| -> (f64, f64, f64) {
            let p = rng.random_range(-3.0..3.0);
            if !moving {
                return (p, 0.0, 0.0);
            }
            loop {
                let a = rng.random_range(-am..am);
                let v = rng.random_range(-vm..vm);
                let s = if target {
                    v - a * a.abs() / (2.0 * jm)
                } else {
                    v + a * a.abs() / (2.0 * jm)
                };
                if s.abs() <= vm {
                    return (p, v, a);
                }
            }
        };
        let mode = rng.random_range(0..4);
        let (p0, v0, a0) = state(rng, mode >= 1, false);
        let (mut p1, v1, a1) = state(rng, mode >= 2, true);
        if rng.random_range(0..10) == 0 {
            p1 = p0 + rng.random_range(-1e-6..1e-6);
        }
        inp.current.position[k] = p0;
        inp.current.velocity[k] = v0;
        inp.current.acceleration[k] = a0;
        inp.target.position[k] = p1;
        inp.target.velocity[k] = v1;
        inp.target.acceleration[k] = a1;
    }
    inp
}

#[test]
fn random_cases_hold_limits_and_reach_target() {
    let mut rng = ChaCha8Rng::seed_from_u64(4);
    let mut traj = Trajectory::default();
    let mut s = KinState::default();
    for case in 0..4000 {
        let dofs = rng.random_range(1..=MAX_DOFS);
        let inp = random_input(&mut rng, dofs);
        calculate(&inp, &mut traj).unwrap_or_else(|e| panic!("case {case}: {e} {inp:?}"));
        let t = traj.duration();
        assert!(t.is_finite() && t >= 0.0);
        for &m in traj.independent_min_durations() {
            assert!(m <= t * (1.0 + 1e-12) + 1e-12);
        }
        // No NaN anywhere along the trajectory.
        for i in 0..=50 {
            traj.at_time(t * i as f64 / 50.0, &mut s);
            for k in 0..dofs {
                assert!(
                    s.position[k].is_finite()
                        && s.velocity[k].is_finite()
                        && s.acceleration[k].is_finite()
                );
            }
        }
        let fe = final_error(&traj, &inp);
        assert!(
            fe.p <= 1e-8 && fe.v <= 1e-8 && fe.a <= 1e-10,
            "case {case}: {fe:?}"
        );
        let dt = (t / 300.0).max(1e-4);
        let sm = sampled_max(&traj, &inp, dt);
        let lim = 1.0 + 1e-9;
        assert!(
            sm.v <= lim && sm.a <= lim && sm.j <= lim,
            "case {case}: {sm:?} {inp:?}"
        );
    }
}

/// Measured with this seed: 0 of 8000 (the one state the direct branches used to miss, a
/// piece end with a residual of one position ulp, is now an end root).
const KNOWN_NON_MONOTONIC: usize = 0;

#[test]
fn single_joint_remaining_time_is_monotonic() {
    // Re-planning from a state on the trajectory never predicts more than the remaining time
    // (time-optimality of step 1 plus the closure of the families under "the rest of a
    // profile").
    let mut rng = ChaCha8Rng::seed_from_u64(7);
    let mut traj = Trajectory::default();
    let mut again = Trajectory::default();
    let mut s = KinState::default();
    let mut bad = 0;
    let mut total = 0;
    for _case in 0..2000 {
        let mut inp = random_input(&mut rng, 1);
        calculate(&inp, &mut traj).unwrap();
        let t = traj.duration();
        for frac in [0.1, 0.37, 0.5, 0.81] {
            traj.at_time(t * frac, &mut s);
            inp.current = s;
            calculate(&inp, &mut again).unwrap();
            let rem = t * (1.0 - frac);
            total += 1;
            // Never shorter than the remaining time (that would contradict optimality).
            assert!(again.duration() >= rem - 1e-9 * (1.0 + t));
            if again.duration() > rem + 1e-9 * (1.0 + t) {
                bad += 1;
            }
        }
    }
    println!("non-monotonic re-plans: {bad} of {total}");
    assert_eq!(bad, KNOWN_NON_MONOTONIC, "{bad} of {total}");
}

#[test]
fn same_input_gives_bit_identical_samples() {
    let mut rng = ChaCha8Rng::seed_from_u64(11);
    let mut a = Trajectory::default();
    let mut b = Trajectory::default();
    let (mut sa, mut sb) = (KinState::default(), KinState::default());
    for _ in 0..300 {
        let n = rng.random_range(1..=MAX_DOFS);
        let inp = random_input(&mut rng, n);
        calculate(&inp, &mut a).unwrap();
        calculate(&inp, &mut b).unwrap();
        assert_eq!(a.duration().to_bits(), b.duration().to_bits());
        for i in 0..=100 {
            let t = a.duration() * i as f64 / 100.0;
            a.at_time(t, &mut sa);
            b.at_time(t, &mut sb);
            for k in 0..inp.dofs {
                assert_eq!(sa.position[k].to_bits(), sb.position[k].to_bits());
                assert_eq!(sa.velocity[k].to_bits(), sb.velocity[k].to_bits());
                assert_eq!(sa.acceleration[k].to_bits(), sb.acceleration[k].to_bits());
            }
        }
    }
}

#[test]
fn brake_pre_phase_from_states_beyond_the_limits() {
    let mut rng = ChaCha8Rng::seed_from_u64(5);
    let mut traj = Trajectory::default();
    let mut s = KinState::default();
    let mut too_long = 0;
    for case in 0..1000 {
        let mut inp = random_input(&mut rng, 1);
        let (vm, am) = (inp.limits.max_velocity[0], inp.limits.max_acceleration[0]);
        inp.current.velocity[0] = rng.random_range(-2.0 * vm..2.0 * vm);
        inp.current.acceleration[0] = rng.random_range(-2.0 * am..2.0 * am);
        match calculate(&inp, &mut traj) {
            Ok(()) => {}
            // Extreme states (|a0| up to 2 amax with a small jerk limit) can need braking
            // longer than the duration cap: a clean, typed refusal.
            Err(OtgError::DurationTooLong { .. }) => {
                too_long += 1;
                continue;
            }
            Err(e) => panic!(
                "case {case}: {e} {:?} {:?} {:?}",
                inp.current, inp.target, inp.limits
            ),
        }
        let fe = final_error(&traj, &inp);
        assert!(
            fe.p <= 1e-8 && fe.v <= 1e-8 && fe.a <= 1e-10,
            "case {case}: {fe:?}"
        );
        // After the brake the state is inside the limits and stays there; |a| never grows
        // beyond max(|a0|, amax), the jerk never beyond jmax.
        let t = traj.duration();
        let a_cap = inp.current.acceleration[0].abs().max(am) * (1.0 + 1e-9);
        for i in 0..=200 {
            traj.at_time(t * i as f64 / 200.0, &mut s);
            assert!(s.acceleration[0].abs() <= a_cap, "case {case}");
            assert!(
                traj.jerk_at(0, t * i as f64 / 200.0).abs()
                    <= inp.limits.max_jerk[0] * (1.0 + 1e-12)
            );
        }
        traj.at_time(t, &mut s);
        assert!(s.velocity[0].abs() <= vm * (1.0 + 1e-9));
    }
    assert!(too_long <= 10, "{too_long} cases beyond the duration cap");
}

#[test]
fn invalid_input_gives_typed_errors_never_panics() {
    let mut rng = ChaCha8Rng::seed_from_u64(9);
    let base = random_input(&mut rng, 3);
    let mut traj = Trajectory::default();
    let mut i = base;
    i.dofs = 0;
    assert!(matches!(
        calculate(&i, &mut traj),
        Err(OtgError::DofsOutOfRange { .. })
    ));
    i.dofs = MAX_DOFS + 1;
    assert!(matches!(
        calculate(&i, &mut traj),
        Err(OtgError::DofsOutOfRange { .. })
    ));
    let mut i = base;
    i.current.velocity[1] = f64::NAN;
    assert!(matches!(
        calculate(&i, &mut traj),
        Err(OtgError::NotFinite { joint: 1, .. })
    ));
    let mut i = base;
    i.limits.max_jerk[2] = 0.0;
    assert!(matches!(
        calculate(&i, &mut traj),
        Err(OtgError::NonPositiveLimit { joint: 2, .. })
    ));
    let mut i = base;
    i.target.velocity[0] = 2.0 * i.limits.max_velocity[0];
    assert!(matches!(
        calculate(&i, &mut traj),
        Err(OtgError::TargetBeyondLimits { joint: 0, .. })
    ));
    let mut i = base;
    i.minimum_duration = Some(-1.0);
    assert!(matches!(
        calculate(&i, &mut traj),
        Err(OtgError::InvalidMinimumDuration { .. })
    ));
    // Fuzz: arbitrary bit patterns never panic.
    for _ in 0..20000 {
        let mut i = base;
        let pick = |rng: &mut ChaCha8Rng| match rng.random_range(0..6) {
            0 => f64::NAN,
            1 => f64::INFINITY,
            2 => -rng.random_range(0.0..10.0),
            3 => rng.random_range(-1e12..1e12),
            4 => 0.0,
            _ => f64::from_bits(rng.random()),
        };
        let k = rng.random_range(0..3);
        match rng.random_range(0..9) {
            0 => i.current.position[k] = pick(&mut rng),
            1 => i.current.velocity[k] = pick(&mut rng),
            2 => i.current.acceleration[k] = pick(&mut rng),
            3 => i.target.position[k] = pick(&mut rng),
            4 => i.target.velocity[k] = pick(&mut rng),
            5 => i.target.acceleration[k] = pick(&mut rng),
            6 => i.limits.max_velocity[k] = pick(&mut rng),
            7 => i.limits.max_acceleration[k] = pick(&mut rng),
            _ => i.limits.max_jerk[k] = pick(&mut rng),
        }
        let _ = calculate(&i, &mut traj);
    }
}

#[test]
fn minimum_duration_disabled_joints_and_position_limits() {
    let mut rng = ChaCha8Rng::seed_from_u64(3);
    let mut traj = Trajectory::default();
    let mut inp = random_input(&mut rng, 4);
    calculate(&inp, &mut traj).unwrap();
    let t = traj.duration();
    inp.minimum_duration = Some(t + 1.5);
    calculate(&inp, &mut traj).unwrap();
    assert!((traj.duration() - (t + 1.5)).abs() < 1e-9);
    assert!(final_error(&traj, &inp).p < 1e-8);
    // A disabled joint keeps its current acceleration and is ignored by the sync.
    let mut d = [false; MAX_DOFS];
    d[1] = true;
    inp.disabled = Some(d);
    inp.minimum_duration = None;
    calculate(&inp, &mut traj).unwrap();
    let mut s = KinState::default();
    traj.at_time(0.5, &mut s);
    let c = &inp.current;
    let expect = c.position[1] + c.velocity[1] * 0.5 + 0.5 * c.acceleration[1] * 0.25;
    assert!((s.position[1] - expect).abs() < 1e-12);
    // Position limits: a box around the trajectory passes, a tight one is reported.
    inp.disabled = None;
    calculate(&inp, &mut traj).unwrap();
    let mut pl = controller::otg::PositionLimits::default();
    for k in 0..4 {
        let (lo, hi) = traj.profile(k).position_range();
        pl.min[k] = lo - 1e-6;
        pl.max[k] = hi + 1e-6;
    }
    inp.position_limits = Some(pl);
    calculate(&inp, &mut traj).unwrap();
    let (lo, hi) = traj.profile(0).position_range();
    if hi - lo > 1e-3 {
        pl.max[0] = hi - 0.25 * (hi - lo);
        pl.min[0] = lo - 1.0;
        pl.max[0] = pl.max[0]
            .max(inp.target.position[0])
            .max(inp.current.position[0]);
        inp.position_limits = Some(pl);
        if pl.max[0] < hi - 1e-9 {
            assert!(matches!(
                calculate(&inp, &mut traj),
                Err(OtgError::PositionLimit { joint: 0, .. })
            ));
        }
    }
}

#[test]
fn online_update_recalculates_only_on_change() {
    let mut rng = ChaCha8Rng::seed_from_u64(21);
    let mut inp = random_input(&mut rng, 5);
    let mut otg = Otg::new(0.001);
    let mut out = Output::default();
    let mut cycles = 0;
    let mut calcs = 0;
    loop {
        let st = otg.update(&inp, &mut out).unwrap();
        calcs += usize::from(out.new_calculation);
        cycles += 1;
        if st == Status::Finished {
            break;
        }
        assert!(cycles < 1_000_000);
    }
    assert_eq!(calcs, 1);
    assert!(final_error(otg.trajectory(), &inp).p < 1e-8);
    // Passing the output back changes the input: the generator recalculates.
    out.pass_to_input(&mut inp);
    let _ = otg.update(&inp, &mut out).unwrap();
    assert!(out.new_calculation);
}

#[test]
fn a_state_on_its_final_arc_with_a_stop_velocity_of_rounding_size_follows_the_arc() {
    // From the property test above (seed 7, case 1716 at 81 %): the stop velocity of this
    // state is 1.4e-17 instead of 0. Sampling the piece between 0 and it once gave 16 roots of
    // rounding noise, which filled the component list and dropped the arc itself: the
    // re-plan took 2e-9 s longer than the remaining time.
    let mut inp = Input {
        dofs: 1,
        ..Input::default()
    };
    inp.current.position[0] = 2.534891053812237;
    inp.current.velocity[0] = 0.11163079585919036;
    inp.current.acceleration[0] = -1.8091884701664314;
    inp.target.position[0] = 2.5394829596269695;
    inp.limits.max_velocity[0] = 0.3771290114362882;
    inp.limits.max_acceleration[0] = 36.51198694774701;
    inp.limits.max_jerk[0] = 14.660662836767186;
    let mut traj = Trajectory::default();
    calculate(&inp, &mut traj).unwrap();
    let arc = 1.8091884701664314 / 14.660662836767186;
    assert!(
        (traj.duration() - arc).abs() <= 1e-12,
        "{} vs the arc's {arc}",
        traj.duration()
    );
}

/// Synchronized durations that need the free-reversal family at a blocked duration, from
/// seeded random campaigns (1.85 M cases): with 6 samples per piece of the reversal solve,
/// 939730 came out 10 % longer (a 0.915 s reversal missed at 0.831 s); with 32, 333026 came
/// out 24 % longer. The expected durations are the shortest found by any of 7 sampling
/// configurations; every joint's profile is checked at them. 940985 (Ruckig's duration) has
/// a joint cruising at −vmax 8.7e-9 from its target: a root 2.3e-16 from the range end, which
/// sorting by rounded value put on the wrong side of it (`Roots::sort`), and the calculation
/// returned a trajectory 3040 times over vmax.
#[test]
fn reversal_solves_at_blocked_durations_find_the_shortest_common_duration() {
    let cases = [
        (
            940985,
            1.8777943628335378,
            r#"{"id": 940985, "kind": "regression", "dofs": 3, "p0": [-1.6307247492555512, -1.3834075284625522, -2.361600337527433], "v0": [-4.1181406459593335, -2.1377881896034023, -4.2620821893565415], "a0": [-5.761832888902159, 0.0, 0.0], "p1": [1.1099241943324265, -1.6582657915924486, -2.361600346220921], "v1": [4.287965952424886, 1.4416689169542265, -4.2620821893565415], "a1": [7.614874479435671, 0.0, 0.0], "vmax": [4.292258210635522, 2.375320210670447, 4.2620821893565415], "amax": [15.825580937100984, 3.1717272241346475, 9.179887549961467], "jmax": [783.7599058148907, 830.2302141648746, 888.8696724269644], "sample_dt": 100.0}"#,
        ),
        (
            939730,
            0.8309574042704924,
            r#"{"id": 939730, "kind": "regression", "dofs": 4, "p0": [-2.305794656058654, 2.386699993500776, 0.8152393441041315, 0.7878370137731303], "v0": [-1.2282836477285302, 1.8749116605051024, -1.990108226322045, 0.0], "a0": [3.73131006442872, 4.781555084791538, 0.0, 0.0], "p1": [-1.991521794919029, 2.267410870239651, 0.8152373427592673, 0.7849763087209223], "v1": [0.6939370097550316, -2.2412381246315105, 1.2732271162063191, -0.5983130252444925], "a1": [2.2077029125600363, -2.130813863406803, -4.511270668135839, -1.5128815473372856], "vmax": [1.2282836477285302, 2.42447074508027, 2.875263758942197, 1.109871724657557], "amax": [5.65509433938126, 5.645156180577985, 8.404875184876094, 3.911819445471011], "jmax": [58.302020050435644, 165.70667208542955, 42.75535080860497, 151.23770274042374], "sample_dt": 100.0}"#,
        ),
        (
            333026,
            0.13284314259137023,
            r#"{"id": 333026, "kind": "regression", "dofs": 3, "p0": [-2.553936335857543, -1.9381504546010488, 0.4342003863447328], "v0": [0.0, 0.0, -0.622857413443121], "a0": [-17.291734169224018, -4.313489864997243, 0.0], "p1": [-2.5462681827803846, -1.951365769204701, 0.43420040701758333], "v1": [-0.39937736966440884, 0.0, 0.622857413443121], "a1": [0.0, 7.6689299979487995, 0.0], "vmax": [0.4657884176256105, 2.154460587632427, 0.622857413443121], "amax": [18.99696079828958, 15.29596845835939, 19.472501864018422], "jmax": [985.4062454883153, 968.8878986967159, 367.78277394397367], "sample_dt": 100.0}"#,
        ),
    ];
    for (id, expected, line) in cases {
        assert_synchronizes_at(line, id, expected);
    }
}

/// Calculates the case in the JSON `line` (id `id`) and checks its common duration against
/// `expected` (within 1e-9 relative), its final state, and its limits sampled at 0.1 ms.
fn assert_synchronizes_at(line: &str, id: u64, expected: f64) {
    let case: controller::otg::eval::Case = serde_json::from_str(line).unwrap();
    assert_eq!(case.id, id);
    let inp = case.input().unwrap();
    let mut traj = Trajectory::default();
    calculate(&inp, &mut traj).unwrap();
    let t = traj.duration();
    assert!(
        (t - expected).abs() <= 1e-9 * expected,
        "case {id}: {t} instead of {expected}"
    );
    let fe = final_error(&traj, &inp);
    assert!(
        fe.p <= 1e-8 && fe.v <= 1e-8 && fe.a <= 1e-10,
        "case {id}: {fe:?}"
    );
    let sm = sampled_max(&traj, &inp, 1e-4);
    assert!(
        sm.v <= 1.0 + 1e-9 && sm.a <= 1.0 + 1e-9 && sm.j <= 1.0 + 1e-9,
        "case {id}: {sm:?}"
    );
}

/// Non-limiting joints whose profile at the common duration coasts at an acceleration below
/// the limit (jerk +−c+, −+c−, +A−c−, ...; the free-coast patterns of `otg::reversal`).
/// Without those patterns the common duration was longer than Ruckig's, up to 5× (rand2
/// 563428: 0.94 s instead of 0.188 s). The expected durations are Ruckig 0.19.4's.
#[test]
fn free_coast_profiles_synchronize_at_ruckigs_duration() {
    let p = format!(
        "{}/../tests/fixtures/otg/free_coast.jsonl",
        env!("CARGO_MANIFEST_DIR")
    );
    let expected = [
        (563428, 0.18766783520131627),
        (477657, 0.7930873500108279),
        (668755, 0.955233534682682),
        (452083, 0.42001428980049516),
    ];
    let text = std::fs::read_to_string(&p).unwrap();
    assert_eq!(text.lines().count(), expected.len());
    for (line, (id, t_ruckig)) in text.lines().zip(expected) {
        assert_synchronizes_at(line, id, t_ruckig);
    }
}
