//! The path preparer: a non-real-time thread that receives `Path`s, runs the expensive
//! acceptance checks (validation, identity, continuity, the corridor collision check) and
//! times the program, then hands it to the loop, which only re-checks the state and starts.
//!
//! The loop never waits for it: the hand-over is a bounded channel of preallocated program
//! boxes, and the snapshot of the arms the checks need is sent by the loop on request.

use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};
use std::thread::JoinHandle;
use std::time::Duration;

use crossbeam_channel::{Receiver, Sender};
use shm_types::{Instance, Path, Text, Transport, TransportOptions};
use sim_bridge::collision::World;
use sim_bridge::description::JointLimits as ArmLimits;
use sim_bridge::needle::NeedlePlacement;
use sim_bridge::plant::Joints2;

use crate::accept::{AcceptContext, Rejection, check_continuity, check_corridor, check_identity};
use crate::error::{ControllerError, Result};
use crate::executor::{Program, Timing};

/// What the checks need to know about the arms, sent by the loop on request.
#[derive(Debug, Clone, Copy)]
pub struct Snapshot {
    /// The setpoint of both arms.
    pub setpoint: Joints2,
    /// The needle in its holder's jaw.
    pub placement: NeedlePlacement,
    /// True when the arms are at rest and a path could start.
    pub at_rest: bool,
}

/// The preparer's verdict on one path.
#[derive(Debug)]
pub enum Prepared {
    /// Ready to start from `snapshot.setpoint`.
    Ready {
        /// The timed program.
        program: Box<Program>,
        /// The setpoint it was checked from.
        setpoint: Joints2,
    },
    /// Refused before reaching the loop.
    Rejected {
        /// The path.
        path_id: u64,
        /// Its request.
        request_id: u64,
        /// `Rejection::code`.
        code: u32,
        /// `Rejection::write_detail`.
        detail: Text<96>,
    },
}

/// The loop's end of the preparer.
#[derive(Debug)]
pub struct PreparerLink {
    /// Verdicts, in arrival order.
    pub verdicts: Receiver<Prepared>,
    /// Program boxes back to the preparer.
    pub spares: Sender<Box<Program>>,
    /// Snapshots to the preparer: the loop replaces the one waiting with a fresh one every
    /// tick, so the preparer never waits for the loop.
    pub snapshots: Sender<Snapshot>,
    /// The loop's handle to drop the stale snapshot before sending the fresh one.
    pub stale_snapshots: Receiver<Snapshot>,
    /// Stops the preparer.
    pub stop: Arc<AtomicBool>,
}

/// Everything the preparer thread owns.
#[derive(Debug)]
pub struct PreparerSetup {
    /// The instance.
    pub instance: Instance,
    /// The controller's run id.
    pub run_id: u64,
    /// Identity and limits.
    pub ctx: AcceptContext,
    /// The world of each scenario of the setup, by name.
    pub worlds: Vec<(String, World)>,
    /// Per-arm limits, for timing.
    pub limits: [ArmLimits; 2],
}

/// Boxes in circulation: one executing, one prepared, one being filled.
const POOL: usize = 3;

/// Starts the preparer; returns the loop's link and the thread.
pub fn spawn(setup: PreparerSetup) -> Result<(PreparerLink, JoinHandle<Result<()>>)> {
    let (verdict_tx, verdict_rx) = crossbeam_channel::bounded(POOL + 2);
    let (spare_tx, spare_rx) = crossbeam_channel::bounded::<Box<Program>>(POOL + 1);
    let (snap_tx, snap_rx) = crossbeam_channel::bounded(1);
    let stop = Arc::new(AtomicBool::new(false));
    let empty: Path = shm_types::zeroed();
    for _ in 0..POOL {
        let p = Program::blank(&empty);
        spare_tx
            .try_send(p)
            .map_err(|_| ControllerError::Thread("preparer pool"))?;
    }
    let link = PreparerLink {
        verdicts: verdict_rx,
        spares: spare_tx,
        snapshots: snap_tx,
        stale_snapshots: snap_rx.clone(),
        stop: stop.clone(),
    };
    let (ready_tx, ready_rx) = crossbeam_channel::bounded::<()>(1);
    let handle = std::thread::Builder::new()
        .name("preparer".into())
        .spawn(move || run(setup, verdict_tx, spare_rx, snap_rx, stop, ready_tx))
        .map_err(|source| ControllerError::Io {
            context: "spawning the preparer",
            source,
        })?;
    // The loop starts publishing its state only once the path subscriber exists, so that a
    // planner that sees the state finds its path received.
    if ready_rx.recv_timeout(Duration::from_secs(5)).is_err() {
        return match handle.join() {
            Ok(Err(e)) => Err(e),
            _ => Err(ControllerError::Thread("preparer")),
        };
    }
    Ok((link, handle))
}

