//! What the DDS side hands the worker: state updates (TF, map, cameras) in arrival order in a
//! queue bounded in count and in bytes, and a one-slot mailbox for sweeps where the newest
//! wins. A sweep that arrives while the previous one still waits replaces it and the drop is
//! counted, so the worker is never more than one sweep behind and the latency stays bounded.
//!
//! Updates that only matter in their newest form (a camera's image, the map) replace their
//! older self in the queue, so a stalled worker never decodes images nobody will use and a
//! camera flood cannot grow the queue. Latched inputs sent once (static TF, the map) are
//! evicted only when nothing else is left to evict: losing them would be for good.

use std::collections::VecDeque;
use std::sync::{Condvar, Mutex, MutexGuard};
use std::time::Instant;

/// How the inbox treats one state update.
pub trait Queued {
    /// Updates with equal keys replace each other: only the newest waits.
    type Key: PartialEq;
    fn key(&self) -> Option<Self::Key>;
    /// Sent once and needed for good (static TF, the map): evicted last.
    fn is_latched(&self) -> bool;
    /// Memory it holds [bytes], headers included roughly.
    fn size_bytes(&self) -> usize;
}

/// The state queue's bounds.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct InboxLimits {
    pub max_updates: usize,
    pub max_bytes: usize,
}

/// What the worker takes out in one go.
#[derive(Debug)]
pub struct Batch<S, W> {
    /// State updates in arrival order, to apply before the sweep.
    pub state: Vec<S>,
    pub sweep: Option<W>,
    /// The DDS side has stopped: apply this batch and end.
    pub closed: bool,
}

/// Drops counted by the inbox.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct InboxDrops {
    /// Sweeps replaced by a newer one before the worker got to them.
    pub sweeps_superseded: u64,
    /// State updates replaced by a newer one of the same key (camera image, map).
    pub state_superseded: u64,
    /// State updates dropped (oldest unlatched first) because the queue was over a bound.
    pub state_overflow: u64,
}

struct Shared<S, W> {
    state: VecDeque<S>,
    state_bytes: usize,
    sweep: Option<W>,
    closed: bool,
    drops: InboxDrops,
}

impl<S: Queued, W> Shared<S, W> {
    fn remove(&mut self, index: usize) {
        if let Some(gone) = self.state.remove(index) {
            self.state_bytes -= gone.size_bytes();
        }
    }
}

/// The mailbox between the DDS task and the worker thread.
pub struct Inbox<S, W> {
    shared: Mutex<Shared<S, W>>,
    ready: Condvar,
    limits: InboxLimits,
}

impl<S: Queued, W> Inbox<S, W> {
    pub fn new(limits: InboxLimits) -> Self {
        Self {
            shared: Mutex::new(Shared {
                state: VecDeque::new(),
                state_bytes: 0,
                sweep: None,
                closed: false,
                drops: InboxDrops::default(),
            }),
            ready: Condvar::new(),
            limits: InboxLimits {
                max_updates: limits.max_updates.max(1),
                max_bytes: limits.max_bytes,
            },
        }
    }

