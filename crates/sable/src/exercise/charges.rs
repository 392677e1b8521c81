//! Exercise 2: a mobile charge approaching a fixed charge of the same sign.

use glam::DVec3;
use serde::Serialize;

use super::{DriftTracker, Outcome, PlotColumns, Trajectory, step_count};
use crate::constants::COULOMB_K;
use crate::error::ParamError;
use crate::exact::{CoulombOrbit, angle_between};
use crate::{FixedCharge, ForceField, Integrator, ParticleInit, Particles, Scheme, System};

/// Parameters of the charges exercise: a fixed charge `Q` at the origin; the mobile charge starts at
/// distance `r0`, at (−√(r0² − b²), b, 0), with velocity (v0, 0, 0).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Charges {
    /// Fixed charge Q at the origin, in C.
    pub fixed_charge: f64,
    /// Mobile charge q, in C (same sign as Q).
    pub charge: f64,
    /// Mass of the mobile charge, in kg.
    pub mass: f64,
    /// Initial distance, in m.
    pub r0: f64,
    /// Impact parameter b, in m (0 for head-on; below r0).
    pub impact_parameter: f64,
    /// Initial speed, in m/s.
    pub v0: f64,
    /// Time step, in s.
    pub dt: f64,
    /// Longest simulated time, in s: the run stops earlier, when the charge is back at distance r0.
    pub t_end: f64,
}

impl Default for Charges {
    fn default() -> Self {
        Charges {
            fixed_charge: 1e-6,
            charge: 1e-6,
            mass: 1e-3,
            r0: 1.0,
            impact_parameter: 0.0,
            v0: 10.0,
            dt: 1e-4,
            t_end: 1.0,
        }
    }
}

/// Result of one charges run.
#[derive(Debug, Clone, Serialize)]
pub struct ChargesResult {
    /// Scheme used.
    pub scheme: Scheme,
    /// Time at which the charge was back at distance r0 (interpolated within the step), or the end time
    /// when it did not return, in s.
    pub t: f64,
    /// Whether the charge came back to distance r0 before the end time.
    pub returned: bool,
    /// Exact time of return to r0, in s.
    pub t_exact: f64,
    /// Closest approach (parabolic interpolation of the three samples around the minimum), in m.
    pub r_min: f64,
    /// Exact closest approach from energy and angular momentum, in m.
    pub r_min_exact: f64,
    /// Angle between the initial and final velocities, in rad.
    pub deflection: f64,
    /// Deflection of the exact hyperbolic orbit through the initial state, in rad.
    pub deflection_exact: f64,
    /// Largest relative deviation of the mechanical energy (kinetic + Coulomb) from its initial value.
    pub energy_drift_max: f64,
}

const COLUMNS: &[&str] = &[
    "t_s",
    "x_m",
    "y_m",
    "vx_m_per_s",
    "vy_m_per_s",
    "r_m",
    "x_exact_m",
    "y_exact_m",
    "position_error_m",
    "energy_rel_error",
];

impl Charges {
    /// κ = k q Q / m, in m³/s².
    pub fn kappa(&self) -> f64 {
        COULOMB_K * self.charge * self.fixed_charge / self.mass
    }

    /// Initial position and velocity of the mobile charge.
    pub fn initial_state(&self) -> (DVec3, DVec3) {
        let b = self.impact_parameter;
        (DVec3::new(-(self.r0 * self.r0 - b * b).sqrt(), b, 0.0), DVec3::new(self.v0, 0.0, 0.0))
    }

    /// The exact orbit through the initial state.
    pub fn exact_orbit(&self) -> CoulombOrbit {
        let (x0, v0) = self.initial_state();
        CoulombOrbit::new(DVec3::ZERO, x0, v0, self.kappa())
    }

    /// Checks every parameter; returns the maximum number of steps.
    pub fn validate(&self) -> Result<u64, ParamError> {
        ParamError::check_finite("fixed charge", self.fixed_charge)?;
        ParamError::check_finite("charge", self.charge)?;
        if self.charge * self.fixed_charge <= 0.0 {
            return Err(ParamError::new(
                "charges",
                format!("q = {}, Q = {}", self.charge, self.fixed_charge),
                "q and Q must be non-zero and of the same sign (repulsion)",
            ));
        }
        ParamError::check_positive("mass", self.mass)?;
        ParamError::check_positive("initial distance r0", self.r0)?;
        ParamError::check_positive("initial speed v0", self.v0)?;
        let b = ParamError::check_non_negative("impact parameter", self.impact_parameter)?;
        if b >= self.r0 {
            return Err(ParamError::new("impact parameter", format!("{b}"), format!("must be below r0 = {}", self.r0)));
        }
        let steps = step_count(self.dt, self.t_end)?;
        // Extreme but finite inputs (a mass of 5e-324 kg) can still make the orbit meaningless.
        let kappa = self.kappa();
        if !(kappa.is_finite() && kappa > 0.0) {
            return Err(ParamError::new(
                "k q Q / m",
                format!(
                    "{kappa:e} m³/s² (q = {:e} C, Q = {:e} C, m = {:e} kg)",
                    self.charge, self.fixed_charge, self.mass
                ),
                "a finite number > 0: the charges and the mass are too extreme",
            ));
        }
        let orbit = self.exact_orbit();
        if !(orbit.t_return().is_finite() && orbit.r_min().is_finite() && orbit.deflection().is_finite()) {
            return Err(ParamError::new(
                "exact orbit",
                format!("return time {:e} s, closest approach {:e} m", orbit.t_return(), orbit.r_min()),
                "finite values: the parameters are too extreme for the exact solution",
            ));
        }
        Ok(steps)
    }

