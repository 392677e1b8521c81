//! Exact solutions the schemes are checked against.

use glam::{DQuat, DVec3};

/// Free fall under uniform gravity `g` (m/s², downwards): height (m) and upward velocity (m/s) at time `t`
/// (s) from height `z0` with upward velocity `v0`.
pub fn free_fall(z0: f64, v0: f64, g: f64, t: f64) -> (f64, f64) {
    (z0 + v0 * t - 0.5 * g * t * t, v0 - g * t)
}

/// A sphere released at rest in a viscous fluid, in the Stokes regime.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Sinking {
    /// Terminal velocity v_t = 2(ρ_p − ρ_f) g R² / (9 μ), in m/s (positive downwards).
    pub v_terminal: f64,
    /// Relaxation time τ = m_eff / (6π μ R), in s.
    pub tau: f64,
}

impl Sinking {
    /// The exact solution for radius `r` (m), particle density `rho_p` and fluid density `rho_f` (kg/m³),
    /// viscosity `mu` (Pa·s), gravity `g` (m/s²), with or without added mass ½ ρ_f V.
    pub fn new(r: f64, rho_p: f64, rho_f: f64, mu: f64, g: f64, added_mass: bool) -> Self {
        let volume = 4.0 / 3.0 * std::f64::consts::PI * r.powi(3);
        let m_eff = rho_p * volume + if added_mass { 0.5 * rho_f * volume } else { 0.0 };
        Sinking {
            v_terminal: 2.0 * (rho_p - rho_f) * g * r * r / (9.0 * mu),
            tau: m_eff / (6.0 * std::f64::consts::PI * mu * r),
        }
    }

    /// Downward speed v(t) = v_t (1 − e^(−t/τ)), in m/s.
    pub fn velocity(&self, t: f64) -> f64 {
        -self.v_terminal * (-t / self.tau).exp_m1()
    }

    /// Depth below the release point, v_t (t − τ (1 − e^(−t/τ))), in m.
    pub fn depth(&self, t: f64) -> f64 {
        self.v_terminal * (t + self.tau * (-t / self.tau).exp_m1())
    }
}

/// Damped harmonic oscillator `x'' + 2ζω x' + ω² x = 0`, underdamped (ζ < 1).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct DampedOscillator {
    /// Natural angular frequency ω, in rad/s.
    pub omega: f64,
    /// Damping ratio ζ (0 ≤ ζ < 1).
    pub zeta: f64,
    /// Initial position, in m.
    pub x0: f64,
    /// Initial velocity, in m/s.
    pub v0: f64,
}

impl DampedOscillator {
    /// Position (m) and velocity (m/s) at time `t` (s).
    pub fn state(&self, t: f64) -> (f64, f64) {
        let (w, z) = (self.omega, self.zeta);
        let wd = w * (1.0 - z * z).sqrt();
        let decay = (-z * w * t).exp();
        let (s, c) = (wd * t).sin_cos();
        let b = (self.v0 + z * w * self.x0) / wd;
        let x = decay * (self.x0 * c + b * s);
        let v = decay * ((-z * w) * (self.x0 * c + b * s) + (-self.x0 * wd * s + b * wd * c));
        (x, v)
    }
}

/// A point charge in uniform, static electric and magnetic fields: exact helix and cycloid motion.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ChargeInFields {
    /// Initial position, in m.
    pub x0: DVec3,
    /// Initial velocity, in m/s.
    pub v0: DVec3,
    /// Charge over mass q/m, in C/kg.
    pub q_over_m: f64,
    /// Electric field, in V/m.
    pub e: DVec3,
    /// Magnetic field, in T.
    pub b: DVec3,
}

