//! Contact force laws between spheres, and between a sphere and a wall.
//!
//! Conventions for a contact between particle `i` and particle (or wall) `j`: `n` is the unit normal from
//! `j` to `i`, `δ > 0` the overlap, `R* = R_i R_j / (R_i + R_j)` and `m* = m_i m_j / (m_i + m_j)` (for a wall
//! `R* = R_i`, `m* = m_i`), `v = v_i − v_j` the relative velocity of the centres and `v_n = v · n`
//! (negative when approaching). The contact point lies at distance `r'_i = R_i − δ/2` from the centre of
//! `i` (and `r'_j` from `j`), so the relative velocity of the contact points is
//! `v_c = v − (r'_i ω_i + r'_j ω_j) × n`, with tangential part `v_t = v_c − (v_c · n) n`.
//!
//! **Hertz–Mindlin** (`hertz-mindlin`), as LIGGGHTS' `gran model hertz tangential history` defines it
//! (LIGGGHTS-PUBLIC documentation, `pair_style gran`; Di Renzo & Di Maio 2004; Tsuji et al. 1992):
//! - `F_n = k_n δ − γ_n v_n` along `n`, with `k_n = 4/3 E* √(R* δ)`, `S_n = 2 E* √(R* δ)` and
//!   `γ_n = −2 √(5/6) β √(S_n m*)`, `β = ln e / √(ln² e + π²)`;
//! - tangential spring `F_t = −k_t ξ` with `k_t = S_t = 8 G* √(R* δ)`, where the history `ξ` is
//!   projected on the current tangent plane and incremented by `v_t Δt` at each force evaluation; while
//!   `|k_t ξ| ≤ μ |F_n|` the damping `−γ_t v_t`, `γ_t = −2 √(5/6) β √(S_t m*)`, is added; beyond it the
//!   spring is truncated to the Coulomb limit (`ξ` rescaled so that `|k_t ξ| = μ |F_n|`) with no damping.
//!
//! **Linear spring–dashpot** (`hooke`, Cundall & Strack 1979): the same structure with constant `k_n` and
//! `k_t`, `γ_n = −2 β √(k_n m*)` (which gives exactly the restitution `e` for a linear spring) and
//! `γ_t = −2 β √(k_t m*)`. Unless given, `k_n` is derived from the material so that the peak overlap at a
//! characteristic impact speed `v_c` matches Hertz: `k_n = 16/15 √R* E* (15 m* v_c² / (16 √R* E*))^(1/5)`
//! (LIGGGHTS' `hooke` rule), and `k_t = 2/7 k_n` (equal normal and tangential periods for a solid sphere).
//!
//! **Cohesion** (optional, [`crate::cohesion`]): JKR replaces the Hertz normal force by the
//! Johnson–Kendall–Roberts one, with its hysteresis; SJKR adds LIGGGHTS' cohesion force `k A` to either law.
//!
//! **Rolling resistance** (optional, [`crate::rolling`]): a constant directional torque, or LIGGGHTS'
//! elastic–plastic spring EPSD2.

use glam::DVec3;

use crate::material::PairParams;
pub use crate::wall::Wall;

/// Which contact force law a scenario uses.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum ContactLaw {
    /// Hertz normal force and Mindlin tangential spring with history (LIGGGHTS' `hertz tangential history`).
    HertzMindlin,
    /// Linear spring–dashpot with tangential history.
    Hooke {
        /// Normal stiffness, in N/m (derived from the materials when `None`).
        kn: Option<f64>,
        /// Tangential stiffness, in N/m (2/7 of the normal stiffness when `None`).
        kt: Option<f64>,
        /// Characteristic impact speed used to derive `kn`, in m/s.
        characteristic_velocity: f64,
    },
}

/// Which cohesion a scenario's contacts have (see [`crate::cohesion`]).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum Cohesion {
    /// No cohesion.
    #[default]
    None,
    /// Johnson–Kendall–Roberts, with the pairs' work of adhesion (Hertz–Mindlin law only).
    Jkr,
    /// LIGGGHTS' simplified JKR: an attractive force k A, k the pair's cohesion energy density.
    Sjkr,
}

/// Which rolling resistance model a scenario uses when [`ContactModel::rolling`] is on (see
/// [`crate::rolling`]).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum RollingModel {
    /// A constant torque μ_r R* |F_n| opposing the relative spin (LIGGGHTS' `cdt`).
    #[default]
    Constant,
    /// The elastic–plastic spring EPSD2 (LIGGGHTS' `epsd2`), with a rolling history per contact.
    Epsd2,
}

