#!/usr/bin/env python3
"""Beverloo's law from sable's silo: discharge through circular orifices of three sizes, and at two fill
heights for the middle one. Writes one scenario per case (a cylinder standing on a floor with a hole,
closed by a gate while the grains poured in from the top settle), runs it with `sable run`, takes the mass
flow rate W as the slope of the discharged mass against time over the steady part of the discharge
(from 15% to 60% of the grains out), and fits W = C rho_b sqrt(g) (D - k d)^(5/2) for C and k, with the
exponent from a fit of log W against log(D - k d). An orifice of 10 d needs a wider silo: a case may name
the silo's radius (the grains scaled by the cross-section, so the fill is as high); an orifice run in
several silos enters the fit from the widest.

    python3 bench/beverloo.py [--sable target/release/sable] [--out /tmp/beverloo]

Prints one line per case and the fit; docs/GRANULAR.md quotes its output."""
import argparse, csv, math, os, subprocess, sys

sys.path.insert(0, os.path.dirname(__file__))
from vtp import read_particles  # noqa: E402

p = argparse.ArgumentParser()
p.add_argument("--sable", default="target/release/sable")
p.add_argument("--out", default="/tmp/beverloo")
p.add_argument("--cases", default="10:1,13:1,16:1,13:0.6,16:1:24,20:1:24",
               help="D in mm : fill fraction (of the default number of grains) [: silo radius in mm, default "
                    "16, the number of grains scaled by the cross-section], comma separated")
a = p.parse_args()

d, rho, g = 0.002, 2500.0, 9.81
R_DEFAULT, N_FULL = 0.016, 5500  # grains filling the default silo about 5 cm high

def scenario(D, n, R):
    # Long enough for 60% of the grains to leave at Beverloo's rate with the usual constants (C = 0.58,
    # k = 1.5), after the 0.6 s of filling behind the gate.
    w_est = 0.58 * 0.6 * rho * math.sqrt(g) * max(D / 1000 - 1.5 * d, 1e-3) ** 2.5
    t_end = 0.7 + 0.7 * n * 4.19e-9 * rho / w_est
    return f"""
[simulation]
dt = 1e-5
t_end = {t_end:.3f}

[fields]
gravity = [0.0, 0.0, -9.81]

[[material]]
name = "glass"
young = 2e6
poisson = 0.25
density = {rho}
restitution = 0.5
friction = 0.5

[domain]
min = [{-R - 0.004}, {-R - 0.004}, -0.03]
max = [{R + 0.004}, {R + 0.004}, 0.2]
open = ["zmin"]

[[wall]]
kind = "cylinder"
name = "silo"
point = [0.0, 0.0, 0.0]
axis = [0.0, 0.0, 1.0]
radius = {R}
length = 0.2

[[wall]]
kind = "disc"
name = "floor"
point = [0.0, 0.0, 0.0]
normal = [0.0, 0.0, 1.0]
radius = {R}
inner_radius = {D / 2000}

[[wall]]
kind = "disc"
name = "gate"
point = [0.0, 0.0, 0.0]
normal = [0.0, 0.0, 1.0]
radius = {D / 2000}
until = 0.6

[[insert]]
region = "cylinder"
point = [0.0, 0.0, 0.11]
axis = [0.0, 0.0, 1.0]
region_radius = {R - 0.0005}
length = 0.08
rate = {40000.0 * (R / R_DEFAULT) ** 2}
count = {n}
every = 500
radius_min = 0.0009
radius_max = 0.0011
velocity = [0.0, 0.0, -0.5]
seed = 1

[output]
series_every = 500
vtk_every = 55000
"""

