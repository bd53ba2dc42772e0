//! libtorch intra-op thread counts per thread. With libtorch's OpenMP backend the count is a
//! per-thread setting, but a thread's first parallel operation re-reads the process-wide value;
//! so each thread sets its count, runs one small parallel operation, and sets it again.

use tch::{Device, Kind, Tensor};

/// Gives the calling thread `n` libtorch intra-op threads (n ≥ 1).
pub fn set_torch_threads(n: usize) {
    let n = n.max(1) as i32;
    tch::set_num_threads(n);
    // Large enough to take libtorch's parallel path (and its lazy per-thread initialisation).
    let _ = Tensor::ones([1 << 18], (Kind::Float, Device::Cpu)).sum(Kind::Float);
    tch::set_num_threads(n);
}

/// The calling thread's libtorch intra-op thread count.
pub fn torch_threads() -> usize {
    tch::get_num_threads().max(1) as usize
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn threads_keep_their_own_count() {
        set_torch_threads(2);
        let other = std::thread::spawn(|| {
            set_torch_threads(1);
            torch_threads()
        })
        .join()
        .unwrap();
        assert_eq!(other, 1);
        assert_eq!(
            torch_threads(),
            2,
            "the other thread's setting must not leak into this one"
        );
    }
}
