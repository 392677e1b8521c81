//! What the outputs report of each contact (`Contacts::records`, read by the contact network, the
//! measurements and the coarse-grained fields) is the force the step applied, bit for bit: a sliding
//! contact reports μ F_n, not its spring plus the tangential dashpot the step never applied (3.448 N for
//! a 0.00385 N friction force, before).

use glam::DVec3;
use sable::contact::{ContactLaw, ContactModel, Dashpot, Wall};
use sable::granular::{Contacts, Other};
use sable::material::{Material, MaterialTable};
use sable::state::sphere_mass;
use sable::{ForceField, Integrator, ParticleInit, Particles, Scheme, Simulation, System};

const G: DVec3 = DVec3::new(0.0, 0.0, -9.81);

/// One sphere (R 5 mm, E 1e9, μ 0.3, e 0.5) resting on a floor, sliding along x at 1 m/s.
fn slider(dashpot: Dashpot) -> System {
    let r = 5e-3;
    let mut p = Particles::new();
    let m = sphere_mass(2500.0, r);
    // At its resting overlap: 4/3 E* √R δ^(3/2) = m g gives δ = 3.95e-7 m (and μ F_n = 0.00385 N).
    let pos = DVec3::new(0.0, 0.0, r - 3.95e-7);
    p.push(ParticleInit { pos, vel: DVec3::new(1.0, 0.0, 0.0), mass: m, radius: r, ..Default::default() });
    let table = MaterialTable::new(vec![Material::new("m", 1e9, 0.3, 2500.0, 0.5, 0.3)], &[]).unwrap();
    let walls = vec![Wall::plane(DVec3::ZERO, DVec3::Z, DVec3::ZERO, 0)];
    let model = ContactModel { law: ContactLaw::HertzMindlin, dashpot, ..Default::default() };
    let contacts = Contacts::new(model, table, walls, 1e-3).unwrap();
    System::with_contacts(p, ForceField { gravity: G, ..Default::default() }, contacts).unwrap()
}

/// Every scheme and both dashpot treatments: the one record of the sliding sphere carries the contact
/// force of the step's (last) evaluation bit for bit, which is the opposite of the floor's load; once
/// the contact slides, its tangential part is the Coulomb limit μ F_n (to round-off).
#[test]
fn a_sliding_contact_reports_the_friction_force_the_step_applied() {
    for scheme in Scheme::ALL {
        for dashpot in [Dashpot::Lagged, Dashpot::SecondOrder] {
            let mut sys = slider(dashpot);
            let mut it = Integrator::new(scheme, 1e-5).unwrap();
            let mut sliding = 0;
            for step in 1..=400 {
                it.step(&mut sys);
                let (f, p) = (it.contact_forces(), sys.particles());
                let c = sys.contacts().unwrap();
                let rec = c.records(p, sys.time);
                assert_eq!(rec.len(), 1, "{scheme:?} {dashpot:?} step {step}");
                let r = rec[0];
                assert_eq!(r.other, Other::Wall(0));
                // Bit for bit (as numbers: a sum that starts from +0 turns a -0 into +0).
                assert_eq!(r.force, f[0], "{scheme:?} {dashpot:?} step {step}");
                let load = c.wall_loads(DVec3::ZERO)[0].force;
                assert_eq!(-load, r.force, "{scheme:?} step {step}");
                let fn_ = r.force.dot(r.normal);
                let ft = (r.force - fn_ * r.normal).length();
                // (The first steps of the contact stick, as LIGGGHTS' do: a spring below the limit, plus
                // the tangential dashpot.)
                if p.vel[0].x > 0.5 && step > 50 && fn_ > 0.0 {
                    // Still sliding fast: the friction is at its limit.
                    assert!((ft - 0.3 * fn_).abs() <= 1e-9 * fn_, "{scheme:?} step {step}: {ft} vs {}", 0.3 * fn_);
                    sliding += 1;
                }
            }
            assert!(sliding > 250, "{scheme:?} {dashpot:?}: {sliding}");
        }
    }
}

