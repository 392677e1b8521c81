//! The final state is the same bit for bit whatever the number of threads.

mod common;

use common::dense_box;
use glam::DVec3;
use sable::{Integrator, Scheme, System};

fn run_with(threads: usize, scheme: Scheme) -> System {
    let pool = rayon::ThreadPoolBuilder::new().num_threads(threads).build().unwrap();
    pool.install(|| {
        let mut sys = dense_box(false);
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
