//! The domain decomposition with ranks as threads (`ThreadComm`): the same run as one process to
//! round-off, bit for bit reproducible for a given number of ranks, histories carried across sub-domain
//! boundaries, checkpoints resumed with another number of ranks.

use std::collections::HashMap;

use glam::DVec3;
use sable::contact::{ContactLaw, ContactModel, Wall};
use sable::decompose::{Comm, Partitioned, ThreadComm};
use sable::domain::Periodic;
use sable::granular::{Contacts, Other, PairHistory};
use sable::material::{Material, MaterialTable};
use sable::state::sphere_mass;
use sable::{ForceField, Integrator, ParticleInit, Particles, Scheme, Simulation, System};

const R: f64 = 0.5e-3;
const DT: f64 = 2e-6;

/// A granular gas falling onto a floor between two side walls, periodic along x (16 mm): about 1150
/// spheres on a loose lattice with random velocities of up to 0.5 m/s, which carry many across the
/// sub-domain boundaries within a few hundred steps.
fn falling_gas() -> Simulation {
    falling_gas_where(|_| true)
}

/// [`falling_gas`] with the spheres whose starting position `keep` accepts.
fn falling_gas_where(keep: impl Fn(DVec3) -> bool) -> Simulation {
    let mut seed = 7u64;
    let mut rand = move || {
        seed = seed.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
        (seed >> 11) as f64 / (1u64 << 53) as f64 - 0.5
    };
    let (lx, ly) = (16e-3, 6e-3);
    let mut p = Particles::new();
    for k in 0..12 {
        for j in 0..5 {
            for i in 0..14 {
                let pos = DVec3::new(
                    (i as f64 + 0.5) * lx / 14.0 + 0.5e-3,
                    (j as f64 + 0.6) * 1.1e-3,
                    (k as f64 + 0.6) * 1.15e-3,
                );
                let radius = R * (1.0 + 0.1 * rand());
                let vel = DVec3::new(rand(), rand(), rand());
                let pos = pos + DVec3::new(rand(), 0.0, rand()) * 0.1e-3;
                let omega = DVec3::new(rand(), rand(), rand()) * 100.0;
                if !keep(pos) {
                    continue;
                }
                p.push(ParticleInit {
                    pos,
                    vel,
                    omega,
                    mass: sphere_mass(2500.0, radius),
                    radius,
                    ..Default::default()
                });
            }
        }
    }
    let table = MaterialTable::new(vec![Material::new("glass", 5e6, 0.3, 2500.0, 0.5, 0.5)], &[]).unwrap();
    let walls = vec![
        Wall::plane(DVec3::ZERO, DVec3::Z, DVec3::ZERO, 0),
        Wall::plane(DVec3::ZERO, DVec3::Y, DVec3::ZERO, 0),
        Wall::plane(DVec3::new(0.0, ly, 0.0), -DVec3::Y, DVec3::ZERO, 0),
    ];
    let periodic = Periodic::new(DVec3::ZERO, DVec3::new(lx, ly, 0.1), [true, false, false]).unwrap();
    let model = ContactModel { law: ContactLaw::HertzMindlin, ..Default::default() };
    let contacts = Contacts::new(model, table, walls, 0.2e-3).unwrap().with_periodic(periodic).unwrap();
    let field = ForceField { gravity: DVec3::new(0.0, 0.0, -9.81), ..Default::default() };
    let sys = System::with_contacts(p, field, contacts).unwrap();
    Simulation::new(sys, Integrator::new(Scheme::LeapfrogDkd, DT).unwrap())
}

/// Steps a single-process simulation to `last`.
fn run_single(sim: &mut Simulation, last: u64) {
    while sim.system.steps < last {
        sim.integrator.step(&mut sim.system);
    }
}

/// Runs `sim` on `ranks` threads to step `last` and returns the gathered run and the particles handed
/// over between ranks.
fn run_ranks(sim: &Simulation, ranks: usize, last: u64) -> (Simulation, u64) {
    let threads: Vec<_> = ThreadComm::group(ranks)
        .into_iter()
        .map(|comm| {
            let sim = sim.clone();
            std::thread::spawn(move || {
                let mut part = Partitioned::new(sim, comm).unwrap();
                part.run_to(last).unwrap();
                let moved = part.traffic().handed_over;
                let moved = sable::decompose::sum(part.comm(), &[moved as f64])[0] as u64;
                (part.gather(), moved)
            })
        })
        .collect();
    let mut out = None;
    for t in threads {
        let (gathered, moved) = t.join().expect("a rank thread");
        if let Some(g) = gathered {
            out = Some((g, moved));
        }
    }
    out.expect("rank 0 gathers")
}

