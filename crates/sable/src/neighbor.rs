//! Neighbour search: a cell-linked list builds a Verlet list (half list in compressed-row form), kept
//! until some particle has moved more than half the skin since the build.
//!
//! A pair (i, j), i < j, is listed when `|x_i − x_j| < R_i + R_j + skin`. Between builds no particle moves
//! more than skin/2, so no pair can come into contact unlisted. Cells are cubes of side
//! `2 R_max + skin` (larger when that would make more than [`max_cells`] of them), so candidates lie in the
//! 27 cells around a particle's own; the build costs O(N). Any positions can be held: the grid spans the
//! finite ones without overflow, and non-finite ones match nothing.
//! Rows are sorted by j, which lets the contact history be carried to the new list by a merge.

use glam::DVec3;
use rayon::prelude::*;

use crate::domain::{Image, Periodic};

/// Most cells a grid may have; beyond it the cells grow (particles spread very far apart).
const MAX_CELLS: usize = 1 << 24;

/// Most cells of the grid for `n` particles: eight per particle (at least 4096, at most 2^24),
/// so that the grid's memory is bounded by the particle count, whatever the particles' spread. A packed
/// granular bed fills about one cell in two, so this bound never binds there; two particles far apart
/// get a few large cells instead of millions of empty ones.
pub fn max_cells(n: usize) -> usize {
    n.saturating_mul(8).clamp(4096, MAX_CELLS)
}

/// A half Verlet list in compressed-row form.
#[derive(Debug, Clone, Default)]
pub struct NeighborList {
    skin: f64,
    /// Row i holds the slots `row_start[i]..row_start[i + 1]`.
    pub row_start: Vec<u32>,
    /// Column (j) of each slot, ascending within a row.
    pub cols: Vec<u32>,
    /// Row (i) of each slot (derived from `row_start`), so that a scan over slots needs no loop per row.
    rows: Vec<u32>,
    positions_at_build: Vec<DVec3>,
    builds: u64,
    /// Cells of the last build's grid.
    cells: usize,
    /// The next rebuild test fails whatever the displacements ([`NeighborList::expire`]).
    expired: bool,
}

impl NeighborList {
    /// An empty list with Verlet skin `skin` (m).
    pub fn new(skin: f64) -> Self {
        NeighborList { skin, ..Default::default() }
    }

    /// The skin, in m.
    pub fn skin(&self) -> f64 {
        self.skin
    }

    /// Cells of the grid of the last build (at most [`max_cells`] of the particle count).
    pub fn cells(&self) -> usize {
        self.cells
    }

    /// Number of builds so far.
    pub fn builds(&self) -> u64 {
        self.builds
    }

    /// Number of listed pairs.
    pub fn len(&self) -> usize {
        self.cols.len()
    }

    /// True when no pair is listed.
    pub fn is_empty(&self) -> bool {
        self.cols.is_empty()
    }

    /// True when the list must be rebuilt for positions `pos`: never built, another particle count, or a
    /// particle moved more than half the skin since the build.
    pub fn needs_rebuild(&self, pos: &[DVec3]) -> bool {
        let Some((x0, limit)) = self.rebuild_reference(pos.len()) else {
            return true;
        };
        // Blocks without an early exit inside, so the compiler vectorises them.
        let moved_far = |(xs, x0s): (&[DVec3], &[DVec3])| {
            xs.iter().zip(x0s).fold(false, |far, (x, x0)| far | ((*x - *x0).length_squared() > limit))
        };
        const BLOCK: usize = 1024;
        if crate::par::parallel(pos.len()) {
            pos.par_chunks(BLOCK).zip(x0.par_chunks(BLOCK)).any(moved_far)
        } else {
            pos.chunks(BLOCK).zip(x0.chunks(BLOCK)).any(moved_far)
        }
    }

    /// The positions of the last build (m) and the squared displacement (m²) beyond which a particle
    /// calls for a rebuild, for `n` particles; `None` when the list must be rebuilt anyway (never built,
    /// another particle count).
    pub fn rebuild_reference(&self, n: usize) -> Option<(&[DVec3], f64)> {
        (self.builds > 0 && !self.expired && n == self.positions_at_build.len())
            .then_some((&self.positions_at_build[..], 0.25 * self.skin * self.skin))
    }

    /// Makes the list call for a rebuild at its next test, whatever the displacements (the particles it
    /// must hold changed: another process's were handed over).
    pub fn expire(&mut self) {
        self.expired = true;
    }

