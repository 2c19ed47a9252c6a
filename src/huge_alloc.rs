//! The binary's global allocator (Linux): the system allocator, asking the kernel for
//! transparent huge pages (`madvise(MADV_HUGEPAGE)`) on every allocation of at least
//! [`HUGE_MIN`] bytes — the sparse factors, trees and meshes of large inputs. Where the
//! kernel's transparent huge pages are in `madvise` mode (the usual default) this takes
//! 512 times fewer page faults to first touch them (`remesh` of horse.ply subdivided to
//! 3.1M vertices: about 5% less time, peak memory 2% higher); in `never` mode it changes
//! nothing, in `always` mode only how hard the kernel tries (advised ranges may be
//! compacted on a fault, per the `defrag` setting). Smaller allocations are not advised
//! themselves, but may reuse heap memory a freed large one left advised.

use std::alloc::{GlobalAlloc, Layout, System};

/// Allocations from this size are advised (two huge pages: smaller ones rarely hold a
/// whole aligned one).
pub const HUGE_MIN: usize = 4 << 20;

/// Transparent huge page size on x86-64 and most aarch64 kernels.
const HUGE_PAGE: usize = 2 << 20;

/// See the module documentation.
pub struct HugeAlloc;

/// Advises the huge-page-aligned part of `[p, p + size)` (a hint: failure is harmless).
/// Callers pass an allocation they own; nothing outside `[p, p + size)` is advised, and no
/// arithmetic can overflow (the advice is skipped instead).
fn advise(p: *mut u8, size: usize) {
    if p.is_null() || size < HUGE_MIN {
        return;
    }
    let Some(start) = (p as usize).checked_next_multiple_of(HUGE_PAGE) else {
        return;
    };
    let Some(end) = (p as usize).checked_add(size) else {
        return;
    };
    let end = end / HUGE_PAGE * HUGE_PAGE;
    if end > start {
        // SAFETY: `madvise` with `MADV_HUGEPAGE` only changes how the kernel backs the pages
        // of the range (mapped or not: it fails on unmapped ones), never their contents; the
        // range lies within `[p, p + size)`.
        unsafe {
            libc::madvise(start as *mut libc::c_void, end - start, libc::MADV_HUGEPAGE);
        }
    }
}

// SAFETY: every method delegates to `System` with the same arguments; `advise` does not
// touch the memory.
unsafe impl GlobalAlloc for HugeAlloc {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        // SAFETY: the caller's contract, passed on.
        let p = unsafe { System.alloc(layout) };
        advise(p, layout.size());
        p
    }

    unsafe fn alloc_zeroed(&self, layout: Layout) -> *mut u8 {
        // SAFETY: as above.
        let p = unsafe { System.alloc_zeroed(layout) };
        advise(p, layout.size());
        p
    }

    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
        // SAFETY: as above.
        unsafe { System.dealloc(ptr, layout) }
    }

    unsafe fn realloc(&self, ptr: *mut u8, layout: Layout, new_size: usize) -> *mut u8 {
        // SAFETY: as above.
        let p = unsafe { System.realloc(ptr, layout, new_size) };
        advise(p, new_size);
        p
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Large blocks (advised) and small ones keep their contents through growth and
    /// zeroed allocation, under the allocator itself (the test binary's global one).
    #[test]
    fn large_and_small_blocks_keep_their_contents() {
        for n in [1000usize, HUGE_MIN / 8 + 12345, 3 * HUGE_MIN] {
            let mut v: Vec<u64> = (0..n as u64).collect();
            v.extend(0..n as u64); // realloc
            assert!(v[..n].iter().enumerate().all(|(i, &x)| x == i as u64));
            assert!(v[n..].iter().enumerate().all(|(i, &x)| x == i as u64));
            let z = vec![0u8; n * 8]; // alloc_zeroed
            assert!(z.iter().all(|&b| b == 0));
        }
    }

    /// `advise` accepts any pointer and size (null, unaligned, overflowing) and leaves the
    /// block's contents alone.
    #[test]
    fn advise_takes_any_range() {
        advise(std::ptr::null_mut(), 1 << 30);
        advise(usize::MAX as *mut u8, HUGE_MIN);
        advise((usize::MAX - HUGE_PAGE) as *mut u8, HUGE_MIN);
        let mut v = vec![7u8; 5 * HUGE_PAGE + 123];
        advise(v.as_mut_ptr(), v.len());
        advise(v.as_mut_ptr().wrapping_add(1), HUGE_MIN);
        assert!(v.iter().all(|&b| b == 7));
    }
}