/// Positions, velocities and spins by id.
fn by_id(p: &Particles) -> HashMap<u64, [DVec3; 3]> {
    (0..p.len()).map(|i| (p.id[i], [p.pos[i], p.vel[i], p.omega[i]])).collect()
}

/// The largest differences of position (m, across the periodic box), velocity (m/s) and spin (rad/s)
/// between two sets of the same particles.
fn largest_differences(a: &Particles, b: &Particles, box_x: f64) -> [f64; 3] {
    assert_eq!(a.len(), b.len(), "the same particles");
    let b = by_id(b);
    let mut worst = [0.0f64; 3];
    for i in 0..a.len() {
        let other = b[&a.id[i]];
        let mut d = a.pos[i] - other[0];
        d.x -= box_x * (d.x / box_x).round();
        worst[0] = worst[0].max(d.length());
        worst[1] = worst[1].max((a.vel[i] - other[1]).length());
        worst[2] = worst[2].max((a.omega[i] - other[2]).length());
    }
    worst
}

fn touching_pairs(sim: &Simulation) -> HashMap<[u64; 2], PairHistory> {
    let c = sim.system.contacts().unwrap();
    c.histories_of(sim.system.particles(), |_| true).0.into_iter().map(|h| (h.ids, h)).collect()
}

/// The forces of a state's contact records, N, named by ids: (lower id, higher id) for a pair, the
/// force on the lower; (id, -1 - wall) for a wall contact.
fn records_by_ids(sim: &Simulation) -> HashMap<(u64, i64), DVec3> {
    let (p, c) = (sim.system.particles(), sim.system.contacts().unwrap());
    let named = |r: &sable::granular::ContactRecord| match r.other {
        Other::Particle(j) if p.id[j] < p.id[r.i] => ((p.id[j], p.id[r.i] as i64), -r.force),
        Other::Particle(j) => ((p.id[r.i], p.id[j] as i64), r.force),
        Other::Wall(w) => ((p.id[r.i], -1 - w as i64), r.force),
    };
    c.records(p, sim.system.time).iter().map(named).collect()
}

/// The gathered state's outputs are those of the single-process run to round-off: the same contacts,
/// the forces the ranks' steps applied (not resolved afresh), the walls' loads.
fn assert_same_outputs(a: &Simulation, single: &Simulation, ranks: usize) {
    let (ra, rs) = (records_by_ids(a), records_by_ids(single));
    assert_eq!(ra.len(), rs.len(), "{ranks} ranks: the same contact records");
    let largest = rs.values().fold(0.0f64, |m, f| m.max(f.length()));
    assert!(largest > 0.0);
    for (k, f) in &rs {
        let d = (ra[k] - *f).length();
        assert!(d <= 1e-6 * largest, "{ranks} ranks: contact {k:?}: {} N against {f} N", ra[k]);
    }
    let loads = |s: &Simulation| s.system.contacts().unwrap().wall_loads(DVec3::ZERO);
    let (la, ls) = (loads(a), loads(single));
    assert!(ls[0].force.z < 0.0, "the floor carries the settled spheres ({} N)", ls[0].force.z);
    for (w, (x, y)) in la.iter().zip(&ls).enumerate() {
        let d = (x.force - y.force).length();
        assert!(d <= 1e-6 * largest, "{ranks} ranks: wall {w}'s load {} N against {} N", x.force, y.force);
    }
}

