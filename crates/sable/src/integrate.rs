//! The time integration schemes of the lecture (`../shared/design/SCHEMES.md`) and a fourth-order
//! reference.
//!
//! Notation: `a(x)` is the position part of the acceleration and `L(v) = −γ v + v × Ω` its velocity-linear
//! part (drag and magnetic force, see [`crate::field`]); `h = Δt`.
//!
//! | id | one step |
//! |---|---|
//! | `euler` | `x' = x + v h`; `v' = v + [a(x) + L(v)] h` |
//! | `trapezoid` | `v' = v + [a(x) + L(v)] h`; `x' = x + ½(v + v') h` |
//! | `leapfrog-kdk` | `v½ = K(v, a(x), h/2)`; `x' = x + v½ h`; `v' = K(v½, a(x'), h/2)` |
//! | `leapfrog-dkd` (default) | `x½ = x + v h/2`; `v' = K(v, a(x½), h)`; `x' = x½ + v' h/2` |
//! | `yoshida4` | `leapfrog-dkd` over `w₁h`, `w₀h`, `w₁h`, `w₁ = 1/(2 − 2^⅓)`, `w₀ = 1 − 2w₁` |
//!
//! `euler` and `trapezoid` are the lecture's explicit formulas: the whole force, velocity part included, is
//! evaluated at the start of the step. They keep their true behaviour (first order; explicit drag is
//! unstable for `γ h > 2`).
//!
//! The leapfrog kicks `K(v, a, h)` treat the velocity-linear part by the implicit midpoint rule:
//! `v' = v + h [a + L((v + v')/2)]`, solved exactly (a 3×3 linear system with a closed-form inverse). For
//! the magnetic force alone this is exactly the Boris rotation (half electric kick, Cayley rotation, half
//! kick); for drag alone it is the Crank–Nicolson factor `(1 − γh/2)/(1 + γh/2)`, of modulus below 1 for
//! every `h`, so drag never destabilises leapfrog. The kick is symmetric, so both leapfrogs stay time
//! reversible and second order with drag and magnetic fields, and `yoshida4` stays fourth order.
//!
//! `leapfrog-kdk` evaluates the force once per step: the end-of-step acceleration is kept and reused as the
//! next step's first kick. `leapfrog-dkd` also evaluates it once, at the mid-step position.

use std::fmt;
use std::str::FromStr;

use glam::DVec3;
use rayon::prelude::*;
use serde::Serialize;

use crate::error::ParamError;
use crate::field::{Coefficients, ForceField, position_acceleration, velocity_acceleration};
use crate::granular::{Contacts, Shares};
use crate::state::Particles;
use crate::system::System;

/// An integration scheme, by its id.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Default, Serialize)]
#[serde(rename_all = "kebab-case")]
pub enum Scheme {
    /// Explicit Euler (`euler`).
    Euler,
    /// The lecture's trapezoid scheme (`trapezoid`).
    Trapezoid,
    /// Leapfrog kick-drift-kick, velocity Verlet (`leapfrog-kdk`).
    LeapfrogKdk,
    /// Leapfrog drift-kick-drift, the default (`leapfrog-dkd`).
    #[default]
    LeapfrogDkd,
    /// Yoshida's fourth-order composition of leapfrog-dkd (`yoshida4`).
    Yoshida4,
}

impl Scheme {
    /// Every scheme, in the order results are reported.
    pub const ALL: [Scheme; 5] =
        [Scheme::Euler, Scheme::Trapezoid, Scheme::LeapfrogKdk, Scheme::LeapfrogDkd, Scheme::Yoshida4];

    /// The scheme's id, as accepted by `--scheme`.
    pub fn id(self) -> &'static str {
        match self {
            Scheme::Euler => "euler",
            Scheme::Trapezoid => "trapezoid",
            Scheme::LeapfrogKdk => "leapfrog-kdk",
            Scheme::LeapfrogDkd => "leapfrog-dkd",
            Scheme::Yoshida4 => "yoshida4",
        }
    }

    /// The comma-separated list of valid ids, for error messages.
    pub fn valid_ids() -> String {
        Scheme::ALL.map(Scheme::id).join(", ")
    }
}

impl fmt::Display for Scheme {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.id())
    }
}

impl FromStr for Scheme {
    type Err = ParamError;
    fn from_str(s: &str) -> Result<Self, Self::Err> {
        Scheme::ALL
            .into_iter()
            .find(|sc| sc.id() == s)
            .ok_or_else(|| ParamError::new("scheme", format!("'{s}'"), format!("valid ids: {}", Scheme::valid_ids())))
    }
}

/// Yoshida's weights: w₁ = 1/(2 − 2^⅓), w₀ = 1 − 2 w₁.
const YOSHIDA_W1: f64 = 1.351_207_191_959_657_6;
const YOSHIDA_W0: f64 = 1.0 - 2.0 * YOSHIDA_W1;

/// Advances a [`System`] by fixed time steps with one [`Scheme`]. Holds the force buffers, so a step
/// allocates nothing per particle: with contacts, only small vectors of one entry per block of particles
/// (and a staging buffer per block of the contact pass), besides the neighbour-list rebuilds.
///
/// With contacts, leapfrog-dkd makes two passes over the particles per step: the contact evaluation, and
/// one kick that also drifts to `x_{n+1}` and on to the next evaluation point `x_{n+3/2}` (kept aside with
/// the neighbour list's rebuild test there, and swapped in by the next step; a step that finds no such
/// positions for its state, as after a restart, drifts from `x_n` itself, to the same bits).
///
/// Rotation (granular systems) follows the same staggering as translation: `ω` is kicked with the
/// torque wherever `v` is kicked with the force. Contact forces are evaluated with the positions of the
/// evaluation point and the velocities and angular velocities held at that moment, and the tangential
/// history is incremented by `v_t × (time drifted since the previous evaluation)`:
/// - `leapfrog-dkd`: at `x_{n+½}` with `v_n, ω_n`; between two evaluations every particle drifted by
///   exactly `v_n Δt`, so the increment `v_t(v_n, ω_n) Δt` is the contact points' relative displacement;
/// - `leapfrog-kdk`: at `x_{n+1}` with `v_{n+½}, ω_{n+½}` (LIGGGHTS' velocity Verlet): again exactly the
///   velocities of the drift since the previous evaluation;
/// - `yoshida4`: at each of its three sub-positions, with the velocity of the drift that led there;
/// - `euler`, `trapezoid`: at `x_n` with `v_n, ω_n`, although the drift since the previous evaluation
///   used `v_{n−1}` (Euler) or the mean velocity (trapezoid): one more first-order error of these schemes.
#[derive(Debug, Clone)]
pub struct Integrator {
    scheme: Scheme,
    dt: f64,
    buf: Buffers,
    /// Step count of the system at which `buf` holds the forces of the current positions (leapfrog-kdk).
    acc_at_step: Option<u64>,
    /// Step count of the system at which `buf.ahead` holds its next evaluation positions (leapfrog-dkd).
    ahead_at_step: Option<u64>,
    /// Domain (min, max corners, m) checked in the step's last pass (see [`System::health`]).
    domain: Option<(DVec3, DVec3)>,
}

