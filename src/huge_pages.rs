//! A global allocator that lets the kernel back large blocks with 2 MiB
//! pages (Linux transparent huge pages), as Embree does with its own
//! allocations (`os_malloc` advises them `MADV_HUGEPAGE`).
//!
//! Why: a bounce ray walks a 50 to 150 MB structure at random, and with
//! 4 KiB pages nearly every step down the tree lands on a page the TLB does
//! not hold (its second level reaches about 6 MiB), so each step waits on
//! a page walk as well as on the line. With 2 MiB pages the whole
//! structure fits in the TLB. Where the system's setting is `madvise`
//! (Debian's default, and this machine's) nothing gets huge pages unless it
//! asks, so without this Embree's trees sit in huge pages and ours do not.
//!
//! The library does not install it: the choice of allocator belongs to the
//! program, and the `gridtrace` binary makes it.

use std::alloc::{GlobalAlloc, Layout, System};

/// The size of a transparent huge page on x86-64.
const HUGE_PAGE: usize = 2 << 20;

/// Blocks at least this large are aligned, sized and advised for huge
/// pages. Smaller ones go to the system allocator untouched: rounding them
/// would waste more than a huge page could save.
pub const HUGE_BLOCK_MIN: usize = 4 * HUGE_PAGE;

/// [`System`], except that a block of [`HUGE_BLOCK_MIN`] bytes or more
/// starts on a 2 MiB boundary, spans whole 2 MiB pages, and is advised
/// `MADV_HUGEPAGE` before anything touches it (the kernel picks the page
/// size when a page is first faulted in, so the advice must come first).
///
/// Invariant: a block's layout is rounded the same way in `alloc`,
/// `dealloc` and `realloc` ([`HugePageAlloc::system_layout`]), so the
/// system allocator always frees a block with the layout it made it with.
/// The advice is only a hint: where huge pages are off, or off Linux, the
/// blocks are ordinary memory.
#[derive(Clone, Copy, Debug, Default)]
pub struct HugePageAlloc;

impl HugePageAlloc {
    /// The layout the system allocator is asked for: the caller's own, or
    /// for a large block its size rounded up to whole huge pages and its
    /// alignment raised to one. `None` when the rounding overflows.
    fn system_layout(layout: Layout) -> Option<Layout> {
        if layout.size() < HUGE_BLOCK_MIN {
            return Some(layout);
        }
        let size = layout.size().checked_next_multiple_of(HUGE_PAGE)?;
        Layout::from_size_align(size, layout.align().max(HUGE_PAGE)).ok()
    }
}

// SAFETY: every block comes from `System` with the layout `system_layout`
// gives, and goes back to it with the same layout; that layout is at least
// as large and as aligned as the caller's, so the block satisfies it.
unsafe impl GlobalAlloc for HugePageAlloc {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        let Some(sys) = Self::system_layout(layout) else {
            return std::ptr::null_mut();
        };
        // SAFETY: `sys` has a non-zero size, as the caller's layout has.
        let block = unsafe { System.alloc(sys) };
        if layout.size() >= HUGE_BLOCK_MIN && !block.is_null() {
            advise_huge(block, sys.size());
        }
        block
    }

    unsafe fn dealloc(&self, block: *mut u8, layout: Layout) {
        let sys = Self::system_layout(layout).expect("a layout that was allocated rounds without overflow");
        // SAFETY: `block` was allocated by `alloc` with this layout, so by
        // `System` with `sys`.
        unsafe { System.dealloc(block, sys) }
    }

    unsafe fn realloc(&self, block: *mut u8, layout: Layout, new_size: usize) -> *mut u8 {
        if layout.size() < HUGE_BLOCK_MIN && new_size < HUGE_BLOCK_MIN {
            // SAFETY: small before and after, so `System` made the block
            // with the caller's layout and may grow it in place.
            return unsafe { System.realloc(block, layout, new_size) };
        }
        // Into, out of or between large blocks: a fresh block (advised
        // before the copy touches it), the contents, the old one freed.
        // SAFETY: the caller guarantees `new_size` with `layout`'s
        // alignment is a valid layout.
        let new_layout = unsafe { Layout::from_size_align_unchecked(new_size, layout.align()) };
        // SAFETY: `new_layout` has a non-zero size.
        let new_block = unsafe { self.alloc(new_layout) };
        if !new_block.is_null() {
            // SAFETY: both blocks hold at least the smaller size and are
            // distinct allocations; the old one was ours with `layout`.
            unsafe {
                std::ptr::copy_nonoverlapping(block, new_block, layout.size().min(new_size));
                self.dealloc(block, layout);
            }
        }
        new_block
    }
}

/// Asks the kernel to back `[start, start + len)` with huge pages.
fn advise_huge(start: *mut u8, len: usize) {
    #[cfg(target_os = "linux")]
    // SAFETY: the range is one live block of ours; `madvise` with
    // MADV_HUGEPAGE changes only how it is paged in, never its contents,
    // and a refusal (huge pages off) leaves ordinary pages.
    unsafe {
        libc::madvise(start.cast(), len, libc::MADV_HUGEPAGE);
    }
    #[cfg(not(target_os = "linux"))]
    let _ = (start, len);
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn large_blocks_are_whole_aligned_huge_pages_and_small_ones_untouched() {
        let small = Layout::from_size_align(HUGE_BLOCK_MIN - 1, 8).unwrap();
        assert_eq!(HugePageAlloc::system_layout(small), Some(small));
        let large = Layout::from_size_align(HUGE_BLOCK_MIN + 1, 16).unwrap();
        let sys = HugePageAlloc::system_layout(large).unwrap();
        assert_eq!((sys.size(), sys.align()), (HUGE_BLOCK_MIN + HUGE_PAGE, HUGE_PAGE));
        let huge_align = Layout::from_size_align(HUGE_BLOCK_MIN, 2 * HUGE_PAGE).unwrap();
        assert_eq!(HugePageAlloc::system_layout(huge_align).unwrap().align(), 2 * HUGE_PAGE);
        let overflow = Layout::from_size_align(isize::MAX as usize - 64, 8).unwrap();
        assert_eq!(HugePageAlloc::system_layout(overflow), None);
    }

    #[test]
    fn blocks_keep_their_contents_across_growth_into_and_out_of_large() {
        let a = HugePageAlloc;
        let fill = |p: *mut u8, n: usize| (0..n).for_each(|i| unsafe { *p.add(i) = (i % 251) as u8 });
        let check = |p: *const u8, n: usize| (0..n).all(|i| unsafe { *p.add(i) } == (i % 251) as u8);
        let small = Layout::from_size_align(4096, 64).unwrap();
        unsafe {
            let p = a.alloc(small);
            fill(p, small.size());
            // Small into large: aligned to a huge page, contents kept.
            let big = HUGE_BLOCK_MIN + 12345;
            let q = a.realloc(p, small, big);
            assert!(!q.is_null());
            assert_eq!(q as usize % HUGE_PAGE, 0);
            assert!(check(q, small.size()));
            fill(q, big);
            // Large to larger, then back to small.
            let big_layout = Layout::from_size_align(big, 64).unwrap();
            let r = a.realloc(q, big_layout, 2 * big);
            assert_eq!(r as usize % HUGE_PAGE, 0);
            assert!(check(r, big));
            let s = a.realloc(r, Layout::from_size_align(2 * big, 64).unwrap(), 1000);
            assert!(check(s, 1000));
            assert_eq!(s as usize % 64, 0);
            a.dealloc(s, Layout::from_size_align(1000, 64).unwrap());
        }
    }
}
