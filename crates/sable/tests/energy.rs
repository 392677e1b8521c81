//! The energy balance of granular contacts: kinetic + potential + elastic (stored in the contacts) +
//! dissipated (by dashpots and friction, from the work the contacts did) is constant to the scheme's
//! order (`Integrator::dissipated_energy`, `System::elastic_energy`).

use glam::DVec3;
use sable::contact::{ContactLaw, ContactModel, Dashpot, Wall};
use sable::granular::Contacts;
use sable::material::{Material, MaterialTable};
use sable::{ForceField, Integrator, ParticleInit, Particles, Scheme, System};

/// A few spheres dropped obliquely, spinning, onto a plane and onto each other under gravity (Hertz–Mindlin,
/// restitution `e`, friction 0.5), run for 0.1 s at `dt`: the largest drift of K + U + E_el + D over the
/// run, the largest |D| and the largest fall of D below its running maximum, each relative to the initial
/// kinetic and potential energy.
fn balance(model: ContactModel, scheme: Scheme, e: f64, mu: f64, dt: f64) -> (f64, f64, f64) {
    let (r, rho) = (0.005f64, 2500.0);
    let materials = MaterialTable::new(vec![Material::new("m", 1e8, 0.3, rho, e, mu)], &[]).unwrap();
    let mut p = Particles::new();
    for k in 0..4 {
        let x = 0.6 * r * k as f64;
        p.push(ParticleInit {
            pos: DVec3::new(x, 0.3 * r * (k % 2) as f64, r * (1.5 + 2.2 * k as f64)),
            vel: DVec3::new(0.3 - 0.2 * k as f64, 0.1, -0.5),
            omega: DVec3::new(0.0, 20.0 * k as f64, 5.0),
            mass: sable::state::sphere_mass(rho, r),
            radius: r,
            ..Default::default()
        });
    }
    let walls = vec![Wall::plane(DVec3::ZERO, DVec3::Z, DVec3::ZERO, 0)];
    let contacts = Contacts::new(model, materials, walls, 0.2 * r).unwrap();
    let field = ForceField { gravity: DVec3::new(0.0, 0.0, -9.81), ..Default::default() };
    let mut sys = System::with_contacts(p, field, contacts).unwrap();
    let mut it = Integrator::new(scheme, dt).unwrap();
    let total = |sys: &System, it: &Integrator| {
        let q = sys.particles();
        q.kinetic_energy()
            + q.rotational_energy()
            + sys.potential_energy()
            + sys.elastic_energy(it.since_evaluation())
            + it.dissipated_energy(sys)
    };
    let e0 = total(&sys, &it);
    let scale = sys.particles().kinetic_energy() + sys.potential_energy().abs();
    let (mut worst, mut d_max, mut d_abs, mut fall) = (0.0f64, 0.0f64, 0.0f64, 0.0f64);
    for _ in 0..(0.1 / dt).round() as usize {
        it.step(&mut sys);
        worst = worst.max((total(&sys, &it) - e0).abs() / scale);
        let d = it.dissipated_energy(&sys);
        d_abs = d_abs.max(d.abs() / scale);
        fall = fall.max((d_max - d) / scale);
        d_max = d_max.max(d);
    }
    (worst, d_abs, fall)
}

const MODELS: [Dashpot; 2] = [Dashpot::Lagged, Dashpot::SecondOrder];
const SCHEMES: [Scheme; 2] = [Scheme::LeapfrogDkd, Scheme::LeapfrogKdk];

fn model(dashpot: Dashpot) -> ContactModel {
    ContactModel { law: ContactLaw::HertzMindlin, dashpot, ..Default::default() }
}

/// Without dashpots and friction (e = 1, μ = 0) nothing is dissipated: the elastic energy is the potential
/// of the contact force, so D stays at zero up to the scheme's error, which falls as Δt² (measured: orders
/// 1.78 to 2.12, |D| below 8.1e-5 of the energy at 4 µs, where the contacts last about 24 steps).
#[test]
fn an_elastic_frictionless_bounce_dissipates_nothing_to_second_order() {
    for dashpot in MODELS {
        for scheme in SCHEMES {
            let [a, b] = [4e-6, 2e-6].map(|dt| balance(model(dashpot), scheme, 1.0, 0.0, dt).1);
            let order = (a / b).log2();
            eprintln!("{dashpot:?} {scheme}: |D| {a:.3e}, {b:.3e}, order {order:.3}");
            assert!(a < 1e-4 && order > 1.7, "{dashpot:?} {scheme}: {a:e} {b:e}");
        }
    }
}

/// With dashpots and friction (e = 0.3, μ = 0.5) the dissipated energy only grows (no fall beyond 1e-9 of
/// the energy; 8e-11 measured), and it is the same for every step, scheme and dashpot to 3e-4 (0.789 of
/// the initial energy). The balance K + U + E_el + D closes to round-off with leapfrog-dkd (its kicks and
/// drifts give gravity's work exactly) and to second order with leapfrog-kdk.
#[test]
fn dissipation_grows_and_the_balance_closes_to_the_schemes_order() {
    for dashpot in MODELS {
        for scheme in SCHEMES {
            let [a, b] = [4e-6, 2e-6].map(|dt| balance(model(dashpot), scheme, 0.3, 0.5, dt));
            eprintln!("{dashpot:?} {scheme}: (drift, |D|, fall) {a:?} {b:?}");
            for r in [a, b] {
                assert!(r.2 < 1e-9, "{dashpot:?} {scheme}: D fell by {:e}", r.2);
                assert!((r.1 - 0.789).abs() < 3e-4, "{dashpot:?} {scheme}: D = {}", r.1);
            }
            if scheme == Scheme::LeapfrogDkd {
                assert!(a.0.max(b.0) < 1e-12, "{dashpot:?}: drift {a:?} {b:?}");
            } else {
                let order = (a.0 / b.0).log2();
                assert!(a.0 < 1e-7 && order > 1.9, "{dashpot:?}: drift {a:?} {b:?}");
            }
        }
    }
}