/// Force buffers and the time drifted since the last evaluation.
///
/// The acceleration of particle i at the last evaluation is `base[i] + force[i] / m_i` (the contact force
/// term only with contacts), where `base` is the position part of the field acceleration, or the constant
/// part alone when the field does not depend on positions (no per-step pass is spent computing it). The
/// angular acceleration is `torque[i] / I_i`. The kicks form these on the fly.
#[derive(Debug, Clone, Default)]
struct Buffers {
    acc: Vec<DVec3>,
    force: Vec<DVec3>,
    torque: Vec<DVec3>,
    /// Scratch for the explicit schemes' whole acceleration.
    total: Vec<DVec3>,
    /// The contact forces include the second-particle shares (false right after an evaluation).
    complete: bool,
    /// Per particle: `force` and `torque` hold its contact force and torque; where false they are zero
    /// (and not stored: most particles of a loose system touch nothing).
    has_force: Vec<bool>,
    since_eval: f64,
    /// leapfrog-dkd with contacts: the positions of the next evaluation, `x + v Δt/2`, left by the last
    /// kick (which drifts every particle on by that much in the same pass), and whether some particle
    /// there moved more than half the skin since the neighbour list's build.
    ahead: Vec<DVec3>,
    ahead_far: bool,
    /// Scratch for the body forces' force (N) and torque (N·m) at an evaluation.
    body_force: Vec<DVec3>,
    body_torque: Vec<DVec3>,
    /// Per particle, the lubrication film's rate matrix Λ at the last evaluation (1/s; see
    /// [`crate::field::lubrication`]), and whether any particle has one.
    film: Vec<glam::DMat3>,
    film_on: bool,
    /// The films between particle pairs at the last evaluation, and scratch for their kicks.
    pair_films: Vec<crate::field::lubrication::PairFilm>,
    v_before: Vec<DVec3>,
    dv: Vec<DVec3>,
    /// Scratch for the hydrodynamic interactions: each particle's force on the fluid (N) and the flow
    /// induced at it (m/s).
    hydro_force: Vec<DVec3>,
    hydro_flow: Vec<DVec3>,
    /// The velocities at the last evaluation with hydrodynamic interactions (m/s; empty before the
    /// first): the velocity change since then estimates each particle's inertial force.
    hydro_vel: Vec<DVec3>,
    /// The time the velocities were kicked over since the last evaluation, s.
    kicked: f64,
    /// With second-order dashpots: the velocities and angular velocities held at the last two
    /// evaluations (most recent first; empty until there), from which the dashpots' velocities are
    /// extrapolated, and whether the scheme's evaluations are evenly spaced with the velocities half a
    /// step behind the positions (the leapfrogs), which the extrapolation assumes.
    dash_vel: [Vec<DVec3>; 2],
    dash_omega: [Vec<DVec3>; 2],
    /// How many of those evaluations the memory holds (0 to 2), and the time step they were taken
    /// with (a change of step, on a resume, starts the memory again).
    dash_known: u8,
    dash_dt: f64,
    extrapolate: bool,
    /// Per particle: the work the contact forces and torques (with body torques, which share their
    /// buffer) did on it since the start, J, as each kick adds it: F · (v + v')/2 Δt + T · (ω + ω')/2 Δt,
    /// the share of the kinetic energy change the kick gives them (see [`Integrator::contact_work`]).
    work: Vec<f64>,
    /// Whether the work is counted (from the first step), and the contacts' elastic energy then, J.
    work_started: bool,
    elastic_origin: f64,
    /// What the particles removed so far took out of the account (the work done on them, the elastic
    /// energy of their contacts), J: kept, so that the dissipated energy does not change when they leave.
    removed_account: f64,
}

impl Buffers {
    /// Evaluates every force at the current state, positions being those of time `t`.
    fn evaluate(
        &mut self,
        p: &mut Particles,
        field: &ForceField,
        coef: &Coefficients,
        mut contacts: Option<&mut Contacts>,
        t: f64,
    ) {
        // In a periodic box the positions are wrapped when the list is about to be rebuilt, before any
        // force sees them.
        if let Some(c) = contacts.as_deref_mut() {
            c.wrap_for_rebuild(&mut p.pos);
        }
        let p = &*p;
        let n = p.len();
        if field.position_dependent() {
            self.acc.resize(n, DVec3::ZERO);
            position_acceleration(&p.pos, &p.charge, field, coef, &mut self.acc);
        } else {
            self.acc.clear();
        }
        if let Some(c) = contacts.as_deref_mut() {
            self.force.resize(n, DVec3::ZERO);
            self.torque.resize(n, DVec3::ZERO);
            self.has_force.resize(n, false);
            if let Some((dv, dw, reach)) = c.dash_mut() {
                self.dash_velocities(p, dv, dw, reach);
            }
            c.evaluate(p, t, self.since_eval, &mut self.force, &mut self.torque, &mut self.has_force);
            self.complete = false;
        } else if !field.body.is_empty() {
            // Without contacts the torque buffers carry the body torques alone.
            self.force.resize(n, DVec3::ZERO);
            self.torque.resize(n, DVec3::ZERO);
            self.has_force.clear();
            self.has_force.resize(n, false);
        }
        if !field.body.is_empty() {
            self.add_body_forces(p, field, coef, t);
        }
        if field.hydrodynamic_interactions {
            self.add_hydrodynamic_interactions(p, field, coef);
        }
        self.film_on = false;
        if let (Some(lub), Some(fluid), Some(c)) = (&field.lubrication, &field.fluid, contacts.as_deref()) {
            self.film.clear();
            self.film.resize(n, glam::DMat3::ZERO);
            self.film_on = crate::field::lubrication::wall_films(
                p,
                c.walls(),
                t,
                fluid.viscosity,
                lub,
                &coef.inv_mass,
                &mut self.film,
                &mut self.acc,
            );
            crate::field::lubrication::pair_films(
                p,
                fluid.viscosity,
                lub,
                |a, b| c.separation(a, b),
                &mut self.pair_films,
            );
        } else {
            self.pair_films.clear();
        }
        self.since_eval = 0.0;
        self.kicked = 0.0;
    }

    /// The velocities the second-order dashpots read (see [`crate::contact::Dashpot`]): with the
    /// leapfrogs, the velocity at the positions' time, half a step after the held one, by quadratic
    /// extrapolation through the held velocities of this and the last two evaluations,
    /// `v(t + h/2) ≈ (15 v_k − 10 v_{k−1} + 3 v_{k−2}) / 8` (linear, `(3 v_k − v_{k−1}) / 2`, with one
    /// earlier evaluation; the held velocity with none or with the other schemes); and the reach, the
    /// largest distance a pair closes in half a step either side of the evaluation, `h max|v|`.
    fn dash_velocities(&mut self, p: &Particles, dv: &mut Vec<DVec3>, dw: &mut Vec<DVec3>, reach: &mut f64) {
        let n = p.len();
        if self.dash_vel.iter().chain(&self.dash_omega).any(|v| v.len() != n) {
            self.dash_known = 0;
        }
        // 15/8, −10/8, 3/8 with two earlier evaluations; 3/2, −1/2 with one; the held velocity otherwise.
        let (c0, c1, c2) = match (self.extrapolate, self.dash_known) {
            (true, 2..) => (15.0 / 8.0, -10.0 / 8.0, 3.0 / 8.0),
            (true, 1) => (1.5, -0.5, 0.0),
            _ => (1.0, 0.0, 0.0),
        };
        self.dash_known = (self.dash_known + 1).min(2);
        dv.resize(n, DVec3::ZERO);
        dw.resize(n, DVec3::ZERO);
        for k in 0..2 {
            self.dash_vel[k].resize(n, DVec3::ZERO);
            self.dash_omega[k].resize(n, DVec3::ZERO);
        }
        // One pass: extrapolate, and shift the memory (this evaluation's held velocities become the most
        // recent), the older slot taking the newest values.
        let [v1, v2] = &mut self.dash_vel;
        let [w1, w2] = &mut self.dash_omega;
        let (v1r, w1r) = (&*v1, &*w1);
        // Each particle on its own: in parallel for large systems (the maximum does not depend on the
        // order, so neither does the result).
        let one = |i: usize, (d, e, a, b): (&mut DVec3, &mut DVec3, &mut DVec3, &mut DVec3)| -> f64 {
            let (v, w) = (p.vel[i], p.omega[i]);
            *d = c0 * v + c1 * v1r[i] + c2 * *a;
            *e = c0 * w + c1 * w1r[i] + c2 * *b;
            *a = v;
            *b = w;
            d.length_squared()
        };
        let vmax2 = if parallel(n) {
            dv.par_iter_mut()
                .zip(dw.par_iter_mut())
                .zip(v2.par_iter_mut().zip(w2.par_iter_mut()))
                .enumerate()
                .with_min_len(1024)
                .map(|(i, ((d, e), (a, b)))| one(i, (d, e, a, b)))
                .reduce(|| 0.0, f64::max)
        } else {
            dv.iter_mut()
                .zip(dw.iter_mut())
                .zip(v2.iter_mut().zip(w2.iter_mut()))
                .enumerate()
                .map(|(i, ((d, e), (a, b)))| one(i, (d, e, a, b)))
                .fold(0.0, f64::max)
        };
        std::mem::swap(v1, v2);
        std::mem::swap(w1, w2);
        *reach = self.since_eval.abs() * vmax2.sqrt();
    }