fn run(
    setup: PreparerSetup,
    verdicts: Sender<Prepared>,
    spares: Receiver<Box<Program>>,
    snapshots: Receiver<Snapshot>,
    stop: Arc<AtomicBool>,
    ready: Sender<()>,
) -> Result<()> {
    let t = Transport::open(
        &setup.instance,
        "controller_preparer",
        TransportOptions {
            run_id: Some(setup.run_id),
            ..Default::default()
        },
    )?;
    let paths = t.subscriber::<Path>(4)?;
    let _ = ready.send(());
    let mut path: Box<Path> = Box::new(shm_types::zeroed());
    while !stop.load(Ordering::Relaxed) {
        let Some(sample) = paths.receive()? else {
            std::thread::sleep(Duration::from_micros(200));
            continue;
        };
        // Copy out of shared memory first, so that the checks and the execution see the
        // same bytes whatever the publisher does afterwards.
        *path = *sample.payload();
        drop(sample);
        let verdict = prepare(&setup, &path, &spares, &snapshots, &stop);
        let msg = match verdict {
            Ok((program, setpoint)) => Prepared::Ready { program, setpoint },
            Err(r) => {
                let mut detail = Text::default();
                r.write_detail(&mut detail);
                tracing::warn!(
                    path_id = path.path_id,
                    reason = r.name(),
                    detail = detail.display(),
                    "path rejected"
                );
                Prepared::Rejected {
                    path_id: path.path_id,
                    request_id: path.request_id,
                    code: r.code(),
                    detail,
                }
            }
        };
        if verdicts.send(msg).is_err() {
            break;
        }
    }
    Ok(())
}

fn prepare(
    setup: &PreparerSetup,
    path: &Path,
    spares: &Receiver<Box<Program>>,
    snapshots: &Receiver<Snapshot>,
    stop: &AtomicBool,
) -> core::result::Result<(Box<Program>, Joints2), Rejection> {
    let vp = check_identity(path, &setup.ctx)?;
    // The latest snapshot (at most one tick old). The loop re-checks at the start that the
    // arms are still where this one says.
    let snap = loop {
        match snapshots.recv_timeout(Duration::from_millis(50)) {
            Ok(s) => break s,
            Err(_) if stop.load(Ordering::Relaxed) => return Err(Rejection::Pending),
            Err(_) => {}
        }
    };
    if !snap.at_rest {
        return Err(Rejection::Busy(crate::machine::Refusal::State {
            what: "path",
            state: shm_types::OperatingState::Busy,
            hint: "the arms move: hold first (preemption)",
        }));
    }
    check_continuity(&vp, &snap.setpoint)?;
    let scenario = vp.scenario();
    let Some((_, world)) = setup.worlds.iter().find(|(n, _)| n == scenario) else {
        return Err(Rejection::Invalid(shm_types::ShmError::Invalid {
            field: shm_types::Field::new("scenario"),
            reason: "names no scenario of this setup",
        }));
    };
    let clearance = check_corridor(&vp, world, &snap.setpoint, snap.placement)?;
    let timing = Timing {
        deviation: clearance.deviation,
        ..Timing::uniform(setup.limits, world.robot.setup.corridor.joint_weights, 0.0)
    };
    let mut program = spares
        .recv_timeout(Duration::from_secs(1))
        .map_err(|_| Rejection::Pending)?;
    if let Err((step, e)) = program.fill(path, &vp, &timing, &snap.setpoint) {
        return Err(Rejection::Trajectory {
            step,
            reason: e.to_string(),
        });
    }
    Ok((program, snap.setpoint))
}
