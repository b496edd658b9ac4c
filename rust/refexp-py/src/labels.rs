//! The labels of recent calls, kept by the `str` object given. A robot's detector hands over
//! the same few `str` objects (its class names) frame after frame, so each is read, put in
//! display form and keyed once ([`refexp::grammar::label::Label`]), not once per call.
//!
//! An entry holds a reference to its `str`: while it is kept, no other object can have its
//! address, so the address finds it. `str` is immutable, so the label stays true. The entries
//! are dropped all at once when [`KEPT_LABELS`] are held (labels made anew on every call cost
//! one insertion each, and memory stays bounded). The lock is taken only with the GIL held,
//! so it is never held by another thread across `os.fork()`.

use std::sync::{Mutex, MutexGuard, PoisonError};

use pyo3::prelude::*;
use pyo3::types::PyString;
use refexp::grammar::label::Label;
use rustc_hash::FxHashMap;

/// How many `str` objects are kept before the entries are dropped.
pub const KEPT_LABELS: usize = 256;

struct Kept {
    /// Holds the object, and so its address.
    _text: Py<PyString>,
    label: Label,
}

type Book = FxHashMap<usize, Kept>;

static BOOK: Mutex<Option<Book>> = Mutex::new(None);

fn book() -> MutexGuard<'static, Option<Book>> {
    // A panic while the lock was held leaves a map that is still whole.
    BOOK.lock().unwrap_or_else(PoisonError::into_inner)
}

/// The label of `text`, kept or made (None when the `str` cannot be read as UTF-8, such as a
/// lone surrogate).
pub fn label_of(text: &Bound<'_, PyString>) -> Option<Label> {
    let at = text.as_ptr() as usize;
    if let Some(kept) = book().as_ref().and_then(|b| b.get(&at)) {
        return Some(kept.label.clone());
    }
    let label = Label::new(&text.to_cow().ok()?);
    let dropped = {
        let mut guard = book();
        let b = guard.get_or_insert_with(FxHashMap::default);
        let full = (b.len() >= KEPT_LABELS).then(|| std::mem::take(b));
        b.insert(
            at,
            Kept {
                _text: text.clone().unbind(),
                label: label.clone(),
            },
        );
        full
    };
    // Dropped outside the lock: each releases its `str`.
    drop(dropped);
    Some(label)
}
