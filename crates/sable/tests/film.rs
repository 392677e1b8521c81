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
