//! The regular grid of sub-domains: which rank owns a point, and which ranks lie within reach of a point
//! or of a sub-domain.

use glam::DVec3;

use crate::error::ParamError;

/// A box cut into `dims[0] × dims[1] × dims[2]` equal sub-domains, one per rank (rank of cell
/// (a, b, c): `a + dims[0] (b + dims[1] c)`). Along a periodic axis the box is the periodic one and the
/// last cell touches the first; along the others the outer cells reach to infinity, so every point has
/// an owner.
#[derive(Debug, Clone, PartialEq)]
pub struct Grid {
    dims: [usize; 3],
    lo: DVec3,
    hi: DVec3,
    periodic: [bool; 3],
}

impl Grid {
    /// The grid of `ranks` sub-domains of the box `[lo, hi]` (m) whose sub-domains have the least surface
    /// (so the fewest ghosts): every factorisation `ranks = a b c` is tried, ties going to the one that
    /// cuts x most, then y. Axes of zero length are never cut.
    pub fn new(ranks: usize, lo: DVec3, hi: DVec3, periodic: [bool; 3]) -> Result<Self, ParamError> {
        if ranks == 0 {
            return Err(ParamError::new("ranks", "0", "at least one"));
        }
        for k in 0..3 {
            if !(lo[k].is_finite() && hi[k].is_finite() && lo[k] <= hi[k]) {
                return Err(ParamError::new(
                    "decomposition box",
                    format!("[{}, {}] on axis {k}", lo[k], hi[k]),
                    "finite bounds with min <= max",
                ));
            }
        }
        let len = hi - lo;
        let mut best: Option<(f64, [usize; 3])> = None;
        for a in (1..=ranks).rev().filter(|a| ranks.is_multiple_of(*a)) {
            for b in (1..=ranks / a).rev().filter(|b| (ranks / a).is_multiple_of(*b)) {
                let d = [a, b, ranks / a / b];
                if (0..3).any(|k| d[k] > 1 && len[k] <= 0.0) {
                    continue;
                }
                let w = DVec3::new(len.x / a as f64, len.y / b as f64, len.z / d[2] as f64);
                let surface = w.x * w.y + w.y * w.z + w.z * w.x;
                // Strictly smaller only: the first factorisation found (most cuts along x) wins ties.
                if best.is_none_or(|(s, _)| surface < s * (1.0 - 1e-12)) {
                    best = Some((surface, d));
                }
            }
        }
        let Some((_, dims)) = best else {
            return Err(ParamError::new(
                "ranks",
                ranks.to_string(),
                "a number of ranks the box can be cut into (its flat axes cannot be cut)",
            ));
        };
        Ok(Grid { dims, lo, hi, periodic })
    }

    /// The grid of `dims` sub-domains of the box `[lo, hi]` (m), for `ranks` ranks: their product must be
    /// `ranks`, and an axis of zero length cannot be cut.
    pub fn with_dims(
        ranks: usize,
        dims: [usize; 3],
        lo: DVec3,
        hi: DVec3,
        periodic: [bool; 3],
    ) -> Result<Self, ParamError> {
        let g = Grid::new(1, lo, hi, periodic)?;
        let shown = format!("{}x{}x{}", dims[0], dims[1], dims[2]);
        if dims.iter().product::<usize>() != ranks {
            return Err(ParamError::new(
                "grid",
                shown,
                format!("sub-domains whose product is the number of ranks, {ranks}"),
            ));
        }
        if (0..3).any(|k| dims[k] > 1 && hi[k] - lo[k] <= 0.0) {
            return Err(ParamError::new(
                "grid",
                shown,
                "no cut along an axis of zero length (the particles' extent there)",
            ));
        }
        Ok(Grid { dims, ..g })
    }

    /// Sub-domains along each axis.
    pub fn dims(&self) -> [usize; 3] {
        self.dims
    }