rows = []
for case in a.cases.split(","):
    D_mm, frac, *r_mm = case.split(":")
    R = float(r_mm[0]) / 1000 if r_mm else R_DEFAULT
    D, n = float(D_mm), int(N_FULL * float(frac) * (R / R_DEFAULT) ** 2)
    full_fill = float(frac) == 1.0
    name = f"silo-R{R * 1000:g}-D{D_mm}-n{n}"
    d_out = os.path.join(a.out, name)
    os.makedirs(d_out, exist_ok=True)
    f = os.path.join(a.out, name + ".toml")
    open(f, "w").write(scenario(D, n, R))
    subprocess.run([a.sable, "run", f, "--out", d_out, "--quiet"], check=True, stdout=subprocess.DEVNULL)
    series = list(csv.DictReader(open(os.path.join(d_out, "series.csv"))))
    t = [float(r["time_s"]) for r in series]
    m = [float(r["removed_mass"]) for r in series]
    total = float(series[-1]["inserted_mass"])
    window = [(ti, mi) for ti, mi in zip(t, m) if 0.15 * total <= mi <= 0.60 * total]
    if len(window) < 5:
        print(f"{name}: too few rows in the steady window ({len(window)}); discharged {m[-1]:.4g} of {total:.4g} kg")
        continue
    # Bulk density of the fill before the gate opens (t = 0.55 s): the particle volume with centres in
    # the middle half of the bed's height, over that slab's volume.
    pts, rad = read_particles(os.path.join(d_out, "particles_000055000.vtp"))
    top = max(z for _, _, z in pts)
    lo_z, hi_z = 0.25 * top, 0.75 * top
    vol = sum(4 / 3 * math.pi * r ** 3 for (x, y, z), r in zip(pts, rad) if lo_z <= z <= hi_z)
    rho_b = rho * vol / (math.pi * R * R * (hi_z - lo_z))
    tw, mw = zip(*window)
    tm, mm = sum(tw) / len(tw), sum(mw) / len(mw)
    W = sum((x - tm) * (y - mm) for x, y in zip(tw, mw)) / sum((x - tm) ** 2 for x in tw)
    # Bulk density of the settled fill: mass over the volume it occupied before the gate opened.
    rows.append((D / 1000, full_fill, W, rho_b, R))
    print(f"D = {D_mm} mm ({D / 1000 / d:.1f} d), silo radius {R * 1000:g} mm, {n} grains ({total * 1000:.1f} g, fill {top * 100:.1f} cm high, "
          f"bulk density {rho_b:.0f} kg/m3): W = {W * 1000:.2f} g/s over {tw[0]:.3f}..{tw[-1]:.3f} s")

# Fit C and k at exponent 5/2 over the full-fill cases: W^(2/5) = (C rho_b sqrt(g))^(2/5) (D - k d) is linear in D.
# An orifice run in several silos enters the fit once, from the widest silo (the last such case): the
# narrower silo's wall may slow the flow.
widest = {}
for D, f, W, rho_b_case, R in rows:
    if f and R >= widest.get(D, (0.0,))[0]:
        widest[D] = (R, W, rho_b_case)
full = [(D, W) for D, (_, W, _) in sorted(widest.items())]
rho_b = sum(r for _, _, r in widest.values()) / max(len(full), 1)
if len(full) >= 2:
    xs, ys = [D for D, _ in full], [W ** 0.4 for _, W in full]
    xm, ym = sum(xs) / len(xs), sum(ys) / len(ys)
    slope = sum((x - xm) * (y - ym) for x, y in zip(xs, ys)) / sum((x - xm) ** 2 for x in xs)
    intercept = ym - slope * xm
    k = -intercept / slope / d
    C = slope ** 2.5 / (rho_b * math.sqrt(g))
    print(f"fit at exponent 5/2: C = {C:.3f}, k = {k:.2f} (rho_b = {rho_b:.0f} kg/m3, measured)")
    lx = [math.log(D - k * d) for D, _ in full]
    ly = [math.log(W) for _, W in full]
    lxm, lym = sum(lx) / len(lx), sum(ly) / len(ly)
    expo = sum((x - lxm) * (y - lym) for x, y in zip(lx, ly)) / sum((x - lxm) ** 2 for x in lx)
    print(f"exponent of log W against log(D - k d): {expo:.2f}")
