//! Particles that come and go between steps: persistent ids, and contact history that follows the
//! particles, not their indices.

use std::collections::HashMap;

use glam::DVec3;
use sable::contact::{ContactLaw, ContactModel, Wall};
use sable::granular::Contacts;
use sable::material::{Material, MaterialTable};
use sable::state::sphere_mass;
use sable::{ForceField, Integrator, ParticleInit, Particles, Scheme, Simulation, System};

/// 144 frictional spheres settling in a box, with particle 50 (id 50) a sphere 10 m above them that
/// never touches anything.
fn pile_with_a_stranger() -> Simulation {
    let model = ContactModel { law: ContactLaw::HertzMindlin, ..Default::default() };
    pile_with_a_stranger_in(model, Material::new("m", 5e6, 0.45, 2500.0, 0.3, 0.5))
}

/// [`pile_with_a_stranger`] with another contact model and material.
fn pile_with_a_stranger_in(model: ContactModel, material: Material) -> Simulation {
    let mut p = Particles::new();
    let mut seed = 11u64;
    let mut rand = move || {
        seed = seed.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
        (seed >> 11) as f64 / (1u64 << 53) as f64 - 0.5
    };
    let mut k = 0;
    for z in 0..4 {
        for y in 0..6 {
            for x in 0..6 {
                if k == 50 {
                    let (r, pos) = (0.5e-3, DVec3::new(3e-3, 3e-3, 10.0));
                    p.push(ParticleInit { pos, mass: sphere_mass(2500.0, r), radius: r, ..Default::default() });
                }
                let r = 0.5e-3 * (1.0 + 0.3 * rand());
                let pos = DVec3::new(1.1e-3 * (x as f64 + 0.6), 1.1e-3 * (y as f64 + 0.6), 1.05e-3 * (z as f64 + 0.6));
                let vel = DVec3::new(rand(), rand(), rand()) * 0.2 - DVec3::new(0.0, 0.0, 0.5);
                p.push(ParticleInit { pos, vel, mass: sphere_mass(2500.0, r), radius: r, ..Default::default() });
                k += 1;
            }
        }
    }
    let table = MaterialTable::new(vec![material], &[]).unwrap();
    let walls = Wall::open_box(DVec3::ZERO, DVec3::new(7.2e-3, 7.2e-3, 0.02), false, 0);
    let contacts = Contacts::new(model, table, walls, 0.3e-3);
    let field = ForceField { gravity: DVec3::new(0.0, 0.0, -9.81), ..Default::default() };
    let sys = System::with_contacts(p, field, contacts.unwrap()).unwrap();
    Simulation::new(sys, Integrator::new(Scheme::LeapfrogDkd, 5e-6).unwrap())
}

fn run_to(sim: &mut Simulation, step: u64) {
    sim.run(step, &mut [], None, None).unwrap();
}

/// Touching pairs by ids, with their tangential history (bits).
fn histories(sys: &System) -> HashMap<(u64, u64), [u64; 3]> {
    let c = sys.contacts().unwrap();
    let id = &sys.particles().id;
    let (touching, history) = (c.pair_touching(), c.pair_history());
    c.neighbor_list()
        .pairs()
        .filter(|&(s, _, _)| touching[s])
        .map(|(s, i, j)| ((id[i], id[j]), history[s].to_array().map(f64::to_bits)))
        .collect()
}

/// EPSD2's rolling torques of the touching pairs, by ids (bits).
fn rolling(sys: &System) -> HashMap<(u64, u64), [u64; 3]> {
    let c = sys.contacts().unwrap();
    let id = &sys.particles().id;
    let (touching, rolling) = (c.pair_touching(), c.pair_rolling());
    c.neighbor_list()
        .pairs()
        .filter(|&(s, _, _)| touching[s])
        .map(|(s, i, j)| ((id[i], id[j]), rolling[s].to_array().map(f64::to_bits)))
        .collect()
}