impl ChargeInFields {
    /// Position (m) and velocity (m/s) at time `t` (s).
    ///
    /// In the frame drifting at `v_d = E × B / B²` the charge feels only `E∥` (along B) and rotates about B
    /// at the cyclotron rate `Ω = qB/m`; with `B = 0` it is uniformly accelerated by `qE/m`.
    pub fn state(&self, t: f64) -> (DVec3, DVec3) {
        let b2 = self.b.length_squared();
        if b2 == 0.0 {
            let a = self.q_over_m * self.e;
            return (self.x0 + self.v0 * t + 0.5 * a * t * t, self.v0 + a * t);
        }
        let n = self.b / b2.sqrt();
        let omega = self.q_over_m * b2.sqrt(); // signed: Ω = ω n
        let v_drift = self.e.cross(self.b) / b2;
        let a_par = self.q_over_m * self.e.dot(n) * n;
        let u0 = self.v0 - v_drift;
        let u_par = u0.dot(n) * n;
        let e1 = u0 - u_par;
        let e2 = e1.cross(n);
        let (s, c) = (omega * t).sin_cos();
        let pos = self.x0 + (v_drift + u_par) * t + 0.5 * a_par * t * t + (e1 * s + e2 * (1.0 - c)) / omega;
        let vel = v_drift + u_par + a_par * t + e1 * c + e2 * s;
        (pos, vel)
    }
}

/// The exact orbit of a mobile charge repelled by a fixed charge: a branch of hyperbola (a straight line
/// for a head-on approach), with the time law of the repulsive Kepler problem.
///
/// With `κ = k q Q / m > 0`, specific energy `E = v0²/2 + κ/r0` and angular momentum `L = |r0 × v0|`:
/// semi-axis `a = κ / (2E)`, eccentricity `ε = √(1 + 2 E L² / κ²)`, `r = a (ε cosh F + 1)`, and
/// `√(κ/a³) (t − t_p) = ε sinh F + F` with `t_p` the time of closest approach.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CoulombOrbit {
    center: DVec3,
    a: f64,
    ecc: f64,
    mean_motion: f64,
    t_periapsis: f64,
    /// Unit vectors of the perifocal frame (towards periapsis, and along the motion at periapsis).
    ex: DVec3,
    ey: DVec3,
}

impl CoulombOrbit {
    /// The orbit through position `x0` (m) with velocity `v0` (m/s) at t = 0, around a fixed charge at
    /// `center` (m), with `kappa = k q Q / m` (m³/s², must be > 0: repulsion).
    pub fn new(center: DVec3, x0: DVec3, v0: DVec3, kappa: f64) -> Self {
        let r_vec = x0 - center;
        let r0 = r_vec.length();
        let energy = 0.5 * v0.length_squared() + kappa / r0;
        let l_vec = r_vec.cross(v0);
        let l2 = l_vec.length_squared();
        let a = kappa / (2.0 * energy);
        let ecc = (1.0 + 2.0 * energy * l2 / (kappa * kappa)).sqrt();
        let mean_motion = (kappa / a.powi(3)).sqrt();
        let cosh_f0 = ((r0 / a - 1.0) / ecc).max(1.0);
        let f0 = cosh_f0.acosh() * if r_vec.dot(v0) < 0.0 { -1.0 } else { 1.0 };
        let t_periapsis = -(ecc * f0.sinh() + f0) / mean_motion;
        let radial = r_vec / r0;
        let (ex, ey) = if l2 <= (1e-14 * r0 * v0.length()).powi(2) {
            (radial, DVec3::ZERO)
        } else {
            // Perifocal angle of the initial position, then rotate the radial direction back by it.
            let p0 = Self::perifocal(a, ecc, f0);
            let theta0 = p0.y.atan2(p0.x);
            let n = l_vec / l2.sqrt();
            let ex = DQuat::from_axis_angle(n, -theta0) * radial;
            (ex, n.cross(ex))
        };
        CoulombOrbit { center, a, ecc, mean_motion, t_periapsis, ex, ey }
    }

    fn perifocal(a: f64, ecc: f64, f: f64) -> DVec3 {
        DVec3::new(a * (f.cosh() + ecc), a * (ecc * ecc - 1.0).max(0.0).sqrt() * f.sinh(), 0.0)
    }

