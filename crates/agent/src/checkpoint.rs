//! Checkpoint files: named tensors in safetensors format plus string metadata, with a checksum
//! over names and bytes so that a truncated or bit-flipped file is an error, not silently
//! different weights. Written to a temporary file and renamed, so a crash never leaves half a file.

use std::borrow::Cow;
use std::collections::HashMap;
use std::path::Path;

use safetensors::tensor::{Dtype, SafeTensors, View};
use tch::{Device, Kind, Tensor};

use crate::AgentError;

/// Metadata key holding the FNV-1a checksum (hex) of every tensor's name and bytes.
const CHECKSUM_KEY: &str = "checksum_fnv1a64";

/// One tensor's bytes on the host, as safetensors wants them.
struct Blob {
    dtype: Dtype,
    shape: Vec<usize>,
    data: Vec<u8>,
}

impl View for &Blob {
    fn dtype(&self) -> Dtype {
        self.dtype
    }
    fn shape(&self) -> &[usize] {
        &self.shape
    }
    fn data(&self) -> Cow<'_, [u8]> {
        Cow::Borrowed(&self.data)
    }
    fn data_len(&self) -> usize {
        self.data.len()
    }
}

fn err(path: &Path, reason: impl ToString) -> AgentError {
    AgentError::Checkpoint {
        path: path.display().to_string(),
        reason: reason.to_string(),
    }
}

fn dtype_of(kind: Kind) -> Option<Dtype> {
    Some(match kind {
        Kind::Float => Dtype::F32,
        Kind::Double => Dtype::F64,
        Kind::BFloat16 => Dtype::BF16,
        Kind::Int64 => Dtype::I64,
        Kind::Uint8 => Dtype::U8,
        Kind::Bool => Dtype::BOOL,
        _ => return None,
    })
}

fn kind_of(dtype: Dtype) -> Option<Kind> {
    Some(match dtype {
        Dtype::F32 => Kind::Float,
        Dtype::F64 => Kind::Double,
        Dtype::BF16 => Kind::BFloat16,
        Dtype::I64 => Kind::Int64,
        Dtype::U8 => Kind::Uint8,
        Dtype::BOOL => Kind::Bool,
        _ => return None,
    })
}

/// FNV-1a 64 over (name, bytes) pairs in name order.
fn checksum<'a>(items: impl Iterator<Item = (&'a str, &'a [u8])>) -> u64 {
    let mut h: u64 = 0xcbf29ce484222325;
    let mut eat = |bytes: &[u8]| {
        for &b in bytes {
            h ^= b as u64;
            h = h.wrapping_mul(0x100000001b3);
        }
    };
    for (name, data) in items {
        eat(name.as_bytes());
        eat(&[0]);
        eat(data);
    }
    h
}

/// Writes `tensors` (any device) and `meta` to `path` atomically.
pub(crate) fn write(
    path: &Path,
    tensors: &[(String, Tensor)],
    mut meta: HashMap<String, String>,
) -> Result<(), AgentError> {
    let mut blobs: Vec<(String, Blob)> = Vec::with_capacity(tensors.len());
    for (name, t) in tensors {
        let dtype = dtype_of(t.kind()).ok_or_else(|| {
            err(
                path,
                format!("tensor {name}: unsupported kind {:?}", t.kind()),
            )
        })?;
        let host = t.detach().to_device(Device::Cpu).contiguous();
        let numel = host.numel();
        let mut data = vec![0u8; numel * t.kind().elt_size_in_bytes()];
        host.f_copy_data_u8(&mut data, numel)?;
        let shape = host.size().iter().map(|&d| d as usize).collect();
        blobs.push((name.clone(), Blob { dtype, shape, data }));
    }
    blobs.sort_by(|a, b| a.0.cmp(&b.0));
    let sum = checksum(blobs.iter().map(|(n, b)| (n.as_str(), b.data.as_slice())));
    meta.insert(CHECKSUM_KEY.into(), format!("{sum:016x}"));
    let tmp = path.with_extension("safetensors.tmp");
    safetensors::tensor::serialize_to_file(
        blobs.iter().map(|(n, b)| (n.as_str(), b)),
        &Some(meta),
        &tmp,
    )
    .map_err(|e| match e {
        // Its Display is Debug ("IoError(Os { code: 28, … })"); the OS error reads better.
        safetensors::SafeTensorError::IoError(io) => err(&tmp, io),
        other => err(&tmp, other),
    })?;
    std::fs::rename(&tmp, path).map_err(|e| err(path, e))
}

/// Tensors by name and the string metadata of one file.
pub(crate) type Loaded = (HashMap<String, Tensor>, HashMap<String, String>);

/// Reads a file written by [`write`], verifying the checksum. Tensors land on `device`.
pub(crate) fn read(path: &Path, device: Device) -> Result<Loaded, AgentError> {
    let bytes = std::fs::read(path).map_err(|e| err(path, e))?;
    let st = SafeTensors::deserialize(&bytes)
        .map_err(|e| err(path, format!("not a valid safetensors file: {e}")))?;
    let (_, header) = SafeTensors::read_metadata(&bytes).map_err(|e| err(path, e))?;
    let meta = header.metadata().clone().unwrap_or_default();
    let stored = meta.get(CHECKSUM_KEY).ok_or_else(|| {
        err(
            path,
            "no checksum in the metadata (not an agent checkpoint)",
        )
    })?;
    let mut views = st.tensors();
    views.sort_by(|a, b| a.0.cmp(&b.0));
    let sum = checksum(views.iter().map(|(n, v)| (n.as_str(), v.data())));
    if format!("{sum:016x}") != *stored {
        return Err(err(
            path,
            format!(
                "checksum mismatch (stored {stored}, computed {sum:016x}): the file is corrupt"
            ),
        ));
    }
    let mut out = HashMap::with_capacity(views.len());
    for (name, v) in views {
        let kind = kind_of(v.dtype()).ok_or_else(|| {
            err(
                path,
                format!("tensor {name}: unsupported dtype {:?}", v.dtype()),
            )
        })?;
        let shape: Vec<i64> = v.shape().iter().map(|&d| d as i64).collect();
        let t = Tensor::f_from_data_size(v.data(), &shape, kind)?.to_device(device);
        out.insert(name, t);
    }
    Ok((out, meta))
}

/// Checks that `src` (from the file) fits `dst` (in the model): same shape and kind.
pub(crate) fn check(path: &Path, name: &str, dst: &Tensor, src: &Tensor) -> Result<(), AgentError> {
    if dst.size() != src.size() || dst.kind() != src.kind() {
        return Err(err(
            path,
            format!(
                "tensor {name}: file has {:?} {:?}, this model expects {:?} {:?} (different configuration?)",
                src.size(),
                src.kind(),
                dst.size(),
                dst.kind()
            ),
        ));
    }
    Ok(())
}

/// Copies `src` into `dst` in place (no gradient), after [`check`].
pub(crate) fn assign(
    path: &Path,
    name: &str,
    dst: &Tensor,
    src: &Tensor,
) -> Result<(), AgentError> {
    check(path, name, dst, src)?;
    let mut d = dst.shallow_clone();
    tch::no_grad(|| d.f_copy_(src)).map_err(AgentError::from)
}

pub(crate) fn missing(path: &Path, name: &str) -> AgentError {
    err(
        path,
        format!("tensor {name} is missing (checkpoint of a different configuration?)"),
    )
}

pub(crate) fn unexpected(path: &Path, names: &[&String]) -> AgentError {
    err(
        path,
        format!("unexpected tensors {names:?} (checkpoint of a different configuration?)"),
    )
}
