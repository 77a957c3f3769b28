//! `controller otg-eval`: run the generator on cases (fixtures/otg/cases.jsonl format) from
//! stdin and write one JSON result line per case to stdout.

use std::io::{BufRead, Write};
use std::time::Instant;

use anyhow::Context;
use controller::otg::eval::{Case, evaluate, replan, replan_cases};
use controller::otg::{Trajectory, calculate};

/// Options of `otg-eval`.
#[derive(Debug, clap::Args)]
pub struct Args {
    /// Run the re-plan-every-cycle loop (1 kHz) on re-plan cases built from the input
    /// instead: seeded selection of the rest_to_rest, moving_start, moving_target,
    /// static_joints and mixed_limits cases with 1, 5 and 10 joints.
    #[arg(long)]
    pub replan: bool,
    /// Seed of the re-plan case selection.
    #[arg(long, default_value_t = 4)]
    pub seed: u64,
    /// Number of re-plan cases.
    #[arg(long, default_value_t = 300)]
    pub count: usize,
    /// Also report each case's calculation time (µs, minimum over 5 repeats).
    #[arg(long)]
    pub time: bool,
}

/// Runs the subcommand.
pub fn run(args: &Args) -> anyhow::Result<()> {
    let stdin = std::io::stdin();
    let mut cases = Vec::new();
    for (i, line) in stdin.lock().lines().enumerate() {
        let line = line.context("reading stdin")?;
        if line.trim().is_empty() {
            continue;
        }
        let c: Case = serde_json::from_str(&line).with_context(|| format!("line {}", i + 1))?;
        cases.push(c);
    }
    let out = std::io::stdout();
    let mut out = std::io::BufWriter::new(out.lock());
    if args.replan {
        for c in replan_cases(&cases, args.seed, args.count) {
            let r = match c.input() {
                Ok(inp) => replan(c.id, &inp, 0.001),
                Err(e) => controller::otg::eval::ReplanResult {
                    id: c.id,
                    error: Some(e.to_string()),
                    ..Default::default()
                },
            };
            writeln!(out, "{}", serde_json::to_string(&r)?)?;
            // A long case takes seconds: show each result as it comes.
            out.flush()?;
        }
        return Ok(());
    }
    for c in &cases {
        let mut r = evaluate(c);
        if args.time
            && let Ok(inp) = c.input()
        {
            let mut traj = Trajectory::default();
            let mut best = f64::INFINITY;
            for _ in 0..5 {
                let t0 = Instant::now();
                let res = calculate(std::hint::black_box(&inp), &mut traj);
                let el = t0.elapsed().as_secs_f64() * 1e6;
                std::hint::black_box(&res);
                best = best.min(el);
            }
            r.calc_us = Some(best);
        }
        writeln!(out, "{}", serde_json::to_string(&r)?)?;
    }
    Ok(())
}
