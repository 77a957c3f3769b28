//! A background load: one busy thread per core at the lowest priority (`nice 19` and
//! `SCHED_IDLE`), pinned, so that every core is busy and a real-time loop must win its core
//! from it rather than find it idle.

use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};
use std::thread::JoinHandle;

use crate::floor::pin_to;

/// The load; stops when dropped.
#[derive(Debug)]
pub struct BusyLoad {
    stop: Arc<AtomicBool>,
    threads: Vec<JoinHandle<bool>>,
}

/// Makes the calling thread the lowest priority there is: `SCHED_IDLE` and nice 19.
/// Returns whether both were granted.
pub fn lowest_priority() -> bool {
    // SAFETY: plain syscalls on the calling thread with valid arguments.
    unsafe {
        let tid = libc::syscall(libc::SYS_gettid) as libc::id_t;
        let nice = libc::setpriority(libc::PRIO_PROCESS, tid, 19) == 0;
        let param = libc::sched_param { sched_priority: 0 };
        let idle = libc::sched_setscheduler(0, libc::SCHED_IDLE, &param) == 0;
        nice && idle
    }
}

impl BusyLoad {
    /// One busy thread on each of `cpus` CPUs.
    pub fn start(cpus: usize) -> Self {
        let stop = Arc::new(AtomicBool::new(false));
        let threads = (0..cpus)
            .map(|cpu| {
                let s = stop.clone();
                std::thread::spawn(move || {
                    let ok = pin_to(cpu) & lowest_priority();
                    let mut x = 0u64;
                    while !s.load(Ordering::Relaxed) {
                        x = x.wrapping_mul(6364136223846793005).wrapping_add(1);
                        std::hint::black_box(x);
                    }
                    ok
                })
            })
            .collect();
        Self { stop, threads }
    }

    /// Stops the threads; returns whether every one got its pinning and priority.
    pub fn stop(mut self) -> bool {
        self.stop.store(true, Ordering::Relaxed);
        self.threads
            .drain(..)
            .map(|h| h.join().unwrap_or(false))
            .fold(true, |a, b| a & b)
    }
}

impl Drop for BusyLoad {
    fn drop(&mut self) {
        self.stop.store(true, Ordering::Relaxed);
        for h in self.threads.drain(..) {
            let _ = h.join();
        }
    }
}