    /// The box the sub-domains cut, m: lower and upper corners.
    pub fn bounds(&self) -> (DVec3, DVec3) {
        (self.lo, self.hi)
    }

    /// The periodic axes.
    pub fn periodic(&self) -> [bool; 3] {
        self.periodic
    }

    /// The number of sub-domains (ranks).
    pub fn ranks(&self) -> usize {
        self.dims.iter().product()
    }

    /// Width of the sub-domains along each axis, m.
    pub fn widths(&self) -> DVec3 {
        let d = DVec3::new(self.dims[0] as f64, self.dims[1] as f64, self.dims[2] as f64);
        (self.hi - self.lo) / d
    }

    /// The cell index along axis `k` of coordinate `x` (clamped into the grid; on a periodic axis `x` is
    /// taken wrapped into the box), as a signed integer before clamping or wrapping.
    fn raw_cell(&self, x: f64, k: usize) -> i64 {
        let w = self.widths()[k];
        if self.dims[k] == 1 || w <= 0.0 {
            return 0;
        }
        ((x - self.lo[k]) / w).floor() as i64
    }

    fn fold(&self, c: i64, k: usize) -> usize {
        let n = self.dims[k] as i64;
        if self.periodic[k] { c.rem_euclid(n) as usize } else { c.clamp(0, n - 1) as usize }
    }

    /// The rank of the sub-domain at cell `(a, b, c)`.
    pub fn rank_of_cell(&self, c: [usize; 3]) -> usize {
        c[0] + self.dims[0] * (c[1] + self.dims[1] * c[2])
    }

    /// The cell of rank `r`.
    pub fn cell_of_rank(&self, r: usize) -> [usize; 3] {
        [r % self.dims[0], (r / self.dims[0]) % self.dims[1], r / (self.dims[0] * self.dims[1])]
    }

    /// The rank owning point `x` (m; non-finite coordinates go to the first cell).
    pub fn owner(&self, x: DVec3) -> usize {
        let c = [0, 1, 2].map(|k| if x[k].is_finite() { self.fold(self.raw_cell(x[k], k), k) } else { 0 });
        self.rank_of_cell(c)
    }

    /// The ranks, other than `me`, whose sub-domain comes within `reach` (m) of `x` along every axis
    /// (a cube around `x`, a superset of the ball), appended to `out` in ascending order.
    pub fn near(&self, x: DVec3, reach: f64, me: usize, out: &mut Vec<usize>) {
        let start = out.len();
        let ranges = [0, 1, 2].map(|k| self.cells_within(x[k], x[k], reach, k));
        for &c in &ranges[2] {
            for &b in &ranges[1] {
                for &a in &ranges[0] {
                    let r = self.rank_of_cell([a, b, c]);
                    if r != me {
                        out.push(r);
                    }
                }
            }
        }
        out[start..].sort_unstable();
    }

    /// The ranks, other than `rank`, whose sub-domain comes within `reach` (m) of its own along every
    /// axis: those it may exchange particles with when none moves more than `reach` from its owner's
    /// sub-domain. Ascending.
    pub fn partners(&self, rank: usize, reach: f64) -> Vec<usize> {
        let cell = self.cell_of_rank(rank);
        let w = self.widths();
        let ranges = [0, 1, 2].map(|k| {
            let lo = self.lo[k] + cell[k] as f64 * w[k];
            self.cells_within(lo, lo + w[k], reach, k)
        });
        let mut out = Vec::new();
        for &c in &ranges[2] {
            for &b in &ranges[1] {
                for &a in &ranges[0] {
                    let r = self.rank_of_cell([a, b, c]);
                    if r != rank {
                        out.push(r);
                    }
                }
            }
        }
        out.sort_unstable();
        out.dedup();
        out
    }

