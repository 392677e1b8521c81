//! Materials and the mixing rules that give each pair of materials its contact parameters.
//!
//! For materials i and j (Johnson, *Contact Mechanics*, 1985; the same rules as LIGGGHTS):
//! - effective Young's modulus `E* = 1 / ((1 − ν_i²)/E_i + (1 − ν_j²)/E_j)`;
//! - effective shear modulus `G* = 1 / (2(2 − ν_i)(1 + ν_i)/E_i + 2(2 − ν_j)(1 + ν_j)/E_j)`;
//! - a rigid material contributes no compliance (its terms are zero);
//! - restitution, friction and rolling friction: the mean of the two materials' values, unless the
//!   scenario sets the pair explicitly;
//! - damping factor `β = ln e / √(ln² e + π²)` (β = 0 for e = 1);
//! - work of adhesion (JKR cohesion) `w = 2 √(γ_i γ_j)` from the surface energies γ (Israelachvili,
//!   *Intermolecular and Surface Forces*, 2011, the combining relation for dispersion forces), and
//!   cohesion energy density (SJKR cohesion) `k = √(k_i k_j)`, unless the scenario sets the pair.
//!
//! The effective radius `R* = R_i R_j / (R_i + R_j)` and mass `m* = m_i m_j / (m_i + m_j)` belong to the
//! particles and are formed per contact (a wall counts as infinite radius and mass: `R* = R`, `m* = m`).

use crate::error::ParamError;

/// A material, in SI units.
#[derive(Debug, Clone, PartialEq)]
pub struct Material {
    /// Name used to refer to it in a scenario.
    pub name: String,
    /// Young's modulus E, in Pa.
    pub young: f64,
    /// Poisson's ratio ν, in (−1, 0.5).
    pub poisson: f64,
    /// Density, in kg/m³ (for particles made of it).
    pub density: f64,
    /// Coefficient of restitution e, in (0, 1].
    pub restitution: f64,
    /// Coulomb friction coefficient μ ≥ 0.
    pub friction: f64,
    /// Rolling friction coefficient μ_r ≥ 0 (dimensionless; torque μ_r R* F_n).
    pub rolling_friction: f64,
    /// A rigid material (for walls): no elastic compliance, its E and ν are not used.
    pub rigid: bool,
    /// Surface energy γ, in J/m² (JKR cohesion; 0: none).
    pub surface_energy: f64,
    /// Cohesion energy density k, in J/m³ (SJKR cohesion, LIGGGHTS' `cohesionEnergyDensity`; 0: none).
    pub cohesion_energy_density: f64,
}

impl Material {
    /// A material with the given elastic constants, density, restitution and friction, no rolling friction.
    pub fn new(name: &str, young: f64, poisson: f64, density: f64, restitution: f64, friction: f64) -> Self {
        Material {
            name: name.to_string(),
            young,
            poisson,
            density,
            restitution,
            friction,
            rolling_friction: 0.0,
            rigid: false,
            surface_energy: 0.0,
            cohesion_energy_density: 0.0,
        }
    }

    /// A rigid wall material with the given restitution and friction.
    pub fn rigid(name: &str, restitution: f64, friction: f64) -> Self {
        Material { rigid: true, ..Material::new(name, f64::INFINITY, 0.0, 1.0, restitution, friction) }
    }

    /// Checks the physical ranges; `key` prefixes the names in messages.
    pub fn validate(&self, key: &str) -> Result<(), ParamError> {
        if !self.rigid {
            ParamError::check_positive(&format!("{key}.young"), self.young)?;
            if !(self.poisson > -1.0 && self.poisson < 0.5) {
                return Err(ParamError::new(
                    format!("{key}.poisson"),
                    self.poisson.to_string(),
                    "must be in (-1, 0.5)",
                ));
            }
            ParamError::check_positive(&format!("{key}.density"), self.density)?;
        }
        check_restitution(&format!("{key}.restitution"), self.restitution)?;
        ParamError::check_non_negative(&format!("{key}.friction"), self.friction)?;
        ParamError::check_non_negative(&format!("{key}.rolling_friction"), self.rolling_friction)?;
        ParamError::check_non_negative(&format!("{key}.surface_energy"), self.surface_energy)?;
        ParamError::check_non_negative(&format!("{key}.cohesion_energy_density"), self.cohesion_energy_density)?;
        Ok(())
    }