    /// Adds to the position part of the acceleration the drag towards the flow the other particles'
    /// forces on the fluid induce (see [`crate::field::hydro`]): γ_i Σ_j Ω_ij f_j. A particle pushes on the
    /// fluid with its drag, f_j = F_j − m_j a_j: F_j its non-hydrodynamic force at this evaluation,
    /// recovered from the position part as m_eff (a − γ u) (the constant part holds γ u for the fluid's own
    /// velocity u), less its inertial force, estimated from the velocity change since the last evaluation
    /// over the time it was kicked for (none at the first).
    fn add_hydrodynamic_interactions(&mut self, p: &Particles, field: &ForceField, coef: &Coefficients) {
        let Some(fluid) = &field.fluid else { return };
        let n = p.len();
        self.hydro_force.clear();
        self.hydro_force.extend((0..n).map(|j| (self.acc[j] - coef.drag_rate[j] * fluid.velocity) / coef.inv_mass[j]));
        if self.hydro_vel.len() == n && self.kicked != 0.0 {
            for ((f, (v, v0)), im) in
                self.hydro_force.iter_mut().zip(p.vel.iter().zip(&self.hydro_vel)).zip(&coef.inv_mass)
            {
                *f -= (*v - *v0) / (self.kicked * *im);
            }
        }
        self.hydro_vel.clear();
        self.hydro_vel.extend_from_slice(&p.vel);
        self.hydro_flow.resize(n, DVec3::ZERO);
        let (force, induced) = (&self.hydro_force, &mut self.hydro_flow);
        crate::field::hydro::induced_velocities(&p.pos, &p.radius, force, fluid.viscosity, induced);
        for ((a, u), g) in self.acc.iter_mut().zip(induced.iter()).zip(&coef.drag_rate) {
            *a += *g * *u;
        }
    }

    /// Adds the body forces of `field` at time `t`: each force, over the mass, to the position part of
    /// the acceleration, and each torque to the torque buffer (which the kicks apply to the spins).
    fn add_body_forces(&mut self, p: &Particles, field: &ForceField, coef: &Coefficients, t: f64) {
        let n = p.len();
        self.body_force.clear();
        self.body_force.resize(n, DVec3::ZERO);
        self.body_torque.clear();
        self.body_torque.resize(n, DVec3::ZERO);
        for b in &field.body {
            b.add(p, t, &mut self.body_force, &mut self.body_torque);
        }
        // `acc` holds the position part: `position_dependent` is true with body forces.
        for ((a, f), im) in self.acc.iter_mut().zip(&self.body_force).zip(&coef.inv_mass) {
            *a += *f * *im;
        }
        for i in 0..n {
            let q = self.body_torque[i];
            if q == DVec3::ZERO {
                continue;
            }
            if self.has_force[i] {
                self.torque[i] += q;
            } else {
                (self.force[i], self.torque[i], self.has_force[i]) = (DVec3::ZERO, q, true);
            }
        }
    }

    /// `values` (forces or torques) with zero where the particle has no contact force.
    fn masked(&self, values: &[DVec3]) -> Vec<DVec3> {
        values.iter().zip(&self.has_force).map(|(v, &has)| if has { *v } else { DVec3::ZERO }).collect()
    }

    /// The position part of the acceleration at the last evaluation, m/s².
    fn base<'a>(&'a self, coef: &'a Coefficients) -> &'a [DVec3] {
        if self.acc.is_empty() { &coef.const_acc } else { &self.acc }
    }

    /// Writes the whole acceleration at the last evaluation, velocity part excluded, into `out` (m/s²).
    fn total(&self, coef: &Coefficients, out: &mut Vec<DVec3>) {
        let base = self.base(coef);
        out.clear();
        if self.force.is_empty() {
            out.extend_from_slice(base);
        } else {
            let force = self.masked(&self.force);
            out.extend(base.iter().zip(&force).zip(&coef.inv_mass).map(|((a, f), im)| *a + *f * *im));
        }
    }

    /// `x += v h`, remembering the drifted time. With contacts, the neighbour list's rebuild test is
    /// done in the same pass (see [`Contacts::drift`]).
    fn drift(&mut self, p: &mut Particles, contacts: Option<&mut Contacts>, h: f64) {
        match contacts {
            Some(c) => c.drift(&mut p.pos, &p.vel, h),
            None => drift(&mut p.pos, &p.vel, h),
        }
        self.since_eval += h;
    }

    /// Applies the films between particle pairs to the kick just done ([`Buffers::kick_drift`], which saved
    /// the velocities before it in `v_before`), as the implicit midpoint rule has them
    /// ([`crate::field::lubrication::apply_pair_films`]), and corrects the positions the pass drifted by the
    /// velocity change times `drift_h` (twice that for the look-ahead positions).
    fn apply_pair_films(
        &mut self,
        p: &mut Particles,
        coef: &Coefficients,
        contacts: Option<&Contacts>,
        (kick_h, drift_h): (f64, f64),
    ) {
        self.dv.resize(p.len(), DVec3::ZERO);
        crate::field::lubrication::apply_pair_films(
            &self.pair_films,
            &self.v_before,
            &mut p.vel,
            &coef.inv_mass,
            &coef.drag_rate,
            kick_h,
            &mut self.dv,
        );
        let ahead = self.ahead.len() == p.len();
        for i in 0..p.len() {
            p.pos[i] += self.dv[i] * drift_h;
            if ahead {
                self.ahead[i] += self.dv[i] * (2.0 * drift_h);
            }
        }
        // The look-ahead rebuild test predates the correction: redo it on the corrected positions.
        if ahead && let Some(c) = contacts {
            self.ahead_far = c.neighbor_list().needs_rebuild(&self.ahead);
        }
    }

