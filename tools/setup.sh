#!/usr/bin/env bash
# One-time set-up on a fresh machine: a project-local Python venv with PyTorch 2.11.0
# (its libtorch is what `tch` links against, LIBTORCH_USE_PYTORCH=1) and labmaze 1.0.6
# (used to regenerate the golden mazes, and the renderer's assets), and the Python package
# impala_lm (crates/py). Safe to run again: it only installs what is missing or changed.
#
# The Python is `python3` on PATH, or PYTHON=/path/to/python3.12 tools/setup.sh. PyTorch 2.11
# has wheels for CPython 3.10 ..= 3.14; the binaries find libtorch through rpaths naming
# .venv/lib/python3.X (.cargo/config.toml), one per version in SUPPORTED_PYTHONS, so any other
# Python is refused here rather than failing later when a binary cannot load libtorch_cpu.so.
set -euo pipefail
cd "$(dirname "$0")/.."
SUPPORTED_PYTHONS="3.10 3.11 3.12 3.13 3.14"
PYTHON="${PYTHON:-python3}"
supported() { case " $SUPPORTED_PYTHONS " in *" $1 "*) return 0;; esac; return 1; }
refuse() {
  echo "tools/setup.sh: $1" >&2
  echo "  PyTorch 2.11 supports CPython $SUPPORTED_PYTHONS. Install one (e.g. apt install python3.12-venv," >&2
  echo "  or pyenv install 3.12) and run: PYTHON=python3.12 tools/setup.sh" >&2
  exit 1
}
if [ ! -x .venv/bin/python ]; then
  command -v "$PYTHON" >/dev/null || refuse "no $PYTHON on PATH"
  version=$("$PYTHON" -c 'import sys; print("%d.%d" % sys.version_info[:2])')
  supported "$version" || refuse "$PYTHON is Python $version"
  "$PYTHON" -m venv .venv
fi
version=$(.venv/bin/python -c 'import sys; print("%d.%d" % sys.version_info[:2])')
supported "$version" || refuse ".venv is Python $version (remove .venv to make a new one)"
grep -q "\.venv/lib/python$version/site-packages/torch/lib" .cargo/config.toml \
  || refuse ".cargo/config.toml has no rpath for .venv/lib/python$version; add one like the others"
if ! .venv/bin/python -c 'import torch, sys; sys.exit(torch.__version__.split("+")[0] != "2.11.0")' 2>/dev/null; then
  # PyPI's Linux wheel brings its CUDA libraries; --no-cache-dir keeps no second copy of them.
  # Measured: 4.7 GB in .venv, and 2.6 GB of wheels downloaded to $TMPDIR while it installs.
  check_free() { # dir, GB, what it is for
    free_kb=$(df -Pk "$1" | awk 'NR == 2 { print $4 }')
    if [ "$free_kb" -lt $(($2 * 1024 * 1024)) ]; then
      echo "tools/setup.sh: only $((free_kb / 1024)) MB free under $1; PyTorch 2.11.0 needs about" >&2
      echo "  $2 GB there ($3). Free some space (or point TMPDIR at a larger disk) and run" >&2
      echo "  tools/setup.sh again." >&2
      exit 1
    fi
  }
  check_free . 8 "the install in .venv, and the downloads when \$TMPDIR is on the same disk"
  check_free "${TMPDIR:-/tmp}" 3 "its wheels are downloaded to \$TMPDIR"
  .venv/bin/pip install --quiet --disable-pip-version-check --no-cache-dir torch==2.11.0
fi
# Set-up and build agree: the library folder the binaries' rpath names must hold libtorch.
torch_lib=".venv/lib/python$version/site-packages/torch/lib"
[ -e "$torch_lib/libtorch_cpu.so" ] \
  || refuse "PyTorch installed, but $torch_lib/libtorch_cpu.so is missing"
# labmaze 1.0.6 ships DeepMind Lab's textures and skyboxes, which the renderer needs
# (crates/lab/src/assets.rs looks in .venv/lib/python3.X/site-packages/labmaze/assets), and it
# regenerates the golden mazes (tools/labmaze_golden.py). Its wheels stop at Python 3.12: on
# 3.13/3.14 only the asset files are unpacked from the 3.12 wheel (data, no code), so the world
# renders and only the golden-maze tool needs a 3.10-3.12 venv.
site=".venv/lib/python$version/site-packages"
if ! .venv/bin/python -c 'import labmaze' 2>/dev/null && [ ! -d "$site/labmaze/assets/sky_03" ]; then
  if ! .venv/bin/pip install --quiet --disable-pip-version-check --no-cache-dir --only-binary=:all: labmaze==1.0.6; then
    echo "tools/setup.sh: note: labmaze 1.0.6 has no wheel for Python $version; unpacking only" >&2
    echo "  its assets (textures, skyboxes) from the Python 3.12 wheel." >&2
    wheels=$(mktemp -d)
    .venv/bin/pip download --quiet --disable-pip-version-check --no-deps --only-binary=:all: \
      --python-version 3.12 --platform manylinux_2_17_x86_64 -d "$wheels" labmaze==1.0.6
    .venv/bin/python - "$wheels" "$site" <<'PY'
import glob, sys, zipfile
wheel = glob.glob(sys.argv[1] + "/labmaze-1.0.6-*.whl")[0]
with zipfile.ZipFile(wheel) as z:
    z.extractall(sys.argv[2], [n for n in z.namelist() if n.startswith("labmaze/assets/")])
PY
    rm -rf "$wheels"
  fi
fi
# The Python package `impala_lm` (crates/py): its build tool and test runner, then the
# extension built (release) and installed into .venv, editable, so crates/py/python is
# used as it is. cargo rebuilds only what changed, so running this again is quick.
if [ ! -x .venv/bin/maturin ] || ! .venv/bin/python -c 'import gymnasium, pytest' 2>/dev/null; then
  .venv/bin/pip install --quiet --disable-pip-version-check --no-cache-dir "gymnasium>=1.0,<2" "pytest>=7" "maturin>=1.5,<2"
fi
# The analysis tools (tools/*.py) read checkpoints with safetensors.
if ! .venv/bin/python -c 'import safetensors' 2>/dev/null; then
  .venv/bin/pip install --quiet --disable-pip-version-check --no-cache-dir "safetensors>=0.4,<1"
fi
VIRTUAL_ENV="$PWD/.venv" PATH="$PWD/.venv/bin:$PATH" .venv/bin/maturin develop --release --quiet \
  -m crates/py/Cargo.toml
# The play page's browser test (crates/play/browser-test): Debian's chromium, driven by
# playwright-core from npm (it never downloads a browser of its own).
if [ "$(id -u)" = 0 ]; then
  missing=""
  [ -x /usr/bin/chromium ] || missing="chromium"
  command -v npm >/dev/null || missing="$missing nodejs npm"
  if [ -n "$missing" ]; then
    apt-get update -qq && DEBIAN_FRONTEND=noninteractive apt-get install -y -qq $missing
  fi
fi
if [ ! -d crates/play/browser-test/node_modules ]; then
  (cd crates/play/browser-test && PLAYWRIGHT_SKIP_BROWSER_DOWNLOAD=1 npm ci --no-audit --no-fund --silent)
fi