/// How the contact dashpots read the velocity (see docs/GRANULAR.md, "Dashpots to second order").
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum Dashpot {
    /// The velocity held at the force evaluation, which the leapfrogs hold half a step away from the
    /// positions (LIGGGHTS' treatment): the restitution is first-order accurate in Δt.
    #[default]
    Lagged,
    /// Second order with the leapfrogs: the dashpots read the velocity extrapolated to the positions' time
    /// from the last three evaluations, and the normal force of Hertz and Hooke is its exact average over
    /// the step for an overlap changing linearly at that velocity (which resolves the onset and the end of
    /// each contact within the step; pairs closer than the step's approach are tested too). The tangential
    /// history grows with lever arms and a pair's normal at the held velocity's time, restarts where the
    /// normal force changes sign, and the tangential dashpot acts over the part of the step spent sticking
    /// (see [`resolve_core`]).
    SecondOrder,
}

impl Dashpot {
    /// The scenario name: `lagged` or `second-order`.
    pub fn id(self) -> &'static str {
        match self {
            Dashpot::Lagged => "lagged",
            Dashpot::SecondOrder => "second-order",
        }
    }
}

/// The contact model of a scenario.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ContactModel {
    /// The force law.
    pub law: ContactLaw,
    /// Cohesion between touching surfaces.
    pub cohesion: Cohesion,
    /// Apply the rolling resistance torque (μ_r of the materials).
    pub rolling: bool,
    /// The rolling resistance model (when `rolling`).
    pub rolling_model: RollingModel,
    /// No attractive normal force: the dashpot may not pull the particles together at the end of a
    /// contact (LIGGGHTS' `limitForce on`), f_n = max(0, k_n δ − γ_n v_n).
    pub limit_force: bool,
    /// The tangential dashpot γ_t (LIGGGHTS' `tangential_damping on`, the default); off, the tangential
    /// force is the spring alone (below the Coulomb limit).
    pub tangential_damping: bool,
    /// Which velocity the dashpots read, and whether the normal force is averaged over the step.
    pub dashpot: Dashpot,
}

impl Default for ContactModel {
    fn default() -> Self {
        ContactModel {
            law: ContactLaw::HertzMindlin,
            cohesion: Cohesion::None,
            rolling: false,
            rolling_model: RollingModel::Constant,
            limit_force: false,
            tangential_damping: true,
            dashpot: Dashpot::Lagged,
        }
    }
}

/// Geometry and kinematics of one contact (see the module conventions).
#[derive(Debug, Clone, Copy)]
pub struct ContactInput {
    /// Unit normal from j to i.
    pub n: DVec3,
    /// Overlap δ > 0, in m.
    pub delta: f64,
    /// Lever arm r'_i = R_i − δ/2, in m.
    pub ri: f64,
    /// Lever arm r'_j (0 for a wall), in m.
    pub rj: f64,
    /// Effective radius R*, in m.
    pub r_eff: f64,
    /// Effective mass m*, in kg.
    pub m_eff: f64,
    /// Relative velocity of the centres v_i − v_j, in m/s.
    pub v_rel: DVec3,
    /// Angular velocity of i, in rad/s.
    pub w_i: DVec3,
    /// Angular velocity of j (zero for a wall), in rad/s.
    pub w_j: DVec3,
    /// What the dashpots read with [`Dashpot::SecondOrder`]: the relative velocity of the centres and the
    /// angular velocities at the positions' time (m/s, rad/s); equal to `v_rel`, `w_i`, `w_j` otherwise.
    pub v_dash: DVec3,
    /// See `v_dash`.
    pub w_dash_i: DVec3,
    /// See `v_dash`.
    pub w_dash_j: DVec3,
    /// The step the force acts over, s (for the averaged normal force of [`Dashpot::SecondOrder`]).
    pub dt: f64,
    /// Whether the averaged normal force may need its closed form: some contact of the batch starts or
    /// ends within the step (always true for one contact at a time).
    pub edge: bool,
    /// Whether j is a wall.
    pub wall: bool,
}

