//! Micro-benchmarks of the hot parts of a granular step: a whole step (contacts with Hertz–Mindlin with
//! history and walls, integration), the batched contact kernel alone and with its gather from the particle
//! arrays, and the neighbour-list build, on a
//! dense FCC packing like the shared benchmark's (R = 0.5 mm spheres touching their neighbours), 1 thread.
//!
//!     cargo bench -p sable --bench contacts

use criterion::{Criterion, criterion_group, criterion_main};
use glam::DVec3;
use sable::contact::{ContactLaw, ContactModel, Hertz, Wall};
use sable::granular::Contacts;
use sable::kernel::{LANES, Lanes, Sources};
use sable::material::{Material, MaterialTable};
use sable::neighbor::NeighborList;
use sable::state::sphere_mass;
use sable::{ForceField, Integrator, ParticleInit, Particles, Scheme, System};

/// An FCC packing of about `n` touching spheres, slightly compressed so that every sphere has contacts.
fn fcc(n: usize) -> (Particles, DVec3) {
    let r = 0.5e-3;
    let c = 2.0 * r * std::f64::consts::SQRT_2 * 0.999;
    let cells = ((n as f64 / 8.0).cbrt().round() as usize).max(1);
    let layers = n.div_ceil(4 * cells * cells);
    let mut p = Particles::new();
    'fill: for k in 0..layers {
        for j in 0..cells {
            for i in 0..cells {
                for b in [DVec3::ZERO, DVec3::new(0.5, 0.5, 0.0), DVec3::new(0.5, 0.0, 0.5), DVec3::new(0.0, 0.5, 0.5)]
                {
                    if p.len() == n {
                        break 'fill;
                    }
                    let pos = (DVec3::new(i as f64, j as f64, k as f64) + b) * c + DVec3::splat(r);
                    p.push(ParticleInit { pos, mass: sphere_mass(2500.0, r), radius: r, ..Default::default() });
                }
            }
        }
    }
    let hi = DVec3::new(cells as f64 * c + r, cells as f64 * c + r, layers as f64 * c + 4.0 * r);
    (p, hi)
}

fn system(n: usize) -> System {
    let (p, hi) = fcc(n);
    let table = MaterialTable::new(vec![Material::new("bench", 5e6, 0.45, 2500.0, 0.3, 0.5)], &[]).unwrap();
    let walls = Wall::open_box(DVec3::ZERO, hi, false, 0);
    let contacts =
        Contacts::new(ContactModel { law: ContactLaw::HertzMindlin, ..Default::default() }, table, walls, 0.5e-3)
            .unwrap();
    System::with_contacts(p, ForceField { gravity: DVec3::new(0.0, 0.0, -9.81), ..Default::default() }, contacts)
        .unwrap()
}

fn benches(c: &mut Criterion) {
    // One worker thread; `install` costs microseconds against a step of milliseconds.
    let pool = rayon::ThreadPoolBuilder::new().num_threads(1).build().unwrap();
    let mut sys = system(10_000);
    let mut it = Integrator::new(Scheme::LeapfrogDkd, 5e-6).unwrap();
    pool.install(|| it.step(&mut sys));
    let mut g = c.benchmark_group("dense 10k, 1 thread");
    g.bench_function("granular step (leapfrog-dkd)", |b| b.iter(|| pool.install(|| it.step(&mut sys))));
    // The batched force kernel alone: 8 Hertz–Mindlin contacts with history, as a step resolves them.
    let mut lanes = Lanes::default();
    let table = MaterialTable::new(vec![Material::new("bench", 5e6, 0.45, 2500.0, 0.3, 0.5)], &[]).unwrap();
    let (r, m) = (0.5e-3, sphere_mass(2500.0, 0.5e-3));
    for l in 0..LANES {
        let d = DVec3::new(1.0, 0.1 * l as f64, -0.05 * l as f64).normalize() * (2.0 * r - 1e-6 * (l + 1) as f64);
        let v = DVec3::new(0.01, -0.02 * l as f64, 0.003);
        let hist = DVec3::new(1e-7, 0.0, 2e-8 * l as f64);
        lanes.load(l, d, d.length_squared(), (r, r), (m, m), v, (DVec3::X, DVec3::Y), hist, table.pair(0, 0));
    }
    g.bench_function("contact kernel, 8 contacts (Hertz-Mindlin)", |b| {
        b.iter(|| {
            let mut batch = std::hint::black_box(lanes);
            batch.resolve(Hertz, 5e-6);
            std::hint::black_box(batch.force[0][0])
        })
    });
    // What a step does per batch: gather 8 contacts' data from the particle arrays, then the kernel.
    let (p, _) = fcc(10_000);
    let mut list = NeighborList::new(0.5e-3);
    list.build(&p.pos, &p.radius);
    let (mut bi, mut bj) = ([0u32; LANES], [0u32; LANES]);
    for (l, (_, i, j)) in list.pairs().step_by(97).take(LANES).enumerate() {
        (bi[l], bj[l]) = (i as u32, j as u32);
    }
    let hist = vec![[1e-7, 0.0, 2e-8]; 2];
    let src = Sources::new(&p, &hist);
    g.bench_function("batch gather + contact kernel, 8 contacts", |b| {
        b.iter(|| {
            let mut batch = lanes;
            batch.gather(&src, std::hint::black_box(&bi), std::hint::black_box(&bj), &[0; LANES]);
            batch.resolve(Hertz, 5e-6);
            std::hint::black_box(batch.force[0][0])
        })
    });
    let mut list = NeighborList::new(0.5e-3);
    g.bench_function("neighbour list build", |b| b.iter(|| pool.install(|| list.build(&p.pos, &p.radius))));
    g.finish();
}

criterion_group!(group, benches);
criterion_main!(group);