    /// Drifts the particles, `x += v h` (`h` in s), and returns [`NeighborList::needs_rebuild`] for the new
    /// positions, in one pass.
    pub fn drift(&self, pos: &mut [DVec3], vel: &[DVec3], h: f64) -> bool {
        let Some((x0, limit)) = self.rebuild_reference(pos.len()) else {
            pos.iter_mut().zip(vel).for_each(|(x, v)| *x += *v * h);
            return true;
        };
        const BLOCK: usize = 1024;
        let block = |(xs, (vs, x0s)): (&mut [DVec3], (&[DVec3], &[DVec3]))| {
            let mut far = false;
            for ((x, v), x0) in xs.iter_mut().zip(vs).zip(x0s) {
                let moved = *x + *v * h;
                *x = moved;
                far |= (moved - *x0).length_squared() > limit;
            }
            far
        };
        if crate::par::parallel(pos.len()) {
            pos.par_chunks_mut(BLOCK)
                .zip(vel.par_chunks(BLOCK).zip(x0.par_chunks(BLOCK)))
                .map(block)
                .reduce(|| false, |a, b| a | b)
        } else {
            block((pos, (vel, x0)))
        }
    }

    /// Starts a build for particles at `pos`: counts it, keeps the positions, empties the rows; false
    /// (with an empty list) when there are no particles.
    fn start_build(&mut self, pos: &[DVec3]) -> bool {
        self.builds += 1;
        self.expired = false;
        self.positions_at_build.clear();
        self.positions_at_build.extend_from_slice(pos);
        self.row_start.clear();
        self.cols.clear();
        if pos.is_empty() {
            self.row_start.push(0);
            self.rows.clear();
        }
        !pos.is_empty()
    }

    /// Ends a build: the rows found per block of particles (their columns, and each row's length),
    /// concatenated in block order.
    fn assemble(&mut self, blocks: Vec<(Vec<u32>, Vec<u32>)>) {
        let total: usize = blocks.iter().map(|b| b.0.len()).sum();
        let rows: usize = blocks.iter().map(|b| b.1.len()).sum();
        self.cols.reserve_exact(total);
        self.row_start.reserve_exact(rows + 1);
        self.row_start.push(0);
        for (cols, lens) in blocks {
            self.cols.extend_from_slice(&cols);
            for len in lens {
                let last = *self.row_start.last().unwrap_or(&0);
                self.row_start.push(last + len);
            }
        }
        self.rows = csr_rows(&self.row_start);
    }