impl ContactInput {
    /// A sphere of radius `r` (m) and mass `m` (kg) on a wall: the wall's `normal`, the overlap `delta`
    /// (m), the velocity relative to the wall's at the contact point and the spin (m/s, rad/s), those the
    /// dashpots read (the same, except with [`Dashpot::SecondOrder`]), and the step `dt` (s).
    #[allow(clippy::too_many_arguments)]
    #[inline(always)]
    pub fn on_wall(
        normal: DVec3,
        delta: f64,
        (r, m): (f64, f64),
        (v_rel, w): (DVec3, DVec3),
        (v_dash, w_dash): (DVec3, DVec3),
        dt: f64,
    ) -> Self {
        ContactInput {
            n: normal,
            delta,
            ri: r - 0.5 * delta,
            rj: 0.0,
            r_eff: r,
            m_eff: m,
            v_rel,
            w_i: w,
            w_j: DVec3::ZERO,
            v_dash,
            w_dash_i: w_dash,
            w_dash_j: DVec3::ZERO,
            dt,
            edge: true,
            wall: true,
        }
    }
}

/// Force and torques of one contact.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct ContactOutput {
    /// Force on i (the opposite acts on j), in N.
    pub force: DVec3,
    /// Torque on i, in N·m.
    pub torque_i: DVec3,
    /// Torque on j, in N·m.
    pub torque_j: DVec3,
}

/// The normal force of a contact before its dashpot, and the dampings and tangential stiffness.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Normal {
    /// Repulsive elastic force (k_n δ for Hertz and Hooke), N.
    pub repulsive: f64,
    /// Attractive (cohesive) force, N, subtracted after the dashpot and its limit.
    pub adhesive: f64,
    /// Normal damping γ_n, kg/s (the dashpot force is −γ_n v_n).
    pub gn: f64,
    /// Tangential stiffness k_t, N/m.
    pub kt: f64,
    /// Tangential damping γ_t, kg/s.
    pub gt: f64,
}

/// Stiffness and damping of a force law at a given overlap, and what a cohesive law adds: an attractive
/// force, the normal load that bounds friction, and a contact that outlives δ = 0.
pub trait ForceLaw: Copy + Send + Sync {
    /// Whether the law has an attractive part ([`Normal::adhesive`] may be non-zero).
    const ADHESIVE: bool = false;
    /// Whether a contact, once formed (at δ > 0), lasts until δ ≤ −[`ForceLaw::reach`] (JKR's hysteresis).
    const HYSTERESIS: bool = false;
    /// Whether the dashpots read [`ContactInput::v_dash`] and the normal force is averaged over the step
    /// ([`Dashpot::SecondOrder`]).
    const SECOND_ORDER: bool = false;

    /// `(k_n, γ_n, k_t, γ_t)`: normal force `k_n δ − γ_n v_n`, tangential spring `k_t`, damping `γ_t`.
    fn coefficients(&self, pair: &PairParams, r_eff: f64, m_eff: f64, delta: f64) -> (f64, f64, f64, f64);

    /// The normal force parts and dampings of contact `c` (by default from [`ForceLaw::coefficients`]:
    /// repulsive `k_n δ`, nothing attractive).
    #[inline(always)]
    fn normal(&self, pair: &PairParams, c: &ContactInput) -> Normal {
        let (kn, gn, kt, gt) = self.coefficients(pair, c.r_eff, c.m_eff, c.delta);
        Normal { repulsive: kn * c.delta, adhesive: 0.0, gn, kt, gt }
    }

    /// [`ForceLaw::normal`] averaged over the step `c.dt` for an overlap changing linearly at the rate
    /// −`c.v_dash`·n around `c.delta` (which may be negative: a contact that starts within the step), as
    /// [`Dashpot::SecondOrder`] uses it. By default the point values (laws without a closed form).
    #[inline(always)]
    fn averaged(&self, pair: &PairParams, c: &ContactInput) -> Normal {
        if c.delta > 0.0 {
            self.normal(pair, c)
        } else {
            Normal { repulsive: 0.0, adhesive: 0.0, gn: 0.0, kt: 0.0, gt: 0.0 }
        }
    }

    /// The elastic energy of the normal force at overlap `delta` (m), J: ∫₀^δ of the repulsive force, by
    /// default ½ k_n δ² (a linear spring; Hertz–Mindlin overrides it with 2/5 k_n δ² = 8/15 E* √R* δ^(5/2)).
    #[inline(always)]
    fn stored_energy(&self, pair: &PairParams, r_eff: f64, m_eff: f64, delta: f64) -> f64 {
        0.5 * self.coefficients(pair, r_eff, m_eff, delta).0 * delta * delta
    }

    /// The load whose μ-multiple bounds the tangential force, N, for the normal force `f_n` (|f_n| unless
    /// the law says otherwise; read only when [`ForceLaw::ADHESIVE`]).
    #[inline(always)]
    fn friction_load(&self, _pair: &PairParams, _c: &ContactInput, f_n: f64) -> f64 {
        f_n.abs()
    }

