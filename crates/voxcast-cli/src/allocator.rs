//! The C allocator's thresholds for a process that renders frame after frame.
//!
//! A frame allocates its image and scratch buffers (megabytes) and frees them at its end.
//! With glibc's defaults the heap's top is given back to the system when a frame frees it
//! and touched afresh by the next (on one thread: some 2 000 page faults per 512² frame,
//! 2–5 % of a small volume's frame), or the buffers are mapped and unmapped each time.
//! `voxcast` keeps up to [`TRIM_THRESHOLD`] of freed heap for the next frame and serves
//! requests below [`MMAP_THRESHOLD`] from the heap; larger ones (a volume) are still
//! mapped, and given back whole when freed. The price is resident memory that is kept
//! rather than returned: peak RSS of `voxcast bench` on ML 256³ (2 threads) rose from 80 to
//! 97 MB.
//!
//! This module holds the crate's one `unsafe` block, the `mallopt` call.
#![allow(unsafe_code)]

/// Requests from this size up are mapped on their own.
const MMAP_THRESHOLD: i32 = 64 << 20;
/// Free heap kept at the top rather than given back.
const TRIM_THRESHOLD: i32 = 128 << 20;

/// Sets the thresholds (glibc on Linux; elsewhere the allocator is left as it is). Call it
/// first thing, before any thread starts.
pub fn keep_frame_buffers() {
    #[cfg(all(target_os = "linux", target_env = "gnu"))]
    // SAFETY: mallopt only changes glibc's tuning parameters; it is called before any other
    // thread exists. A refused setting (return value 0) leaves the default, which is harmless.
    unsafe {
        libc::mallopt(libc::M_MMAP_THRESHOLD, MMAP_THRESHOLD);
        libc::mallopt(libc::M_TRIM_THRESHOLD, TRIM_THRESHOLD);
    }
    #[cfg(not(all(target_os = "linux", target_env = "gnu")))]
    let _ = (MMAP_THRESHOLD, TRIM_THRESHOLD);
}