    /// Builds the list for particles at `pos` with radii `radius`.
    pub fn build(&mut self, pos: &[DVec3], radius: &[f64]) {
        let n = pos.len();
        if !self.start_build(pos) {
            return;
        }
        let r_max = radius.iter().copied().filter(|r| r.is_finite()).fold(0.0, f64::max);
        // The grid spans the finite positions; a non-finite one (a blow-up in progress, which the
        // health check reports after the step) goes to a border cell and matches no other particle.
        let (lo, hi) = pos
            .iter()
            .filter(|x| x.is_finite())
            .fold((DVec3::splat(f64::INFINITY), DVec3::splat(f64::NEG_INFINITY)), |(lo, hi), x| {
                (lo.min(*x), hi.max(*x))
            });
        let (lo, hi) = if lo.x <= hi.x { (lo, hi) } else { (DVec3::ZERO, DVec3::ZERO) };
        // Offsets from `lo` are taken in halves, `x/2 − lo/2`, which stays finite for any finite
        // positions (a span of ±1e308 overflows `x − lo`); the grid's cells are then indexed exactly.
        let half_span = hi * 0.5 - lo * 0.5;
        let half_lo = lo * 0.5;
        let max_cells = max_cells(n);
        let mut half_cell = (r_max + 0.5 * self.skin).max(f64::MIN_POSITIVE);
        let dims = |half_cell: f64| {
            let d = (half_span / half_cell).floor() + DVec3::ONE;
            // `as usize` saturates: an infinite count becomes usize::MAX, which the loop below refuses.
            [d.x as usize, d.y as usize, d.z as usize]
        };
        while dims(half_cell).iter().map(|&d| d as f64).product::<f64>() > max_cells as f64 {
            half_cell *= 2.0;
        }
        let [nx, ny, nz] = dims(half_cell);
        let cell_of = |x: DVec3| {
            let c = ((x * 0.5 - half_lo) / half_cell).floor();
            // Saturating casts: NaN and negative offsets go to 0, beyond the grid to its last cell.
            let (cx, cy, cz) = ((c.x as usize).min(nx - 1), (c.y as usize).min(ny - 1), (c.z as usize).min(nz - 1));
            (cx, cy, cz)
        };
        // Counting sort of particles by cell.
        let n_cells = nx * ny * nz;
        self.cells = n_cells;
        let (cell_start, sorted) = sort_by_cell(
            pos.iter().map(|x| {
                let (cx, cy, cz) = cell_of(*x);
                (cz * ny + cy) * nx + cx
            }),
            n_cells,
        );
        let skin = self.skin;
        // Positions and radii in cell order: the candidates of one x-row of cells are then read as one
        // contiguous run instead of gathered from the particle arrays.
        let sorted_xr: Vec<[f64; 4]> = sorted
            .iter()
            .map(|&j| {
                let x = pos[j as usize];
                [x.x, x.y, x.z, radius[j as usize]]
            })
            .collect();
        // Rows are found per block of particles into one vector per block (not one per row), then
        // concatenated: few allocations, and no second pass over the distances.
        const BLOCK: usize = 1024;
        let blocks: Vec<(Vec<u32>, Vec<u32>)> = (0..n.div_ceil(BLOCK))
            .into_par_iter()
            .map(|b| {
                let (i0, i1) = (b * BLOCK, ((b + 1) * BLOCK).min(n));
                let mut cols = Vec::with_capacity((i1 - i0) * 8);
                let mut lens = Vec::with_capacity(i1 - i0);
                for i in i0..i1 {
                    let start = cols.len();
                    let (xi, ri) = (pos[i], radius[i]);
                    let (cx, cy, cz) = cell_of(xi);
                    for z in cz.saturating_sub(1)..=(cz + 1).min(nz - 1) {
                        for y in cy.saturating_sub(1)..=(cy + 1).min(ny - 1) {
                            let row_cells = (z * ny + y) * nx;
                            let (c0, c1) = (row_cells + cx.saturating_sub(1), row_cells + (cx + 1).min(nx - 1));
                            // The cells of one x-row are contiguous in the sorted order.
                            let run = cell_start[c0] as usize..cell_start[c1 + 1] as usize;
                            for (&j, xr) in sorted[run.clone()].iter().zip(&sorted_xr[run]) {
                                let d = xi - DVec3::new(xr[0], xr[1], xr[2]);
                                let cut = ri + xr[3] + skin;
                                if j as usize > i && d.length_squared() < cut * cut {
                                    cols.push(j);
                                }
                            }
                        }
                    }
                    cols[start..].sort_unstable();
                    lens.push((cols.len() - start) as u32);
                }
                (cols, lens)
            })
            .collect();
        self.assemble(blocks);
    }