    fn lock(&self) -> MutexGuard<'_, Shared<S, W>> {
        // A panic elsewhere while holding the lock leaves plain data behind: keep going.
        self.shared.lock().unwrap_or_else(|e| e.into_inner())
    }

    pub fn push_state(&self, update: S) {
        let mut shared = self.lock();
        if let Some(key) = update.key() {
            let older = shared
                .state
                .iter()
                .position(|s| s.key().as_ref() == Some(&key));
            if let Some(index) = older {
                shared.remove(index);
                shared.drops.state_superseded += 1;
            }
        }
        shared.state_bytes += update.size_bytes();
        shared.state.push_back(update);
        while !shared.state.is_empty()
            && (shared.state.len() > self.limits.max_updates
                || shared.state_bytes > self.limits.max_bytes)
        {
            let oldest_unlatched = shared.state.iter().position(|s| !s.is_latched());
            shared.remove(oldest_unlatched.unwrap_or(0));
            shared.drops.state_overflow += 1;
        }
        self.ready.notify_one();
    }

    /// Puts a sweep in the slot; returns whether it replaced one still waiting.
    pub fn put_sweep(&self, sweep: W) -> bool {
        let mut shared = self.lock();
        let replaced = shared.sweep.replace(sweep).is_some();
        if replaced {
            shared.drops.sweeps_superseded += 1;
        }
        self.ready.notify_one();
        replaced
    }

    /// Wakes the worker for the last time.
    pub fn close(&self) {
        self.lock().closed = true;
        self.ready.notify_all();
    }

    pub fn drops(&self) -> InboxDrops {
        self.lock().drops
    }

    /// Waits until something arrives, the inbox closes, or `deadline` passes, and takes it all.
    pub fn wait(&self, deadline: Instant) -> Batch<S, W> {
        let mut shared = self.lock();
        loop {
            let has_work = !shared.state.is_empty() || shared.sweep.is_some() || shared.closed;
            let now = Instant::now();
            if has_work || now >= deadline {
                break;
            }
            shared = self
                .ready
                .wait_timeout(shared, deadline - now)
                .unwrap_or_else(|e| e.into_inner())
                .0;
        }
        shared.state_bytes = 0;
        Batch {
            state: shared.state.drain(..).collect(),
            sweep: shared.sweep.take(),
            closed: shared.closed,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::sync::Arc;
    use std::time::Duration;

    /// A test update: `(id, key, latched, bytes)`.
    #[derive(Debug, Clone, Copy, PartialEq)]
    struct Update(u32, Option<u8>, bool, usize);

    impl Queued for Update {
        type Key = u8;
        fn key(&self) -> Option<u8> {
            self.1
        }
        fn is_latched(&self) -> bool {
            self.2
        }
        fn size_bytes(&self) -> usize {
            self.3
        }
    }

    fn plain(id: u32) -> Update {
        Update(id, None, false, 1)
    }

    fn inbox(max_updates: usize, max_bytes: usize) -> Inbox<Update, &'static str> {
        Inbox::new(InboxLimits {
            max_updates,
            max_bytes,
        })
    }

    fn ids(batch: &Batch<Update, &str>) -> Vec<u32> {
        batch.state.iter().map(|u| u.0).collect()
    }

    #[test]
    fn newest_sweep_wins_and_state_keeps_order() {
        let inbox = inbox(2, 1 << 20);
        assert!(!inbox.put_sweep("a"));
        assert!(inbox.put_sweep("b"));
        for s in 1..=3 {
            inbox.push_state(plain(s));
        }
        let batch = inbox.wait(Instant::now());
        assert_eq!(ids(&batch), vec![2, 3]);
        assert_eq!(batch.sweep, Some("b"));
        assert!(!batch.closed);
        assert_eq!(
            inbox.drops(),
            InboxDrops {
                sweeps_superseded: 1,
                state_superseded: 0,
                state_overflow: 1
            }
        );
        let empty = inbox.wait(Instant::now() + Duration::from_millis(20));
        assert!(empty.state.is_empty() && empty.sweep.is_none());
    }

    #[test]
    fn a_flood_keeps_the_latched_updates_and_only_the_newest_of_each_key() {
        // Room for 6 updates or 200 bytes; static TF (1) and the map (2, key 0) latched.
        let inbox = inbox(6, 200);
        inbox.push_state(Update(1, None, true, 10));
        inbox.push_state(Update(2, Some(0), true, 30));
        // 200 images of two cameras (keys 1 and 2), 40 bytes each, with TF between them.
        for k in 0..200 {
            inbox.push_state(Update(100 + k, Some(1 + (k % 2) as u8), false, 40));
            inbox.push_state(plain(1000 + k));
        }
        let batch = inbox.wait(Instant::now());
        assert_eq!(ids(&batch)[..2], [1, 2], "{:?}", batch.state);
        assert!(
            ids(&batch).contains(&299),
            "the newest image survives: {:?}",
            batch.state
        );
        let bytes: usize = batch.state.iter().map(|u| u.3).sum();
        assert!(batch.state.len() <= 6 && bytes <= 200, "{:?}", batch.state);
        let drops = inbox.drops();
        assert!(
            drops.state_superseded > 0 && drops.state_overflow > 0,
            "{drops:?}"
        );
        let dropped = drops.state_superseded + drops.state_overflow;
        assert_eq!(
            batch.state.len() as u64 + dropped,
            402,
            "every update is taken or counted"
        );
        // The queue's byte count starts again from zero once taken.
        inbox.push_state(Update(7, None, false, 100));
        assert_eq!(ids(&inbox.wait(Instant::now())), vec![7]);
    }

    #[test]
    fn an_update_larger_than_the_byte_bound_is_dropped_and_counted() {
        let inbox = inbox(8, 100);
        inbox.push_state(Update(1, None, true, 10));
        inbox.push_state(Update(2, Some(1), false, 1000));
        assert_eq!(ids(&inbox.wait(Instant::now())), vec![1]);
        assert_eq!(inbox.drops().state_overflow, 1);
    }

    #[test]
    fn a_waiting_worker_wakes_on_a_sweep_and_on_close() {
        let inbox: Arc<Inbox<Update, u32>> = Arc::new(Inbox::new(InboxLimits {
            max_updates: 4,
            max_bytes: 100,
        }));
        let worker = {
            let inbox = Arc::clone(&inbox);
            std::thread::spawn(move || {
                let far = Instant::now() + Duration::from_secs(30);
                let first = inbox.wait(far);
                let second = inbox.wait(far);
                (first.sweep, second.closed, Instant::now())
            })
        };
        std::thread::sleep(Duration::from_millis(50));
        inbox.put_sweep(7);
        std::thread::sleep(Duration::from_millis(50));
        let closed_at = Instant::now();
        inbox.close();
        let (sweep, closed, woke_at) = worker.join().unwrap();
        assert_eq!(sweep, Some(7));
        assert!(closed);
        assert!(woke_at - closed_at < Duration::from_secs(5));
    }
}
