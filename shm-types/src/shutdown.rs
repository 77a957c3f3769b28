//! A process-wide termination flag set by SIGINT and SIGTERM.
//!
//! The 1 kHz loop cannot use `Node::wait` (it sleeps relatively), so daemons install this
//! handler and poll the flag once per tick: one relaxed atomic load.

use std::sync::atomic::{AtomicBool, Ordering};

static TERMINATE: AtomicBool = AtomicBool::new(false);

extern "C" fn on_signal(_sig: libc::c_int) {
    // Only an atomic store: async-signal-safe.
    TERMINATE.store(true, Ordering::SeqCst);
}

/// Installs the SIGINT/SIGTERM handler. Idempotent.
pub fn install() -> std::io::Result<()> {
    for sig in [libc::SIGINT, libc::SIGTERM] {
        // SAFETY: `on_signal` is async-signal-safe (one atomic store), and the sigaction
        // struct is fully initialized before use.
        let rc = unsafe {
            let mut sa: libc::sigaction = core::mem::zeroed();
            sa.sa_sigaction = on_signal as *const () as usize;
            libc::sigemptyset(&mut sa.sa_mask);
            sa.sa_flags = libc::SA_RESTART;
            libc::sigaction(sig, &sa, core::ptr::null_mut())
        };
        if rc != 0 {
            return Err(std::io::Error::last_os_error());
        }
    }
    Ok(())
}

/// True once a termination signal arrived (or [`request`] was called).
pub fn requested() -> bool {
    TERMINATE.load(Ordering::Relaxed)
}

/// Requests termination from inside the process.
pub fn request() {
    TERMINATE.store(true, Ordering::SeqCst);
}
