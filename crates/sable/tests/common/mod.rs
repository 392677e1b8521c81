//! The dense box the determinism and order tests share.

use glam::DVec3;
use sable::contact::{ContactLaw, ContactModel, Wall};
use sable::granular::Contacts;
use sable::material::{Material, MaterialTable};
use sable::state::sphere_mass;
use sable::{ForceField, ParticleInit, Particles, System};

/// About 10 000 polydisperse spheres on a slightly compressed lattice in a box, with random velocities and
/// spins, pushed in lattice order or, with `shuffled`, in a random order (the same spheres); with the
/// lattice index of each id (ids are given in the order of pushing).
pub fn dense_box_with_order(shuffled: bool) -> (System, Vec<usize>) {
    let (n_side, r, spacing) = (22usize, 0.5e-3, 0.99e-3);
    let mut seed = 99u64;
    let mut rand = move || {
        seed = seed.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
        (seed >> 11) as f64 / (1u64 << 53) as f64 - 0.5
    };
    let mut spheres = Vec::new();
    for k in 0..21 {
        for j in 0..n_side {
            for i in 0..n_side {
                let pos = DVec3::new(i as f64, j as f64, k as f64) * spacing + DVec3::splat(r);
                let radius = r * (1.0 + 0.02 * rand());
                spheres.push(ParticleInit {
                    pos,
                    vel: DVec3::new(rand(), rand(), rand()) * 0.05,
                    omega: DVec3::new(rand(), rand(), rand()) * 50.0,
                    mass: sphere_mass(2500.0, radius),
                    radius,
                    ..Default::default()
                });
            }
        }
    }
    let mut order: Vec<usize> = (0..spheres.len()).collect();
    if shuffled {
        for k in (1..order.len()).rev() {
            let j = ((rand() + 0.5) * (k + 1) as f64) as usize;
            order.swap(k, j.min(k));
        }
    }
    let mut p = Particles::new();
    for &k in &order {
        p.push(spheres[k]);
    }
    let table = MaterialTable::new(vec![Material::new("bench", 5e6, 0.45, 2500.0, 0.3, 0.5)], &[]).unwrap();
    let hi = DVec3::new(n_side as f64 * spacing + r, n_side as f64 * spacing + r, 0.05);
    let walls = Wall::open_box(DVec3::ZERO, hi, false, 0);
    let contacts =
        Contacts::new(ContactModel { law: ContactLaw::HertzMindlin, ..Default::default() }, table, walls, 0.5e-3)
            .unwrap();
    let sys =
        System::with_contacts(p, ForceField { gravity: DVec3::new(0.0, 0.0, -9.81), ..Default::default() }, contacts)
            .unwrap();
    (sys, order)
}

pub fn dense_box(shuffled: bool) -> System {
    dense_box_with_order(shuffled).0
}
