#!/usr/bin/env python3
"""The packing fraction of the bed examples/pour.toml pours (1200 beads into a 2 cm x 2 cm box).

Runs the example, then takes the settled bed at its last step: phi = the fraction of the bulk (2 mean
diameters from the side walls and the floor, 2 below the bed's surface, the height below which 95% of the
centres lie) inside a sphere, from 200 000 random points (statistical error 0.001; counting whole spheres
by their centres would be off by several hundredths in so small a region).

    python3 bench/pour.py [--sable target/release/sable] [--out /tmp/pour]
"""
import argparse, os, random, subprocess, sys

sys.path.insert(0, os.path.dirname(__file__))
from vtp import read_particles  # noqa: E402

p = argparse.ArgumentParser()
p.add_argument("--sable", default="target/release/sable")
p.add_argument("--out", default="/tmp/pour")
a = p.parse_args()
os.makedirs(a.out, exist_ok=True)
for old in os.listdir(a.out):  # snapshots of an earlier run would be mistaken for this one's
    if old.startswith("particles_") and old.endswith(".vtp"):
        os.remove(os.path.join(a.out, old))
example = os.path.join(os.path.dirname(__file__), "..", "examples", "pour.toml")
subprocess.run([a.sable, "run", example, "--out", a.out, "--quiet"], check=True, stdout=subprocess.DEVNULL)
last = sorted(f for f in os.listdir(a.out) if f.startswith("particles_") and f.endswith(".vtp"))[-1]
pts, rad = read_particles(os.path.join(a.out, last))
d = 2 * sum(rad) / len(rad)
zs = sorted(z for _, _, z in pts)
top = zs[int(0.95 * len(zs))]
lo, hi = (2 * d, 2 * d, 2 * d), (0.02 - 2 * d, 0.02 - 2 * d, top - 2 * d)
random.seed(1)
cell = 2 * max(rad)
grid = {}
for i, (x, y, z) in enumerate(pts):
    grid.setdefault((int(x // cell), int(y // cell), int(z // cell)), []).append(i)


def covered(q):
    c = [int(q[k] // cell) for k in range(3)]
    for dx in (-1, 0, 1):
        for dy in (-1, 0, 1):
            for dz in (-1, 0, 1):
                for i in grid.get((c[0] + dx, c[1] + dy, c[2] + dz), []):
                    if sum((pts[i][k] - q[k]) ** 2 for k in range(3)) < rad[i] ** 2:
                        return True
    return False


n = 200_000
phi = sum(covered([random.uniform(lo[k], hi[k]) for k in range(3)]) for _ in range(n)) / n
print(f"{len(pts)} beads, bed {top * 100:.2f} cm high (95% of the centres below): packing fraction {phi:.3f} in "
      f"the bulk [{lo[0] * 100:.2f}, {hi[0] * 100:.2f}] x [{lo[1] * 100:.2f}, {hi[1] * 100:.2f}] x "
      f"[{lo[2] * 100:.2f}, {hi[2] * 100:.2f}] cm")
