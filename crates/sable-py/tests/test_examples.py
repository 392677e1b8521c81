"""The Python examples run (shortened), so that they keep working as the package changes."""

import subprocess
import sys

from conftest import ROOT


def test_the_column_example_measures_the_packing_fraction(tmp_path):
    plot = tmp_path / "column.png"
    p = subprocess.run(
        [sys.executable, str(ROOT / "examples" / "python" / "column.py"), "--t-end", "0.025", "--plot", str(plot)],
        capture_output=True,
        text=True,
        cwd=tmp_path,
    )
    assert p.returncode == 0, p.stderr
    assert "2000 beads, t = 0.025 s, 10000 steps" in p.stdout
    line = next(l for l in p.stdout.splitlines() if l.startswith("packing fraction of the bed"))
    numpy_phi = float(line.split("numpy (whole spheres) ")[1].split(",")[0])
    sable_phi = float(line.split("faces) ")[1])
    # Still falling at 25 ms: the bed's middle holds the loose column, about 0.1 of spheres.
    assert 0.05 < sable_phi < 0.2 and abs(numpy_phi - sable_phi) < 0.02
