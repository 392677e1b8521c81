//! Convergence study: every scheme at Δt, Δt/2, Δt/4, Δt/8 on problems with exact solutions; reports the
//! final-time error and the observed order log2(e(Δt/4) / e(Δt/8)).

use std::fmt;
use std::str::FromStr;

use glam::DVec3;
use serde::Serialize;

use crate::error::ParamError;
use crate::exact::{ChargeInFields, DampedOscillator};
use crate::exercise::{self, step_count};
use crate::{FixedCharge, Fluid, ForceField, Integrator, ParticleInit, Particles, Scheme, System};

/// A problem of the convergence study.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize)]
#[serde(rename_all = "kebab-case")]
pub enum Problem {
    /// Harmonic oscillator ω = 1, x0 = 1, v0 = 0, T = 10; error |x − x_exact|.
    Oscillator,
    /// The same with linear drag, damping ratio 0.1.
    Damped,
    /// A unit charge of unit mass in a unit magnetic field: exact circle; error |x − x_exact|.
    Gyration,
    /// The free-fall exercise (defaults); error |z − z_exact|.
    FreeFall,
    /// The charges exercise (defaults, head-on) up to T = 0.2 s, after the closest approach; error
    /// |x − x_exact| against the exact Coulomb orbit.
    Charges,
    /// The sinking exercise (defaults) up to T = 0.01 s; error |v − v_exact|.
    Sinking,
    /// A magnetic dipole in a uniform field swinging as a pendulum (ω0 = √(mB/I) = 1 rad/s, released at
    /// rest 0.5 rad from the field), T = 10; error |m̂ − m̂_exact| of the moment's direction.
    Dipole,
}

impl Problem {
    /// Every problem, in the order `all` reports them.
    pub const ALL: [Problem; 7] = [
        Problem::Oscillator,
        Problem::Damped,
        Problem::Gyration,
        Problem::FreeFall,
        Problem::Charges,
        Problem::Sinking,
        Problem::Dipole,
    ];

