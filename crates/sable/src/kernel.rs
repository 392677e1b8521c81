//! The batched contact kernel: [`crate::contact::resolve`] for [`LANES`] particle–particle contacts at
//! once, over plain arrays and without branches, so that the compiler turns each operation into one
//! vector instruction.
//!
//! Each lane runs the one contact formula, [`crate::contact::resolve_core`], which the scalar
//! [`crate::contact::resolve`] runs too: the same bits; `tests` check it on random contacts. Rolling resistance is
//! not in it: the caller adds it per contact (see [`Lanes::rolling_torque`]).

use glam::DVec3;

use crate::contact::{ContactInput, ForceLaw};
use crate::material::PairParams;

/// Contacts per batch: 8 doubles fill one AVX-512 register (two AVX2 registers).
pub const LANES: usize = 8;

/// Inputs and outputs of one batch, one array entry per contact (structure of arrays).
#[derive(Debug, Clone, Copy, Default)]
pub struct Lanes {
    /// Centre-to-centre vector x_i − x_j, m (x, y, z).
    pub d: [[f64; LANES]; 3],
    /// |x_i − x_j|², m².
    pub dist2: [f64; LANES],
    /// Radius of i, m.
    pub ri: [f64; LANES],
    /// Radius of j, m.
    pub rj: [f64; LANES],
    /// Mass of i, kg.
    pub mi: [f64; LANES],
    /// Mass of j, kg.
    pub mj: [f64; LANES],
    /// Relative velocity v_i − v_j, m/s (x, y, z).
    pub v: [[f64; LANES]; 3],
    /// Angular velocity of i, rad/s.
    pub wi: [[f64; LANES]; 3],
    /// Angular velocity of j, rad/s.
    pub wj: [[f64; LANES]; 3],
    /// What the second-order dashpots read (see [`crate::contact::Dashpot`]): the relative velocity and
    /// the angular velocities at the positions' time; loaded only from [`Sources`] that carry them.
    pub vd: [[f64; LANES]; 3],
    /// See `vd`.
    pub wdi: [[f64; LANES]; 3],
    /// See `vd`.
    pub wdj: [[f64; LANES]; 3],
    /// Tangential history ξ, m: read, and replaced by the updated history.
    pub hist: [[f64; LANES]; 3],
    /// E* of the pair, Pa.
    pub e_star: [f64; LANES],
    /// G* of the pair, Pa.
    pub g_star: [f64; LANES],
    /// β of the pair.
    pub beta: [f64; LANES],
    /// Friction coefficient of the pair.
    pub friction: [f64; LANES],
    /// √(S_t/S_n) of the pair.
    pub damping_ratio_tn: [f64; LANES],
    /// Rolling friction coefficient of the pair (not read by the kernel: see [`Lanes::rolling_torque`]).
    pub rolling_friction: [f64; LANES],
    /// Work of adhesion of the pair, J/m² (JKR).
    pub work_of_adhesion: [f64; LANES],
    /// Cohesion energy density of the pair, J/m³ (SJKR).
    pub cohesion_energy_density: [f64; LANES],
    /// Output: force on i, N.
    pub force: [[f64; LANES]; 3],
    /// Output: torque on i, N·m.
    pub torque_i: [[f64; LANES]; 3],
    /// Output: torque on j, N·m.
    pub torque_j: [[f64; LANES]; 3],
    /// Output: overlap δ, m.
    pub delta: [f64; LANES],
    /// Output: normal force f_n (signed), N.
    pub f_n: [f64; LANES],
}

/// The arrays a batch reads its contacts from ([`Lanes::gather`]): 3-vectors as three doubles each.
#[derive(Debug, Clone, Copy)]
pub struct Sources<'a> {
    /// Positions, m (x, y, z per particle).
    pub pos: &'a [f64],
    /// Velocities, m/s.
    pub vel: &'a [f64],
    /// Angular velocities, rad/s.
    pub omega: &'a [f64],
    /// Radii, m.
    pub radius: &'a [f64],
    /// Masses, kg.
    pub mass: &'a [f64],
    /// Tangential histories, m (x, y, z per contact).
    pub hist: &'a [f64],
    /// The velocities and angular velocities the second-order dashpots read (empty otherwise).
    pub vel_dash: &'a [f64],
    /// See `vel_dash`.
    pub omega_dash: &'a [f64],
}

