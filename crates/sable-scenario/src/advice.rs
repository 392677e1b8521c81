//! Time-step advice for granular scenarios.
//!
//! - Rayleigh time of the smallest particle: `T_R = π R √(ρ/G) / (0.1631 ν + 0.8766)`, `G = E / (2(1 + ν))`
//!   (Li, Xu & Thornton 2005): the time a Rayleigh wave takes to cross the particle.
//! - Hertz contact duration at the largest expected impact speed v:
//!   `T_H = 2.87 (m*² / (R* E*² v))^(1/5)`, for the smallest particle against an identical one and against
//!   each wall material, the shortest of these.
//! - Recommended `dt = min(0.2 T_R, T_H / 50)`: the usual 20%-of-Rayleigh stability rule, and about 50
//!   steps per contact for peak forces within 1% of Hertz theory.

use crate::Scenario;

/// The shortest time scale the scenario's body forces set (s) and the force's name, e.g. the period of its
/// stiffest spring; `None` when none sets one. Explicit force steps resolve it with about 20 steps per
/// period (a spring's step is unstable beyond period/π with the leapfrogs).
pub fn body_force_time_scale(s: &Scenario) -> Option<(f64, String)> {
    s.field
        .body
        .iter()
        .filter_map(|b| b.time_scale(&s.particles).map(|t| (t, b.name().to_string())))
        .min_by(|a, b| a.0.total_cmp(&b.0))
}

/// The lubrication film's shortest time scale, s: `m h_min / (6π μ R²)` for the particle that makes it
/// shortest (the film against a wall at the smallest gap; between two equal spheres it is twice that).
/// `None` without a film. The leapfrogs and yoshida4 treat the film implicitly and are stable at any step
/// against it; euler and trapezoid are explicit and blow up beyond about twice it.
pub fn film_time_scale(s: &Scenario) -> Option<f64> {
    let lub = s.field.lubrication.as_ref()?;
    let mu = s.field.fluid.as_ref()?.viscosity;
    let p = &s.particles;
    (0..p.len())
        .map(|i| p.mass[i] * lub.min_gap / (6.0 * std::f64::consts::PI * mu * p.radius[i] * p.radius[i]))
        .min_by(f64::total_cmp)
}

/// The advice for one scenario.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TimeStepAdvice {
    /// Rayleigh time of the smallest particle, s.
    pub rayleigh_time: f64,
    /// Largest expected impact speed, m/s.
    pub impact_speed: f64,
    /// Hertz contact duration at that speed, s (infinite when nothing moves).
    pub hertz_time: f64,
    /// Recommended time step, s.
    pub recommended_dt: f64,
    /// The largest overlap of a head-on Hertz impact of two of the smallest particles at the impact speed,
    /// over their radius: δ_max/R = (15 m* v² / (16 E* √R*))^(2/5) / R (elastic; damping makes it a little
    /// smaller). Near or above `max_overlap`, the contacts are too soft for the motion.
    pub impact_overlap: f64,
}

