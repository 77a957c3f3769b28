//! Named pass/fail checks and the soak's verdict.

use serde_json::{Value, json};

/// One check of the soak.
#[derive(Debug, Clone)]
pub struct Check {
    /// Its name, stable for scripts (`limits`, `seq.event`, ...).
    pub name: String,
    /// Whether it passed.
    pub passed: bool,
    /// What was measured against what bound.
    pub detail: String,
}

/// The checks of one run.
#[derive(Debug, Clone, Default)]
pub struct Verdict {
    /// In the order they were added.
    pub checks: Vec<Check>,
}

impl Verdict {
    /// Adds a check.
    pub fn check(&mut self, name: &str, passed: bool, detail: impl Into<String>) {
        self.checks.push(Check {
            name: name.into(),
            passed,
            detail: detail.into(),
        });
    }

    /// True when every check passed (and there is at least one).
    pub fn passed(&self) -> bool {
        !self.checks.is_empty() && self.checks.iter().all(|c| c.passed)
    }

    /// The checks as a JSON array.
    pub fn to_json(&self) -> Value {
        Value::Array(
            self.checks
                .iter()
                .map(|c| json!({"name": c.name, "passed": c.passed, "detail": c.detail}))
                .collect(),
        )
    }

    /// A table for people.
    pub fn table(&self) -> String {
        let w = self.checks.iter().map(|c| c.name.len()).max().unwrap_or(0);
        self.checks
            .iter()
            .map(|c| {
                format!(
                    "  {:<w$}  {}  {}\n",
                    c.name,
                    if c.passed { "PASS" } else { "FAIL" },
                    c.detail
                )
            })
            .collect()
    }
}
