//! The planner daemon's configuration: an optional TOML file, validated, that command-line
//! flags override.
//!
//! ```toml
//! scene = "my_scene.toml"      # default: the embedded default scene
//! setup = "canonical"          # default: the setup of the scene's default scenario
//! log_format = "text"          # or "json"
//! heartbeat_hz = 20
//! hold_timeout_ms = 3000       # preemption: how long to wait for the arms to hold
//! state_timeout_ms = 500       # how stale the controller's state may be
//!
//! [budget]                     # defaults for requests that leave a field 0
//! max_checks = 200000
//! wall_ms = 5000
//! stall_iterations = 2000
//!
//! [handoff]
//! fixed = false
//! ring = 6
//! ring_radius_m = 0.03
//! height_m = 0.02
//! escape_m = 0.02
//! retract_m = 0.04
//! ```
//! Unknown keys are refused, and every error names its key.

use std::path::{Path as FsPath, PathBuf};

use serde::Deserialize;
use shm_types::cli::LogFormat;

use crate::error::PlannerError;
use crate::handoff::HandoffConfig;

/// Default planning budgets for requests that leave a field at 0.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct BudgetDefaults {
    /// Validity checks per leg.
    pub max_checks: u64,
    /// Wall-clock cap of a whole request (ms).
    pub wall_ms: u32,
    /// The RRT* stall rule (iterations without improvement).
    pub stall_iterations: u64,
}

impl Default for BudgetDefaults {
    fn default() -> Self {
        // 200 000 checks solve every shipped scenario's legs (issue #5's suite needs < 4 000
        // to a first solution); the stall rule ends RRT* improvement after 2 000 idle
        // iterations, so a leg costs about 0.3 s at most and the request stays interactive.
        Self {
            max_checks: 200_000,
            wall_ms: 10_000,
            stall_iterations: 2_000,
        }
    }
}

/// The daemon's settings.
#[derive(Debug, Clone, PartialEq)]
pub struct PlannerConfig {
    /// The scene file (`None`: the embedded default scene).
    pub scene: Option<PathBuf>,
    /// The setup (`None`: the default scenario's).
    pub setup: Option<String>,
    /// Log format.
    pub log_format: LogFormat,
    /// Heartbeat rate.
    pub heartbeat_hz: u32,
    /// Preemption: wait this long for the arms to come to rest after `hold`.
    pub hold_timeout_ms: u64,
    /// The controller's state older than this counts as unavailable.
    pub state_timeout_ms: u64,
    /// Budget defaults.
    pub budget: BudgetDefaults,
    /// Handoff settings.
    pub handoff: HandoffConfig,
}