#[test]
fn two_and_three_ranks_follow_the_single_process_run_and_repeat_their_bits() {
    let start = falling_gas();
    let steps = 600;
    let mut single = start.clone();
    run_single(&mut single, steps);
    for ranks in [2, 3] {
        let (a, moved) = run_ranks(&start, ranks, steps);
        assert!(moved > 20, "{ranks} ranks: particles crossed sub-domains ({moved})");
        assert_eq!(a.system.steps, steps);
        let [dx, dv, dw] = largest_differences(a.system.particles(), single.system.particles(), 16e-3);
        // Round-off only: the forces on a particle are summed in another order.
        assert!(dx < 1e-12 && dv < 1e-9 && dw < 1e-5, "{ranks} ranks: {dx:e} m, {dv:e} m/s, {dw:e} rad/s");
        let (sa, ss) = (a.system.contact_stats(), single.system.contact_stats());
        assert_eq!((sa.pair_contacts, sa.wall_contacts), (ss.pair_contacts, ss.wall_contacts), "{ranks} ranks");
        let (ha, hs) = (touching_pairs(&a), touching_pairs(&single));
        assert_eq!(ha.len(), hs.len());
        for (k, h) in &hs {
            let d = (ha[k].history - h.history).length();
            assert!(d < 1e-15, "{ranks} ranks: pair {k:?} history differs by {d:e} m");
        }
        assert_same_outputs(&a, &single, ranks);
        // The same number of ranks repeats the run bit for bit.
        let (b, _) = run_ranks(&start, ranks, steps);
        assert_eq!(a.system.particles(), b.system.particles(), "{ranks} ranks: bitwise reproducible");
    }
}

/// A rank whose sub-domain holds no particle, not even a ghost, steps on (it panicked): the gas starts
/// in x ∈ [1.5, 6.5] mm, out of reach of rank 1's sub-domain (8 to 16 mm, halo 1.3 mm), and spreads
/// into it; the run follows the single process's to round-off.
#[test]
fn a_rank_with_an_empty_sub_domain_steps_on_and_receives_particles_later() {
    let start = falling_gas_where(|x| (1.5e-3..6.5e-3).contains(&x.x));
    let steps = 4000;
    let mut single = start.clone();
    run_single(&mut single, steps);
    let (a, moved) = run_ranks(&start, 2, steps);
    assert!(moved > 5, "particles reached the empty sub-domain ({moved})");
    let [dx, dv, _] = largest_differences(a.system.particles(), single.system.particles(), 16e-3);
    assert!(dx < 1e-12 && dv < 1e-9, "{dx:e} m, {dv:e} m/s");
}