    /// Builds the list in a box with periodic axes: pairs are found across the periodic faces, by
    /// minimum image, each once. Positions must be wrapped into the box on the periodic axes (within half
    /// the skin), and each periodic length must be at least three cells of 2 R_max + skin (see
    /// [`NeighborList::periodic_length_needed`]), so that the three cells around a particle's own are
    /// distinct and the minimum image is the only image within the cut-off.
    pub fn build_periodic(&mut self, pos: &[DVec3], radius: &[f64], box_: &Periodic) {
        let n = pos.len();
        if !self.start_build(pos) {
            return;
        }
        let r_max = radius.iter().copied().filter(|r| r.is_finite()).fold(0.0, f64::max);
        let cut = (2.0 * r_max + self.skin).max(f64::MIN_POSITIVE);
        let axes = box_.axes();
        let (len, plo) = (box_.lengths(), box_.lo());
        // Per axis: origin, cell size and cell count. Periodic axes: the box cut into whole cells of at
        // least the cut-off; the others: the finite positions' extent, as `build` does.
        let finite = pos.iter().filter(|x| x.is_finite());
        let (flo, fhi) = finite
            .fold((DVec3::splat(f64::INFINITY), DVec3::splat(f64::NEG_INFINITY)), |(a, b), x| (a.min(*x), b.max(*x)));
        let mut origin = [0.0; 3];
        let mut cell = [cut; 3];
        let mut dims = [1usize; 3];
        for k in 0..3 {
            if axes[k] {
                origin[k] = plo[k];
                dims[k] = ((len[k] / cut).floor() as usize).max(1);
                cell[k] = len[k] / dims[k] as f64;
            } else if flo[k] <= fhi[k] {
                origin[k] = flo[k];
                let span = fhi[k] * 0.5 - flo[k] * 0.5;
                dims[k] = ((span / (0.5 * cut)).floor() as usize).saturating_add(1);
            }
        }
        let max = max_cells(n);
        while dims.iter().map(|&d| d as f64).product::<f64>() > max as f64 {
            // Coarser cells: periodic axes keep whole cells (at least three), the others double.
            let k = (0..3).max_by_key(|&k| dims[k]).unwrap_or(0);
            if axes[k] {
                dims[k] = (dims[k] / 2).max(3).min(dims[k]);
                cell[k] = len[k] / dims[k] as f64;
                if dims.iter().enumerate().all(|(a, &d)| axes[a] && d <= 3 || !axes[a] && d == 1) {
                    break;
                }
            } else {
                cell[k] *= 2.0;
                let span = fhi[k] * 0.5 - flo[k] * 0.5;
                dims[k] = ((span / (0.5 * cell[k])).floor() as usize).saturating_add(1);
            }
        }
        let [nx, ny, nz] = dims;
        let coord = |x: f64, k: usize| {
            let c = if axes[k] {
                ((x - origin[k]) / cell[k]).floor()
            } else {
                ((x * 0.5 - origin[k] * 0.5) / (0.5 * cell[k])).floor()
            };
            (c as usize).min(dims[k] - 1)
        };
        let cell_of = |x: DVec3| (coord(x.x, 0), coord(x.y, 1), coord(x.z, 2));
        let n_cells = nx * ny * nz;
        self.cells = n_cells;
        let (cell_start, sorted) = sort_by_cell(
            pos.iter().map(|x| {
                let (cx, cy, cz) = cell_of(*x);
                (cz * ny + cy) * nx + cx
            }),
            n_cells,
        );
        let skin = self.skin;
        // The neighbouring cells along one axis: wrapped on a periodic axis, clipped on the others, each once.
        let around = |c: usize, k: usize| -> ([usize; 3], usize) {
            let d = dims[k];
            if axes[k] && d >= 3 {
                ([(c + d - 1) % d, c, (c + 1) % d], 3)
            } else if axes[k] {
                // Fewer than three cells: every cell of the axis, once.
                let mut out = [0; 3];
                for (m, o) in out.iter_mut().enumerate().take(d) {
                    *o = m;
                }
                (out, d)
            } else {
                let (lo, hi) = (c.saturating_sub(1), (c + 1).min(d - 1));
                let mut out = [0; 3];
                for (m, o) in (lo..=hi).zip(out.iter_mut()) {
                    *o = m;
                }
                (out, hi - lo + 1)
            }
        };
        const BLOCK: usize = 1024;
        let blocks: Vec<(Vec<u32>, Vec<u32>)> = (0..n.div_ceil(BLOCK))
            .into_par_iter()
            .map(|b| {
                let (i0, i1) = (b * BLOCK, ((b + 1) * BLOCK).min(n));
                let mut cols = Vec::with_capacity((i1 - i0) * 8);
                let mut lens = Vec::with_capacity(i1 - i0);
                for i in i0..i1 {
                    let start = cols.len();
                    let (xi, ri) = (pos[i], radius[i]);
                    let (cx, cy, cz) = cell_of(xi);
                    let ((zs, nzs), (ys, nys), (xs, nxs)) = (around(cz, 2), around(cy, 1), around(cx, 0));
                    for &z in &zs[..nzs] {
                        for &y in &ys[..nys] {
                            for &x in &xs[..nxs] {
                                let c = (z * ny + y) * nx + x;
                                for &j in &sorted[cell_start[c] as usize..cell_start[c + 1] as usize] {
                                    let d = box_.apply(xi - pos[j as usize]);
                                    let cut = ri + radius[j as usize] + skin;
                                    if j as usize > i && d.length_squared() < cut * cut {
                                        cols.push(j);
                                    }
                                }
                            }
                        }
                    }
                    cols[start..].sort_unstable();
                    lens.push((cols.len() - start) as u32);
                }
                (cols, lens)
            })
            .collect();
        self.assemble(blocks);
    }

    /// The shortest periodic length a box needs for particles of largest radius `r_max` (m) with this
    /// list's skin: three cut-offs, 3 (2 R_max + skin), m.
    pub fn periodic_length_needed(&self, r_max: f64) -> f64 {
        periodic_length_needed(r_max, self.skin)
    }