    fn normal_compliance(&self) -> f64 {
        if self.rigid { 0.0 } else { (1.0 - self.poisson * self.poisson) / self.young }
    }

    fn shear_compliance(&self) -> f64 {
        if self.rigid { 0.0 } else { 2.0 * (2.0 - self.poisson) * (1.0 + self.poisson) / self.young }
    }
}

fn check_restitution(name: &str, e: f64) -> Result<f64, ParamError> {
    if e.is_finite() && e > 0.0 && e <= 1.0 {
        Ok(e)
    } else {
        Err(ParamError::new(name, e.to_string(), "must be in (0, 1]"))
    }
}

/// Damping factor β = ln e / √(ln² e + π²) of a restitution coefficient (≤ 0).
pub fn damping_beta(e: f64) -> f64 {
    let l = e.ln();
    l / (l * l + std::f64::consts::PI * std::f64::consts::PI).sqrt()
}

/// Contact parameters of one pair of materials.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PairParams {
    /// Effective Young's modulus E*, in Pa.
    pub e_star: f64,
    /// Effective shear modulus G*, in Pa.
    pub g_star: f64,
    /// Coefficient of restitution of the pair.
    pub restitution: f64,
    /// Damping factor β = ln e / √(ln² e + π²).
    pub beta: f64,
    /// Friction coefficient of the pair.
    pub friction: f64,
    /// Rolling friction coefficient of the pair.
    pub rolling_friction: f64,
    /// √(S_t / S_n) = √(4 G* / E*): the ratio of the Hertz–Mindlin tangential to normal damping.
    pub damping_ratio_tn: f64,
    /// Work of adhesion w of the pair, in J/m² (JKR cohesion).
    pub work_of_adhesion: f64,
    /// Cohesion energy density k of the pair, in J/m³ (SJKR cohesion).
    pub cohesion_energy_density: f64,
}

/// Explicit values for one pair of materials, replacing the mixing rule.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct PairOverride {
    /// Restitution of the pair.
    pub restitution: Option<f64>,
    /// Friction coefficient of the pair.
    pub friction: Option<f64>,
    /// Rolling friction coefficient of the pair.
    pub rolling_friction: Option<f64>,
    /// Work of adhesion of the pair, J/m².
    pub work_of_adhesion: Option<f64>,
    /// Cohesion energy density of the pair, J/m³.
    pub cohesion_energy_density: Option<f64>,
}

/// Every material and the parameters of every pair, in a dense symmetric table.
#[derive(Debug, Clone, PartialEq)]
pub struct MaterialTable {
    materials: Vec<Material>,
    pairs: Vec<PairParams>,
}

