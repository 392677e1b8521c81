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
    pile_with(
        ContactModel { law: ContactLaw::HertzMindlin, ..Default::default() },
        Material::new("m", 5e6, 0.45, 2500.0, 0.3, 0.5),
    )
}

/// [`pile`] with another contact model and material.
fn pile_with(model: ContactModel, material: Material) -> System {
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
    let table = MaterialTable::new(vec![material], &[]).unwrap();
    let walls = Wall::open_box(DVec3::ZERO, DVec3::new(7.2e-3, 7.2e-3, 0.02), false, 0);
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
    assert!(bits(&ca.pair_rolling()) == bits(&cb.pair_rolling()), "rolling history differs");
    assert!(bits(ca.wall_rolling()) == bits(cb.wall_rolling()), "wall rolling history differs");
}

/// Cohesion (JKR, whose contacts outlive δ = 0) and EPSD2 (a rolling torque per contact): the
/// checkpoint carries both, and the resumed run is the uninterrupted one.
#[test]
fn a_cohesive_pile_with_rolling_springs_resumes_bit_for_bit() {
    use sable::contact::{Cohesion, RollingModel};
    let model = ContactModel {
        cohesion: Cohesion::Jkr,
        rolling: true,
        rolling_model: RollingModel::Epsd2,
        ..Default::default()
    };
    let material =
        Material { surface_energy: 0.05, rolling_friction: 0.1, ..Material::new("m", 5e6, 0.45, 2500.0, 0.3, 0.5) };
    let (dt, cut, end) = (5e-6, 1234, 3000);
    let mut full = pile_with(model, material.clone());
    let mut it = Integrator::new(Scheme::LeapfrogDkd, dt).unwrap();
    for _ in 0..end {
        it.step(&mut full);
    }
    let mut first = pile_with(model, material.clone());
    let mut it1 = Integrator::new(Scheme::LeapfrogDkd, dt).unwrap();
    for _ in 0..cut {
        it1.step(&mut first);
    }
    let bytes = checkpoint::encode(&first, &it1);
    let mut resumed = pile_with(model, material.clone());
    let mut it2 = Integrator::new(Scheme::LeapfrogDkd, dt).unwrap();
    checkpoint::decode_into(&bytes, &mut resumed, &mut it2).unwrap();
    for _ in cut..end {
        it2.step(&mut resumed);
    }
    assert_same(&full, &resumed);
    let c = full.contacts().unwrap();
    let rolling = c.pair_rolling().iter().filter(|m| m.length() > 0.0).count();
    assert!(
        rolling > 10,
        "contacts with a rolling torque: {rolling} of {} ({} wall)",
        c.pair_rolling().len(),
        c.wall_rolling().len()
    );
    // Without cohesion the same pile is another run: the checkpoint is refused.
    let mut other = pile();
    let err = checkpoint::decode_into(&bytes, &mut other, &mut Integrator::new(Scheme::LeapfrogDkd, dt).unwrap());
    assert!(err.unwrap_err().to_string().contains("contact"));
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
    p.id.pop();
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

/// The payload offset of particle `i`'s position component `c` (after the fingerprints, step, time,
/// scheme, dt and the array length).
fn pos_offset(i: usize, c: usize) -> usize {
    24 + 9 * 8 + 8 + 8 + 1 + 8 + 8 + (3 * i + c) * 8
}

/// `bytes` with the f64 at payload offset `at` replaced and the checksum recomputed: a crafted checkpoint.
fn craft(bytes: &[u8], at: usize, value: f64) -> Vec<u8> {
    let mut b = bytes.to_vec();
    b[at..at + 8].copy_from_slice(&value.to_le_bytes());
    let crc = crc32fast::hash(&b[24..]);
    b[20..24].copy_from_slice(&crc.to_le_bytes());
    b
}

#[test]
fn crafted_checkpoints_with_a_valid_checksum_are_validated_like_a_scenario() {
    let mut sys = pile();
    let mut it = Integrator::new(Scheme::LeapfrogDkd, 5e-6).unwrap();
    let box_domain = Some((DVec3::ZERO, DVec3::new(7.2e-3, 7.2e-3, f64::INFINITY)));
    it = it.with_domain(box_domain);
    for _ in 0..20 {
        it.step(&mut sys);
    }
    let good = checkpoint::encode(&sys, &it);
    assert_eq!(craft(&good, pos_offset(0, 0), sys.particles().pos[0].x), good, "the offsets are right");
    let n = sys.particles().len();
    let vel_offset = |i: usize| pos_offset(0, 0) + 3 * n * 8 + 8 + 3 * i * 8;
    for (at, value, why) in [
        (pos_offset(3, 0), f64::INFINITY, "position"),
        (pos_offset(3, 2), f64::NEG_INFINITY, "position"),
        (pos_offset(5, 1), 1e308, "outside the domain"),
        (pos_offset(5, 0), -1e308, "outside the domain"),
        (vel_offset(7), f64::INFINITY, "velocity"),
        (vel_offset(7), f64::NAN, "velocity"),
        (24 + 9 * 8 + 8, f64::INFINITY, "time"),
    ] {
        let (mut s, mut i) = (pile(), Integrator::new(Scheme::LeapfrogDkd, 5e-6).unwrap().with_domain(box_domain));
        let e = checkpoint::decode_into(&craft(&good, at, value), &mut s, &mut i).unwrap_err().to_string();
        assert!(e.contains(why), "{value} at {at}: expected '{why}' in: {e}");
        assert_eq!(s.steps, 0);
    }
    // Without a domain, a far but finite position is accepted; the next steps do not panic, and the
    // particle, far beyond the box's wall, is reported by the health check instead.
    let mut no_domain = Integrator::new(Scheme::LeapfrogDkd, 5e-6).unwrap();
    let mut s = pile();
    for _ in 0..20 {
        no_domain.step(&mut s);
    }
    let free = checkpoint::encode(&s, &no_domain);
    let (mut s, mut i) = (pile(), Integrator::new(Scheme::LeapfrogDkd, 5e-6).unwrap());
    checkpoint::decode_into(&craft(&free, pos_offset(5, 0), 1e308), &mut s, &mut i).unwrap();
    for _ in 0..3 {
        i.step(&mut s);
    }
    assert!(matches!(s.health(None), Some(sable::Failure::NonFinite { i: 5 })), "{:?}", s.health(None));
}

#[test]
fn refusals_name_what_differs() {
    let mut sys = pile();
    let mut it = Integrator::new(Scheme::LeapfrogDkd, 5e-6).unwrap();
    it.step(&mut sys);
    let good = checkpoint::encode(&sys, &it);
    let mut longer = good.clone();
    longer.extend_from_slice(&[0, 0, 0]);
    let (mut s, mut i) = (pile(), Integrator::new(Scheme::LeapfrogDkd, 5e-6).unwrap());
    let e = checkpoint::decode_into(&longer, &mut s, &mut i).unwrap_err().to_string();
    assert!(e.contains("3 trailing bytes") && !e.contains("truncated"), "{e}");
    let mut kdk = Integrator::new(Scheme::LeapfrogKdk, 5e-6).unwrap();
    let e = checkpoint::decode_into(&good, &mut s, &mut kdk).unwrap_err().to_string();
    assert!(e.contains("leapfrog-dkd") && e.contains("leapfrog-kdk"), "{e}");
    let mut small_dt = Integrator::new(Scheme::LeapfrogDkd, 2e-6).unwrap();
    let e = checkpoint::decode_into(&good, &mut s, &mut small_dt).unwrap_err().to_string();
    assert!(e.contains("dt: 5e-6 s -> 2e-6 s") && e.contains("--allow-change dt"), "{e}");
}

/// `pile()` with another friction coefficient and gravity.
fn edited_pile(friction: f64, g: f64) -> System {
    let p = pile();
    let c = p.contacts().unwrap();
    let table = MaterialTable::new(vec![Material::new("m", 5e6, 0.45, 2500.0, 0.3, friction)], &[]).unwrap();
    let contacts = Contacts::new(*c.model(), table, c.walls().to_vec(), 0.3e-3).unwrap();
    let field = ForceField { gravity: DVec3::new(0.0, 0.0, -g), ..Default::default() };
    System::with_contacts(p.particles().clone(), field, contacts).unwrap()
}

#[test]
fn edits_to_the_physics_are_refused_unless_allowed() {
    use sable::checkpoint::Change;
    let mut sys = pile();
    let mut it = Integrator::new(Scheme::LeapfrogDkd, 5e-6).unwrap();
    for _ in 0..50 {
        it.step(&mut sys);
    }
    let good = checkpoint::encode(&sys, &it);
    let fresh_it = || Integrator::new(Scheme::LeapfrogDkd, 5e-6).unwrap();
    let mut s = edited_pile(0.4, 9.0);
    let e = checkpoint::decode_into(&good, &mut s, &mut fresh_it()).unwrap_err().to_string();
    assert!(e.contains("fields") && e.contains("materials") && e.contains("--allow-change fields,materials"), "{e}");
    let e = checkpoint::decode_allowing(&good, &mut s, &mut fresh_it(), &[Change::Materials]).unwrap_err();
    assert!(e.to_string().contains("fields") && !e.to_string().contains("materials"), "{e}");
    let accepted =
        checkpoint::decode_allowing(&good, &mut s, &mut fresh_it(), &[Change::Materials, Change::Fields]).unwrap();
    let accepted: Vec<(Change, &str)> = accepted.iter().map(|(c, w)| (*c, w.as_str())).collect();
    assert_eq!(accepted, vec![(Change::Fields, "fields"), (Change::Materials, "materials")]);
    assert_eq!(s.steps, 50);
    // The walls can never change: another box.
    let p = pile();
    let c = p.contacts().unwrap();
    let walls = Wall::open_box(DVec3::ZERO, DVec3::new(8e-3, 7.2e-3, 0.02), false, 0);
    let contacts = Contacts::new(*c.model(), c.materials().clone(), walls, 0.3e-3).unwrap();
    let mut other = System::with_contacts(p.particles().clone(), p.field().clone(), contacts).unwrap();
    let e = checkpoint::decode_allowing(&good, &mut other, &mut fresh_it(), &Change::ALL).unwrap_err().to_string();
    assert!(e.contains("walls") && e.contains("cannot change"), "{e}");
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

        /// A good checkpoint with a float replaced by an extreme value and its checksum recomputed (a
        /// crafted file) is refused or resumes, never panics, also in the steps that follow.
        #[test]
        fn crafted_checkpoints_never_panic(
            slot in 0usize..2000,
            value in prop_oneof![
                Just(f64::INFINITY), Just(f64::NEG_INFINITY), Just(f64::NAN), Just(f64::MAX), Just(-f64::MAX),
                Just(1e308), Just(-1e308), Just(f64::MIN_POSITIVE), Just(5e-324), Just(0.0), any::<f64>()
            ],
        ) {
            let (mut s, mut i) = (pile(), Integrator::new(Scheme::LeapfrogDkd, 5e-6).unwrap());
            i.step(&mut s);
            let good = checkpoint::encode(&s, &i);
            let at = 24 + (slot * 8) % (good.len() - 24 - 8);
            let (mut s, mut i) = (pile(), Integrator::new(Scheme::LeapfrogDkd, 5e-6).unwrap());
            if checkpoint::decode_into(&craft(&good, at, value), &mut s, &mut i).is_ok() {
                for _ in 0..2 {
                    i.step(&mut s);
                }
            }
        }
    }
}

