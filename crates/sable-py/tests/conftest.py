"""Shared helpers of the Python package's tests: the `sable` command to compare with, small scenarios."""

import os
import pathlib
import subprocess

import pytest

ROOT = pathlib.Path(__file__).resolve().parents[3]


@pytest.fixture(scope="session")
def sable_bin():
    """The `sable` command built from this checkout (SABLE_BIN, else target/release or target/debug)."""
    candidates = [os.environ.get("SABLE_BIN")] + [str(ROOT / "target" / p / "sable") for p in ("release", "debug")]
    for c in candidates:
        if c and os.access(c, os.X_OK):
            return c
    raise RuntimeError("no sable binary: build it (cargo build --release -p sable-cli) or set SABLE_BIN")


def run_cli(sable_bin, *args, check=True):
    """Runs `sable ARGS...` and returns the completed process (stdout as text)."""
    p = subprocess.run([sable_bin, *map(str, args)], capture_output=True, text=True)
    if check and p.returncode != 0:
        raise AssertionError(f"sable {' '.join(map(str, args))} exited {p.returncode}: {p.stderr}")
    return p


def column(count=300, t_end=0.05, seed=3, every=None, top=0.012):
    """A small column of glass beads dropped into a 1.2 cm box: contacts form within the run."""
    d = {
        "simulation": {"integrator": "leapfrog-dkd", "dt": 2.5e-6, "t_end": t_end},
        "fields": {"gravity": [0.0, 0.0, -9.81]},
        "contact": {"law": "hertz-mindlin"},
        "material": [
            {"name": "glass", "young": 1e7, "poisson": 0.25, "density": 2500.0, "restitution": 0.5, "friction": 0.4}
        ],
        "box": {"min": [0.0, 0.0, 0.0], "max": [0.012, 0.012, 0.05], "material": "glass"},
        "particles": [
            {
                "kind": "random",
                "material": "glass",
                "count": count,
                "region_min": [0.0, 0.0, 0.001],
                "region_max": [0.012, 0.012, top],
                "radius_min": 0.0005,
                "radius_max": 0.0007,
                "seed": seed,
            }
        ],
    }
    if every:
        d["output"] = {"series_every": every}
    return d