    /// How far apart (m, ≥ 0) the surfaces of a contact with effective radius `r_eff` may go before it
    /// breaks (read only when [`ForceLaw::HYSTERESIS`]).
    #[inline(always)]
    fn reach(&self, _pair: &PairParams, _r_eff: f64) -> f64 {
        0.0
    }

    /// Whether a contact exists at overlap `delta` (m), given that it existed at the previous evaluation
    /// (`was`): δ > 0, or with hysteresis δ > −reach for a contact that was.
    #[inline(always)]
    // A NaN overlap counts as a contact, so that the blow-up it comes from is reported, not skipped.
    #[allow(clippy::neg_cmp_op_on_partial_ord)]
    fn touches(&self, pair: &PairParams, r_eff: f64, delta: f64, was: bool) -> bool {
        // The reach (a cube root) only for the contacts in tension.
        !(delta <= 0.0) || (Self::HYSTERESIS && was && delta > -self.reach(pair, r_eff))
    }

    /// Whether the normal force is kept ≥ 0 ([`ContactModel::limit_force`]).
    #[inline(always)]
    fn limit_force(&self) -> bool {
        false
    }
}

/// A force law with the options of [`ContactModel`] fixed at compile time, so that the contact loops are
/// compiled once per combination and test nothing per contact.
#[derive(Debug, Clone, Copy)]
pub struct WithOptions<L, const LIMIT_FORCE: bool, const TANGENTIAL_DAMPING: bool, const SECOND_ORDER: bool>(pub L);

impl<L: ForceLaw, const LIMIT_FORCE: bool, const TANGENTIAL_DAMPING: bool, const SECOND_ORDER: bool> ForceLaw
    for WithOptions<L, LIMIT_FORCE, TANGENTIAL_DAMPING, SECOND_ORDER>
{
    const ADHESIVE: bool = L::ADHESIVE;
    const HYSTERESIS: bool = L::HYSTERESIS;
    const SECOND_ORDER: bool = SECOND_ORDER;

    #[inline(always)]
    fn coefficients(&self, pair: &PairParams, r_eff: f64, m_eff: f64, delta: f64) -> (f64, f64, f64, f64) {
        let (kn, gn, kt, gt) = self.0.coefficients(pair, r_eff, m_eff, delta);
        (kn, gn, kt, if TANGENTIAL_DAMPING { gt } else { 0.0 })
    }

    #[inline(always)]
    fn normal(&self, pair: &PairParams, c: &ContactInput) -> Normal {
        let n = if SECOND_ORDER { self.0.averaged(pair, c) } else { self.0.normal(pair, c) };
        Normal { gt: if TANGENTIAL_DAMPING { n.gt } else { 0.0 }, ..n }
    }

    #[inline(always)]
    fn stored_energy(&self, pair: &PairParams, r_eff: f64, m_eff: f64, delta: f64) -> f64 {
        self.0.stored_energy(pair, r_eff, m_eff, delta)
    }

    #[inline(always)]
    fn friction_load(&self, pair: &PairParams, c: &ContactInput, f_n: f64) -> f64 {
        self.0.friction_load(pair, c, f_n)
    }

    #[inline(always)]
    fn reach(&self, pair: &PairParams, r_eff: f64) -> f64 {
        self.0.reach(pair, r_eff)
    }

    #[inline(always)]
    fn limit_force(&self) -> bool {
        LIMIT_FORCE
    }
}

/// Hertz–Mindlin (see the module documentation).
#[derive(Debug, Clone, Copy)]
pub struct Hertz;

/// √(5/6) · 2, the factor of LIGGGHTS' Hertz damping.
pub(crate) const HERTZ_DAMPING: f64 = 1.825_741_858_350_553_8;

impl ForceLaw for Hertz {
    #[inline(always)]
    fn coefficients(&self, pair: &PairParams, r_eff: f64, m_eff: f64, delta: f64) -> (f64, f64, f64, f64) {
        let sqrt_rd = (r_eff * delta).sqrt();
        let sn = 2.0 * pair.e_star * sqrt_rd;
        let st = 8.0 * pair.g_star * sqrt_rd;
        // γ_t = γ_n √(S_t/S_n): one square root per contact instead of two.
        let gn = -HERTZ_DAMPING * pair.beta * (sn * m_eff).sqrt();
        (2.0 / 3.0 * sn, gn, st, gn * pair.damping_ratio_tn)
    }

    /// 2/5 k_n δ²: the integral of k_n δ = 4/3 E* √R* δ^(3/2).
    fn stored_energy(&self, pair: &PairParams, r_eff: f64, m_eff: f64, delta: f64) -> f64 {
        0.4 * self.coefficients(pair, r_eff, m_eff, delta).0 * delta * delta
    }

