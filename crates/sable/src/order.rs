//! The particles' order in memory: when it has lost its spatial locality, and the order of cells that
//! restores it.
//!
//! The contact pass works over chunks of consecutive particles ([`crate::granular`]); a pair whose two
//! particles lie in different chunks costs more (its second particle's share waits for the integrator's
//! kick) and, more, the particles a chunk touches are then spread over the whole arrays, out of the
//! caches. A packing written in lattice order, or grown by insertion from the bottom, is local already; one
//! inserted at random or read from another code is not: with its rows shuffled, the dense 10⁶ benchmark
//! packing ran 4.4 times slower (BENCHMARKS.md). [`Simulation::run`](crate::Simulation::run) therefore
//! looks, after each neighbour-list build, at the share of the listed pairs that cross chunks
//! ([`crate::granular::Contacts::crossing_share`]); above [`SCATTERED`] it puts the particles in the
//! order of cells about one particle wide, x fastest, then y, then z ([`raster_order`]; LAMMPS'
//! `atom_modify sort` orders atoms by bins alike), ids and contact histories following them. A Morton
//! (Z-order) curve of the same cells keeps more pairs inside chunks, yet ran 20–25% slower than this order
//! on the dense 10⁶ packing (BENCHMARKS.md, fourteenth session). The order depends on
//! the positions alone, so results stay independent of the thread count; they differ from the unsorted
//! run's by round-off (the forces on a particle are summed in another order).

use glam::DVec3;

/// The share of pairs crossing chunks above which the particles are put in order. A random order crosses
/// in 1 − 1/chunks of its pairs on average (94% with 16 chunks, 99.6% with the 245 chunks of 10⁶
/// particles); lattice orders cross in far fewer (`sable bench --input FILE --steps 1 --json`, its
/// `crossing_share`: 0.157 and 0.175 on the benchmark's dense 10⁴ and 10⁵ packings, 0.563 on the dense
/// 10⁶, whose layers are longer than a chunk), and so does this module's order (0.563 on the shuffled 10⁶
/// once sorted), so a packing already local is left as it is (the shared benchmark's figures keep their
/// bits) and a sorted one is not sorted again until its particles have mixed.
pub const SCATTERED: f64 = 0.75;

/// The permutation that puts `pos` in the order of cubic cells of side `cell` (m) over the points'
/// bounding box, x fastest, then y, then z (`order[k]`: the current index of the particle that goes to
/// k; within a cell, and for non-finite positions, which go last, the current order is kept).
pub fn raster_order(pos: &[DVec3], cell: f64) -> Vec<usize> {
    let lo = pos.iter().filter(|x| x.is_finite()).fold(DVec3::splat(f64::INFINITY), |a, x| a.min(*x));
    let most = f64::from(u32::MAX - 1);
    let key = |x: &DVec3| -> [u32; 3] {
        if !x.is_finite() {
            return [u32::MAX; 3];
        }
        let c = ((*x - lo) / cell).floor().clamp(DVec3::ZERO, DVec3::splat(most));
        [c.z as u32, c.y as u32, c.x as u32]
    };
    let keys: Vec<[u32; 3]> = pos.iter().map(key).collect();
    let mut order: Vec<usize> = (0..pos.len()).collect();
    order.sort_by_key(|&i| (keys[i], i));
    order
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A 4³ lattice given in reverse comes out x fastest, then y, then z; with cells two points wide the
    /// points of a cell stay together in their given order; non-finite positions go last.
    #[test]
    fn a_lattice_comes_out_x_fastest_then_y_then_z() {
        let at = |k: usize| DVec3::new((k % 4) as f64, ((k / 4) % 4) as f64, (k / 16) as f64) + 0.5;
        let lattice: Vec<DVec3> = (0..64).rev().map(at).collect();
        let order = raster_order(&lattice, 1.0);
        let sorted: Vec<DVec3> = order.iter().map(|&i| lattice[i]).collect();
        assert_eq!(sorted, (0..64).map(at).collect::<Vec<_>>());
        let order = raster_order(&lattice, 2.0);
        // The first cell (x, y, z below 2): lattice points 0, 1, 4, 5, 16, 17, 20, 21, at indices 63 − k,
        // in the order of their indices.
        assert_eq!(&order[..8], &[42, 43, 46, 47, 58, 59, 62, 63]);
        let mut odd = lattice.clone();
        odd[3] = DVec3::NAN;
        odd[10] = DVec3::new(f64::INFINITY, 0.0, 0.0);
        let order = raster_order(&odd, 1.0);
        assert_eq!(&order[62..], &[3, 10]);
        let mut seen = order.clone();
        seen.sort();
        assert_eq!(seen, (0..64).collect::<Vec<_>>());
    }
}
