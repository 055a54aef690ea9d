//! Sensor inputs and file formats: rosbag2 I/O (corrupt bags, interop with `rosbags`), CDR
//! against an independent serializer, the `.msg` definitions, point-cloud decoding, TF, map
//! rasters, the front end and the nuScenes converter; properties of the decoders over generated
//! inputs.

#[path = "../support/mod.rs"]
mod support;

mod bag_corrupt;
mod bag_interop;
mod cdr_interop;
mod frontend;
mod kitti_convert;
mod map_raster;
#[macro_use]
mod msg_definitions;
mod nuscenes_convert;
mod pointcloud_interop;
mod properties;
mod tf_buffer;

use std::alloc::{GlobalAlloc, Layout, System};

/// The system allocator, refusing (so aborting the test binary) any single allocation over
/// 1 GiB: no decoder may size a buffer by what a file claims rather than what it holds.
struct CappedAllocator;

const MAX_ALLOCATION_BYTES: usize = 1 << 30;

// SAFETY: forwards to the system allocator; a refused request returns null, as allowed.
unsafe impl GlobalAlloc for CappedAllocator {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        if layout.size() > MAX_ALLOCATION_BYTES {
            return std::ptr::null_mut();
        }
        System.alloc(layout)
    }

    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
        System.dealloc(ptr, layout)
    }

    unsafe fn realloc(&self, ptr: *mut u8, layout: Layout, new_size: usize) -> *mut u8 {
        if new_size > MAX_ALLOCATION_BYTES {
            return std::ptr::null_mut();
        }
        System.realloc(ptr, layout, new_size)
    }
}

#[global_allocator]
static ALLOCATOR: CappedAllocator = CappedAllocator;
