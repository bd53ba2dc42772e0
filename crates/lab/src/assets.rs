//! Finding and decoding DeepMind Lab's own images: the MISHMASH floor and wall textures
//! and the skybox faces that the labmaze wheel ships (`labmaze/assets/{sky_0N,style_0N}/*.png`,
//! Apache-2.0; ENV_SPEC §3–§4). They are not in this repository, so every process looks
//! them up once; a missing file is a typed error that says how to install it.
//!
//! **Contract** (other crates and tools rely on it):
//! * `IMPALA_LM_ASSETS`, when set, names a directory laid out like labmaze's `assets/`
//!   (`sky_0N/{ft,bk,lf,rt,up,dn}.png`, `style_0N/<name>_d.png`);
//! * otherwise the first `.venv/lib/python3*/site-packages/labmaze/assets` found under the
//!   current directory, then its ancestors (so `cargo test` and doctests, which run in a
//!   crate's directory, find the checkout's), then the running executable's ancestor
//!   directories (`target/release/impala-lm` → the checkout holding `.venv`), which is
//!   where `bash tools/setup.sh` installs labmaze;
//! * decoding happens once per process ([`crate::textures::shared`] caches the result,
//!   error included, in a `OnceLock`).

use std::ffi::OsStr;
use std::fs::File;
use std::io::BufReader;
use std::path::{Path, PathBuf};

/// Environment variable naming the assets directory.
pub const ENV_VAR: &str = "IMPALA_LM_ASSETS";

/// Where `tools/setup.sh` puts labmaze's assets, below the checkout (`python3*` globbed).
const VENV_LIB: &str = ".venv/lib";
const SITE_ASSETS: &str = "site-packages/labmaze/assets";

/// The fix printed with every asset error.
const FIX: &str = "run `bash tools/setup.sh` (it installs labmaze 1.0.6, whose wheel ships \
                   DeepMind Lab's textures, into .venv) or set IMPALA_LM_ASSETS to a directory \
                   laid out like labmaze's assets/ (sky_0N/, style_0N/)";

/// Why DeepMind Lab's images could not be had.
#[derive(Clone, Debug, PartialEq, Eq, thiserror::Error)]
pub enum AssetError {
    /// No assets directory was found where the contract says to look.
    #[error("DeepMind Lab's textures were not found (looked in: {searched}); {FIX}", FIX = FIX)]
    NotFound {
        /// The places looked at, `; `-separated.
        searched: String,
    },
    /// The directory exists but one file in it does not.
    #[error("missing asset file {path}; {FIX}", FIX = FIX)]
    MissingFile {
        /// The file that should be there.
        path: PathBuf,
    },
    /// A file is there but is not a PNG this crate can read.
    #[error("cannot decode asset {path}: {reason}; {FIX}", FIX = FIX)]
    Decode {
        /// The file.
        path: PathBuf,
        /// The decoder's reason.
        reason: String,
    },
}

/// A decoded image, row-major from the top-left, alpha dropped.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Image {
    /// Columns.
    pub width: usize,
    /// Rows.
    pub height: usize,
    /// `width · height` RGB pixels.
    pub rgb: Vec<[u8; 3]>,
}

/// The assets directory of this process: `$IMPALA_LM_ASSETS`, else the first labmaze
/// install found under the current directory, its ancestors or the executable's ancestors.
pub fn locate() -> Result<PathBuf, AssetError> {
    let env = std::env::var_os(ENV_VAR);
    let cwd = std::env::current_dir().ok();
    let exe = std::env::current_exe().ok();
    locate_from(env.as_deref(), cwd.as_deref(), exe.as_deref())
}

