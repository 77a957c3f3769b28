//! Opt-in real-time settings for the loop thread: SCHED_FIFO, mlockall and CPU affinity.
//!
//! Each is attempted on its own and reported on its own, so a user sees exactly which was
//! refused (for example SCHED_FIFO without `CAP_SYS_NICE` or an `RLIMIT_RTPRIO` of 0).

use shm_types::msg::loop_stats::{RT_AFFINITY, RT_FIFO, RT_MLOCK};

/// What `--rt` asked for.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct RtRequest {
    /// SCHED_FIFO priority (1..=99).
    pub priority: i32,
    /// The CPU to pin the loop thread to.
    pub cpu: usize,
}

impl Default for RtRequest {
    fn default() -> Self {
        // Priority 80 as cyclictest was measured with; the last CPU, away from CPU 0's
        // interrupt load.
        let cpus = std::thread::available_parallelism()
            .map(|n| n.get())
            .unwrap_or(1);
        Self {
            priority: 80,
            cpu: cpus.saturating_sub(1),
        }
    }
}

/// The outcome of each real-time setting.
#[derive(Debug, Clone, PartialEq, Eq, Default)]
pub struct RtReport {
    /// SCHED_FIFO: Ok, or the OS error.
    pub fifo: Option<Result<(), String>>,
    /// mlockall: Ok, or the OS error.
    pub mlock: Option<Result<(), String>>,
    /// Affinity: Ok, or the OS error.
    pub affinity: Option<Result<(), String>>,
}

impl RtReport {
    /// The `LoopStats::rt_flags` bits of the settings in force.
    pub fn flags(&self) -> u32 {
        let ok = |r: &Option<Result<(), String>>| matches!(r, Some(Ok(())));
        (if ok(&self.fifo) { RT_FIFO } else { 0 })
            | (if ok(&self.mlock) { RT_MLOCK } else { 0 })
            | (if ok(&self.affinity) { RT_AFFINITY } else { 0 })
    }

    /// The refused settings, one line each.
    pub fn refusals(&self) -> Vec<String> {
        let mut out = Vec::new();
        for (name, r) in [
            ("SCHED_FIFO", &self.fifo),
            ("mlockall", &self.mlock),
            ("CPU affinity", &self.affinity),
        ] {
            if let Some(Err(e)) = r {
                out.push(format!("{name} refused: {e}"));
            }
        }
        out
    }
}

fn os_result(rc: libc::c_int) -> Result<(), String> {
    if rc == 0 {
        Ok(())
    } else {
        Err(std::io::Error::last_os_error().to_string())
    }
}

/// Applies the settings to the calling thread (and mlockall to the process).
pub fn apply(req: RtRequest) -> RtReport {
    // SAFETY: plain syscalls with valid, fully initialized arguments.
    let mlock = os_result(unsafe { libc::mlockall(libc::MCL_CURRENT | libc::MCL_FUTURE) });
    let affinity = {
        // SAFETY: cpu_set_t is plain data; CPU_SET stays within it for cpu < CPU_SETSIZE.
        unsafe {
            let mut set: libc::cpu_set_t = core::mem::zeroed();
            if req.cpu < libc::CPU_SETSIZE as usize {
                libc::CPU_SET(req.cpu, &mut set);
                os_result(libc::sched_setaffinity(
                    0,
                    core::mem::size_of::<libc::cpu_set_t>(),
                    &set,
                ))
            } else {
                Err(format!("cpu {} is beyond CPU_SETSIZE", req.cpu))
            }
        }
    };
    let fifo = {
        let param = libc::sched_param {
            sched_priority: req.priority.clamp(1, 99),
        };
        // SAFETY: `param` is valid; pid 0 is the calling thread.
        os_result(unsafe { libc::sched_setscheduler(0, libc::SCHED_FIFO, &param) })
    };
    RtReport {
        fifo: Some(fifo),
        mlock: Some(mlock),
        affinity: Some(affinity),
    }
}