    /// Hyperbolic anomaly F at time `t`: solves ε sinh F + F = M by Newton's method, which converges
    /// monotonically from the lower bound asinh(M / (ε + 1)) since the function is odd, increasing and
    /// convex for F > 0.
    fn anomaly(&self, t: f64) -> f64 {
        let m = self.mean_motion * (t - self.t_periapsis);
        let (sign, m) = (m.signum(), m.abs());
        let mut f = (m / (self.ecc + 1.0)).asinh();
        for _ in 0..200 {
            let step = (self.ecc * f.sinh() + f - m) / (self.ecc * f.cosh() + 1.0);
            f -= step;
            if step.abs() <= 1e-15 * f.abs().max(1.0) {
                break;
            }
        }
        sign * f
    }

    /// Position (m) and velocity (m/s) at time `t` (s).
    pub fn state(&self, t: f64) -> (DVec3, DVec3) {
        let f = self.anomaly(t);
        let p = Self::perifocal(self.a, self.ecc, f);
        let dp_df = DVec3::new(self.a * f.sinh(), self.a * (self.ecc * self.ecc - 1.0).max(0.0).sqrt() * f.cosh(), 0.0);
        let df_dt = self.mean_motion / (self.ecc * f.cosh() + 1.0);
        let pos = self.center + p.x * self.ex + p.y * self.ey;
        let vel = (dp_df.x * self.ex + dp_df.y * self.ey) * df_dt;
        (pos, vel)
    }

    /// Distance of closest approach a (1 + ε), in m.
    pub fn r_min(&self) -> f64 {
        self.a * (1.0 + self.ecc)
    }

    /// Time of closest approach, in s.
    pub fn t_periapsis(&self) -> f64 {
        self.t_periapsis
    }

    /// Time at which an incoming charge is back at its initial distance (by symmetry 2 t_p), in s.
    pub fn t_return(&self) -> f64 {
        2.0 * self.t_periapsis
    }

    /// Angle between the initial velocity and the velocity when back at the initial distance, in rad.
    pub fn deflection(&self) -> f64 {
        let (_, v_in) = self.state(0.0);
        let (_, v_out) = self.state(self.t_return());
        angle_between(v_in, v_out)
    }
}