    /// The problem's id, as accepted by `--problem`.
    pub fn id(self) -> &'static str {
        match self {
            Problem::Oscillator => "oscillator",
            Problem::Damped => "damped",
            Problem::Gyration => "gyration",
            Problem::FreeFall => "free-fall",
            Problem::Charges => "charges",
            Problem::Sinking => "sinking",
            Problem::Dipole => "dipole",
        }
    }

    /// The coarsest time step of the study by default, in s.
    pub fn default_dt(self) -> f64 {
        match self {
            Problem::Oscillator | Problem::Damped | Problem::Gyration | Problem::Dipole => 0.1,
            Problem::FreeFall => 0.01,
            Problem::Charges => 1e-3,
            Problem::Sinking => 5e-4,
        }
    }

    /// The final time T, in s.
    pub fn t_end(self) -> f64 {
        match self {
            Problem::Oscillator | Problem::Damped | Problem::Gyration | Problem::Dipole => 10.0,
            Problem::FreeFall => 1.0,
            Problem::Charges => 0.2,
            Problem::Sinking => 0.01,
        }
    }

    /// What the error measures.
    pub fn error_measure(self) -> &'static str {
        match self {
            Problem::Oscillator | Problem::Damped | Problem::Gyration | Problem::Charges => "|x - x_exact| at T (m)",
            Problem::FreeFall => "|z - z_exact| at T (m)",
            Problem::Sinking => "|v - v_exact| at T (m/s)",
            Problem::Dipole => "|m/|m| - exact| at T (direction of the moment)",
        }
    }

    /// The initial system, the exact value of the measured quantity at time `t`, and the measurement.
    fn setup(self) -> Setup {
        let one = |pos: DVec3, vel: DVec3, mass: f64, radius: f64, charge: f64| {
            let mut p = Particles::new();
            p.push(ParticleInit { pos, vel, mass, radius, charge, ..Default::default() });
            p
        };
        let position: fn(&System) -> DVec3 = |s| s.particles().pos[0];
        let build = |p, f| System::new(p, f).expect("convergence problems are valid");
        match self {
            Problem::Oscillator | Problem::Damped => {
                let zeta = if self == Problem::Damped { 0.1 } else { 0.0 };
                // m = 1 kg, k = 1 N/m: ω = 1 rad/s; drag rate 6πμR/m = 2ζω with R = 1 m.
                let fluid = (zeta > 0.0).then_some(Fluid {
                    density: 0.0,
                    viscosity: 2.0 * zeta / (6.0 * std::f64::consts::PI),
                    velocity: DVec3::ZERO,
                    added_mass: false,
                });
                let field = ForceField { trap_stiffness: 1.0, fluid, ..Default::default() };
                let sys = build(one(DVec3::X, DVec3::ZERO, 1.0, 1.0, 0.0), field);
                let exact = DampedOscillator { omega: 1.0, zeta, x0: 1.0, v0: 0.0 };
                Setup {
                    system: sys,
                    exact: Box::new(move |t| DVec3::new(exact.state(t).0, 0.0, 0.0)),
                    measure: position,
                }
            }
            Problem::Gyration => {
                let field = ForceField { magnetic: DVec3::Z, ..Default::default() };
                let sys = build(one(DVec3::ZERO, DVec3::X, 1.0, 0.0, 1.0), field);
                let exact =
                    ChargeInFields { x0: DVec3::ZERO, v0: DVec3::X, q_over_m: 1.0, e: DVec3::ZERO, b: DVec3::Z };
                Setup { system: sys, exact: Box::new(move |t| exact.state(t).0), measure: position }
            }
            Problem::FreeFall => {
                let ex = exercise::FreeFall::default();
                let field = ForceField { gravity: DVec3::new(0.0, 0.0, -ex.g), ..Default::default() };
                let sys = build(one(DVec3::new(0.0, 0.0, ex.z0), DVec3::new(0.0, 0.0, ex.v0), 1.0, 0.0, 0.0), field);
                Setup {
                    system: sys,
                    exact: Box::new(move |t| DVec3::new(0.0, 0.0, crate::exact::free_fall(ex.z0, ex.v0, ex.g, t).0)),
                    measure: position,
                }
            }
            Problem::Charges => {
                let ex = exercise::Charges::default();
                let (x0, v0) = ex.initial_state();
                let field = ForceField {
                    fixed_charges: vec![FixedCharge { pos: DVec3::ZERO, charge: ex.fixed_charge }],
                    ..Default::default()
                };
                let sys = build(one(x0, v0, ex.mass, 0.0, ex.charge), field);
                let orbit = ex.exact_orbit();
                Setup { system: sys, exact: Box::new(move |t| orbit.state(t).0), measure: position }
            }
            Problem::Sinking => {
                let ex = exercise::Sinking::default();
                let fluid = Fluid {
                    density: ex.fluid_density,
                    viscosity: ex.viscosity,
                    velocity: DVec3::ZERO,
                    added_mass: ex.added_mass,
                };
                let field =
                    ForceField { gravity: DVec3::new(0.0, 0.0, -ex.g), fluid: Some(fluid), ..Default::default() };
                let sys = build(
                    one(DVec3::ZERO, DVec3::ZERO, crate::state::sphere_mass(ex.density, ex.radius), ex.radius, 0.0),
                    field,
                );
                let exact = ex.exact();
                Setup {
                    system: sys,
                    exact: Box::new(move |t| DVec3::new(0.0, 0.0, -exact.velocity(t))),
                    measure: |s| s.particles().vel[0],
                }
            }
            Problem::Dipole => {
                // m = 1 kg, R = 1 m: I = 0.4 kg·m²; |m| = 0.4 A·m² in B = 1 T: ω0 = √(mB/I) = 1 rad/s.
                let theta0: f64 = 0.5;
                let mut p = Particles::new();
                p.push(ParticleInit {
                    mass: 1.0,
                    radius: 1.0,
                    moment: 0.4 * DVec3::new(theta0.sin(), 0.0, theta0.cos()),
                    ..Default::default()
                });
                let dipoles = crate::field::dipole::MagneticDipoles {
                    static_field: DVec3::Z,
                    waves: Vec::new(),
                    interactions: false,
                    cutoff: 0.0,
                };
                let field = ForceField { body: vec![std::sync::Arc::new(dipoles)], ..Default::default() };
                let exact = crate::exact::Pendulum { omega0: 1.0, theta0 };
                Setup {
                    system: build(p, field),
                    exact: Box::new(move |t| {
                        let th = exact.angle(t);
                        DVec3::new(th.sin(), 0.0, th.cos())
                    }),
                    measure: |s| s.particles().world_moment(0).normalize(),
                }
            }
        }
    }
}

