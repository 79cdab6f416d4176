//! A global allocator that lets the kernel back large blocks with 2 MiB
//! pages (Linux transparent huge pages), as Embree does with its own
//! allocations (`os_malloc` advises them `MADV_HUGEPAGE`).
//!
//! Why: a bounce ray walks a 50 to 150 MB structure at random, and with
//! 4 KiB pages nearly every step down the tree lands on a page the TLB does
//! not hold (its second level reaches about 6 MiB), so each step waits on
//! a page walk as well as on the line. With 2 MiB pages the whole
//! structure fits in the TLB. Where the system's setting is `madvise`
//! (a common default; see `/sys/kernel/mm/transparent_hugepage/enabled`) nothing
//! gets huge pages unless it asks, so without this Embree's trees sit in
//! huge pages and ours do not.
//!
//! The library does not install it: the choice of allocator belongs to the
//! program, and the `gridtrace` binary makes it.

use std::alloc::{GlobalAlloc, Layout, System};

/// Blocks at least this large get mappings of their own, on 2 MiB
/// boundaries, advised for huge pages; smaller ones go to the system
/// allocator (rounding them to whole 2 MiB pages would waste more than a
/// huge page saves).
pub const HUGE_BLOCK_MIN: usize = 8 << 20;

/// The size of a transparent huge page on x86-64 (and the usual one on
/// AArch64 with 4 KiB base pages).
const HUGE_PAGE: usize = 2 << 20;

/// [`System`] for small blocks; on Linux, a large block
/// ([`HUGE_BLOCK_MIN`] bytes or more) is an anonymous mapping of its own
/// that starts on a 2 MiB boundary, spans whole 2 MiB pages, and is advised
/// `MADV_HUGEPAGE` before anything touches it (the kernel picks a page's
/// size when it first faults it in, so the advice must come first).
///
/// Growing a large block moves its pages, never its bytes: `mremap` grows
/// it in place, or moves its page tables onto a fresh aligned mapping
/// (huge pages stay huge because both ends are aligned). So a growing
/// `Vec` is never resident twice, as it would be if each growth copied.
///
/// Invariant: a large block of `size` bytes is exactly the mapping
/// `[block, block + round_up(size, HUGE_PAGE))`, so `dealloc` and `realloc`
/// know its extent from the caller's layout alone. The advice is only a
/// hint: where huge pages are off the mapping is ordinary memory.
#[derive(Clone, Copy, Debug, Default)]
pub struct HugePageAlloc;

/// Whether a block of this layout is one of ours: large, on Linux, and
/// with an alignment a 2 MiB boundary satisfies.
fn is_large(size: usize, align: usize) -> bool {
    cfg!(target_os = "linux") && size >= HUGE_BLOCK_MIN && align <= HUGE_PAGE
}

// SAFETY: a small block is `System`'s from `alloc` to `dealloc`; a large
// one is a mapping made by `map_aligned` whose extent the layout gives
// (the invariant above), large enough and aligned for the caller's layout.
unsafe impl GlobalAlloc for HugePageAlloc {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        if is_large(layout.size(), layout.align()) {
            return large::map_aligned(layout.size());
        }
        // SAFETY: the caller's contract is `System`'s.
        unsafe { System.alloc(layout) }
    }

    unsafe fn alloc_zeroed(&self, layout: Layout) -> *mut u8 {
        if is_large(layout.size(), layout.align()) {
            // Fresh anonymous pages read as zero: no touch, no memset.
            return large::map_aligned(layout.size());
        }
        // SAFETY: as above.
        unsafe { System.alloc_zeroed(layout) }
    }

    unsafe fn dealloc(&self, block: *mut u8, layout: Layout) {
        if is_large(layout.size(), layout.align()) {
            // SAFETY: `block` is our mapping of this size (the invariant).
            return unsafe { large::unmap(block, layout.size()) };
        }
        // SAFETY: as above.
        unsafe { System.dealloc(block, layout) }
    }

    unsafe fn realloc(&self, block: *mut u8, layout: Layout, new_size: usize) -> *mut u8 {
        let (old_large, new_large) = (
            is_large(layout.size(), layout.align()),
            is_large(new_size, layout.align()),
        );
        if old_large && new_large {
            // SAFETY: `block` is our mapping of `layout.size()` bytes.
            return unsafe { large::remap(block, layout.size(), new_size) };
        }
        if !old_large && !new_large {
            // SAFETY: small before and after: `System`'s block throughout.
            return unsafe { System.realloc(block, layout, new_size) };
        }
        // Across the threshold: a fresh block and a copy of at most
        // HUGE_BLOCK_MIN bytes (the small side).
        // SAFETY: the caller guarantees `new_size` with `layout`'s
        // alignment is a valid layout.
        let new_layout = unsafe { Layout::from_size_align_unchecked(new_size, layout.align()) };
        // SAFETY: `new_layout` has a non-zero size.
        let moved = unsafe { self.alloc(new_layout) };
        if !moved.is_null() {
            // SAFETY: distinct live blocks, each at least this long; the old
            // one is ours with `layout`.
            unsafe {
                std::ptr::copy_nonoverlapping(block, moved, layout.size().min(new_size));
                self.dealloc(block, layout);
            }
        }
        moved
    }
}

