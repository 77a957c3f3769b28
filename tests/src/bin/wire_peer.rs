//! `wire-peer`: publishes one valid message of every wire type every 5 ms until killed.
//!
//! The two-process wire test starts it, reads and validates what it sends, kills it with
//! SIGKILL and starts it again.

use anyhow::Context;
use clap::Parser;
use shm_types::cli::CommonArgs;
use shm_types::*;

#[derive(Parser, Debug)]
struct Args {
    #[command(flatten)]
    common: CommonArgs,
    /// Stop after this many rounds (0 = run until killed).
    #[arg(long, default_value_t = 0)]
    rounds: u64,
}

fn main() -> anyhow::Result<()> {
    let args = Args::parse();
    args.common.init_tracing();
    let instance = args.common.instance()?;
    shutdown::install()?;
    let t = Transport::open(&instance, "wire_peer", TransportOptions::default())
        .context("transport")?;
    let mut path = t.publisher::<Path>()?;
    let mut req = t.publisher::<PlanRequest>()?;
    let mut res = t.publisher::<PlanResult>()?;
    let mut state = t.publisher::<ArmState>()?;
    let mut event = t.publisher::<Event>()?;
    let mut stats = t.publisher::<LoopStats>()?;
    let mut cmd = t.publisher::<Command>()?;
    let mut hb = t.publisher::<Heartbeat>()?;
    println!("ready run_id={:#x}", t.run_id());
    let mut round = 0u64;
    while !shutdown::requested() && (args.rounds == 0 || round < args.rounds) {
        path.publish_with(|p| {
            p.path_id = round + 1;
            p.n_steps = 1;
            p.scenario = Text::from_str_truncated("free_handoff");
            p.n_waypoints = 2;
            p.steps[0] = Step {
                kind: StepKind::Move.tag(),
                arm_mask: 1,
                first: 0,
                count: 2,
                ..Default::default()
            };
            p.waypoints[1] = [0.1; MAX_COMPOSITE];
        })?;
        req.publish_with(|r| {
            r.request_id = round;
            r.task = TaskKind::Handoff.tag();
            r.scenario = Text::from_str_truncated("free_handoff");
        })?;
        res.publish_with(|r| {
            r.request_id = round;
            r.status = PlanStatus::Failed.tag();
            r.reason = FailReason::NoSolution.tag();
            r.detail = Text::from_str_truncated("gripper_arm.shaft hits sphere s1");
        })?;
        state.publish_with(|s| {
            s.tick = round;
            s.needle_holder = NeedleHolder::NeedleArm.tag();
            for a in &mut s.arms {
                a.operating_state = OperatingState::Enabled.tag();
            }
        })?;
        event.publish_with(|e| {
            e.kind = EventKind::Held.tag();
            e.arm = NO_ARM;
        })?;
        stats.publish_with(|s| {
            s.nominal_period_ns = 1_000_000;
        })?;
        cmd.publish_with(|c| c.kind = CommandKind::Hold.tag())?;
        hb.publish_with(|h| {
            h.role = Role::Planner.tag();
            h.pid = std::process::id();
        })?;
        round += 1;
        std::thread::sleep(std::time::Duration::from_millis(5));
    }
    Ok(())
}