impl<'a> Sources<'a> {
    /// The arrays of particles `p` and the contact histories `hist` (m).
    pub fn new(p: &'a crate::state::Particles, hist: &'a [[f64; 3]]) -> Self {
        Sources {
            pos: bytemuck::cast_slice(&p.pos),
            vel: bytemuck::cast_slice(&p.vel),
            omega: bytemuck::cast_slice(&p.omega),
            radius: &p.radius,
            mass: &p.mass,
            hist: bytemuck::cast_slice(hist),
            vel_dash: &[],
            omega_dash: &[],
        }
    }

    /// These sources with the velocities the second-order dashpots read (m/s, rad/s; one per particle).
    pub fn with_dash(self, vel: &'a [DVec3], omega: &'a [DVec3]) -> Self {
        Sources { vel_dash: bytemuck::cast_slice(vel), omega_dash: bytemuck::cast_slice(omega), ..self }
    }
}

/// Lane `l` of a 3-vector field of [`Lanes`].
#[inline(always)]
pub fn lane(a: &[[f64; LANES]; 3], l: usize) -> DVec3 {
    DVec3::new(a[0][l], a[1][l], a[2][l])
}

#[inline(always)]
fn set(a: &mut [[f64; LANES]; 3], l: usize, v: DVec3) {
    a[0][l] = v.x;
    a[1][l] = v.y;
    a[2][l] = v.z;
}

impl Lanes {
    /// Writes lane `l` from a contact between i and j, given their centre difference `d` and its square
    /// length, and the pair's history (zero for a new contact).
    #[inline(always)]
    #[allow(clippy::too_many_arguments)]
    pub fn load(
        &mut self,
        l: usize,
        d: DVec3,
        dist2: f64,
        radii: (f64, f64),
        masses: (f64, f64),
        v_rel: DVec3,
        spins: (DVec3, DVec3),
        hist: DVec3,
        pair: &PairParams,
    ) {
        self.load_state(l, d, dist2, radii, masses, v_rel, spins, hist);
        self.set_pair(l, pair);
    }

    /// Writes the pair parameters of lane `l` (for a single pair of materials, once for all lanes).
    #[inline(always)]
    pub fn set_pair(&mut self, l: usize, pair: &PairParams) {
        self.e_star[l] = pair.e_star;
        self.g_star[l] = pair.g_star;
        self.beta[l] = pair.beta;
        self.friction[l] = pair.friction;
        self.damping_ratio_tn[l] = pair.damping_ratio_tn;
        self.rolling_friction[l] = pair.rolling_friction;
        self.work_of_adhesion[l] = pair.work_of_adhesion;
        self.cohesion_energy_density[l] = pair.cohesion_energy_density;
    }

    /// [`Lanes::load`] without the pair parameters, which stay as set by [`Lanes::set_pair`].
    #[inline(always)]
    #[allow(clippy::too_many_arguments)]
    pub fn load_state(
        &mut self,
        l: usize,
        d: DVec3,
        dist2: f64,
        (ri, rj): (f64, f64),
        (mi, mj): (f64, f64),
        v_rel: DVec3,
        (wi, wj): (DVec3, DVec3),
        hist: DVec3,
    ) {
        set(&mut self.d, l, d);
        self.dist2[l] = dist2;
        self.ri[l] = ri;
        self.rj[l] = rj;
        self.mi[l] = mi;
        self.mj[l] = mj;
        set(&mut self.v, l, v_rel);
        set(&mut self.wi, l, wi);
        set(&mut self.wj, l, wj);
        set(&mut self.vd, l, v_rel);
        set(&mut self.wdi, l, wi);
        set(&mut self.wdj, l, wj);
        set(&mut self.hist, l, hist);
    }

    /// Writes the velocities lane `l`'s second-order dashpots read (by default those of
    /// [`Lanes::load_state`]).
    #[inline(always)]
    pub fn load_dash(&mut self, l: usize, v_rel: DVec3, (wi, wj): (DVec3, DVec3)) {
        set(&mut self.vd, l, v_rel);
        set(&mut self.wdi, l, wi);
        set(&mut self.wdj, l, wj);
    }