/// The mapping of `size` bytes: whole huge pages.
fn extent(size: usize) -> usize {
    size.next_multiple_of(HUGE_PAGE)
}

#[cfg(target_os = "linux")]
mod large {
    use super::{HUGE_PAGE, extent};
    use std::ptr::null_mut;

    /// A fresh anonymous mapping of `extent(size)` bytes on a 2 MiB
    /// boundary, advised for huge pages; null if the system refuses.
    pub fn map_aligned(size: usize) -> *mut u8 {
        let Some(len) = size.checked_next_multiple_of(HUGE_PAGE) else {
            return null_mut();
        };
        let Some(padded) = len.checked_add(HUGE_PAGE) else {
            return null_mut();
        };
        // SAFETY: a new private anonymous mapping overlaps nothing.
        let raw = unsafe {
            libc::mmap(
                null_mut(),
                padded,
                libc::PROT_READ | libc::PROT_WRITE,
                libc::MAP_PRIVATE | libc::MAP_ANONYMOUS | libc::MAP_NORESERVE,
                -1,
                0,
            )
        };
        if raw == libc::MAP_FAILED {
            return null_mut();
        }
        // Keep the aligned `len` bytes inside the padded mapping; give back
        // the head and the tail (either may be empty).
        let raw = raw as usize;
        let start = raw.next_multiple_of(HUGE_PAGE);
        // SAFETY: both ranges are ours, page-aligned and outside the kept
        // block.
        unsafe {
            if start > raw {
                libc::munmap(raw as *mut libc::c_void, start - raw);
            }
            let tail = raw + padded - (start + len);
            if tail > 0 {
                libc::munmap((start + len) as *mut libc::c_void, tail);
            }
            // A hint: refused (huge pages off), the pages stay 4 KiB.
            libc::madvise(start as *mut libc::c_void, len, libc::MADV_HUGEPAGE);
        }
        start as *mut u8
    }

    /// Returns a block made by [`map_aligned`] for `size` bytes.
    ///
    /// # Safety
    /// `block` is such a mapping, not used afterwards.
    pub unsafe fn unmap(block: *mut u8, size: usize) {
        // SAFETY (caller): the whole mapping is ours.
        unsafe { libc::munmap(block.cast(), extent(size)) };
    }

    /// Resizes a block made by [`map_aligned`] from `old` to `new` bytes,
    /// keeping its contents and its alignment; null (the block untouched)
    /// if the system refuses.
    ///
    /// # Safety
    /// `block` is such a mapping of `old` bytes.
    pub unsafe fn remap(block: *mut u8, old: usize, new: usize) -> *mut u8 {
        let (old_len, Some(new_len)) = (extent(old), new.checked_next_multiple_of(HUGE_PAGE)) else {
            return null_mut();
        };
        if new_len <= old_len {
            if new_len < old_len {
                // SAFETY (caller): the tail is ours and holds nothing kept.
                unsafe { libc::munmap(block.add(new_len).cast(), old_len - new_len) };
            }
            return block;
        }
        // In place, the mapping grows as itself, so its advice covers the
        // new part (the test checks the flag to the block's end).
        // SAFETY (caller): growing our own mapping where the address
        // space after it is free (no MREMAP_MAYMOVE: fails rather than
        // move).
        let grown = unsafe { libc::mremap(block.cast(), old_len, new_len, 0) };
        if grown != libc::MAP_FAILED {
            return block;
        }
        // Elsewhere: a fresh aligned mapping, then the old pages moved onto
        // its start (MREMAP_FIXED replaces what is there), page tables and
        // all; the rest of the fresh mapping stays fresh.
        let fresh = map_aligned(new);
        if fresh.is_null() {
            return null_mut();
        }
        // SAFETY (caller and `map_aligned`): both mappings are ours, both
        // ranges page-aligned, and they do not overlap.
        let moved = unsafe {
            libc::mremap(
                block.cast(),
                old_len,
                old_len,
                libc::MREMAP_MAYMOVE | libc::MREMAP_FIXED,
                fresh as *mut libc::c_void,
            )
        };
        if moved == libc::MAP_FAILED {
            // SAFETY: `fresh` is ours and unused; the old block is intact.
            unsafe { libc::munmap(fresh.cast(), new_len) };
            return null_mut();
        }
        fresh
    }
}

