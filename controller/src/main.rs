//! The `controller` binary: subcommands of the controller (see [`cli`]).

mod cli;

use clap::Parser;

fn main() -> anyhow::Result<()> {
    let args = cli::Cli::parse();
    args.command.run()
}