/// Wall contacts by (particle id, wall), with their history (bits).
fn wall_histories(sys: &System) -> HashMap<(u64, usize), [u64; 3]> {
    let c = sys.contacts().unwrap();
    let id = &sys.particles().id;
    c.wall_slots()
        .filter(|&(s, _, _)| c.wall_touching()[s])
        .map(|(s, i, w)| ((id[i], w), c.wall_history()[s].to_array().map(f64::to_bits)))
        .collect()
}

/// Positions, velocities and spins by id (bits).
fn state(sys: &System) -> HashMap<u64, [[u64; 3]; 3]> {
    let p = sys.particles();
    (0..p.len()).map(|i| (p.id[i], [p.pos[i], p.vel[i], p.omega[i]].map(|v| v.to_array().map(f64::to_bits)))).collect()
}

#[test]
fn a_particle_deleted_mid_run_leaves_the_others_as_if_it_had_never_interacted() {
    let mut kept = pile_with_a_stranger();
    let mut cut = pile_with_a_stranger();
    run_to(&mut kept, 10000);
    run_to(&mut cut, 10000);
    assert_eq!(histories(&kept.system), histories(&cut.system));
    let before = histories(&cut.system);
    assert!(before.len() > 100, "a pile with contacts: {} touching pairs", before.len());
    assert_eq!(cut.remove_particles(&[50]).unwrap(), 1);
    // Right after the removal every contact keeps its history, although 93 particles changed index.
    assert_eq!(histories(&cut.system), before);
    assert_eq!(cut.system.particles().len(), 144);
    assert_eq!(cut.system.particles().index_of(51), Some(50));
    assert_eq!(cut.system.particles().index_of(50), None);
    // And the run goes on exactly as the run where the stranger stays, bit for bit.
    run_to(&mut kept, 12000);
    run_to(&mut cut, 12000);
    let mut expected = state(&kept.system);
    expected.remove(&50);
    assert_eq!(state(&cut.system), expected);
    let mut pairs = histories(&kept.system);
    pairs.retain(|(a, b), _| *a != 50 && *b != 50);
    assert_eq!(histories(&cut.system), pairs);
    assert_eq!(wall_histories(&cut.system), wall_histories(&kept.system));
}

#[test]
fn deleting_touching_particles_keeps_every_other_contact() {
    let mut sim = pile_with_a_stranger();
    run_to(&mut sim, 10000);
    let before = histories(&sim.system);
    let walls_before = wall_histories(&sim.system);
    // Two particles of the pile, each touching others.
    let victims: Vec<u64> = {
        let mut touched: Vec<u64> = before.keys().map(|k| k.0).collect();
        touched.sort_unstable();
        vec![touched[10], touched[40]]
    };
    assert_eq!(sim.remove_particles(&victims).unwrap(), 2);
    let mut expected = before.clone();
    expected.retain(|(a, b), _| !victims.contains(a) && !victims.contains(b));
    assert!(expected.len() < before.len(), "the victims had contacts");
    assert_eq!(histories(&sim.system), expected);
    let mut walls = walls_before;
    walls.retain(|(a, _), _| !victims.contains(a));
    assert_eq!(wall_histories(&sim.system), walls);
    // An unknown id removes nothing.
    assert!(sim.remove_particles(&[victims[0], 1]).is_err());
    assert_eq!(sim.system.particles().len(), 143);
    // The run goes on, and the surviving contacts carry on from their histories.
    run_to(&mut sim, 11000);
    assert!(sim.system.health(None).is_none());
}