#[test]
fn a_contact_sliding_across_a_sub_domain_boundary_keeps_its_tangential_history() {
    // Two spheres, one on the other, on the floor; both slide along +x across the boundary at x = 8 mm,
    // spinning slowly about y, so that their contact points move against each other and against the
    // floor: both tangential springs are loaded, below the Coulomb limit (so that they remember their
    // past, which a sliding contact forgets). They start beyond rank 1's reach (2 R + skin = 1.1 mm from
    // its sub-domain), so that rank 1 holds them only from a migration on and knows their histories only
    // from what rank 0 hands over.
    let table = MaterialTable::new(vec![Material::new("steel", 2e8, 0.3, 7800.0, 0.6, 0.4)], &[]).unwrap();
    let mut p = Particles::new();
    let m = sphere_mass(7800.0, R);
    let (vel, omega) = (DVec3::new(0.6, 0.0, 0.0), DVec3::new(0.0, 0.2, 0.0));
    p.push(ParticleInit {
        pos: DVec3::new(6.7e-3, 3e-3, (1.0 - 1.7e-4) * R),
        vel,
        omega,
        mass: m,
        radius: R,
        ..Default::default()
    });
    p.push(ParticleInit {
        pos: DVec3::new(6.7e-3, 3e-3, (3.0 - 3.0e-4) * R),
        vel,
        omega,
        mass: m,
        radius: R,
        ..Default::default()
    });
    // (Both overlaps near their static values under gravity, 1.7e-4 R and 1.3e-4 R.)
    // Spectators far from the boundary keep both sub-domains populated.
    for k in 0..4 {
        p.push(ParticleInit {
            pos: DVec3::new(2e-3 + k as f64 * 1e-3, 3e-3, R),
            mass: m,
            radius: R,
            ..Default::default()
        });
        p.push(ParticleInit {
            pos: DVec3::new(10e-3 + k as f64 * 1e-3, 3e-3, R),
            mass: m,
            radius: R,
            ..Default::default()
        });
    }
    let walls = vec![Wall::plane(DVec3::ZERO, DVec3::Z, DVec3::ZERO, 0)];
    let periodic = Periodic::new(DVec3::ZERO, DVec3::new(16e-3, 1.0, 1.0), [true, false, false]).unwrap();
    let model = ContactModel { law: ContactLaw::HertzMindlin, ..Default::default() };
    let contacts = Contacts::new(model, table, walls, 0.1e-3).unwrap().with_periodic(periodic).unwrap();
    let field = ForceField { gravity: DVec3::new(0.0, 0.0, -9.81), ..Default::default() };
    let sys = System::with_contacts(p, field, contacts).unwrap();
    let start = Simulation::new(sys, Integrator::new(Scheme::LeapfrogDkd, 1e-6).unwrap());
    // 0.6 m/s for 2500 µs: 1.5 mm, from 1.3 mm before the boundary to 0.2 mm beyond.
    let steps = 2500;
    let mut single = start.clone();
    run_single(&mut single, steps);
    let (split, moved) = run_ranks(&start, 2, steps);
    assert!(moved >= 2, "both spheres changed rank ({moved})");
    let (hs, ha) = (touching_pairs(&single), touching_pairs(&split));
    let pair = hs.get(&[0, 1]).expect("the spheres still touch");
    let h = pair.history.length();
    assert!(h > 5e-9, "a loaded tangential spring ({h:e} m)");
    let d = (ha[&[0, 1]].history - pair.history).length();
    assert!(d < 1e-12 * h.max(1e-9) + 1e-18, "the pair's history differs by {d:e} m of {h:e}");
    let wall = |sim: &Simulation| {
        let c = sim.system.contacts().unwrap();
        c.histories_of(sim.system.particles(), |_| true).1.into_iter().find(|w| w.id == 0 && w.touching).unwrap()
    };
    let (ws, wa) = (wall(&single), wall(&split));
    assert!(ws.history.length() > 1e-8, "the floor's spring is loaded");
    assert!((ws.history - wa.history).length() < 1e-12 * ws.history.length(), "{ws:?} against {wa:?}");
    let [dx, dv, dw] = largest_differences(split.system.particles(), single.system.particles(), 16e-3);
    assert!(dx < 1e-15 && dv < 1e-12 && dw < 1e-9, "{dx:e} m, {dv:e} m/s, {dw:e} rad/s");
    // Both spheres crossed the boundary.
    let p = split.system.particles();
    assert!(p.pos[0].x > 8.1e-3 && p.pos[1].x > 8.1e-3, "{:?} {:?}", p.pos[0], p.pos[1]);
}

#[test]
fn a_checkpoint_of_two_ranks_resumes_on_three_and_in_one_process() {
    let start = falling_gas();
    let (half, _) = run_ranks(&start, 2, 300);
    let bytes = sable::checkpoint::encode(&half.system, &half.integrator);
    // Resumed into freshly built runs of the same scenario.
    let resumed = || {
        let mut sim = falling_gas();
        sable::checkpoint::decode_into(&bytes, &mut sim.system, &mut sim.integrator).unwrap();
        assert_eq!(sim.system.steps, 300);
        sim
    };
    let (three, _) = run_ranks(&resumed(), 3, 600);
    let mut one = resumed();
    run_single(&mut one, 600);
    let mut single = start.clone();
    run_single(&mut single, 600);
    for (name, sim) in [("3 ranks", &three), ("1 process", &one)] {
        let [dx, dv, dw] = largest_differences(sim.system.particles(), single.system.particles(), 16e-3);
        assert!(dx < 1e-12 && dv < 1e-9 && dw < 1e-5, "{name}: {dx:e} m, {dv:e} m/s, {dw:e} rad/s");
        let (s, t) = (sim.system.contact_stats(), single.system.contact_stats());
        assert_eq!((s.pair_contacts, s.wall_contacts), (t.pair_contacts, t.wall_contacts), "{name}");
    }
    // A rank count the box cannot be cut into is refused with the key named.
    let comm = ThreadComm::group(1).pop().unwrap();
    assert_eq!(comm.size(), 1);
    let mut kdk = falling_gas();
    kdk.integrator = Integrator::new(Scheme::LeapfrogKdk, DT).unwrap();
    let err = Partitioned::new(kdk, comm).unwrap_err();
    assert!(err.to_string().contains("scheme"), "{err}");
}

