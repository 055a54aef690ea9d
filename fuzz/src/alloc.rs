//! The allocator of every fuzz target: the system one, aborting on any single allocation
//! above [`MAX_ALLOCATION_BYTES`]. libFuzzer's `-malloc_limit_mb` needs a sanitizer's malloc
//! hooks, which a build without a sanitizer lacks, and `-rss_limit_mb` only sees memory that is
//! touched; this catches an allocation sized by what an input claims rather than what it holds
//! when it is made. The abort is a crash to libFuzzer, which saves the input.

use std::alloc::{GlobalAlloc, Layout, System};
use std::io::Write;

/// 1 GiB: twice the largest limit the crate sets on anything it reads (512 MiB for a bag
/// message, a point cloud's data or an image decoder), and far beyond any fuzz input.
pub const MAX_ALLOCATION_BYTES: usize = 1 << 30;

pub struct CappedAllocator;

impl CappedAllocator {
    fn check(size: usize) {
        if size > MAX_ALLOCATION_BYTES {
            // No formatting: that would allocate.
            let _ = std::io::stderr().write_all(b"==fuzz== single allocation above 1 GiB\n");
            std::process::abort();
        }
    }
}

unsafe impl GlobalAlloc for CappedAllocator {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        Self::check(layout.size());
        unsafe { System.alloc(layout) }
    }

    unsafe fn alloc_zeroed(&self, layout: Layout) -> *mut u8 {
        Self::check(layout.size());
        unsafe { System.alloc_zeroed(layout) }
    }

    unsafe fn realloc(&self, ptr: *mut u8, layout: Layout, new_size: usize) -> *mut u8 {
        Self::check(new_size);
        unsafe { System.realloc(ptr, layout, new_size) }
    }

    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
        unsafe { System.dealloc(ptr, layout) }
    }
}

#[global_allocator]
static ALLOCATOR: CappedAllocator = CappedAllocator;