/// [`locate`] with its three inputs given (testable without touching the process).
pub fn locate_from(
    env: Option<&OsStr>,
    cwd: Option<&Path>,
    exe: Option<&Path>,
) -> Result<PathBuf, AssetError> {
    if let Some(dir) = env.filter(|d| !d.is_empty()) {
        let dir = PathBuf::from(dir);
        return if dir.is_dir() {
            Ok(dir)
        } else {
            Err(AssetError::NotFound {
                searched: format!("{ENV_VAR}={} (not a directory)", dir.display()),
            })
        };
    }
    let roots = cwd
        .into_iter()
        .flat_map(Path::ancestors)
        .chain(exe.into_iter().flat_map(|e| e.ancestors().skip(1)));
    let mut searched = vec![];
    for root in roots {
        if let Some(found) = labmaze_assets_under(root) {
            return Ok(found);
        }
        searched.push(format!(
            "{}/{VENV_LIB}/python3*/{SITE_ASSETS}",
            root.display()
        ));
    }
    searched.push(format!("${ENV_VAR} (unset)"));
    Err(AssetError::NotFound {
        searched: searched.join("; "),
    })
}

/// `root/.venv/lib/python3*/site-packages/labmaze/assets` if it exists (first in name order).
fn labmaze_assets_under(root: &Path) -> Option<PathBuf> {
    let lib = root.join(VENV_LIB);
    let mut pythons: Vec<PathBuf> = std::fs::read_dir(&lib)
        .ok()?
        .filter_map(|e| e.ok())
        .filter(|e| e.file_name().to_string_lossy().starts_with("python3"))
        .map(|e| e.path().join(SITE_ASSETS))
        .filter(|p| p.is_dir())
        .collect();
    pythons.sort();
    pythons.into_iter().next()
}

/// Decodes the PNG at `dir/relative` (any bit depth or colour type) to 8-bit RGB.
pub fn decode_png(dir: &Path, relative: &str) -> Result<Image, AssetError> {
    let path = dir.join(relative);
    let file = File::open(&path).map_err(|e| match e.kind() {
        std::io::ErrorKind::NotFound => AssetError::MissingFile { path: path.clone() },
        _ => AssetError::Decode {
            path: path.clone(),
            reason: e.to_string(),
        },
    })?;
    let bad = |reason: String| AssetError::Decode {
        path: path.clone(),
        reason,
    };
    let mut decoder = png::Decoder::new(BufReader::new(file));
    decoder.set_transformations(png::Transformations::EXPAND | png::Transformations::STRIP_16);
    let mut reader = decoder.read_info().map_err(|e| bad(e.to_string()))?;
    let mut buf = vec![0u8; reader.output_buffer_size()];
    let info = reader
        .next_frame(&mut buf)
        .map_err(|e| bad(e.to_string()))?;
    let channels = match info.color_type {
        png::ColorType::Grayscale => 1,
        png::ColorType::GrayscaleAlpha => 2,
        png::ColorType::Rgb => 3,
        png::ColorType::Rgba => 4,
        png::ColorType::Indexed => return Err(bad("palette not expanded".into())),
    };
    let (width, height) = (info.width as usize, info.height as usize);
    let rgb = buf[..width * height * channels]
        .chunks_exact(channels)
        .map(|p| match channels {
            1 | 2 => [p[0]; 3],
            _ => [p[0], p[1], p[2]],
        })
        .collect();
    Ok(Image { width, height, rgb })
}