    /// Every listed pair as (slot, i, j), i < j, in slot order.
    pub fn pairs(&self) -> impl Iterator<Item = (usize, usize, usize)> + '_ {
        self.rows.iter().zip(&self.cols).enumerate().map(|(s, (&i, &j))| (s, i as usize, j as usize))
    }

    /// The row (first particle i) of slot `s`.
    pub fn row_of(&self, s: usize) -> usize {
        self.rows[s] as usize
    }

    /// The row (first particle i) of every slot.
    pub fn rows(&self) -> &[u32] {
        &self.rows
    }

    /// Writes the list as built (for a checkpoint).
    pub(crate) fn save(&self, w: &mut crate::codec::Writer) {
        w.f64(self.skin);
        w.u64(self.builds);
        w.u32s(&self.row_start);
        w.u32s(&self.cols);
        w.vec3s(&self.positions_at_build);
    }

    /// Reads a list written by `save`, for `n` particles, checking its consistency.
    pub(crate) fn load(r: &mut crate::codec::Reader<'_>, n: usize) -> Result<Self, crate::codec::CheckpointError> {
        let bad = |m: &str| crate::codec::CheckpointError(format!("neighbour list: {m}"));
        let skin = r.f64()?;
        let builds = r.u64()?;
        let row_start = r.u32s()?;
        let cols = r.u32s()?;
        let positions_at_build = r.vec3s()?;
        if !(skin.is_finite() && skin >= 0.0 && positions_at_build.iter().all(|x| x.is_finite())) {
            return Err(bad("non-finite skin or positions"));
        }
        if builds > 0 {
            if row_start.len() != positions_at_build.len() + 1 || row_start.first() != Some(&0) {
                return Err(bad("row index inconsistent"));
            }
            if row_start.windows(2).any(|w| w[1] < w[0]) || *row_start.last().unwrap_or(&0) as usize != cols.len() {
                return Err(bad("row index inconsistent"));
            }
            // Fewer rows than particles: particles were added since the last build (they come after the
            // listed ones, and the next evaluation rebuilds the list).
            let rows = positions_at_build.len();
            if rows > n {
                return Err(bad("particle count differs"));
            }
            if cols.iter().any(|&j| j as usize >= rows) {
                return Err(bad("column out of range"));
            }
        }
        // Without a build, nothing of the rows is meaningful (the next evaluation builds the list).
        let (row_start, cols) = if builds > 0 { (row_start, cols) } else { (Vec::new(), Vec::new()) };
        let rows = csr_rows(&row_start);
        Ok(NeighborList { skin, row_start, cols, rows, positions_at_build, builds, cells: 0, expired: false })
    }

    /// The list for the particles renumbered by `new_index` (`new_index[i]`: the new index of particle
    /// `i`, or `None` when it is removed; the new indices are 0..m, each once). It stays a valid Verlet
    /// list for them (same positions at the build, same skin): each pair keeps its slot's data. Returns
    /// it with, for each of its slots, the slot it had in `self` and whether its two particles swapped
    /// roles (the pair's first particle is always the lower index, so a renumbering can turn a pair round).
    pub(crate) fn renumber(&self, new_index: &[Option<u32>]) -> (NeighborList, Vec<(usize, bool)>) {
        let mut list = NeighborList { skin: self.skin, builds: self.builds, cells: self.cells, ..Default::default() };
        let m = new_index.iter().flatten().count();
        if self.builds == 0 || self.row_start.len() != new_index.len() + 1 {
            // Not built for these particles: the next evaluation builds it.
            list.builds = 0;
            return (list, Vec::new());
        }
        // Each kept pair as (new i, new j, old slot, swapped), placed by rows (a counting sort on the new i),
        // then each row sorted on j: the new list's slots in order, in time linear in the pairs.
        let renamed = |(s, i, j): (usize, usize, usize)| match (new_index[i], new_index[j]) {
            (Some(a), Some(b)) => Some(if a < b { (a, b, s, false) } else { (b, a, s, true) }),
            _ => None,
        };
        list.row_start = vec![0; m + 1];
        for (a, ..) in self.pairs().filter_map(renamed) {
            list.row_start[a as usize + 1] += 1;
        }
        for k in 0..m {
            list.row_start[k + 1] += list.row_start[k];
        }
        let mut fill: Vec<u32> = list.row_start[..m].to_vec();
        let mut pairs = vec![(0u32, 0u32, 0usize, false); list.row_start[m] as usize];
        for p in self.pairs().filter_map(renamed) {
            pairs[fill[p.0 as usize] as usize] = p;
            fill[p.0 as usize] += 1;
        }
        for k in 0..m {
            pairs[list.row_start[k] as usize..list.row_start[k + 1] as usize].sort_unstable_by_key(|p| p.1);
        }
        list.cols = pairs.iter().map(|p| p.1).collect();
        list.positions_at_build = vec![DVec3::ZERO; m];
        for (i, k) in new_index.iter().enumerate() {
            if let Some(k) = k {
                list.positions_at_build[*k as usize] = self.positions_at_build[i];
            }
        }
        list.rows = csr_rows(&list.row_start);
        (list, pairs.iter().map(|p| (p.2, p.3)).collect())
    }

    /// The slots of row `i`.
    #[inline]
    pub fn row(&self, i: usize) -> std::ops::Range<usize> {
        self.row_start[i] as usize..self.row_start[i + 1] as usize
    }

    /// Carries per-slot values from `old` (the list before the rebuild, with `old_values`) to this list:
    /// a pair present in both keeps its value, a new pair gets `default`.
    pub fn remap<T: Copy + Send + Sync>(&self, old: &NeighborList, old_values: &[T], default: T, out: &mut Vec<T>) {
        self.remap_rows(&old.row_start, &old.cols, old_values, default, out);
    }

    /// [`NeighborList::remap`] from the old list's `row_start` and `cols` alone.
    pub fn remap_rows<T: Copy + Send + Sync>(
        &self,
        old_row_start: &[u32],
        old_cols: &[u32],
        old_values: &[T],
        default: T,
        out: &mut Vec<T>,
    ) {
        remap_csr(&self.row_start, &self.cols, old_row_start, old_cols, old_values, default, out);
    }
}

