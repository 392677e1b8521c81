//! The elastic three-sphere swimmer (Najafi & Golestanian 2004): three equal spheres in a line, joined by
//! two stiff springs whose rest lengths oscillate, `L_k(t) = L + u sin(2π f t + φ_k)`, in a viscous fluid
//! with hydrodynamic interactions. A non-reciprocal stroke (φ1 ≠ φ2) makes it swim; without hydrodynamic
//! interactions it cannot (the scallop theorem: every sphere then feels only its own drag, and the internal
//! forces sum to zero).
//!
//! **Reference** (Golestanian & Ajdari, Phys. Rev. E 77, 036308, 2008, for prescribed arm lengths, equal
//! spheres of radius a and mean arms L, to leading order in a/L and u/L): the mean swimming velocity is
//! `V0 = (7/24) a u1 u2 ω sin(φ1 − φ2) / L²` (here u1 = u2 = u, ω = 2π f), away from the sphere at the end of
//! the leading arm (towards the end of the lagging one: along +x here, where arm 1, spheres 0–1, leads). The springs are stiff enough that the arms follow their rest lengths (relaxation time
//! 6πμa/(2k) ≪ 1/ω), and the spheres light enough that their inertia is negligible (m/(6πμa) ≪ 1/ω): then
//! sable's inertial, elastic swimmer is the prescribed-stroke swimmer up to corrections of relative order
//! a/L, (u/L)² and ω times those times.

use std::f64::consts::PI;
use std::sync::Arc;

use glam::DVec3;
use serde::Serialize;

use super::{Outcome, PlotColumns, Trajectory, step_count};
use crate::error::ParamError;
use crate::field::spring::{Bond, Springs};
use crate::{Fluid, ForceField, Integrator, ParticleInit, Particles, Scheme, System};

/// Parameters of the swimmer exercise.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Swimmer {
    /// Sphere radius a, m.
    pub radius: f64,
    /// Mean arm length L, m.
    pub arm: f64,
    /// Amplitude u of each arm's oscillation, m.
    pub amplitude: f64,
    /// Stroke frequency f, Hz.
    pub frequency: f64,
    /// Phase difference φ1 − φ2 of the two arms, rad.
    pub phase: f64,
    /// Fluid viscosity μ, Pa·s.
    pub viscosity: f64,
    /// Sphere and fluid density (neutrally buoyant), kg/m³.
    pub density: f64,
    /// Spring stiffness k, N/m.
    pub stiffness: f64,
    /// Hydrodynamic interactions (off: the scallop theorem's case).
    pub hydrodynamics: bool,
    /// Time step, s.
    pub dt: f64,
    /// End time, s (a whole number of strokes is measured: see [`SwimmerResult::velocity`]).
    pub t_end: f64,
}

impl Default for Swimmer {
    /// 10 µm spheres, arms of 0.5 mm oscillating by 25 µm (u/L = 0.05, a/L = 0.02) at 10 Hz, a quarter
    /// period apart, in water; k = 0.01 N/m (the arms follow to 6e-4 rad of lag).
    fn default() -> Self {
        Swimmer {
            radius: 1e-5,
            arm: 5e-4,
            amplitude: 2.5e-5,
            frequency: 10.0,
            phase: PI / 2.0,
            viscosity: 1e-3,
            density: 1000.0,
            stiffness: 1e-2,
            hydrodynamics: true,
            dt: 2e-6,
            t_end: 1.0,
        }
    }
}

/// Result of one swimmer run.
#[derive(Debug, Clone, Serialize)]
pub struct SwimmerResult {
    /// Scheme used.
    pub scheme: Scheme,
    /// Mean swimming velocity along the swimmer's axis, m/s: the centroid's displacement over the whole
    /// strokes of the second half of the run, divided by their duration.
    pub velocity: f64,
    /// The leading-order theory's value, (7/24) a u² ω sin(φ1 − φ2) / L² (0 without hydrodynamics), m/s.
    pub velocity_reference: f64,
    /// False when the state became non-finite or an arm more than doubled.
    pub stable: bool,
}

const COLUMNS: &[&str] = &["t_s", "centroid_x_m", "reference_x_m", "deviation_m", "arm1_m", "arm2_m"];

impl Swimmer {
    /// The leading-order mean velocity (Golestanian & Ajdari 2008), m/s.
    pub fn reference_velocity(&self) -> f64 {
        if !self.hydrodynamics {
            return 0.0;
        }
        let omega = 2.0 * PI * self.frequency;
        7.0 / 24.0 * self.radius * self.amplitude * self.amplitude * omega * self.phase.sin() / (self.arm * self.arm)
    }