/// A problem ready to run: the initial system, the exact measured quantity as a function of time, and how to
/// measure it on the system.
struct Setup {
    system: System,
    exact: Box<dyn Fn(f64) -> DVec3>,
    measure: fn(&System) -> DVec3,
}

impl fmt::Display for Problem {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.id())
    }
}

impl FromStr for Problem {
    type Err = ParamError;
    fn from_str(s: &str) -> Result<Self, Self::Err> {
        Problem::ALL.into_iter().find(|p| p.id() == s).ok_or_else(|| {
            ParamError::new(
                "problem",
                format!("'{s}'"),
                format!("valid problems: {}, all", Problem::ALL.map(Problem::id).join(", ")),
            )
        })
    }
}

/// Errors of one scheme at the successive time steps.
#[derive(Debug, Clone, Serialize)]
pub struct SchemeConvergence {
    /// Scheme used.
    pub scheme: Scheme,
    /// Time steps, in s (Δt, Δt/2, Δt/4, Δt/8).
    pub dts: Vec<f64>,
    /// Final-time errors at each time step (see [`Study::error`]).
    pub errors: Vec<f64>,
    /// log2 of the ratio of the last two errors; null when both are at round-off level (the scheme is
    /// exact for this problem) or not finite.
    pub observed_order: Option<f64>,
    /// True when the errors are at round-off level: the scheme is exact for this problem.
    pub exact: bool,
}

/// The convergence study of one problem.
#[derive(Debug, Clone, Serialize)]
pub struct Study {
    /// The problem.
    pub problem: Problem,
    /// Final time T, in s.
    pub t_end: f64,
    /// What the errors measure.
    pub error: &'static str,
    /// One entry per scheme.
    pub results: Vec<SchemeConvergence>,
}

/// Number of time steps of a study: Δt, Δt/2, Δt/4, Δt/8.
pub const LEVELS: usize = 4;

/// Runs the study of `problem` for `schemes`, with coarsest step `dt` (the problem's default if `None`).
pub fn study(problem: Problem, dt: Option<f64>, schemes: &[Scheme]) -> Result<Study, ParamError> {
    let dt0 = dt.unwrap_or(problem.default_dt());
    let t_end = problem.t_end();
    step_count(dt0 / (1 << (LEVELS - 1)) as f64, t_end)?;
    if dt0 > t_end {
        return Err(ParamError::new("time step dt", format!("{dt0}"), format!("must not exceed T = {t_end} s")));
    }
    let mut results = Vec::with_capacity(schemes.len());
    for &scheme in schemes {
        let dts: Vec<f64> = (0..LEVELS).map(|k| dt0 / (1u32 << k) as f64).collect();
        let mut errors = Vec::with_capacity(LEVELS);
        let mut scale = 0.0f64;
        for &h in &dts {
            let Setup { system: mut sys, exact, measure } = problem.setup();
            let n = step_count(h, t_end)?;
            let mut integrator = Integrator::new(scheme, h)?;
            for _ in 0..n {
                integrator.step(&mut sys);
            }
            let reference = exact(sys.time);
            scale = scale.max(reference.length()).max(exact(0.0).length());
            errors.push((measure(&sys) - reference).length());
        }
        let (e1, e2) = (errors[LEVELS - 2], errors[LEVELS - 1]);
        let roundoff = 1e-11 * scale.max(f64::MIN_POSITIVE);
        let exact = e1 <= roundoff && e2 <= roundoff;
        let order = (e1 / e2).log2();
        let observed_order = (!exact && order.is_finite()).then_some(order);
        results.push(SchemeConvergence { scheme, dts, errors, observed_order, exact });
    }
    Ok(Study { problem, t_end, error: problem.error_measure(), results })
}
