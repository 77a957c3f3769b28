//! Command-line interface: one subcommand per file.

pub mod command;
pub mod otg_eval;
pub mod run;
pub mod status;

use clap::{Parser, Subcommand};

/// The controller of the da Vinci motion stack.
#[derive(Debug, Parser)]
#[command(name = "controller", version, about)]
pub struct Cli {
    /// The subcommand.
    #[command(subcommand)]
    pub command: Subcommands,
}

/// Subcommands.
#[derive(Debug, Subcommand)]
pub enum Subcommands {
    /// Run the controller daemon (the 1 kHz loop with the kinematic plant).
    Run(Box<run::Args>),
    /// Send an operator command to a running controller and wait for its acknowledgement.
    Command(command::Args),
    /// Show a running controller's state and loop statistics.
    Status(status::Args),
    /// Evaluate the trajectory generator on JSON-lines cases from stdin.
    OtgEval(otg_eval::Args),
}

impl Subcommands {
    /// Runs the subcommand.
    pub fn run(self) -> anyhow::Result<i32> {
        match self {
            Subcommands::Run(a) => Ok(run::run(&a)),
            Subcommands::Command(a) => command::run(&a),
            Subcommands::Status(a) => status::run(&a),
            Subcommands::OtgEval(a) => otg_eval::run(&a).map(|()| 0),
        }
    }
}
