//! `planner bench-suite`: every fixture problem, a table beside OMPL's numbers.
use std::path::PathBuf;

use anyhow::{Context, bail};
use clap::Args;
use planner::Algorithm;
use planner::bench::{BenchRun, parse_ompl, run_suite, suite_table};

/// Arguments of `planner bench-suite`.
#[derive(Debug, Args)]
pub struct SuiteArgs {
    /// Directory with suite.json and the problems.
    #[arg(long, default_value = "tests/fixtures/planning/problems")]
    pub dir: PathBuf,
    /// OMPL's reference results.
    #[arg(long, default_value = "tests/fixtures/planning/ompl-results.md")]
    pub ompl: PathBuf,
    /// Planner name (see `planner bench`).
    #[arg(long, default_value = "default")]
    pub planner: String,
    /// Wall-clock cap per run (s).
    #[arg(long, default_value_t = 1.0)]
    pub time_limit: f64,
    /// Runs per problem (seeds 0..runs).
    #[arg(long, default_value_t = 3)]
    pub runs: u64,
    /// Validity-check budget per run.
    #[arg(long)]
    pub check_budget: Option<u64>,
}

/// Run it.
pub fn run(a: &SuiteArgs) -> anyhow::Result<()> {
    let Some(algorithm) = Algorithm::from_name(&a.planner) else {
        bail!("unknown planner `{}`", a.planner);
    };
    let text = std::fs::read_to_string(&a.ompl)
        .with_context(|| format!("reading {}", a.ompl.display()))?;
    let ompl = parse_ompl(&text);
    let run = BenchRun {
        algorithm,
        time_limit: Some(a.time_limit),
        check_budget: a.check_budget,
        iteration_budget: None,
        seed: None,
    };
    let sums = run_suite(&a.dir, &run, a.runs)?;
    println!(
        "planner {} , time limit {} s, {} runs per problem\n",
        algorithm.name(),
        a.time_limit,
        a.runs
    );
    println!("{}", suite_table(&sums, &ompl));
    Ok(())
}
