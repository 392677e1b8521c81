//! Film drainage: a sphere pushed towards a wall by a constant force through a viscous liquid, slowed by
//! the lubrication film (see [`crate::field::lubrication`]) and Stokes drag.
//!
//! With inertia negligible (the film's time scale m h / (6π μ R²) is nanoseconds), the force balances the
//! drag and the film: `F = 6π μ R (1 + R/h) (−ḣ)`, so the gap solves exactly
//! `h + R ln h = h0 + R ln h0 − F t / (6π μ R)`; for h ≪ R it is the lubrication law
//! `h(t) = h0 exp(−F t / (6π μ R²))` (Reynolds), which this exercise follows over three decades of h.

use glam::DVec3;
use serde::Serialize;

use super::{Outcome, PlotColumns, Trajectory, step_count};
use crate::contact::ContactModel;
use crate::error::ParamError;
use crate::field::lubrication::Lubrication;
use crate::granular::Contacts;
use crate::material::{Material, MaterialTable};
use crate::wall::Wall;
use crate::{Fluid, ForceField, Integrator, ParticleInit, Particles, Scheme, System};

/// Parameters of the film-drainage exercise.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FilmDrainage {
    /// Sphere radius R, m.
    pub radius: f64,
    /// Sphere density, kg/m³.
    pub density: f64,
    /// Liquid viscosity μ, Pa·s.
    pub viscosity: f64,
    /// The constant force pushing the sphere towards the wall, N.
    pub force: f64,
    /// Initial gap h0, m.
    pub gap: f64,
    /// Smallest gap of the film force (roughness), m.
    pub min_gap: f64,
    /// Time step, s.
    pub dt: f64,
    /// End time, s.
    pub t_end: f64,
}

impl Default for FilmDrainage {
    /// A 1 mm sphere pushed with 0.1 mN through a liquid of 1 Pa·s from a 1 µm gap, for the time the
    /// lubrication law takes to close it to 1 nm (three decades); a step of 1 ms, 4e6 times the film's
    /// time scale at the smallest gap.
    fn default() -> Self {
        let d = FilmDrainage {
            radius: 1e-3,
            density: 1000.0,
            viscosity: 1.0,
            force: 1e-4,
            gap: 1e-6,
            min_gap: 1e-11,
            dt: 1e-3,
            t_end: 0.0,
        };
        FilmDrainage { t_end: d.law_time(), ..d }
    }
}

/// Result of one film-drainage run.
#[derive(Debug, Clone, Serialize)]
pub struct FilmDrainageResult {
    /// Scheme used.
    pub scheme: Scheme,
    /// Final gap, m.
    pub h: f64,
    /// Exact final gap (the quasi-static solution with film and Stokes drag), m.
    pub h_exact: f64,
    /// Largest |h − h_exact| / h_exact over the run.
    pub max_relative_error: f64,
    /// False when the state became non-finite or the gap closed (h ≤ 0) or grew past 10 h0.
    pub stable: bool,
}

const COLUMNS: &[&str] = &["t_s", "gap_m", "gap_exact_m", "relative_error", "gap_lubrication_law_m"];

impl FilmDrainage {
    /// The time the lubrication law h0 exp(−F t/(6π μ R²)) takes to close the gap by 1000, s.
    pub fn law_time(&self) -> f64 {
        1000f64.ln() * 6.0 * std::f64::consts::PI * self.viscosity * self.radius * self.radius / self.force
    }

    /// The exact quasi-static gap at time `t` (s), m: the root of h + R ln h = h0 + R ln h0 − F t/(6π μ R).
    pub fn exact_gap(&self, t: f64) -> f64 {
        let r = self.radius;
        let c = self.gap + r * self.gap.ln() - self.force * t / (6.0 * std::f64::consts::PI * self.viscosity * r);
        // Newton on g(h) = h + R ln h − c from the lubrication law's value (g is increasing and concave in ln h).
        let mut ln_h = (c - self.gap) / r;
        for _ in 0..60 {
            let h = ln_h.exp();
            let step = (h + r * ln_h - c) / (h + r);
            ln_h -= step;
            if step.abs() < 1e-15 {
                break;
            }
        }
        ln_h.exp()
    }

    /// Checks every parameter; returns the number of steps.
    pub fn validate(&self) -> Result<u64, ParamError> {
        ParamError::check_positive("radius", self.radius)?;
        ParamError::check_positive("density", self.density)?;
        ParamError::check_positive("viscosity", self.viscosity)?;
        ParamError::check_positive("force", self.force)?;
        ParamError::check_positive("gap", self.gap)?;
        ParamError::check_positive("min-gap", self.min_gap)?;
        if self.min_gap >= self.gap {
            return Err(ParamError::new("min-gap", format!("{:e} m", self.min_gap), "below the initial gap"));
        }
        step_count(self.dt, self.t_end)
    }

    /// Runs the exercise with `scheme`.
    pub fn run(&self, scheme: Scheme) -> Result<Outcome<FilmDrainageResult>, ParamError> {
        let steps = self.validate()?;
        let (r, mu) = (self.radius, self.viscosity);
        let mass = crate::state::sphere_mass(self.density, r);
        // Released at the quasi-static speed of its gap, so that no transient is left to decay.
        let v0 = -self.force / (6.0 * std::f64::consts::PI * mu * r * (1.0 + r / self.gap));
        let mut p = Particles::new();
        p.push(ParticleInit {
            pos: DVec3::Z * (r + self.gap),
            vel: DVec3::Z * v0,
            mass,
            radius: r,
            ..Default::default()
        });
        // The force as a weight (no buoyancy: the liquid's density only enters the film through μ).
        let fluid = Fluid { density: 0.0, viscosity: mu, velocity: DVec3::ZERO, added_mass: false };
        let field = ForceField {
            gravity: DVec3::Z * (-self.force / mass),
            fluid: Some(fluid),
            lubrication: Some(Lubrication { cutoff: 100.0 * self.gap, min_gap: self.min_gap }),
            ..Default::default()
        };
        let table = MaterialTable::new(vec![Material::new("sphere", 1e9, 0.3, self.density, 0.5, 0.3)], &[])?;
        let wall = Wall::plane(DVec3::ZERO, DVec3::Z, DVec3::ZERO, 0);
        let contacts = Contacts::new(ContactModel::default(), table, vec![wall], 0.1 * r)?;
        let mut sys = System::with_contacts(p, field, contacts)?;
        let mut integrator = Integrator::new(scheme, self.dt)?;
        let plot = PlotColumns { path: (0, 1), exact_path: (0, 2), error: 3 };
        let mut traj = Trajectory::new(COLUMNS, plot, steps as usize + 1);
        let rate = self.force / (6.0 * std::f64::consts::PI * mu * r * r);
        let (mut max_err, mut stable, mut last) = (0.0f64, true, (self.gap, self.gap));
        for step in 0..=steps {
            if step > 0 {
                integrator.step(&mut sys);
            }
            let t = sys.time;
            let h = sys.particles().pos[0].z - r;
            let exact = self.exact_gap(t);
            let err = (h - exact).abs() / exact;
            traj.push(&[t, h, exact, err, self.gap * (-rate * t).exp()]);
            last = (h, exact);
            if !(h.is_finite() && h > 0.0 && h < 10.0 * self.gap) {
                stable = false;
                max_err = f64::INFINITY;
                break;
            }
            max_err = max_err.max(err);
        }
        let result = FilmDrainageResult { scheme, h: last.0, h_exact: last.1, max_relative_error: max_err, stable };
        Ok(Outcome { result, trajectory: traj, warnings: Vec::new() })
    }
}