    /// Checks every parameter; returns the number of steps.
    pub fn validate(&self) -> Result<u64, ParamError> {
        ParamError::check_positive("radius", self.radius)?;
        ParamError::check_positive("arm", self.arm)?;
        ParamError::check_non_negative("amplitude", self.amplitude)?;
        ParamError::check_positive("frequency", self.frequency)?;
        ParamError::check_finite("phase", self.phase)?;
        ParamError::check_positive("viscosity", self.viscosity)?;
        ParamError::check_positive("density", self.density)?;
        ParamError::check_positive("stiffness", self.stiffness)?;
        if self.arm <= 2.0 * self.radius + 2.0 * self.amplitude {
            return Err(ParamError::new(
                "arm",
                format!("{:e} m", self.arm),
                format!(
                    "more than 2 (radius + amplitude) = {:e} m (the spheres would touch)",
                    2.0 * (self.radius + self.amplitude)
                ),
            ));
        }
        let steps = step_count(self.dt, self.t_end)?;
        // A stroke the step cannot follow gives no motion, not a result (1e300 Hz reported "stable, 0 m/s").
        if self.dt > 1.0 / (20.0 * self.frequency) {
            return Err(ParamError::new(
                "frequency",
                format!("{:e} Hz", self.frequency),
                format!(
                    "a stroke the step follows: at least 20 steps per period, so at most {:e} Hz for dt = {:e} s \
                     (lower the frequency or the step)",
                    1.0 / (20.0 * self.dt),
                    self.dt
                ),
            ));
        }
        Ok(steps)
    }

    /// Runs the exercise with `scheme`.
    pub fn run(&self, scheme: Scheme) -> Result<Outcome<SwimmerResult>, ParamError> {
        let steps = self.validate()?;
        let mass = crate::state::sphere_mass(self.density, self.radius);
        let mut p = Particles::new();
        for k in -1..=1 {
            p.push(ParticleInit {
                pos: DVec3::X * (k as f64 * self.arm),
                mass,
                radius: self.radius,
                ..Default::default()
            });
        }
        // Arm 1 (spheres 0–1) leads arm 2 (spheres 1–2) by the phase.
        let arm = |i, j, phase| Bond {
            i,
            j,
            stiffness: self.stiffness,
            damping: 0.0,
            rest_length: self.arm,
            amplitude: self.amplitude,
            frequency: self.frequency,
            phase,
        };
        let springs = Springs { bonds: vec![arm(0, 1, self.phase), arm(1, 2, 0.0)] };
        let fluid =
            Fluid { density: self.density, viscosity: self.viscosity, velocity: DVec3::ZERO, added_mass: false };
        let field = ForceField {
            fluid: Some(fluid),
            body: vec![Arc::new(springs)],
            hydrodynamic_interactions: self.hydrodynamics,
            ..Default::default()
        };
        let mut sys = System::new(p, field)?;
        let mut integrator = Integrator::new(scheme, self.dt)?;
        let v_ref = self.reference_velocity();
        let period = 1.0 / self.frequency;
        let plot = PlotColumns { path: (0, 1), exact_path: (0, 2), error: 3 };
        // One row per 1% of a stroke at most.
        let every = ((0.01 * period / self.dt) as u64).max(1);
        let mut traj = Trajectory::new(COLUMNS, plot, (steps / every) as usize + 2);
        let centroid = |s: &System| s.particles().pos.iter().map(|x| x.x).sum::<f64>() / 3.0;
        let x0 = centroid(&sys);
        // Whole strokes in the second half of the run: from the first stroke boundary past t_end/2 to the
        // last one before t_end.
        let total = steps as f64 * self.dt;
        let strokes = (total / period).floor();
        let (first, last) = (((strokes / 2.0).ceil() * period), strokes * period);
        let (mut x_first, mut x_last) = (None, None);
        let mut stable = true;
        for step in 0..=steps {
            if step > 0 {
                integrator.step(&mut sys);
            }
            let t = sys.time;
            let x = centroid(&sys);
            let pos = &sys.particles().pos;
            let (a1, a2) = ((pos[1] - pos[0]).length(), (pos[2] - pos[1]).length());
            if !(x.is_finite() && a1 < 2.0 * self.arm && a2 < 2.0 * self.arm) {
                stable = false;
                break;
            }
            // The step nearest each stroke boundary.
            let near = |b: f64| (t - b).abs() <= 0.5 * self.dt;
            if x_first.is_none() && near(first) {
                x_first = Some((t, x));
            }
            if near(last) {
                x_last = Some((t, x));
            }
            if step % every == 0 || step == steps {
                traj.push(&[t, x - x0, v_ref * t, x - x0 - v_ref * t, a1, a2]);
            }
        }
        let velocity = match (x_first, x_last) {
            (Some((t1, x1)), Some((t2, x2))) if t2 > t1 => (x2 - x1) / (t2 - t1),
            _ => f64::NAN,
        };
        let mut warnings = Vec::new();
        if strokes < 4.0 {
            warnings
                .push(format!("{scheme}: only {strokes} strokes: the mean velocity needs at least 4 (raise t-end)"));
        }
        let result = SwimmerResult { scheme, velocity, velocity_reference: v_ref, stable };
        Ok(Outcome { result, trajectory: traj, warnings })
    }
}