/// Off Linux no block is large ([`is_large`]), so these are never called.
#[cfg(not(target_os = "linux"))]
mod large {
    pub fn map_aligned(_: usize) -> *mut u8 {
        unreachable!("large blocks are Linux's")
    }
    pub unsafe fn unmap(_: *mut u8, _: usize) {
        unreachable!("large blocks are Linux's")
    }
    pub unsafe fn remap(_: *mut u8, _: usize, _: usize) -> *mut u8 {
        unreachable!("large blocks are Linux's")
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[cfg(target_os = "linux")]
    #[test]
    fn blocks_keep_their_contents_across_growth_into_and_out_of_large() {
        let a = HugePageAlloc;
        let fill = |p: *mut u8, n: usize| (0..n).for_each(|i| unsafe { *p.add(i) = (i % 251) as u8 });
        let check = |p: *const u8, n: usize| (0..n).all(|i| unsafe { *p.add(i) } == (i % 251) as u8);
        let small = Layout::from_size_align(4096, 64).unwrap();
        unsafe {
            let p = a.alloc(small);
            fill(p, small.size());
            // Small into large, large to larger, then back to small; the
            // caller's alignment kept throughout.
            let big = HUGE_BLOCK_MIN + 12345;
            let q = a.realloc(p, small, big);
            assert!(!q.is_null() && (q as usize).is_multiple_of(HUGE_PAGE));
            assert!(check(q, small.size()));
            fill(q, big);
            // Growth where the address space after the block is taken: a
            // guard page there, unless something (another test's memory)
            // already is. The pages must move to a fresh aligned mapping.
            let after = q as usize + extent(big);
            let guard = libc::mmap(
                after as *mut libc::c_void,
                4096,
                libc::PROT_NONE,
                libc::MAP_PRIVATE | libc::MAP_ANONYMOUS | libc::MAP_FIXED_NOREPLACE,
                -1,
                0,
            );
            let guarded = guard != libc::MAP_FAILED;
            assert!(
                guard as usize == after
                    || !guarded && std::io::Error::last_os_error().raw_os_error() == Some(libc::EEXIST),
                "the guard page lands right after the block, or that page is already taken"
            );
            let big_layout = Layout::from_size_align(big, 64).unwrap();
            let r = a.realloc(q, big_layout, 2 * big);
            if guarded {
                libc::munmap(guard, 4096);
            }
            assert!(!r.is_null() && r != q && (r as usize).is_multiple_of(HUGE_PAGE));
            assert!(check(r, big));
            fill(r, 2 * big);
            // Shrunk in place, then grown in place into the space the
            // shrink gave back.
            let two = Layout::from_size_align(2 * big, 64).unwrap();
            let shrunk = a.realloc(r, two, big);
            assert_eq!(shrunk, r);
            let regrown = a.realloc(shrunk, big_layout, 2 * big);
            assert_eq!(regrown, r);
            assert!(check(regrown, big));
            fill(regrown, 2 * big);
            let r = regrown;
            let s = a.realloc(r, two, 1000);
            assert!(!s.is_null() && (s as usize).is_multiple_of(64));
            assert!(check(s, 1000));
            a.dealloc(s, Layout::from_size_align(1000, 64).unwrap());
            let z = a.alloc_zeroed(big_layout);
            assert!((z as usize).is_multiple_of(HUGE_PAGE));
            assert!((0..big).all(|i| *z.add(i) == 0));
            a.dealloc(z, big_layout);
        }
    }

    #[cfg(target_os = "linux")]
    #[test]
    fn a_large_block_is_advised_and_a_small_one_is_not() {
        // The advice shows in /proc/self/smaps as the mapping's `hg` flag
        // (VM_HUGEPAGE), whatever the system's huge-page setting.
        let advised = |p: *mut u8| {
            let smaps = std::fs::read_to_string("/proc/self/smaps").unwrap();
            let addr = p as usize;
            let mut inside = false;
            for line in smaps.lines() {
                if let Some((range, _)) = line.split_once(' ')
                    && let Some((lo, hi)) = range.split_once('-')
                    && let (Ok(lo), Ok(hi)) = (usize::from_str_radix(lo, 16), usize::from_str_radix(hi, 16))
                {
                    inside = (lo..hi).contains(&addr);
                } else if inside && let Some(flags) = line.strip_prefix("VmFlags:") {
                    return flags.split_whitespace().any(|f| f == "hg");
                }
            }
            panic!("block {addr:#x} not in any mapping");
        };
        let a = HugePageAlloc;
        let large = Layout::from_size_align(HUGE_BLOCK_MIN, 64).unwrap();
        let small = Layout::from_size_align(HUGE_BLOCK_MIN / 2, 64).unwrap();
        unsafe {
            let (l, s) = (a.alloc(large), a.alloc(small));
            assert!(advised(l), "a block of HUGE_BLOCK_MIN bytes is advised");
            assert!(!advised(s), "a block under HUGE_BLOCK_MIN is not");
            // Grown (in place or moved), the new part is advised too.
            let g = a.realloc(l, large, 3 * HUGE_BLOCK_MIN);
            assert!(
                advised(g.add(3 * HUGE_BLOCK_MIN - 1)),
                "a grown block is advised to its end"
            );
            a.dealloc(g, Layout::from_size_align(3 * HUGE_BLOCK_MIN, 64).unwrap());
            a.dealloc(s, small);
        }
    }
}
