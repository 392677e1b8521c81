#!/usr/bin/env python3
"""The Janssen effect in sable: a silo filled in layers, the load on its floor against the fill.

A cylinder of radius 12 mm (D = 24 mm) on a floor, filled by an `[[insert]]` dropping 900 beads (d ~ 2 mm)
every 0.4 s from near the top (a fall of about 0.23 s, then time to settle); just before each new layer, `walls.csv` gives the floor's load and the
silo wall's vertical load, `series.csv` the mass inside. Janssen: the floor carries
F = rho_b g A lambda (1 - exp(-H / lambda)) with H = m / (rho_b A), the wall the rest of the weight, and
lambda = D / (4 mu_w K). Fits rho_b and lambda (least squares over a grid), prints K = D / (4 mu_w lambda).

    python3 bench/janssen.py [--sable target/release/sable] [--out /tmp/janssen]
"""
import argparse, csv, math, os, re, subprocess, sys

sys.path.insert(0, os.path.dirname(__file__))
from vtp import read_particles  # noqa: E402

p = argparse.ArgumentParser()
p.add_argument("--sable", default="target/release/sable")
p.add_argument("--out", default="/tmp/janssen")
p.add_argument("--layers", type=int, default=8)
a = p.parse_args()

R, MU, G = 0.012, 0.5, 9.81
LAYER, EVERY, DT = 900, 80000, 5e-6
# Layers arrive at steps EVERY, 2 EVERY, ... (0.4 s apart); each settles before the next.
# The run ends 0.005 s before layer layers+1 would arrive, with a snapshot then (the fill at rest).
t_end = (a.layers + 1) * EVERY * DT - 0.005

# The scenario is examples/janssen.toml, with t_end (and the one snapshot) set for the number of layers.
example = os.path.join(os.path.dirname(__file__), "..", "examples", "janssen.toml")
text = open(example).read()
text = re.sub(r"(?m)^t_end = .*$", f"t_end = {t_end}", text)
text = re.sub(r"(?m)^vtk_every = .*$", f"vtk_every = {int(round(t_end / DT))}", text)
os.makedirs(a.out, exist_ok=True)
for old in os.listdir(a.out):  # snapshots of an earlier run would be mistaken for this one's
    if old.startswith("particles_") and old.endswith(".vtp"):
        os.remove(os.path.join(a.out, old))
f = os.path.join(a.out, "janssen.toml")
open(f, "w").write(text)
subprocess.run([a.sable, "run", f, "--out", a.out, "--quiet"], check=True, stdout=subprocess.DEVNULL)
series = list(csv.DictReader(open(os.path.join(a.out, "series.csv"))))
walls = list(csv.DictReader(open(os.path.join(a.out, "walls.csv"))))
points = []
for k in range(1, a.layers + 1):
    # The row just before layer k+1 arrives (0.01 s before its event), when layer k has settled.
    t = (k + 1) * EVERY * DT - 0.01
    i = min(range(len(series)), key=lambda j: abs(float(series[j]["time_s"]) - t))
    m = float(series[i]["particles_mass"])
    floor = -float(walls[i]["floor_fz_N"])
    wall = -float(walls[i]["silo_fz_N"])
    ke = float(series[i]["kinetic_translational_J"])
    points.append((m, floor, wall))
    print(f"layer {k}: mass {m * 1000:.2f} g, weight {m * G:.4f} N, floor {floor:.4f} N, silo wall {wall:.4f} N "
          f"(floor + wall = {(floor + wall) / (m * G):.3f} of the weight; kinetic energy {ke:.2e} J)")

A = math.pi * R * R
# Janssen in terms of the mass inside: H / lambda = m g / F_sat, so F = F_sat (1 - exp(-m g / F_sat)),
# one parameter, whatever the bulk density; then lambda = F_sat / (rho_b g A).
def misfit(fs):
    return sum((F - fs * (1 - math.exp(-m * G / fs))) ** 2 for m, F, _ in points)
lo, hi = 0.01, 10.0
for _ in range(200):
    m1, m2 = lo + (hi - lo) / 3, hi - (hi - lo) / 3
    lo, hi = (lo, m2) if misfit(m1) < misfit(m2) else (m1, hi)
f_sat = 0.5 * (lo + hi)
rms = math.sqrt(misfit(f_sat) / len(points)) / f_sat
# The bulk density of the final fill: the particle volume with centres in the middle half of its height.
snap = f"particles_{int(round(t_end / DT)):09d}.vtp"
pts, rad = read_particles(os.path.join(a.out, snap))
top = max(z for _, _, z in pts)
vol = sum(4 / 3 * math.pi * r ** 3 for (x, y, z), r in zip(pts, rad) if 0.25 * top <= z <= 0.75 * top)
rho_b = 2500.0 * vol / (A * 0.5 * top)
lam = f_sat / (rho_b * G * A)
print(f"fit of F = F_sat (1 - exp(-m g / F_sat)): F_sat = {f_sat:.4f} N (rms misfit {rms:.3f} of F_sat); "
      f"bulk density {rho_b:.0f} kg/m3 (fill {top * 100:.1f} cm high)")
for what, f in [("the fit's F_sat", f_sat), ("the last floor load", points[-1][1])]:
    lam = f / (rho_b * G * A)
    print(f"from {what}: lambda = F / (rho_b g A) = {lam * 1000:.1f} mm = {lam / (2 * R):.2f} D; "
          f"mu_w K = D / (4 lambda) = {2 * R / (4 * lam):.3f}, so K = {2 * R / (4 * lam * MU):.2f} if the wall "
          f"friction {MU} is fully mobilised")