/// The hydrodynamic interactions remember the velocities of their last evaluation (their estimate of each
/// particle's inertial force): a run with them resumes bit for bit too, for every scheme. Dense beads
/// sedimenting side by side and pushed apart by a spring, so that the inertial part matters.
#[test]
fn a_run_with_hydrodynamic_interactions_resumes_bit_for_bit() {
    use sable::Fluid;
    use sable::field::spring::{Bond, Springs};
    use std::sync::Arc;
    let system = || {
        let mut p = Particles::new();
        for (k, x) in [0.0, 3e-4, 7e-4].into_iter().enumerate() {
            let pos = DVec3::new(x, 1e-4 * k as f64, 0.0);
            p.push(ParticleInit { pos, mass: sphere_mass(7800.0, 1e-4), radius: 1e-4, ..Default::default() });
        }
        let spring = Bond {
            i: 0,
            j: 1,
            stiffness: 1e-3,
            damping: 0.0,
            rest_length: 4e-4,
            amplitude: 0.0,
            frequency: 0.0,
            phase: 0.0,
        };
        let field = ForceField {
            gravity: DVec3::new(0.0, 0.0, -9.81),
            fluid: Some(Fluid { density: 1000.0, viscosity: 1e-3, velocity: DVec3::ZERO, added_mass: false }),
            hydrodynamic_interactions: true,
            body: vec![Arc::new(Springs { bonds: vec![spring] })],
            ..Default::default()
        };
        System::new(p, field).unwrap()
    };
    for scheme in Scheme::ALL {
        let dt = 1e-4;
        let mut full = system();
        let mut it = Integrator::new(scheme, dt).unwrap();
        for _ in 0..300 {
            it.step(&mut full);
        }
        let mut first = system();
        let mut it1 = Integrator::new(scheme, dt).unwrap();
        for _ in 0..123 {
            it1.step(&mut first);
        }
        let bytes = checkpoint::encode(&first, &it1);
        let mut resumed = system();
        let mut it2 = Integrator::new(scheme, dt).unwrap();
        checkpoint::decode_into(&bytes, &mut resumed, &mut it2).unwrap();
        for _ in 123..300 {
            it2.step(&mut resumed);
        }
        let (a, b) = (full.particles(), resumed.particles());
        assert!(bits(&a.pos) == bits(&b.pos) && bits(&a.vel) == bits(&b.vel), "{scheme}: the resumed run differs");
        // Still accelerating at the checkpoint (τ = 17 ms, 12 ms in): the inertial part was not zero.
        assert!(first.particles().vel[0].z.abs() < 0.9 * a.vel[0].z.abs(), "{scheme}: at terminal speed already");
    }
}

