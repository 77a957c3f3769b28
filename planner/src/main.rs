//! `planner`: the planner's command line (`run`, `request`, `bench`, `bench-suite`).
use clap::{Parser, Subcommand};

mod cli;

#[derive(Debug, Parser)]
#[command(
    name = "planner",
    version,
    about = "RRT* joint-space planner of the da Vinci motion stack"
)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Debug, Subcommand)]
enum Command {
    /// Plan one fixture problem and print the result JSON on the last line.
    Bench(cli::bench::BenchArgs),
    /// Run the whole fixture suite and print a table beside OMPL's numbers.
    BenchSuite(cli::bench_suite::SuiteArgs),
    /// The planner daemon: plans requests and sends paths to the controller.
    Run(cli::run::RunArgs),
    /// Ask the running planner for a task and wait for its execution.
    Request(cli::request::RequestArgs),
}

fn main() -> anyhow::Result<()> {
    let cli = Cli::parse();
    match cli.command {
        Command::Bench(a) => cli::bench::run(&a),
        Command::BenchSuite(a) => cli::bench_suite::run(&a),
        Command::Run(a) => cli::run::run(&a),
        Command::Request(a) => {
            let code = cli::request::run(&a)?;
            std::process::exit(code)
        }
    }
}