    /// The cells along axis `k` within `reach` of the interval `[x0, x1]`, each once.
    fn cells_within(&self, x0: f64, x1: f64, reach: f64, k: usize) -> Vec<usize> {
        let n = self.dims[k];
        if n == 1 || !(x0.is_finite() && x1.is_finite()) {
            return vec![self.fold(0, k)];
        }
        // A hair inside the interval's ends, so that a sub-domain's own faces do not count its far
        // neighbours as touching.
        let w = self.widths()[k];
        let (a, b) = (self.raw_cell(x0 - reach, k), self.raw_cell(x1 + reach - 1e-12 * w, k));
        if self.periodic[k] && b - a + 1 >= n as i64 {
            return (0..n).collect();
        }
        let mut cells: Vec<usize> = (a..=b).map(|c| self.fold(c, k)).collect();
        cells.sort_unstable();
        cells.dedup();
        cells
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_grid_cuts_the_longest_axes_and_owns_every_point() {
        let g = Grid::new(4, DVec3::ZERO, DVec3::new(4.0, 1.0, 1.0), [false; 3]).unwrap();
        assert_eq!(g.dims(), [4, 1, 1]);
        let g = Grid::new(4, DVec3::ZERO, DVec3::new(2.0, 2.0, 0.5), [false; 3]).unwrap();
        assert_eq!(g.dims(), [2, 2, 1]);
        assert_eq!(g.owner(DVec3::new(-5.0, 0.5, 0.0)), 0);
        assert_eq!(g.owner(DVec3::new(1.5, 0.5, 9.0)), 1);
        assert_eq!(g.owner(DVec3::new(1.5, 1.5, 0.0)), 3);
        // A flat axis is never cut; 3 ranks over a square cut one axis.
        assert!(Grid::new(4, DVec3::ZERO, DVec3::new(1.0, 0.0, 0.0), [false; 3]).is_ok());
        assert_eq!(Grid::new(4, DVec3::ZERO, DVec3::new(1.0, 0.0, 0.0), [false; 3]).unwrap().dims(), [4, 1, 1]);
        assert!(Grid::new(0, DVec3::ZERO, DVec3::ONE, [false; 3]).is_err());
        let g = Grid::with_dims(4, [1, 4, 1], DVec3::ZERO, DVec3::new(4.0, 1.0, 1.0), [false; 3]).unwrap();
        assert_eq!(g.owner(DVec3::new(3.9, 0.6, 0.5)), 2);
        assert!(Grid::with_dims(4, [2, 1, 1], DVec3::ZERO, DVec3::ONE, [false; 3]).is_err());
        assert!(Grid::with_dims(2, [1, 1, 2], DVec3::ZERO, DVec3::new(1.0, 1.0, 0.0), [false; 3]).is_err());
    }

    #[test]
    fn neighbours_wrap_on_periodic_axes_and_not_on_the_others() {
        let g = Grid::new(4, DVec3::ZERO, DVec3::new(4.0, 0.1, 0.1), [true, false, false]).unwrap();
        assert_eq!(g.partners(0, 0.1), vec![1, 3]);
        let mut out = Vec::new();
        g.near(DVec3::new(0.05, 0.0, 0.0), 0.1, 0, &mut out);
        assert_eq!(out, vec![3]);
        out.clear();
        g.near(DVec3::new(3.95, 0.0, 0.0), 0.1, 3, &mut out);
        assert_eq!(out, vec![0]);
        let g = Grid::new(4, DVec3::ZERO, DVec3::new(4.0, 0.1, 0.1), [false; 3]).unwrap();
        assert_eq!(g.partners(0, 0.1), vec![1]);
        assert_eq!(g.partners(1, 1.5), vec![0, 2, 3]);
        // Two sub-domains along a periodic axis: each is the other's neighbour on both sides, once.
        let g = Grid::new(2, DVec3::ZERO, DVec3::new(2.0, 0.1, 0.1), [true, false, false]).unwrap();
        assert_eq!(g.partners(0, 0.1), vec![1]);
    }
}
