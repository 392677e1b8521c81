"""A servo written in Python: a bed of 500 glass beads settles, then a lid comes down and presses on it until the bed
carries a target pressure, its velocity set every 100 steps by a callback from the force the beads put on
it (as Yade scripts do with a PyRunner). Prints the compression curve — the bed's packing fraction against
the lid's pressure — and plots it with matplotlib when it is installed.

    pip install ./crates/sable-py        # once, from the repository's root
    python examples/python/compress.py [--pressure 2000] [--plot compress.png]

The scenario is built as a dict (the keys of the scenario files, docs/SCENARIOS.md).
"""

import argparse

import numpy as np

import sable

SIDE = 0.01  # m: the box is SIDE x SIDE
LID = 2.7 * SIDE  # m: the lid's height at the start, above the beads poured in


def scenario(count):
    glass = {"name": "glass", "young": 5e7, "poisson": 0.25, "density": 2500.0, "restitution": 0.3, "friction": 0.3}
    return {
        "simulation": {"dt": 2e-6, "t_end": 1.0},
        "fields": {"gravity": [0.0, 0.0, -9.81]},
        "contact": {"law": "hertz-mindlin"},
        "material": [glass],
        "box": {"min": [0.0, 0.0, 0.0], "max": [SIDE, SIDE, 4 * SIDE], "material": "glass"},
        "wall": [{"name": "lid", "point": [0.0, 0.0, LID], "normal": [0.0, 0.0, -1.0], "material": "glass"}],
        "particles": [{"kind": "random", "material": "glass", "count": count, "seed": 7,
                       "region_min": [0.0, 0.0, 0.0005], "region_max": [SIDE, SIDE, 2.5 * SIDE],
                       "radius_min": 0.0004, "radius_max": 0.0005}],
    }


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--pressure", type=float, default=2000.0, help="target pressure on the lid, Pa")
    ap.add_argument("--settle", type=float, default=0.1, help="time given to the bed to settle, s")
    ap.add_argument("--count", type=int, default=500, help="beads poured in")
    ap.add_argument("--plot", default="compress.png", help="PNG of the compression curve")
    args = ap.parse_args()

    sim = sable.Simulation.from_dict(scenario(args.count))
    sim.run(until=args.settle)
    # Bring the lid down fast to 2 mm above the bed (the lid is where the velocities set so far took it).
    top = (sim.positions[:, 2] + sim.radii).max()
    fast = 0.5
    sim.set_wall_velocity("lid", [0.0, 0.0, -fast])
    sim.run(until=sim.time + (LID - top - 0.002) / fast)
    area = SIDE * SIDE
    target = args.pressure * area  # N
    curve = []

    def servo(s):
        # The beads push the lid up (+z): a proportional servo on the lid's speed, at most 5 cm/s.
        force = s.wall_loads()["lid"][0][2]
        lid = s.wall_velocity("lid")
        speed = 0.05 * np.clip((target - force) / target, -1.0, 1.0)
        s.set_wall_velocity("lid", [0.0, 0.0, -speed])
        top = (s.positions[:, 2] + s.radii).max()
        phi = (4.0 / 3.0 * np.pi * s.radii**3).sum() / (area * top)
        curve.append((force / area, phi))
        if abs(force - target) < 0.01 * target and abs(lid[2]) < 1e-4:
            s.stop()

    sim.run(callback=servo, every=100)
    pressure, phi = curve[-1]
    print(f"{len(sim)} beads: the lid holds {pressure:.0f} Pa (target {args.pressure:.0f}) at t = {sim.time:.3f} s")
    print(f"packing fraction under the lid {phi:.4f} (whole bed: spheres over the box up to the highest bead)")

    try:
        import matplotlib

        matplotlib.use("Agg")
        import matplotlib.pyplot as plt
    except ImportError:
        print("matplotlib is not installed: no plot (pip install matplotlib)")
        return
    p, f = np.array(curve).T
    loaded = p > 0.01 * args.pressure
    fig, ax = plt.subplots(figsize=(6, 4))
    ax.plot(p[loaded], f[loaded], ".-")
    ax.set_xlabel("pressure on the lid (Pa)")
    ax.set_ylabel("packing fraction of the bed")
    fig.tight_layout()
    fig.savefig(args.plot, dpi=120)
    print(f"wrote {args.plot}")


if __name__ == "__main__":
    main()
