//! Node, service, publisher and subscriber creation with one shared QoS, dead-node cleanup,
//! a `/dev/shm` room check and errors with context.
//!
//! # Behavior
//! - Every service is opened with its message's [`Qos`](crate::msg::Qos), so whichever
//!   process comes first creates it with limits every other process accepts.
//! - Safe overflow is on everywhere: a full subscriber loses its oldest sample and the
//!   publisher never blocks, which the real-time controller relies on.
//! - Stale resources of dead nodes (after `kill -9`) are removed when a transport starts,
//!   and `open_or_create` is retried after a cleanup when it meets a half-removed service.

use core::marker::PhantomData;
use core::mem::size_of;
use std::time::Duration;

use iceoryx2::config::Config;
use iceoryx2::node::NodeState;
use iceoryx2::port::publisher::Publisher as IoxPublisher;
use iceoryx2::port::subscriber::Subscriber as IoxSubscriber;
use iceoryx2::prelude::*;
use iceoryx2::sample::Sample;

use crate::error::{Result, ShmError};
use crate::header::{Stamper, new_run_id};
use crate::instance::Instance;
use crate::msg::Message;

/// Where iceoryx2 keeps its shared memory.
pub const SHM_PATH: &str = "/dev/shm";

/// Where iceoryx2 keeps its node and service files: on the shared-memory tmpfs, like the
/// segments, instead of iceoryx2's default `/tmp/iceoryx2` on the disk.
///
/// Node creation writes files there. On a disk busy with writeback (CI, just after building
/// gigabytes), each planner start-up after `kill -9` waited about a minute in
/// `folio_wait_bit` inside `Transport::open` (`open_ms` 65185, the heartbeat node's 60281 in
/// the "planner running" line), two processes unblocking at the same instant. A stack that
/// must start in milliseconds keeps those files in memory.
pub const ROOT_PATH: &str = "/dev/shm/iceoryx2/";
/// Attempts at `open_or_create` before giving up (with [`OPEN_BACKOFF`]: about 1 s, long
/// enough for a peer that is cleaning a crashed node's ports right now to finish).
pub const OPEN_ATTEMPTS: u32 = 40;
/// Back-off between attempts.
pub const OPEN_BACKOFF: Duration = Duration::from_millis(25);
/// Loans a publisher holds at most: one sample is filled in place at a time.
const PUBLISHER_LOANS: usize = 1;

/// One process's (or thread's) connection to an instance.
#[derive(Debug)]
pub struct Transport {
    node: Node<ipc::Service>,
    instance: Instance,
    config: Config,
    run_id: u64,
}

/// Options for [`Transport::open`].
#[derive(Debug, Clone, Copy, Default)]
pub struct TransportOptions {
    /// Let iceoryx2 install its SIGINT/SIGTERM handlers (for `Node::wait` users). Daemons
    /// that poll [`crate::shutdown`] leave this off.
    pub iceoryx_signal_handling: bool,
    /// Use this run id instead of drawing a fresh one (several transports of one process
    /// share the process's run id).
    pub run_id: Option<u64>,
}

impl Transport {
    /// Opens a node called `node_name` in `instance`, after removing dead nodes' leftovers.
    pub fn open(instance: &Instance, node_name: &str, opts: TransportOptions) -> Result<Self> {
        quiet_iceoryx_logs();
        let mut config = Config::default();
        let prefix = instance.file_prefix();
        config.global.prefix = prefix.as_str().try_into().map_err(|e| ShmError::Name {
            name: prefix.clone(),
            reason: format!("not a valid iceoryx2 file prefix: {e:?}"),
        })?;
        let root: Path = ROOT_PATH.try_into().map_err(|e| ShmError::Name {
            name: ROOT_PATH.to_owned(),
            reason: format!("not a valid iceoryx2 root path: {e:?}"),
        })?;
        config.global.set_root_path(&root);
        let name: NodeName = node_name.try_into().map_err(|e| ShmError::Name {
            name: node_name.to_owned(),
            reason: format!("not a valid node name: {e:?}"),
        })?;
        // iceoryx2 would also clean dead nodes inside node creation and every service open,
        // *blocking* up to its creation timeout (1 s) per dead node and service while another
        // process cleans the same node: after a kill -9 that added up to a minute-long
        // start-up (soak, 10-minute run). The cleanup here and between open attempts is
        // non-blocking, so those hidden ones are switched off.
        config.global.service.cleanup_dead_nodes_on_open = false;
        config.global.node.cleanup_dead_nodes_on_creation = false;
        config.global.node.cleanup_dead_nodes_on_destruction = false;
        remove_dead_nodes(&config);
        let mode = if opts.iceoryx_signal_handling {
            SignalHandlingMode::HandleTerminationRequests
        } else {
            SignalHandlingMode::Disabled
        };
        let node = NodeBuilder::new()
            .name(&name)
            .config(&config)
            .signal_handling_mode(mode)
            .create::<ipc::Service>()
            .map_err(|e| ShmError::Node {
                node: node_name.to_owned(),
                detail: format!("{e:?}"),
            })?;
        Ok(Self {
            node,
            instance: instance.clone(),
            config,
            run_id: opts.run_id.unwrap_or_else(new_run_id),
        })
    }

