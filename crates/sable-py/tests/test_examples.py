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


def test_the_compress_example_s_python_servo_holds_the_target_pressure(tmp_path):
    p = subprocess.run(
        [sys.executable, str(ROOT / "examples" / "python" / "compress.py"), "--count", "300", "--pressure", "1000",
         "--plot", str(tmp_path / "compress.png")],
        capture_output=True,
        text=True,
        cwd=tmp_path,
    )
    assert p.returncode == 0, p.stderr
    line = next(l for l in p.stdout.splitlines() if "the lid holds" in l)
    held = float(line.split("the lid holds ")[1].split(" Pa")[0])
    # The callback stops the run once the force is within 1% of the target and the lid at rest.
    assert abs(held - 1000.0) <= 10.0
    phi = float(p.stdout.split("packing fraction under the lid ")[1].split()[0])
    assert 0.4 < phi < 0.64