    /// Leapfrog kick of `v` (and `ω` when there are contacts) by `kick_h`, then `x += v drift_h` in the
    /// same pass over the particles (`drift_h = 0`: no drift). The first kick after an evaluation also
    /// completes the contact forces with the pairs' second-particle shares (see [`Contacts::shares`]) and
    /// stores them, so the evaluation needs no pass of its own for it. For granular systems, returns
    /// whether every particle ends finite and inside `domain` (checked in the same pass); `None` otherwise.
    ///
    /// With `look_ahead` (leapfrog-dkd with contacts), the pass also drifts each particle by `drift_h`
    /// once more and leaves those positions in `ahead`, with the neighbour list's rebuild test on them in
    /// `ahead_far`: the next step's first drift is then done (see [`Integrator::step`]). With films between
    /// particle pairs, [`Buffers::apply_pair_films`] then corrects the kick.
    fn kick_drift(
        &mut self,
        p: &mut Particles,
        coef: &Coefficients,
        contacts: Option<&Contacts>,
        (kick_h, drift_h): (f64, f64),
        domain: Option<(DVec3, DVec3)>,
        look_ahead: bool,
    ) -> Option<bool> {
        // The films between particle pairs correct the kick afterwards, from the velocities before it.
        let films = !self.pair_films.is_empty();
        if films {
            self.v_before.clear();
            self.v_before.extend_from_slice(&p.vel);
        }
        let base = match (self.acc.is_empty(), coef.uniform_acc) {
            (true, Some(a)) => Base::Uniform(a),
            (true, None) => Base::Each(&coef.const_acc),
            (false, _) => Base::Each(&self.acc),
        };
        let shares = if self.complete { None } else { contacts.map(Contacts::shares) };
        self.complete = true;
        let (lo, hi) = domain.unwrap_or((DVec3::NEG_INFINITY, DVec3::INFINITY));
        // The rebuild test of the look-ahead positions, against the list's build positions.
        let reference = contacts.filter(|_| look_ahead).and_then(|c| c.neighbor_list().rebuild_reference(p.len()));
        let look_ahead = reference.is_some();
        let (x0, limit) = reference.unwrap_or((&[], 0.0));
        let film = if self.film_on { &self.film[..] } else { &[][..] };
        let k = Kick { base, coef, film, kick_h, drift_h, lo, hi, x0, limit };
        if drift_h != 0.0 {
            self.since_eval += drift_h;
        }
        self.kicked += kick_h;
        // The choices are made once, here: each combination is its own loop. The granular pass kicks the
        // spins too: with contacts, or with body forces (whose torques are in the buffers).
        let healthy = if contacts.is_some() || !self.torque.is_empty() {
            if look_ahead {
                self.ahead.resize(p.len(), DVec3::ZERO);
            }
            let ahead = if look_ahead { &mut self.ahead[..] } else { &mut [][..] };
            self.work.resize(p.len(), 0.0);
            let a = (&mut p.pos[..], &mut p.vel[..], &mut p.omega[..], &mut self.force[..], &mut self.torque[..]);
            let has = (&mut self.has_force[..], &mut self.work[..]);
            let (ok, far) = match (shares, drift_h != 0.0, look_ahead) {
                (Some(sh), _, true) => blocks(a, has, ahead, |i0, b| k.pass::<true, true>(i0, b, Some(sh))),
                (None, _, true) => blocks(a, has, ahead, |i0, b| k.pass::<true, true>(i0, b, None)),
                (Some(sh), true, _) => blocks(a, has, ahead, |i0, b| k.pass::<true, false>(i0, b, Some(sh))),
                (Some(sh), false, _) => blocks(a, has, ahead, |i0, b| k.pass::<false, false>(i0, b, Some(sh))),
                (None, true, _) => blocks(a, has, ahead, |i0, b| k.pass::<true, false>(i0, b, None)),
                (None, false, _) => blocks(a, has, ahead, |i0, b| k.pass::<false, false>(i0, b, None)),
            };
            self.ahead_far = far;
            if look_ahead {
                // `ahead` now holds x_{n+1} and `pos` the look-ahead positions: swap them back.
                std::mem::swap(&mut p.pos, &mut self.ahead);
            } else {
                self.ahead.clear();
            }
            Some(ok)
        } else {
            for_particles(&mut p.pos, &mut p.vel, &mut p.omega, |i, x, v, _w| {
                *v = k.kick(i, *v, k.base.at(i));
                if drift_h != 0.0 {
                    *x += *v * drift_h;
                }
            });
            None
        };
        if films {
            self.apply_pair_films(p, coef, contacts, (kick_h, drift_h));
        }
        healthy
    }
}

/// The position part of the acceleration, m/s²: one value for all particles, or one each.
#[derive(Clone, Copy)]
enum Base<'a> {
    Uniform(DVec3),
    Each(&'a [DVec3]),
}

impl Base<'_> {
    #[inline(always)]
    fn at(&self, i: usize) -> DVec3 {
        match self {
            Base::Uniform(a) => *a,
            Base::Each(a) => a[i],
        }
    }
}

/// One kick (and drift) of every particle: the constants of the pass.
struct Kick<'a> {
    base: Base<'a>,
    coef: &'a Coefficients,
    /// The lubrication films' rate matrices (empty: none).
    film: &'a [glam::DMat3],
    kick_h: f64,
    drift_h: f64,
    /// Domain corners for the health check, m.
    lo: DVec3,
    hi: DVec3,
    /// Look-ahead only: the neighbour list's build positions (m) and its squared displacement limit (m²).
    x0: &'a [DVec3],
    limit: f64,
}

/// Mutable blocks of the arrays one kick pass updates: positions, velocities, angular velocities, contact
/// forces and torques.
type Block5<'a> = (&'a mut [DVec3], &'a mut [DVec3], &'a mut [DVec3], &'a mut [DVec3], &'a mut [DVec3]);

/// The same blocks of the per-particle flags "has a contact force" and of the contact work (J).
type Flags<'a> = (&'a mut [bool], &'a mut [f64]);

impl Kick<'_> {
    /// `v + h a` or its implicit-midpoint form when the particle feels drag or a magnetic field.
    #[inline(always)]
    fn kick(&self, i: usize, v: DVec3, a: DVec3) -> DVec3 {
        if self.coef.velocity_dependent {
            implicit_midpoint_kick(v, a, self.coef.drag_rate[i], self.coef.gyro[i], self.kick_h)
        } else {
            v + a * self.kick_h
        }
    }

    /// [`Kick::kick`], or its form with the lubrication film where particle `i` has one (`FILM`: some
    /// particle may; the choice is made once per block, so that the pass without films is unchanged).
    #[inline(always)]
    fn kick_with<const FILM: bool>(&self, i: usize, v: DVec3, a: DVec3) -> DVec3 {
        if FILM && self.film[i] != glam::DMat3::ZERO {
            let (g, w) = (self.coef.drag_rate[i], self.coef.gyro[i]);
            crate::field::lubrication::lubricated_kick(v, a, g, w, self.film[i], self.kick_h)
        } else {
            self.kick(i, v, a)
        }
    }

    /// [`Kick::granular`] with the film kicks when there are films.
    #[inline(always)]
    fn pass<const DRIFT: bool, const AHEAD: bool>(
        &self,
        i0: usize,
        b: (Block5<'_>, Flags<'_>, &mut [DVec3]),
        shares: Option<Shares<'_>>,
    ) -> (bool, bool) {
        if self.film.is_empty() {
            self.granular::<DRIFT, AHEAD, false>(i0, b, shares)
        } else {
            self.granular::<DRIFT, AHEAD, true>(i0, b, shares)
        }
    }

    /// Kicks (translation and rotation) and drifts the block of particles starting at `i0`, completing
    /// their contact forces first when `shares` is given; returns whether the block ends healthy (finite,
    /// inside the domain) and, with `AHEAD`, whether a look-ahead position is beyond the rebuild limit.
    /// With `AHEAD`, the drifted positions go to `ahead` and `x` receives them drifted once more.
    #[inline(always)]
    fn granular<const DRIFT: bool, const AHEAD: bool, const FILM: bool>(
        &self,
        i0: usize,
        ((x, v, w, f, q), (has, work), ahead): (Block5<'_>, Flags<'_>, &mut [DVec3]),
        shares: Option<Shares<'_>>,
    ) -> (bool, bool) {
        let n = x.len();
        let work = &mut work[..n];
        let (inv_mass, inv_inertia) = (&self.coef.inv_mass[i0..i0 + n], &self.coef.inv_inertia[i0..i0 + n]);
        let (v, w, f, q, has) = (&mut v[..n], &mut w[..n], &mut f[..n], &mut q[..n], &mut has[..n]);
        let (lo, hi) = (self.lo, self.hi);
        let (ahead, x0) = if AHEAD { (&mut ahead[..n], &self.x0[i0..i0 + n]) } else { (&mut [][..], &[][..]) };
        let mut far = false;
        const SIGN: u64 = 1 << 63;
        let (mut nonfinite, mut outside) = (0u64, 0u64);
        // Values stay in registers from one update to the next: re-reading an element just written
        // (in pieces of different widths) stalls on store forwarding.
        for k in 0..n {
            let mut touched = has[k];
            let (mut fk, mut qk) = if touched { (f[k], q[k]) } else { (DVec3::ZERO, DVec3::ZERO) };
            if let Some(sh) = &shares
                && sh.add(i0 + k, &mut fk, &mut qk)
            {
                (f[k], q[k], has[k]) = (fk, qk, true);
                touched = true;
            }
            // A particle without contact force is kicked by the field alone (no force, mass or spin
            // update to read).
            let (vk, wk) = if touched {
                let vk = self.kick_with::<FILM>(i0 + k, v[k], self.base.at(i0 + k) + fk * inv_mass[k]);
                let wk = w[k] + qk * inv_inertia[k] * self.kick_h;
                work[k] += 0.5 * self.kick_h * (fk.dot(v[k] + vk) + qk.dot(w[k] + wk));
                w[k] = wk;
                (vk, wk)
            } else {
                (self.kick_with::<FILM>(i0 + k, v[k], self.base.at(i0 + k)), w[k])
            };
            let xk = if DRIFT { x[k] + vk * self.drift_h } else { x[k] };
            v[k] = vk;
            if AHEAD {
                let next = xk + vk * self.drift_h;
                (ahead[k], x[k]) = (xk, next);
                far |= (next - x0[k]).length_squared() > self.limit;
            } else if DRIFT {
                x[k] = xk;
            }
            // Health in integer operations, which the compiler may reorder and vectorise (no mask per
            // particle): s · 0 is ±0 exactly when s = x + v + ω is finite, NaN otherwise (an overflow of
            // the sum is a false alarm, which the exact check of `System::health` then clears); x − lo
            // and hi − x have no sign bit inside the domain.
            let s = xk + vk + wk;
            let (z, below, above) = (s * 0.0, xk - lo, hi - xk);
            nonfinite |= z.x.to_bits() | z.y.to_bits() | z.z.to_bits();
            outside |= below.x.to_bits() | below.y.to_bits() | below.z.to_bits();
            outside |= above.x.to_bits() | above.y.to_bits() | above.z.to_bits();
        }
        (nonfinite & !SIGN == 0 && outside & SIGN == 0, far)
    }
}

