//! The allocator of the compiled module's own memory: mimalloc, which serves the engine's
//! many small, short-lived lists (candidates, phrases, scores) about a fifth faster than the
//! system allocator (`docs/performance.md`). Python's objects keep Python's allocator.
//!
//! A block is asked for by size alone wherever a plain block is aligned enough: every block
//! mimalloc hands out is aligned to a word at least (its block sizes are whole words, its
//! pages start aligned), and nearly every Rust value needs no more. mimalloc's aligned calls
//! (what the `mimalloc` crate makes of every allocation) send a block whose size is not a
//! power of two (24, 40, 48 bytes...) to an over-allocating path whenever its page's free
//! list is empty. Values aligned to more than a word take the aligned calls.

use std::alloc::{GlobalAlloc, Layout};

use libmimalloc_sys::{
    mi_free, mi_malloc, mi_malloc_aligned, mi_realloc, mi_realloc_aligned, mi_zalloc,
    mi_zalloc_aligned,
};

/// The alignment of every block mimalloc hands out.
const WORD: usize = std::mem::size_of::<usize>();

/// mimalloc, by size where a plain block is aligned enough (see the module docs).
pub struct Mimalloc;

// SAFETY: each call returns null (out of memory) or a block of at least the size asked for,
// aligned to a word (`mi_malloc`, `mi_zalloc`, `mi_realloc`: asked for only when the layout
// needs no more) or to the layout's alignment (the aligned calls), zeroed by the `zalloc`
// calls; `mi_realloc` keeps the contents up to the smaller size and frees the old block;
// `mi_free` frees a block from any of them.
unsafe impl GlobalAlloc for Mimalloc {
    #[inline]
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        // SAFETY: see the impl.
        unsafe {
            if layout.align() <= WORD {
                mi_malloc(layout.size())
            } else {
                mi_malloc_aligned(layout.size(), layout.align())
            }
        }
        .cast()
    }

    #[inline]
    unsafe fn alloc_zeroed(&self, layout: Layout) -> *mut u8 {
        // SAFETY: see the impl.
        unsafe {
            if layout.align() <= WORD {
                mi_zalloc(layout.size())
            } else {
                mi_zalloc_aligned(layout.size(), layout.align())
            }
        }
        .cast()
    }

    #[inline]
    unsafe fn dealloc(&self, ptr: *mut u8, _layout: Layout) {
        // SAFETY: `ptr` came from one of this allocator's calls (the caller's contract).
        unsafe { mi_free(ptr.cast()) }
    }

    #[inline]
    unsafe fn realloc(&self, ptr: *mut u8, layout: Layout, new_size: usize) -> *mut u8 {
        // SAFETY: `ptr` came from one of this allocator's calls with `layout` (the caller's
        // contract); the new block keeps its alignment.
        unsafe {
            if layout.align() <= WORD {
                mi_realloc(ptr.cast(), new_size)
            } else {
                mi_realloc_aligned(ptr.cast(), new_size, layout.align())
            }
        }
        .cast()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn blocks_are_aligned_sized_and_keep_their_contents() {
        let a = Mimalloc;
        for align in [1usize, 2, 4, 8, 16, 32, 64, 4096] {
            for size in [1usize, 3, 8, 24, 40, 48, 100, 1000, 5000, 70_000] {
                let Ok(layout) = Layout::from_size_align(size.max(align), align) else {
                    continue;
                };
                // SAFETY: a non-zero size; each block is freed once, with its layout.
                unsafe {
                    let p = a.alloc(layout);
                    assert!(
                        !p.is_null() && (p as usize).is_multiple_of(align),
                        "{layout:?}"
                    );
                    p.write_bytes(0xAB, layout.size());
                    let z = a.alloc_zeroed(layout);
                    assert!((z as usize).is_multiple_of(align), "{layout:?}");
                    assert!((0..layout.size()).all(|k| *z.add(k) == 0));
                    let q = a.realloc(p, layout, 2 * layout.size());
                    assert!((q as usize).is_multiple_of(align), "{layout:?}");
                    assert!((0..layout.size()).all(|k| *q.add(k) == 0xAB));
                    let grown = Layout::from_size_align(2 * layout.size(), align).unwrap();
                    a.dealloc(q, grown);
                    a.dealloc(z, layout);
                }
            }
        }
    }
}
