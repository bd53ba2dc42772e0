//! Keeping freed tensor memory in the process.
//!
//! A learner step allocates and frees hundreds of tensors of 50–350 MB (the encoder's
//! activations over 16 × 101 frames). glibc serves every block above its mmap threshold
//! (at most 32 MB) with a fresh `mmap` and returns it on free, so each tensor pays page
//! faults and the kernel's zeroing on first touch: measured here, that doubled the cost of
//! the encoder's forward and backward (4.3 → 2.3 CPU s, docs/PERFORMANCE.md). Serving such
//! blocks from the heap and never trimming it lets the next step reuse pages that are
//! already mapped. glibc's per-thread arenas map big blocks whatever the settings, so one
//! arena serves every thread (call this before starting threads); the actors allocate little
//! per step, and bench train measured the same frames/s with one arena as with many. The
//! price: the resident size stays at the learner's peak.

use std::sync::Once;

/// Makes glibc keep freed memory for reuse instead of unmapping it (module header).
/// Process-wide, idempotent; a no-op outside glibc.
pub fn retain_freed_memory() {
    static ONCE: Once = Once::new();
    ONCE.call_once(|| {
        #[cfg(all(target_os = "linux", target_env = "gnu"))]
        // SAFETY: mallopt only changes allocator parameters; it is thread-safe in glibc.
        unsafe {
            libc::mallopt(libc::M_ARENA_MAX, 1);
            libc::mallopt(libc::M_MMAP_MAX, 0);
            libc::mallopt(libc::M_TRIM_THRESHOLD, i32::MAX);
        }
    });
}
