//! `agent::retain_freed_memory`: after it, a 256 MB block comes from the heap below the
//! program break, not from a fresh mapping, on the main thread and on a thread started later,
//! and a freed block is handed out again (its pages stay mapped). Without the call glibc maps
//! every block above 32 MB with `mmap`, so these checks fail.

#[cfg(all(target_os = "linux", target_env = "gnu"))]
fn main() {
    agent::retain_freed_memory();
    /// Allocates, touches and frees a block; returns its address and whether it lay in the heap.
    fn block() -> (usize, bool) {
        const SIZE: usize = 256 << 20;
        // SAFETY: malloc/free of a block we own; sbrk(0) only reads the program break.
        unsafe {
            let p = libc::malloc(SIZE);
            assert!(!p.is_null(), "malloc of 256 MB failed");
            std::ptr::write_bytes(p.cast::<u8>(), 1, SIZE);
            let brk = libc::sbrk(0) as usize;
            let addr = p as usize;
            libc::free(p);
            (addr, addr < brk)
        }
    }
    let (first, in_heap) = block();
    assert!(
        in_heap,
        "main thread: the block at {first:#x} is not in the heap"
    );
    let (again, _) = block();
    assert_eq!(first, again, "main thread: the freed block was not reused");
    let (other, in_heap) = std::thread::spawn(block).join().unwrap();
    assert!(
        in_heap,
        "other thread: the block at {other:#x} is not in the heap"
    );
    println!("retain_freed_memory: ok (block at {first:#x}, reused; other thread {other:#x})");
}

#[cfg(not(all(target_os = "linux", target_env = "gnu")))]
fn main() {}
