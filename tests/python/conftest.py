"""Shared fixtures of the Python suite: the repository's paths and the `brume` command line.

Each binding is checked against the CLI's output for the same input; the CLI is the built
binary at $BRUME_BIN (default: target/release/brume).
"""

import json
import os
import subprocess
from pathlib import Path

import numpy as np
import pytest

ROOT = Path(__file__).resolve().parents[2]
FIXTURES = ROOT / "fixtures"


def brume_bin() -> Path:
    return Path(os.environ.get("BRUME_BIN", ROOT / "target" / "release" / "brume"))


@pytest.fixture(scope="session")
def cli():
    """Runs `brume --quiet ARGS...`; returns the CompletedProcess (check=True unless told)."""
    exe = brume_bin()
    if not exe.exists():
        pytest.fail(f"the brume binary is not at {exe}: build it (cargo build --release) or set BRUME_BIN")

    def run(*args, check=True):
        p = subprocess.run(
            [str(exe), "--quiet", *map(str, args)], capture_output=True, text=True
        )
        if check and p.returncode != 0:
            raise AssertionError(f"brume {' '.join(map(str, args))} exited {p.returncode}: {p.stderr}")
        return p

    return run


def load_json(path):
    with open(path) as f:
        return json.load(f)


def assert_same_report(got, cli_json):
    """A report or manifest made in-process equals the CLI's, but for the provenance block (whose
    command line is the process' own): both have one, from the same brume version."""
    pg, pc = got.get("provenance"), cli_json.get("provenance")
    assert pg is not None and pc is not None, (pg, pc)
    assert pg["producer"] == pc["producer"] == "brume"
    assert pg["brume_version"] == pc["brume_version"]
    rest = lambda d: {k: v for k, v in d.items() if k != "provenance"}
    assert rest(got) == rest(cli_json)


def assert_bits(a, b):
    """Equal dtype, shape and bits (NaNs included)."""
    a, b = np.asarray(a), np.asarray(b)
    assert a.dtype == b.dtype, (a.dtype, b.dtype)
    assert a.shape == b.shape, (a.shape, b.shape)
    assert a.tobytes() == b.tobytes(), f"max |a - b| = {np.nanmax(np.abs(a.astype(np.float64) - b)) if a.size else 0}"