/// The dissipated energy is what the dashpots and friction took: particles that leave (an outlet, a
/// deletion) take their kinetic energy away, not the energy dissipated on them (it fell by their share,
/// 0.009 J to 0.004 J in a silo, before). It stays through the removal, then grows again, and a
/// checkpoint keeps it.
#[test]
fn the_dissipated_energy_stays_when_particles_leave() {
    let mut sim = pile_with_a_stranger();
    run_to(&mut sim, 6000);
    let before = sim.integrator.dissipated_energy(&sim.system);
    assert!(before > 1e-7, "the pile dissipated ({before:e} J)");
    // A third of the touching particles.
    let touching: std::collections::BTreeSet<u64> = histories(&sim.system).keys().flat_map(|k| [k.0, k.1]).collect();
    let victims: Vec<u64> = touching.iter().copied().step_by(3).collect();
    assert!(victims.len() > 20, "{} of {} touching", victims.len(), touching.len());
    let total_work = sim.integrator.contact_work();
    sim.remove_particles(&victims).unwrap();
    // Their share of the work was substantial: without it the account would have jumped.
    assert!((sim.integrator.contact_work() - total_work).abs() > 0.05 * before);
    let after = sim.integrator.dissipated_energy(&sim.system);
    assert!((after - before).abs() <= 1e-12 * before, "{before:e} J before, {after:e} J after");
    run_to(&mut sim, 7000);
    let later = sim.integrator.dissipated_energy(&sim.system);
    assert!(later >= after, "{after:e} J, then {later:e} J");
    let bytes = sable::checkpoint::encode(&sim.system, &sim.integrator);
    let mut resumed = pile_with_a_stranger();
    sable::checkpoint::decode_into(&bytes, &mut resumed.system, &mut resumed.integrator).unwrap();
    assert_eq!(resumed.integrator.dissipated_energy(&resumed.system).to_bits(), later.to_bits());
}

#[test]
fn added_particles_get_new_ids_and_leave_every_contact_its_history() {
    let mut sim = pile_with_a_stranger();
    let mut reference = pile_with_a_stranger();
    run_to(&mut sim, 10000);
    run_to(&mut reference, 10000);
    sim.remove_particles(&[50]).unwrap();
    reference.remove_particles(&[50]).unwrap();
    let before = histories(&sim.system);
    // A newcomer far away: ids are never reused.
    let r = 0.5e-3;
    let far = ParticleInit {
        pos: DVec3::new(3e-3, 3e-3, 5.0),
        mass: sphere_mass(2500.0, r),
        radius: r,
        ..Default::default()
    };
    let ids = sim.add_particles(&[far]).unwrap();
    assert_eq!(ids, vec![145]);
    assert_eq!(histories(&sim.system), before);
    // Bad newcomers are refused, and nothing is added.
    let bad = ParticleInit { mass: -1.0, ..far };
    assert!(sim.add_particles(&[far, bad]).is_err());
    let pointlike = ParticleInit { radius: 0.0, ..far };
    assert!(sim.add_particles(&[pointlike]).is_err());
    assert_eq!(sim.system.particles().len(), 145);
    // The others move on as without the newcomer (the list is rebuilt for it, the history carried over).
    run_to(&mut sim, 12000);
    run_to(&mut reference, 12000);
    let mut got = state(&sim.system);
    assert!(got.remove(&145).is_some());
    assert_eq!(got, state(&reference.system));
    assert_eq!(histories(&sim.system), histories(&reference.system));
}