    /// The instance.
    pub fn instance(&self) -> &Instance {
        &self.instance
    }

    /// This sender's run id, stamped into every message it publishes.
    pub fn run_id(&self) -> u64 {
        self.run_id
    }

    /// The iceoryx2 node, for waitsets and events off the real-time path.
    pub fn node(&self) -> &Node<ipc::Service> {
        &self.node
    }

    /// The iceoryx2 config of this instance.
    pub fn config(&self) -> &Config {
        &self.config
    }

    /// Removes the leftovers of dead nodes of this instance; returns how many were removed.
    ///
    /// # Performance
    /// About 200 µs: never call it from the real-time loop.
    pub fn cleanup_dead_nodes(&self) -> usize {
        remove_dead_nodes(&self.config)
    }

    /// A publisher of `T` that stamps every message with this transport's run id and its
    /// own sequence numbers.
    pub fn publisher<T: Message>(&self) -> Result<Publisher<T>> {
        let service = self.instance.service_name(T::SERVICE);
        let needed = T::QOS.publisher_footprint(size_of::<T>(), PUBLISHER_LOANS) as u64;
        check_shm_room(needed, &service)?;
        let factory = self.open_service::<T>(&service)?;
        let inner = factory
            .publisher_builder()
            .max_loaned_samples(PUBLISHER_LOANS)
            .create()
            .map_err(|e| ShmError::Port {
                port: "publisher",
                service: service.clone(),
                detail: format!("{e:?}"),
            })?;
        Ok(Publisher {
            inner,
            stamper: Stamper::new(self.run_id),
            _t: PhantomData,
        })
    }

    /// A subscriber of `T` with a buffer of `buffer` samples (clamped to the QoS maximum).
    pub fn subscriber<T: Message>(&self, buffer: usize) -> Result<Subscriber<T>> {
        let service = self.instance.service_name(T::SERVICE);
        let factory = self.open_service::<T>(&service)?;
        let inner = factory
            .subscriber_builder()
            .buffer_size(buffer.clamp(1, T::QOS.max_subscriber_buffer))
            .create()
            .map_err(|e| ShmError::Port {
                port: "subscriber",
                service: service.clone(),
                detail: format!("{e:?}"),
            })?;
        Ok(Subscriber { inner })
    }

    fn open_service<T: Message>(
        &self,
        service: &str,
    ) -> Result<iceoryx2::service::port_factory::publish_subscribe::PortFactory<ipc::Service, T, ()>>
    {
        let name: ServiceName = service.try_into().map_err(|e| ShmError::Name {
            name: service.to_owned(),
            reason: format!("not a valid service name: {e:?}"),
        })?;
        let q = T::QOS;
        let mut last = String::new();
        for attempt in 1..=OPEN_ATTEMPTS {
            let r = self
                .node
                .service_builder(&name)
                .publish_subscribe::<T>()
                .history_size(q.history)
                .subscriber_max_buffer_size(q.max_subscriber_buffer)
                .subscriber_max_borrowed_samples(q.max_borrowed)
                .max_publishers(q.max_publishers)
                .max_subscribers(q.max_subscribers)
                .max_nodes(q.max_nodes)
                .enable_safe_overflow(true)
                .open_or_create();
            match r {
                Ok(f) => return Ok(f),
                Err(e) => {
                    last = format!("{e:?}");
                    // Rare, and the place a slow start-up after a crash waits: say so.
                    tracing::warn!(service, attempt, error = %last, "service open failed; cleaning dead nodes and retrying");
                    if attempt < OPEN_ATTEMPTS {
                        // A crashed peer may have left the service half-removed: clean up
                        // and try again (iceoryx2 notes, P3 and P4).
                        remove_dead_nodes(&self.config);
                        std::thread::sleep(OPEN_BACKOFF);
                    }
                }
            }
        }
        Err(ShmError::Service {
            service: service.to_owned(),
            attempts: OPEN_ATTEMPTS,
            detail: last,
        })
    }
}

/// A publisher that stamps headers and writes payloads in place.
#[derive(Debug)]
pub struct Publisher<T: Message> {
    inner: IoxPublisher<ipc::Service, T, ()>,
    stamper: Stamper,
    _t: PhantomData<T>,
}

