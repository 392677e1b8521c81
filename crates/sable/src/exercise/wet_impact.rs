//! A wet impact: a sphere thrown at a wall through a viscous liquid, slowed by the lubrication film (see
//! [`crate::field::lubrication`]) on its way in and on its way out, with a Hertz contact with dashpot in
//! between. Its rebound measures the wet coefficient of restitution against the Stokes number
//! `St = m v / (6π μ R²)` (= ρ v D / (9 μ), the definition of Gondret et al. 2002 and Joseph et al. 2001).
//!
//! **Estimate** (the film alone, no Stokes drag, instantaneous contact): crossing the film from the cutoff
//! gap h_c to the roughness h_min costs the sphere `Δv = (6π μ R²/m) ln(h_c/h_min) = v ln(h_c/h_min)/St`
//! each way, so `e_wet/e_dry = 1 − (1 + 1/e_dry) ln(h_c/h_min)/St`, linear in 1/St, and there is no rebound
//! below `St_c ≈ (1 + 1/e_dry) ln(h_c/h_min)`. Stokes drag and the finite contact add to the loss.
//! Gondret et al. and Joseph et al. measured no rebound below St ≈ 10 and e_wet/e_dry rising towards 1
//! above.

use std::f64::consts::PI;

use glam::DVec3;
use serde::Serialize;

use super::{Outcome, PlotColumns, Trajectory};
use crate::contact::ContactModel;
use crate::error::ParamError;
use crate::field::lubrication::Lubrication;
use crate::granular::Contacts;
use crate::material::{Material, MaterialTable};
use crate::wall::Wall;
use crate::{Fluid, ForceField, Integrator, ParticleInit, Particles, Scheme, System};

/// Most steps of one impact (the run stops when the sphere leaves the film or comes to rest).
const MAX_IMPACT_STEPS: u64 = 5_000_000;

/// Parameters of the wet-impact exercise.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct WetImpact {
    /// Sphere radius R, m.
    pub radius: f64,
    /// Sphere density, kg/m³.
    pub density: f64,
    /// Young's modulus of sphere and wall, Pa.
    pub young: f64,
    /// Poisson's ratio of sphere and wall.
    pub poisson: f64,
    /// Dry coefficient of restitution of the contact.
    pub restitution: f64,
    /// Liquid viscosity μ, Pa·s.
    pub viscosity: f64,
    /// Film cutoff gap h_c over R (the film acts below h_c; the sphere starts there).
    pub cutoff: f64,
    /// Film roughness h_min over R.
    pub min_gap: f64,
    /// Stokes number of the impact, m v / (6π μ R²).
    pub stokes: f64,
    /// Time step, s; 0 for the automatic one: 50 steps per Hertz contact at the impact speed and at
    /// least 2000 steps across the film.
    pub dt: f64,
}

impl Default for WetImpact {
    /// A steel sphere (R = 1 mm, E = 200 GPa, ν = 0.3, e_dry = 0.9) through a liquid of 1 mPa·s, the film
    /// below h_c = R/10 with roughness h_min = 1e-4 R, at St = 50.
    fn default() -> Self {
        WetImpact {
            radius: 1e-3,
            density: 7800.0,
            young: 2e11,
            poisson: 0.3,
            restitution: 0.9,
            viscosity: 1e-3,
            cutoff: 0.1,
            min_gap: 1e-4,
            stokes: 50.0,
            dt: 0.0,
        }
    }
}

/// Result of one wet impact.
#[derive(Debug, Clone, Serialize)]
pub struct WetImpactResult {
    /// Scheme used.
    pub scheme: Scheme,
    /// Stokes number of the impact.
    pub stokes: f64,
    /// Time step used, s.
    pub dt: f64,
    /// Wet coefficient of restitution: the rebound speed when the sphere leaves the film over the impact
    /// speed (0 when it comes to rest in the film).
    pub restitution_wet: f64,
    /// `restitution_wet` over the dry coefficient of restitution.
    pub ratio: f64,
    /// The film-only estimate of the ratio, `max(0, 1 − (1 + 1/e_dry) ln(h_c/h_min)/St)`.
    pub ratio_estimate: f64,
    /// False when the state became non-finite or the sphere neither left the film nor came to rest.
    pub stable: bool,
}

const COLUMNS: &[&str] = &["t_s", "gap_m", "velocity_m_s", "estimate_m_s", "gap_over_radius"];

impl WetImpact {
    /// Checks every parameter.
    pub fn validate(&self) -> Result<(), ParamError> {
        ParamError::check_positive("radius", self.radius)?;
        ParamError::check_positive("density", self.density)?;
        ParamError::check_positive("young", self.young)?;
        ParamError::check_positive("viscosity", self.viscosity)?;
        ParamError::check_positive("stokes", self.stokes)?;
        ParamError::check_positive("cutoff", self.cutoff)?;
        ParamError::check_positive("min-gap", self.min_gap)?;
        ParamError::check_non_negative("dt", self.dt)?;
        if !(self.restitution > 0.0 && self.restitution <= 1.0) {
            return Err(ParamError::new("restitution", format!("{}", self.restitution), "in (0, 1]"));
        }
        if !(self.poisson > -1.0 && self.poisson < 0.5) {
            return Err(ParamError::new("poisson", format!("{}", self.poisson), "in (−1, 0.5)"));
        }
        if self.min_gap >= self.cutoff {
            return Err(ParamError::new(
                "min-gap",
                format!("{}", self.min_gap),
                format!("below the cutoff {} (both relative to the radius)", self.cutoff),
            ));
        }
        // The Stokes number sets the impact speed: beyond the material's elastic wave speed √(E/ρ) the
        // contact is no Hertz contact (and the automatic step underflows: 1e300 gave "dt 0").
        let (v, c) = (self.impact_speed(), (self.young / self.density).sqrt());
        if v.is_nan() || v >= c {
            return Err(ParamError::new(
                "stokes",
                format!("{:e}", self.stokes),
                format!(
                    "an impact slower than the elastic wave speed √(E/ρ) = {c:e} m/s (this Stokes number m v/(6πμR²) \
                     means {v:e} m/s)"
                ),
            ));
        }
        let dt = self.step();
        if !(dt.is_normal() && dt > 0.0) {
            return Err(ParamError::new("dt", format!("{dt:e} s"), "a positive, normal time step"));
        }
        Ok(())
    }

