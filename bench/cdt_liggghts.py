#!/usr/bin/env python3
"""LIGGGHTS' `rolling_friction cdt` against sable's `rolling_model = "constant"`: a 1 mm glass sphere
(E 1e7 Pa, nu 0.3, e 0.5, mu 0.5, mu_r 0.1, the floor of the same material) dropped from contact while
rolling at 0.02 m/s, and one spinning at 100 rad/s about the vertical, dt 2e-6 s, 20 000 steps; prints
both codes' position and velocity of the first and spin of the second at a few steps.
    python3 bench/cdt_liggghts.py [--sable target/release/sable] [--out /tmp/sable-cdt]
Needs `liggghts` (Debian: apt-get install liggghts) and mpirun."""
import argparse, base64, os, re, struct, subprocess

p = argparse.ArgumentParser()
p.add_argument("--sable", default="target/release/sable")
p.add_argument("--out", default="/tmp/sable-cdt")
a = p.parse_args()
os.makedirs(a.out, exist_ok=True)
R, RHO, E, NU, REST, MU, MUR, V0, DT, STEPS = 1e-3, 2500.0, 1e7, 0.3, 0.5, 0.5, 0.1, 0.02, 2e-6, 20000

open(os.path.join(a.out, "data.cdt"), "w").write(f"""cdt spheres (SI)

2 atoms
2 atom types

-0.01 0.06 xlo xhi
-0.01 0.03 ylo yhi
-0.001 0.01 zlo zhi

Atoms

1 1 {2 * R!r} {RHO!r} 0.0 0.0 {R!r}
2 1 {2 * R!r} {RHO!r} 0.0 0.02 {R!r}

Velocities

1 {V0!r} 0.0 0.0 0.0 {V0 / R!r} 0.0
2 0.0 0.0 0.0 0.0 0.0 100.0
""")
pair = " ".join([str(MU)] * 4)
open(os.path.join(a.out, "in.cdt"), "w").write(f"""units           si
atom_style      granular
atom_modify     map array
boundary        f f f
newton          off
communicate     single vel yes
read_data       data.cdt
neighbor        0.0004 bin
neigh_modify    delay 0 every 1 check yes
fix             m1 all property/global youngsModulus peratomtype {E} {E}
fix             m2 all property/global poissonsRatio peratomtype {NU} {NU}
fix             m3 all property/global coefficientRestitution peratomtypepair 2 {" ".join([str(REST)] * 4)}
fix             m4 all property/global coefficientFriction peratomtypepair 2 {pair}
fix             m5 all property/global coefficientRollingFriction peratomtypepair 2 {" ".join([str(MUR)] * 4)}
pair_style      gran model hertz tangential history rolling_friction cdt
pair_coeff      * *
timestep        {DT}
fix             grav all gravity 9.81 vector 0.0 0.0 -1.0
fix             floor all wall/gran model hertz tangential history rolling_friction cdt primitive type 2 zplane 0.0
fix             integr all nve/sphere
dump            d all custom 500 dump.*.txt id x y z vx vy vz omegax omegay omegaz
dump_modify     d format "%d %.17g %.17g %.17g %.17g %.17g %.17g %.17g %.17g %.17g"
run             {STEPS}
""")
open(os.path.join(a.out, "cdt.toml"), "w").write(f"""[simulation]
dt = {DT}
t_end = {DT * STEPS}
threads = 1

[fields]
gravity = [0.0, 0.0, -9.81]

[[material]]
name = "glass"
young = {E}
poisson = {NU}
density = {RHO}
restitution = {REST}
friction = {MU}
rolling_friction = {MUR}

[contact]
rolling = true
rolling_model = "constant"

[[wall]]
point = [0.0, 0.0, 0.0]
normal = [0.0, 0.0, 1.0]
material = "glass"

[[particles]]
kind = "list"
radius = {R}
positions = [[0.0, 0.0, {R}], [0.0, 0.02, {R}]]
velocities = [[{V0}, 0.0, 0.0], [0.0, 0.0, 0.0]]
angular_velocities = [[0.0, {V0 / R}, 0.0], [0.0, 0.0, 100.0]]

[output]
vtk_every = 500
""")
root = ["--allow-run-as-root"] if os.geteuid() == 0 else []
subprocess.run(["mpirun", *root, "-np", "1", "liggghts", "-in", "in.cdt", "-log", "log.txt"], cwd=a.out, check=True,
               stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
subprocess.run([os.path.abspath(a.sable), "run", "cdt.toml", "--out", "sable", "--quiet"], cwd=a.out, check=True,
               stdout=subprocess.DEVNULL)


def vtp(step, name):
    text = open(os.path.join(a.out, "sable", f"particles_{step:09d}.vtp")).read()
    raw = base64.b64decode(re.search(r'Name="%s"[^>]*format="binary"[^>]*>([^<]*)<' % name, text).group(1).strip())
    (n,) = struct.unpack("<Q", raw[:8])
    return struct.unpack(f"<{n // 8}d", raw[8 : 8 + n])


for step in [2000, 5000, 10000, 15000, 20000]:
    lines = open(os.path.join(a.out, f"dump.{step}.txt")).read().splitlines()
    k = next(i for i, l in enumerate(lines) if l.startswith("ITEM: ATOMS"))
    rows = sorted(list(map(float, l.split())) for l in lines[k + 1 :])
    x, v, w = vtp(step, "Points"), vtp(step, "velocity"), vtp(step, "angular_velocity")
    print(f"step {step:5}: x {x[0]:.9e} m (LIGGGHTS {rows[0][1]:.9e}), vx {v[0]:+.6e} m/s ({rows[0][4]:+.6e}), "
          f"spin about z {w[5]:.6f} rad/s ({rows[1][9]:.6f})")
