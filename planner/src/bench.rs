//! `planner bench`: one fixture problem, result JSON in the schema's form; and the suite
//! table beside OMPL's reference numbers.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::time::Duration;

use serde_json::{Value, json};

use crate::bench_geometry::{BenchSpace, Problem};
use crate::error::PlannerError;
use crate::options::{Algorithm, Budget, PlanOutcome, PlannerOptions, terminated_name};
use crate::space::{Space, edge_valid, path_valid};

/// What to run on one problem.
#[derive(Debug, Clone, PartialEq)]
pub struct BenchRun {
    /// The search.
    pub algorithm: Algorithm,
    /// Wall-clock cap (s); `None` = the problem's `time_limit`, else 1 s.
    pub time_limit: Option<f64>,
    /// Validity-check budget.
    pub check_budget: Option<u64>,
    /// Iteration budget.
    pub iteration_budget: Option<u64>,
    /// Seed; `None` = the problem's seed, else 0.
    pub seed: Option<u64>,
}

impl Default for BenchRun {
    fn default() -> Self {
        BenchRun {
            algorithm: Algorithm::ConnectStar,
            time_limit: None,
            check_budget: None,
            iteration_budget: None,
            seed: None,
        }
    }
}

/// The measured result of one run, beside its JSON.
#[derive(Debug, Clone)]
pub struct BenchResult {
    /// The problem.
    pub problem: Problem,
    /// The planner's outcome.
    pub outcome: PlanOutcome,
    /// Independent re-check of the raw path (and the simplified one).
    pub path_valid: bool,
    /// The result JSON (schema form).
    pub json: Value,
}

fn round_path(p: &[Vec<f64>]) -> Value {
    json!(p)
}

/// Run one problem.
pub fn run_problem(problem: &Problem, run: &BenchRun) -> Result<BenchResult, PlannerError> {
    let space = BenchSpace::new(problem);
    let start = problem.start_state();
    let goal = problem.goal_state();
    let time_limit = run.time_limit.or(problem.time_limit).unwrap_or(1.0);
    let seed = run.seed.or(problem.seed).unwrap_or(0);
    let opts = PlannerOptions {
        algorithm: run.algorithm,
        budget: Budget {
            max_iterations: run.iteration_budget,
            max_checks: run.check_budget,
            time_limit: Some(Duration::from_secs_f64(time_limit.max(0.0))),
        },
        seed,
        simplify: true,
        ..PlannerOptions::default()
    };
    let out = crate::rrt::plan(&space, &start, &goal, &opts)?;
    let raw_ok = out.path.as_ref().is_some_and(|p| path_valid(&space, p));
    let simp_ok = out
        .simplified
        .as_ref()
        .is_none_or(|s| path_valid(&space, &s.path));
    let path_ok = out.path.is_some() && raw_ok && simp_ok;
    let st = &out.stats;
    let simplified = out.simplified.as_ref().map(|s| {
        json!({"cost": s.cost, "num_waypoints": s.path.len(), "path": round_path(&s.path), "time": s.time, "validity_checks": s.checks})
    });
    let status = if out.solved() {
        "Exact solution"
    } else if out
        .failure
        .as_ref()
        .is_some_and(|f| matches!(f, crate::options::Failure::NoSolution { .. }))
    {
        "Timeout"
    } else {
        "Invalid start or goal"
    };
    let json = json!({
        "problem": problem.name,
        "category": problem.category,
        "planner": run.algorithm.name(),
        "seed": seed,
        "time_limit": time_limit,
        "implementation": "planner (Rust)",
        "status": status,
        "solved": out.solved(),
        "approximate": false,
        "terminated_by": terminated_name(st.terminated_by),
        "time_to_first_solution": st.time_to_first_solution,
        "checks_to_first_solution": st.checks_to_first_solution,
        "planning_time": st.planning_time,
        "cost": out.cost,
        "cost_trace": st.cost_trace.iter().map(|c| json!([c.t, c.cost])).collect::<Vec<_>>(),
        "num_waypoints": out.path.as_ref().map_or(0, |p| p.len()),
        "path": out.path.as_ref().map(|p| round_path(p)),
        "path_valid": path_ok,
        "validity_checks": st.validity_checks,
        "checks_per_second": if st.planning_time > 0.0 { st.validity_checks as f64 / st.planning_time } else { 0.0 },
        "straight_line_valid": edge_valid(&space, &start, &goal),
        "iterations": st.iterations,
        "tree_size": st.tree_size,
        "failure_reason": out.failure.as_ref().map(|f| f.name()),
        "failure_detail": out.failure.as_ref().map(|f| f.describe()),
        "state_layout": problem.state_layout(),
        "planner_settings": {
            "range": opts.range.unwrap_or(0.0),
            "goal_bias": opts.goal_bias,
            "heuristic_bias": opts.heuristic_bias,
            "rewire_factor": opts.rewire_factor,
            "stall_iterations": opts.stall_iterations,
            "stall_tolerance": opts.stall_tolerance,
            "check_budget": run.check_budget,
            "iteration_budget": run.iteration_budget,
            "motion_resolution": space.resolution(),
        },
        "simplified": simplified,
    });
    Ok(BenchResult {
        problem: problem.clone(),
        outcome: out,
        path_valid: path_ok,
        json,
    })
}

