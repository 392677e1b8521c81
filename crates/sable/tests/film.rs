//! Lubrication: a sphere pushed towards a wall closes the gap as the draining film allows, over three
//! decades of the gap, at steps millions of times the film's time scale (implicit), where explicit schemes
//! explode.

use std::f64::consts::PI;

use sable::Scheme;
use sable::exercise::FilmDrainage;

#[test]
fn the_gap_closes_as_the_lubrication_law_over_three_decades_at_huge_steps() {
    let ex = FilmDrainage::default();
    let mass = sable::state::sphere_mass(ex.density, ex.radius);
    let film_time = mass * 1e-3 * ex.gap / (6.0 * PI * ex.viscosity * ex.radius * ex.radius);
    assert!(ex.dt > 100.0 * film_time, "the step is {:e} film times at the smallest gap", ex.dt / film_time);
    for scheme in [Scheme::LeapfrogDkd, Scheme::Yoshida4] {
        let o = ex.run(scheme).unwrap();
        let r = &o.result;
        eprintln!("{scheme}: h = {:e} m (exact {:e}), max relative error {:e}", r.h, r.h_exact, r.max_relative_error);
        assert!(r.stable && r.max_relative_error < 0.01, "{scheme}: {r:?}");
        assert!(r.h < 1.01e-3 * ex.gap, "three decades: {:e}", r.h);
        // The lubrication law h0 exp(−F t/(6πμR²)), which the exact solution tends to for h ≪ R.
        let last = o.trajectory.rows().last().unwrap();
        assert!((last[1] / last[4] - 1.0).abs() < 0.01, "{scheme}: {} vs the law {}", last[1], last[4]);
    }
    // Explicit schemes: the film force at a step far beyond 2/γ_L is unstable.
    for scheme in [Scheme::Euler, Scheme::Trapezoid] {
        assert!(!ex.run(scheme).unwrap().result.stable, "{scheme} should explode");
    }
}

#[test]
fn the_exact_gap_solves_the_quasi_static_balance() {
    let ex = FilmDrainage::default();
    for t in [0.0, 0.3, 1.0] {
        let h = ex.exact_gap(t);
        let lhs = h + ex.radius * h.ln();
        let rhs = ex.gap + ex.radius * ex.gap.ln() - ex.force * t / (6.0 * PI * ex.viscosity * ex.radius);
        assert!((lhs - rhs).abs() < 1e-15 * ex.radius * 20.0, "t {t}: {lhs} vs {rhs}");
    }
}

/// A sphere thrown at a wall through a viscous liquid: the film slows it on the way in and on the way out,
/// so it does not rebound below a critical Stokes number St = m v / (6π μ R²) and rebounds with
/// e_wet / e_dry rising towards 1 above it (measured by Gondret et al. 2002, Joseph et al. 2001: St_c ≈ 10).
/// With only the film (cutoff h_c = R/10, roughness h_min = 1e-4 R), each passage costs
/// Δv = (6πμR²/m) ln(h_c/h_min) = v ln(1000)/St, which puts St_c near (1 + 1/e_dry) ln 1000 ≈ 14.
#[test]
fn the_wet_restitution_rises_from_zero_above_a_critical_stokes_number() {
    use glam::DVec3;
    use sable::contact::ContactModel;
    use sable::field::lubrication::Lubrication;
    use sable::granular::Contacts;
    use sable::material::{Material, MaterialTable};
    use sable::wall::Wall;
    use sable::{Fluid, ForceField, Integrator, ParticleInit, Particles, System};
    let (r, rho, mu, e_dry) = (1e-3, 7800.0, 1e-3, 0.9);
    let mass = sable::state::sphere_mass(rho, r);
    let wet = |st: f64| {
        let v0 = st * 6.0 * PI * mu * r * r / mass;
        let h_c = 0.1 * r;
        let mut p = Particles::new();
        p.push(ParticleInit { pos: DVec3::Z * (r + h_c), vel: DVec3::Z * -v0, mass, radius: r, ..Default::default() });
        let fluid = Fluid { density: 0.0, viscosity: mu, velocity: DVec3::ZERO, added_mass: false };
        let field = ForceField {
            fluid: Some(fluid),
            lubrication: Some(Lubrication { cutoff: h_c, min_gap: 1e-4 * r }),
            ..Default::default()
        };
        let table = MaterialTable::new(vec![Material::new("steel", 2e11, 0.3, rho, e_dry, 0.3)], &[]).unwrap();
        let contacts = Contacts::new(
            ContactModel::default(),
            table,
            vec![Wall::plane(DVec3::ZERO, DVec3::Z, DVec3::ZERO, 0)],
            0.2 * r,
        )
        .unwrap();
        let mut sys = System::with_contacts(p, field, contacts).unwrap();
        // About 50 steps per Hertz contact at this speed, and at least 2000 across the film.
        let t_contact = 2.87 * (mass * mass / (r * (2e11f64 / 0.91).powi(2) * v0)).powf(0.2);
        let dt = (t_contact / 50.0).min(h_c / v0 / 2000.0);
        let mut it = Integrator::new(Scheme::LeapfrogDkd, dt).unwrap();
        for _ in 0..5_000_000 {
            it.step(&mut sys);
            let gap = sys.particles().pos[0].z - r;
            // Out of the film going away, or settled.
            if gap > h_c {
                return sys.particles().vel[0].z / v0;
            }
            if sys.particles().vel[0].length() < 1e-6 * v0 {
                return 0.0;
            }
        }
        0.0
    };
    let mut curve = vec![];
    for st in [5.0, 10.0, 15.0, 20.0, 30.0, 50.0, 100.0, 300.0, 1000.0] {
        let e = wet(st) / e_dry;
        eprintln!("St = {st:6}: e_wet / e_dry = {e:.4}");
        curve.push((st, e));
    }
    // No rebound at low St; rebound, rising with St, above.
    assert_eq!(curve[0].1, 0.0, "St = 5 should not rebound");
    assert!(curve.windows(2).all(|w| w[1].1 >= w[0].1), "rising with St: {curve:?}");
    assert!(curve.last().unwrap().1 > 0.95, "near 1 at St = 1000: {curve:?}");
    // The critical Stokes number, by bisection between the last St without rebound and the first with.
    let k = curve.iter().position(|c| c.1 > 0.0).unwrap();
    let (mut lo, mut hi) = (curve[k - 1].0, curve[k].0);
    for _ in 0..7 {
        let mid = 0.5 * (lo + hi);
        if wet(mid) > 0.0 { hi = mid } else { lo = mid }
    }
    eprintln!("St_c = {:.2}", 0.5 * (lo + hi));
    assert!((10.0..=20.0).contains(&hi), "critical St {hi}");
}