#[test]
fn reordering_the_particles_mid_run_keeps_every_contact_and_the_trajectory() {
    let mut plain = pile_with_a_stranger();
    let mut shuffled = pile_with_a_stranger();
    run_to(&mut plain, 10000);
    run_to(&mut shuffled, 10000);
    let before = histories(&shuffled.system);
    let walls_before = wall_histories(&shuffled.system);
    // A fixed shuffle: reversed, then every third pair swapped (pairs turn round, so histories flip sign
    // internally and must come back the same by ids).
    let n = shuffled.system.particles().len();
    let mut order: Vec<usize> = (0..n).rev().collect();
    for k in (0..n - 1).step_by(3) {
        order.swap(k, k + 1);
    }
    shuffled.reorder_particles(&order).unwrap();
    // Histories are keyed here by (lower id, higher id) of the pair as the list now holds it.
    let canon = |h: HashMap<(u64, u64), [u64; 3]>| -> HashMap<(u64, u64), DVec3> {
        h.into_iter()
            .map(|((a, b), bits)| {
                let v = DVec3::from_array(bits.map(f64::from_bits));
                if a < b { ((a, b), v) } else { ((b, a), -v) }
            })
            .collect()
    };
    assert_eq!(canon(histories(&shuffled.system)), canon(before));
    assert_eq!(wall_histories(&shuffled.system), walls_before);
    assert_eq!(shuffled.system.particles().id[0], plain.system.particles().id[order[0]]);
    assert!(shuffled.reorder_particles(&[0, 0, 1]).is_err());
    // The run goes on as the unshuffled one, to round-off (the sums per particle change order).
    run_to(&mut plain, 12000);
    run_to(&mut shuffled, 12000);
    let (a, b) = (state(&plain.system), state(&shuffled.system));
    let p = plain.system.particles();
    for i in 0..p.len() {
        let [x, v, _] = b[&p.id[i]].map(|c| DVec3::from_array(c.map(f64::from_bits)));
        let [x0, v0, _] = a[&p.id[i]].map(|c| DVec3::from_array(c.map(f64::from_bits)));
        assert!((x - x0).length() < 1e-12, "id {}: {x} against {x0}", p.id[i]);
        assert!((v - v0).length() < 1e-8, "id {}: {v} against {v0}", p.id[i]);
    }
    let (ca, cb) = (canon(histories(&plain.system)), canon(histories(&shuffled.system)));
    assert_eq!(ca.len(), cb.len());
    // Against the largest history: sliding contacts amplify round-off (their spring is rescaled to the
    // Coulomb limit each step), a sign error would be twice the history.
    let largest = ca.values().map(|h| h.length()).fold(0.0, f64::max);
    for (k, h) in &ca {
        assert!((cb[k] - *h).length() <= 1e-6 * largest, "pair {k:?}: {} against {h}", cb[k]);
    }
}

/// The same with cohesion (JKR contacts that outlive δ = 0) and EPSD2 rolling springs: both histories
/// follow the particles through the removal.
#[test]
fn a_deletion_keeps_cohesive_contacts_and_rolling_springs() {
    use sable::contact::{Cohesion, RollingModel};
    let model = ContactModel {
        cohesion: Cohesion::Jkr,
        rolling: true,
        rolling_model: RollingModel::Epsd2,
        ..Default::default()
    };
    let material =
        Material { surface_energy: 0.05, rolling_friction: 0.1, ..Material::new("m", 5e6, 0.45, 2500.0, 0.3, 0.5) };
    let mut kept = pile_with_a_stranger_in(model, material.clone());
    let mut cut = pile_with_a_stranger_in(model, material);
    run_to(&mut kept, 6000);
    run_to(&mut cut, 6000);
    let (before, springs) = (histories(&cut.system), rolling(&cut.system));
    assert!(springs.values().filter(|m| m.iter().any(|&b| b != 0)).count() > 50, "rolling springs loaded");
    cut.remove_particles(&[50]).unwrap();
    assert_eq!(histories(&cut.system), before);
    assert_eq!(rolling(&cut.system), springs);
    run_to(&mut kept, 8000);
    run_to(&mut cut, 8000);
    let mut expected = state(&kept.system);
    expected.remove(&50);
    assert_eq!(state(&cut.system), expected);
    assert_eq!(rolling(&cut.system), rolling(&kept.system));
}

