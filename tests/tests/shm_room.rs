//! A process started with too little `/dev/shm` refuses with a clear error instead of dying
//! with SIGBUS. Runs the publisher in a private mount namespace (`unshare -m`, as root) with
//! a 64 KiB tmpfs on `/dev/shm`. Set `DAVINCI_SKIP_PRIVILEGED=1` to skip it where root is
//! not available; it is never skipped silently.
#![allow(clippy::unwrap_used, clippy::expect_used)]

use std::process::Command;

#[test]
fn too_small_shm_is_refused_with_a_clear_error() {
    if std::env::var_os("DAVINCI_SKIP_PRIVILEGED").is_some() {
        eprintln!("skipped: DAVINCI_SKIP_PRIVILEGED is set");
        return;
    }
    let peer = env!("CARGO_BIN_EXE_wire-peer");
    let script = format!(
        "mount -t tmpfs -o size=64k tmpfs /dev/shm && exec {peer} --instance small --rounds 3"
    );
    let out = Command::new("unshare")
        .args(["-m", "sh", "-c", &script])
        .env("RUST_BACKTRACE", "0")
        .output()
        .expect(
            "unshare must be installed (util-linux); run as root or set DAVINCI_SKIP_PRIVILEGED=1",
        );
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(
        !stderr.contains("Operation not permitted"),
        "needs root for unshare -m: {stderr}"
    );
    // A signal death (SIGBUS) has no exit code.
    assert_eq!(
        out.status.code(),
        Some(1),
        "expected a clean refusal, got {:?}: {stderr}",
        out.status
    );
    assert!(
        stderr.contains("/dev/shm has") && stderr.contains("needed for"),
        "unclear error: {stderr}"
    );
}