impl Image {
    /// Box-filters a square power-of-two image down to `side` × `side` (side divides it),
    /// rounding each mean to the nearest integer.
    // `usize::is_multiple_of` needs Rust 1.87; the workspace's rust-version is 1.85.
    #[allow(clippy::manual_is_multiple_of)]
    pub fn box_downsample(&self, side: usize) -> Result<Image, String> {
        if self.width != self.height || side == 0 || self.width % side != 0 {
            return Err(format!(
                "{}×{} image cannot be box-filtered to {side}×{side}",
                self.width, self.height
            ));
        }
        let k = self.width / side;
        let mut rgb = vec![[0u8; 3]; side * side];
        for (i, out) in rgb.iter_mut().enumerate() {
            let (x0, y0) = ((i % side) * k, (i / side) * k);
            let mut sum = [0u64; 3];
            for y in y0..y0 + k {
                for p in &self.rgb[y * self.width + x0..y * self.width + x0 + k] {
                    for c in 0..3 {
                        sum[c] += p[c] as u64;
                    }
                }
            }
            let n = (k * k) as u64;
            *out = sum.map(|s| ((s + n / 2) / n) as u8);
        }
        Ok(Image {
            width: side,
            height: side,
            rgb,
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn scratch(name: &str) -> PathBuf {
        let dir = std::env::temp_dir().join(format!("lab-assets-{}-{name}", std::process::id()));
        let _ = std::fs::remove_dir_all(&dir);
        std::fs::create_dir_all(&dir).unwrap();
        dir
    }

    #[test]
    fn missing_assets_are_a_clear_error_naming_the_fix() {
        let empty = scratch("empty");
        let err = locate_from(None, Some(&empty), Some(&empty.join("bin/prog"))).unwrap_err();
        let text = err.to_string();
        assert!(matches!(err, AssetError::NotFound { .. }), "{err:?}");
        assert!(text.contains("bash tools/setup.sh"), "{text}");
        assert!(text.contains("IMPALA_LM_ASSETS"), "{text}");
        assert!(text.contains(&empty.display().to_string()), "{text}");
        // A directory given by the variable that lacks a file: the file is named.
        let err = decode_png(&empty, "sky_03/ft.png").unwrap_err();
        assert_eq!(
            err,
            AssetError::MissingFile {
                path: empty.join("sky_03/ft.png")
            }
        );
        assert!(err.to_string().contains("sky_03/ft.png"), "{err}");
        assert!(err.to_string().contains("bash tools/setup.sh"), "{err}");
        // A variable naming no directory.
        let err = locate_from(Some(OsStr::new("/nonexistent/assets")), None, None).unwrap_err();
        assert!(err.to_string().contains("/nonexistent/assets"), "{err}");
        // Not a PNG.
        std::fs::write(empty.join("junk.png"), b"not a png").unwrap();
        let err = decode_png(&empty, "junk.png").unwrap_err();
        assert!(matches!(err, AssetError::Decode { .. }), "{err:?}");
        let _ = std::fs::remove_dir_all(&empty);
    }

    #[test]
    fn the_venv_layout_is_found_from_the_executables_ancestors() {
        let root = scratch("venv");
        let assets = root.join(".venv/lib/python3.11/site-packages/labmaze/assets");
        std::fs::create_dir_all(&assets).unwrap();
        let exe = root.join("target/release/impala-lm");
        let elsewhere = scratch("elsewhere");
        assert_eq!(
            locate_from(None, Some(&elsewhere), Some(&exe)).unwrap(),
            assets
        );
        assert_eq!(locate_from(None, Some(&root), None).unwrap(), assets);
        // The variable wins over the search.
        assert_eq!(
            locate_from(Some(elsewhere.as_os_str()), Some(&root), Some(&exe)).unwrap(),
            elsewhere
        );
        let _ = std::fs::remove_dir_all(&root);
        let _ = std::fs::remove_dir_all(&elsewhere);
    }

    #[test]
    fn box_downsample_averages_blocks() {
        let img = Image {
            width: 4,
            height: 4,
            rgb: (0..16).map(|i| [i as u8 * 10, 0, 255]).collect(),
        };
        let small = img.box_downsample(2).unwrap();
        // Top-left block: pixels 0, 1, 4, 5 → (0 + 10 + 40 + 50) / 4 = 25.
        assert_eq!(small.rgb[0], [25, 0, 255]);
        assert_eq!(small.rgb[3], [125, 0, 255]); // (100 + 110 + 140 + 150) / 4
        assert!(img.box_downsample(3).is_err());
    }
}
