//! The controller daemon's optional configuration file (TOML), validated; command-line flags
//! override it.
//!
//! ```toml
//! scene = "my_scene.toml"   # default: the embedded default scene
//! setup = "canonical"
//! scenario = "free_handoff" # whose start the arms take at start-up
//! rate_hz = 1000.0
//! rt = false                # SCHED_FIFO + mlockall + affinity
//! rt_priority = 80
//! cpu = 1                   # default: the last CPU
//! watchdog_ms = 300
//! log_format = "text"       # or "json"
//!
//! [plant]
//! lag_s = 0.0
//! noise_std = 0.0
//! noise_seed = 1
//! ```
//! Unknown keys are refused; every error names the key and the file.

use std::path::{Path, PathBuf};

use serde::Deserialize;

use crate::error::{ControllerError, Result};

/// The plant section.
#[derive(Debug, Clone, Copy, PartialEq, Deserialize, Default)]
#[serde(deny_unknown_fields)]
pub struct PlantSection {
    /// First-order lag of measured behind commanded, in s (0..=1).
    pub lag_s: Option<f64>,
    /// Measurement noise standard deviation, every joint (0..=0.01).
    pub noise_std: Option<f64>,
    /// Noise seed.
    pub noise_seed: Option<u64>,
}

/// The file's settings; every field is optional.
#[derive(Debug, Clone, PartialEq, Deserialize, Default)]
#[serde(deny_unknown_fields)]
pub struct ControllerConfig {
    /// Scene file.
    pub scene: Option<PathBuf>,
    /// Setup name.
    pub setup: Option<String>,
    /// Start scenario.
    pub scenario: Option<String>,
    /// Loop rate (10..=10000 Hz).
    pub rate_hz: Option<f64>,
    /// Ask for real-time settings.
    pub rt: Option<bool>,
    /// SCHED_FIFO priority (1..=99).
    pub rt_priority: Option<i32>,
    /// The loop's CPU.
    pub cpu: Option<usize>,
    /// Watchdog bound in ms (10..=10000).
    pub watchdog_ms: Option<u64>,
    /// `"text"` or `"json"`.
    pub log_format: Option<String>,
    /// The kinematic plant.
    #[serde(default)]
    pub plant: PlantSection,
}

fn bad(key: &'static str, reason: String) -> ControllerError {
    ControllerError::Config { key, reason }
}

impl ControllerConfig {
    /// Reads and validates `path`.
    pub fn from_path(path: &Path) -> Result<Self> {
        let text = std::fs::read_to_string(path)
            .map_err(|e| bad("config", format!("{}: {e}", path.display())))?;
        Self::from_toml_str(&text).map_err(|e| match e {
            ControllerError::Config { key, reason } => {
                bad(key, format!("{}: {reason}", path.display()))
            }
            other => other,
        })
    }

    /// Parses and validates a TOML text.
    pub fn from_toml_str(text: &str) -> Result<Self> {
        let c: Self = toml::from_str(text).map_err(|e| bad("config", e.to_string()))?;
        c.validate()?;
        Ok(c)
    }

    fn validate(&self) -> Result<()> {
        let range = |key: &'static str, v: Option<f64>, lo: f64, hi: f64| match v {
            Some(x) if !(x.is_finite() && (lo..=hi).contains(&x)) => {
                Err(bad(key, format!("{x} is outside {lo}..={hi}")))
            }
            _ => Ok(()),
        };
        range("rate_hz", self.rate_hz, 10.0, 10_000.0)?;
        range("plant.lag_s", self.plant.lag_s, 0.0, 1.0)?;
        range("plant.noise_std", self.plant.noise_std, 0.0, 0.01)?;
        if let Some(p) = self.rt_priority
            && !(1..=99).contains(&p)
        {
            return Err(bad("rt_priority", format!("{p} is outside 1..=99")));
        }
        if let Some(w) = self.watchdog_ms
            && !(10..=10_000).contains(&w)
        {
            return Err(bad("watchdog_ms", format!("{w} is outside 10..=10000")));
        }
        if let Some(f) = &self.log_format
            && f != "text"
            && f != "json"
        {
            return Err(bad(
                "log_format",
                format!("{f:?} is neither \"text\" nor \"json\""),
            ));
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_full_file_parses_and_bad_values_name_their_key() {
        let c = ControllerConfig::from_toml_str(
            "setup = \"paper_gazebo\"\nrate_hz = 500.0\nrt = true\n[plant]\nlag_s = 0.01\nnoise_seed = 3\n",
        )
        .unwrap();
        assert_eq!(c.setup.as_deref(), Some("paper_gazebo"));
        assert_eq!(c.plant.noise_seed, Some(3));
        for (text, key) in [
            ("rate_hz = 0.5", "rate_hz"),
            ("rate_hz = nan", "rate_hz"),
            ("rt_priority = 100", "rt_priority"),
            ("watchdog_ms = 1", "watchdog_ms"),
            ("log_format = \"xml\"", "log_format"),
            ("[plant]\nlag_s = -1.0", "plant.lag_s"),
        ] {
            match ControllerConfig::from_toml_str(text) {
                Err(ControllerError::Config { key: k, .. }) => assert_eq!(k, key, "{text}"),
                other => panic!("{text}: {other:?}"),
            }
        }
        let e = ControllerConfig::from_toml_str("rate = 1000.0")
            .unwrap_err()
            .to_string();
        assert!(e.contains("unknown field `rate`"), "{e}");
        let e = ControllerConfig::from_toml_str("[plant]\nlag = 1.0")
            .unwrap_err()
            .to_string();
        assert!(e.contains("unknown field `lag`"), "{e}");
    }
}