/// Records the mean height every `every` steps.
#[derive(Default)]
struct MeanHeight {
    every: u64,
    rows: Vec<(u64, f64, usize)>,
}

impl sable::Output for MeanHeight {
    fn record(&mut self, step: u64, sys: &System, _: &Integrator) -> Result<(), sable::run::OutputError> {
        if step.is_multiple_of(self.every) {
            let p = sys.particles();
            self.rows.push((step, p.pos.iter().map(|x| x.z).sum::<f64>() / p.len() as f64, p.len()));
        }
        Ok(())
    }

    fn needs_state(&self, step: u64) -> bool {
        step.is_multiple_of(self.every)
    }
}

/// The ids a rank's piece held at each step of a multiple of 200.
#[derive(Default)]
struct PieceIds(Vec<(u64, Vec<u64>)>);

impl sable::Output for PieceIds {
    fn record(&mut self, step: u64, sys: &System, _: &Integrator) -> Result<(), sable::run::OutputError> {
        if step.is_multiple_of(200) {
            self.0.push((step, sys.particles().id.clone()));
        }
        Ok(())
    }

    fn needs_state(&self, step: u64) -> bool {
        step.is_multiple_of(200)
    }
}

struct Memory(Vec<Vec<u8>>);

impl sable::run::CheckpointStore for Memory {
    fn store(&mut self, bytes: &[u8]) -> Result<(), sable::run::OutputError> {
        self.0.push(bytes.to_vec());
        Ok(())
    }
}

#[test]
fn the_distributed_loop_records_on_rank_0_and_a_stop_on_one_rank_stops_all_at_one_step() {
    use sable::decompose::DistributedEnd;
    use std::sync::atomic::{AtomicBool, Ordering};
    let start = falling_gas();
    let mut single = start.clone();
    let mut reference = MeanHeight { every: 100, ..Default::default() };
    single.run(400, &mut [&mut reference], None, None).unwrap();
    let threads: Vec<_> = ThreadComm::group(2)
        .into_iter()
        .map(|comm| {
            let sim = start.clone();
            std::thread::spawn(move || {
                let rank = comm.rank();
                let mut part = Partitioned::new(sim, comm).unwrap();
                let mut heights = MeanHeight { every: 100, ..Default::default() };
                let mut store = Memory(Vec::new());
                // Rank 1 alone raises its stop flag after the first run: both stop after the same step.
                let stop = AtomicBool::new(false);
                let mut outputs: Vec<&mut dyn sable::Output> = if rank == 0 { vec![&mut heights] } else { vec![] };
                let mut ids = PieceIds::default();
                let end = part.run(
                    400,
                    &mut outputs,
                    &mut [&mut ids],
                    (rank == 0).then_some(&mut store as _),
                    None,
                    Some(150),
                    Some(&stop),
                );
                assert!(matches!(end, Ok(DistributedEnd::Done(_))));
                if rank == 1 {
                    stop.store(true, Ordering::Relaxed);
                }
                let mut outputs: Vec<&mut dyn sable::Output> = vec![];
                let end = part.run(800, &mut outputs, &mut [], None, None, Some(150), Some(&stop)).unwrap();
                let step = match end {
                    DistributedEnd::Interrupted { step, gathered } => {
                        assert_eq!(gathered.is_some(), rank == 0);
                        step
                    }
                    other => panic!("{other:?}"),
                };
                (rank, heights.rows, store.0.len(), step, ids.0)
            })
        })
        .collect();
    let mut pieces: Vec<(u64, Vec<u64>)> = Vec::new();
    for t in threads {
        let (rank, rows, stored, step, ids) = t.join().unwrap();
        pieces.extend(ids);
        assert_eq!(step, 401, "rank {rank} stopped after the first step of the second run");
        if rank == 0 {
            // Steps 0..400 by 100, as the single process recorded them, to round-off.
            assert_eq!(rows.len(), reference.rows.len());
            for (a, b) in rows.iter().zip(&reference.rows) {
                assert_eq!((a.0, a.2), (b.0, b.2));
                assert!((a.1 - b.1).abs() < 1e-15, "{a:?} against {b:?}");
            }
            // Checkpoints at steps 150 and 300 of the first run, and at its end, step 400.
            assert_eq!(stored, 3);
        }
    }
    // Each rank's piece holds its own particles: together, every particle once, at steps 0, 200, 400.
    for step in [0, 200, 400] {
        let mut all: Vec<u64> = pieces.iter().filter(|(s, _)| *s == step).flat_map(|(_, ids)| ids.clone()).collect();
        all.sort_unstable();
        assert_eq!(all, (0..start.system.particles().len() as u64).collect::<Vec<_>>(), "step {step}");
    }
}

