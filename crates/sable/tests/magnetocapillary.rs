//! Floating beads: the capillary attraction (Vella & Mahadevan 2005) against an independent K1, and a
//! magnetocapillary pair whose distance relaxes to where the dipolar repulsion balances it.

use std::f64::consts::PI;
use std::sync::Arc;

use glam::DVec3;
use sable::constants::MU0;
use sable::field::capillary::{Capillary, bessel_k1};
use sable::field::dipole::MagneticDipoles;
use sable::{Fluid, ForceField, Integrator, ParticleInit, Particles, Scheme, System};

/// K1(x) = ∫₀^∞ exp(−x cosh t) cosh t dt, by Simpson's rule: independent of the engine's approximation.
fn k1_integral(x: f64) -> f64 {
    let end = (60.0 / x).acosh().max(1.0);
    let n = 20_000;
    let h = end / n as f64;
    let f = |t: f64| (-x * t.cosh()).exp() * t.cosh();
    let inner: f64 = (1..n).map(|k| f(k as f64 * h) * if k % 2 == 1 { 4.0 } else { 2.0 }).sum();
    (f(0.0) + inner + f(end)) * h / 3.0
}

#[test]
fn the_bessel_k1_approximation_matches_its_integral() {
    for x in [0.05, 0.3, 1.0, 1.999, 2.001, 3.0, 7.5, 20.0] {
        let (a, b) = (bessel_k1(x), k1_integral(x));
        assert!((a / b - 1.0).abs() < 5e-7, "K1({x}) = {a} vs {b}");
    }
}

#[test]
fn a_magnetocapillary_pair_settles_where_the_dipoles_repel_as_much_as_the_menisci_attract() {
    // Two steel beads (a = 0.25 mm, χ_eff = 1) floating on water (γ = 0.072 N/m, ℓ_c = 2.7 mm, meniscus
    // q = 10 µm) in a vertical field of 5 mT: the induced moments, side by side, repel as 3μ0m²/(4πr⁴).
    let (a, chi, b, gamma, lc, q) = (2.5e-4, 1.0, 5e-3, 0.072, 2.7e-3, 1e-5);
    let m = chi * 4.0 / 3.0 * PI * a * a * a * b / MU0;
    let repulsion = |r: f64| 3.0 * MU0 * m * m / (4.0 * PI * r.powi(4));
    let attraction = |r: f64| 2.0 * PI * gamma * q * q * k1_integral(r / lc) / lc;
    // The root, by bisection on the independent forces.
    let (mut lo, mut hi) = (2.0 * a, 20.0 * a);
    assert!(repulsion(lo) > attraction(lo) && repulsion(hi) < attraction(hi));
    for _ in 0..100 {
        let mid = 0.5 * (lo + hi);
        if repulsion(mid) > attraction(mid) { lo = mid } else { hi = mid }
    }
    let r_eq = 0.5 * (lo + hi);
    let mass = 7800.0 * 4.0 / 3.0 * PI * a * a * a;
    let mut p = Particles::new();
    for x in [-1.0, 1.0] {
        p.push(ParticleInit {
            pos: DVec3::X * (0.75 * r_eq * x),
            mass,
            radius: a,
            susceptibility: chi,
            ..Default::default()
        });
    }
    let dipoles = MagneticDipoles { static_field: DVec3::Z * b, waves: vec![], interactions: true, cutoff: 0.0 };
    let capillary = Capillary { surface_tension: gamma, capillary_length: lc, meniscus: vec![q, q] };
    let fluid = Fluid { density: 0.0, viscosity: 1e-3, velocity: DVec3::ZERO, added_mass: false };
    let field =
        ForceField { body: vec![Arc::new(dipoles), Arc::new(capillary)], fluid: Some(fluid), ..Default::default() };
    let mut sys = System::new(p, field).unwrap();
    let mut it = Integrator::new(Scheme::LeapfrogDkd, 1e-4).unwrap();
    for _ in 0..100_000 {
        it.step(&mut sys);
    }
    let x = &sys.particles().pos;
    let r = (x[1] - x[0]).length();
    eprintln!("distance {r:e} m, equilibrium {r_eq:e} m ({:+.2e}); z {:e}, {:e}", r / r_eq - 1.0, x[0].z, x[1].z);
    assert!((r / r_eq - 1.0).abs() < 1e-3, "{r} vs {r_eq}");
    // They float: every force is in the plane.
    assert!(x[0].z == 0.0 && x[1].z == 0.0);
}