    /// k_n δ = K δ^(3/2) and γ_n = G δ^(1/4) averaged over δ ∈ [δ − w/2, δ + w/2] (clipped at 0),
    /// w = |v_n| Δt: where the step starts or ends the contact (δ < w), K (δ₊^(5/2) − δ₋^(5/2)) / (5/2 w)
    /// and G (δ₊^(5/4) − δ₋^(5/4)) / (5/4 w); elsewhere the point values times their average's series in
    /// x = w/δ ≤ 1, 1 + x²/32 + 9x⁴/30720 and 1 − x²/128 − 77x⁴/163840 (to 5e-5 at x = 1). γ_t with γ_n's
    /// average, k_t at the midpoint overlap. The closed form is computed only for the batches that have
    /// such a contact (`c.edge`).
    #[inline(always)]
    fn averaged(&self, pair: &PairParams, c: &ContactInput) -> Normal {
        let w = (c.v_dash.dot(c.n) * c.dt).abs();
        let d = c.delta.max(0.0);
        let (kn, gn, st, _) = self.coefficients(pair, c.r_eff, c.m_eff, d);
        let x2 = if d > 0.0 { (w / d) * (w / d) } else { 0.0 };
        let (mut rep, mut damp) = (
            kn * d * (1.0 + x2 * (1.0 / 32.0 + x2 * (9.0 / 30720.0))),
            gn * (1.0 - x2 * (1.0 / 128.0 + x2 * (77.0 / 163840.0))),
        );
        if c.edge {
            let hi = (c.delta + 0.5 * w).max(0.0);
            let lo = (c.delta - 0.5 * w).max(0.0);
            let sr = c.r_eff.sqrt();
            let k = 4.0 / 3.0 * pair.e_star * sr;
            let g = -HERTZ_DAMPING * pair.beta * (2.0 * pair.e_star * sr * c.m_eff).sqrt();
            let (shi, slo) = (hi.sqrt(), lo.sqrt());
            let exact =
                (k * (hi * hi * shi - lo * lo * slo) / (2.5 * w), g * (hi * shi.sqrt() - lo * slo.sqrt()) / (1.25 * w));
            // The series up to x = 1; the closed form beyond, where it keeps its digits (w ≥ δ).
            if c.delta < w && w > 0.0 {
                (rep, damp) = exact;
            }
        }
        Normal { repulsive: rep, adhesive: 0.0, gn: damp, kt: st, gt: damp * pair.damping_ratio_tn }
    }
}

/// Linear spring–dashpot (see the module documentation).
#[derive(Debug, Clone, Copy)]
pub struct Hooke {
    /// Normal stiffness, N/m, or `None` to derive it.
    pub kn: Option<f64>,
    /// Tangential stiffness, N/m, or `None` for 2/7 k_n.
    pub kt: Option<f64>,
    /// Characteristic impact speed, m/s.
    pub characteristic_velocity: f64,
}

impl ForceLaw for Hooke {
    #[inline(always)]
    fn coefficients(&self, pair: &PairParams, r_eff: f64, m_eff: f64, _delta: f64) -> (f64, f64, f64, f64) {
        let kn = self.kn.unwrap_or_else(|| {
            let se = r_eff.sqrt() * pair.e_star;
            let v = self.characteristic_velocity;
            16.0 / 15.0 * se * (15.0 * m_eff * v * v / (16.0 * se)).powf(0.2)
        });
        let kt = self.kt.unwrap_or(2.0 / 7.0 * kn);
        (kn, -2.0 * pair.beta * (kn * m_eff).sqrt(), kt, -2.0 * pair.beta * (kt * m_eff).sqrt())
    }

    /// k_n δ and the (constant) dampings averaged over δ ∈ [δ − w/2, δ + w/2] clipped at 0, w = |v_n| Δt:
    /// k_n (δ₊² − δ₋²)/(2w), and γ times the fraction of the step in contact, (δ₊ − δ₋)/w.
    #[inline(always)]
    fn averaged(&self, pair: &PairParams, c: &ContactInput) -> Normal {
        let (kn, gn, kt, gt) = self.coefficients(pair, c.r_eff, c.m_eff, c.delta);
        let w = (c.v_dash.dot(c.n) * c.dt).abs();
        let hi = (c.delta + 0.5 * w).max(0.0);
        let lo = (c.delta - 0.5 * w).max(0.0);
        // The mean of δ is δ itself while the whole step is in contact.
        let (mean, part) = if lo > 0.0 || w.is_nan() || w == 0.0 {
            (c.delta.max(0.0), if hi > 0.0 { 1.0 } else { 0.0 })
        } else {
            ((hi * hi - lo * lo) / (2.0 * w), (hi - lo) / w)
        };
        let touching = if c.delta > 0.0 { 1.0 } else { 0.0 };
        Normal { repulsive: kn * mean, adhesive: 0.0, gn: gn * part, kt: kt * touching, gt: gt * part }
    }
}

