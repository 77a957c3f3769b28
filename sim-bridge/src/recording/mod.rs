//! Recordings of a running stack as MCAP files: JSON messages with a JSON Schema per
//! channel, which Foxglove and the ROS 2 tools open without plugins.
//!
//! # The file
//! - One channel per recorded service, named after the service without the instance prefix:
//!   `/controller/state` ([`ArmState`]), `/controller/event` ([`Event`]), `/planner/path`
//!   ([`Path`]) and `/controller/loop_stats` ([`LoopStats`]). Message encoding `json`,
//!   schema encoding `jsonschema`, schema name the wire type name (`davinci.ArmState.v1`).
//! - Log time and publish time are the message header's `stamp_ns` (`CLOCK_MONOTONIC`, the
//!   clock every process of a stack shares); the MCAP sequence is the header's `seq`
//!   (low 32 bits).
//! - A metadata record `davinci.recording` carries the recorded instance and what the
//!   recorder was told (`--meta key=value`: seeds, setup, scenario), so that a replay and a
//!   re-simulation know what they are replaying.
//! - Chunks are uncompressed (no C compression libraries in the build); the file is still
//!   indexed and carries a summary.
//!
//! The JSON encoding is lossless ([`codec`]): decoding a recorded message gives back the
//! bytes that were on the wire, so [`Recording::read`] followed by a raw publish reproduces
//! the original stream.

pub mod codec;

use std::collections::BTreeMap;
use std::io::BufWriter;
use std::path::Path as FsPath;

use serde_json::Value;
use shm_types::{ArmState, Event, Header, LoopStats, Message, Path};

use crate::error::{Error, Result};

/// The name of the metadata record that describes a recording.
pub const METADATA_NAME: &str = "davinci.recording";
/// The metadata key of the recorded instance.
pub const META_INSTANCE: &str = "instance";

/// The recorded services.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub enum Channel {
    /// `controller/state`.
    ArmState,
    /// `controller/event`.
    Event,
    /// `planner/path`.
    Path,
    /// `controller/loop_stats`.
    LoopStats,
}

impl Channel {
    /// Every channel, in channel-id order.
    pub const ALL: [Channel; 4] = [
        Channel::ArmState,
        Channel::Event,
        Channel::Path,
        Channel::LoopStats,
    ];

    /// The service name below the instance prefix.
    pub const fn service(self) -> &'static str {
        match self {
            Channel::ArmState => ArmState::SERVICE,
            Channel::Event => Event::SERVICE,
            Channel::Path => Path::SERVICE,
            Channel::LoopStats => LoopStats::SERVICE,
        }
    }

    /// The MCAP topic: `/` and the service name.
    pub fn topic(self) -> String {
        format!("/{}", self.service())
    }

    /// The schema name: the versioned wire type name.
    pub const fn schema_name(self) -> &'static str {
        match self {
            Channel::ArmState => "davinci.ArmState.v1",
            Channel::Event => "davinci.Event.v1",
            Channel::Path => "davinci.Path.v2",
            Channel::LoopStats => "davinci.LoopStats.v1",
        }
    }

    /// A short file-friendly name (`arm_state`, `event`, `path`, `loop_stats`).
    pub const fn short(self) -> &'static str {
        match self {
            Channel::ArmState => "arm_state",
            Channel::Event => "event",
            Channel::Path => "path",
            Channel::LoopStats => "loop_stats",
        }
    }

    /// The JSON Schema of the channel's messages.
    pub fn schema(self) -> Value {
        match self {
            Channel::ArmState => codec::arm_state_schema(),
            Channel::Event => codec::event_schema(),
            Channel::Path => codec::path_schema(),
            Channel::LoopStats => codec::loop_stats_schema(),
        }
    }

    fn from_topic(topic: &str) -> Option<Channel> {
        Channel::ALL.into_iter().find(|c| c.topic() == topic)
    }

    const fn index(self) -> usize {
        self as usize
    }
}

/// One recorded message, decoded.
// `ArmState` (656 B) is nearly every message of a recording: kept inline rather than boxed,
// so the 1 kHz stream costs no allocation per message; only the rare 21 kB `Path` is boxed.
#[allow(clippy::large_enum_variant)]
#[derive(Debug, Clone)]
pub enum Recorded {
    /// A controller state.
    ArmState(ArmState),
    /// A controller event.
    Event(Event),
    /// A planned path (boxed: 21 kB).
    Path(Box<Path>),
    /// Loop statistics.
    LoopStats(LoopStats),
}