// ------------------------------------------------------------------------------------------
// The suite table.
// ------------------------------------------------------------------------------------------

/// OMPL's per-category row at 1 s (from ompl-results.md).
#[derive(Debug, Clone, Default, PartialEq)]
pub struct OmplCategory {
    /// Success fraction.
    pub success: f64,
    /// Median time to first solution (s).
    pub ttfs: Option<f64>,
    /// Median checks to first solution.
    pub checks_first: Option<f64>,
    /// Checks per second.
    pub checks_per_s: Option<f64>,
}

/// OMPL's per-problem row at 1 s.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct OmplProblem {
    /// Successful runs / runs.
    pub success: f64,
    /// Median cost of successful runs.
    pub cost: Option<f64>,
    /// Straight-line distance.
    pub straight: f64,
}

/// OMPL's reference numbers, keyed by (category or problem, planner).
#[derive(Debug, Clone, Default)]
pub struct OmplReference {
    /// By category, 1 s rows.
    pub categories: BTreeMap<(String, String), OmplCategory>,
    /// By problem (1 s runs).
    pub problems: BTreeMap<(String, String), OmplProblem>,
}

fn num(s: &str) -> Option<f64> {
    let t = s.trim().trim_end_matches('%').replace(',', "");
    t.parse().ok()
}

/// Parse ompl-results.md (the markdown tables).
pub fn parse_ompl(text: &str) -> OmplReference {
    let mut r = OmplReference::default();
    let mut section = "";
    for line in text.lines() {
        if line.starts_with("## ") {
            section = if line.contains("By category") {
                "cat"
            } else if line.contains("Per problem") {
                "prob"
            } else {
                ""
            };
            continue;
        }
        if !line.starts_with('|') || line.starts_with("|---") {
            continue;
        }
        let c: Vec<&str> = line.trim_matches('|').split('|').map(str::trim).collect();
        match section {
            "cat" if c.len() >= 10 && c[2] == "1.0" => {
                r.categories.insert(
                    (c[0].to_string(), c[1].to_string()),
                    OmplCategory {
                        success: num(c[4]).unwrap_or(0.0) / 100.0,
                        ttfs: num(c[5]),
                        checks_first: num(c[6]),
                        checks_per_s: num(c[9]),
                    },
                );
            }
            "prob" if c.len() >= 7 && c[0] != "problem" => {
                let succ = c[3]
                    .split('/')
                    .map(|x| x.trim().parse::<f64>().unwrap_or(0.0))
                    .collect::<Vec<_>>();
                let success = if succ.len() == 2 && succ[1] > 0.0 {
                    succ[0] / succ[1]
                } else {
                    0.0
                };
                r.problems.insert(
                    (c[0].to_string(), c[2].to_string()),
                    OmplProblem {
                        success,
                        cost: num(c[5]),
                        straight: num(c[6]).unwrap_or(0.0),
                    },
                );
            }
            _ => {}
        }
    }
    r
}

/// Median of the finite values (`None` if empty).
pub fn median(v: &[f64]) -> Option<f64> {
    let mut s: Vec<f64> = v.iter().copied().filter(|x| x.is_finite()).collect();
    if s.is_empty() {
        return None;
    }
    s.sort_by(f64::total_cmp);
    let n = s.len();
    Some(if n % 2 == 1 {
        s[n / 2]
    } else {
        0.5 * (s[n / 2 - 1] + s[n / 2])
    })
}

