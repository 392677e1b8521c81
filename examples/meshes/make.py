#!/usr/bin/env python3
"""Writes the STL files of the examples (ASCII, coordinates with every digit of a double):
incline.stl, a 25° incline of 250 triangles for examples/incline.toml;
drum.stl, a cylinder of radius 30 mm about the y axis in 96 facets, from y = -1 mm to 11 mm, for
bench/drum_liggghts.py (the same drum in sable and LIGGGHTS);
hopper.stl, the conical bottom of a hopper (half-angle 30° from the vertical, an orifice of 12 mm, 30 mm
across at the top) for examples/hopper.toml.
Run from anywhere: python3 examples/meshes/make.py"""
import math
import os

HERE = os.path.dirname(os.path.abspath(__file__))


def write(name, triangles):
    with open(os.path.join(HERE, name), "w") as f:
        f.write(f"solid {name[:-4]}\n")
        for a, b, c in triangles:
            u = [b[k] - a[k] for k in range(3)]
            v = [c[k] - a[k] for k in range(3)]
            n = [u[1] * v[2] - u[2] * v[1], u[2] * v[0] - u[0] * v[2], u[0] * v[1] - u[1] * v[0]]
            norm = math.sqrt(sum(x * x for x in n))
            f.write("  facet normal %r %r %r\n    outer loop\n" % tuple(x / norm for x in n))
            for p in (a, b, c):
                f.write("      vertex %r %r %r\n" % tuple(p))
            f.write("    endloop\n  endfacet\n")
        f.write(f"endsolid {name[:-4]}\n")


def incline(length=0.5, width=0.1, nx=25, ny=5, theta=math.radians(25.0)):
    """The strip [0, length] x [-width/2, width/2] tilted by theta about y (descending along +x), in squares
    cut along alternate diagonals."""
    def at(i, j):
        s, y = length * i / nx, width * (j / ny - 0.5)
        return (s * math.cos(theta), y, -s * math.sin(theta))

    tris = []
    for j in range(ny):
        for i in range(nx):
            a, b, c, d = at(i, j), at(i + 1, j), at(i + 1, j + 1), at(i, j + 1)
            tris += [(a, b, c), (a, c, d)] if (i + j) % 2 == 0 else [(a, b, d), (b, c, d)]
    return tris


def cone(r_bottom=0.006, r_top=0.015, half_angle=math.radians(30.0), n=48):
    """The side of a cone frustum about the z axis from z = 0 (radius r_bottom) up to radius r_top, opening
    at half_angle from the vertical, in n segments."""
    h = (r_top - r_bottom) / math.tan(half_angle)

    def ring(r, z, k):
        a = 2 * math.pi * (k % n) / n  # the last ring point is the first (one welded seam)
        return (r * math.cos(a), r * math.sin(a), z)

    tris = []
    for k in range(n):
        a, b = ring(r_bottom, 0.0, k), ring(r_bottom, 0.0, k + 1)
        c, d = ring(r_top, h, k + 1), ring(r_top, h, k)
        tris += [(a, b, c), (a, c, d)]
    return tris


def cylinder(radius=0.03, y0=-0.001, y1=0.011, n=96):
    """The side of a cylinder about the y axis, its n vertices on the circle of `radius`."""
    def at(k, y):
        a = 2 * math.pi * (k % n) / n
        return (radius * math.cos(a), y, radius * math.sin(a))

    tris = []
    for k in range(n):
        a, b, c, d = at(k, y0), at(k + 1, y0), at(k + 1, y1), at(k, y1)
        tris += [(a, b, c), (a, c, d)]
    return tris


if __name__ == "__main__":
    write("incline.stl", incline())
    write("hopper.stl", cone())
    write("drum.stl", cylinder())
