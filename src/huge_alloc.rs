//! The binary's global allocator (Linux): the system allocator, asking the kernel for
//! transparent huge pages (`madvise(MADV_HUGEPAGE)`) on every allocation of at least
//! [`HUGE_MIN`] bytes — the sparse factors, trees and meshes of large inputs. Where the
//! kernel's transparent huge pages are in `madvise` mode (the usual default) this takes
//! 512 times fewer page faults to first touch them (`remesh` of horse.ply subdivided to
//! 3.1M vertices: about 4% less time, the same peak memory within 1%); in `always` or `never`
//! mode it changes nothing. Small allocations go straight to the system allocator.

use std::alloc::{GlobalAlloc, Layout, System};

/// Allocations from this size are advised (two huge pages: smaller ones rarely hold a
/// whole aligned one).
pub const HUGE_MIN: usize = 4 << 20;

/// Transparent huge page size on x86-64 and most aarch64 kernels.
const HUGE_PAGE: usize = 2 << 20;

/// See the module documentation.
pub struct HugeAlloc;

/// Advises the huge-page-aligned part of `[p, p + size)` (a hint: failure is harmless).
fn advise(p: *mut u8, size: usize) {
    if p.is_null() || size < HUGE_MIN {
        return;
    }
    let start = (p as usize).div_ceil(HUGE_PAGE) * HUGE_PAGE;
    let end = (p as usize).saturating_add(size) / HUGE_PAGE * HUGE_PAGE;
    if end > start {
        // SAFETY: the range lies inside an allocation we own; `madvise` with
        // `MADV_HUGEPAGE` only changes how the kernel backs the pages, never their contents.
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

    /// `advise` never touches memory outside the block and accepts any pointer and size.
    #[test]
    fn advise_takes_any_range() {
        advise(std::ptr::null_mut(), 1 << 30);
        let mut v = vec![7u8; 5 * HUGE_PAGE + 123];
        advise(v.as_mut_ptr(), v.len());
        advise(v.as_mut_ptr().wrapping_add(1), HUGE_MIN);
        assert!(v.iter().all(|&b| b == 7));
    }
}
