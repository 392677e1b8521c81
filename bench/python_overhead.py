"""The per-step cost of driving sable from a Python loop: `step(1)` called N times against one
`run(steps=N)`, on the same scenario from the same state, in one process.

    pip install ./crates/sable-py
    python bench/python_overhead.py [--repeat 5]

Prints, per scenario, the median seconds of each way over the repeats and the overhead per step call
(µs). The scenarios: examples/free-fall.toml (one particle: the overhead alone) and the first 1000 steps
of examples/settling-column.toml (2000 beads falling, before they touch).
"""

import argparse
import pathlib
import statistics
import time

import sable

ROOT = pathlib.Path(__file__).resolve().parents[1]
# (name, scenario, steps, threads): threads=None is rayon's global pool (all cores), a number a pool of
# the simulation's own, which each call hands the steps to.
CASES = [
    ("free-fall (1 particle), threads=None", "examples/free-fall.toml", 20000, None),
    ("free-fall (1 particle), threads=1", "examples/free-fall.toml", 20000, 1),
    ("settling-column (2000), threads=1", "examples/settling-column.toml", 1000, 1),
    ("settling-column (2000), threads=2", "examples/settling-column.toml", 1000, 2),
]


def timed(path, steps, threads, loop):
    sim = sable.Simulation.from_file(ROOT / path, threads=threads)
    sim.step(1)  # the first step builds what later steps reuse; both ways start after it
    start = time.perf_counter()
    if loop:
        for _ in range(steps):
            sim.step(1)
    else:
        sim.run(steps=steps)
    seconds = time.perf_counter() - start
    return seconds, sim.checkpoint()


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--repeat", type=int, default=5)
    args = ap.parse_args()
    print(f"sable {sable.__version__}, medians of {args.repeat}")
    print("| scenario | steps | run(steps=N) s | N x step(1) s | overhead per step(1) |")
    print("|---|---|---|---|---|")
    for name, path, steps, threads in CASES:
        runs, loops = [], []
        for _ in range(args.repeat):
            s, a = timed(path, steps, threads, loop=False)
            runs.append(s)
            s, b = timed(path, steps, threads, loop=True)
            loops.append(s)
            assert a == b, "the two ways must end in the same state"
        r, l = statistics.median(runs), statistics.median(loops)
        print(f"| {name} | {steps} | {r:.4f} | {l:.4f} | {(l - r) / steps * 1e6:.2f} µs ({(l / r - 1) * 100:+.1f}%) |")


if __name__ == "__main__":
    main()
