//! Resource probes of the soaked daemons: resident memory (`VmRSS`), open file descriptors,
//! and the instance's shared-memory files, with a tracker of the growth after a baseline.

use std::path::PathBuf;

use shm_types::Instance;

/// `VmRSS` of `pid` in KiB, from `/proc/PID/status`.
pub fn rss_kib(pid: i32) -> Option<u64> {
    let s = std::fs::read_to_string(format!("/proc/{pid}/status")).ok()?;
    s.lines()
        .find_map(|l| l.strip_prefix("VmRSS:"))
        .and_then(|v| v.split_whitespace().next())
        .and_then(|v| v.parse().ok())
}

/// Open file descriptors of `pid` (entries of `/proc/PID/fd`).
pub fn fd_count(pid: i32) -> Option<u64> {
    Some(std::fs::read_dir(format!("/proc/{pid}/fd")).ok()?.count() as u64)
}

/// Files and bytes under `/dev/shm` whose name carries the instance's
/// prefix (the one global management file included: it is there from start to end).
pub fn shm_usage(instance: &Instance) -> (u64, u64) {
    let prefix = instance.file_prefix();
    let (mut files, mut bytes) = (0, 0);
    // `/dev/shm` holds the segments and iceoryx2's node and service files
    // (`shm_types::transport::ROOT_PATH`).
    let mut stack = vec![PathBuf::from(shm_types::transport::SHM_PATH)];
    while let Some(dir) = stack.pop() {
        let Ok(rd) = std::fs::read_dir(&dir) else {
            continue;
        };
        for e in rd.flatten() {
            let p = e.path();
            if p.is_dir() {
                stack.push(p);
            } else if e
                .file_name()
                .to_str()
                .is_some_and(|n| n.starts_with(&prefix))
            {
                files += 1;
                bytes += e.metadata().map(|m| m.len()).unwrap_or(0);
            }
        }
    }
    (files, bytes)
}

/// One quantity sampled over the run: its baseline (taken once warm-up is over, or again
/// when the process it measures was replaced), its last and its highest value after that.
#[derive(Debug, Clone, Default)]
pub struct Growth {
    /// The baseline.
    pub baseline: Option<u64>,
    /// The last sample.
    pub last: Option<u64>,
    /// The highest sample since the baseline.
    pub max: Option<u64>,
    /// Samples since the baseline.
    pub samples: u64,
    /// Times the baseline was taken again (the process was replaced after warm-up).
    pub rebased: u64,
}

impl Growth {
    /// Records `v`; it becomes the baseline when `baseline_now` and none is set.
    pub fn sample(&mut self, v: u64, baseline_now: bool) {
        if self.baseline.is_none() {
            if !baseline_now {
                return;
            }
            self.baseline = Some(v);
        }
        self.last = Some(v);
        self.max = Some(self.max.map_or(v, |m| m.max(v)));
        self.samples += 1;
    }

    /// Forgets the baseline: the process was replaced.
    pub fn rebase(&mut self) {
        if self.baseline.is_some() {
            self.rebased += 1;
        }
        self.baseline = None;
        self.max = None;
        self.last = None;
        self.samples = 0;
    }

    /// The growth of the last sample over the baseline.
    pub fn settled(&self) -> Option<i64> {
        Some(self.last? as i64 - self.baseline? as i64)
    }

    /// The growth of the highest sample over the baseline.
    pub fn growth(&self) -> Option<i64> {
        Some(self.max? as i64 - self.baseline? as i64)
    }

    /// The growth of the last sample over the baseline.
    pub fn final_growth(&self) -> Option<i64> {
        Some(self.last? as i64 - self.baseline? as i64)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn growth_counts_from_the_baseline() {
        let mut g = Growth::default();
        g.sample(100, false);
        assert_eq!(g.growth(), None);
        g.sample(10, true);
        g.sample(14, true);
        g.sample(12, false);
        assert_eq!((g.growth(), g.final_growth()), (Some(4), Some(2)));
        g.rebase();
        assert_eq!(g.growth(), None);
    }

    #[test]
    fn this_process_is_measurable() {
        // SAFETY: getpid has no preconditions.
        let me = unsafe { libc::getpid() };
        assert!(rss_kib(me).is_some_and(|k| k > 0));
        assert!(fd_count(me).is_some_and(|n| n >= 3));
    }
}
