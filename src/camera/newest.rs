//! A producer on a thread of its own whose newest item wins: items travel through a
//! bounded(1) channel and a new one replaces the one nobody took yet, so a slow consumer never
//! sees an old frame and the producer never waits for it. The camera feed, the V4L2 device and
//! the simulated camera each run one. Stopping (or dropping the handle) ends the thread and
//! waits for it; the channel then reports itself disconnected.

use crossbeam_channel::{Receiver, Sender, TrySendError, bounded};
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};
use std::thread::JoinHandle;
use std::time::{Duration, Instant};

/// Longest sleep of a producer between looks at its stop flag.
const STOP_POLL: Duration = Duration::from_millis(20);

/// What one turn of a producer gives.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum Turn<T> {
    /// Hand this on (it replaces the item nobody took yet) and go on.
    Item(T),
    /// Hand this on, then end.
    Last(T),
    /// Nothing this time (a source that timed out): go on.
    Again,
    /// End without another item.
    Done,
}

/// The producer's view of its stop flag: to sleep until its next item is due.
pub struct Running(Arc<AtomicBool>);

impl Running {
    pub fn stopped(&self) -> bool {
        self.0.load(Ordering::Relaxed)
    }

    /// Sleeps until `due`, in short slices so that a stop is seen soon; false when stopped.
    pub fn sleep_until(&self, due: Instant) -> bool {
        while !self.stopped() {
            let left = due.saturating_duration_since(Instant::now());
            if left.is_zero() {
                return true;
            }
            std::thread::sleep(left.min(STOP_POLL));
        }
        false
    }
}

/// The handle of a newest-wins thread: its items, how many it handed on, and the stop.
pub struct NewestThread<T> {
    items: Receiver<T>,
    stop: Arc<AtomicBool>,
    handed_on: Arc<AtomicU64>,
    worker: Option<JoinHandle<()>>,
}

impl<T: Send + 'static> NewestThread<T> {
    /// Starts a thread named `name` that calls `produce` turn after turn until it says it is
    /// done or the handle is stopped.
    pub fn spawn<P>(name: &str, mut produce: P) -> std::io::Result<NewestThread<T>>
    where
        P: FnMut(&Running) -> Turn<T> + Send + 'static,
    {
        let (tx, items) = bounded::<T>(1);
        let drain = items.clone();
        let stop = Arc::new(AtomicBool::new(false));
        let running = Running(Arc::clone(&stop));
        let handed_on = Arc::new(AtomicU64::new(0));
        let count = Arc::clone(&handed_on);
        let thread = name.to_string();
        let worker = std::thread::Builder::new()
            .name(name.into())
            .spawn(move || {
                let why = loop {
                    if running.stopped() {
                        break "stopped";
                    }
                    let (item, last) = match produce(&running) {
                        Turn::Item(item) => (item, false),
                        Turn::Last(item) => (item, true),
                        Turn::Again => continue,
                        Turn::Done => break "its source ended",
                    };
                    if !publish(&tx, &drain, item) {
                        break "nobody takes its items";
                    }
                    count.fetch_add(1, Ordering::Relaxed);
                    if last {
                        break "its source ended";
                    }
                };
                let n = count.load(Ordering::Relaxed);
                tracing::debug!("{thread} ended ({why}) after {n} items");
            })?;
        Ok(NewestThread {
            items,
            stop,
            handed_on,
            worker: Some(worker),
        })
    }
}

impl<T> NewestThread<T> {
    /// The channel the items arrive on (for `crossbeam_channel::select!`).
    pub fn items(&self) -> &Receiver<T> {
        &self.items
    }

    /// Items handed on so far, taken or replaced.
    pub fn handed_on(&self) -> u64 {
        self.handed_on.load(Ordering::Relaxed)
    }

    /// Stops the thread and waits for it (at most one turn of the producer).
    pub fn stop(&mut self) {
        self.stop.store(true, Ordering::Relaxed);
        let _ = self.items.try_recv();
        if let Some(w) = self.worker.take() {
            let _ = w.join();
        }
    }
}