impl MaterialTable {
    /// The table for `materials`, with `overrides[(i, j)]` replacing the mixed values of pair (i, j).
    pub fn new(materials: Vec<Material>, overrides: &[((usize, usize), PairOverride)]) -> Result<Self, ParamError> {
        if materials.is_empty() {
            return Err(ParamError::new("material", "none", "at least one material is needed"));
        }
        for (k, m) in materials.iter().enumerate() {
            m.validate(&format!("material[{k}] '{}'", m.name))?;
        }
        let n = materials.len();
        let mut pairs = Vec::with_capacity(n * n);
        for a in &materials {
            for b in &materials {
                let cn = a.normal_compliance() + b.normal_compliance();
                let cs = a.shear_compliance() + b.shear_compliance();
                // Two rigid materials give infinite moduli: only walls may be rigid, and walls never touch.
                let restitution = 0.5 * (a.restitution + b.restitution);
                pairs.push(PairParams {
                    e_star: 1.0 / cn,
                    g_star: 1.0 / cs,
                    restitution,
                    beta: damping_beta(restitution),
                    friction: 0.5 * (a.friction + b.friction),
                    rolling_friction: 0.5 * (a.rolling_friction + b.rolling_friction),
                    damping_ratio_tn: (4.0 * cn / cs).sqrt(),
                    work_of_adhesion: 2.0 * (a.surface_energy * b.surface_energy).sqrt(),
                    cohesion_energy_density: (a.cohesion_energy_density * b.cohesion_energy_density).sqrt(),
                });
            }
        }
        let mut table = MaterialTable { materials, pairs };
        for &((i, j), o) in overrides {
            if i >= n || j >= n {
                return Err(ParamError::new("pair", format!("({i}, {j})"), format!("material indices below {n}")));
            }
            for (a, b) in [(i, j), (j, i)] {
                let p = &mut table.pairs[a * n + b];
                if let Some(e) = o.restitution {
                    p.restitution = check_restitution("pair.restitution", e)?;
                    p.beta = damping_beta(e);
                }
                if let Some(f) = o.friction {
                    p.friction = ParamError::check_non_negative("pair.friction", f)?;
                }
                if let Some(f) = o.rolling_friction {
                    p.rolling_friction = ParamError::check_non_negative("pair.rolling_friction", f)?;
                }
                if let Some(w) = o.work_of_adhesion {
                    p.work_of_adhesion = ParamError::check_non_negative("pair.work_of_adhesion", w)?;
                }
                if let Some(k) = o.cohesion_energy_density {
                    p.cohesion_energy_density = ParamError::check_non_negative("pair.cohesion_energy_density", k)?;
                }
            }
        }
        Ok(table)
    }

    /// The materials, by index.
    pub fn materials(&self) -> &[Material] {
        &self.materials
    }

    /// Parameters of the pair of materials (i, j).
    #[inline]
    pub fn pair(&self, i: u32, j: u32) -> &PairParams {
        &self.pairs[i as usize * self.materials.len() + j as usize]
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn benchmark_material_gives_the_documented_moduli_and_beta() {
        // ../shared/bench/README.md: E* = 3.134796e6 Pa, G* = 5.561735e5 Pa, β = −0.3578571 (e = 0.3).
        let m = Material::new("bench", 5e6, 0.45, 2500.0, 0.3, 0.5);
        let t = MaterialTable::new(vec![m], &[]).unwrap();
        let p = t.pair(0, 0);
        assert!((p.e_star - 3.134796e6).abs() < 1.0);
        assert!((p.g_star - 5.561735e5).abs() < 0.1);
        assert!((p.beta + 0.3578571).abs() < 1e-7);
        assert_eq!(damping_beta(1.0), 0.0);
    }

    #[test]
    fn rigid_wall_contributes_no_compliance_and_overrides_apply_both_ways() {
        let al = Material::new("al", 7.0e10, 0.33, 2699.0, 0.5, 0.2);
        let wall = Material::rigid("wall", 0.9, 0.6);
        let o = PairOverride { friction: Some(0.1), ..Default::default() };
        let t = MaterialTable::new(vec![al, wall], &[((0, 1), o)]).unwrap();
        assert!((t.pair(0, 1).e_star - 7.0e10 / (1.0 - 0.33 * 0.33)).abs() < 1.0);
        assert_eq!(t.pair(1, 0).friction, 0.1);
        assert!((t.pair(0, 1).restitution - 0.7).abs() < 1e-15);
        let bad = Material { poisson: 0.5, ..Material::new("x", 1e6, 0.3, 1000.0, 0.5, 0.5) };
        assert!(MaterialTable::new(vec![bad], &[]).unwrap_err().to_string().contains("poisson"));
    }
}