/// Second-order dashpots remember the velocities of the last two evaluations: a resumed run is still
/// the uninterrupted one, bit for bit, with both leapfrogs.
#[test]
fn second_order_dashpots_resume_bit_for_bit() {
    let model = ContactModel {
        law: ContactLaw::HertzMindlin,
        dashpot: sable::contact::Dashpot::SecondOrder,
        ..Default::default()
    };
    let material = Material::new("m", 5e6, 0.45, 2500.0, 0.3, 0.5);
    for scheme in [Scheme::LeapfrogDkd, Scheme::LeapfrogKdk] {
        let dt = 5e-6;
        let mut full = pile_with(model, material.clone());
        let mut it = Integrator::new(scheme, dt).unwrap();
        for _ in 0..2000 {
            it.step(&mut full);
        }
        let mut first = pile_with(model, material.clone());
        let mut it1 = Integrator::new(scheme, dt).unwrap();
        for _ in 0..777 {
            it1.step(&mut first);
        }
        let bytes = checkpoint::encode(&first, &it1);
        let mut resumed = pile_with(model, material.clone());
        let mut it2 = Integrator::new(scheme, dt).unwrap();
        checkpoint::decode_into(&bytes, &mut resumed, &mut it2).unwrap();
        for _ in 777..2000 {
            it2.step(&mut resumed);
        }
        assert_same(&full, &resumed);
        // And it is not the lagged run.
        let mut lagged = pile();
        let mut it3 = Integrator::new(scheme, dt).unwrap();
        for _ in 0..2000 {
            it3.step(&mut lagged);
        }
        assert!(bits(&lagged.particles().vel) != bits(&full.particles().vel));
    }
}

