"""A column of 2000 glass beads settling in a box, run from Python: the packing fraction of the bed
measured with numpy as the run goes, against sable's own measurement, and plotted with matplotlib when it
is installed.

    pip install ./crates/sable-py        # once, from the repository's root
    python examples/python/column.py [--t-end 0.3] [--plot column.png]

The scenario is examples/settling-column.toml, with a [[measure]] region added as TOML text: sable's
measurement cuts the spheres exactly at the region's faces; the numpy estimate below counts whole spheres
whose centre is inside, so the two agree to within the spheres cut by the faces.
"""

import argparse
import pathlib

import numpy as np

import sable

HERE = pathlib.Path(__file__).resolve().parent
SCENARIO = HERE.parent / "settling-column.toml"
# The bed's middle: 3 cm x 3 cm, from 5 to 15 mm high (the settled bed is about 2.5 cm deep).
LO, HI = np.array([0.0, 0.0, 0.005]), np.array([0.03, 0.03, 0.015])
MEASURE = f"""
[[measure]]
name = "bed"
min = {LO.tolist()}
max = {HI.tolist()}
every = 5000
"""


def packing_fraction(sim):
    """Whole spheres whose centre lies in the region, over its volume (a copy of the state: numpy)."""
    x, r = sim.positions, sim.radii
    inside = np.all((x >= LO) & (x <= HI), axis=1)
    return (4.0 / 3.0 * np.pi * r[inside] ** 3).sum() / np.prod(HI - LO)


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--t-end", type=float, default=None, help="end time, s (default: the scenario's, 0.3 s)")
    ap.add_argument("--plot", default="column.png", help="PNG of the packing fraction against time")
    args = ap.parse_args()

    text = SCENARIO.read_text() + MEASURE
    sim = sable.Simulation.from_toml(text, base_dir=SCENARIO.parent, name="settling-column")
    times, phis = [], []

    def measure(s):
        times.append(s.time)
        phis.append(packing_fraction(s))

    sim.run(until=args.t_end, callback=measure, every=5000)
    bed = sim.measurements()["bed"]
    print(f"{len(sim)} beads, t = {sim.time:.3f} s, {sim.steps} steps")
    print(f"packing fraction of the bed: numpy (whole spheres) {phis[-1]:.4f}, "
          f"sable (spheres cut at the faces) {bed['packing_fraction'][-1]:.4f}")
    print(f"coordination {bed['coordination'][-1]:.2f}, pressure {bed['pressure_Pa'][-1]:.1f} Pa")

    try:
        import matplotlib

        matplotlib.use("Agg")
        import matplotlib.pyplot as plt
    except ImportError:
        print("matplotlib is not installed: no plot (pip install matplotlib)")
        return
    fig, ax = plt.subplots(figsize=(6, 4))
    ax.plot(times, phis, "o-", label="numpy: whole spheres with their centre inside")
    ax.plot(bed["time_s"], bed["packing_fraction"], "s--", label="sable: spheres cut at the faces")
    ax.set_xlabel("time (s)")
    ax.set_ylabel("packing fraction of the bed")
    ax.legend()
    fig.tight_layout()
    fig.savefig(args.plot, dpi=120)
    print(f"wrote {args.plot}")


if __name__ == "__main__":
    main()