/// Advice for a granular scenario (`None` without contacts or particles).
///
/// The impact speed is `simulation.impact_speed` when given, otherwise the larger of twice the fastest
/// initial speed (a head-on pair) and the free-fall speed √(2 g H) over the height H of the particle cloud.
pub fn advise(s: &Scenario) -> Option<TimeStepAdvice> {
    let g = s.granular.as_ref()?;
    let p = &s.particles;
    // The particles of the run: those at the start, and for each [[insert]] its smallest particle (at the
    // top of its region, with its velocity), as (radius, mass, material).
    let mut smallest: Vec<(f64, f64, u32)> = (0..p.len()).map(|i| (p.radius[i], p.mass[i], p.material[i])).collect();
    let (mut v0, mut lo, mut hi) = (0.0f64, f64::INFINITY, f64::NEG_INFINITY);
    for i in 0..p.len() {
        (v0, lo, hi) = (v0.max(p.vel[i].length()), lo.min(p.pos[i].z), hi.max(p.pos[i].z));
    }
    for ins in &s.sources {
        let r = ins.sizes.min;
        smallest.push((r, sable::state::sphere_mass(ins.density, r), ins.material));
        v0 = v0.max(ins.velocity.length());
        let (a, b) = ins.region.bounds();
        // Poured from the top of the region down to the domain's floor (or the region's bottom).
        let floor = s.domain.map(|(d, _)| d.z).filter(|z| z.is_finite()).unwrap_or(a.z);
        (lo, hi) = (lo.min(floor), hi.max(b.z));
    }
    let &(r, m, material) = smallest.iter().min_by(|a, b| a.0.total_cmp(&b.0))?;
    let mats = g.materials.materials();
    let mat = &mats[material as usize];
    let density = m / (4.0 / 3.0 * std::f64::consts::PI * r.powi(3));
    let shear = mat.young / (2.0 * (1.0 + mat.poisson));
    let rayleigh_time = std::f64::consts::PI * r * (density / shear).sqrt() / (0.1631 * mat.poisson + 0.8766);
    let impact_speed = s.impact_speed.unwrap_or_else(|| {
        let fall = (2.0 * s.field.gravity.length() * (hi - lo).max(0.0)).sqrt();
        (2.0 * v0).max(fall)
    });
    let hertz = |m_eff: f64, r_eff: f64, e_star: f64| {
        2.87 * (m_eff * m_eff / (r_eff * e_star * e_star * impact_speed)).powf(0.2)
    };
    let own = g.materials.pair(material, material);
    let mut hertz_time = hertz(0.5 * m, 0.5 * r, own.e_star);
    for w in &g.walls {
        hertz_time = hertz_time.min(hertz(m, r, g.materials.pair(material, w.material()).e_star));
    }
    if impact_speed == 0.0 {
        hertz_time = f64::INFINITY;
    }
    let (m_eff, r_eff) = (0.5 * m, 0.5 * r);
    let delta = (15.0 * m_eff * impact_speed * impact_speed / (16.0 * own.e_star * r_eff.sqrt())).powf(0.4);
    Some(TimeStepAdvice {
        rayleigh_time,
        impact_speed,
        hertz_time,
        recommended_dt: (0.2 * rayleigh_time).min(hertz_time / 50.0),
        impact_overlap: delta / r,
    })
}

/// What a head-on impact of two of the scenario's smallest particles gives at its time step.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RestitutionCheck {
    /// The input coefficient of restitution of their material.
    pub input: f64,
    /// Steps per Hertz contact duration at the impact speed.
    pub steps_per_contact: f64,
    /// The measured restitution with the scenario's scheme and dashpot.
    pub measured: f64,
    /// The measured restitution with leapfrog-dkd and second-order dashpots, for comparison.
    pub best: f64,
}

/// Runs two of the smallest particles head-on at the advice's impact speed with the scenario's contact
/// model, scheme and time step (and with leapfrog-dkd and second-order dashpots), averaged over four
/// positions of the contact's start within a step; `None` without contacts, without an impact speed, when
/// the step does not resolve the contact at all (fewer than 3 steps per contact) or resolves it so finely
/// (more than 2000) that every scheme is right to a fraction of a percent.
pub fn restitution_check(s: &Scenario) -> Option<RestitutionCheck> {
    use sable::contact::Dashpot;
    let g = s.granular.as_ref()?;
    let adv = advise(s)?;
    let p = &s.particles;
    let i = (0..p.len()).min_by(|&a, &b| p.radius[a].total_cmp(&p.radius[b]))?;
    let (r, m, mat) = (p.radius[i], p.mass[i], p.material[i]);
    let pair = g.materials.pair(mat, mat);
    let v = adv.impact_speed;
    if v.is_nan() || v <= 0.0 || !adv.hertz_time.is_finite() {
        return None;
    }
    let steps = adv.hertz_time / s.dt;
    // Beyond 2000 steps per contact every scheme is within a fraction of a percent: not worth the run.
    if !(3.0..=2000.0).contains(&steps) {
        return None;
    }
    let head_on = |dashpot| sable::verify::HeadOn {
        model: sable::contact::ContactModel { dashpot, ..g.model },
        materials: g.materials.clone(),
        material: mat,
        radius: r,
        mass: m,
        speed: v,
        wall: false,
    };
    Some(RestitutionCheck {
        input: pair.restitution,
        steps_per_contact: steps,
        measured: head_on(g.model.dashpot).mean_restitution(s.scheme, s.dt, 4)?,
        best: head_on(Dashpot::SecondOrder).mean_restitution(sable::Scheme::LeapfrogDkd, s.dt, 4)?,
    })
}