    /// Runs the exercise with `scheme`, until the charge is back at distance r0 or the end time.
    pub fn run(&self, scheme: Scheme) -> Result<Outcome<ChargesResult>, ParamError> {
        let max_steps = self.validate()?;
        let (x0, v0) = self.initial_state();
        let mut particles = Particles::new();
        particles.push(ParticleInit {
            pos: x0,
            vel: v0,
            mass: self.mass,
            radius: 0.0,
            charge: self.charge,
            ..Default::default()
        });
        let field = ForceField {
            fixed_charges: vec![FixedCharge { pos: DVec3::ZERO, charge: self.fixed_charge }],
            ..Default::default()
        };
        let mut sys = System::new(particles, field)?;
        let mut integrator = Integrator::new(scheme, self.dt)?;
        let orbit = self.exact_orbit();
        let plot = PlotColumns { path: (1, 2), exact_path: (6, 7), error: 8 };
        let mut traj = Trajectory::new(COLUMNS, plot, 1024);
        let mut energy = DriftTracker::new(sys.mechanical_energy().unwrap_or(f64::NAN));
        let mut record = |sys: &System, traj: &mut Trajectory| {
            let (x, v) = (sys.particles().pos[0], sys.particles().vel[0]);
            let (xe, _) = orbit.state(sys.time);
            let de = energy.record(sys.mechanical_energy().unwrap_or(f64::NAN));
            traj.push(&[sys.time, x.x, x.y, v.x, v.y, x.length(), xe.x, xe.y, (x - xe).length(), de]);
        };
        record(&sys, &mut traj);
        // Last three distances, for the parabolic refinement of the minimum.
        let mut r_hist = [f64::NAN, f64::NAN, x0.length()];
        let mut r_min = x0.length();
        let (mut t_final, mut v_final, mut returned) = (sys.time, v0, false);
        let (mut x_prev, mut v_prev, mut t_prev) = (x0, v0, 0.0);
        for _ in 0..max_steps {
            integrator.step(&mut sys);
            record(&sys, &mut traj);
            let (x, v) = (sys.particles().pos[0], sys.particles().vel[0]);
            let r = x.length();
            r_hist = [r_hist[1], r_hist[2], r];
            if r_hist[1] < r_min && r_hist[1] <= r {
                r_min = parabolic_min(r_hist).min(r_hist[1]);
            }
            if !r.is_finite() {
                r_min = f64::NAN;
                (t_final, v_final) = (sys.time, v);
                break;
            }
            (t_final, v_final) = (sys.time, v);
            if r >= self.r0 && x.dot(v) > 0.0 {
                let r_prev = x_prev.length();
                let s = ((self.r0 - r_prev) / (r - r_prev)).clamp(0.0, 1.0);
                t_final = t_prev + s * (sys.time - t_prev);
                v_final = v_prev.lerp(v, s);
                returned = true;
                break;
            }
            (x_prev, v_prev, t_prev) = (x, v, sys.time);
        }
        if r_min.is_finite() {
            r_min = r_min.min(r_hist[2]);
        }
        let result = ChargesResult {
            scheme,
            t: t_final,
            returned,
            t_exact: orbit.t_return(),
            r_min,
            r_min_exact: orbit.r_min(),
            deflection: angle_between(v0, v_final),
            deflection_exact: orbit.deflection(),
            energy_drift_max: energy.max,
        };
        let mut warnings = Vec::new();
        if !returned {
            warnings.push(format!(
                "{scheme}: the charge was not back at r0 = {:e} m by t-end = {:e} s (exact return at {:.6e} s)",
                self.r0,
                self.t_end,
                orbit.t_return()
            ));
        }
        Ok(Outcome { result, trajectory: traj, warnings })
    }
}

/// Minimum of the parabola through three equally spaced samples whose middle one is the smallest.
fn parabolic_min([a, b, c]: [f64; 3]) -> f64 {
    let curvature = a - 2.0 * b + c;
    if curvature > 0.0 { b - (c - a) * (c - a) / (8.0 * curvature) } else { b }
}
