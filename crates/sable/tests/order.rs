//! A run whose particles come in a scattered order puts them in spatial order at its first neighbour-list
//! build (`sable::order`): the same physics as from the ordered packing (to round-off), the same bits
//! whatever the thread count, and checkpoints that resume bit for bit.

mod common;

use common::{dense_box, dense_box_with_order};
use glam::DVec3;
use sable::{Integrator, Scheme, Simulation, System, checkpoint};

fn simulation(shuffled: bool) -> Simulation {
    Simulation::new(dense_box(shuffled), Integrator::new(Scheme::LeapfrogDkd, 5e-6).unwrap())
}

fn run_to(sim: &mut Simulation, step: u64) {
    sim.run(step, &mut [], None, None).unwrap();
}

fn bits(v: &[DVec3]) -> Vec<[u64; 3]> {
    v.iter().map(|x| x.to_array().map(f64::to_bits)).collect()
}

/// Positions by lattice index (`lattice[id]`: the lattice index of the particle of that id).
fn by_sphere(sys: &System, lattice: &[usize]) -> Vec<DVec3> {
    let p = sys.particles();
    let mut v = vec![DVec3::NAN; p.len()];
    for (i, &id) in p.id.iter().enumerate() {
        v[lattice[id as usize]] = p.pos[i];
    }
    v
}

#[test]
fn a_shuffled_packing_is_put_in_order_and_moves_as_the_ordered_one() {
    let mut ordered = simulation(false);
    run_to(&mut ordered, 1);
    let lattice_share = ordered.system.contacts().unwrap().crossing_share();
    let (sys, lattice) = dense_box_with_order(true);
    let mut shuffled = Simulation::new(sys, Integrator::new(Scheme::LeapfrogDkd, 5e-6).unwrap());
    let given: Vec<u64> = shuffled.system.particles().id.clone();
    run_to(&mut shuffled, 1);
    // Sorted at the first build: the order changed, with the ids.
    assert_ne!(shuffled.system.particles().id, given);
    let sorted_share = shuffled.system.contacts().unwrap().crossing_share();
    eprintln!("crossing shares: lattice order {lattice_share:.4}, shuffled then sorted {sorted_share:.4}");
    // The lattice order is local already: left as it is.
    assert!(ordered.system.particles().id.iter().enumerate().all(|(k, &id)| id == k as u64));
    assert!(lattice_share < sable::order::SCATTERED, "{lattice_share}");
    assert!(sorted_share < 0.5, "{sorted_share}");
    run_to(&mut ordered, 150);
    run_to(&mut shuffled, 150);
    let identity: Vec<usize> = (0..lattice.len()).collect();
    let (a, b) = (by_sphere(&ordered.system, &identity), by_sphere(&shuffled.system, &lattice));
    let worst = a.iter().zip(&b).map(|(x, y)| (*x - *y).length()).fold(0.0, f64::max);
    eprintln!("largest position difference of a sphere after 150 steps: {worst:.3e} m");
    assert!(worst < 1e-12, "{worst}");
    assert_eq!(ordered.system.contact_stats().pair_contacts, shuffled.system.contact_stats().pair_contacts);
}

#[test]
fn the_sorted_run_is_the_same_with_1_and_2_threads_and_resumes_bit_for_bit() {
    let run = |threads: usize| {
        let pool = rayon::ThreadPoolBuilder::new().num_threads(threads).build().unwrap();
        pool.install(|| {
            let mut sim = simulation(true);
            run_to(&mut sim, 100);
            sim
        })
    };
    let (one, two) = (run(1), run(2));
    let (p1, p2) = (one.system.particles(), two.system.particles());
    assert_eq!(p1.id, p2.id);
    assert!(bits(&p1.pos) == bits(&p2.pos) && bits(&p1.vel) == bits(&p2.vel) && bits(&p1.omega) == bits(&p2.omega));
    // A checkpoint of the sorted state at step 60, resumed into a system built from the shuffled packing
    // (as a scenario rebuilds it), gives the uninterrupted run's state at step 100.
    let mut first = simulation(true);
    run_to(&mut first, 60);
    let bytes = checkpoint::encode(&first.system, &first.integrator);
    let mut resumed = simulation(true);
    checkpoint::decode_into(&bytes, &mut resumed.system, &mut resumed.integrator).unwrap();
    run_to(&mut resumed, 100);
    let p = resumed.system.particles();
    assert_eq!(p.id, p2.id);
    assert!(bits(&p.pos) == bits(&p2.pos) && bits(&p.vel) == bits(&p2.vel) && bits(&p.omega) == bits(&p2.omega));
    let (c, c2) = (resumed.system.contacts().unwrap(), two.system.contacts().unwrap());
    assert!(bits(&c.pair_history()) == bits(&c2.pair_history()));
}
