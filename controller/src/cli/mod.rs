//! Command-line interface: one subcommand per file.

pub mod otg_eval;

use clap::{Parser, Subcommand};

/// The controller of the da Vinci motion stack.
#[derive(Debug, Parser)]
#[command(name = "controller", version, about)]
pub struct Cli {
    /// The subcommand.
    #[command(subcommand)]
    pub command: Command,
}

/// Subcommands.
#[derive(Debug, Subcommand)]
pub enum Command {
    /// Evaluate the trajectory generator on JSON-lines cases from stdin.
    OtgEval(otg_eval::Args),
}

impl Command {
    /// Runs the subcommand.
    pub fn run(self) -> anyhow::Result<()> {
        match self {
            Command::OtgEval(a) => otg_eval::run(&a),
        }
    }
}
