//! The Verlet list against brute force on random polydisperse configurations.

use std::collections::BTreeSet;

use glam::DVec3;
use proptest::prelude::*;
use sable::neighbor::NeighborList;

fn brute_force(pos: &[DVec3], radius: &[f64], skin: f64) -> BTreeSet<(u32, u32)> {
    let mut pairs = BTreeSet::new();
    for i in 0..pos.len() {
        for j in i + 1..pos.len() {
            let cut = radius[i] + radius[j] + skin;
            if (pos[i] - pos[j]).length_squared() < cut * cut {
                pairs.insert((i as u32, j as u32));
            }
        }
    }
    pairs
}

fn listed(list: &NeighborList) -> BTreeSet<(u32, u32)> {
    list.pairs().map(|(_, i, j)| (i as u32, j as u32)).collect()
}

fn config() -> impl Strategy<Value = (Vec<DVec3>, Vec<f64>, f64)> {
    (1usize..150, 0.0f64..0.02)
        .prop_flat_map(|(n, skin)| {
            let pos = prop::collection::vec((-0.1f64..0.1, -0.1f64..0.1, -0.05f64..0.05), n);
            // Polydisperse: radii from 1 mm to 1 cm (size ratio up to 10).
            let radius = prop::collection::vec(0.001f64..0.01, n);
            (pos, radius, Just(skin))
        })
        .prop_map(|(p, r, skin)| (p.into_iter().map(|(x, y, z)| DVec3::new(x, y, z)).collect(), r, skin))
}

proptest! {
    #[test]
    fn verlet_list_equals_brute_force((pos, radius, skin) in config()) {
        let mut list = NeighborList::new(skin);
        list.build(&pos, &radius);
        prop_assert_eq!(listed(&list), brute_force(&pos, &radius, skin));
        // Rows sorted, and each slot's row (the per-slot array derived at the build) agrees with the
        // compressed rows, every slot covered once.
        let mut covered = 0;
        for i in 0..pos.len() {
            let row = &list.cols[list.row(i)];
            prop_assert!(row.windows(2).all(|w| w[0] < w[1]));
            for s in list.row(i) {
                prop_assert_eq!(list.row_of(s), i);
                covered += 1;
            }
        }
        prop_assert_eq!(covered, list.rows().len());
        prop_assert_eq!(list.rows().len(), list.len());
    }

    #[test]
    fn moves_below_half_the_skin_keep_every_contact_listed(
        (pos, radius, skin) in config(),
        moves in prop::collection::vec((-1.0f64..1.0, -1.0f64..1.0, -1.0f64..1.0), 150),
    ) {
        let mut list = NeighborList::new(skin);
        list.build(&pos, &radius);
        let moved: Vec<DVec3> = pos
            .iter()
            .zip(&moves)
            .map(|(x, m)| *x + DVec3::new(m.0, m.1, m.2).clamp_length_max(1.0) * (0.499 * skin))
            .collect();
        prop_assert!(!list.needs_rebuild(&moved));
        let touching = brute_force(&moved, &radius, 0.0);
        prop_assert!(touching.is_subset(&listed(&list)));
    }
}

#[test]
fn history_survives_a_rebuild() {
    let pos = vec![DVec3::ZERO, DVec3::new(0.0019, 0.0, 0.0), DVec3::new(0.0, 0.0019, 0.0), DVec3::new(0.5, 0.0, 0.0)];
    let radius = vec![0.001; 4];
    let mut old = NeighborList::new(0.0005);
    old.build(&pos, &radius);
    let values: Vec<u32> = (0..old.len() as u32).map(|s| 100 + s).collect();
    let pairs_old: Vec<(u32, u32)> = old.pairs().map(|(_, i, j)| (i as u32, j as u32)).collect();
    // Particle 3 comes close to 0 and a new pair appears; the others keep their values.
    let mut moved = pos.clone();
    moved[3] = DVec3::new(-0.0019, 0.0, 0.0);
    let mut new = NeighborList::new(0.0005);
    new.build(&moved, &radius);
    let mut out = Vec::new();
    new.remap(&old, &values, 0, &mut out);
    for (s, value) in out.iter().enumerate() {
        let pair = (new.row_of(s) as u32, new.cols[s]);
        match pairs_old.iter().position(|p| *p == pair) {
            Some(k) => assert_eq!(*value, values[k]),
            None => assert_eq!(*value, 0, "new pair {pair:?}"),
        }
    }
    assert_eq!(new.len(), old.len() + 1);
}

#[test]
fn positions_spanning_more_than_f64_max_do_not_overflow_the_grid() {
    // The span 2e308 overflows `x − lo`; a pair touching near the origin must still be found.
    let pos =
        vec![DVec3::new(1e308, 0.0, 0.0), DVec3::new(-1e308, 0.0, 0.0), DVec3::ZERO, DVec3::new(0.0015, 0.0, 0.0)];
    let radius = vec![0.001; 4];
    let mut list = NeighborList::new(0.0);
    list.build(&pos, &radius);
    let pairs: Vec<(usize, usize)> = list.pairs().map(|(_, i, j)| (i, j)).collect();
    assert_eq!(pairs, vec![(2, 3)]);
    assert!(list.cells() <= sable::neighbor::max_cells(4));
    // Non-finite positions (a blow-up in progress) match nothing and do not disturb the others.
    let pos = vec![DVec3::splat(f64::INFINITY), DVec3::splat(f64::NAN), DVec3::ZERO, DVec3::new(0.0015, 0.0, 0.0)];
    list.build(&pos, &radius);
    let pairs: Vec<(usize, usize)> = list.pairs().map(|(_, i, j)| (i, j)).collect();
    assert_eq!(pairs, vec![(2, 3)]);
}

#[test]
fn the_grid_is_bounded_by_the_particle_count_not_the_spread() {
    // Two spheres 10 m apart with a 10 µm cell would need 10^18 cells; the grid keeps to 4096.
    let pos = vec![DVec3::ZERO, DVec3::new(10.0, 10.0, 10.0)];
    let mut list = NeighborList::new(0.0);
    list.build(&pos, &[5e-6, 5e-6]);
    assert!(list.cells() <= 4096, "{} cells", list.cells());
    assert_eq!(sable::neighbor::max_cells(2), 4096);
    assert_eq!(sable::neighbor::max_cells(10_000), 80_000);
    assert_eq!(sable::neighbor::max_cells(usize::MAX), 1 << 24);
}
