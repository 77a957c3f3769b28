//! The header every message carries, the sender's sequence stamping and the receiver's
//! restart and gap detection.

use iceoryx2::prelude::ZeroCopySend;

/// Carried first in every payload.
///
/// `run_id` is a nonce the sender draws at start-up, so a receiver sees a restart as a new
/// `run_id`; `seq` counts the sender's messages of one type from 0, so a receiver sees gaps.
#[repr(C)]
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, ZeroCopySend)]
pub struct Header {
    /// The sender's start-up nonce; never 0 for a real sender.
    pub run_id: u64,
    /// Per sender and message type, from 0.
    pub seq: u64,
    /// `CLOCK_MONOTONIC` in ns when the message was sent.
    pub stamp_ns: u64,
}

/// What one received header says about the stream.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum SeqStatus {
    /// The first message seen from any sender.
    First,
    /// The next message in order.
    InOrder,
    /// Messages were lost: `missing` of them, between the last one seen and this one.
    Gap {
        /// How many sequence numbers were skipped.
        missing: u64,
    },
    /// The same or an older `seq` within one `run_id`: a duplicate or a reordering.
    Reordered {
        /// The last `seq` seen.
        last: u64,
        /// The `seq` received.
        got: u64,
    },
    /// A new `run_id`: the sender restarted.
    Restart {
        /// The previous run id.
        previous_run_id: u64,
    },
}

/// Tracks one stream's `run_id` and `seq`, with running counts.
#[derive(Debug, Clone, Copy, Default)]
pub struct SeqTracker {
    last: Option<(u64, u64)>,
    /// Messages seen.
    pub received: u64,
    /// Sum of the gaps, in messages.
    pub lost: u64,
    /// Duplicates and reorderings.
    pub reordered: u64,
    /// Sender restarts.
    pub restarts: u64,
}

impl SeqTracker {
    /// Records one header and says how it relates to the previous one.
    pub fn observe(&mut self, h: &Header) -> SeqStatus {
        self.received += 1;
        let status = match self.last {
            None => SeqStatus::First,
            Some((run, _)) if run != h.run_id => {
                self.restarts += 1;
                SeqStatus::Restart {
                    previous_run_id: run,
                }
            }
            Some((_, last)) if h.seq == last.wrapping_add(1) => SeqStatus::InOrder,
            Some((_, last)) if h.seq > last => {
                let missing = h.seq - last - 1;
                self.lost += missing;
                SeqStatus::Gap { missing }
            }
            Some((_, last)) => {
                self.reordered += 1;
                SeqStatus::Reordered { last, got: h.seq }
            }
        };
        // A reordered message does not move the high-water mark back.
        if !matches!(status, SeqStatus::Reordered { .. }) {
            self.last = Some((h.run_id, h.seq));
        }
        status
    }

    /// The current `run_id`, once a message was seen.
    pub fn run_id(&self) -> Option<u64> {
        self.last.map(|(r, _)| r)
    }
}

/// Stamps outgoing headers for one sender and message type.
#[derive(Debug, Clone, Copy)]
pub struct Stamper {
    run_id: u64,
    next_seq: u64,
}

impl Stamper {
    /// A stamper for a sender whose start-up nonce is `run_id`.
    pub const fn new(run_id: u64) -> Self {
        Self {
            run_id,
            next_seq: 0,
        }
    }

    /// The next header, stamped now.
    pub fn stamp(&mut self) -> Header {
        let h = Header {
            run_id: self.run_id,
            seq: self.next_seq,
            stamp_ns: monotonic_ns(),
        };
        self.next_seq += 1;
        h
    }

    /// The run id this stamper uses.
    pub const fn run_id(&self) -> u64 {
        self.run_id
    }
}

/// `CLOCK_MONOTONIC` in nanoseconds: the one clock every process of a stack shares.
pub fn monotonic_ns() -> u64 {
    let mut ts = libc::timespec {
        tv_sec: 0,
        tv_nsec: 0,
    };
    // SAFETY: `ts` is a valid, writable timespec; CLOCK_MONOTONIC always exists on Linux.
    unsafe {
        libc::clock_gettime(libc::CLOCK_MONOTONIC, &mut ts);
    }
    (ts.tv_sec as u64)
        .wrapping_mul(1_000_000_000)
        .wrapping_add(ts.tv_nsec as u64)
}

/// A fresh, non-zero run id: a nonce mixed from the clock, the pid and the kernel's random
/// source, so that two starts never share one.
pub fn new_run_id() -> u64 {
    let mut buf = [0u8; 8];
    // SAFETY: `buf` is a valid 8-byte buffer; getrandom writes at most its length.
    let got = unsafe { libc::getrandom(buf.as_mut_ptr().cast(), buf.len(), 0) };
    let random = if got == 8 { u64::from_ne_bytes(buf) } else { 0 };
    // SAFETY: getpid has no preconditions.
    let pid = u64::from(unsafe { libc::getpid() }.unsigned_abs());
    let mixed = splitmix64(random ^ splitmix64(monotonic_ns() ^ (pid << 32)));
    if mixed == 0 { 1 } else { mixed }
}

fn splitmix64(mut x: u64) -> u64 {
    x = x.wrapping_add(0x9e37_79b9_7f4a_7c15);
    x = (x ^ (x >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
    x = (x ^ (x >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
    x ^ (x >> 31)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn h(run_id: u64, seq: u64) -> Header {
        Header {
            run_id,
            seq,
            stamp_ns: 0,
        }
    }

    #[test]
    fn tracker_classifies_order_gap_reorder_restart() {
        let mut t = SeqTracker::default();
        assert_eq!(t.observe(&h(7, 0)), SeqStatus::First);
        assert_eq!(t.observe(&h(7, 1)), SeqStatus::InOrder);
        assert_eq!(t.observe(&h(7, 4)), SeqStatus::Gap { missing: 2 });
        assert_eq!(
            t.observe(&h(7, 3)),
            SeqStatus::Reordered { last: 4, got: 3 }
        );
        assert_eq!(t.observe(&h(7, 5)), SeqStatus::InOrder);
        assert_eq!(
            t.observe(&h(9, 0)),
            SeqStatus::Restart { previous_run_id: 7 }
        );
        assert_eq!((t.lost, t.reordered, t.restarts, t.received), (2, 1, 1, 6));
    }

    #[test]
    fn run_ids_differ_and_are_nonzero() {
        let a = new_run_id();
        let b = new_run_id();
        assert_ne!(a, 0);
        assert_ne!(a, b);
    }
}