/// One problem's runs, summarized.
#[derive(Debug, Clone, PartialEq)]
pub struct ProblemSummary {
    /// Name.
    pub name: String,
    /// Category.
    pub category: String,
    /// Runs.
    pub runs: usize,
    /// Solved runs.
    pub solved: usize,
    /// Median raw cost of solved runs.
    pub cost: Option<f64>,
    /// Median simplified cost.
    pub simplified_cost: Option<f64>,
    /// Median time to first solution (s).
    pub ttfs: Option<f64>,
    /// Median checks to first solution.
    pub checks_first: Option<f64>,
    /// Median planning time (s).
    pub planning_time: Option<f64>,
    /// Median checks per second.
    pub checks_per_s: Option<f64>,
    /// Runs whose path failed the independent re-check.
    pub invalid_paths: usize,
    /// Per-run values for category medians.
    pub ttfs_all: Vec<f64>,
    /// Per-run checks to first solution.
    pub checks_first_all: Vec<f64>,
    /// Per-run checks/s.
    pub cps_all: Vec<f64>,
    /// Max time to first solution over runs (s).
    pub ttfs_max: Option<f64>,
}

/// Run every problem of `dir` (its `suite.json` order) `runs` times with seeds `0..runs`.
pub fn run_suite(
    dir: &Path,
    run: &BenchRun,
    runs: u64,
) -> Result<Vec<ProblemSummary>, PlannerError> {
    let suite_path = dir.join("suite.json");
    let text = std::fs::read_to_string(&suite_path).map_err(|e| PlannerError::Problem {
        path: suite_path.display().to_string(),
        reason: e.to_string(),
    })?;
    let suite: Value = serde_json::from_str(&text).map_err(|e| PlannerError::Problem {
        path: suite_path.display().to_string(),
        reason: e.to_string(),
    })?;
    let entries = suite["problems"].as_array().cloned().unwrap_or_default();
    let mut out = Vec::new();
    for e in entries {
        let file: PathBuf = dir.join(e["file"].as_str().unwrap_or_default());
        let problem = Problem::from_path(&file)?;
        let category = e["category"].as_str().unwrap_or("?").to_string();
        let mut s = ProblemSummary {
            name: problem.name.clone(),
            category,
            runs: 0,
            solved: 0,
            cost: None,
            simplified_cost: None,
            ttfs: None,
            checks_first: None,
            planning_time: None,
            checks_per_s: None,
            invalid_paths: 0,
            ttfs_all: Vec::new(),
            checks_first_all: Vec::new(),
            cps_all: Vec::new(),
            ttfs_max: None,
        };
        let (mut costs, mut scosts, mut times) = (Vec::new(), Vec::new(), Vec::new());
        for seed in 0..runs {
            let r = run_problem(
                &problem,
                &BenchRun {
                    seed: Some(seed),
                    ..run.clone()
                },
            )?;
            s.runs += 1;
            let st = &r.outcome.stats;
            times.push(st.planning_time);
            if st.planning_time > 0.0 {
                s.cps_all.push(st.validity_checks as f64 / st.planning_time);
            }
            if r.outcome.solved() {
                s.solved += 1;
                if !r.path_valid {
                    s.invalid_paths += 1;
                }
                costs.push(r.outcome.cost.unwrap_or(f64::NAN));
                scosts.push(r.outcome.simplified.as_ref().map_or(f64::NAN, |x| x.cost));
                s.ttfs_all
                    .push(st.time_to_first_solution.unwrap_or(f64::NAN));
                s.checks_first_all
                    .push(st.checks_to_first_solution.map_or(f64::NAN, |c| c as f64));
            }
        }
        s.cost = median(&costs);
        s.simplified_cost = median(&scosts);
        s.ttfs = median(&s.ttfs_all);
        s.ttfs_max = s
            .ttfs_all
            .iter()
            .copied()
            .fold(None, |m: Option<f64>, x| Some(m.map_or(x, |m| m.max(x))));
        s.checks_first = median(&s.checks_first_all);
        s.planning_time = median(&times);
        s.checks_per_s = median(&s.cps_all);
        out.push(s);
    }
    Ok(out)
}

fn f(v: Option<f64>, prec: usize) -> String {
    v.map_or("-".to_string(), |x| format!("{x:.prec$}"))
}

