//! Handing freed heap memory back to the system.
//!
//! glibc's allocator keeps what is freed inside its heaps mapped, in every thread's arena. A
//! frame allocates and frees tens of MiB (tensors, sweeps, maps, pictures) on several threads,
//! so the node's resident size climbs in steps to each arena's high-water mark and stays
//! there: in the soak run 45 of its 143 MiB after 17 minutes were free memory
//! (`docs/reliability.md`), and a user watching the node's memory cannot tell that from a
//! leak. Trimming every few seconds returns those pages; a page used again costs one fault.

use std::time::Duration;

/// How often free heap memory is handed back.
pub const TRIM_PERIOD: Duration = Duration::from_secs(5);

/// Hands the heap's free pages back to the system; nothing where the allocator is not glibc's.
pub fn release_free_memory() {
    #[cfg(all(target_os = "linux", target_env = "gnu"))]
    // SAFETY: `malloc_trim` takes no pointers and locks each arena while it trims it.
    unsafe {
        libc::malloc_trim(0);
    }
}