/// What the contact formula gives for one contact, before rolling resistance.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Resolved {
    /// Force on i, N.
    pub force: DVec3,
    /// Torque on i, N·m.
    pub torque_i: DVec3,
    /// Torque on j, N·m.
    pub torque_j: DVec3,
    /// The updated tangential history ξ, m.
    pub hist: DVec3,
    /// Normal force (signed; positive pushes the particles apart), N.
    pub f_n: f64,
}

/// The contact formula, written once: normal force, tangential history update with Coulomb truncation,
/// and the torques of the tangential force, for history `hist` (m) and `dt` the time since the previous
/// force evaluation (the history increment is `v_t dt`). With `SELECT` it is branch-free (the Coulomb
/// test is a select), so that the batched kernel ([`crate::kernel`]) compiles it, lane by lane, into
/// vector instructions; the scalar [`resolve`] takes the branch instead, and gives the same bits.
///
/// With [`Dashpot::SecondOrder`] the tangential part follows what happens within the step too
/// (docs/GRANULAR.md, "Tangential restitution"): the history increment takes the lever arms and a pair's
/// normal at the held velocity's time; where the normal force changed sign since the last evaluation
/// (friction under tension) the history restarts from zero at the crossing; and where the contact switched
/// between sticking and sliding, the tangential dashpot acts over the part of the step spent sticking. For
/// the last, the
/// history's component along the normal (which the spring never reads: it is projected out) carries the
/// distance of the spring from the Coulomb limit, (|k_t ξ| − μ F)/k_t in m, from one evaluation to the next.
#[inline(always)]
pub fn resolve_core<L: ForceLaw, const SELECT: bool>(
    law: L,
    pair: &PairParams,
    c: &ContactInput,
    hist: DVec3,
    dt: f64,
) -> Resolved {
    let Normal { repulsive, adhesive, gn, kt, gt } = law.normal(pair, c);
    let n = c.n;
    let vn = c.v_rel.dot(n);
    // The history grows with the held velocity, the midpoint of the interval between two evaluations;
    // second order takes the lever arms r' = R − δ/2 and a pair's normal at that midpoint too (δ was
    // larger by v_n Δt/2, the centres were v Δt/2 back).
    let (ai, aj, mid) = if L::SECOND_ORDER {
        let shift = 0.25 * vn * dt;
        if c.wall {
            (c.ri - shift, 0.0, n)
        } else {
            (c.ri - shift, c.rj - shift, (n * (c.ri + c.rj) - c.v_rel * (0.5 * dt)).normalize_or_zero())
        }
    } else {
        (c.ri, c.rj, n)
    };
    let vc = c.v_rel - (ai * c.w_i + aj * c.w_j).cross(mid);
    let vt = vc - vc.dot(mid) * mid;
    // Second-order dashpots read the velocity at the positions' time.
    let (vn_d, vt_d) = if L::SECOND_ORDER {
        let vc = c.v_dash - (c.ri * c.w_dash_i + c.rj * c.w_dash_j).cross(n);
        (c.v_dash.dot(n), vc - vc.dot(n) * n)
    } else {
        (vn, vt)
    };
    let f_n = repulsive - gn * vn_d;
    let f_n = if law.limit_force() { f_n.max(0.0) } else { f_n };
    // Cohesion acts after the dashpot's limit: `limit_force` keeps the dashpot from pulling, not the
    // surfaces' adhesion.
    let f_n = if L::ADHESIVE { f_n - adhesive } else { f_n };
    let load = if L::ADHESIVE { law.friction_load(pair, c, f_n) } else { f_n.abs() };
    // Second order: a pair tested because it may touch within the step has no history until its overlap
    // is positive, and the history of a contact that started since the last evaluation grows only over
    // the time it has been touching, δ/u at the approach rate u.
    let span = if L::SECOND_ORDER {
        let u = -vn_d;
        if c.delta <= 0.0 {
            0.0
        } else if c.delta < u * dt {
            c.delta / u
        } else {
            dt
        }
    } else {
        dt
    };
    // Second order, the state at the last evaluation, `dt` ago. The history's component along the normal
    // then is the distance from the Coulomb limit then (see above); a pair's normal turned since (its
    // centres drifted apart by exactly the held velocity times `dt`), a plane's did not. The overlap and
    // normal velocity then: δ + v_n Δt on a plane, and for a pair those along its normal then, with the
    // velocity 2 v − v_d (the held velocity is half an interval earlier than the dashpots' one).
    let (hist, was, delta_before, vn_before) = if L::SECOND_ORDER {
        let v_before = 2.0 * c.v_rel - c.v_dash;
        if c.wall {
            let was = hist.dot(n);
            (hist - was * n, was, c.delta + vn * dt, v_before.dot(n))
        } else {
            let d = n * (c.ri + c.rj) - c.v_rel * dt;
            let len = d.length();
            let before = if len > 0.0 { d / len } else { n };
            let was = hist.dot(before);
            (hist - was * before, was, c.ri + c.rj + c.delta - len, v_before.dot(before))
        }
    } else {
        (hist, 0.0, 0.0, 0.0)
    };
    let xi = hist - hist.dot(n) * n + vt * span;
    // (A pair's increment lies in the midpoint's tangent plane.)
    let xi = if L::SECOND_ORDER && !c.wall { xi - xi.dot(n) * n } else { xi };
    let (xi, crossed) = if L::SECOND_ORDER && !L::ADHESIVE {
        tension_onset(law, pair, c, xi, vt, (delta_before, vn_before), vn_d, dt)
    } else {
        (xi, -1.0)
    };
    let ft = -kt * xi;
    let limit = pair.friction * load;
    let spring2 = ft.length_squared();
    // Sliding: the spring and the history scaled back to the Coulomb limit; sticking: the spring and the
    // damper. The batched kernel computes both and selects one (`SELECT`), so that its lanes vectorise;
    // one contact at a time takes the branch, which spares the square root and division of sticking
    // contacts. The same values either way.
    let slip = spring2 > limit * limit;
    let (xi, ft) = if SELECT {
        let scale = limit / spring2.sqrt();
        let s = glam::BVec3::splat(slip);
        (DVec3::select(s, xi * scale, xi), DVec3::select(s, ft * scale, ft - gt * vt_d))
    } else if slip {
        let scale = limit / spring2.sqrt();
        (xi * scale, ft * scale)
    } else {
        (xi, ft - gt * vt_d)
    };
    let (xi, ft) = if L::SECOND_ORDER {
        // The distance from the Coulomb limit now: < 0 sticking, > 0 the overshoot of a sliding trial.
        let gap = if kt > 0.0 { (spring2.sqrt() - limit) / kt } else { 0.0 };
        let w = dashpot_share(slip, gap, was, crossed);
        let extra = w - if slip { 0.0 } else { 1.0 };
        // A pair out of contact at the midpoint keeps no history (it is ending, or not yet begun).
        let xi = if c.delta > 0.0 { xi + gap * n } else { DVec3::ZERO };
        // The correction reads the held velocity: the extrapolated one amplifies a contact that switches at
        // every step (the dense benchmark blew up with it), and the correction's impulse is O(Δt) already.
        (xi, ft - extra * gt * vt)
    } else {
        (xi, ft)
    };
    let arm = n.cross(ft);
    Resolved { force: f_n * n + ft, torque_i: -c.ri * arm, torque_j: -c.rj * arm, hist: xi, f_n }
}