/// In a tilted field the dipolar forces between floating beads have a vertical part; the interface
/// holds them in its plane (z stays the interface height exactly) while they settle in it.
#[test]
fn the_interface_holds_floating_beads_in_its_plane_in_a_tilted_field() {
    use sable::field::capillary::Interface;
    let (a, gamma, lc, q, height) = (2.5e-4, 0.072, 2.7e-3, 1e-5, 1e-3);
    let mass = 7800.0 * 4.0 / 3.0 * PI * a * a * a;
    let beads = || {
        let mut p = Particles::new();
        for x in [-6e-4, 6e-4] {
            p.push(ParticleInit {
                pos: DVec3::new(x, 0.0, height),
                mass,
                radius: a,
                susceptibility: 1.0,
                ..Default::default()
            });
        }
        p
    };
    let field = |interface: bool| ForceField {
        body: vec![
            Arc::new(MagneticDipoles {
                static_field: DVec3::new(2e-3, 0.0, 5e-3),
                waves: vec![],
                interactions: true,
                cutoff: 0.0,
            }),
            Arc::new(Capillary { surface_tension: gamma, capillary_length: lc, meniscus: vec![q, q] }),
        ],
        fluid: Some(Fluid { density: 0.0, viscosity: 1e-3, velocity: DVec3::ZERO, added_mass: false }),
        interface: interface.then(|| Interface { height, floating: vec![true, true] }),
        ..Default::default()
    };
    let run = |interface| {
        let mut sys = System::new(beads(), field(interface)).unwrap();
        let mut it = Integrator::new(Scheme::LeapfrogDkd, 1e-4).unwrap();
        for _ in 0..50_000 {
            it.step(&mut sys);
        }
        sys
    };
    let free = run(false);
    let held = run(true);
    let (zf, zh) = (free.particles().pos[0].z, held.particles().pos[0].z);
    eprintln!("without the interface z = {zf:e} m; with it z = {zh:e} m (height {height:e})");
    assert!((zf - height).abs() > 1e-5, "the tilted field lifts free beads out of the plane: {zf}");
    assert!(held.particles().pos.iter().all(|x| x.z == height) && held.particles().vel.iter().all(|v| v.z == 0.0));
    // They still settle, in the plane: at rest, at a finite distance.
    let v = held.particles().vel[0].length();
    let r = (held.particles().pos[1] - held.particles().pos[0]).length();
    assert!(v < 1e-9 && r > 2.0 * a && r < 3e-3, "v {v}, r {r}");
}

/// The magnetocapillary swimmer (Grosjean et al. 2016): three floating steel beads, two large and a small
/// one, start scattered, line up in the tilted static field, and swim when the horizontal field
/// oscillates. At 4 Hz, near the arms' resonance, the speed is that of the Najafi–Golestanian swimmer
/// for the stroke it makes (Golestanian & Ajdari 2008) to within 10%, towards the small bead; the mirror
/// image swims the other way; three equal beads and the same beads without hydrodynamic interactions do
/// not move (mirror symmetry; the scallop theorem), to round-off.
#[test]
fn the_magnetocapillary_swimmer_lines_up_and_swims_towards_its_small_bead() {
    use sable::exercise::MagnetocapillarySwimmer;
    let s = MagnetocapillarySwimmer { frequency: 4.0, ..Default::default() };
    let run = |s: MagnetocapillarySwimmer| s.run(Scheme::LeapfrogDkd).unwrap().result;
    let r = run(s);
    eprintln!("{r:?}");
    assert!(r.stable);
    // Started bent (the middle bead half a radius off the line), assembled in a straight line.
    assert!(r.bend < 1e-9, "bend {}", r.bend);
    assert!(r.velocity > 1e-6, "towards +x, the small bead: {}", r.velocity);
    assert!((r.velocity / r.velocity_reference - 1.0).abs() < 0.1, "{} vs {}", r.velocity, r.velocity_reference);
    let [q0, _, q2] = s.menisci;
    let mirror = run(MagnetocapillarySwimmer { radii: [2e-4, 2.5e-4, 2.5e-4], menisci: [q2, q0, q0], ..s });
    eprintln!("mirrored: {:e} m/s", mirror.velocity);
    assert!((mirror.velocity / r.velocity + 1.0).abs() < 1e-3, "{} vs {}", mirror.velocity, r.velocity);
    let equal = run(MagnetocapillarySwimmer { radii: [2.5e-4; 3], menisci: [q0; 3], ..s });
    let still = run(MagnetocapillarySwimmer { hydrodynamics: false, ..s });
    eprintln!("equal beads: {:e} m/s; no hydrodynamic interactions: {:e} m/s", equal.velocity, still.velocity);
    assert!(equal.stable && equal.strokes[0] > 1e-5, "equal beads still make strokes: {equal:?}");
    assert!(equal.velocity.abs() < 1e-12 * r.velocity, "{}", equal.velocity);
    assert!(still.velocity.abs() < 1e-9 * r.velocity, "{}", still.velocity);
}

/// Without the beads' inertia (density 7.8 kg/m³, the menisci of steel beads kept) the swimmer is the
/// overdamped Najafi–Golestanian swimmer: its speed is Golestanian & Ajdari's for the measured stroke to
/// within 10% (a/L ≈ 0.3 here) at every frequency, below and above the resonance. (Steel's inertia,
/// m/(6πμa) = 0.1 s, adds speed at low frequencies: a dense swimmer is not the overdamped one.)
#[test]
fn the_overdamped_magnetocapillary_swimmer_swims_at_the_golestanian_ajdari_speed_of_its_stroke() {
    use sable::exercise::MagnetocapillarySwimmer;
    for f in [1.0, 3.0, 6.0] {
        let s = MagnetocapillarySwimmer { frequency: f, density: 7.8, dt: 2e-5, ..Default::default() };
        let r = s.run(Scheme::LeapfrogDkd).unwrap().result;
        let ratio = r.velocity / r.velocity_reference;
        eprintln!("f = {f} Hz: V = {:.4e} m/s, GA {:.4e} m/s, ratio {ratio:.4}", r.velocity, r.velocity_reference);
        assert!(r.stable && (ratio - 1.0).abs() < 0.1, "{f} Hz: {ratio}");
    }
}
