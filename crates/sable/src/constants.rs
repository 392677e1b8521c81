//! Physical constants (SI, CODATA 2022 unless marked).

/// Vacuum permittivity ε0, in F/m.
pub const EPSILON_0: f64 = 8.8541878188e-12;

/// Coulomb constant k = 1/(4π ε0), in N·m²/C².
pub const COULOMB_K: f64 = 1.0 / (4.0 * std::f64::consts::PI * EPSILON_0);

/// Elementary charge e, in C (exact since the 2019 SI redefinition).
pub const ELEMENTARY_CHARGE: f64 = 1.602_176_634e-19;

/// Electron mass m_e, in kg (CODATA 2018, which `examples/thomson.toml`'s charge-to-mass ratio is written
/// with; 2022's is 9.1093837139e-31).
pub const ELECTRON_MASS: f64 = 9.109_383_701_5e-31;

/// Standard acceleration of gravity used by default, in m/s².
pub const STANDARD_GRAVITY: f64 = 9.81;

/// Vacuum permeability μ0, in N/A² (CODATA 2022: 1.25663706127e-6, within 2e-10 of 4π·1e-7 relatively).
pub const MU0: f64 = 1.256_637_061_27e-6;
