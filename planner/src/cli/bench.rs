//! `planner bench --problem FILE.json [--planner NAME] [--time-limit S] [--check-budget N] [--seed N]`.
use std::path::PathBuf;

use anyhow::{Context, bail};
use clap::Args;
use planner::Algorithm;
use planner::bench::{BenchRun, run_problem};
use planner::bench_geometry::Problem;

/// Arguments of `planner bench`.
#[derive(Debug, Args)]
pub struct BenchArgs {
    /// The problem file (fixture schema).
    #[arg(long)]
    pub problem: PathBuf,
    /// default (RRT-Connect then informed RRT*), RRTConnect, RRTstar, InformedRRTstar.
    #[arg(long, default_value = "default")]
    pub planner: String,
    /// Wall-clock cap in seconds (default: the problem's time_limit).
    #[arg(long)]
    pub time_limit: Option<f64>,
    /// Validity-check budget (deterministic).
    #[arg(long)]
    pub check_budget: Option<u64>,
    /// Iteration budget (deterministic).
    #[arg(long)]
    pub iterations: Option<u64>,
    /// Seed (default: the problem's seed).
    #[arg(long)]
    pub seed: Option<u64>,
}

/// Run it.
pub fn run(a: &BenchArgs) -> anyhow::Result<()> {
    let Some(algorithm) = Algorithm::from_name(&a.planner) else {
        bail!(
            "unknown planner `{}` (default, RRTConnect, RRTstar, InformedRRTstar)",
            a.planner
        );
    };
    if let Some(t) = a.time_limit
        && !(t >= 0.0 && t.is_finite())
    {
        bail!("--time-limit must be a non-negative number of seconds, got {t}");
    }
    let problem = Problem::from_path(&a.problem)
        .with_context(|| format!("reading {}", a.problem.display()))?;
    let run = BenchRun {
        algorithm,
        time_limit: a.time_limit,
        check_budget: a.check_budget,
        iteration_budget: a.iterations,
        seed: a.seed,
    };
    let r = run_problem(&problem, &run)?;
    let st = &r.outcome.stats;
    eprintln!(
        "{}: solved={} cost={} checks={} time={:.4}s terminated_by={}",
        problem.name,
        r.outcome.solved(),
        r.outcome.cost.map_or("-".into(), |c| format!("{c:.4}")),
        st.validity_checks,
        st.planning_time,
        planner::options::terminated_name(st.terminated_by)
    );
    println!("{}", serde_json::to_string(&r.json)?);
    Ok(())
}
