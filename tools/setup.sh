#!/usr/bin/env bash
# One-time set-up on a fresh machine: a project-local Python venv with PyTorch 2.11.0
# (its libtorch is what `tch` links against, LIBTORCH_USE_PYTORCH=1) and labmaze 1.0.6
# (used to regenerate the golden mazes, and the renderer's assets), and the Python package
# impala_lm (crates/py). Safe to run again: it only installs what is missing or changed.
set -euo pipefail
cd "$(dirname "$0")/.."
if [ ! -x .venv/bin/python ]; then
  python3 -m venv .venv
fi
if ! .venv/bin/python -c 'import torch, sys; sys.exit(torch.__version__.split("+")[0] != "2.11.0")' 2>/dev/null; then
  .venv/bin/pip install --quiet --disable-pip-version-check torch==2.11.0
fi
if ! .venv/bin/python -c 'import labmaze' 2>/dev/null; then
  .venv/bin/pip install --quiet --disable-pip-version-check labmaze==1.0.6
fi
# The Python package `impala_lm` (crates/py): its build tool and test runner, then the
# extension built (release) and installed into .venv, editable, so crates/py/python is
# used as it is. cargo rebuilds only what changed, so running this again is quick.
if [ ! -x .venv/bin/maturin ] || ! .venv/bin/python -c 'import gymnasium, pytest' 2>/dev/null; then
  .venv/bin/pip install --quiet --disable-pip-version-check "gymnasium>=1.0,<2" "pytest>=7" "maturin>=1.5,<2"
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