/// Counting sort of particles by cell: `cells` gives each particle's cell (below `n_cells`); returns
/// where each cell's particles start in the sorted order (`n_cells + 1` entries) and the sorted particles.
fn sort_by_cell(cells: impl Iterator<Item = usize>, n_cells: usize) -> (Vec<u32>, Vec<u32>) {
    let cell_index: Vec<usize> = cells.collect();
    let mut cell_start = vec![0u32; n_cells + 1];
    for &c in &cell_index {
        cell_start[c + 1] += 1;
    }
    for c in 0..n_cells {
        cell_start[c + 1] += cell_start[c];
    }
    let mut fill = cell_start.clone();
    let mut sorted = vec![0u32; cell_index.len()];
    for (i, &c) in cell_index.iter().enumerate() {
        sorted[fill[c] as usize] = i as u32;
        fill[c] += 1;
    }
    (cell_start, sorted)
}

/// The shortest periodic length a box needs for particles of largest radius `r_max` with a Verlet skin
/// `skin` (both m): three cut-offs, 3 (2 R_max + skin), m.
pub fn periodic_length_needed(r_max: f64, skin: f64) -> f64 {
    3.0 * (2.0 * r_max + skin)
}

/// The row of each entry of a compressed-row table whose row `i` holds the entries
/// `start[i]..start[i + 1]` (`start` ascending).
pub fn csr_rows(start: &[u32]) -> Vec<u32> {
    let mut rows = Vec::with_capacity(start.last().map_or(0, |&e| e as usize));
    for (i, w) in start.windows(2).enumerate() {
        rows.extend(std::iter::repeat_n(i as u32, (w[1] - w[0]) as usize));
    }
    rows
}

/// Carries per-slot values between two compressed-row tables (rows `start[i]..start[i + 1]` of columns
/// ascending within each row): an entry (row, column) present in both keeps its value, a new one gets
/// `default`. Rows beyond the old table's are new.
pub fn remap_csr<T: Copy>(
    start: &[u32],
    cols: &[u32],
    old_start: &[u32],
    old_cols: &[u32],
    old_values: &[T],
    default: T,
    out: &mut Vec<T>,
) {
    out.clear();
    out.resize(cols.len(), default);
    let rows = start.len().saturating_sub(1).min(old_start.len().saturating_sub(1));
    for i in 0..rows {
        let (mut a, end) = (start[i] as usize, start[i + 1] as usize);
        let (mut b, old_end) = (old_start[i] as usize, old_start[i + 1] as usize);
        while a < end && b < old_end {
            match cols[a].cmp(&old_cols[b]) {
                std::cmp::Ordering::Less => a += 1,
                std::cmp::Ordering::Greater => b += 1,
                std::cmp::Ordering::Equal => {
                    out[a] = old_values[b];
                    a += 1;
                    b += 1;
                }
            }
        }
    }
}