    /// Writes every lane from the particle arrays, for the contacts between particles `i[l]` and `j[l]`
    /// with history `hist[h[l]]` (its entry for a new contact must be zero): exactly what
    /// [`Lanes::load_state`] writes for each, as column-wise gathers instead of one contact after the other.
    /// Panics if an index is out of range.
    #[inline(always)]
    pub fn gather(&mut self, src: &Sources<'_>, i: &[u32; LANES], j: &[u32; LANES], h: &[u32; LANES]) {
        let n = src.radius.len();
        // One check per batch, so that the column loops below can be unchecked (and become gathers).
        assert!(
            i.iter().chain(j).all(|&k| (k as usize) < n)
                && src.pos.len() == 3 * n
                && src.vel.len() == 3 * n
                && src.omega.len() == 3 * n
                && (src.vel_dash.is_empty() || (src.vel_dash.len() == 3 * n && src.omega_dash.len() == 3 * n))
                && src.mass.len() == n
                && h.iter().all(|&k| 3 * (k as usize) + 2 < src.hist.len()),
            "contact batch index out of range"
        );
        // SAFETY: every index was checked above against the length of the array it reads.
        let at = |a: &[f64], k: u32, c: usize| unsafe { *a.get_unchecked(3 * k as usize + c) };
        let one = |a: &[f64], k: u32| unsafe { *a.get_unchecked(k as usize) };
        for c in 0..3 {
            for l in 0..LANES {
                self.d[c][l] = at(src.pos, i[l], c) - at(src.pos, j[l], c);
            }
        }
        for l in 0..LANES {
            // As `DVec3::length_squared`: (x² + y²) + z².
            self.dist2[l] = self.d[0][l] * self.d[0][l] + self.d[1][l] * self.d[1][l] + self.d[2][l] * self.d[2][l];
            self.ri[l] = one(src.radius, i[l]);
            self.rj[l] = one(src.radius, j[l]);
            self.mi[l] = one(src.mass, i[l]);
            self.mj[l] = one(src.mass, j[l]);
        }
        for c in 0..3 {
            for l in 0..LANES {
                self.v[c][l] = at(src.vel, i[l], c) - at(src.vel, j[l], c);
                self.wi[c][l] = at(src.omega, i[l], c);
                self.wj[c][l] = at(src.omega, j[l], c);
                self.hist[c][l] = at(src.hist, h[l], c);
            }
        }
        if !src.vel_dash.is_empty() {
            for c in 0..3 {
                for l in 0..LANES {
                    self.vd[c][l] = at(src.vel_dash, i[l], c) - at(src.vel_dash, j[l], c);
                    self.wdi[c][l] = at(src.omega_dash, i[l], c);
                    self.wdj[c][l] = at(src.omega_dash, j[l], c);
                }
            }
        }
    }

    /// Replaces every lane's separation by its image (the minimum image in a periodic box), with its
    /// square length.
    #[inline(always)]
    pub fn apply_image<I: crate::domain::Image>(&mut self, image: &I) {
        for l in 0..LANES {
            let d = image.apply(lane(&self.d, l));
            set(&mut self.d, l, d);
            self.dist2[l] = d.length_squared();
        }
    }

    /// Fills lanes `from..LANES` with copies of lane 0, so that a partial batch computes only finite
    /// values (their outputs are ignored).
    pub fn pad(&mut self, from: usize) {
        for l in from..LANES {
            macro_rules! copy {
                ($($f:ident),*) => { $( self.$f[l] = self.$f[0]; )* };
            }
            copy!(dist2, ri, rj, mi, mj, e_star, g_star, beta, friction, damping_ratio_tn, rolling_friction);
            copy!(work_of_adhesion, cohesion_energy_density);
            for c in 0..3 {
                self.d[c][l] = self.d[c][0];
                self.v[c][l] = self.v[c][0];
                self.wi[c][l] = self.wi[c][0];
                self.wj[c][l] = self.wj[c][0];
                self.vd[c][l] = self.vd[c][0];
                self.wdi[c][l] = self.wdi[c][0];
                self.wdj[c][l] = self.wdj[c][0];
                self.hist[c][l] = self.hist[c][0];
            }
        }
    }