/// Friction under tension, to second order: where the normal force (without cohesion) changed sign since
/// the last evaluation, `dt` ago, the Coulomb limit went through zero and so did the history; it
/// restarts there and grows with `vt` over the fraction of the interval since. `(before, vn_before)` are
/// the overlap (m) and normal velocity (m/s) at the last evaluation (reconstructed by the caller), `vn_d`
/// the dashpots' normal velocity now. Returns the history and that fraction (−1 without a crossing).
#[allow(clippy::too_many_arguments)]
#[inline(always)]
fn tension_onset<L: ForceLaw>(
    law: L,
    pair: &PairParams,
    c: &ContactInput,
    xi: DVec3,
    vt: DVec3,
    (before, vn_before): (f64, f64),
    vn_d: f64,
    dt: f64,
) -> (DVec3, f64) {
    if law.limit_force() {
        // The limit stays at zero once reached: nothing restarts.
        return (xi, -1.0);
    }
    let (kp, gp, _, _) = law.coefficients(pair, c.r_eff, c.m_eff, before.max(0.0));
    let (kc, gc, _, _) = law.coefficients(pair, c.r_eff, c.m_eff, c.delta.max(0.0));
    let f_before = kp * before - gp * vn_before;
    let f_now = kc * c.delta - gc * vn_d;
    let crossed = before > 0.0 && c.delta > 0.0 && f_before * f_now < 0.0;
    let after = if crossed { f_now / (f_now - f_before) } else { -1.0 };
    (if crossed { vt * (after * dt) } else { xi }, after)
}