impl<T: Message> Publisher<T> {
    /// Loans a sample, zeroes it, lets `fill` write the payload in shared memory, stamps the
    /// header and sends it.
    ///
    /// # Returns
    /// The number of subscribers reached.
    ///
    /// # Performance
    /// No allocation and no copy of the payload beyond the zeroing: the real-time loop
    /// publishes its state with this.
    pub fn publish_with(&mut self, fill: impl FnOnce(&mut T)) -> Result<usize> {
        let mut sample = self.inner.loan_uninit().map_err(|source| ShmError::Loan {
            service: T::SERVICE,
            source,
        })?;
        let ptr = sample.payload_mut().as_mut_ptr();
        // SAFETY: `ptr` points at the loaned, exclusively owned payload slot of size
        // `size_of::<T>()`; `Message` guarantees the all-zero pattern is a valid `T`, so
        // after the write the payload is initialized.
        let sample = unsafe {
            core::ptr::write_bytes(ptr, 0, 1);
            sample.assume_init()
        };
        let mut sample = sample;
        fill(sample.payload_mut());
        *sample.payload_mut().header_mut() = self.stamper.stamp();
        sample.send().map_err(|source| ShmError::Send {
            service: T::SERVICE,
            source,
        })
    }

    /// Sends a copy of `msg` with a fresh header.
    pub fn publish(&mut self, msg: &T) -> Result<usize> {
        self.publish_with(|slot| *slot = *msg)
    }

    /// Sends `msg` exactly as given, header included, without stamping. For replay and for
    /// tests that inject adversarial payloads.
    pub fn publish_raw(&mut self, msg: &T) -> Result<usize> {
        let sample = self.inner.loan_uninit().map_err(|source| ShmError::Loan {
            service: T::SERVICE,
            source,
        })?;
        sample
            .write_payload(*msg)
            .send()
            .map_err(|source| ShmError::Send {
                service: T::SERVICE,
                source,
            })
    }

    /// The run id stamped into this publisher's messages.
    pub fn run_id(&self) -> u64 {
        self.stamper.run_id()
    }
}

/// A subscriber; receivers validate what they read with the `validate_*` functions.
#[derive(Debug)]
pub struct Subscriber<T: Message> {
    inner: IoxSubscriber<ipc::Service, T, ()>,
}

impl<T: Message> Subscriber<T> {
    /// The next sample, borrowed from shared memory, if one is waiting.
    ///
    /// # Performance
    /// About 70 ns when nothing is waiting; no allocation.
    pub fn receive(&self) -> Result<Option<Sample<ipc::Service, T, ()>>> {
        self.inner.receive().map_err(|source| ShmError::Receive {
            service: T::SERVICE,
            source,
        })
    }

    /// The next message copied out of shared memory, so that a misbehaving publisher cannot
    /// change it while it is validated and used.
    pub fn receive_copy(&self) -> Result<Option<T>> {
        Ok(self.receive()?.map(|s| *s.payload()))
    }

    /// Drains the buffer and returns only the newest message.
    pub fn latest(&self) -> Result<Option<T>> {
        let mut newest = None;
        while let Some(m) = self.receive_copy()? {
            newest = Some(m);
        }
        Ok(newest)
    }
}

/// Removes the stale resources of every dead node of `config`'s instance.
fn remove_dead_nodes(config: &Config) -> usize {
    let mut removed = 0;
    let _ = Node::<ipc::Service>::list(config, |state| {
        if let NodeState::Dead(view) = state
            && view.try_remove_stale_resources().is_ok()
        {
            removed += 1;
        }
        CallbackProgression::Continue
    });
    removed
}

/// Free bytes on the shared-memory mount.
pub fn shm_free_bytes() -> Result<u64> {
    let path = c"/dev/shm";
    // SAFETY: `st` is a valid out-parameter and `path` a NUL-terminated string.
    let mut st: libc::statvfs = unsafe { core::mem::zeroed() };
    let rc = unsafe { libc::statvfs(path.as_ptr(), &mut st) };
    if rc != 0 {
        let errno = std::io::Error::last_os_error().raw_os_error().unwrap_or(0);
        return Err(ShmError::ShmStat {
            path: SHM_PATH,
            errno,
        });
    }
    // The field widths differ between targets; both are unsigned and at most 64 bits.
    #[allow(clippy::useless_conversion)]
    Ok(u64::from(st.f_bavail).saturating_mul(u64::from(st.f_frsize)))
}

/// Refuses clearly when `/dev/shm` cannot hold `needed` more bytes: iceoryx2 would die with
/// SIGBUS on first touch instead (iceoryx2 notes, P6).
fn check_shm_room(needed: u64, service: &str) -> Result<()> {
    let free = shm_free_bytes()?;
    if free < needed {
        return Err(ShmError::ShmTooSmall {
            path: SHM_PATH,
            free,
            needed,
            service: service.to_owned(),
        });
    }
    Ok(())
}

/// iceoryx2 logs warnings (such as "no config file found") on every run; keep its output
/// to real errors unless the user asks for more with `IOX2_LOG_LEVEL`.
fn quiet_iceoryx_logs() {
    set_log_level_from_env_or(LogLevel::Error);
}