    /// The pair parameters of lane `l` (its restitution is not stored: β stands for it).
    #[inline(always)]
    fn pair(&self, l: usize) -> PairParams {
        PairParams {
            e_star: self.e_star[l],
            g_star: self.g_star[l],
            restitution: 0.0,
            beta: self.beta[l],
            friction: self.friction[l],
            rolling_friction: self.rolling_friction[l],
            damping_ratio_tn: self.damping_ratio_tn[l],
            work_of_adhesion: self.work_of_adhesion[l],
            cohesion_energy_density: self.cohesion_energy_density[l],
        }
    }

    /// The contact geometry of lane `l`, as [`crate::contact::resolve`] takes it.
    #[inline(always)]
    fn input(&self, l: usize, dt: f64, edge: bool) -> ContactInput {
        let d = lane(&self.d, l);
        let (ri, rj) = (self.ri[l], self.rj[l]);
        let touch = ri + rj;
        let dist = self.dist2[l].sqrt();
        let delta = touch - dist;
        ContactInput {
            n: d * (1.0 / dist),
            delta,
            ri: ri - 0.5 * delta,
            rj: rj - 0.5 * delta,
            r_eff: ri * rj / touch,
            m_eff: self.mi[l] * self.mj[l] / (self.mi[l] + self.mj[l]),
            v_rel: lane(&self.v, l),
            w_i: lane(&self.wi, l),
            w_j: lane(&self.wj, l),
            v_dash: lane(&self.vd, l),
            w_dash_i: lane(&self.wdi, l),
            w_dash_j: lane(&self.wdj, l),
            dt,
            edge,
            wall: false,
        }
    }

    /// Whether some lane's contact may start or end within the step `dt` (its overlap below the distance
    /// the dashpots' velocity closes in `dt`), for [`crate::contact::Dashpot::SecondOrder`].
    #[inline(always)]
    fn any_edge(&self, dt: f64) -> bool {
        let mut any = false;
        for l in 0..LANES {
            let delta = self.ri[l] + self.rj[l] - self.dist2[l].sqrt();
            let v2 = self.vd[0][l] * self.vd[0][l] + self.vd[1][l] * self.vd[1][l] + self.vd[2][l] * self.vd[2][l];
            any |= delta * delta < v2 * dt * dt || delta < 0.0;
        }
        any
    }

    /// Resolves every lane: fills `force`, `torque_i`, `torque_j`, `delta`, `f_n` and replaces `hist` by
    /// the updated history; `dt` is the time since the previous evaluation (s).
    #[inline(always)]
    pub fn resolve<L: ForceLaw>(&mut self, law: L, dt: f64) {
        let edge = L::SECOND_ORDER && self.any_edge(dt);
        for l in 0..LANES {
            let c = self.input(l, dt, edge);
            let r = crate::contact::resolve_core::<L, true>(law, &self.pair(l), &c, lane(&self.hist, l), dt);
            set(&mut self.hist, l, r.hist);
            set(&mut self.force, l, r.force);
            set(&mut self.torque_i, l, r.torque_i);
            set(&mut self.torque_j, l, r.torque_j);
            self.delta[l] = c.delta;
            self.f_n[l] = r.f_n;
        }
    }

    /// The constant (cdt) rolling torque of lane `l` for the force law `law` (N·m; −M on i, +M on j),
    /// as [`crate::contact::resolve`] adds it.
    pub fn rolling_torque<L: ForceLaw>(&self, l: usize, law: L) -> DVec3 {
        crate::contact::cdt(law, &self.pair(l), &self.input(l, 0.0, true))
    }

    /// The EPSD2 rolling torque on i of lane `l` (N·m; the opposite acts on j), from its previous value
    /// `m_prev` (N·m), for the force law `law` and `dt` the time since the previous evaluation (s), as
    /// [`crate::contact::resolve_epsd2`] computes it. It is also the rolling history to keep.
    pub fn epsd2_torque<L: ForceLaw>(&self, l: usize, law: L, m_prev: DVec3, dt: f64) -> DVec3 {
        crate::contact::epsd2(law, &self.pair(l), &self.input(l, dt, true), self.f_n[l], m_prev, dt)
    }
}

