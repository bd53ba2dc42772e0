#!/usr/bin/env bash
# The examples' own venv, .venv-examples: Ray RLlib pins its own gymnasium, so the project
# venv (.venv, whose torch 2.11.0 tch links against) is never touched. torch itself is not
# downloaded again: a .pth file appends .venv's site-packages to sys.path *after* this
# venv's own, so packages installed here win and only torch (and what else is missing
# here) is read from .venv. pip never uninstalls outside its own venv. Run from anywhere;
# safe to run again.
set -euo pipefail
cd "$(dirname "$0")/../../.."
[ -x .venv/bin/python ] || { echo "run tools/setup.sh first (it creates .venv)" >&2; exit 1; }
PY=$(.venv/bin/python -c 'import sys; print(sys.base_prefix)')/bin/python3
[ -x .venv-examples/bin/python ] || "$PY" -m venv .venv-examples
pip=".venv-examples/bin/pip --quiet --disable-pip-version-check"
.venv-examples/bin/python -c 'import ray.rllib' 2>/dev/null || $pip install "ray[rllib]"
# Its own wheel of impala_lm (abi3), built from this checkout.
rm -rf target/wheels
VIRTUAL_ENV="$PWD/.venv" PATH="$PWD/.venv/bin:$PATH" .venv/bin/maturin build --release --quiet \
  -m crates/py/Cargo.toml
$pip install --force-reinstall --no-deps target/wheels/impala_lm-*.whl
.venv-examples/bin/python -c 'import labmaze' 2>/dev/null || $pip install "labmaze>=1.0.6"
# SB3 without its torch requirement (torch comes from .venv, below).
.venv-examples/bin/python -c 'import stable_baselines3' 2>/dev/null || $pip install --no-deps stable-baselines3
site=$(.venv-examples/bin/python -c 'import sysconfig; print(sysconfig.get_paths()["purelib"])')
printf '# torch from the project venv, after this venv'"'"'s own packages (crates/py/examples/setup.sh)\n%s\n' \
  "$PWD/.venv/lib/python3.11/site-packages" > "$site/zz_project_torch.pth"
.venv-examples/bin/python -c 'import torch, gymnasium, ray, stable_baselines3, impala_lm
print("torch", torch.__version__, "gymnasium", gymnasium.__version__, "ray", ray.__version__,
      "sb3", stable_baselines3.__version__)'
