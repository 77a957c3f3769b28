//! `sim-bridge`: offline queries of the world model (FK, IK, collision check) as JSON.
//!
//! Subcommands live in `src/cli/`, one file each: `fk`, `ik`, `check`, and for recordings
//! `record`, `replay`, `export`, `plot`, plus `urdf`.

mod cli;

use clap::Parser;

fn main() -> std::process::ExitCode {
    let args = cli::Cli::parse();
    let json = args.command.common().json;
    match cli::run(args) {
        // `urdf` without `--out` printed its XML already.
        Ok(serde_json::Value::Null) => std::process::ExitCode::SUCCESS,
        Ok(value) => {
            cli::print(&value, json);
            // A query that ran but failed (e.g. IK unreachable) says so in its exit code.
            if value.get("ok") == Some(&serde_json::Value::Bool(false)) {
                std::process::ExitCode::from(1)
            } else {
                std::process::ExitCode::SUCCESS
            }
        }
        Err(e) => {
            eprintln!("error: {e:#}");
            if json {
                println!(
                    "{}",
                    serde_json::json!({ "ok": false, "error": format!("{e:#}") })
                );
            }
            std::process::ExitCode::from(2)
        }
    }
}
