//! Checkpoint and restart: a resumed run is the uninterrupted run, bit for bit; damaged checkpoints are refused.

use glam::DVec3;
use sable::checkpoint::{self, VERSION};
use sable::contact::{ContactLaw, ContactModel, Wall};
use sable::granular::Contacts;
use sable::material::{Material, MaterialTable};
use sable::state::sphere_mass;
use sable::{ForceField, Integrator, ParticleInit, Particles, Scheme, System};

/// A few hundred frictional spheres poured into a box: contacts with tangential history, walls, rebuilds.
fn pile() -> System {
    let mut p = Particles::new();
    let mut seed = 7u64;
    let mut rand = move || {
        seed = seed.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
        (seed >> 11) as f64 / (1u64 << 53) as f64 - 0.5
    };
    for k in 0..8 {
        for j in 0..6 {
            for i in 0..6 {
                let r = 0.5e-3 * (1.0 + 0.3 * rand());
                let pos = DVec3::new(1.1e-3 * (i as f64 + 0.6), 1.1e-3 * (j as f64 + 0.6), 1.1e-3 * (k as f64 + 0.6));
                let vel = DVec3::new(rand(), rand(), rand()) * 0.1;
                p.push(ParticleInit { pos, vel, mass: sphere_mass(2500.0, r), radius: r, ..Default::default() });
            }
        }
    }
    let table = MaterialTable::new(vec![Material::new("m", 5e6, 0.45, 2500.0, 0.3, 0.5)], &[]).unwrap();
    let walls = Wall::open_box(DVec3::ZERO, DVec3::new(7.2e-3, 7.2e-3, 0.02), false, 0);
    let model = ContactModel { law: ContactLaw::HertzMindlin, rolling: false };
    let contacts = Contacts::new(model, table, walls, 0.3e-3).unwrap();
    System::with_contacts(p, ForceField { gravity: DVec3::new(0.0, 0.0, -9.81), ..Default::default() }, contacts)
        .unwrap()
}

fn bits(v: &[DVec3]) -> Vec<[u64; 3]> {
    v.iter().map(|x| x.to_array().map(f64::to_bits)).collect()
}

fn assert_same(a: &System, b: &System) {
    let (pa, pb) = (a.particles(), b.particles());
    assert_eq!(a.steps, b.steps);
    assert_eq!(a.time.to_bits(), b.time.to_bits());
    assert!(bits(&pa.pos) == bits(&pb.pos), "positions differ");
    assert!(bits(&pa.vel) == bits(&pb.vel), "velocities differ");
    assert!(bits(&pa.omega) == bits(&pb.omega), "angular velocities differ");
    let (ca, cb) = (a.contacts().unwrap(), b.contacts().unwrap());
    assert!(ca.pair_touching() == cb.pair_touching());
    let hist = |c: &Contacts| -> Vec<[u64; 3]> {
        c.pair_history()
            .iter()
            .zip(c.pair_touching())
            .filter(|(_, t)| *t)
            .map(|(h, _)| h.to_array().map(f64::to_bits))
            .collect()
    };
    assert!(hist(ca) == hist(cb), "contact history differs");
    assert!(bits(ca.wall_history()) == bits(cb.wall_history()), "wall history differs");
}

/// Also checks, for leapfrog-dkd, that the step whose first drift the previous kick did ahead (the
/// uninterrupted run) equals the step that drifts from the saved positions (the first one resumed).
#[test]
fn resumed_run_equals_the_uninterrupted_run_bit_for_bit() {
    for scheme in [Scheme::LeapfrogDkd, Scheme::LeapfrogKdk, Scheme::Euler, Scheme::Yoshida4] {
        let dt = 5e-6;
        let mut full = pile();
        let mut it = Integrator::new(scheme, dt).unwrap();
        for _ in 0..3000 {
            it.step(&mut full);
        }
        let mut first = pile();
        let mut it1 = Integrator::new(scheme, dt).unwrap();
        for _ in 0..1234 {
            it1.step(&mut first);
        }
        let bytes = checkpoint::encode(&first, &it1);
        drop(first);
        let mut resumed = pile();
        let mut it2 = Integrator::new(scheme, dt).unwrap();
        checkpoint::decode_into(&bytes, &mut resumed, &mut it2).unwrap();
        for _ in 1234..3000 {
            it2.step(&mut resumed);
        }
        assert_same(&full, &resumed);
        let touching = full.contacts().unwrap().pair_touching().iter().filter(|t| **t).count();
        assert!(touching > 10, "{scheme}: the pile must have frictional contacts ({touching})");
        assert!(full.contacts().unwrap().neighbor_list().builds() > 1, "rebuilds happened");
    }
}