/// Resolves one lane through the scalar reference, for the tests.
#[cfg(test)]
fn reference<L: ForceLaw>(lanes: &Lanes, l: usize, law: L, dt: f64) -> (crate::contact::ContactOutput, DVec3) {
    let mut hist = lane(&lanes.hist, l);
    let out = crate::contact::resolve(law, &lanes.pair(l), &lanes.input(l, dt, true), false, &mut hist, dt);
    (out, hist)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::cohesion::{Jkr, Sjkr};
    use crate::contact::{Hertz, Hooke, WithOptions};
    use crate::material::{Material, MaterialTable};
    use proptest::prelude::*;

    fn v3() -> impl Strategy<Value = DVec3> {
        (-1.0f64..1.0, -1.0f64..1.0, -1.0f64..1.0).prop_map(|(x, y, z)| DVec3::new(x, y, z))
    }

    /// A random contact: radii 0.1–10 mm, overlap up to 20% of the smaller radius, velocities up to
    /// 1 m/s, spins up to 1000 rad/s, histories up to 1e-4 m (some beyond the Coulomb limit).
    fn contact() -> impl Strategy<Value = (DVec3, f64, f64, f64, f64, DVec3, DVec3, DVec3, DVec3, f64)> {
        (v3(), 1e-4f64..1e-2, 1e-4f64..1e-2, 0.0f64..0.2, 0.0f64..1.0, v3(), v3(), v3(), v3(), 0.0f64..1.0)
    }

    fn fill(lanes: &mut Lanes, l: usize, c: &(DVec3, f64, f64, f64, f64, DVec3, DVec3, DVec3, DVec3, f64)) {
        // Adhesive too, so that the cohesive laws have something to compute.
        let m = Material {
            surface_energy: 0.05,
            cohesion_energy_density: 1e5,
            ..Material::new("m", 5e6, 0.45, 2500.0, 0.3, 0.5)
        };
        let table = MaterialTable::new(vec![m], &[]).unwrap();
        let &(dir, ri, rj, overlap, mass_ratio, v, wi, wj, hist, _) = c;
        let dir = if dir.length() < 1e-3 { DVec3::X } else { dir.normalize() };
        let d = dir * (ri + rj - overlap * ri.min(rj));
        let (mi, mj) = (crate::state::sphere_mass(2500.0, ri), crate::state::sphere_mass(2500.0, rj) * mass_ratio);
        let mj = mj.max(1e-12);
        lanes.load(
            l,
            d,
            d.length_squared(),
            (ri, rj),
            (mi, mj),
            v,
            (wi * 1e3, wj * 1e3),
            hist * 1e-4,
            table.pair(0, 0),
        );
    }

    proptest! {
        #[test]
        fn batch_equals_the_scalar_reference_bit_for_bit(
            cs in prop::collection::vec(contact(), 1..=LANES),
            dt in 1e-7f64..1e-4,
        ) {
            let mut lanes = Lanes::default();
            for (l, c) in cs.iter().enumerate() {
                fill(&mut lanes, l, c);
            }
            lanes.pad(cs.len());
            let before = lanes;
            let hooke = Hooke { kn: None, kt: None, characteristic_velocity: 1.0 };
            // Second-order dashpots read other velocities (here the held ones, perturbed).
            let mut before = before;
            for (l, c) in cs.iter().enumerate() {
                before.load_dash(l, c.5 * 1.1 - c.6 * 0.05, (c.7 * 1e3, c.8 * 0.9e3));
            }
            before.pad(cs.len());
            let (h2, k2) = (WithOptions::<Hertz, false, true, true>(Hertz), WithOptions::<Hooke, true, true, true>(hooke));
            for law in 0..6 {
                let mut out = before;
                match law {
                    0 => out.resolve(Hertz, dt),
                    1 => out.resolve(hooke, dt),
                    2 => out.resolve(Jkr, dt),
                    3 => out.resolve(Sjkr(Hertz), dt),
                    4 => out.resolve(h2, dt),
                    _ => out.resolve(k2, dt),
                }
                for l in 0..cs.len() {
                    let (r, hist) = match law {
                        0 => reference(&before, l, Hertz, dt),
                        1 => reference(&before, l, hooke, dt),
                        2 => reference(&before, l, Jkr, dt),
                        3 => reference(&before, l, Sjkr(Hertz), dt),
                        4 => reference(&before, l, h2, dt),
                        _ => reference(&before, l, k2, dt),
                    };
                    let bits = |v: DVec3| v.to_array().map(f64::to_bits);
                    prop_assert_eq!(bits(lane(&out.force, l)), bits(r.force));
                    prop_assert_eq!(bits(lane(&out.torque_i, l)), bits(r.torque_i));
                    prop_assert_eq!(bits(lane(&out.torque_j, l)), bits(r.torque_j));
                    prop_assert_eq!(bits(lane(&out.hist, l)), bits(hist));
                }
            }
        }
    }

    proptest! {
        #[test]
        fn gather_writes_what_load_state_writes(
            seed in prop::collection::vec((v3(), v3(), v3(), 1e-4f64..1e-2, 1e-6f64..1.0), 12),
            pairs in prop::collection::vec((0u32..12, 0u32..12, 0u32..5), LANES),
        ) {
            let pos: Vec<DVec3> = seed.iter().map(|s| s.0).collect();
            let vel: Vec<DVec3> = seed.iter().map(|s| s.1).collect();
            let omega: Vec<DVec3> = seed.iter().map(|s| s.2 * 100.0).collect();
            let radius: Vec<f64> = seed.iter().map(|s| s.3).collect();
            let mass: Vec<f64> = seed.iter().map(|s| s.4).collect();
            let hist: Vec<[f64; 3]> = seed.iter().take(5).map(|s| (s.0 * 1e-5).to_array()).collect();
            let src = Sources {
                pos: bytemuck::cast_slice(&pos),
                vel: bytemuck::cast_slice(&vel),
                omega: bytemuck::cast_slice(&omega),
                radius: &radius,
                mass: &mass,
                hist: bytemuck::cast_slice(&hist),
                vel_dash: &[],
                omega_dash: &[],
            };
            let (mut i, mut j, mut h) = ([0; LANES], [0; LANES], [0; LANES]);
            for (l, &(a, b, c)) in pairs.iter().enumerate() {
                (i[l], j[l], h[l]) = (a, b, c);
            }
            let mut gathered = Lanes::default();
            gathered.gather(&src, &i, &j, &h);
            let mut loaded = Lanes::default();
            for l in 0..LANES {
                let (a, b) = (i[l] as usize, j[l] as usize);
                let d = pos[a] - pos[b];
                loaded.load_state(
                    l,
                    d,
                    d.length_squared(),
                    (radius[a], radius[b]),
                    (mass[a], mass[b]),
                    vel[a] - vel[b],
                    (omega[a], omega[b]),
                    DVec3::from_array(hist[h[l] as usize]),
                );
            }
            let bits = |l: &Lanes| {
                let mut v = vec![];
                for a in [l.d, l.v, l.wi, l.wj, l.hist] {
                    v.extend(a.iter().flatten().map(|x| x.to_bits()));
                }
                for a in [l.dist2, l.ri, l.rj, l.mi, l.mj] {
                    v.extend(a.iter().map(|x| x.to_bits()));
                }
                v
            };
            prop_assert_eq!(bits(&gathered), bits(&loaded));
        }
    }

    #[test]
    #[should_panic(expected = "index out of range")]
    fn gather_refuses_an_index_beyond_the_arrays() {
        let (x, r) = (vec![DVec3::ZERO; 2], vec![1e-3; 2]);
        let hist = [[0.0; 3]];
        let flat = bytemuck::cast_slice(&x);
        let src = Sources {
            pos: flat,
            vel: flat,
            omega: flat,
            radius: &r,
            mass: &r,
            hist: bytemuck::cast_slice(&hist),
            vel_dash: &[],
            omega_dash: &[],
        };
        let mut lanes = Lanes::default();
        let mut j = [1; LANES];
        j[3] = 2;
        lanes.gather(&src, &[0; LANES], &j, &[0; LANES]);
    }

    #[test]
    fn a_sliding_contact_is_truncated_to_the_coulomb_limit() {
        // A history far beyond μ F_n / k_t: the batch must take the slip branch.
        let mut lanes = Lanes::default();
        fill(&mut lanes, 0, &(DVec3::Z, 5e-4, 5e-4, 0.01, 1.0, DVec3::ZERO, DVec3::ZERO, DVec3::ZERO, DVec3::X, 0.0));
        lanes.pad(1);
        lanes.resolve(Hertz, 1e-6);
        let f = lane(&lanes.force, 0);
        let (fn_, ft) = (f.z, DVec3::new(f.x, f.y, 0.0).length());
        assert!((ft - 0.5 * fn_.abs()).abs() <= 1e-12 * fn_.abs(), "ft {ft} vs mu fn {}", 0.5 * fn_);
    }
}