impl Default for PlannerConfig {
    fn default() -> Self {
        Self {
            scene: None,
            setup: None,
            log_format: LogFormat::Text,
            heartbeat_hz: shm_types::msg::heartbeat::HEARTBEAT_HZ,
            hold_timeout_ms: 3_000,
            state_timeout_ms: 500,
            budget: BudgetDefaults::default(),
            handoff: HandoffConfig::default(),
        }
    }
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct FileBudget {
    max_checks: Option<u64>,
    wall_ms: Option<u32>,
    stall_iterations: Option<u64>,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct FileHandoff {
    fixed: Option<bool>,
    ring: Option<usize>,
    ring_radius_m: Option<f64>,
    height_m: Option<f64>,
    escape_m: Option<f64>,
    retract_m: Option<f64>,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct FileConfig {
    scene: Option<PathBuf>,
    setup: Option<String>,
    log_format: Option<String>,
    heartbeat_hz: Option<u32>,
    hold_timeout_ms: Option<u64>,
    state_timeout_ms: Option<u64>,
    budget: Option<FileBudget>,
    handoff: Option<FileHandoff>,
}

fn bad(key: &str, reason: impl Into<String>) -> PlannerError {
    PlannerError::Config {
        key: key.to_owned(),
        reason: reason.into(),
    }
}

impl PlannerConfig {
    /// Parses and validates a config file's text. A relative `scene` is resolved against
    /// `base_dir` (the config file's directory).
    pub fn from_toml_str(src: &str, base_dir: Option<&FsPath>) -> Result<Self, PlannerError> {
        let f: FileConfig = toml::from_str(src).map_err(|e| bad("(file)", e.to_string()))?;
        let mut c = PlannerConfig::default();
        if let Some(s) = f.scene {
            c.scene = Some(match base_dir {
                Some(d) if s.is_relative() => d.join(s),
                _ => s,
            });
        }
        c.setup = f.setup;
        if let Some(l) = f.log_format {
            c.log_format = match l.as_str() {
                "text" => LogFormat::Text,
                "json" => LogFormat::Json,
                other => return Err(bad("log_format", format!("{other:?} is not text or json"))),
            };
        }
        if let Some(v) = f.heartbeat_hz {
            c.heartbeat_hz = v;
        }
        if let Some(v) = f.hold_timeout_ms {
            c.hold_timeout_ms = v;
        }
        if let Some(v) = f.state_timeout_ms {
            c.state_timeout_ms = v;
        }
        if let Some(b) = f.budget {
            if let Some(v) = b.max_checks {
                c.budget.max_checks = v;
            }
            if let Some(v) = b.wall_ms {
                c.budget.wall_ms = v;
            }
            if let Some(v) = b.stall_iterations {
                c.budget.stall_iterations = v;
            }
        }
        if let Some(h) = f.handoff {
            let d = &mut c.handoff;
            d.fixed = h.fixed.unwrap_or(d.fixed);
            d.ring = h.ring.unwrap_or(d.ring);
            d.ring_radius_m = h.ring_radius_m.unwrap_or(d.ring_radius_m);
            d.height_m = h.height_m.unwrap_or(d.height_m);
            d.escape_m = h.escape_m.unwrap_or(d.escape_m);
            d.retract_m = h.retract_m.unwrap_or(d.retract_m);
        }
        c.validate()?;
        Ok(c)
    }

    /// Reads and validates a config file.
    pub fn from_path(path: &FsPath) -> Result<Self, PlannerError> {
        let src = std::fs::read_to_string(path)
            .map_err(|e| bad("(file)", format!("{}: {e}", path.display())))?;
        Self::from_toml_str(&src, path.parent()).map_err(|e| match e {
            PlannerError::Config { key, reason } => PlannerError::Config {
                key,
                reason: format!("{reason} (in {})", path.display()),
            },
            other => other,
        })
    }

    /// Checks every value's range.
    pub fn validate(&self) -> Result<(), PlannerError> {
        if !(1..=1000).contains(&self.heartbeat_hz) {
            return Err(bad(
                "heartbeat_hz",
                format!("{} is outside 1..=1000", self.heartbeat_hz),
            ));
        }
        // The controller declares the planner lost after 250 ms without a heartbeat.
        if self.heartbeat_hz < 8 {
            return Err(bad(
                "heartbeat_hz",
                "below 8 Hz the controller's 250 ms supervision would fire between beats",
            ));
        }
        if !(10..=600_000).contains(&self.hold_timeout_ms) {
            return Err(bad("hold_timeout_ms", "outside 10..=600000"));
        }
        if !(10..=600_000).contains(&self.state_timeout_ms) {
            return Err(bad("state_timeout_ms", "outside 10..=600000"));
        }
        if self.budget.max_checks == 0 {
            return Err(bad("budget.max_checks", "must be > 0"));
        }
        if self.budget.wall_ms == 0
            || self.budget.wall_ms > shm_types::msg::plan_request::MAX_WALL_MS
        {
            return Err(bad("budget.wall_ms", "outside 1..=600000"));
        }
        if self.budget.stall_iterations == 0 {
            return Err(bad("budget.stall_iterations", "must be > 0"));
        }
        let h = &self.handoff;
        if h.ring > 64 {
            return Err(bad("handoff.ring", "at most 64"));
        }
        if !h.fixed && h.ring + usize::from(h.height_m > 0.0) * 2 < 7 {
            return Err(bad(
                "handoff.ring",
                "at least 8 candidates (ring + 2 heights + the scenario's pose) unless fixed",
            ));
        }
        for (k, v, lo, hi) in [
            ("handoff.ring_radius_m", h.ring_radius_m, 0.0, 0.2),
            ("handoff.height_m", h.height_m, 0.0, 0.2),
            ("handoff.escape_m", h.escape_m, 0.005, 0.1),
            ("handoff.retract_m", h.retract_m, 0.0, 0.3),
        ] {
            if !(v.is_finite() && (lo..=hi).contains(&v)) {
                return Err(bad(k, format!("{v} is outside [{lo}, {hi}] m")));
            }
        }
        Ok(())
    }
}