/// Runs `body(first index, blocks)` over blocks of the arrays, in parallel for large systems, and
/// returns whether every block returned true (first) and whether any did (second). `ahead` is empty or
/// as long as the others.
fn blocks<F>((x, v, w, f, q): Block5<'_>, (has, work): Flags<'_>, ahead: &mut [DVec3], body: F) -> (bool, bool)
where
    F: Fn(usize, (Block5<'_>, Flags<'_>, &mut [DVec3])) -> (bool, bool) + Sync + Send,
{
    const BLOCK: usize = 1024;
    let reduce = |a: (bool, bool), b: (bool, bool)| (a.0 & b.0, a.1 | b.1);
    if parallel(x.len()) {
        // An empty `ahead` gives each block an empty slice.
        let ahead_block = if ahead.is_empty() { 0 } else { BLOCK };
        let mut ahead_blocks: Vec<&mut [DVec3]> = ahead.chunks_mut(ahead_block.max(1)).collect();
        ahead_blocks.resize_with(x.len().div_ceil(BLOCK), || &mut []);
        x.par_chunks_mut(BLOCK)
            .zip(v.par_chunks_mut(BLOCK))
            .zip(w.par_chunks_mut(BLOCK))
            .zip(f.par_chunks_mut(BLOCK))
            .zip(q.par_chunks_mut(BLOCK))
            .zip(has.par_chunks_mut(BLOCK).zip(work.par_chunks_mut(BLOCK)))
            .zip(ahead_blocks.into_par_iter())
            .enumerate()
            .map(|(b, ((((((x, v), w), f), q), flags), ahead))| body(b * BLOCK, ((x, v, w, f, q), flags, ahead)))
            .reduce(|| (true, false), reduce)
    } else {
        body(0, ((x, v, w, f, q), (has, work), ahead))
    }
}

impl Integrator {
    /// An integrator with time step `dt` (s). Fails unless `dt` is finite and positive.
    pub fn new(scheme: Scheme, dt: f64) -> Result<Self, ParamError> {
        ParamError::check_positive("time step dt", dt)?;
        Ok(Integrator { scheme, dt, buf: Buffers::default(), acc_at_step: None, ahead_at_step: None, domain: None })
    }

    /// Checks, in the last pass of each step, that every particle ends inside `domain` (min, max corners,
    /// m; infinite bounds allowed) and finite, so that [`System::health`] with the same domain need not
    /// scan the particles again.
    pub fn with_domain(mut self, domain: Option<(DVec3, DVec3)>) -> Self {
        self.domain = domain;
        self
    }

    /// The scheme.
    pub fn scheme(&self) -> Scheme {
        self.scheme
    }

    /// The time step, in s.
    pub fn dt(&self) -> f64 {
        self.dt
    }

    /// Follows a selection of the particles (`order[k]`: the old index of the particle now at k, each
    /// at most once, of `n_old`; those not listed were removed): the per-particle buffers follow them, so
    /// that leapfrog-dkd goes on exactly as if removed particles had never been there; leapfrog-kdk
    /// evaluates its first forces again (they held the removed particles' share). The look-ahead
    /// positions' rebuild test counted the old particles, so the next step drifts again from the current
    /// positions instead (the same operation, x + v Δt/2, so the same bits).
    pub(crate) fn select(&mut self, order: &[usize], n_old: usize) {
        fn take<T: Copy>(v: &mut Vec<T>, order: &[usize], n_old: usize) {
            if v.len() == n_old {
                *v = order.iter().map(|&i| v[i]).collect();
            } else {
                v.clear();
            }
        }
        let b = &mut self.buf;
        for v in [&mut b.acc, &mut b.force, &mut b.torque, &mut b.hydro_vel] {
            take(v, order, n_old);
        }
        // A removed particle takes the work done on it along.
        take(&mut b.work, order, n_old);
        for v in b.dash_vel.iter_mut().chain(b.dash_omega.iter_mut()) {
            take(v, order, n_old);
        }
        take(&mut b.has_force, order, n_old);
        b.ahead.clear();
        self.ahead_at_step = None;
        self.acc_at_step = None;
    }

    /// Follows a change of the forces between steps (gravity, a wall's velocity): the next step evaluates
    /// the forces again instead of reusing the last step's end-of-step ones (leapfrog-kdk), and drifts
    /// from the positions itself (leapfrog-dkd), so that its neighbour-list test is made afresh (a wall
    /// that changed velocity asks for a build).
    pub(crate) fn forces_changed(&mut self) {
        self.acc_at_step = None;
        self.ahead_at_step = None;
        self.buf.ahead.clear();
    }

    /// Follows an addition of particles: the next step evaluates every force and drifts from the
    /// current positions.
    pub(crate) fn particles_added(&mut self, n: usize) {
        self.buf.dash_known = 0;
        self.acc_at_step = None;
        self.ahead_at_step = None;
        self.buf.ahead.clear();
        // Per-particle buffers of the old count: those the next evaluation recomputes are dropped (so that
        // a checkpoint holds none of the wrong length); the contact work so far is kept, none for the new.
        let b = &mut self.buf;
        for v in [&mut b.acc, &mut b.force, &mut b.torque, &mut b.hydro_vel] {
            v.clear();
        }
        for v in b.dash_vel.iter_mut().chain(b.dash_omega.iter_mut()) {
            v.clear();
        }
        b.has_force.clear();
        if !b.work.is_empty() {
            b.work.resize(n, 0.0);
        }
    }

