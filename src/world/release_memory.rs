//! Hands the memory the set-up freed back to the operating system.
//!
//! glibc's allocator keeps freed memory for reuse: after building the walls (voxelization,
//! candidate-list scratch, the fill's lattice) it held about 27 bytes per particle of the 1M
//! bench (docs/performance.md) that the steps never reuse, resident for the whole run.

/// Returns the allocator's free pages to the system (glibc `malloc_trim`); a no-op on other
/// platforms.
pub fn release_freed_memory() {
    #[cfg(all(target_os = "linux", target_env = "gnu"))]
    {
        extern "C" {
            fn malloc_trim(pad: usize) -> std::ffi::c_int;
        }
        // SAFETY: malloc_trim takes no pointers; it only gives back pages the allocator holds
        // free, and is thread-safe.
        unsafe {
            malloc_trim(0);
        }
    }
}