impl Recorded {
    /// Its channel.
    pub fn channel(&self) -> Channel {
        match self {
            Recorded::ArmState(_) => Channel::ArmState,
            Recorded::Event(_) => Channel::Event,
            Recorded::Path(_) => Channel::Path,
            Recorded::LoopStats(_) => Channel::LoopStats,
        }
    }

    /// The message header.
    pub fn header(&self) -> &Header {
        match self {
            Recorded::ArmState(m) => &m.header,
            Recorded::Event(m) => &m.header,
            Recorded::Path(m) => &m.header,
            Recorded::LoopStats(m) => &m.header,
        }
    }

    /// The lossless JSON encoding.
    pub fn to_json(&self) -> Value {
        match self {
            Recorded::ArmState(m) => codec::arm_state_json(m),
            Recorded::Event(m) => codec::event_json(m),
            Recorded::Path(m) => codec::path_json(m),
            Recorded::LoopStats(m) => codec::loop_stats_json(m),
        }
    }

    /// Decodes a channel's JSON.
    pub fn from_json(channel: Channel, v: &Value) -> Result<Recorded> {
        Ok(match channel {
            Channel::ArmState => Recorded::ArmState(codec::arm_state_from(v)?),
            Channel::Event => Recorded::Event(codec::event_from(v)?),
            Channel::Path => Recorded::Path(codec::path_from(v)?),
            Channel::LoopStats => Recorded::LoopStats(codec::loop_stats_from(v)?),
        })
    }
}

fn io_err(path: &FsPath, e: impl core::fmt::Display) -> Error {
    Error::Recording {
        path: path.display().to_string(),
        message: e.to_string(),
    }
}

/// Messages written per channel, in [`Channel::ALL`] order.
pub type Counts = [u64; 4];

/// Writes a recording.
pub struct RecordingWriter {
    out: mcap::Writer<BufWriter<std::fs::File>>,
    path: std::path::PathBuf,
    channel_ids: [u16; 4],
    counts: Counts,
}

impl core::fmt::Debug for RecordingWriter {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        // mcap's writer has no Debug.
        f.debug_struct("RecordingWriter")
            .field("path", &self.path)
            .field("counts", &self.counts)
            .finish_non_exhaustive()
    }
}

impl RecordingWriter {
    /// Creates `path`, writes the schemas, the channels and the metadata record.
    pub fn create(path: &FsPath, metadata: &BTreeMap<String, String>) -> Result<Self> {
        let file = std::fs::File::create(path).map_err(|e| io_err(path, e))?;
        let mut out = mcap::WriteOptions::new()
            .compression(None)
            .profile("")
            .create(BufWriter::new(file))
            .map_err(|e| io_err(path, e))?;
        let mut channel_ids = [0u16; 4];
        for c in Channel::ALL {
            let schema = serde_json::to_vec(&c.schema()).map_err(|e| io_err(path, e))?;
            let sid = out
                .add_schema(c.schema_name(), "jsonschema", &schema)
                .map_err(|e| io_err(path, e))?;
            channel_ids[c.index()] = out
                .add_channel(sid, &c.topic(), "json", &BTreeMap::new())
                .map_err(|e| io_err(path, e))?;
        }
        out.write_metadata(&mcap::records::Metadata {
            name: METADATA_NAME.to_owned(),
            metadata: metadata.clone(),
        })
        .map_err(|e| io_err(path, e))?;
        Ok(Self {
            out,
            path: path.to_owned(),
            channel_ids,
            counts: [0; 4],
        })
    }

    /// Appends one message; log and publish time are its header stamp.
    pub fn write(&mut self, msg: &Recorded) -> Result<()> {
        let c = msg.channel();
        let h = msg.header();
        let data = serde_json::to_vec(&msg.to_json()).map_err(|e| io_err(&self.path, e))?;
        let header = mcap::records::MessageHeader {
            channel_id: self.channel_ids[c.index()],
            // The MCAP sequence is 32 bits: the low half of the wire seq.
            sequence: h.seq as u32,
            log_time: h.stamp_ns,
            publish_time: h.stamp_ns,
        };
        self.out
            .write_to_known_channel(&header, &data)
            .map_err(|e| io_err(&self.path, e))?;
        self.counts[c.index()] += 1;
        Ok(())
    }

    /// Messages written so far per channel.
    pub fn counts(&self) -> Counts {
        self.counts
    }

