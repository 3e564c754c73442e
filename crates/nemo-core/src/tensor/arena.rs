//! One buffer for all of a model's packed weights, on 2 MiB pages where the OS gives them.
//!
//! A frame reads every weight once, about 20 MB in f32: five thousand 4 KiB pages, more than
//! a core's TLB holds (Zen 3's L2 TLB: 2,048 entries, 8 MB), so every frame walks the page
//! tables again. When the weights come from DRAM (`nemo bench --cold`) the page tables come
//! from there too, and a product that reads one weight stream at a time (the encoder's
//! five-token tiles, `matmul.rs`) waits for each walk in turn. On 2 MiB pages the same
//! weights are ten pages. Each matrix starts on a 64-byte line, as its own `Vec` did; the
//! values are the same, so are the bits.
//!
//! The pages are asked for with `madvise(MADV_HUGEPAGE)` (transparent huge pages in their
//! default `madvise` mode) before the buffer is first written, so the page faults that fill
//! it can take whole 2 MiB pages. Where the OS says no, or is not Linux, the buffer is an
//! ordinary allocation and nothing else changes.

// An aligned allocation read through slices: what `Vec` does, with an alignment `Vec` cannot ask for.
#![allow(unsafe_code)]

use std::alloc::{Layout, alloc, dealloc, handle_alloc_error};
use std::ptr::NonNull;

/// Alignment and size granule of the buffer: one transparent huge page.
const HUGE_PAGE: usize = 2 << 20;

/// 4-byte words (f32 weights as their bits, bf16 pairs as they are), written once when built.
pub(crate) struct WeightArena {
    ptr: NonNull<u32>,
    words: usize,
    layout: Layout,
}

// SAFETY: the words are written only inside `new`, before the arena can be shared; after that
// it is only read.
unsafe impl Send for WeightArena {}
// SAFETY: as above: shared references only ever read.
unsafe impl Sync for WeightArena {}

impl std::fmt::Debug for WeightArena {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("WeightArena").field("words", &self.words).finish()
    }
}

impl WeightArena {
    /// `words` zeroed words, then `fill` writes them.
    pub(crate) fn new(words: usize, fill: impl FnOnce(&mut [u32])) -> Self {
        let bytes = (words.max(1) * 4).next_multiple_of(HUGE_PAGE);
        let Ok(layout) = Layout::from_size_align(bytes, HUGE_PAGE) else {
            // Only a size near usize::MAX fails here; a model's weights are megabytes.
            panic!("weight arena of {words} words: no such allocation");
        };
        // SAFETY: the layout's size is non-zero.
        let raw = unsafe { alloc(layout) };
        let Some(ptr) = NonNull::new(raw.cast::<u32>()) else { handle_alloc_error(layout) };
        advise_huge_pages(raw, bytes);
        // SAFETY: `bytes` bytes from `raw` are ours; zeroing them first touches each page
        // after the advice, and makes every word initialised before the slice below exists.
        let all = unsafe {
            raw.write_bytes(0, bytes);
            std::slice::from_raw_parts_mut(ptr.as_ptr(), words)
        };
        fill(all);
        Self { ptr, words, layout }
    }

    /// Words `offset..offset + len` as f32 (any bit pattern is an f32).
    pub(crate) fn f32s(&self, offset: usize, len: usize) -> &[f32] {
        assert!(offset.checked_add(len).is_some_and(|end| end <= self.words), "weight arena: words out of range");
        // SAFETY: in range (asserted), initialised in `new`, and f32 has u32's size and alignment.
        unsafe { std::slice::from_raw_parts(self.ptr.as_ptr().add(offset).cast::<f32>(), len) }
    }

    /// Words `offset..offset + len`.
    pub(crate) fn u32s(&self, offset: usize, len: usize) -> &[u32] {
        assert!(offset.checked_add(len).is_some_and(|end| end <= self.words), "weight arena: words out of range");
        // SAFETY: in range (asserted) and initialised in `new`.
        unsafe { std::slice::from_raw_parts(self.ptr.as_ptr().add(offset), len) }
    }
}

impl Drop for WeightArena {
    fn drop(&mut self) {
        // SAFETY: allocated in `new` with this layout, and freed only here.
        unsafe { dealloc(self.ptr.as_ptr().cast::<u8>(), self.layout) };
    }
}

/// Ask for transparent huge pages under `[start, start + bytes)` (a hint: a refusal changes
/// nothing but the page size).
#[cfg(target_os = "linux")]
fn advise_huge_pages(start: *mut u8, bytes: usize) {
    // SAFETY: the range is one allocation of ours, aligned to a page; madvise reads no memory.
    let _ = unsafe { libc::madvise(start.cast(), bytes, libc::MADV_HUGEPAGE) };
}

#[cfg(not(target_os = "linux"))]
fn advise_huge_pages(_start: *mut u8, _bytes: usize) {}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn an_arena_holds_what_it_was_filled_with() {
        let arena = WeightArena::new(40, |w| w.iter_mut().enumerate().for_each(|(i, v)| *v = (i as f32).to_bits()));
        assert_eq!(arena.f32s(3, 2), &[3.0, 4.0]);
        assert_eq!(arena.u32s(39, 1), &[39.0f32.to_bits()]);
        assert!(arena.f32s(40, 0).is_empty());
        assert_eq!(arena.ptr.as_ptr() as usize % HUGE_PAGE, 0, "not on a huge-page boundary");
    }

    #[test]
    #[should_panic(expected = "out of range")]
    fn words_past_the_end_are_refused() {
        let arena = WeightArena::new(8, |_| {});
        let _ = arena.f32s(7, 2);
    }
}
