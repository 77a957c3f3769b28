//! `controller command`: sends an operator command to a running controller and waits for
//! its acknowledging event.

use std::time::Duration;

use controller::client::{Ack, CommandClient};
use shm_types::cli::CommonArgs;
use shm_types::{CommandKind, Transport, TransportOptions};

/// The commands, in CRTK/dVRK words.
#[derive(Debug, Clone, Copy, clap::ValueEnum)]
pub enum Kind {
    /// Enable the arms.
    Enable,
    /// Disable the arms (at rest).
    Disable,
    /// Brake along the path and hold.
    Hold,
    /// Continue a held path.
    Resume,
    /// Emergency stop.
    Estop,
    /// Clear a fault or e-stop (then `enable`).
    ClearFault,
    /// Kinematic plant only: place arms and needle at `--scenario`'s start.
    Reset,
}

impl From<Kind> for CommandKind {
    fn from(k: Kind) -> Self {
        match k {
            Kind::Enable => CommandKind::Enable,
            Kind::Disable => CommandKind::Disable,
            Kind::Hold => CommandKind::Hold,
            Kind::Resume => CommandKind::Resume,
            Kind::Estop => CommandKind::EStop,
            Kind::ClearFault => CommandKind::ClearFault,
            Kind::Reset => CommandKind::Reset,
        }
    }
}

/// Options of `controller command`.
#[derive(Debug, clap::Args)]
pub struct Args {
    #[command(flatten)]
    common: CommonArgs,
    /// The command.
    #[arg(value_enum)]
    kind: Kind,
    /// The scenario, for `reset`.
    #[arg(long, default_value = "")]
    scenario: String,
    /// Seconds to wait for the acknowledgement.
    #[arg(long, default_value_t = 5.0)]
    timeout: f64,
}

/// Runs the subcommand; returns the exit code (0 acknowledged, 1 refused or timed out).
pub fn run(a: &Args) -> anyhow::Result<i32> {
    a.common.init_tracing();
    if matches!(a.kind, Kind::Reset) && a.scenario.is_empty() {
        anyhow::bail!("reset needs --scenario");
    }
    if !(a.timeout.is_finite() && a.timeout > 0.0 && a.timeout <= 600.0) {
        anyhow::bail!("--timeout {} is outside (0, 600] s", a.timeout);
    }
    let t = Transport::open(
        &a.common.instance()?,
        &format!("controller_cmd_{}", std::process::id()),
        TransportOptions::default(),
    )?;
    let mut client = CommandClient::new(&t)?;
    // Let the new publisher connect to the controller's subscriber.
    std::thread::sleep(Duration::from_millis(20));
    let ack = client.send(
        a.kind.into(),
        &a.scenario,
        Duration::from_secs_f64(a.timeout),
    );
    let (ok, json) = match ack {
        Ok(Ack::Done(e)) => (
            true,
            serde_json::json!({"ok": true, "event": format!("{:?}", shm_types::EventKind::from_tag(shm_types::Field::new("kind"), e.kind).ok()), "detail": e.detail.display()}),
        ),
        Ok(Ack::Refused(e)) => (
            false,
            serde_json::json!({"ok": false, "refused": e.detail.display()}),
        ),
        Err(e) => (
            false,
            serde_json::json!({"ok": false, "error": e.to_string()}),
        ),
    };
    if a.common.json {
        shm_types::cli::print_json(&json);
    } else if ok {
        println!("{:?}: acknowledged", a.kind);
    } else {
        eprintln!("{:?}: {json}", a.kind);
    }
    Ok(if ok { 0 } else { 1 })
}
