#!/usr/bin/env bash
# One-time set-up on a fresh machine: a project-local Python venv with PyTorch 2.11.0
# (its libtorch is what `tch` links against, LIBTORCH_USE_PYTORCH=1) and labmaze 1.0.6
# (only used to regenerate the golden mazes). Safe to run again: it only installs what is missing.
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
