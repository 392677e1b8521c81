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

/// A sphere thrown at a wall through a viscous liquid (`sable::exercise::WetImpact`): the film slows it
/// on the way in and on the way out, so it does not rebound below a critical Stokes number
/// St = m v / (6π μ R²) and rebounds with e_wet / e_dry rising towards 1 above it (measured by Gondret et
/// al. 2002, Joseph et al. 2001: St_c ≈ 10). With the film alone (cutoff h_c = R/10, roughness
/// h_min = 1e-4 R) each passage costs Δv = v ln(h_c/h_min)/St: e_wet/e_dry = 1 − (1 + 1/e_dry) ln(1000)/St,
/// St_c ≈ 14.6. The contact adds to the loss (during it the film acts at the roughness gap), so sable's
/// curve lies below that estimate, by less and less as St grows.
#[test]
fn the_wet_restitution_rises_from_zero_above_a_critical_stokes_number() {
    use sable::exercise::WetImpact;
    let base = WetImpact::default();
    let mut curve = vec![];
    for st in [5.0, 10.0, 15.0, 20.0, 30.0, 50.0, 100.0, 300.0, 1000.0] {
        let r = WetImpact { stokes: st, ..base }.run(Scheme::LeapfrogDkd).unwrap().result;
        eprintln!("St = {st:6}: e_wet / e_dry = {:.4} (film-only estimate {:.4})", r.ratio, r.ratio_estimate);
        assert!(r.stable);
        assert!(r.ratio <= r.ratio_estimate + 1e-9, "below the film-only estimate: {r:?}");
        curve.push((st, r.ratio, r.ratio_estimate));
    }
    // No rebound at low St; rebound, rising with St, above; the estimate's limit at large St.
    assert_eq!(curve[0].1, 0.0, "St = 5 should not rebound");
    assert!(curve.windows(2).all(|w| w[1].1 >= w[0].1), "rising with St: {curve:?}");
    assert!(curve.last().unwrap().1 > 0.95, "near 1 at St = 1000: {curve:?}");
    let shortfall: Vec<f64> = curve[3..].iter().map(|c| c.2 - c.1).collect();
    assert!(shortfall.windows(2).all(|w| w[1] < w[0]), "closer to the estimate as St grows: {shortfall:?}");
    let st_c = base.critical_stokes(Scheme::LeapfrogDkd, 15.0, 20.0, 5e-3).unwrap().unwrap();
    eprintln!("St_c = {st_c:.3}");
    assert!((st_c - 17.5).abs() < 0.15, "the documented critical St: {st_c}");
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
