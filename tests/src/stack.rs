//! Starting and stopping a daemon pair for multi-process tests, the latency harness and the
//! soak: each stack gets its own instance name, so stacks never see each other.

use std::path::PathBuf;
use std::process::{Child, Command, ExitStatus, Stdio};
use std::time::{Duration, Instant};

use anyhow::{Context, Result, bail};
use shm_types::{Heartbeat, Instance, Role, Transport, TransportOptions, validate_heartbeat};

/// The directory of the workspace's built binaries (`target/<profile>`), found from the
/// running executable, which is either a binary there or a test under `deps/`.
pub fn bin_dir() -> Result<PathBuf> {
    let exe = std::env::current_exe().context("current_exe")?;
    let mut dir = exe.parent().context("exe has no parent")?.to_path_buf();
    if dir.ends_with("deps") {
        dir.pop();
    }
    Ok(dir)
}

/// The path of a workspace binary such as `controller` or `planner`.
pub fn bin(name: &str) -> Result<PathBuf> {
    let p = bin_dir()?.join(name);
    if !p.exists() {
        bail!(
            "{} is not built: run `cargo build --release --workspace` first",
            p.display()
        );
    }
    Ok(p)
}

/// A unique instance name for one test or run.
pub fn unique_instance(tag: &str) -> Instance {
    let n = shm_types::new_run_id() & 0xffff_ffff;
    // Only [a-z0-9_-]: the tag is the caller's literal.
    Instance::new(&format!("{tag}-{}-{n:08x}", std::process::id()))
        .unwrap_or_else(|_| unreachable!("valid by construction"))
}

/// One daemon process.
#[derive(Debug)]
pub struct Daemon {
    /// Its name, for messages.
    pub name: &'static str,
    /// The process.
    pub child: Child,
}

impl Daemon {
    /// Starts `bin` with `args` on `instance`, logs to `log` (or stderr when `None`).
    pub fn spawn(
        name: &'static str,
        instance: &Instance,
        args: &[&str],
        log: Option<&std::path::Path>,
    ) -> Result<Self> {
        let mut cmd = Command::new(bin(name)?);
        cmd.arg("run")
            .args(args)
            .arg("--instance")
            .arg(instance.as_str())
            .stdin(Stdio::null())
            .stdout(Stdio::null());
        if let Some(path) = log {
            let f = std::fs::File::create(path)
                .with_context(|| format!("log file {}", path.display()))?;
            cmd.stderr(f);
        }
        let child = cmd.spawn().with_context(|| format!("spawning {name}"))?;
        Ok(Self { name, child })
    }

    /// The process id.
    pub fn pid(&self) -> i32 {
        self.child.id() as i32
    }

    /// Sends `sig` to the process.
    pub fn signal(&self, sig: libc::c_int) {
        // SAFETY: kill with a pid we own and a valid signal number.
        unsafe {
            libc::kill(self.pid(), sig);
        }
    }

    /// SIGTERM, then waits up to `timeout` for the exit; SIGKILL after that.
    pub fn stop(&mut self, timeout: Duration) -> Result<(ExitStatus, Duration)> {
        let t0 = Instant::now();
        self.signal(libc::SIGTERM);
        loop {
            if let Some(st) = self.child.try_wait()? {
                return Ok((st, t0.elapsed()));
            }
            if t0.elapsed() > timeout {
                let _ = self.child.kill();
                let st = self.child.wait()?;
                bail!(
                    "{} did not exit within {timeout:?} of SIGTERM ({st})",
                    self.name
                );
            }
            std::thread::sleep(Duration::from_millis(2));
        }
    }

    /// SIGKILL and reap.
    pub fn kill9(&mut self) -> Result<()> {
        self.child.kill()?;
        self.child.wait()?;
        Ok(())
    }
}

impl Drop for Daemon {
    fn drop(&mut self) {
        if matches!(self.child.try_wait(), Ok(None)) {
            let _ = self.child.kill();
            let _ = self.child.wait();
        }
    }
}

/// Waits until a heartbeat of `role` arrives on `instance`.
pub fn wait_for_heartbeat(t: &Transport, role: Role, timeout: Duration) -> Result<Heartbeat> {
    let sub = t.subscriber::<Heartbeat>(16)?;
    let deadline = Instant::now() + timeout;
    while Instant::now() < deadline {
        while let Some(h) = sub.receive_copy()? {
            if validate_heartbeat(&h) == Ok(role) {
                return Ok(h);
            }
        }
        std::thread::sleep(Duration::from_millis(5));
    }
    bail!("no {role:?} heartbeat within {timeout:?}")
}

/// A client transport on `instance`.
pub fn client(instance: &Instance, name: &str) -> Result<Transport> {
    Ok(Transport::open(
        instance,
        name,
        TransportOptions::default(),
    )?)
}

/// Files under the iceoryx2 roots that carry the instance's prefix, except the one global
/// management file iceoryx2 keeps per prefix.
pub fn leftover_files(instance: &Instance) -> Vec<String> {
    let prefix = instance.file_prefix();
    let mut out = Vec::new();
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
            } else if let Some(n) = p.file_name().and_then(|n| n.to_str())
                && n.starts_with(&prefix)
                && !n.ends_with("global_mgmt")
            {
                out.push(p.display().to_string());
            }
        }
    }
    out.sort();
    out
}
