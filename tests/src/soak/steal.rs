//! Hypervisor steal time on the control loop's CPU.
//!
//! On a virtual machine the hypervisor can deschedule a vCPU for tens of milliseconds; no
//! scheduling priority inside the guest helps, so the loop's ticks in that time are missed
//! through no fault of the controller. The kernel counts that time as *steal* per CPU
//! (`/proc/stat`). The soak attributes the steal on the CPU that runs the controller's
//! real-time thread to each one-second loop window, so that `loop.missed_ticks` judges the
//! ticks that steal does not explain (docs/soak.md). Measured on the 2-vCPU CI machine with
//! both CPUs busy: 3 % of the time stolen, in bursts, which missed 1.4–4 % of the ticks.

/// Per-CPU steal time in clock ticks (`USER_HZ`), indexed by CPU number, parsed from the
/// text of `/proc/stat`. CPUs whose line is malformed are left out of the index.
pub fn parse_steal(proc_stat: &str) -> Vec<(usize, u64)> {
    proc_stat
        .lines()
        .filter_map(|l| {
            let mut f = l.split_whitespace();
            let cpu = f.next()?.strip_prefix("cpu")?.parse::<usize>().ok()?;
            // user nice system idle iowait irq softirq steal
            let steal = f.nth(7)?.parse::<u64>().ok()?;
            Some((cpu, steal))
        })
        .collect()
}

/// The CPU and scheduling policy of a thread, from the text of `/proc/PID/task/TID/stat`
/// (fields 39 and 41; the command name in field 2 may hold spaces and parentheses).
pub fn parse_task_cpu_policy(task_stat: &str) -> Option<(usize, u32)> {
    let rest = &task_stat[task_stat.rfind(')')? + 1..];
    // `rest` starts at field 3 (the state).
    let f: Vec<&str> = rest.split_whitespace().collect();
    let cpu = f.get(39 - 3)?.parse().ok()?;
    let policy = f.get(41 - 3)?.parse().ok()?;
    Some((cpu, policy))
}

/// The CPU of `pid`'s real-time thread (SCHED_FIFO or SCHED_RR), if it has one.
pub fn rt_thread_cpu(pid: i32) -> Option<usize> {
    let dir = std::fs::read_dir(format!("/proc/{pid}/task")).ok()?;
    dir.flatten().find_map(|t| {
        let s = std::fs::read_to_string(t.path().join("stat")).ok()?;
        let (cpu, policy) = parse_task_cpu_policy(&s)?;
        // SCHED_FIFO = 1, SCHED_RR = 2.
        matches!(policy, 1 | 2).then_some(cpu)
    })
}

/// Steal time of every CPU, sampled over a run.
#[derive(Debug, Clone, Default)]
pub struct StealMeter {
    last: Vec<(usize, u64)>,
    ns_per_tick: u64,
}

impl StealMeter {
    /// A meter whose first [`StealMeter::since_last`] counts from now.
    pub fn new() -> Self {
        // SAFETY: sysconf has no preconditions.
        let hz = unsafe { libc::sysconf(libc::_SC_CLK_TCK) };
        let hz = if hz > 0 { hz as u64 } else { 100 };
        Self {
            last: read(),
            ns_per_tick: 1_000_000_000 / hz,
        }
    }

    /// Steal time in ns since the previous call on `cpu`, or on the CPU that was stolen from
    /// most when `cpu` is unknown.
    pub fn since_last(&mut self, cpu: Option<usize>) -> u64 {
        let now = read();
        let delta = |c: usize| -> u64 {
            let before = self.last.iter().find(|(k, _)| *k == c).map_or(0, |x| x.1);
            now.iter()
                .find(|(k, _)| *k == c)
                .map_or(0, |x| x.1.saturating_sub(before))
        };
        let ticks = match cpu {
            Some(c) => delta(c),
            None => now.iter().map(|&(c, _)| delta(c)).max().unwrap_or(0),
        };
        self.last = now;
        ticks * self.ns_per_tick
    }
}

fn read() -> Vec<(usize, u64)> {
    std::fs::read_to_string("/proc/stat")
        .map(|s| parse_steal(&s))
        .unwrap_or_default()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn steal_is_the_eighth_value_of_each_cpu_line() {
        let s = "cpu  2315295 421315 230984 1422997 5459 0 892 14381 0 0\n\
                 cpu0 1 2 3 4 5 6 7 120 0 0\n\
                 cpu1 1 2 3 4 5 6 7 14261 0 0\n\
                 intr 12345\n";
        assert_eq!(parse_steal(s), vec![(0, 120), (1, 14261)]);
    }

    #[test]
    fn cpu_and_policy_come_after_the_command_name() {
        // 52 fields; the name holds a space and a parenthesis.
        let mut f: Vec<String> = (1..=52).map(|i| i.to_string()).collect();
        f[1] = "(ctl (rt) x)".into();
        f[38] = "1".into(); // processor
        f[40] = "1".into(); // policy: SCHED_FIFO
        assert_eq!(parse_task_cpu_policy(&f.join(" ")), Some((1, 1)));
        assert_eq!(parse_task_cpu_policy("12 (x) S 1"), None);
    }
}
