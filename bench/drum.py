#!/usr/bin/env python3
"""Dynamic angle of repose in sable's rotating drum (examples/drum.toml) for two friction coefficients.

Runs the drum example with each friction for 3 s (the bed reaches its steady rolling regime in under a
revolution, 3.1 s at 2 rad/s: the last second is measured), then measures the free surface of each
snapshot of the last second: the particle centres projected on the drum's cross-section (x, z), in bins
of 2 mm along x over the middle of the bed (|x| < 0.6 R, away from the wall), the highest centre of each
bin, and a least-squares line through those tops; the angle is atan of its slope. Prints the angle of each
snapshot's mean and spread per friction.

    python3 bench/drum.py [--sable target/release/sable] [--out /tmp/drum-angle]
"""
import argparse, os, statistics, subprocess, sys

sys.path.insert(0, os.path.dirname(__file__))
from surface import surface_angle  # noqa: E402
from vtp import read_particles  # noqa: E402

p = argparse.ArgumentParser()
p.add_argument("--sable", default="target/release/sable")
p.add_argument("--out", default="/tmp/drum-angle")
p.add_argument("--frictions", default="0.3,0.6")
a = p.parse_args()
R = 0.03


base = open(os.path.join(os.path.dirname(__file__), "..", "examples", "drum.toml")).read()
for mu in a.frictions.split(","):
    text = base.replace("friction = 0.5", f"friction = {mu}").replace("t_end = 1.5", "t_end = 3.0")
    text = text.replace("plot = true", "plot = false").replace("snapshot = true", "snapshot = false")
    name = f"drum-mu{mu}"
    out = os.path.join(a.out, name)
    os.makedirs(out, exist_ok=True)
    f = os.path.join(a.out, name + ".toml")
    open(f, "w").write(text)
    subprocess.run([a.sable, "run", f, "--out", out, "--quiet"], check=True, stdout=subprocess.DEVNULL)
    # Snapshots every 15625 steps (0.05 s): the last second is the last 20.
    snaps = sorted(x for x in os.listdir(out) if x.startswith("particles_") and x.endswith(".vtp"))[-20:]
    angles = [surface_angle(read_particles(os.path.join(out, s))[0], R) for s in snaps]
    print(f"friction {mu}: dynamic angle of repose {statistics.mean(angles):.1f} deg "
          f"(standard deviation {statistics.stdev(angles):.1f} deg over {len(angles)} snapshots of the last second)")
