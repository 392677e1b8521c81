//! Contact dashpots to second order (`Dashpot::SecondOrder`) against the lagged ones (LIGGGHTS'
//! treatment): the coefficient of restitution of head-on impacts, averaged over where in a step each
//! contact starts, against the input restitution (exact for Hertz–Mindlin's and Hooke's dashpots).

use glam::DVec3;
use sable::contact::{ContactLaw, ContactModel, Dashpot, Wall};
use sable::granular::Contacts;
use sable::material::{Material, MaterialTable};
use sable::{ForceField, Integrator, ParticleInit, Particles, Scheme, System};

#[derive(Clone, Copy)]
struct Case {
    law: ContactLaw,
    wall: bool,
    dashpot: Dashpot,
    scheme: Scheme,
}

/// The error of the measured restitution over the input, averaged over 8 positions of the contact's start
/// within a step, of a head-on impact at 1 m/s (sphere–sphere or sphere–wall, R = 5 mm, E = 100 MPa) with
/// `per_contact` steps per Hertz contact duration.
fn mean_error(c: Case, e: f64, per_contact: f64) -> f64 {
    mean_error_onset(c, e, per_contact, None)
}

/// [`mean_error`], with the onset resolved in fine steps up to `fine_onset` steps into the contact
/// (`HeadOn::restitution_with_fine_onset`).
fn mean_error_onset(c: Case, e: f64, per_contact: f64, fine_onset: Option<f64>) -> f64 {
    let (r, rho) = (0.005f64, 2500.0);
    let head_on = sable::verify::HeadOn {
        model: ContactModel { law: c.law, dashpot: c.dashpot, ..Default::default() },
        materials: MaterialTable::new(vec![Material::new("m", 1e8, 0.3, rho, e, 0.5)], &[]).unwrap(),
        material: 0,
        radius: r,
        mass: sable::state::sphere_mass(rho, r),
        speed: if c.wall { 1.0 } else { 2.0 },
        wall: c.wall,
    };
    let dt = head_on.contact_time() / per_contact;
    match fine_onset {
        None => head_on.mean_restitution(c.scheme, dt, 8).unwrap() / e - 1.0,
        Some(k) => {
            let phases = (0..8).map(|i| (i as f64 + 0.5) / 8.0);
            let sum: f64 = phases.map(|ph| head_on.restitution_with_fine_onset(c.scheme, dt, ph, k).unwrap()).sum();
            sum / 8.0 / e - 1.0
        }
    }
}

/// What bounds the observed order for e = 0.3 is the contact's onset: measured from 15 to 240 steps per
/// contact it is 1.38 (the onset leaves a Δt^(5/2) term of the other sign, docs/GRANULAR.md); with the
/// first three steps of the contact resolved in steps 400 times finer (a measurement device) it is 1.90
/// for e = 0.3 and 2.02 for e = 0.6 (2.0 without).
#[test]
fn with_the_onset_resolved_the_restitution_is_second_order_from_15_steps() {
    let c =
        Case { law: ContactLaw::HertzMindlin, wall: false, dashpot: Dashpot::SecondOrder, scheme: Scheme::LeapfrogDkd };
    let order = |e: f64, onset: Option<f64>| {
        let errs = [15.0, 240.0].map(|k| mean_error_onset(c, e, k, onset));
        let o = (errs[0] / errs[1]).abs().log2() / 4.0;
        eprintln!("e {e}, onset {onset:?}: errors {errs:?} at 15 and 240 steps, order {o:.3}");
        o
    };
    assert!(order(0.3, None) < 1.5);
    assert!(order(0.3, Some(3.0)) > 1.85);
    assert!(order(0.6, Some(3.0)) > 1.9);
    // Without the device the order is 2 asymptotically: error × steps² tends to a constant (measured
    // −0.16 at 15 steps, −0.89 at 240, −1.00 at 960; order 1.93 from 480 to 960).
    let steps = [15.0, 30.0, 60.0, 120.0, 240.0, 480.0, 960.0];
    let errs = steps.map(|k| mean_error_onset(c, 0.3, k, None));
    let scaled: Vec<f64> = errs.iter().zip(steps).map(|(e, k)| e * k * k).collect();
    eprintln!("e 0.3: errors {errs:?} at {steps:?} steps, error × steps² {scaled:?}");
    assert!((errs[5] / errs[6]).abs().log2() > 1.85, "{errs:?}");
}

const HOOKE: ContactLaw = ContactLaw::Hooke { kn: None, kt: None, characteristic_velocity: 1.0 };