    /// The sphere's mass, kg.
    fn mass(&self) -> f64 {
        crate::state::sphere_mass(self.density, self.radius)
    }

    /// The impact speed of the Stokes number, m/s.
    pub fn impact_speed(&self) -> f64 {
        self.stokes * 6.0 * PI * self.viscosity * self.radius * self.radius / self.mass()
    }

    /// The film-only estimate of e_wet / e_dry (see the module documentation).
    pub fn ratio_estimate(&self) -> f64 {
        let e = self.restitution;
        (1.0 - (1.0 + 1.0 / e) * (self.cutoff / self.min_gap).ln() / self.stokes).max(0.0)
    }

    /// The time step: `dt`, or the automatic one.
    pub fn step(&self) -> f64 {
        if self.dt > 0.0 {
            return self.dt;
        }
        let (m, r, v) = (self.mass(), self.radius, self.impact_speed());
        // The Hertz contact duration 2.87 (m²/(R E*² v))^(1/5), with E* = E/(1 − ν²) (a rigid wall: shorter
        // than against the wall of the same material, so on the safe side).
        let e_star = self.young / (1.0 - self.poisson * self.poisson);
        let t_contact = 2.87 * (m * m / (r * e_star * e_star * v)).powf(0.2);
        (t_contact / 50.0).min(self.cutoff * r / v / 2000.0)
    }

    /// Runs one impact with `scheme`.
    pub fn run(&self, scheme: Scheme) -> Result<Outcome<WetImpactResult>, ParamError> {
        self.validate()?;
        let (r, m) = (self.radius, self.mass());
        let v0 = self.impact_speed();
        let h_c = self.cutoff * r;
        let mut p = Particles::new();
        p.push(ParticleInit {
            pos: DVec3::Z * (r + h_c),
            vel: DVec3::Z * -v0,
            mass: m,
            radius: r,
            ..Default::default()
        });
        let fluid = Fluid { density: 0.0, viscosity: self.viscosity, velocity: DVec3::ZERO, added_mass: false };
        let field = ForceField {
            fluid: Some(fluid),
            lubrication: Some(Lubrication { cutoff: h_c, min_gap: self.min_gap * r }),
            ..Default::default()
        };
        let material = Material::new("sphere", self.young, self.poisson, self.density, self.restitution, 0.3);
        let table = MaterialTable::new(vec![material], &[])?;
        let wall = Wall::plane(DVec3::ZERO, DVec3::Z, DVec3::ZERO, 0);
        let contacts = Contacts::new(ContactModel::default(), table, vec![wall], 0.2 * r)?;
        let mut sys = System::with_contacts(p, field, contacts)?;
        let dt = self.step();
        let mut it = Integrator::new(scheme, dt)?;
        let plot = PlotColumns { path: (0, 2), exact_path: (0, 3), error: 4 };
        let mut traj = Trajectory::new(COLUMNS, plot, 2048);
        let every = 1000;
        let (mut e_wet, mut stable) = (0.0, false);
        let row = |s: &System| {
            let x = s.particles().pos[0].z - r;
            [s.time, x, s.particles().vel[0].z, -v0, x / r]
        };
        traj.push(&row(&sys));
        for step in 1..=MAX_IMPACT_STEPS {
            it.step(&mut sys);
            let (gap, v) = (sys.particles().pos[0].z - r, sys.particles().vel[0]);
            if step % every == 0 {
                traj.push(&row(&sys));
            }
            if !(gap.is_finite() && v.is_finite()) {
                break;
            }
            // Out of the film going away, or at rest in it.
            if gap > h_c {
                (e_wet, stable) = (v.z / v0, true);
                break;
            }
            if v.length() < 1e-6 * v0 {
                stable = true;
                break;
            }
        }
        traj.push(&row(&sys));
        let result = WetImpactResult {
            scheme,
            stokes: self.stokes,
            dt,
            restitution_wet: e_wet,
            ratio: e_wet / self.restitution,
            ratio_estimate: self.ratio_estimate(),
            stable,
        };
        Ok(Outcome { result, trajectory: traj, warnings: Vec::new() })
    }

    /// The critical Stokes number below which the sphere does not rebound, by bisection between `lo`
    /// (no rebound) and `hi` (rebound) to a relative width `tol`, with `scheme`. None when the bracket does
    /// not hold.
    pub fn critical_stokes(&self, scheme: Scheme, lo: f64, hi: f64, tol: f64) -> Result<Option<f64>, ParamError> {
        let rebounds = |st: f64| -> Result<bool, ParamError> {
            Ok(WetImpact { stokes: st, ..*self }.run(scheme)?.result.restitution_wet > 0.0)
        };
        if rebounds(lo)? || !rebounds(hi)? {
            return Ok(None);
        }
        let (mut lo, mut hi) = (lo, hi);
        while hi - lo > tol * hi {
            let mid = 0.5 * (lo + hi);
            if rebounds(mid)? { hi = mid } else { lo = mid }
        }
        Ok(Some(0.5 * (lo + hi)))
    }
}
