"""The free surface of a drum's bed, for the bench scripts (bench/drum.py, bench/drum_liggghts.py)."""
import math


def surface_angle(points, radius, bin_width=0.002):
    """Dynamic angle of repose (degrees) of the bed whose particle centres are `points` (x, y, z) in a drum
    of `radius` about y: the highest centre in bins of `bin_width` along x over |x| < 0.6 radius (away from
    the wall), and the slope of the least-squares line through those tops."""
    bins = {}
    for x, _, z in points:
        if abs(x) < 0.6 * radius:
            k = math.floor(x / bin_width)
            bins[k] = max(bins.get(k, -1.0), z)
    xs = [(k + 0.5) * bin_width for k in bins]
    zs = list(bins.values())
    xm, zm = sum(xs) / len(xs), sum(zs) / len(zs)
    slope = sum((x - xm) * (z - zm) for x, z in zip(xs, zs)) / sum((x - xm) ** 2 for x in xs)
    return math.degrees(math.atan(abs(slope)))
