//! The CLI conventions every binary of the stack keeps.
//!
//! - `--instance NAME` (or `DAVINCI_INSTANCE`) selects the stack.
//! - `--json` prints one JSON object, on the last line of stdout.
//! - `--log-format json` switches tracing output (on stderr) to JSON lines.
//! - A failure exits non-zero.

use clap::{Args, ValueEnum};

use crate::error::Result;
use crate::instance::{INSTANCE_ENV, Instance};

/// Tracing output formats.
#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum, Default)]
pub enum LogFormat {
    /// Human-readable lines.
    #[default]
    Text,
    /// One JSON object per line.
    Json,
}

/// The flags every binary shares; `#[command(flatten)]` them into a clap parser.
#[derive(Debug, Clone, Args)]
pub struct CommonArgs {
    /// The stack instance: every service name is prefixed with it.
    #[arg(long, global = true, env = INSTANCE_ENV)]
    pub instance: Option<String>,
    /// Print one JSON object, on the last line of stdout.
    #[arg(long, global = true)]
    pub json: bool,
    /// The format of log output on stderr.
    #[arg(long, global = true, value_enum, default_value_t = LogFormat::Text)]
    pub log_format: LogFormat,
}

impl CommonArgs {
    /// The validated instance.
    pub fn instance(&self) -> Result<Instance> {
        Instance::resolve(self.instance.as_deref())
    }

    /// Installs the tracing subscriber on stderr; `RUST_LOG` filters (default `info`).
    pub fn init_tracing(&self) {
        let filter = tracing_subscriber::EnvFilter::try_from_default_env()
            .unwrap_or_else(|_| tracing_subscriber::EnvFilter::new("info"));
        let builder = tracing_subscriber::fmt()
            .with_env_filter(filter)
            .with_writer(std::io::stderr);
        // A second init (tests calling main twice) is harmless; ignore it.
        let _ = match self.log_format {
            LogFormat::Text => builder.try_init(),
            LogFormat::Json => builder.json().try_init(),
        };
    }
}

/// Prints `value` as one compact JSON line on stdout; call it last.
pub fn print_json(value: &serde_json::Value) {
    println!("{value}");
}