/// Angle between two vectors, in rad (in [0, π]), robust near 0 and π.
pub fn angle_between(a: DVec3, b: DVec3) -> f64 {
    a.cross(b).length().atan2(a.dot(b))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn damped_oscillator_satisfies_its_equation() {
        let o = DampedOscillator { omega: 1.3, zeta: 0.1, x0: 1.0, v0: 0.4 };
        let (x, v) = o.state(0.0);
        assert!((x - 1.0).abs() < 1e-15 && (v - 0.4).abs() < 1e-15);
        let (t, h) = (2.7, 1e-5);
        let (xp, vp) = o.state(t + h);
        let (xm, vm) = o.state(t - h);
        let (x, v) = o.state(t);
        assert!(((xp - xm) / (2.0 * h) - v).abs() < 1e-9);
        let acc = (vp - vm) / (2.0 * h);
        assert!((acc + 2.0 * o.zeta * o.omega * v + o.omega * o.omega * x).abs() < 1e-8);
    }

    #[test]
    fn charge_in_fields_satisfies_lorentz_equation() {
        let c = ChargeInFields {
            x0: DVec3::new(0.1, -0.2, 0.3),
            v0: DVec3::new(1.0, 2.0, -0.5),
            q_over_m: -1.7,
            e: DVec3::new(0.3, 1.0, 0.2),
            b: DVec3::new(0.2, -0.4, 1.1),
        };
        let (t, h) = (1.9, 1e-5);
        let (_, v) = c.state(t);
        let (xp, vp) = c.state(t + h);
        let (xm, vm) = c.state(t - h);
        assert!(((xp - xm) / (2.0 * h) - v).length() < 1e-8);
        let lorentz = c.q_over_m * (c.e + v.cross(c.b));
        assert!(((vp - vm) / (2.0 * h) - lorentz).length() < 1e-7);
        assert!((c.state(0.0).0 - c.x0).length() < 1e-15);
    }

    fn check_orbit(b: f64) {
        let kappa = 8.98755;
        let r0 = 1.0;
        let x0 = DVec3::new(-(r0 * r0 - b * b).sqrt(), b, 0.0);
        let v0 = DVec3::new(10.0, 0.0, 0.0);
        let orbit = CoulombOrbit::new(DVec3::ZERO, x0, v0, kappa);
        let (x, v) = orbit.state(0.0);
        assert!((x - x0).length() < 1e-12, "{x} vs {x0}");
        assert!((v - v0).length() < 1e-10, "{v} vs {v0}");
        for t in [0.03, 0.1, orbit.t_periapsis(), 0.17] {
            let h = 1e-6;
            let (x, v) = orbit.state(t);
            let (xp, vp) = orbit.state(t + h);
            let (xm, vm) = orbit.state(t - h);
            assert!(((xp - xm) / (2.0 * h) - v).length() < 1e-6);
            let acc = kappa * x / x.length().powi(3);
            assert!(((vp - vm) / (2.0 * h) - acc).length() < 1e-4, "t={t}");
        }
        let (xp, _) = orbit.state(orbit.t_periapsis());
        assert!((xp.length() - orbit.r_min()).abs() < 1e-12);
        let (xr, _) = orbit.state(orbit.t_return());
        assert!((xr.length() - r0).abs() < 1e-10);
    }

    #[test]
    fn coulomb_orbit_satisfies_newton_head_on_and_oblique() {
        check_orbit(0.0);
        check_orbit(0.3);
        check_orbit(0.9);
    }

    #[test]
    fn coulomb_deflection_matches_geometric_formula_and_rutherford_limit() {
        // Geometry of the hyperbola: at distance r0 the true anomaly is φ0 with cos φ0 = (p/r0 + 1)/ε and
        // the velocity makes the angle ψ = asin(b/r0) with the radius, so the deflection is |π − 2(φ0 + ψ)|.
        let kappa = 8.98755;
        for (r0, b) in [(1.0f64, 0.3f64), (1.0, 0.05), (1e4, 0.3)] {
            let x0 = DVec3::new(-(r0 * r0 - b * b).sqrt(), b, 0.0);
            let v0 = 10.0;
            let orbit = CoulombOrbit::new(DVec3::ZERO, x0, DVec3::new(v0, 0.0, 0.0), kappa);
            let energy = 0.5 * v0 * v0 + kappa / r0;
            let l = b * v0;
            let ecc = (1.0 + 2.0 * energy * l * l / (kappa * kappa)).sqrt();
            let p = l * l / kappa;
            let phi0 = ((p / r0 + 1.0) / ecc).acos();
            let psi = (b / r0).asin();
            let expected = (std::f64::consts::PI - 2.0 * (phi0 + psi)).abs();
            assert!((orbit.deflection() - expected).abs() < 1e-9, "{} vs {}", orbit.deflection(), expected);
            if r0 > 100.0 {
                // Rutherford: tan(Θ/2) = κ / (b v∞²), with v∞² = v0² + 2κ/r0 ≈ v0².
                let v_inf2 = v0 * v0 + 2.0 * kappa / r0;
                let rutherford = 2.0 * (kappa / (b * v_inf2)).atan();
                assert!((orbit.deflection() - rutherford).abs() < 1e-4);
            }
        }
    }

    #[test]
    fn sinking_velocity_tends_to_terminal() {
        let s = Sinking::new(1e-3, 7800.0, 1260.0, 1.41, 9.81, false);
        assert!((s.velocity(50.0 * s.tau) - s.v_terminal).abs() < 1e-15);
        assert_eq!(s.velocity(0.0), 0.0);
        let h = 1e-7;
        let t = 1.3 * s.tau;
        assert!(((s.depth(t + h) - s.depth(t - h)) / (2.0 * h) - s.velocity(t)).abs() < 1e-9);
    }
}