/// The checkpoints a store receives.
struct Memory(Vec<Vec<u8>>);

impl sable::run::CheckpointStore for Memory {
    fn store(&mut self, bytes: &[u8]) -> Result<(), sable::run::OutputError> {
        self.0.push(bytes.to_vec());
        Ok(())
    }
}

/// A run ends with a checkpoint of its last step, also when that step is not a multiple of the interval,
/// so that a run stopped after its last periodic checkpoint and resumed ends in the same checkpoint bytes
/// as the uninterrupted run (before, the interrupted one's stop checkpoint stayed the last).
#[test]
fn a_run_ends_with_a_checkpoint_of_its_last_step() {
    use sable::run::{RunEnd, Simulation};
    use std::sync::atomic::AtomicBool;
    let (dt, every, last) = (5e-6, 500, 1234);
    let mut full = Simulation::new(pile(), Integrator::new(Scheme::LeapfrogDkd, dt).unwrap());
    full.checkpoint_every = Some(every);
    let mut store = Memory(Vec::new());
    assert_eq!(full.run(last, &mut [], Some(&mut store), None).unwrap(), RunEnd::Done);
    assert_eq!(store.0.len(), 3, "steps 500, 1000 and the last, 1234");
    let end = checkpoint::encode(&full.system, &full.integrator);
    assert_eq!(store.0.last().unwrap(), &end);
    // Stopped at step 1100 (after the last periodic checkpoint), then resumed from its stop checkpoint.
    let mut cut = Simulation::new(pile(), Integrator::new(Scheme::LeapfrogDkd, dt).unwrap());
    cut.checkpoint_every = Some(every);
    let mut cut_store = Memory(Vec::new());
    assert_eq!(cut.run(1099, &mut [], Some(&mut cut_store), None).unwrap(), RunEnd::Done);
    let raised = AtomicBool::new(true);
    assert_eq!(
        cut.run(1100, &mut [], Some(&mut cut_store), Some(&raised)).unwrap(),
        RunEnd::Interrupted { step: 1100 }
    );
    let mut resumed = Simulation::new(pile(), Integrator::new(Scheme::LeapfrogDkd, dt).unwrap());
    resumed.checkpoint_every = Some(every);
    let stop_bytes = cut_store.0.last().unwrap().clone();
    checkpoint::decode_into(&stop_bytes, &mut resumed.system, &mut resumed.integrator).unwrap();
    let mut resumed_store = Memory(Vec::new());
    resumed.run(last, &mut [], Some(&mut resumed_store), None).unwrap();
    assert_eq!(resumed_store.0.last().unwrap(), &end, "the resumed run's last checkpoint is the full run's");
    // A run with nothing left to do stores nothing.
    let before = resumed_store.0.len();
    resumed.run(last, &mut [], Some(&mut resumed_store), None).unwrap();
    assert_eq!(resumed_store.0.len(), before);
}