/// Two equal spheres squeezed together by opposite forces ±F through a viscous liquid: the film between
/// them (R* = R/2) and each one's Stokes drag give, quasi-statically, F = 6πμR v (1 + R/(2h)) with
/// ḣ = −2v, so h + (R/2) ln h = h0 + (R/2) ln h0 − 2F t/(6πμR) exactly. Followed over three decades at a
/// step far beyond the film's time scale.
#[test]
fn two_spheres_squeezed_together_drain_their_film_as_the_exact_law() {
    use glam::DVec3;
    use sable::contact::ContactModel;
    use sable::field::BodyForce;
    use sable::field::lubrication::Lubrication;
    use sable::granular::Contacts;
    use sable::material::{Material, MaterialTable};
    use sable::state::Particles;
    use sable::{Fluid, ForceField, Integrator, ParticleInit, System};
    use std::sync::Arc;

    #[derive(Debug)]
    struct Squeeze(f64);
    impl BodyForce for Squeeze {
        fn name(&self) -> &str {
            "squeeze"
        }
        fn parameters(&self) -> Vec<f64> {
            vec![self.0]
        }
        fn add(&self, _p: &Particles, _t: f64, force: &mut [DVec3], _torque: &mut [DVec3]) {
            force[0].x += self.0;
            force[1].x -= self.0;
        }
        fn is_conservative(&self) -> bool {
            false
        }
        fn potential_energy(&self, _p: &Particles, _t: f64) -> f64 {
            0.0
        }
    }

    let (r, mu, f, h0): (f64, f64, f64, f64) = (1e-3, 1.0, 1e-4, 1e-6);
    let mass = sable::state::sphere_mass(1000.0, r);
    let exact = |t: f64| {
        let c = h0 + 0.5 * r * h0.ln() - 2.0 * f * t / (6.0 * PI * mu * r);
        let mut ln_h = (c - h0) / (0.5 * r);
        for _ in 0..60 {
            let h = ln_h.exp();
            ln_h -= (h + 0.5 * r * ln_h - c) / (h + 0.5 * r);
        }
        ln_h.exp()
    };
    let t_end = 0.5 * r * 1000f64.ln() * 6.0 * PI * mu * r / (2.0 * f);
    for (scheme, dt) in [(Scheme::LeapfrogDkd, 2.5e-4), (Scheme::LeapfrogDkd, 1e-4), (Scheme::Yoshida4, 2.5e-4)] {
        let v0 = f / (6.0 * PI * mu * r * (1.0 + r / (2.0 * h0)));
        let mut p = Particles::new();
        p.push(ParticleInit {
            pos: DVec3::X * -(r + 0.5 * h0),
            vel: DVec3::X * v0,
            mass,
            radius: r,
            ..Default::default()
        });
        p.push(ParticleInit {
            pos: DVec3::X * (r + 0.5 * h0),
            vel: DVec3::X * -v0,
            mass,
            radius: r,
            ..Default::default()
        });
        let field = ForceField {
            fluid: Some(Fluid { density: 0.0, viscosity: mu, velocity: DVec3::ZERO, added_mass: false }),
            lubrication: Some(Lubrication { cutoff: 100.0 * h0, min_gap: 1e-11 }),
            body: vec![Arc::new(Squeeze(f))],
            ..Default::default()
        };
        let table = MaterialTable::new(vec![Material::new("m", 1e9, 0.3, 1000.0, 0.5, 0.3)], &[]).unwrap();
        let contacts = Contacts::new(ContactModel::default(), table, vec![], 1e-4).unwrap();
        let mut sys = System::with_contacts(p, field, contacts).unwrap();
        let mut it = Integrator::new(scheme, dt).unwrap();
        let mut worst = 0.0f64;
        let steps = (t_end / dt).round() as usize;
        for _ in 0..steps {
            it.step(&mut sys);
            let x = &sys.particles().pos;
            let h = (x[1] - x[0]).length() - 2.0 * r;
            worst = worst.max((h / exact(sys.time) - 1.0).abs());
        }
        let x = &sys.particles().pos;
        let h = (x[1] - x[0]).length() - 2.0 * r;
        eprintln!("{scheme} dt {dt:e}: h = {h:e} m (exact {:e}), worst relative error {worst:e}", exact(sys.time));
        assert!(h < 1.1e-3 * h0, "three decades: {h}");
        assert!(worst < 0.01, "{scheme} at dt {dt}: {worst}");
        let momentum = sys.particles().vel[0] + sys.particles().vel[1];
        assert!(momentum.length() < 1e-12 * v0, "momentum {momentum}");
    }
}
