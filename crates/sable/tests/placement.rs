//! Particles added between steps are checked as a scenario's (`Simulation::add_particles_checked`, what
//! Python's `add_particles` calls): a particle 10 m outside the domain, one on top of another, one 40%
//! into the floor were accepted before.

use glam::DVec3;
use sable::contact::{ContactLaw, ContactModel, Wall};
use sable::granular::Contacts;
use sable::material::{Material, MaterialTable};
use sable::placement::START_OVERLAP;
use sable::state::sphere_mass;
use sable::{ForceField, Integrator, ParticleInit, Particles, Scheme, Simulation, System};

fn bead(x: f64, y: f64, z: f64) -> ParticleInit {
    let r = 1e-3;
    ParticleInit { pos: DVec3::new(x, y, z), mass: sphere_mass(2500.0, r), radius: r, ..Default::default() }
}

/// One bead resting on a floor, in a 1 cm × 1 cm × 2 cm domain.
fn resting() -> Simulation {
    let mut p = Particles::new();
    p.push(bead(0.005, 0.005, 1e-3));
    let table = MaterialTable::new(vec![Material::new("m", 5e6, 0.45, 2500.0, 0.3, 0.5)], &[]).unwrap();
    let walls = vec![Wall::plane(DVec3::ZERO, DVec3::Z, DVec3::ZERO, 0)];
    let model = ContactModel { law: ContactLaw::HertzMindlin, ..Default::default() };
    let contacts = Contacts::new(model, table, walls, 2e-4).unwrap();
    let sys = System::with_contacts(p, ForceField::default(), contacts).unwrap();
    let domain = Some((DVec3::ZERO, DVec3::new(0.01, 0.01, 0.02)));
    Simulation::new(sys, Integrator::new(Scheme::LeapfrogDkd, 1e-6).unwrap().with_domain(domain))
}

#[test]
fn added_particles_must_fit_as_a_scenario_s_do() {
    let mut sim = resting();
    for (bad, why) in [
        (bead(10.0, 0.005, 0.005), "inside the domain"),
        (bead(0.0055, 0.005, 1e-3), "overlapping particle 0"),
        (bead(0.008, 0.005, 0.6e-3), "overlapping wall 0 by 40.0%"),
    ] {
        let e = sim.add_particles_checked(&[bad], START_OVERLAP).unwrap_err().to_string();
        assert!(e.contains(why), "{e}");
        assert_eq!(sim.system.particles().len(), 1, "nothing added");
    }
    // Two new ones on top of each other.
    let e = sim.add_particles_checked(&[bead(0.002, 0.002, 0.01), bead(0.002, 0.002, 0.0101)], START_OVERLAP);
    assert!(e.unwrap_err().to_string().contains("overlapping new particle"));
    // Clear of everything, or resting on the floor within 1%: added.
    let ids = sim.add_particles_checked(&[bead(0.002, 0.002, 0.01), bead(0.008, 0.008, 0.995e-3)], START_OVERLAP);
    assert_eq!(ids.unwrap().len(), 2);
    // Any overlap with the allowance lifted, as `allow_overlap` does.
    assert!(sim.add_particles_checked(&[bead(0.0055, 0.005, 1e-3)], f64::INFINITY).is_ok());
    assert_eq!(sim.system.particles().len(), 4);
}