    /// With leapfrog-dkd and contacts, after a step: the next evaluation's positions the step left
    /// (`x + v Δt/2`, one per particle of `sys`) and the rebuild test done on them, for a distributed run
    /// to overwrite with another process's values (its ghosts', [`crate::decompose`]) and with the test's
    /// result agreed by all processes; `None` when the next step will drift from the positions itself.
    pub(crate) fn look_ahead_mut(&mut self, sys: &System) -> Option<(&mut [DVec3], &mut bool)> {
        let ready = self.ahead_at_step == Some(sys.steps) && self.buf.ahead.len() == sys.particles().len();
        ready.then_some((&mut self.buf.ahead[..], &mut self.buf.ahead_far))
    }

    /// The domain checked in the last pass of each step (see [`Integrator::with_domain`]), m.
    pub fn domain(&self) -> Option<(DVec3, DVec3)> {
        self.domain
    }

    /// Writes the integrator state (for a checkpoint).
    pub(crate) fn save(&self, w: &mut crate::codec::Writer) {
        w.f64(self.buf.since_eval);
        match self.acc_at_step {
            Some(s) => {
                w.u8(1);
                w.u64(s);
            }
            None => w.u8(0),
        }
        w.vec3s(&self.buf.acc);
        w.vec3s(&self.contact_forces());
        w.vec3s(&self.buf.masked(&self.buf.torque));
        w.vec3s(&self.buf.hydro_vel);
        w.f64(self.buf.kicked);
        for v in self.buf.dash_vel.iter().chain(&self.buf.dash_omega) {
            w.vec3s(v);
        }
        w.u8(self.buf.dash_known);
        w.f64(self.buf.dash_dt);
        // Format 6.
        w.f64s(&self.buf.work);
        w.u8(u8::from(self.buf.work_started));
        w.f64(self.buf.elastic_origin);
    }

    /// Reads the state written by `save` for `n` particles; `hydro` when the checkpoint holds the
    /// hydrodynamic interactions' velocity memory (format 5 on), `work` when it holds the contact work
    /// (format 6 on; before, the work counts from zero).
    pub(crate) fn load(
        &mut self,
        r: &mut crate::codec::Reader<'_>,
        n: usize,
        hydro: bool,
        work: bool,
    ) -> Result<(), crate::codec::CheckpointError> {
        self.buf.since_eval = r.f64()?;
        if !self.buf.since_eval.is_finite() {
            return Err(crate::codec::CheckpointError("integrator buffers: non-finite time".into()));
        }
        self.acc_at_step = if r.u8()? == 1 { Some(r.u64()?) } else { None };
        // Derived state, not saved: the first step after a restart drifts from the saved positions.
        (self.ahead_at_step, self.buf.ahead) = (None, Vec::new());
        let mut arrays = Vec::with_capacity(3);
        for _ in 0..3 {
            let v = r.vec3s()?;
            if !(v.is_empty() || v.len() == n) {
                return Err(crate::codec::CheckpointError("integrator buffers: particle count differs".into()));
            }
            if !v.iter().all(|x| x.is_finite()) {
                return Err(crate::codec::CheckpointError("integrator buffers: a non-finite force".into()));
            }
            arrays.push(v);
        }
        let mut it = arrays.into_iter();
        // What a checkpoint holds was written after a whole step: complete forces.
        self.buf.complete = true;
        self.buf.acc = it.next().unwrap_or_default();
        self.buf.force = it.next().unwrap_or_default();
        self.buf.torque = it.next().unwrap_or_default();
        if self.buf.force.len() != self.buf.torque.len() {
            return Err(crate::codec::CheckpointError("integrator buffers: force and torque differ".into()));
        }
        // As the uninterrupted run: a particle with no contact force takes the field-only kick.
        self.buf.has_force =
            self.buf.force.iter().zip(&self.buf.torque).map(|(f, q)| *f != DVec3::ZERO || *q != DVec3::ZERO).collect();
        (self.buf.hydro_vel, self.buf.kicked) = if hydro { (r.vec3s()?, r.f64()?) } else { (Vec::new(), 0.0) };
        for k in 0..4 {
            let v = if hydro { r.vec3s()? } else { Vec::new() };
            if !(v.is_empty() || v.len() == n) || !v.iter().all(|x| x.is_finite()) {
                return Err(crate::codec::CheckpointError("integrator buffers: bad dashpot velocities".into()));
            }
            if k < 2 {
                self.buf.dash_vel[k] = v;
            } else {
                self.buf.dash_omega[k - 2] = v;
            }
        }
        self.buf.dash_known = if hydro { r.u8()?.min(2) } else { 0 };
        self.buf.dash_dt = if hydro { r.f64()? } else { 0.0 };
        if !(self.buf.hydro_vel.is_empty() || self.buf.hydro_vel.len() == n)
            || !self.buf.hydro_vel.iter().all(|v| v.is_finite())
            || !self.buf.kicked.is_finite()
        {
            return Err(crate::codec::CheckpointError("integrator buffers: bad hydrodynamic velocities".into()));
        }
        (self.buf.work, self.buf.work_started, self.buf.elastic_origin) =
            if work { (r.f64s()?, r.u8()? == 1, r.f64()?) } else { (Vec::new(), false, 0.0) };
        if !(self.buf.work.is_empty() || self.buf.work.len() == n)
            || !self.buf.work.iter().all(|w| w.is_finite())
            || !self.buf.elastic_origin.is_finite()
        {
            return Err(crate::codec::CheckpointError("integrator buffers: bad contact work".into()));
        }
        Ok(())
    }

    /// The work the contact forces and torques did on the particles since the start of the run, J (body
    /// torques included, which share the contact torques' buffer): each kick adds, per particle,
    /// F · (v + v′)/2 Δt + T · (ω + ω′)/2 Δt, the part of that kick's kinetic energy change (exactly, for
    /// an explicit kick) the contacts gave. Summed in particle order, so the same bits for any thread
    /// count. A removed particle takes its share along (the dissipated energy keeps it). With walls at rest
    /// and no cohesion, minus this
    /// less the elastic energy stored in the contacts ([`crate::System::elastic_energy`]) is the energy
    /// the dashpots and friction dissipated; a moving wall's work enters it too.
    pub fn contact_work(&self) -> f64 {
        self.buf.work.iter().sum()
    }

    /// The energy the dashpots and friction dissipated since the first step (J): the contacts' elastic
    /// energy then, less their elastic energy now ([`System::elastic_energy`]), less the work they did
    /// ([`Integrator::contact_work`]). With it the energy balance K + U + E_el + D is constant to the
    /// scheme's order (walls at rest, no cohesion, no drag; docs/GRANULAR.md, "Energy balance"). Zero before
    /// the first step; after a resume from a checkpoint older than format 6, counted from the restart.
    pub fn dissipated_energy(&self, sys: &System) -> f64 {
        self.energy(sys).dissipated
    }

    /// The energy balance of `sys` now (J): kinetic, potential, elastic and dissipated, the contacts
    /// walked once.
    pub fn energy(&self, sys: &System) -> Energy {
        let p = sys.particles();
        let elastic = sys.elastic_energy(self.buf.since_eval);
        let dissipated = if self.buf.work_started {
            self.buf.elastic_origin - elastic - self.contact_work() - self.buf.removed_account
        } else {
            0.0
        };
        Energy {
            kinetic: p.kinetic_energy(),
            rotational: p.rotational_energy(),
            potential: sys.potential_energy(),
            elastic,
            dissipated,
        }
    }