    /// Writes the summary and the footer, and flushes the file.
    pub fn finish(mut self) -> Result<Counts> {
        self.out.finish().map_err(|e| io_err(&self.path, e))?;
        let counts = self.counts;
        let mut inner = self.out.into_inner();
        std::io::Write::flush(&mut inner).map_err(|e| io_err(&self.path, e))?;
        inner
            .get_ref()
            .sync_all()
            .map_err(|e| io_err(&self.path, e))?;
        Ok(counts)
    }
}

/// One message of a recording, with its MCAP times.
#[derive(Debug, Clone)]
pub struct Entry {
    /// MCAP log time (the header stamp when recorded by us).
    pub log_time: u64,
    /// MCAP publish time.
    pub publish_time: u64,
    /// MCAP sequence.
    pub sequence: u32,
    /// The message.
    pub msg: Recorded,
}

/// A recording read back.
#[derive(Debug, Clone, Default)]
pub struct Recording {
    /// The `davinci.recording` metadata.
    pub metadata: BTreeMap<String, String>,
    /// Every message in file order.
    pub entries: Vec<Entry>,
}

impl Recording {
    /// Reads and decodes a whole recording; messages on other topics are skipped.
    pub fn read(path: &FsPath) -> Result<Recording> {
        let bytes = std::fs::read(path).map_err(|e| io_err(path, e))?;
        Self::from_bytes(&bytes).map_err(|e| match e {
            Error::Recording { path: p, message } => Error::Recording {
                path: path.display().to_string(),
                message: format!("{p}: {message}"),
            },
            other => other,
        })
    }

    /// Decodes a recording held in memory.
    pub fn from_bytes(bytes: &[u8]) -> Result<Recording> {
        let here = FsPath::new("<mcap>");
        let mut metadata = BTreeMap::new();
        for rec in mcap::read::LinearReader::new(bytes).map_err(|e| io_err(here, e))? {
            if let mcap::records::Record::Metadata(m) = rec.map_err(|e| io_err(here, e))?
                && m.name == METADATA_NAME
            {
                metadata = m.metadata;
            }
        }
        let mut entries = Vec::new();
        for m in mcap::MessageStream::new(bytes).map_err(|e| io_err(here, e))? {
            let m = m.map_err(|e| io_err(here, e))?;
            let Some(c) = Channel::from_topic(&m.channel.topic) else {
                continue;
            };
            let v: Value = serde_json::from_slice(&m.data).map_err(|e| {
                io_err(
                    here,
                    format!("{} message {}: {e}", m.channel.topic, m.sequence),
                )
            })?;
            entries.push(Entry {
                log_time: m.log_time,
                publish_time: m.publish_time,
                sequence: m.sequence,
                msg: Recorded::from_json(c, &v)?,
            });
        }
        Ok(Recording { metadata, entries })
    }

    /// The messages of one channel, in file order.
    pub fn channel(&self, c: Channel) -> impl Iterator<Item = &Entry> {
        self.entries.iter().filter(move |e| e.msg.channel() == c)
    }

    /// The controller states, in file order.
    pub fn arm_states(&self) -> impl Iterator<Item = &ArmState> {
        self.entries.iter().filter_map(|e| match &e.msg {
            Recorded::ArmState(m) => Some(m),
            _ => None,
        })
    }

    /// The events, in file order.
    pub fn events(&self) -> impl Iterator<Item = &Event> {
        self.entries.iter().filter_map(|e| match &e.msg {
            Recorded::Event(m) => Some(m),
            _ => None,
        })
    }

    /// The paths, in file order.
    pub fn paths(&self) -> impl Iterator<Item = &Path> {
        self.entries.iter().filter_map(|e| match &e.msg {
            Recorded::Path(m) => Some(&**m),
            _ => None,
        })
    }

    /// The entries in the canonical order: by log time, then channel, then sequence. A
    /// recorder polls its four subscribers in turn, so the file order of messages that
    /// arrive within one poll may differ between two recordings of one stream; this order
    /// does not.
    pub fn canonical(&self) -> Vec<&Entry> {
        let mut v: Vec<&Entry> = self.entries.iter().collect();
        v.sort_by_key(|e| (e.log_time, e.msg.channel(), e.msg.header().seq));
        v
    }

    /// The recorded instance, if the metadata names one.
    pub fn instance(&self) -> Option<&str> {
        self.metadata.get(META_INSTANCE).map(String::as_str)
    }
}