#[test]
fn damaged_or_foreign_checkpoints_are_refused() {
    let mut sys = pile();
    let mut it = Integrator::new(Scheme::LeapfrogDkd, 5e-6).unwrap();
    for _ in 0..200 {
        it.step(&mut sys);
    }
    let good = checkpoint::encode(&sys, &it);
    let fresh = || (pile(), Integrator::new(Scheme::LeapfrogDkd, 5e-6).unwrap());
    let refuse = |bytes: &[u8], why: &str| {
        let (mut s, mut i) = fresh();
        let e = checkpoint::decode_into(bytes, &mut s, &mut i).unwrap_err().to_string();
        assert!(e.contains(why), "expected '{why}' in: {e}");
        assert_eq!(s.steps, 0, "a refused checkpoint changes nothing");
    };
    refuse(&good[..good.len() - 1], "truncated");
    refuse(&good[..10], "");
    for k in [30, good.len() / 2, good.len() - 1] {
        let mut flipped = good.clone();
        flipped[k] ^= 0x10;
        refuse(&flipped, "checksum");
    }
    let mut other_version = good.clone();
    other_version[8..12].copy_from_slice(&(VERSION + 1).to_le_bytes());
    refuse(&other_version, "version");
    refuse(b"not a checkpoint at all, just text", "magic");
    let (mut s, _) = fresh();
    let mut kdk = Integrator::new(Scheme::LeapfrogKdk, 5e-6).unwrap();
    assert!(checkpoint::decode_into(&good, &mut s, &mut kdk).unwrap_err().to_string().contains("scheme"));
    // Another scenario: one particle less.
    let mut p = sys.particles().clone();
    for v in [&mut p.pos, &mut p.vel, &mut p.omega] {
        v.pop();
    }
    for v in [&mut p.mass, &mut p.radius, &mut p.charge, &mut p.inertia] {
        v.pop();
    }
    p.material.pop();
    let c = sys.contacts().unwrap();
    let contacts = Contacts::new(*c.model(), c.materials().clone(), c.walls().to_vec(), 0.3e-3).unwrap();
    let mut other = System::with_contacts(p, sys.field().clone(), contacts).unwrap();
    let mut i = Integrator::new(Scheme::LeapfrogDkd, 5e-6).unwrap();
    assert!(checkpoint::decode_into(&good, &mut other, &mut i).unwrap_err().to_string().contains("another scenario"));
    // And the good one is accepted.
    let (mut s, mut i) = fresh();
    checkpoint::decode_into(&good, &mut s, &mut i).unwrap();
    assert_eq!(s.steps, 200);
}

mod fuzz {
    use super::*;
    use proptest::prelude::*;

    /// Number of cases: `PROPTEST_CASES` when set (for longer fuzzing campaigns), else `default`.
    fn cases(default: u32) -> u32 {
        std::env::var("PROPTEST_CASES").ok().and_then(|v| v.parse().ok()).unwrap_or(default)
    }

    proptest! {
        #![proptest_config(ProptestConfig::with_cases(cases(500)))]

        /// Arbitrary bytes, and a good checkpoint with arbitrary bytes changed or cut, never panic the reader
        /// and never leave the system half restored.
        #[test]
        fn arbitrary_bytes_never_panic(
            junk in prop::collection::vec(any::<u8>(), 0..300),
            edits in prop::collection::vec((any::<usize>(), any::<u8>()), 0..4),
            cut in any::<usize>(),
        ) {
            let (mut s, mut i) = (pile(), Integrator::new(Scheme::LeapfrogDkd, 5e-6).unwrap());
            let _ = checkpoint::decode_into(&junk, &mut s, &mut i);
            let mut good = checkpoint::encode(&s, &i);
            for (k, b) in &edits {
                let n = good.len();
                good[k % n] = *b;
            }
            let n = good.len();
            let bytes = &good[..(cut % (n + 1))];
            let before = s.particles().pos.clone();
            if checkpoint::decode_into(bytes, &mut s, &mut i).is_err() {
                prop_assert!(s.particles().pos == before);
            }
        }
    }
}
