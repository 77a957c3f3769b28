//! `sim-bridge export FILE --csv DIR`: one CSV per channel for spreadsheets.
//!
//! # Behavior
//! Every message is flattened from its JSON encoding into dotted columns
//! (`arms.1.setpoint_p.3` is the gripper arm's insertion setpoint), plus `log_time_ns`
//! first. Columns are the union over the channel's messages in first-seen order, so paths
//! with fewer waypoints leave the extra cells empty. Files: `arm_state.csv`, `event.csv`,
//! `path.csv`, `loop_stats.csv` (a channel without messages gets only the `log_time_ns`
//! header).
use std::collections::HashMap;
use std::io::Write;
use std::path::PathBuf;

use anyhow::{Context, Result};
use clap::Args;
use serde_json::{Value, json};
use sim_bridge::recording::{Channel, Recording};

use super::Common;

/// Arguments of `export`.
#[derive(Debug, Args)]
pub struct ExportArgs {
    /// Shared flags.
    #[command(flatten)]
    pub common: Common,
    /// The MCAP recording.
    #[arg(value_name = "FILE")]
    pub file: PathBuf,
    /// The directory for the CSV files.
    #[arg(long, value_name = "DIR")]
    pub csv: PathBuf,
}

/// Flattens `v` into `(dotted key, cell)` pairs.
pub fn flatten(prefix: &str, v: &Value, out: &mut Vec<(String, String)>) {
    let key = |k: &str| {
        if prefix.is_empty() {
            k.to_owned()
        } else {
            format!("{prefix}.{k}")
        }
    };
    match v {
        Value::Object(o) => {
            for (k, x) in o {
                flatten(&key(k), x, out);
            }
        }
        // A text kept as raw bytes stays one cell.
        Value::Array(a) if a.iter().all(Value::is_u64) && prefix.ends_with("detail") => {
            out.push((prefix.to_owned(), v.to_string()));
        }
        Value::Array(a) => {
            for (i, x) in a.iter().enumerate() {
                flatten(&key(&i.to_string()), x, out);
            }
        }
        Value::String(s) => out.push((prefix.to_owned(), s.clone())),
        other => out.push((prefix.to_owned(), other.to_string())),
    }
}

/// One CSV cell, quoted when it needs to be.
pub fn cell(s: &str) -> String {
    if s.contains([',', '"', '\n', '\r']) {
        format!("\"{}\"", s.replace('"', "\"\""))
    } else {
        s.to_owned()
    }
}

/// Run `export`.
pub fn run(a: &ExportArgs) -> Result<Value> {
    let rec = Recording::read(&a.file)?;
    std::fs::create_dir_all(&a.csv).with_context(|| format!("creating {}", a.csv.display()))?;
    let mut files = serde_json::Map::new();
    for c in Channel::ALL {
        let mut columns: Vec<String> = vec!["log_time_ns".into()];
        let mut index: HashMap<String, usize> = HashMap::new();
        index.insert("log_time_ns".into(), 0);
        let mut rows: Vec<Vec<(usize, String)>> = Vec::new();
        for e in rec.channel(c) {
            let mut flat = vec![("log_time_ns".to_owned(), e.log_time.to_string())];
            flatten("", &e.msg.to_json(), &mut flat);
            let row = flat
                .into_iter()
                .map(|(k, v)| {
                    let n = columns.len();
                    let i = *index.entry(k.clone()).or_insert_with(|| {
                        columns.push(k);
                        n
                    });
                    (i, v)
                })
                .collect();
            rows.push(row);
        }
        let path = a.csv.join(format!("{}.csv", c.short()));
        let f = std::fs::File::create(&path).with_context(|| format!("{}", path.display()))?;
        let mut w = std::io::BufWriter::new(f);
        let header: Vec<String> = columns.iter().map(|k| cell(k)).collect();
        writeln!(w, "{}", header.join(","))?;
        for row in &rows {
            let mut cells = vec![String::new(); columns.len()];
            for (i, v) in row {
                cells[*i] = cell(v);
            }
            writeln!(w, "{}", cells.join(","))?;
        }
        w.flush()?;
        files.insert(
            c.short().into(),
            json!({ "file": path.display().to_string(), "rows": rows.len(), "columns": columns.len() }),
        );
    }
    Ok(json!({ "ok": true, "file": a.file.display().to_string(), "csv": files }))
}
