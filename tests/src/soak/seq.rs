//! Ordering of one stream that may carry several senders: a [`SeqTracker`] per `run_id`, so
//! that two publishers (the planner and the soak on `controller/command`) or a restarted
//! sender are never mistaken for a gap, while a gap or a reordering within one sender is.

use std::collections::HashMap;

use shm_types::{Header, SeqStatus, SeqTracker};

/// The order of one stream, per sender run.
#[derive(Debug, Default, Clone)]
pub struct StreamOrder {
    runs: HashMap<u64, SeqTracker>,
    /// Messages seen.
    pub received: u64,
    /// Messages missing inside a run (sum of the gaps).
    pub lost: u64,
    /// Duplicates and reorderings inside a run.
    pub reordered: u64,
    /// The first problem, in words.
    pub first_problem: Option<String>,
}

impl StreamOrder {
    /// Records one header.
    pub fn observe(&mut self, h: &Header) -> SeqStatus {
        self.received += 1;
        let t = self.runs.entry(h.run_id).or_default();
        let status = t.observe(h);
        match status {
            SeqStatus::Gap { missing } => {
                self.lost += missing;
                self.first_problem.get_or_insert_with(|| {
                    format!(
                        "run {:016x}: {missing} missing before seq {}",
                        h.run_id, h.seq
                    )
                });
            }
            SeqStatus::Reordered { last, got } => {
                self.reordered += 1;
                self.first_problem.get_or_insert_with(|| {
                    format!("run {:016x}: seq {got} after {last}", h.run_id)
                });
            }
            SeqStatus::First | SeqStatus::InOrder | SeqStatus::Restart { .. } => {}
        }
        status
    }

    /// Sender runs seen.
    pub fn runs(&self) -> usize {
        self.runs.len()
    }

    /// True when nothing was lost or reordered.
    pub fn clean(&self) -> bool {
        self.lost == 0 && self.reordered == 0
    }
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
    fn interleaved_senders_are_not_gaps_but_a_skip_within_one_is() {
        let mut s = StreamOrder::default();
        for (r, q) in [(1, 0), (2, 0), (1, 1), (2, 1), (3, 0), (1, 2)] {
            s.observe(&h(r, q));
        }
        assert!(s.clean());
        assert_eq!(s.runs(), 3);
        s.observe(&h(2, 3));
        assert_eq!(s.lost, 1);
        s.observe(&h(1, 1));
        assert_eq!(s.reordered, 1);
        assert!(!s.clean());
        assert!(s.first_problem.as_deref().unwrap_or("").contains("missing"));
    }
}
