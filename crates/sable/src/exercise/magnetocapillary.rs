//! The magnetocapillary swimmer (Grosjean, Hubert, Lagubeau & Vandewalle, "Realization of the
//! Najafi–Golestanian microswimmer", Phys. Rev. E 94, 021101(R), 2016): three soft ferromagnetic beads of
//! two sizes floating on water. Their menisci attract (the "Cheerios effect"), a static vertical field
//! makes them repel as parallel dipoles, and the balance holds them a few radii apart; a static horizontal
//! field along x tilts the dipoles, which then attract along x, and lines the three up along it. An
//! oscillating horizontal field along the line modulates the tilt and so the two distances: each pair of
//! neighbours is a damped oscillator driven at the field's frequency. The two oscillators differ (one
//! holds two large beads, the other a large and a small one), so they answer the same drive with different
//! phases: the stroke is non-reciprocal, and with hydrodynamic interactions the assembly swims, as the
//! Najafi–Golestanian swimmer does, with a speed that depends on the frequency through the two
//! oscillators' responses. Three equal beads answer in phase and stay in place (mirror symmetry).
//!
//! The beads start scattered, off the line, in the same fields: the assembly forms by itself before it
//! swims (the first [`MagnetocapillarySwimmer::assembly_time`] seconds, not measured).
//!
//! Each bead's meniscus parameter is by default set by its weight, `q = m g / (2π γ)` (the vertical pull of the
//! meniscus, 2πγq in the small-slope limit, carries the bead; Vella & Mahadevan 2005); its induced moment
//! is χ V B / μ0; its drag 6π μ a, the full-sphere Stokes drag (a bead half immersed at an interface has
//! somewhat less), with the RPY hydrodynamic interactions between the beads.

use std::f64::consts::PI;
use std::sync::Arc;

use glam::DVec3;
use serde::Serialize;

use super::{Outcome, PlotColumns, Trajectory, step_count};
use crate::error::ParamError;
use crate::field::capillary::{Capillary, Interface};
use crate::field::dipole::{FieldWave, MagneticDipoles};
use crate::{Fluid, ForceField, Integrator, ParticleInit, Particles, Scheme, System};

/// Standard gravity for the meniscus parameter, m/s².
const G: f64 = 9.81;

/// Parameters of the magnetocapillary swimmer.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct MagnetocapillarySwimmer {
    /// Radii of the three beads, in their order along the line (−x to +x), m.
    pub radii: [f64; 3],
    /// Bead density, kg/m³ (the beads' inertia).
    pub density: f64,
    /// Meniscus parameters q of the three beads, m (see [`MagnetocapillarySwimmer::weight_meniscus`]).
    pub menisci: [f64; 3],
    /// Effective susceptibility χ of the beads (induced moment χ V B / μ0).
    pub susceptibility: f64,
    /// Surface tension γ of the liquid, N/m.
    pub surface_tension: f64,
    /// Capillary length ℓ_c, m.
    pub capillary_length: f64,
    /// Viscosity μ of the liquid, Pa·s.
    pub viscosity: f64,
    /// Static vertical field B_z, T.
    pub vertical_field: f64,
    /// Static horizontal field B_x along the line, T.
    pub horizontal_field: f64,
    /// Amplitude of the oscillating horizontal field along the line, T.
    pub amplitude: f64,
    /// Frequency of the oscillating field, Hz.
    pub frequency: f64,
    /// Hydrodynamic interactions between the beads (off: the scallop theorem's case).
    pub hydrodynamics: bool,
    /// Time step, s.
    pub dt: f64,
    /// Time the assembly is given to form before the speed is measured, s.
    pub assembly_time: f64,
    /// End time, s.
    pub t_end: f64,
}

impl Default for MagnetocapillarySwimmer {
    /// Steel beads (two of 0.25 mm radius, one of 0.2 mm, χ = 1) on water (γ = 0.072 N/m, ℓ_c = 2.7 mm,
    /// μ = 1 mPa·s) in B_z = 5 mT and B_x = 1.5 mT, with an oscillation of 1 mT along x at 2 Hz.
    fn default() -> Self {
        let radii = [2.5e-4, 2.5e-4, 2e-4];
        MagnetocapillarySwimmer {
            radii,
            density: 7800.0,
            menisci: radii.map(|a| Self::weight_meniscus(7800.0, a, 0.072)),
            susceptibility: 1.0,
            surface_tension: 0.072,
            capillary_length: 2.7e-3,
            viscosity: 1e-3,
            vertical_field: 8e-3,
            horizontal_field: 3e-3,
            amplitude: 5e-4,
            frequency: 3.0,
            hydrodynamics: true,
            dt: 1e-4,
            assembly_time: 10.0,
            t_end: 30.0,
        }
    }
}