/// The suite table beside OMPL's numbers (markdown).
pub fn suite_table(sums: &[ProblemSummary], ompl: &OmplReference) -> String {
    let mut cats: Vec<String> = Vec::new();
    for s in sums {
        if !cats.contains(&s.category) {
            cats.push(s.category.clone());
        }
    }
    let planners = [
        "RRTConnect",
        "RRTstar",
        "InformedRRTstar",
        "BITstar",
        "AORRTC",
    ];
    let mut t = String::new();
    t.push_str("## By category (ours at 1 s; OMPL 2.0.1 at 1 s)\n\n");
    t.push_str("| category | success | best OMPL success | checks to 1st med | OMPL RRTConnect checks to 1st | cost / InfRRT* med | simplified / InfRRT* med | TTFS med ms | OMPL RRTConnect TTFS ms | max TTFS ms | checks/s med | OMPL RRTConnect checks/s |\n");
    t.push_str("|---|---|---|---|---|---|---|---|---|---|---|---|\n");
    let mut all_ttfs = Vec::new();
    let mut all_cps = Vec::new();
    let mut invalid = 0;
    for c in &cats {
        let ps: Vec<&ProblemSummary> = sums.iter().filter(|s| &s.category == c).collect();
        let runs: usize = ps.iter().map(|s| s.runs).sum();
        let solved: usize = ps.iter().map(|s| s.solved).sum();
        invalid += ps.iter().map(|s| s.invalid_paths).sum::<usize>();
        let best_ompl = planners
            .iter()
            .filter_map(|p| {
                ompl.categories
                    .get(&(c.clone(), (*p).to_string()))
                    .map(|r| r.success)
            })
            .fold(0.0, f64::max);
        let checks: Vec<f64> = ps.iter().flat_map(|s| s.checks_first_all.clone()).collect();
        let ttfs: Vec<f64> = ps.iter().flat_map(|s| s.ttfs_all.clone()).collect();
        let cps: Vec<f64> = ps.iter().flat_map(|s| s.cps_all.clone()).collect();
        all_ttfs.extend_from_slice(&ttfs);
        all_cps.extend_from_slice(&cps);
        let ratio = |simplified: bool| {
            let v: Vec<f64> = ps
                .iter()
                .filter_map(|s| {
                    let o = ompl
                        .problems
                        .get(&(s.name.clone(), "InformedRRTstar".to_string()))?
                        .cost?;
                    let ours = if simplified {
                        s.simplified_cost?
                    } else {
                        s.cost?
                    };
                    Some(ours / o)
                })
                .collect();
            median(&v)
        };
        let rc = ompl.categories.get(&(c.clone(), "RRTConnect".to_string()));
        let max_ttfs = ttfs.iter().copied().fold(f64::NAN, f64::max);
        t.push_str(&format!(
            "| {c} | {:.0}% | {:.0}% | {} | {} | {} | {} | {} | {} | {} | {} | {} |\n",
            100.0 * solved as f64 / runs.max(1) as f64,
            100.0 * best_ompl,
            f(median(&checks), 0),
            f(rc.and_then(|r| r.checks_first), 0),
            f(ratio(false), 3),
            f(ratio(true), 3),
            f(median(&ttfs).map(|x| x * 1e3), 3),
            f(rc.and_then(|r| r.ttfs).map(|x| x * 1e3), 1),
            f(Some(max_ttfs * 1e3), 2),
            f(median(&cps), 0),
            f(rc.and_then(|r| r.checks_per_s), 0),
        ));
    }
    t.push_str(&format!(
        "\nOverall: TTFS median {} ms, checks/s median {}, paths failing the independent re-check: {invalid}\n",
        f(median(&all_ttfs).map(|x| x * 1e3), 3),
        f(median(&all_cps), 0)
    ));
    t.push_str("\n## Per problem\n\n| problem | solved | cost med | simplified med | OMPL InfRRT* cost | ratio | straight | TTFS med ms | checks to 1st med | OMPL RRTConnect TTFS ms |\n|---|---|---|---|---|---|---|---|---|---|\n");
    for s in sums {
        let inf = ompl
            .problems
            .get(&(s.name.clone(), "InformedRRTstar".to_string()));
        let rc = ompl
            .problems
            .get(&(s.name.clone(), "RRTConnect".to_string()));
        let _ = rc;
        let ratio = match (s.cost, inf.and_then(|o| o.cost)) {
            (Some(a), Some(b)) => Some(a / b),
            _ => None,
        };
        t.push_str(&format!(
            "| {} | {}/{} | {} | {} | {} | {} | {} | {} | {} | {} |\n",
            s.name,
            s.solved,
            s.runs,
            f(s.cost, 3),
            f(s.simplified_cost, 3),
            f(inf.and_then(|o| o.cost), 3),
            f(ratio, 3),
            f(inf.map(|o| o.straight), 3),
            f(s.ttfs.map(|x| x * 1e3), 3),
            f(s.checks_first, 0),
            "-",
        ));
    }
    t
}
