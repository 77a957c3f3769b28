//! The `controller` binary: subcommands of the controller (see [`cli`]).

mod cli;

use clap::Parser;

fn main() -> anyhow::Result<()> {
    let args = cli::Cli::parse();
    let code = args.command.run()?;
    std::process::exit(code)
}
