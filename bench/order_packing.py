"""Writes a benchmark packing (the CSV `sable bench --input` reads) with its rows in another order, to measure
what the particles' order in memory costs (BENCHMARKS.md, fourteenth session).

    python3 bench/order_packing.py IN.csv OUT.csv shuffle [--seed 1]
    python3 bench/order_packing.py IN.csv OUT.csv morton --cell 0.0015
    python3 bench/order_packing.py IN.csv OUT.csv raster --cell 0.0005

shuffle: a random permutation (Python's random.Random(seed).shuffle); morton: the Z-order curve of cubic cells
of side CELL (m) over the centres' bounding box; raster: the same cells x fastest, then y, then z (what
sable's `order::raster_order` does with cells one smallest radius wide). Ties keep the input's order.
"""

import argparse
import random


def spread(v):
    r = 0
    for k in range(21):
        r |= ((v >> k) & 1) << (3 * k)
    return r


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("input")
    ap.add_argument("output")
    ap.add_argument("order", choices=["shuffle", "morton", "raster"])
    ap.add_argument("--cell", type=float, default=0.0005)
    ap.add_argument("--seed", type=int, default=1)
    a = ap.parse_args()
    lines = open(a.input).read().splitlines(True)
    head = [l for l in lines[:2] if l.startswith("#") or l.startswith("x")]
    rows = lines[len(head):]
    if a.order == "shuffle":
        random.Random(a.seed).shuffle(rows)
    else:
        pts = [tuple(map(float, l.split(",")[:3])) for l in rows]
        lo = [min(p[k] for p in pts) for k in range(3)]
        cells = [tuple(int((p[k] - lo[k]) / a.cell) for k in range(3)) for p in pts]
        if a.order == "morton":
            key = lambda i: (spread(cells[i][0]) | spread(cells[i][1]) << 1 | spread(cells[i][2]) << 2, i)
        else:
            key = lambda i: (cells[i][2], cells[i][1], cells[i][0], i)
        rows = [rows[i] for i in sorted(range(len(rows)), key=key)]
    open(a.output, "w").writelines(head + rows)


main()
