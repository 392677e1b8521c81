//! The energy balance of granular contacts: kinetic + potential + elastic (stored in the contacts) +
//! dissipated (by dashpots and friction, from the work the contacts did) is constant to the scheme's
//! order (`Integrator::dissipated_energy`, `System::elastic_energy`).

use sable::Scheme;
use sable::contact::{ContactLaw, ContactModel, Dashpot};

/// `sable::verify::energy_drift`: four spheres dropped obliquely and spinning onto a plane and onto each
/// other, 0.1 s: (largest drift of K + U + E_el + D, largest |D|, largest fall of D), over the energy.
fn balance(model: ContactModel, scheme: Scheme, e: f64, mu: f64, dt: f64) -> (f64, f64, f64) {
    let [drift, d, fall, _] = sable::verify::energy_drift(model, scheme, e, mu, dt).unwrap();
    (drift, d, fall)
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
/// the energy with lagged dashpots; 8e-11 measured. With second-order ones, where a contact starts to
/// slide the tangential dashpot's share of the step may be negative, taking back what the last kick
/// dissipated past the switch: dips of 2.0e-7 (dkd) and 7.2e-8 (kdk) measured at 4 µs, bounded here by 1e-6), and
/// it is the same for every step, scheme and dashpot to 3e-4 (0.789 of the initial energy). The balance K + U + E_el + D closes to round-off with leapfrog-dkd (its kicks and
/// drifts give gravity's work exactly) and to second order with leapfrog-kdk.
#[test]
fn dissipation_grows_and_the_balance_closes_to_the_schemes_order() {
    for dashpot in MODELS {
        for scheme in SCHEMES {
            let [a, b] = [4e-6, 2e-6].map(|dt| balance(model(dashpot), scheme, 0.3, 0.5, dt));
            eprintln!("{dashpot:?} {scheme}: (drift, |D|, fall) {a:?} {b:?}");
            for r in [a, b] {
                let dip = if dashpot == Dashpot::Lagged { 1e-9 } else { 1e-6 };
                assert!(r.2 < dip, "{dashpot:?} {scheme}: D fell by {:e}", r.2);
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

/// An account of the dissipation independent of the contacts' work: the normal dashpots' power γ_n(δ) v_n²
/// at the positions' time, integrated over the steps (trapezoids), without friction (μ = 0), at 1 µs
/// (about 96 steps per contact). With second-order dashpots it agrees with D to 3e-4 of the energy
/// (measured 2.3e-5 to 2.7e-4 for e = 0.9 to 0.3), less than 0.6 times the lagged dashpots' difference
/// (measured 0.12 to 0.45 times: the lagged dashpot's force is not γ_n v_n² at the state's velocity, a
/// first-order difference; the trapezoids across each contact's start are what limit the agreement of
/// the second-order one).
#[test]
fn the_dissipation_is_what_the_normal_dashpots_dissipate() {
    for scheme in SCHEMES {
        for e in [0.3, 0.6, 0.9] {
            let [lagged, second] =
                MODELS.map(|d| sable::verify::energy_drift(model(d), scheme, e, 0.0, 1e-6).unwrap()[3]);
            eprintln!("{scheme} e {e}: |D − ∫ γ v²| / energy: lagged {lagged:.3e}, second-order {second:.3e}");
            assert!(second < 3e-4 && second < 0.6 * lagged, "{scheme} e {e}: {lagged:e} {second:e}");
        }
    }
}

/// With friction and no dashpot (e = 1, μ = 0.5), D falls below its running maximum by about 0.56% of the
/// energy at some instants, the same at every step (measured 0.556% and 0.560% at 4 and 2 µs): Mindlin's
/// tangential stiffness grows with the overlap, so the incremental tangential spring is not conservative
/// and D counts its non-conservative part (docs/GRANULAR.md). A property of the model, not of the scheme.
#[test]
fn the_incremental_tangential_spring_is_not_conservative() {
    for dashpot in MODELS {
        let [a, b] = [4e-6, 2e-6].map(|dt| balance(model(dashpot), Scheme::LeapfrogDkd, 1.0, 0.5, dt).2);
        eprintln!("{dashpot:?}: largest fall of D {a:.4e}, {b:.4e}");
        assert!((5e-3..6e-3).contains(&a) && (5e-3..6e-3).contains(&b) && (a - b).abs() < 2e-4, "{a} {b}");
    }
}
