//! Talking to a running controller: operator commands and their acknowledgements.
//!
//! A command is acknowledged by the `Event` whose `request_id` is the command's
//! `command_id`: the event of its effect ([`ack_kind`]) or `CommandRejected` with the
//! reason in its detail.

use std::time::{Duration, Instant};

use shm_types::{
    Command, CommandKind, Event, EventKind, Subscriber, Text, Transport, new_run_id, validate_event,
};

use crate::error::{ControllerError, Result};

/// The event that acknowledges a command once its effect is reached.
pub fn ack_kind(kind: CommandKind) -> EventKind {
    match kind {
        CommandKind::Enable => EventKind::Enabled,
        CommandKind::Disable => EventKind::Disabled,
        CommandKind::Hold => EventKind::Held,
        CommandKind::Resume => EventKind::Resumed,
        CommandKind::EStop => EventKind::EStop,
        CommandKind::ClearFault => EventKind::FaultCleared,
        CommandKind::Reset => EventKind::Reset,
    }
}

/// The outcome of a command.
#[derive(Debug, Clone)]
pub enum Ack {
    /// The controller did it.
    Done(Event),
    /// The controller refused it; the event's detail says why.
    Refused(Event),
}

/// A client that sends commands and waits for their acknowledgements.
#[derive(Debug)]
pub struct CommandClient {
    publisher: shm_types::Publisher<Command>,
    events: Subscriber<Event>,
    client_id: u64,
}

impl CommandClient {
    /// Opens the command publisher and an event subscriber on `t`.
    pub fn new(t: &Transport) -> Result<Self> {
        Ok(Self {
            publisher: t.publisher()?,
            events: t.subscriber(256)?,
            client_id: new_run_id(),
        })
    }

    /// Sends `kind` (with `scenario` for a reset) and waits up to `timeout` for its
    /// acknowledgement.
    pub fn send(&mut self, kind: CommandKind, scenario: &str, timeout: Duration) -> Result<Ack> {
        let command_id = new_run_id();
        // Drop stale events so that only answers to this command are read.
        while self.events.receive()?.is_some() {}
        let client_id = self.client_id;
        self.publisher.publish_with(|c| {
            c.command_id = command_id;
            c.client_id = client_id;
            c.kind = kind.tag();
            c.scenario = Text::from_str_truncated(scenario);
        })?;
        let want = ack_kind(kind);
        let deadline = Instant::now() + timeout;
        while Instant::now() < deadline {
            while let Some(e) = self.events.receive_copy()? {
                if e.request_id != command_id {
                    continue;
                }
                let Ok(v) = validate_event(&e) else { continue };
                if v.kind == want {
                    return Ok(Ack::Done(e));
                }
                if v.kind == EventKind::CommandRejected {
                    return Ok(Ack::Refused(e));
                }
            }
            std::thread::sleep(Duration::from_millis(1));
        }
        Err(ControllerError::Timeout {
            what: "command acknowledgement",
            after: timeout,
        })
    }
}