    /// The time since the last force evaluation, s: after a step, half a step with leapfrog-dkd (its
    /// evaluation is at the midpoint), none with leapfrog-kdk.
    pub fn since_evaluation(&self) -> f64 {
        self.buf.since_eval
    }

    /// Contact force on each particle at the last force evaluation, in N (empty without contacts).
    pub fn contact_forces(&self) -> Vec<DVec3> {
        self.buf.masked(&self.buf.force)
    }

    /// Contact torque on each particle at the last force evaluation, in N·m (empty without contacts).
    pub fn contact_torques(&self) -> Vec<DVec3> {
        self.buf.masked(&self.buf.torque)
    }

    /// Starts the energy account (the contacts' elastic energy at the first step), if not yet started:
    /// done by the first step, or before a run is shared among processes, from the whole system.
    pub(crate) fn start_account(&mut self, sys: &System) {
        if !self.buf.work_started {
            self.buf.elastic_origin = sys.elastic_energy(self.buf.since_eval);
            self.buf.work_started = true;
        }
    }

    /// The dissipated energy, J, when the account has started (`None` before the first step): what
    /// [`Integrator::keep_dissipated`] keeps across a removal of particles.
    pub(crate) fn dissipated_if_counted(&self, sys: &System) -> Option<f64> {
        self.buf.work_started.then(|| self.dissipated_energy(sys))
    }

    /// After particles were removed from `sys`: puts what they took out of the account (their work, their
    /// contacts' elastic energy) into the account's removed share, so that the dissipated energy is
    /// `before` (J) again, to round-off.
    pub(crate) fn keep_dissipated(&mut self, sys: &System, before: f64) {
        let now = self.dissipated_energy(sys);
        self.buf.removed_account += now - before;
    }

    /// The removed particles' share of the energy account, J (see [`Integrator::keep_dissipated`]).
    pub(crate) fn removed_account(&self) -> f64 {
        self.buf.removed_account
    }

    /// Sets the removed particles' share of the energy account (a checkpoint's), J.
    pub(crate) fn set_removed_account(&mut self, e: f64) {
        self.buf.removed_account = e;
    }

    /// The work the contacts did on each particle since the start, J (empty before the first step).
    pub(crate) fn work(&self) -> &[f64] {
        &self.buf.work
    }

    /// Sets the work done on particle `i` (one handed over from another process), J; nothing before
    /// the first step.
    pub(crate) fn set_work(&mut self, i: usize, work: f64) {
        if let Some(w) = self.buf.work.get_mut(i) {
            *w = work;
        }
    }

    /// Advances `sys` by one time step.
    pub fn step(&mut self, sys: &mut System) {
        self.start_account(sys);
        let h = self.dt;
        let (step_index, t) = (sys.steps, sys.time);
        let (p, field, coef, mut contacts) = sys.parts_mut();
        let rotation = contacts.is_some() || !field.body.is_empty();
        let b = &mut self.buf;
        b.extrapolate = matches!(self.scheme, Scheme::LeapfrogDkd | Scheme::LeapfrogKdk);
        if b.dash_dt != h {
            (b.dash_known, b.dash_dt) = (0, h);
        }
        let domain = self.domain;
        // Whether the state after the step is finite and inside the domain, when the last pass found out.
        let mut healthy = None;
        // Whether the buffers hold the next step's first drift (leapfrog-dkd with contacts).
        let mut ahead = false;
        match self.scheme {
            Scheme::Euler | Scheme::Trapezoid => {
                b.evaluate(p, field, coef, contacts.as_deref_mut(), t);
                if let Some(c) = contacts.as_deref() {
                    c.add_shares(&mut b.force, &mut b.torque, &mut b.has_force);
                    b.complete = true;
                }
                let mut total = std::mem::take(&mut b.total);
                b.total(coef, &mut total);
                add_velocity_part(&mut total, &p.vel, coef);
                if b.film_on {
                    // Explicit, as the whole force of these schemes.
                    for ((a, m), v) in total.iter_mut().zip(&b.film).zip(&p.vel) {
                        *a -= *m * *v;
                    }
                }
                for f in &b.pair_films {
                    let force = f.coef * (p.vel[f.i] - p.vel[f.j]).dot(f.n) * f.n;
                    total[f.i] -= force * coef.inv_mass[f.i];
                    total[f.j] += force * coef.inv_mass[f.j];
                }
                // The contacts' share of the kick's kinetic energy change, as the leapfrogs' pass adds it.
                let mut work = std::mem::take(&mut b.work);
                work.resize(p.len(), 0.0);
                // Taken out for the loops (the drift borrows the buffers), put back after.
                let (force, has) = (std::mem::take(&mut b.force), std::mem::take(&mut b.has_force));
                let mut add_work = |i: usize, v: DVec3, v_new: DVec3| {
                    if let (Some(f), Some(true)) = (force.get(i), has.get(i)) {
                        work[i] += 0.5 * h * f.dot(v + v_new);
                    }
                };
                if self.scheme == Scheme::Euler {
                    b.drift(p, None, h);
                    rotate(p, h);
                    for (i, (v, a)) in p.vel.iter_mut().zip(&total).enumerate() {
                        let v_new = *v + *a * h;
                        add_work(i, *v, v_new);
                        *v = v_new;
                    }
                    b.kicked += h;
                } else {
                    // The orientation turns by the mean spin, as the position moves by the mean velocity
                    // (half a step with each, the same to second order).
                    rotate(p, 0.5 * h);
                    for (i, ((x, v), a)) in p.pos.iter_mut().zip(p.vel.iter_mut()).zip(&total).enumerate() {
                        let v_new = *v + *a * h;
                        add_work(i, *v, v_new);
                        *x += 0.5 * (*v + v_new) * h;
                        *v = v_new;
                    }
                    b.since_eval += h;
                    b.kicked += h;
                }
                if rotation {
                    // The torque where the last evaluation left one (no copy of the masked buffer).
                    let torques = b.torque.iter().zip(&has).map(|(q, &on)| if on { *q } else { DVec3::ZERO });
                    for (i, ((w, q), ii)) in p.omega.iter_mut().zip(torques).zip(&coef.inv_inertia).enumerate() {
                        let w_new = *w + q * *ii * h;
                        work[i] += 0.5 * h * q.dot(*w + w_new);
                        *w = w_new;
                    }
                }
                (b.work, b.force, b.has_force) = (work, force, has);
                if self.scheme == Scheme::Trapezoid {
                    rotate(p, 0.5 * h);
                }
                // Keep the allocation for the next step.
                b.total = total;
            }
            Scheme::LeapfrogKdk => {
                if self.acc_at_step != Some(step_index) {
                    b.evaluate(p, field, coef, contacts.as_deref_mut(), t);
                }
                b.kick_drift(p, coef, contacts.as_deref(), (0.5 * h, h), None, false);
                rotate(p, h);
                b.evaluate(p, field, coef, contacts.as_deref_mut(), t + h);
                healthy = b.kick_drift(p, coef, contacts.as_deref(), (0.5 * h, 0.0), domain, false);
            }
            Scheme::LeapfrogDkd => {
                // The last step's kick already drifted the particles to x_{n+½} (in `ahead`) and did the
                // rebuild test there, unless the state is new to this integrator.
                match contacts.as_deref_mut() {
                    Some(c) if self.ahead_at_step == Some(step_index) && b.ahead.len() == p.len() => {
                        std::mem::swap(&mut p.pos, &mut b.ahead);
                        b.since_eval += 0.5 * h;
                        c.set_rebuild_due(b.ahead_far);
                    }
                    c => b.drift(p, c, 0.5 * h),
                }
                rotate(p, 0.5 * h);
                b.evaluate(p, field, coef, contacts.as_deref_mut(), t + 0.5 * h);
                healthy = b.kick_drift(p, coef, contacts.as_deref(), (h, 0.5 * h), domain, true);
                rotate(p, 0.5 * h);
                ahead = !b.ahead.is_empty();
            }
            Scheme::Yoshida4 => {
                let (w1, w0) = (YOSHIDA_W1 * h, YOSHIDA_W0 * h);
                b.drift(p, contacts.as_deref_mut(), 0.5 * w1);
                rotate(p, 0.5 * w1);
                let mut t_pos = t + 0.5 * w1;
                for (kick_h, drift_h) in [(w1, 0.5 * (w1 + w0)), (w0, 0.5 * (w0 + w1)), (w1, 0.5 * w1)] {
                    b.evaluate(p, field, coef, contacts.as_deref_mut(), t_pos);
                    healthy = b.kick_drift(p, coef, contacts.as_deref(), (kick_h, drift_h), domain, false);
                    rotate(p, drift_h);
                    t_pos += drift_h;
                }
            }
        }
        if let Some(iface) = &field.interface {
            // Floating particles: back to the interface plane, without vertical velocity (and the
            // look-ahead positions of leapfrog-dkd with them).
            let ahead_ok = ahead && b.ahead.len() == p.len();
            for i in 0..p.len() {
                if iface.floats(p.id[i]) {
                    p.pos[i].z = iface.height;
                    p.vel[i].z = 0.0;
                    if ahead_ok {
                        b.ahead[i].z = iface.height;
                    }
                }
            }
        }
        if let Some(c) = contacts {
            // Servo walls: their velocity for the next step, from this step's contacts.
            c.update_servos(h);
        }
        sys.checked = healthy.map(|ok| (domain, ok));
        sys.steps += 1;
        sys.time += h;
        self.acc_at_step = (self.scheme == Scheme::LeapfrogKdk).then_some(sys.steps);
        self.ahead_at_step = ahead.then_some(sys.steps);
    }
}

