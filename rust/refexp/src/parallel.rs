//! Whether, and on which threads, work may run in parallel.
//!
//! * On by default. Off when the environment variable `REFEXP_PARALLEL` is `0` (read once, at
//!   the first call) or after [`set_enabled`]`(false)`. Results never depend on it.
//! * The work runs on refexp's own rayon pool. It has `REFEXP_NUM_THREADS` threads when that
//!   is set, otherwise one per core.
//! * The pool is fork-safe: a child process made by `fork()` inherits no threads, so the first
//!   parallel call in a new process builds a new pool. The parent's pool is left alone, never
//!   joined.

use std::sync::atomic::{AtomicU8, Ordering};
use std::sync::{Arc, Mutex};

use rayon::{ThreadPool, ThreadPoolBuilder};

const UNKNOWN: u8 = 0;
const ON: u8 = 1;
const OFF: u8 = 2;

static STATE: AtomicU8 = AtomicU8::new(UNKNOWN);

/// The pool and the process it was built in.
static POOL: Mutex<Option<(u32, Arc<ThreadPool>)>> = Mutex::new(None);

/// True when parallel work is allowed.
pub fn enabled() -> bool {
    match STATE.load(Ordering::Relaxed) {
        ON => true,
        OFF => false,
        _ => {
            let off = std::env::var("REFEXP_PARALLEL").is_ok_and(|v| v.trim() == "0");
            STATE.store(if off { OFF } else { ON }, Ordering::Relaxed);
            !off
        }
    }
}

/// Turns parallel work on or off for the whole process.
pub fn set_enabled(on: bool) {
    STATE.store(if on { ON } else { OFF }, Ordering::Relaxed);
}

/// Threads the pool gets: `REFEXP_NUM_THREADS` when it is a positive integer, else the cores.
pub fn threads() -> usize {
    std::env::var("REFEXP_NUM_THREADS")
        .ok()
        .and_then(|v| v.trim().parse::<usize>().ok())
        .filter(|&n| n > 0)
        .unwrap_or_else(|| std::thread::available_parallelism().map_or(1, |n| n.get()))
}

/// This process's pool, built on first use and again after a `fork()`. `None` when the
/// pool cannot be built (then callers run sequentially).
fn pool() -> Option<Arc<ThreadPool>> {
    let pid = std::process::id();
    let mut guard = POOL.lock().unwrap_or_else(|poisoned| poisoned.into_inner());
    if let Some((owner, pool)) = guard.as_ref() {
        if *owner == pid {
            return Some(Arc::clone(pool));
        }
    }
    // A pool inherited through fork() has no threads in this process: forget it (dropping it
    // would wait on threads that do not exist here) and build another.
    if let Some(old) = guard.take() {
        std::mem::forget(old);
    }
    let pool = ThreadPoolBuilder::new()
        .num_threads(threads())
        .thread_name(|i| format!("refexp-{i}"))
        .build()
        .ok()
        .map(Arc::new)?;
    *guard = Some((pid, Arc::clone(&pool)));
    Some(pool)
}

/// Runs `f` inside refexp's pool (so rayon's parallel iterators use it), or directly when
/// parallel work is off or no pool could be built.
pub fn install<R: Send>(f: impl FnOnce() -> R + Send) -> R {
    if !enabled() {
        return f();
    }
    match pool() {
        Some(p) => p.install(f),
        None => f(),
    }
}