/// A decomposed run stopped and continued from each rank's piece of the checkpoint, on as many ranks,
/// is the uninterrupted run bit for bit (positions, velocities, spins, histories, the next checkpoint's
/// bytes); continued from the whole-run checkpoint instead, whose particles are shared out again in id
/// order, it follows it only to round-off (the 2-rank resume, 8% apart in kinetic energy at
/// the end of a chaotic bed).
#[test]
fn a_run_continued_from_the_ranks_pieces_is_the_uninterrupted_run_bit_for_bit() {
    use sable::decompose::{DistributedEnd, piece_info};
    let start = falling_gas();
    let (cut, last) = (350, 900);
    // Ranks as threads: each runs from `from` (its piece, or the whole run) to `to` and returns its
    // piece then, and rank 0 the gathered run.
    let ranks = |from: Vec<Option<Vec<u8>>>, whole: Simulation, to: u64| {
        let threads: Vec<_> = ThreadComm::group(2)
            .into_iter()
            .zip(from)
            .map(|(comm, piece)| {
                let (scenario, whole) = (start.clone(), whole.clone());
                std::thread::spawn(move || {
                    let mut part = match piece {
                        Some(p) => Partitioned::from_piece(scenario, comm, &p).unwrap(),
                        None => Partitioned::new(whole, comm).unwrap(),
                    };
                    let mut pieces = Memory(Vec::new());
                    let end = part.run(to, &mut [], &mut [], None, Some(&mut pieces), Some(to), None).unwrap();
                    let DistributedEnd::Done(g) = end else { panic!("{end:?}") };
                    (pieces.0.pop().unwrap(), g)
                })
            })
            .collect();
        let mut out: Vec<(Vec<u8>, Option<Simulation>)> = threads.into_iter().map(|t| t.join().unwrap()).collect();
        let g = out[0].1.take().unwrap();
        (out.into_iter().map(|(p, _)| p).collect::<Vec<_>>(), g)
    };
    let (whole, pieces) = (start.clone(), vec![None, None]);
    let (straight, straight_run) = ranks(pieces.clone(), whole.clone(), last);
    let (at_cut, cut_run) = ranks(pieces, whole, cut);
    for (r, p) in at_cut.iter().enumerate() {
        let info = piece_info(p).unwrap();
        assert_eq!((info.rank, info.ranks, info.step, info.dims), (r, 2, cut, [2, 1, 1]));
    }
    let (resumed, resumed_run) = ranks(at_cut.iter().cloned().map(Some).collect(), start.clone(), last);
    assert_eq!(resumed_run.system.particles(), straight_run.system.particles());
    assert_eq!(touching_pairs(&resumed_run), touching_pairs(&straight_run));
    assert_eq!(resumed, straight, "every rank's piece at the end, byte for byte");
    assert_eq!(resumed_run.checkpoint(), straight_run.checkpoint());
    // The whole-run checkpoint: the same run to round-off, not to the bit.
    let (_, regathered) = ranks(vec![None, None], cut_run, last);
    let [dx, ..] = largest_differences(regathered.system.particles(), straight_run.system.particles(), 16e-3);
    assert!(dx < 1e-9, "{dx:e} m");
    eprintln!("from the whole-run checkpoint: largest position difference {dx:e} m after {} steps", last - cut);
    // A piece is refused by another rank, and with the wrong number of ranks.
    let mut comms = ThreadComm::group(2);
    let one = comms.pop().unwrap();
    let err = Partitioned::from_piece(start.clone(), one, &at_cut[0]).unwrap_err();
    assert!(err.to_string().contains("the piece of rank 0 of 2 ranks, resumed by rank 1 of 2"), "{err}");
    let err = Partitioned::from_piece(start.clone(), ThreadComm::group(1).pop().unwrap(), &at_cut[0]).unwrap_err();
    assert!(err.to_string().contains("resumed by rank 0 of 1"), "{err}");
}

