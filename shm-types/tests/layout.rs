//! Pins every payload's type name, size, alignment and field offsets.
//!
//! iceoryx2 compares only the type name, size and alignment of a service's payload, so a
//! reordered layout of equal size would be read as garbage by an older peer. This snapshot
//! catches any layout change; when it fails on purpose, bump the `.vN` of the type name and
//! update `tests/layout.snapshot`. Run with `--nocapture` to see the sizes.
#![allow(clippy::unwrap_used, clippy::expect_used)]

use core::mem::{align_of, offset_of, size_of};
use std::fmt::Write;

use iceoryx2::prelude::ZeroCopySend;
use shm_types::msg::plan_request::Budget;
use shm_types::*;

macro_rules! layout {
    ($out:expr, $t:ty { $($f:ident),* $(,)? }) => {{
        // SAFETY: type_name only returns the static name set by #[type_name].
        let name = unsafe { <$t as ZeroCopySend>::type_name() };
        writeln!($out, "{} name={} size={} align={}", stringify!($t), name, size_of::<$t>(), align_of::<$t>()).unwrap();
        $( writeln!($out, "  {} @{}", stringify!($f), offset_of!($t, $f)).unwrap(); )*
    }};
}

fn snapshot() -> String {
    let mut s = String::new();
    layout!(
        s,
        Header {
            run_id,
            seq,
            stamp_ns
        }
    );
    layout!(
        s,
        Budget {
            iterations,
            checks,
            wall_ms,
            reserved
        }
    );
    layout!(
        s,
        PlanRequest {
            header,
            request_id,
            client_id,
            seed,
            budget,
            task,
            arm_mask,
            flags,
            reserved,
            scenario,
            joint_goal,
            tip_goal
        }
    );
    layout!(
        s,
        PlanStats {
            time_ns,
            first_solution_ns,
            iterations,
            tree_size,
            validity_checks,
            cost,
            execution_s,
            terminated_by,
            reserved
        }
    );
    layout!(
        s,
        PlanResult {
            header,
            request_id,
            client_id,
            path_id,
            status,
            reason,
            stats,
            detail
        }
    );
    layout!(
        s,
        Step {
            kind,
            arm_mask,
            first,
            count,
            jaw_arm,
            contacts,
            jaw_target,
            dwell_s
        }
    );
    layout!(
        s,
        Path {
            header,
            path_id,
            request_id,
            controller_run_id,
            planned_from_tick,
            robot_hash,
            n_steps,
            n_waypoints,
            steps,
            waypoints
        }
    );
    layout!(
        s,
        ArmTickState {
            measured_p,
            measured_v,
            measured_a,
            setpoint_p,
            setpoint_v,
            setpoint_a,
            rest_p,
            operating_state,
            reserved
        }
    );
    layout!(
        s,
        ArmState {
            header,
            tick,
            t_nominal_ns,
            path_id,
            request_id,
            path_time_s,
            path_remaining_s,
            step,
            needle_holder,
            arms
        }
    );
    layout!(
        s,
        Event {
            header,
            path_id,
            request_id,
            tick,
            t_ns,
            value,
            limit,
            kind,
            step,
            arm,
            reason,
            detail
        }
    );
    layout!(
        s,
        Percentiles {
            p50,
            p90,
            p99,
            p999,
            max
        }
    );
    layout!(
        s,
        LoopStats {
            header,
            window_ticks,
            total_ticks,
            window_missed,
            total_missed,
            total_overruns,
            nominal_period_ns,
            period_ns,
            lateness_ns,
            compute_ns,
            rt_flags,
            reserved
        }
    );
    layout!(
        s,
        Command {
            header,
            command_id,
            client_id,
            kind,
            arm_mask,
            scenario
        }
    );
    layout!(
        s,
        Heartbeat {
            header,
            uptime_ns,
            robot_hash,
            progress,
            role,
            pid
        }
    );
    s
}

#[test]
fn layout_matches_snapshot() {
    let got = snapshot();
    for line in got.lines().filter(|l| !l.starts_with(' ')) {
        println!("{line}");
    }
    let path = concat!(env!("CARGO_MANIFEST_DIR"), "/tests/layout.snapshot");
    if std::env::var_os("UPDATE_LAYOUT").is_some() {
        std::fs::write(path, &got).unwrap();
    }
    let want =
        std::fs::read_to_string(path).expect("tests/layout.snapshot (UPDATE_LAYOUT=1 writes it)");
    assert_eq!(
        got, want,
        "payload layout changed: bump the type-name version and UPDATE_LAYOUT=1"
    );
}

#[test]
fn per_tick_state_stays_small() {
    // Published 1000 times a second to up to 8 subscribers.
    assert!(
        size_of::<ArmState>() <= 1024,
        "ArmState is {} bytes",
        size_of::<ArmState>()
    );
}

#[test]
fn type_names_are_versioned() {
    // SAFETY: see above.
    let names = unsafe {
        [
            <PlanRequest as ZeroCopySend>::type_name(),
            <PlanResult as ZeroCopySend>::type_name(),
            <Path as ZeroCopySend>::type_name(),
            <ArmState as ZeroCopySend>::type_name(),
            <Event as ZeroCopySend>::type_name(),
            <LoopStats as ZeroCopySend>::type_name(),
            <Command as ZeroCopySend>::type_name(),
            <Heartbeat as ZeroCopySend>::type_name(),
        ]
    };
    for n in names {
        assert!(
            n.starts_with("davinci.") && n.rsplit('.').next().unwrap().starts_with('v'),
            "{n}"
        );
    }
}