/// The arithmetic–geometric mean of `a` and `b` (> 0).
fn agm(mut a: f64, mut b: f64) -> f64 {
    for _ in 0..64 {
        let (a1, b1) = (0.5 * (a + b), (a * b).sqrt());
        if (a1 - b1).abs() <= 1e-16 * a1 {
            return a1;
        }
        (a, b) = (a1, b1);
    }
    a
}

/// The complete elliptic integral of the first kind K(k) = π / (2 AGM(1, √(1 − k²))), for 0 ≤ k < 1.
pub fn elliptic_k(k: f64) -> f64 {
    std::f64::consts::PI / (2.0 * agm(1.0, (1.0 - k * k).sqrt()))
}

/// The Jacobi elliptic function sn(u, k) for 0 ≤ k < 1, by the arithmetic–geometric mean and descending
/// Landen transformation (Abramowitz & Stegun 16.4).
pub fn jacobi_sn(u: f64, k: f64) -> f64 {
    if k == 0.0 {
        return u.sin();
    }
    let (mut a, mut b) = (vec![1.0], (1.0 - k * k).sqrt());
    let mut c = vec![k];
    while c.last().is_some_and(|&cn| cn.abs() > 1e-16) && a.len() < 64 {
        let an = *a.last().expect("non-empty");
        a.push(0.5 * (an + b));
        c.push(0.5 * (an - b));
        b = (an * b).sqrt();
    }
    let n = a.len() - 1;
    let mut phi = 2f64.powi(n as i32) * a[n] * u;
    for m in (1..=n).rev() {
        phi = 0.5 * (phi + (c[m] / a[m] * phi.sin()).asin());
    }
    phi.sin()
}

/// A rigid pendulum θ'' = −ω0² sin θ released at rest from θ0 (|θ0| < π): the magnetic dipole of moment m
/// in a uniform field B swings so, with ω0 = √(m B / I), θ the angle between moment and field.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Pendulum {
    /// Small-amplitude angular frequency ω0, in rad/s.
    pub omega0: f64,
    /// Initial angle θ0, in rad.
    pub theta0: f64,
}

impl Pendulum {
    /// θ(t), rad: sin(θ/2) = k sn(K(k) − ω0 t, k) with k = sin(θ0/2).
    pub fn angle(&self, t: f64) -> f64 {
        let k = (0.5 * self.theta0).sin();
        if k == 0.0 {
            return 0.0;
        }
        let kk = elliptic_k(k.abs());
        2.0 * (k * jacobi_sn(kk - self.omega0 * t, k.abs())).asin()
    }

    /// The period 4 K(k) / ω0, s.
    pub fn period(&self) -> f64 {
        4.0 * elliptic_k((0.5 * self.theta0).sin().abs()) / self.omega0
    }
}

#[cfg(test)]
mod pendulum_tests {
    use super::*;

    #[test]
    fn the_pendulum_solution_solves_its_equation_and_has_the_known_period() {
        let p = Pendulum { omega0: 2.0, theta0: 1.2 };
        assert!((p.angle(0.0) - 1.2).abs() < 1e-14);
        // θ'' = −ω0² sin θ, by central differences.
        for t in [0.1, 0.7, 1.9, 3.3] {
            let h = 1e-4;
            let dd = (p.angle(t + h) - 2.0 * p.angle(t) + p.angle(t - h)) / (h * h);
            assert!((dd + 4.0 * p.angle(t).sin()).abs() < 1e-6, "t {t}: {dd} vs {}", -4.0 * p.angle(t).sin());
        }
        // Periodic with 4K/ω0, and symmetric: θ(T/2) = −θ0.
        let t = p.period();
        assert!((p.angle(t) - 1.2).abs() < 1e-12 && (p.angle(0.5 * t) + 1.2).abs() < 1e-12);
        // K(sin 45°) = 1.854074677301372 (A&S table 17.1).
        assert!((elliptic_k(std::f64::consts::FRAC_1_SQRT_2) - 1.854_074_677_301_372).abs() < 1e-14);
    }
}