/// The falling gas without periodic axes, in a box of planes whose floor is a triangle mesh (two
/// triangles per 2 mm square, reaching beyond the box), so that the spheres meet its faces, edges and
/// vertices on both sides of the sub-domain boundary.
fn gas_on_a_mesh() -> Simulation {
    let mut sim = falling_gas();
    let (lx, ly) = (16e-3, 6e-3);
    let (nx, ny) = (10, 5);
    let (x0, y0, w, d) = (-2e-3, -2e-3, lx + 4e-3, ly + 4e-3);
    let mut v = Vec::new();
    for j in 0..=ny {
        for i in 0..=nx {
            v.push(DVec3::new(x0 + w * i as f64 / nx as f64, y0 + d * j as f64 / ny as f64, 0.0));
        }
    }
    let id = |i: usize, j: usize| (j * (nx + 1) + i) as u32;
    let mut t = Vec::new();
    for j in 0..ny {
        for i in 0..nx {
            t.push([id(i, j), id(i + 1, j), id(i + 1, j + 1)]);
            t.push([id(i, j), id(i + 1, j + 1), id(i, j + 1)]);
        }
    }
    let mesh = sable::mesh::TriMesh::new(v, t, 2.0 * R).unwrap();
    let floor = Wall::new(
        sable::wall::Shape::Mesh {
            mesh: std::sync::Arc::new(mesh),
            rotation: glam::DQuat::IDENTITY,
            offset: DVec3::ZERO,
        },
        0,
    );
    let plane = |p: DVec3, n: DVec3| Wall::plane(p, n, DVec3::ZERO, 0);
    let walls = vec![
        floor,
        plane(DVec3::ZERO, DVec3::Y),
        plane(DVec3::new(0.0, ly, 0.0), -DVec3::Y),
        plane(DVec3::ZERO, DVec3::X),
        plane(DVec3::new(lx + 1e-3, 0.0, 0.0), -DVec3::X),
    ];
    let c = sim.system.contacts().unwrap();
    let contacts = Contacts::new(*c.model(), c.materials().clone(), walls, 0.2e-3).unwrap();
    let sys = System::with_contacts(sim.system.particles().clone(), sim.system.field().clone(), contacts).unwrap();
    sim.system = sys;
    sim
}

#[test]
fn a_mesh_floor_is_held_by_every_rank_and_its_contacts_keep_their_histories() {
    let start = gas_on_a_mesh();
    let steps = 3000;
    let mut single = start.clone();
    run_single(&mut single, steps);
    let (split, moved) = run_ranks(&start, 2, steps);
    assert!(moved > 10, "particles crossed sub-domains ({moved})");
    let [dx, dv, dw] = largest_differences(split.system.particles(), single.system.particles(), 1e9);
    assert!(dx < 1e-12 && dv < 1e-9 && dw < 1e-5, "{dx:e} m, {dv:e} m/s, {dw:e} rad/s");
    // Every mesh contact, with its history and normal, as in one process.
    let mesh_contacts = |sim: &Simulation| {
        let c = sim.system.contacts().unwrap();
        let mut w: Vec<_> = c.histories_of(sim.system.particles(), |_| true).1;
        w.retain(|h| h.wall == 0 && h.touching);
        w.sort_by_key(|h| (h.id, h.rank));
        w
    };
    let (a, b) = (mesh_contacts(&split), mesh_contacts(&single));
    // (A gas: at any instant a dozen spheres touch the floor, 12 at the end.)
    assert!(a.len() >= 8 && a.iter().all(|h| h.history.length() > 0.0), "spheres on the mesh: {a:?}");
    assert_eq!(a.len(), b.len());
    for (x, y) in a.iter().zip(&b) {
        assert_eq!((x.id, x.rank), (y.id, y.rank));
        assert!((x.history - y.history).length() < 1e-15 && (x.normal - y.normal).length() < 1e-12, "{x:?} {y:?}");
    }
}