/// A checkpoint written after particles were removed and added holds the new particle set (format 7):
/// it resumes into a simulation built from the original set (as `sable run --resume` builds it from the
/// scenario), and the resumed run is the uninterrupted one, bit for bit, with the tallies of what came and
/// went.
#[test]
fn a_checkpoint_after_particles_came_and_went_resumes_bit_for_bit() {
    let mut sim = pile_with_a_stranger();
    run_to(&mut sim, 4000);
    let p = sim.system.particles();
    let gone: f64 = [50, 3, 77].iter().map(|&id| p.mass[p.index_of(id).unwrap()]).sum();
    sim.remove_particles(&[50, 3, 77]).unwrap();
    let (r, extra) = (0.6e-3, DVec3::new(3.6e-3, 3.6e-3, 9e-3));
    let new = ParticleInit { pos: extra, mass: sphere_mass(2500.0, r), radius: r, ..Default::default() };
    let ids = sim.add_particles(&[new]).unwrap();
    assert_eq!(ids, [145]);
    run_to(&mut sim, 5000);
    let removed = sim.system.removed();
    assert_eq!(removed.count, 3);
    assert_eq!(removed.mass, gone);
    let (n_ins, m_ins) = (sim.system.inserted().count, sim.system.inserted().mass);
    assert_eq!((n_ins, m_ins), (1, new.mass));
    let bytes = sable::checkpoint::encode(&sim.system, &sim.integrator);
    let mut resumed = pile_with_a_stranger();
    assert_eq!(resumed.system.particles().len(), 145);
    sable::checkpoint::decode_into(&bytes, &mut resumed.system, &mut resumed.integrator).unwrap();
    assert_eq!(resumed.system.particles().len(), 143);
    assert_eq!(resumed.system.removed(), removed);
    run_to(&mut sim, 7000);
    run_to(&mut resumed, 7000);
    assert_eq!(state(&resumed.system), state(&sim.system));
    assert_eq!(histories(&resumed.system), histories(&sim.system));
    assert_eq!(
        sable::checkpoint::encode(&resumed.system, &resumed.integrator),
        sable::checkpoint::encode(&sim.system, &sim.integrator)
    );
}

/// A run made of many short calls of `Simulation::run` (a Python `step(1)` loop) is watched against the
/// energy at its start, as one call is: Euler's energy growth on a harmonic trap is caught at the same
/// step either way (a watch made afresh at each call would compare each step with the one before, and
/// never fire).
#[test]
fn a_run_in_one_step_calls_catches_an_energy_explosion_at_the_step_one_call_does() {
    let trap = || {
        let mut p = sable::Particles::new();
        p.push(sable::ParticleInit { pos: DVec3::new(1.0, 0.0, 0.0), mass: 1.0, radius: 0.1, ..Default::default() });
        let field = sable::ForceField { trap_stiffness: 1.0, ..Default::default() };
        // ω h = 0.05: Euler multiplies the energy by 1 + ω² h² each step.
        Simulation::new(
            sable::System::new(p, field).unwrap(),
            sable::Integrator::new(sable::Scheme::Euler, 0.05).unwrap(),
        )
    };
    let at = |end: sable::RunEnd| match end {
        sable::RunEnd::BlowUp { step, failure: sable::Failure::EnergyGrowth { .. }, .. } => Some(step),
        _ => None,
    };
    let one = at(trap().run(100_000, &mut [], None, None).unwrap()).expect("one call catches it");
    let mut sim = trap();
    let mut many = None;
    for k in 1..=100_000 {
        if let Some(step) = at(sim.run(k, &mut [], None, None).unwrap()) {
            many = Some(step);
            break;
        }
    }
    eprintln!("caught at step {one} in one call, {many:?} in one-step calls");
    assert_eq!(many, Some(one));
    // The energy E0 (1 + 0.0025)^n: near a turning point the kinetic energy exceeds twice the energy
    // available (E0 less the trap's, negative once the trap holds more than E0) as soon as it has grown;
    // checked every 100 steps.
    assert!(one % 100 == 0 && (100..=1000).contains(&one), "caught at {one}");
}