/// The share of the step over which the tangential dashpot acts, from whether the contact slides now
/// (`slip`), its distance from the Coulomb limit now and at the last evaluation (`gap`, `was`, m: < 0
/// sticking, > 0 a sliding trial's overshoot, 0 unknown) and the fraction of the interval since a
/// tension onset (`crossed`, < 0 without one). 1 while it sticks and 0 while it slides; at a switch, the
/// part of this kick's step (centred on the evaluation) spent sticking, plus what the last kick missed
/// or minus what it had too much, so that the dashpot's impulse starts or stops at the switch. Sticking
/// to sliding: the distance went through zero at the fraction −was/(gap − was) of the interval.
/// Sliding to sticking: the overshoots (each the mean rate of approach to the limit over its interval,
/// times Δt) went through zero at was/(was − gap) of the interval between their midpoints. After a tension
/// onset the contact slid up to the crossing.
#[inline(always)]
fn dashpot_share(slip: bool, gap: f64, was: f64, crossed: f64) -> f64 {
    if crossed >= 0.0 {
        if slip { 0.0 } else { 0.5 + crossed }
    } else if slip {
        if was < 0.0 { -was / (gap - was) - 0.5 } else { 0.0 }
    } else if was > 0.0 {
        2.0 - was / (was - gap)
    } else {
        1.0
    }
}

/// Resolves one contact: [`resolve_core`], and the rolling resistance torque when `rolling`. `hist` is
/// the tangential history ξ (m), updated in place.
#[inline(always)]
pub fn resolve<L: ForceLaw>(
    law: L,
    pair: &PairParams,
    c: &ContactInput,
    rolling: bool,
    hist: &mut DVec3,
    dt: f64,
) -> ContactOutput {
    let r = resolve_core::<L, false>(law, pair, c, *hist, dt);
    *hist = r.hist;
    let mut out = ContactOutput { force: r.force, torque_i: r.torque_i, torque_j: r.torque_j };
    if rolling {
        let m = cdt(law, pair, c);
        out.torque_i -= m;
        out.torque_j += m;
    }
    out
}

/// The constant (cdt) rolling torque of contact `c` for `law` (N·m; −M on i, +M on j):
/// [`crate::rolling::constant_torque`] with the elastic normal force k_n δ of the law at the contact's
/// overlap.
#[inline(always)]
pub fn cdt<L: ForceLaw>(law: L, pair: &PairParams, c: &ContactInput) -> DVec3 {
    let kn = law.coefficients(pair, c.r_eff, c.m_eff, c.delta).0;
    crate::rolling::constant_torque(pair.rolling_friction, c.r_eff, kn * c.delta, c.n, c.w_i, c.w_j)
}

/// The EPSD2 rolling torque on i (N·m) of contact `c` for `law`, with normal force `f_n` (N) and previous
/// rolling torque `m_prev` (N·m) over `dt` (s): [`crate::rolling::epsd2_torque`] with the law's normal
/// stiffness at the contact's overlap.
#[inline(always)]
pub fn epsd2<L: ForceLaw>(law: L, pair: &PairParams, c: &ContactInput, f_n: f64, m_prev: DVec3, dt: f64) -> DVec3 {
    let kn = law.coefficients(pair, c.r_eff, c.m_eff, c.delta).0;
    crate::rolling::epsd2_torque(pair.rolling_friction, c.r_eff, kn, f_n, c.n, c.w_i, c.w_j, m_prev, dt)
}

/// [`resolve`] with EPSD2 rolling resistance: `hist` is the tangential history ξ (m) and `rolling` the
/// rolling torque (N·m), both updated in place.
#[inline(always)]
pub fn resolve_epsd2<L: ForceLaw>(
    law: L,
    pair: &PairParams,
    c: &ContactInput,
    hist: &mut DVec3,
    rolling: &mut DVec3,
    dt: f64,
) -> ContactOutput {
    let r = resolve_core::<L, false>(law, pair, c, *hist, dt);
    *hist = r.hist;
    let m = epsd2(law, pair, c, r.f_n, *rolling, dt);
    *rolling = m;
    ContactOutput { force: r.force, torque_i: r.torque_i + m, torque_j: r.torque_j - m }
}
