//! The elastic three-sphere swimmer against Golestanian & Ajdari (2008), and the scallop theorem.

use std::f64::consts::PI;

use sable::Scheme;
use sable::exercise::Swimmer;

fn velocity(s: Swimmer, scheme: Scheme) -> (f64, f64) {
    let r = s.run(scheme).unwrap().result;
    assert!(r.stable);
    (r.velocity, r.velocity_reference)
}

#[test]
fn the_swimmer_swims_at_the_leading_order_velocity_scaling_as_u_squared() {
    let base = Swimmer::default();
    for scheme in Scheme::ALL {
        let (v, v_ref) = velocity(base, scheme);
        eprintln!("{scheme}: V = {v:e} m/s, (7/24) a u² ω / L² = {v_ref:e} m/s ({:+.2}%)", 100.0 * (v / v_ref - 1.0));
        assert!((v / v_ref - 1.0).abs() < 0.1, "{scheme}: {v} vs {v_ref}");
    }
    // Twice the amplitude: four times the speed.
    let (v1, _) = velocity(base, Scheme::LeapfrogDkd);
    let (v2, _) = velocity(Swimmer { amplitude: 2.0 * base.amplitude, ..base }, Scheme::LeapfrogDkd);
    let exponent = (v2 / v1).log2();
    eprintln!("V(2u)/V(u) = {}: exponent {exponent:.4}", v2 / v1);
    assert!((exponent - 2.0).abs() < 0.1, "exponent {exponent}");
    // The other phase: the other way.
    let (vr, _) = velocity(Swimmer { phase: -PI / 2.0, ..base }, Scheme::LeapfrogDkd);
    assert!((vr + v1).abs() < 1e-3 * v1, "reversed: {vr} vs {v1}");
}

#[test]
fn without_hydrodynamic_interactions_the_swimmer_does_not_move() {
    let s = Swimmer { hydrodynamics: false, ..Swimmer::default() };
    let (v_on, _) = velocity(Swimmer::default(), Scheme::LeapfrogDkd);
    for scheme in Scheme::ALL {
        let (v, v_ref) = velocity(s, scheme);
        assert_eq!(v_ref, 0.0);
        // Round-off of positions of order L = 5e-4 m over 0.5 s: about 1e-19 m/s; the swimming speed is 4.6e-7.
        assert!(v.abs() < 1e-15, "{scheme}: {v} m/s (with interactions {v_on})");
    }
}