/// A pile of frictional spheres in a box, falling and colliding: each particle's records (as i, and
/// the opposite as j) add up to its contact force (to the round-off of another order of addition), and
/// the wall records to the walls' loads, at every step, for every scheme.
#[test]
fn the_records_of_a_pile_sum_to_the_particles_contact_forces() {
    for scheme in [Scheme::LeapfrogDkd, Scheme::LeapfrogKdk, Scheme::Euler] {
        let mut sys = pile();
        let mut it = Integrator::new(scheme, 1e-5).unwrap();
        let mut seen = 0;
        for step in 1..=1500 {
            it.step(&mut sys);
            if step % 50 != 0 {
                continue;
            }
            let (f, p) = (it.contact_forces(), sys.particles());
            let c = sys.contacts().unwrap();
            let mut sum = vec![DVec3::ZERO; p.len()];
            let mut walls = DVec3::ZERO;
            let rec = c.records(p, sys.time);
            for r in &rec {
                sum[r.i] += r.force;
                match r.other {
                    Other::Particle(j) => sum[j] -= r.force,
                    Other::Wall(_) => walls -= r.force,
                }
            }
            seen += rec.len();
            let scale = f.iter().fold(0.0f64, |m, f| m.max(f.length()));
            for i in 0..p.len() {
                assert!((sum[i] - f[i]).length() <= 1e-12 * scale, "{scheme:?} step {step} particle {i}");
            }
            let load = c.wall_loads(DVec3::ZERO).iter().fold(DVec3::ZERO, |a, l| a + l.force);
            assert!((walls - load).length() <= 1e-12 * scale * p.len() as f64, "{scheme:?} step {step}");
        }
        assert!(seen > 500, "{scheme:?}: {seen} records");
    }
}

/// Reordering the particles (as the engine does for memory locality, or removing some) keeps the
/// forces the last step applied with their contacts: the records, named by ids, are the same bits
/// before and after, and not the contact law resolved afresh.
#[test]
fn records_survive_a_reordering_bit_for_bit() {
    let mut sim = Simulation::new(pile(), Integrator::new(Scheme::LeapfrogDkd, 1e-5).unwrap());
    sim.run(1200, &mut [], None, None).unwrap();
    let by_ids = |sim: &Simulation| {
        let (p, c) = (sim.system.particles(), sim.system.contacts().unwrap());
        let mut named: Vec<_> = c
            .records(p, sim.system.time)
            .iter()
            .map(|r| match r.other {
                Other::Particle(j) if p.id[j] < p.id[r.i] => ((p.id[j], p.id[r.i] as i64), (-r.force).to_array()),
                Other::Particle(j) => ((p.id[r.i], p.id[j] as i64), r.force.to_array()),
                Other::Wall(w) => ((p.id[r.i], -1 - w as i64), r.force.to_array()),
            })
            .collect();
        named.sort_by_key(|k| k.0);
        named
    };
    let before = by_ids(&sim);
    assert!(before.len() > 40, "{} contacts", before.len());
    let n = sim.system.particles().len();
    let order: Vec<usize> = (0..n).rev().collect();
    sim.reorder_particles(&order).unwrap();
    let c = sim.system.contacts().unwrap();
    assert!(c.holds_applied_forces(sim.system.particles()));
    assert_eq!(by_ids(&sim), before);
}

/// 4 × 4 × 3 frictional spheres (radius about 0.5 mm, ±15%, random velocities) in an open box.
fn pile() -> System {
    let mut p = Particles::new();
    let mut seed = 5u64;
    let mut rand = move || {
        seed = seed.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
        (seed >> 11) as f64 / (1u64 << 53) as f64 - 0.5
    };
    for k in 0..3 {
        for j in 0..4 {
            for i in 0..4 {
                let r = 0.5e-3 * (1.0 + 0.3 * rand());
                let pos = DVec3::new(1.1e-3 * (i as f64 + 0.6), 1.1e-3 * (j as f64 + 0.6), 1.1e-3 * (k as f64 + 0.6));
                let vel = DVec3::new(rand(), rand(), rand()) * 0.1;
                p.push(ParticleInit { pos, vel, mass: sphere_mass(2500.0, r), radius: r, ..Default::default() });
            }
        }
    }
    let table = MaterialTable::new(vec![Material::new("m", 5e6, 0.45, 2500.0, 0.3, 0.5)], &[]).unwrap();
    let walls = Wall::open_box(DVec3::ZERO, DVec3::new(4.5e-3, 4.5e-3, 0.02), false, 0);
    let model = ContactModel { law: ContactLaw::HertzMindlin, ..Default::default() };
    let contacts = Contacts::new(model, table, walls, 0.3e-3).unwrap();
    System::with_contacts(p, ForceField { gravity: G, ..Default::default() }, contacts).unwrap()
}