impl<T> Drop for NewestThread<T> {
    fn drop(&mut self) {
        self.stop();
    }
}

/// Sends `item`, dropping the one nobody took yet; false when nobody can receive any more.
fn publish<T>(tx: &Sender<T>, drain: &Receiver<T>, item: T) -> bool {
    match tx.try_send(item) {
        Ok(()) => true,
        Err(TrySendError::Full(item)) => {
            let _ = drain.try_recv();
            let _ = tx.try_send(item);
            true
        }
        Err(TrySendError::Disconnected(_)) => false,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const PATIENCE: Duration = Duration::from_secs(30);

    /// Sets its flag when dropped: the producer's captures go when its thread ends.
    struct Gone(Arc<AtomicBool>);

    impl Drop for Gone {
        fn drop(&mut self) {
            self.0.store(true, Ordering::SeqCst);
        }
    }

    /// Numbers 0, 1, 2, ... as fast as it can; `made` counts the ones handed on.
    fn counter(made: Arc<AtomicU64>, gone: Arc<AtomicBool>) -> NewestThread<u64> {
        let guard = Gone(gone);
        NewestThread::spawn("test-counter", move |_: &Running| {
            let _ = &guard;
            let n = made.load(Ordering::SeqCst);
            made.store(n + 1, Ordering::SeqCst);
            Turn::Item(n)
        })
        .unwrap()
    }

    #[test]
    fn a_slow_consumer_always_gets_the_newest_item() {
        let made = Arc::new(AtomicU64::new(0));
        let thread = counter(made.clone(), Arc::new(AtomicBool::new(false)));
        let mut last = None;
        for _ in 0..5 {
            // Slower than the producer: it makes many items meanwhile.
            let before = made.load(Ordering::SeqCst);
            while made.load(Ordering::SeqCst) < before + 50 {
                std::thread::sleep(Duration::from_millis(1));
            }
            assert!(thread.items().len() <= 1, "one item kept, not a queue");
            // Everything up to `made - 1` was counted after its hand-over began, so the item
            // waiting is at least the one before it.
            let floor = made.load(Ordering::SeqCst).saturating_sub(2);
            let item = thread.items().recv_timeout(PATIENCE).unwrap();
            assert!(
                item >= floor,
                "got {item}, an old one (at least {floor} was made)"
            );
            assert!(last.is_none_or(|l| item > l), "{item} after {last:?}");
            last = Some(item);
        }
    }

    #[test]
    fn dropping_the_handle_ends_the_thread() {
        let gone = Arc::new(AtomicBool::new(false));
        let thread = counter(Arc::new(AtomicU64::new(0)), gone.clone());
        thread.items().recv_timeout(PATIENCE).unwrap();
        let receiver = thread.items().clone();
        drop(thread);
        // The producer (and what it holds) goes only when its thread has returned.
        assert!(gone.load(Ordering::SeqCst), "the thread still runs");
        while receiver.try_recv().is_ok() {}
        assert_eq!(
            receiver.recv_timeout(PATIENCE),
            Err(crossbeam_channel::RecvTimeoutError::Disconnected)
        );
    }

    #[test]
    fn a_last_item_arrives_and_then_the_channel_closes() {
        let mut turns = [Turn::Again, Turn::Item(1), Turn::Last(2), Turn::Item(3)].into_iter();
        let thread = NewestThread::spawn("test-last", move |_: &Running| {
            turns.next().unwrap_or(Turn::Done)
        })
        .unwrap();
        let mut seen = Vec::new();
        while let Ok(item) = thread.items().recv_timeout(PATIENCE) {
            seen.push(item);
        }
        // Newest wins: 1 may have been replaced by 2 before it was read.
        assert_eq!(seen.last(), Some(&2));
        assert!(seen == [1, 2] || seen == [2], "{seen:?}");
    }
}