/// The energy balance of a system (J; [`Integrator::energy`]): its [`Energy::total`] is constant to the
/// scheme's order for dry granular systems with walls at rest (docs/GRANULAR.md, "Energy balance").
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Energy {
    /// Translational kinetic energy.
    pub kinetic: f64,
    /// Rotational kinetic energy.
    pub rotational: f64,
    /// Potential energy of the fields ([`System::potential_energy`]).
    pub potential: f64,
    /// Elastic energy stored in the contacts ([`System::elastic_energy`]).
    pub elastic: f64,
    /// Energy the dashpots and friction dissipated ([`Integrator::dissipated_energy`]).
    pub dissipated: f64,
}

impl Energy {
    /// Kinetic + potential + elastic + dissipated, J.
    pub fn total(&self) -> f64 {
        self.kinetic + self.rotational + self.potential + self.elastic + self.dissipated
    }
}

pub use crate::par::{PARALLEL_MIN, parallel};

/// Runs `f(i, &mut a[i])` for every particle, in parallel for large systems.
fn per_particle<F: Fn(usize, &mut DVec3) + Sync + Send>(a: &mut [DVec3], f: F) {
    if parallel(a.len()) {
        a.par_iter_mut().enumerate().with_min_len(1024).for_each(|(i, x)| f(i, x));
    } else {
        a.iter_mut().enumerate().for_each(|(i, x)| f(i, x));
    }
}

/// Runs `f(i, &mut x[i], &mut v[i], &mut w[i])` for every particle, in parallel for large systems.
fn for_particles<F>(x: &mut [DVec3], v: &mut [DVec3], w: &mut [DVec3], f: F)
where
    F: Fn(usize, &mut DVec3, &mut DVec3, &mut DVec3) + Sync + Send,
{
    if parallel(x.len()) {
        x.par_iter_mut()
            .zip(v.par_iter_mut())
            .zip(w.par_iter_mut())
            .enumerate()
            .with_min_len(1024)
            .for_each(|(i, ((x, v), w))| f(i, x, v, w));
    } else {
        x.iter_mut().zip(v.iter_mut()).zip(w.iter_mut()).enumerate().for_each(|(i, ((x, v), w))| f(i, x, v, w));
    }
}

/// Turns every tracked orientation by its particle's angular velocity over `h` (s): q ← R(ω h) q, the
/// exact rotation for a constant ω, as `x += v h` is the exact motion for a constant v (nothing without
/// tracked orientations).
fn rotate(p: &mut Particles, h: f64) {
    if p.orient.is_empty() {
        return;
    }
    for (q, w) in p.orient.iter_mut().zip(&p.omega) {
        *q = (glam::DQuat::from_scaled_axis(*w * h) * *q).normalize();
    }
}

/// `x += v h` for every particle.
fn drift(pos: &mut [DVec3], vel: &[DVec3], h: f64) {
    per_particle(pos, |i, x| *x += vel[i] * h);
}

/// Adds the velocity-linear part `L(v)` to `acc` (explicit schemes).
fn add_velocity_part(acc: &mut [DVec3], vel: &[DVec3], coef: &Coefficients) {
    if !coef.velocity_dependent {
        return;
    }
    for i in 0..acc.len() {
        acc[i] += velocity_acceleration(vel[i], coef.drag_rate[i], coef.gyro[i]);
    }
}

/// Solves `v' = v + h [a − γ w + w × Ω]` with `w = (v + v')/2` exactly.
///
/// With `s = v + a h/2`, `c = 1 + γh/2`, `t = Ω h/2`, the mid-step velocity solves `(c I + [t]×) w = s`,
/// whose inverse is `w = (c s − t × s + (t·s) t / c) / (c² + |t|²)`; then `v' = 2w − v`.
#[inline]
pub fn implicit_midpoint_kick(v: DVec3, a: DVec3, drag_rate: f64, gyro: DVec3, h: f64) -> DVec3 {
    let s = v + 0.5 * h * a;
    let c = 1.0 + 0.5 * h * drag_rate;
    let t = 0.5 * h * gyro;
    let w = (c * s - t.cross(s) + (t.dot(s) / c) * t) / (c * c + t.length_squared());
    2.0 * w - v
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn scheme_ids_round_trip_and_unknown_lists_valid_ids() {
        for s in Scheme::ALL {
            assert_eq!(s.id().parse::<Scheme>().unwrap(), s);
        }
        let err = "rk4".parse::<Scheme>().unwrap_err().to_string();
        assert_eq!(err, "invalid scheme 'rk4': valid ids: euler, trapezoid, leapfrog-kdk, leapfrog-dkd, yoshida4");
    }

    #[test]
    fn yoshida_weights_sum_to_one_and_cancel_third_order() {
        assert!((2.0 * YOSHIDA_W1 + YOSHIDA_W0 - 1.0).abs() < 1e-15);
        assert!((2.0 * YOSHIDA_W1.powi(3) + YOSHIDA_W0.powi(3)).abs() < 1e-14);
    }

    #[test]
    fn implicit_midpoint_kick_solves_its_equation() {
        let (v, a, g, om, h) =
            (DVec3::new(1.0, -2.0, 0.5), DVec3::new(0.3, 0.1, -9.0), 3.0, DVec3::new(0.2, -1.0, 4.0), 0.7);
        let v1 = implicit_midpoint_kick(v, a, g, om, h);
        let w = 0.5 * (v + v1);
        let residual = v1 - v - h * (a - g * w + w.cross(om));
        assert!(residual.length() < 1e-13, "{residual}");
    }

    #[test]
    fn boris_rotation_preserves_speed_without_electric_field() {
        let v = DVec3::new(3.0, 4.0, 1.0);
        let v1 = implicit_midpoint_kick(v, DVec3::ZERO, 0.0, DVec3::new(0.0, 0.0, 50.0), 0.3);
        assert!((v1.length() - v.length()).abs() < 1e-13);
        assert!((v1.z - v.z).abs() < 1e-15);
    }
}
