//! Whether work may be spread over rayon's thread pool.
//!
//! On by default. Off when the environment variable `REFEXP_PARALLEL` is `0` (read once, at
//! the first call) or after [`set_enabled`]`(false)`. Results never depend on it.

use std::sync::atomic::{AtomicU8, Ordering};

const UNKNOWN: u8 = 0;
const ON: u8 = 1;
const OFF: u8 = 2;

static STATE: AtomicU8 = AtomicU8::new(UNKNOWN);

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
