#!/usr/bin/env python3
"""The cost of a mesh's candidate grid on long thin triangles (issue 31, item 5): writes 1000 random
slivers across a 1 m square and a 2000-triangle fan (0.1 mm particles above them) and times `sable check`
on each, the median of REPEAT runs.
    python3 bench/sliver_mesh.py [--sable target/release/sable] [--repeat 3] [--out /tmp/sable-slivers]"""
import argparse, math, os, random, statistics, subprocess, time

p = argparse.ArgumentParser()
p.add_argument("--sable", default="target/release/sable")
p.add_argument("--repeat", type=int, default=3)
p.add_argument("--out", default="/tmp/sable-slivers")
a = p.parse_args()
os.makedirs(a.out, exist_ok=True)


def stl(name, triangles):
    with open(os.path.join(a.out, name), "w") as f:
        f.write("solid s\n")
        for tri in triangles:
            f.write("facet normal 0 0 1\nouter loop\n")
            for v in tri:
                f.write("vertex %r %r %r\n" % v)
            f.write("endloop\nendfacet\n")
        f.write("endsolid s\n")


random.seed(1)
slivers = []
for _ in range(1000):
    y0, y1 = random.random(), random.random()
    slivers.append([(0.0, y0, 0.0), (1.0, y1, 0.0), (1.0, min(y1 + 1e-4, 1.0), 0.0)])
stl("slivers.stl", slivers)
n = 2000
ring = [(0.5 + 0.5 * math.cos(2 * math.pi * k / n), 0.5 + 0.5 * math.sin(2 * math.pi * k / n), 0.0) for k in range(n + 1)]
stl("fan.stl", [[(0.5, 0.5, 0.0), ring[k], ring[k + 1]] for k in range(n)])
for mesh in ["slivers.stl", "fan.stl"]:
    scenario = os.path.join(a.out, mesh.replace(".stl", ".toml"))
    open(scenario, "w").write(f"""[simulation]
dt = 1e-6
t_end = 1e-5
threads = 1

[fields]
gravity = [0.0, 0.0, -9.81]

[[material]]
name = "glass"
young = 5e7
poisson = 0.25
density = 2500.0
restitution = 0.5
friction = 0.5

[domain]
min = [0.0, 0.0, -0.01]
max = [1.0, 1.0, 0.1]

[[mesh]]
file = "{mesh}"
material = "glass"

[[particles]]
kind = "list"
radius = 0.0001
positions = [[0.5, 0.5, 0.001], [0.2, 0.3, 0.002]]
""")
    times = []
    for _ in range(a.repeat):
        t0 = time.time()
        subprocess.run([os.path.abspath(a.sable), "check", scenario], check=True, stdout=subprocess.DEVNULL)
        times.append(time.time() - t0)
    print(f"{mesh}: sable check {statistics.median(times):.2f} s (median of {a.repeat})")
