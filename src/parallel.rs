//! The one parallel loop of the crate: independent jobs over a fixed number of worker threads,
//! results in the order of the inputs (so a result never depends on the thread count).

use std::sync::atomic::{AtomicUsize, Ordering};
use std::sync::{Mutex, mpsc};

/// The number of worker threads a stage uses by default: the cores this process may use.
pub fn available_threads() -> usize {
    std::thread::available_parallelism().map_or(1, |n| n.get())
}

/// `f` applied to every item, `threads` items at a time (at least one, at most `items.len()`),
/// the results in the order of `items`. `on_done` is called on the calling thread with each
/// result as soon as it is ready (for a progress bar).
pub fn map_ordered<T: Sync, R: Send>(
    items: &[T],
    threads: usize,
    f: impl Fn(&T) -> R + Sync,
    mut on_done: impl FnMut(&R),
) -> Vec<R> {
    let next = AtomicUsize::new(0);
    let results: Mutex<Vec<Option<R>>> = Mutex::new((0..items.len()).map(|_| None).collect());
    let (tx, rx) = mpsc::channel::<usize>();
    std::thread::scope(|s| {
        for _ in 0..threads.clamp(1, items.len().max(1)) {
            let tx = tx.clone();
            let (next, results, f) = (&next, &results, &f);
            s.spawn(move || {
                loop {
                    let i = next.fetch_add(1, Ordering::Relaxed);
                    if i >= items.len() {
                        break;
                    }
                    let r = f(&items[i]);
                    results.lock().expect("no worker panics while holding the lock")[i] = Some(r);
                    let _ = tx.send(i);
                }
            });
        }
        drop(tx);
        for i in rx {
            let done = results.lock().expect("no worker panics while holding the lock");
            if let Some(r) = &done[i] {
                on_done(r);
            }
        }
    });
    results.into_inner().expect("workers finished").into_iter().map(|r| r.expect("every item done")).collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn results_keep_the_input_order_at_any_thread_count() {
        let items: Vec<u64> = (0..37).collect();
        for threads in [0, 1, 2, 5, 100] {
            let mut seen = Vec::new();
            let out = map_ordered(&items, threads, |&x| x * x, |&r| seen.push(r));
            assert_eq!(out, items.iter().map(|x| x * x).collect::<Vec<_>>());
            seen.sort_unstable();
            assert_eq!(seen, out);
        }
        assert!(map_ordered(&[] as &[u8], 2, |&x| x, |_| ()).is_empty());
    }
}