/// Second order: below 0.5% at 15 steps per contact and falling as Δt² (observed order at least 1.75
/// from 60 to 240 steps per contact; 1.83 to 2.0 measured), for e = 0.3, 0.6, 0.9, Hertz–Mindlin between
/// two spheres and on a wall, Hooke between two spheres, with both leapfrogs.
#[test]
fn second_order_dashpots_give_the_restitution_to_second_order() {
    let cases = [
        (ContactLaw::HertzMindlin, false, Scheme::LeapfrogDkd),
        (ContactLaw::HertzMindlin, true, Scheme::LeapfrogDkd),
        (HOOKE, false, Scheme::LeapfrogDkd),
        (ContactLaw::HertzMindlin, false, Scheme::LeapfrogKdk),
    ];
    for (law, wall, scheme) in cases {
        let c = Case { law, wall, dashpot: Dashpot::SecondOrder, scheme };
        for e in [0.3, 0.6, 0.9] {
            let errs = [15.0, 60.0, 240.0].map(|k| mean_error(c, e, k));
            let order = (errs[1] / errs[2]).abs().log2() / 2.0;
            eprintln!("{law:?} wall {wall} {scheme} e {e}: errors {errs:?} (15, 60, 240 steps), order {order:.3}");
            assert!(errs[0].abs() < 5e-3, "{e}: {errs:?}");
            assert!(order > 1.75, "{e}: order {order}");
        }
    }
}

/// Lagged dashpots (the default, as LIGGGHTS): first order, −4% at 15 steps per contact for e = 0.3.
#[test]
fn lagged_dashpots_give_the_restitution_to_first_order() {
    let c = Case { law: ContactLaw::HertzMindlin, wall: false, dashpot: Dashpot::Lagged, scheme: Scheme::LeapfrogDkd };
    let errs = [15.0, 60.0, 240.0].map(|k| mean_error(c, 0.3, k));
    let order = (errs[1] / errs[2]).abs().log2() / 2.0;
    eprintln!("lagged e 0.3: errors {errs:?}, order {order:.3}");
    assert!(errs[0] < -0.03 && errs[0] > -0.05, "{errs:?}");
    assert!((order - 1.0).abs() < 0.2, "order {order}");
}

/// The numbers of `v` in scientific notation, for the printed measurements.
fn sci(v: &[f64]) -> String {
    v.iter().map(|x| format!("{x:.2e}")).collect::<Vec<_>>().join(", ")
}

/// `sable::verify::oblique_restitution`: an oblique impact on a wall (1 m/s normal, 0.3 m/s tangential,
/// μ = 0.5, restitution `e`).
fn oblique(per_contact: f64, phase: f64, dashpot: Dashpot, e: f64, limit_force: bool, tangential_damping: bool) -> f64 {
    let model = ContactModel { dashpot, limit_force, tangential_damping, ..Default::default() };
    sable::verify::oblique_restitution(per_contact, phase, model, e).unwrap()
}

/// The same, averaged over 8 positions of the contact's start within a step.
fn oblique_mean(per_contact: f64, dashpot: Dashpot, e: f64, limit_force: bool, tangential_damping: bool) -> f64 {
    let model = ContactModel { dashpot, limit_force, tangential_damping, ..Default::default() };
    sable::verify::oblique_mean_restitution(per_contact, model, e).unwrap()
}

/// The errors of the tangential restitution of the default model (attractive end, tangential dashpot)
/// against a run at 8000 steps per contact, at 15, 17, 30, 60, 120 and 240 steps per contact, for the impact on
/// a wall or between two spheres (`sable::verify::oblique_pair_restitution`).
fn default_model_errors(pair: bool, dashpot: Dashpot, e: f64) -> (f64, Vec<f64>) {
    let model = ContactModel { dashpot, ..Default::default() };
    sable::verify::oblique_errors(pair, model, e, &[15.0, 17.0, 30.0, 60.0, 120.0, 240.0]).unwrap()
}

/// With LIGGGHTS' defaults (the normal dashpot pulls at the end of the contact and friction acts under
/// that tension, μ|F_n|; the tangential dashpot acts while the contact sticks), the second-order dashpots
/// give the tangential restitution of an oblique impact to second order, on a wall and between two
/// spheres (measured, 30 → 240 steps per contact, e = 0.6: 2.40 wall, 2.05 pair; e = 0.9: 1.95, 1.99; for
/// e = 0.3 the restitution is about 0 and the error below 2e-5 of the incoming tangential velocity from 30
/// steps on); lagged dashpots converge at first order. What it takes (docs/GRANULAR.md, "Tangential
/// restitution"): the history's lever arms and a pair's normal at the held velocity's time, the history
/// restarted where the normal force changes sign, and the tangential dashpot over the part of the step
/// spent sticking.
#[test]
fn the_tangential_restitution_of_the_default_model_is_second_order() {
    for pair in [false, true] {
        for e in [0.3, 0.6, 0.9] {
            let (reference, errs) = default_model_errors(pair, Dashpot::SecondOrder, e);
            let order = (errs[2] / errs[5]).abs().log2() / 3.0;
            let at17 = errs[1] / reference;
            eprintln!(
                "second-order, pair {pair}, e {e}: e_t {reference:.5}, errors {}, relative at 17 steps \
                 {at17:.4}, order 30→240 {order:.2}",
                sci(&errs)
            );
            if e < 0.5 {
                assert!(reference.abs() < 0.02, "{reference}");
                assert!(errs[2..].iter().all(|x| x.abs() < 2e-5) && errs[0].abs() < 1e-3, "{errs:?}");
            } else {
                assert!(order > 1.9, "pair {pair} e {e}: {errs:?}");
                // Each halving of the step divides the error by more than 3.
                assert!(errs[2..].windows(2).all(|w| (w[0] / w[1]).abs() > 3.0), "pair {pair} e {e}: {errs:?}");
            }
        }
        let (_, errs) = default_model_errors(pair, Dashpot::Lagged, 0.6);
        let order = (errs[2] / errs[5]).abs().log2() / 3.0;
        eprintln!("lagged, pair {pair}, e 0.6: errors {}, order 30→240 {order:.2}", sci(&errs));
        assert!((order - 1.0).abs() < 0.15, "lagged pair {pair}: {errs:?}");
    }
}

