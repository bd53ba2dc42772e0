"""Shared helpers of the impala_lm test suite: a short-episode task, and the
`impala-lm` binary for the tests that compare with the command line."""

import os
import pathlib
import shutil

import pytest

REPO = pathlib.Path(__file__).resolve().parents[3]

#: The smoke task with 30-step episodes (2 s · 60 frames / action repeat 4), so tests
#: cross several episode ends quickly.
SHORT = {"episode_seconds": 2}


def impala_lm_binary():
    """`IMPALA_LM_BIN`, else target/{release,debug}/impala-lm, else `impala-lm` on PATH."""
    env = os.environ.get("IMPALA_LM_BIN")
    if env:
        return env
    for profile in ("release", "debug"):
        path = REPO / "target" / profile / "impala-lm"
        if path.is_file():
            return str(path)
    return shutil.which("impala-lm")


@pytest.fixture(scope="session")
def cli():
    path = impala_lm_binary()
    if path is None:
        pytest.skip(
            "no impala-lm binary: README's test command builds it (cargo test --workspace); "
            "or set IMPALA_LM_BIN"
        )
    return path
