//! The instance name that separates whole stacks, and the service names derived from it.

use crate::error::{Result, ShmError};

/// The instance used when neither `--instance` nor the environment names one.
pub const DEFAULT_INSTANCE: &str = "davinci";
/// The environment variable that names the instance.
pub const INSTANCE_ENV: &str = "DAVINCI_INSTANCE";
/// The longest instance name.
pub const MAX_INSTANCE_LEN: usize = 40;

/// A validated instance name.
///
/// Every service name is `"<instance>/<service>"`, and every iceoryx2 file of the instance
/// carries the prefix `dv_<instance>_`, so two stacks (for example tests running in
/// parallel) never see each other, and a test can tell which files an instance left behind.
#[derive(Debug, Clone, PartialEq, Eq, Hash)]
pub struct Instance(String);

impl Instance {
    /// Validates `name`: 1 to 40 characters of `[a-z0-9_-]`, starting with a letter or digit.
    pub fn new(name: &str) -> Result<Self> {
        let refuse = |reason: &str| ShmError::Name {
            name: name.to_owned(),
            reason: reason.to_owned(),
        };
        if name.is_empty() || name.len() > MAX_INSTANCE_LEN {
            return Err(refuse("an instance name has 1 to 40 characters"));
        }
        if !name
            .bytes()
            .all(|b| b.is_ascii_lowercase() || b.is_ascii_digit() || b == b'_' || b == b'-')
        {
            return Err(refuse("an instance name uses only a-z, 0-9, '_' and '-'"));
        }
        if !name.as_bytes()[0].is_ascii_alphanumeric() {
            return Err(refuse("an instance name starts with a letter or digit"));
        }
        Ok(Self(name.to_owned()))
    }

    /// The instance from an explicit name, else `DAVINCI_INSTANCE`, else the default.
    pub fn resolve(explicit: Option<&str>) -> Result<Self> {
        match explicit {
            Some(n) => Self::new(n),
            None => match std::env::var(INSTANCE_ENV) {
                Ok(n) if !n.is_empty() => Self::new(&n),
                _ => Self::new(DEFAULT_INSTANCE),
            },
        }
    }

    /// The name.
    pub fn as_str(&self) -> &str {
        &self.0
    }

    /// The full service name of `suffix` in this instance.
    pub fn service_name(&self, suffix: &str) -> String {
        format!("{}/{}", self.0, suffix)
    }

    /// The prefix of every iceoryx2 file this instance creates.
    pub fn file_prefix(&self) -> String {
        format!("dv_{}_", self.0)
    }
}

impl core::fmt::Display for Instance {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        f.write_str(&self.0)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn names_are_validated() {
        assert!(Instance::new("davinci").is_ok());
        assert!(Instance::new("t-42_a").is_ok());
        for bad in ["", "Davinci", "a/b", "-x", &"x".repeat(41), "a b"] {
            assert!(Instance::new(bad).is_err(), "{bad:?} accepted");
        }
        let i = Instance::new("abc").unwrap();
        assert_eq!(i.service_name("planner/path"), "abc/planner/path");
        assert_eq!(i.file_prefix(), "dv_abc_");
    }
}