/// Without an attractive normal force (`limit_force`) and without the tangential dashpot, the second-order
/// dashpots give the tangential restitution to second order (measured, 15→30→60→120 steps per contact:
/// e = 0.3: 2.32, 2.16, 2.09; e = 0.6: 2.13, 2.07, 2.04; e = 0.9: 2.04, 2.02, 2.01; asserted above 1.9), the
/// lagged ones to first order. With `limit_force` and the tangential dashpot the error is small but of no
/// clean order (the switch to sticking where the clamped normal force reaches zero is not located):
/// asserted below 1e-3 from 60 steps per contact.
#[test]
fn the_tangential_restitution_is_second_order_without_attraction_or_tangential_dashpot() {
    for e in [0.3, 0.6, 0.9] {
        for d in [Dashpot::Lagged, Dashpot::SecondOrder] {
            if e == 0.9 && d == Dashpot::Lagged {
                continue;
            }
            let reference = oblique(8000.0, 0.5, d, e, true, false);
            let errs = [15.0, 30.0, 60.0, 120.0].map(|k| oblique_mean(k, d, e, true, false) - reference);
            let orders: Vec<f64> = errs.windows(2).map(|w| (w[0] / w[1]).abs().log2()).collect();
            eprintln!("{d:?} e {e}: e_t {reference:.5}, errors {}, orders {orders:.2?}", sci(&errs));
            for o in orders {
                match d {
                    Dashpot::SecondOrder => assert!(o > 1.9, "e {e}: orders {errs:?}"),
                    Dashpot::Lagged => assert!((0.8..1.4).contains(&o), "e {e} lagged: {errs:?}"),
                }
            }
        }
        let reference = oblique(8000.0, 0.5, Dashpot::SecondOrder, e, true, true);
        let errs = [60.0, 120.0, 240.0].map(|k| oblique_mean(k, Dashpot::SecondOrder, e, true, true) - reference);
        eprintln!(
            "SecondOrder, limit_force and tangential dashpot, e {e}: errors {} at 60, 120, 240 steps",
            sci(&errs)
        );
        assert!(errs.iter().all(|x| x.abs() < 1e-3), "e {e}: {errs:?}");
    }
}

/// A plane moving at 1 m/s onto a sphere at rest: the same impact in the wall's frame, so the same
/// restitution, to 0.5% at 15 steps per contact (the reach includes the wall's speed: without it the
/// contacts starting in the second half of a step were missed, outside the 0.5%).
#[test]
fn a_moving_plane_hits_a_resting_sphere_with_the_second_order_restitution() {
    let (r, rho, young, v, e) = (0.005f64, 2500.0, 1e8, 1.0, 0.3);
    let mat = Material::new("m", young, 0.3, rho, e, 0.5);
    let m = sable::state::sphere_mass(rho, r);
    let e_star = young / (2.0 * (1.0 - 0.09));
    let delta = (15.0 * m * v * v / (16.0 * e_star * r.sqrt())).powf(0.4);
    let t_contact = 2.9432 * delta / v;
    let dt = t_contact / 15.0;
    let mut sum = 0.0;
    for k in 0..8 {
        let gap = v * dt * (3.0 + (k as f64 + 0.5) / 8.0);
        let mut p = Particles::new();
        p.push(ParticleInit { pos: DVec3::Z * (r + gap), mass: m, radius: r, ..Default::default() });
        let wall = Wall::plane(DVec3::ZERO, DVec3::Z, DVec3::Z * v, 0);
        let table = MaterialTable::new(vec![mat.clone()], &[]).unwrap();
        let model = ContactModel { dashpot: Dashpot::SecondOrder, ..Default::default() };
        let contacts = Contacts::new(model, table, vec![wall], 1e-3).unwrap();
        let mut sys = System::with_contacts(p, ForceField::default(), contacts).unwrap();
        let mut it = Integrator::new(Scheme::LeapfrogDkd, dt).unwrap();
        for _ in 0..(3.0 * t_contact / dt) as usize + 10 {
            it.step(&mut sys);
        }
        // Rebound relative to the wall, over the approach speed.
        sum += (sys.particles().vel[0].z - v) / v / e - 1.0;
    }
    let err = sum / 8.0;
    eprintln!("moving plane: restitution error {err:+.3e} at 15 steps per contact");
    assert!(err.abs() < 5e-3, "{err}");
}