/// Result of one magnetocapillary swimmer run.
#[derive(Debug, Clone, Serialize)]
pub struct MagnetocapillaryResult {
    /// Scheme used.
    pub scheme: Scheme,
    /// Oscillation frequency, Hz.
    pub frequency: f64,
    /// Mean swimming velocity along x, m/s: the centroid's displacement over the whole field periods
    /// after the assembly time, divided by their duration.
    pub velocity: f64,
    /// Mean distances of the two neighbour pairs (beads 0–1 and 1–2) over the measured periods, m.
    pub arms: [f64; 2],
    /// Amplitudes u_1, u_2 of the two distances' oscillation at the field's frequency (their Fourier
    /// fundamentals over the measured periods), m.
    pub strokes: [f64; 2],
    /// Phase lead φ1 − φ2 of the first distance's oscillation over the second's, rad (in (−π, π]).
    pub phase_lead: f64,
    /// The Najafi–Golestanian swimmer's mean velocity for the measured stroke (Golestanian & Ajdari 2008,
    /// unequal spheres, leading order in a/L and u/L): `(K/2) u1 u2 ω sin(φ1 − φ2)` with
    /// `K = 3 a1 a2 a3 / (a1 + a2 + a3)² [1/L1² + 1/L2² − 1/(L1 + L2)²]`, m/s.
    pub velocity_reference: f64,
    /// Largest distance of a bead from the line through the two end beads over the measured periods,
    /// relative to the mean arm: small when the assembly is collinear.
    pub bend: f64,
    /// False when the state became non-finite, two beads overlapped or the assembly broke up.
    pub stable: bool,
}

const COLUMNS: &[&str] = &["t_s", "centroid_x_m", "centroid_y_m", "arm1_m", "arm2_m"];

impl MagnetocapillarySwimmer {
    /// Checks every parameter; returns the number of steps.
    pub fn validate(&self) -> Result<u64, ParamError> {
        for (k, r) in self.radii.iter().enumerate() {
            ParamError::check_positive(&format!("radius of bead {k}"), *r)?;
        }
        ParamError::check_positive("density", self.density)?;
        for (k, q) in self.menisci.iter().enumerate() {
            ParamError::check_positive(&format!("meniscus of bead {k}"), *q)?;
        }
        ParamError::check_positive("susceptibility", self.susceptibility)?;
        ParamError::check_positive("surface tension", self.surface_tension)?;
        ParamError::check_positive("capillary length", self.capillary_length)?;
        ParamError::check_positive("viscosity", self.viscosity)?;
        ParamError::check_positive("vertical field", self.vertical_field)?;
        ParamError::check_finite("horizontal field", self.horizontal_field)?;
        ParamError::check_non_negative("amplitude", self.amplitude)?;
        ParamError::check_positive("frequency", self.frequency)?;
        ParamError::check_non_negative("assembly time", self.assembly_time)?;
        let steps = step_count(self.dt, self.t_end)?;
        if self.assembly_time + 2.0 / self.frequency > self.t_end {
            return Err(ParamError::new(
                "t-end",
                format!("{} s", self.t_end),
                format!(
                    "at least the assembly time plus two field periods, {} s",
                    self.assembly_time + 2.0 / self.frequency
                ),
            ));
        }
        Ok(steps)
    }

    /// The meniscus parameter (m) of a bead of density `density` (kg/m³) and radius `a` (m) carried by a
    /// liquid of surface tension `gamma` (N/m): q = m g / (2π γ).
    pub fn weight_meniscus(density: f64, a: f64, gamma: f64) -> f64 {
        crate::state::sphere_mass(density, a) * G / (2.0 * PI * gamma)
    }

    /// The beads, scattered around the origin off the line (the assembly forms from there).
    fn beads(&self) -> Particles {
        let a = self.radii.iter().cloned().fold(0.0, f64::max);
        // About 3.5 radii apart, the middle bead two radii off the line through the others.
        let start = [(-3.2, -0.8), (0.0, 1.2), (3.6, -0.5)].map(|(x, y)| DVec3::new(x * a, y * a, 0.0));
        let mut p = Particles::new();
        for (x, r) in start.into_iter().zip(self.radii) {
            p.push(ParticleInit {
                pos: x,
                mass: crate::state::sphere_mass(self.density, r),
                radius: r,
                susceptibility: self.susceptibility,
                ..Default::default()
            });
        }
        p
    }

