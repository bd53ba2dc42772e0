//! Finding the GPU. The PyTorch wheel splits libtorch into a CPU and a CUDA library, and the
//! linker's default `--as-needed` drops `libtorch_cuda.so` from our binaries because no symbol
//! of it is referenced (tch-rs issues #329, #980); libtorch then reports no CUDA even on a GPU
//! machine. Loading the library at run time registers its CUDA hooks, as `import torch` does.

use std::sync::OnceLock;

use tch::Device;

/// The first CUDA device, or why there is none (the message says how to fix it).
///
/// `libtorch_cuda.so` is looked up like any library: the binary's rpath (the project's
/// `.venv`) or `LD_LIBRARY_PATH` (a machine's own PyTorch, e.g.
/// `$(python3 -c 'import torch, os; print(os.path.dirname(torch.__file__))')/lib`).
pub fn cuda_device() -> Result<Device, String> {
    static LOADED: OnceLock<Result<(), String>> = OnceLock::new();
    LOADED.get_or_init(load_torch_cuda).clone()?;
    if tch::Cuda::is_available() {
        Ok(Device::Cuda(0))
    } else {
        Err(
            "libtorch's CUDA library is loaded but sees no CUDA device (no GPU or no NVIDIA \
             driver here)"
                .into(),
        )
    }
}

#[cfg(unix)]
fn load_torch_cuda() -> Result<(), String> {
    use libloading::os::unix::{Library, RTLD_GLOBAL, RTLD_NOW};
    // SAFETY: loading runs the library's static constructors (CUDA hook registration); it is
    // the library libtorch_cpu itself was built to load beside it.
    let lib = unsafe { Library::open(Some("libtorch_cuda.so"), RTLD_NOW | RTLD_GLOBAL) }.map_err(
        |e| {
            format!(
                "cannot load libtorch_cuda.so ({e}): install a CUDA build of torch 2.11.0 \
                 (tools/setup.sh does) or put its torch/lib folder on LD_LIBRARY_PATH"
            )
        },
    )?;
    // Stays loaded for the life of the process, as it would if it had been linked.
    std::mem::forget(lib);
    Ok(())
}

#[cfg(not(unix))]
fn load_torch_cuda() -> Result<(), String> {
    Ok(())
}

#[cfg(test)]
mod tests {
    #[test]
    fn answers_without_panicking_and_names_the_problem() {
        match super::cuda_device() {
            Ok(d) => assert!(d.is_cuda()),
            Err(e) => assert!(e.contains("CUDA") || e.contains("libtorch_cuda"), "{e}"),
        }
    }
}
