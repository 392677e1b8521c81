#!/usr/bin/env python3
"""The same rotating drum in sable and in LIGGGHTS 3.8.0: dynamic angle of repose for two frictions, and
the cost of each run.

The drum: a cylinder of radius 30 mm about the y axis, a triangle mesh of 96 facets (examples/meshes/
drum.stl, written by examples/meshes/make.py), turning at 3 rad/s (Froude number 0.028), closed by two
frictionless end plates 10 mm apart; 1000 glass beads (radius 0.9 to 1.1 mm, E = 10 MPa, nu = 0.25,
e = 0.5), the same initial positions in both codes (random, seed 1), dt = 1e-5 s, Hertz-Mindlin with
tangential history. Both codes turn the mesh itself (sable: the mesh's angular_velocity; LIGGGHTS: fix
move/mesh rotate) and run 2 s; the angle is measured as in bench/drum.py on the snapshots of the last
1 s, 20 snapshots (tops of the particle centres in 2 mm bins over |x| < 0.6 R, a least-squares line).

    python3 bench/drum_liggghts.py [--sable target/release/sable] [--out /tmp/drum-liggghts] [--frictions 0.3,0.6]
"""
import argparse, glob, math, os, random, shutil, statistics, subprocess, sys, time

sys.path.insert(0, os.path.dirname(__file__))
from surface import surface_angle  # noqa: E402
from vtp import read_particles  # noqa: E402

p = argparse.ArgumentParser()
p.add_argument("--sable", default="target/release/sable")
p.add_argument("--out", default="/tmp/drum-liggghts")
p.add_argument("--frictions", default="0.3,0.6")
p.add_argument("--t-end", type=float, default=2.0)
a = p.parse_args()

R, L, OMEGA, DT, N = 0.03, 0.01, 3.0, 1e-5, 1000
here = os.path.dirname(os.path.abspath(__file__))
stl = os.path.join(here, "..", "examples", "meshes", "drum.stl")
steps = int(round(a.t_end / DT))
every = int(round(0.05 / DT))
os.makedirs(a.out, exist_ok=True)

# The same initial positions for both: random, non-overlapping, in a box inside the drum.
random.seed(1)
beads = []
while len(beads) < N:
    r = random.uniform(0.0009, 0.0011)
    c = (random.uniform(-0.02, 0.02), random.uniform(r, L - r), random.uniform(-0.02, 0.02))
    if all((c[0] - b[0]) ** 2 + (c[1] - b[1]) ** 2 + (c[2] - b[2]) ** 2 > (r + b[3]) ** 2 for b in beads):
        beads.append((*c, r))
with open(os.path.join(a.out, "beads.csv"), "w") as f:
    f.write("x,y,z,r\n")
    for x, y, z, r in beads:
        f.write(f"{x!r},{y!r},{z!r},{r!r}\n")


def sable(mu):
    out = os.path.join(a.out, f"sable-mu{mu}")
    shutil.rmtree(out, ignore_errors=True)
    os.makedirs(out)
    text = f"""
[simulation]
dt = {DT}
t_end = {a.t_end}
skin = 0.0004

[fields]
gravity = [0.0, 0.0, -9.81]

[contact]
law = "hertz-mindlin"

[[material]]
name = "glass"
young = 1e7
poisson = 0.25
density = 2500.0
restitution = 0.5
friction = {mu}

[[material]]
name = "smooth"
young = 1e7
poisson = 0.25
density = 2500.0
restitution = 0.5
friction = 0.0

[[pair]]
materials = ["glass", "smooth"]
friction = 0.0

[[mesh]]
file = "{stl}"
name = "drum"
material = "glass"
angular_velocity = [0.0, {OMEGA}, 0.0]

[[wall]]
name = "front"
point = [0.0, 0.0, 0.0]
normal = [0.0, 1.0, 0.0]
material = "smooth"

[[wall]]
name = "back"
point = [0.0, {L}, 0.0]
normal = [0.0, -1.0, 0.0]
material = "smooth"

[[particles]]
kind = "csv"
material = "glass"
file = "{os.path.join(a.out, 'beads.csv')}"

[output]
vtk_every = {every}
series_every = {every}
"""
    f = os.path.join(a.out, f"sable-mu{mu}.toml")
    open(f, "w").write(text)
    t0 = time.time()
    subprocess.run([a.sable, "run", f, "--out", out, "--quiet", "--threads", "1"], check=True, stdout=subprocess.DEVNULL)
    wall = time.time() - t0
    snaps = sorted(glob.glob(os.path.join(out, "particles_*.vtp")))[-20:]
    return [surface_angle(read_particles(s)[0], R) for s in snaps], wall


