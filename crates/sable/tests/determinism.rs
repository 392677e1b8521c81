//! The final state is the same bit for bit whatever the number of threads.

use glam::DVec3;
use sable::contact::{ContactLaw, ContactModel, Wall};
use sable::granular::Contacts;
use sable::material::{Material, MaterialTable};
use sable::state::sphere_mass;
use sable::{ForceField, Integrator, ParticleInit, Particles, Scheme, System};

/// About 10 000 polydisperse spheres on a slightly compressed lattice in a box, with random velocities and
/// spins: every sphere has contacts from the first step.
fn dense_box() -> System {
    let (n_side, r, spacing) = (22usize, 0.5e-3, 0.99e-3);
    let mut p = Particles::new();
    let mut seed = 99u64;
    let mut rand = move || {
        seed = seed.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
        (seed >> 11) as f64 / (1u64 << 53) as f64 - 0.5
    };
    for k in 0..21 {
        for j in 0..n_side {
            for i in 0..n_side {
                let pos = DVec3::new(i as f64, j as f64, k as f64) * spacing + DVec3::splat(r);
                let radius = r * (1.0 + 0.02 * rand());
                p.push(ParticleInit {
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
    let table = MaterialTable::new(vec![Material::new("bench", 5e6, 0.45, 2500.0, 0.3, 0.5)], &[]).unwrap();
    let hi = DVec3::new(n_side as f64 * spacing + r, n_side as f64 * spacing + r, 0.05);
    let walls = Wall::open_box(DVec3::ZERO, hi, false, 0);
    let contacts =
        Contacts::new(ContactModel { law: ContactLaw::HertzMindlin, ..Default::default() }, table, walls, 0.5e-3)
            .unwrap();
    System::with_contacts(p, ForceField { gravity: DVec3::new(0.0, 0.0, -9.81), ..Default::default() }, contacts)
        .unwrap()
}

fn run_with(threads: usize, scheme: Scheme) -> System {
    let pool = rayon::ThreadPoolBuilder::new().num_threads(threads).build().unwrap();
    pool.install(|| {
        let mut sys = dense_box();
        let mut it = Integrator::new(scheme, 5e-6).unwrap();
        for _ in 0..150 {
            it.step(&mut sys);
        }
        sys
    })
}

fn bits(v: &[DVec3]) -> Vec<[u64; 3]> {
    v.iter().map(|x| x.to_array().map(f64::to_bits)).collect()
}

#[test]
fn ten_thousand_particles_end_identical_with_1_and_2_threads() {
    for scheme in [Scheme::LeapfrogDkd, Scheme::LeapfrogKdk] {
        let a = run_with(1, scheme);
        let b = run_with(2, scheme);
        let (pa, pb) = (a.particles(), b.particles());
        assert!(pa.len() >= 10_000);
        let stats = a.contact_stats();
        assert!(stats.pair_contacts > 2 * pa.len(), "a dense packing: {} contacts", stats.pair_contacts);
        assert!(bits(&pa.pos) == bits(&pb.pos), "{scheme}: positions differ");
        assert!(bits(&pa.vel) == bits(&pb.vel), "{scheme}: velocities differ");
        assert!(bits(&pa.omega) == bits(&pb.omega), "{scheme}: angular velocities differ");
        let (ca, cb) = (a.contacts().unwrap(), b.contacts().unwrap());
        assert!(bits(&ca.pair_history()) == bits(&cb.pair_history()), "{scheme}: contact history differs");
        assert!(ca.pair_touching() == cb.pair_touching(), "{scheme}: contacts differ");
        assert!(bits(ca.wall_history()) == bits(cb.wall_history()), "{scheme}: wall history differs");
        assert!(ca.wall_touching() == cb.wall_touching(), "{scheme}: wall contacts differ");
        assert!(pa.vel.iter().any(|v| v.length() > 0.0));
    }
}