    /// Runs the swimmer with `scheme`.
    pub fn run(&self, scheme: Scheme) -> Result<Outcome<MagnetocapillaryResult>, ParamError> {
        let steps = self.validate()?;
        let dipoles = MagneticDipoles {
            static_field: DVec3::new(self.horizontal_field, 0.0, self.vertical_field),
            waves: vec![FieldWave { amplitude: DVec3::X * self.amplitude, frequency: self.frequency, phase: 0.0 }],
            interactions: true,
            cutoff: 0.0,
        };
        let capillary = Capillary {
            surface_tension: self.surface_tension,
            capillary_length: self.capillary_length,
            meniscus: self.menisci.to_vec(),
        };
        let fluid = Fluid { density: 0.0, viscosity: self.viscosity, velocity: DVec3::ZERO, added_mass: false };
        let field = ForceField {
            body: vec![Arc::new(dipoles), Arc::new(capillary)],
            fluid: Some(fluid),
            hydrodynamic_interactions: self.hydrodynamics,
            interface: Some(Interface { height: 0.0, floating: vec![true; 3] }),
            ..Default::default()
        };
        let mut sys = System::new(self.beads(), field)?;
        let mut integrator = Integrator::new(scheme, self.dt)?;
        let period = 1.0 / self.frequency;
        let plot = PlotColumns { path: (1, 2), exact_path: (1, 2), error: 3 };
        let every = ((0.02 * period / self.dt) as u64).max(1);
        let mut traj = Trajectory::new(COLUMNS, plot, (steps / every) as usize + 2);
        let centroid = |s: &System| s.particles().pos.iter().sum::<DVec3>() / 3.0;
        // Whole periods after the assembly time.
        let first = (self.assembly_time / period).ceil() * period;
        let last = first + ((steps as f64 * self.dt - first) / period).floor() * period;
        let (mut x_first, mut x_last) = (None, None);
        let mut stable = true;
        let (mut sum, mut count) = ([0.0; 2], 0usize);
        // Fourier sums of the two distances at the field's frequency.
        let (mut sin_sum, mut cos_sum) = ([0.0; 2], [0.0; 2]);
        let omega = 2.0 * PI * self.frequency;
        let mut bend: f64 = 0.0;
        let touch = [self.radii[0] + self.radii[1], self.radii[1] + self.radii[2]];
        let apart = 10.0 * self.capillary_length;
        for step in 0..=steps {
            if step > 0 {
                integrator.step(&mut sys);
            }
            let t = sys.time;
            let c = centroid(&sys);
            let x = &sys.particles().pos;
            let arms = [(x[1] - x[0]).length(), (x[2] - x[1]).length()];
            if !c.is_finite() || (0..2).any(|k| arms[k] < touch[k] || arms[k] > apart) {
                stable = false;
                break;
            }
            let near = |b: f64| (t - b).abs() <= 0.5 * self.dt;
            if x_first.is_none() && near(first) {
                x_first = Some((t, c.x));
            }
            if near(last) {
                x_last = Some((t, c.x));
            }
            if t >= first - 0.5 * self.dt && t <= last + 0.5 * self.dt {
                let (sn, cs) = (omega * t).sin_cos();
                for k in 0..2 {
                    sum[k] += arms[k];
                    sin_sum[k] += arms[k] * sn;
                    cos_sum[k] += arms[k] * cs;
                }
                count += 1;
                let axis = (x[2] - x[0]).normalize();
                let off = (x[1] - x[0]) - (x[1] - x[0]).dot(axis) * axis;
                bend = bend.max(off.length() / (0.5 * (arms[0] + arms[1])));
            }
            if step % every == 0 || step == steps {
                traj.push(&[t, c.x, c.y, arms[0], arms[1]]);
            }
        }
        let velocity = match (x_first, x_last) {
            (Some((t1, x1)), Some((t2, x2))) if t2 > t1 => (x2 - x1) / (t2 - t1),
            _ => f64::NAN,
        };
        let n = count.max(1) as f64;
        let arms = [sum[0] / n, sum[1] / n];
        // arm_k ≈ L_k + u_k sin(ω t + φ_k): u_k sin φ_k = 2⟨arm cos⟩, u_k cos φ_k = 2⟨arm sin⟩.
        let strokes = [0, 1].map(|k| 2.0 * sin_sum[k].hypot(cos_sum[k]) / n);
        let phases = [0, 1].map(|k| cos_sum[k].atan2(sin_sum[k]));
        let mut phase_lead = phases[0] - phases[1];
        if phase_lead > PI {
            phase_lead -= 2.0 * PI;
        } else if phase_lead <= -PI {
            phase_lead += 2.0 * PI;
        }
        let [a1, a2, a3] = self.radii;
        let (l1, l2) = (arms[0], arms[1]);
        let k = 3.0 * a1 * a2 * a3 / (a1 + a2 + a3).powi(2)
            * (1.0 / (l1 * l1) + 1.0 / (l2 * l2) - 1.0 / ((l1 + l2) * (l1 + l2)));
        let velocity_reference =
            if self.hydrodynamics { 0.5 * k * strokes[0] * strokes[1] * omega * phase_lead.sin() } else { 0.0 };
        let result = MagnetocapillaryResult {
            scheme,
            frequency: self.frequency,
            velocity,
            arms,
            strokes,
            phase_lead,
            velocity_reference,
            bend,
            stable,
        };
        Ok(Outcome { result, trajectory: traj, warnings: Vec::new() })
    }
}