def liggghts(mu):
    out = os.path.join(a.out, f"liggghts-mu{mu}")
    shutil.rmtree(out, ignore_errors=True)
    os.makedirs(out)
    with open(os.path.join(out, "drum.data"), "w") as f:
        f.write(f"drum beads (SI)\n\n{N} atoms\n2 atom types\n\n")
        f.write("-0.032 0.032 xlo xhi\n-0.002 0.012 ylo yhi\n-0.032 0.032 zlo zhi\n\nAtoms\n\n")
        for i, (x, y, z, r) in enumerate(beads, 1):
            f.write(f"{i} 1 {2 * r!r} 2500 {x!r} {y!r} {z!r}\n")
    period = 2 * math.pi / OMEGA
    deck = f"""
units           si
atom_style      granular
atom_modify     map array
boundary        f f f
newton          off
communicate     single vel yes
processors      * * *
read_data       drum.data
neighbor        0.0004 bin
neigh_modify    delay 0 every 1 check yes
fix             m1 all property/global youngsModulus peratomtype 1e7 1e7
fix             m2 all property/global poissonsRatio peratomtype 0.25 0.25
fix             m3 all property/global coefficientRestitution peratomtypepair 2 0.5 0.5 0.5 0.5
fix             m4 all property/global coefficientFriction peratomtypepair 2 {mu} 0.0 0.0 0.0
pair_style      gran model hertz tangential history
pair_coeff      * *
timestep        {DT}
fix             grav all gravity 9.81 vector 0.0 0.0 -1.0
fix             cad all mesh/surface file {stl} type 1
fix             drum all wall/gran model hertz tangential history mesh n_meshes 1 meshes cad
fix             front all wall/gran model hertz tangential history primitive type 2 yplane 0.0
fix             back all wall/gran model hertz tangential history primitive type 2 yplane {L}
fix             turn all move/mesh mesh cad rotate origin 0. 0. 0. axis 0. 1. 0. period {period}
fix             integr all nve/sphere
thermo          {every}
dump            d all custom {every} dump.*.txt id x y z radius
run             {steps}
"""
    open(os.path.join(out, "in.drum"), "w").write(deck)
    root = ["--allow-run-as-root"] if os.geteuid() == 0 else []
    t0 = time.time()
    subprocess.run(["mpirun", *root, "-np", "1", "liggghts", "-in", "in.drum", "-log", "log.txt"], cwd=out,
                   check=True, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    wall = time.time() - t0
    dumps = sorted(glob.glob(os.path.join(out, "dump.*.txt")), key=lambda s: int(s.split(".")[-2]))[-20:]
    angles = []
    for d in dumps:
        lines = open(d).read().splitlines()
        k = lines.index(next(l for l in lines if l.startswith("ITEM: ATOMS")))
        pts = [tuple(map(float, l.split()[1:4])) for l in lines[k + 1:] if l.strip()]
        angles.append(surface_angle(pts, R))
    lost = N - len(pts)
    return angles, wall, lost


for mu in a.frictions.split(","):
    s_angles, s_wall = sable(mu)
    l_angles, l_wall, lost = liggghts(mu)
    print(f"friction {mu}: sable {statistics.mean(s_angles):.1f} deg (sd {statistics.stdev(s_angles):.1f}), "
          f"LIGGGHTS {statistics.mean(l_angles):.1f} deg (sd {statistics.stdev(l_angles):.1f}) over the last "
          f"{len(s_angles)} snapshots; wall time, 1 core: sable {s_wall:.1f} s, LIGGGHTS {l_wall:.1f} s "
          f"(ratio {l_wall / s_wall:.2f}); LIGGGHTS lost {lost} beads")
