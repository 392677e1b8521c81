//! Plausibility warnings: values a scenario may hold on purpose but that are far more often a unit or
//! sign mistake (millimetres typed as metres, an STL in mm read without `scale`, gravity pointing up, a
//! modulus in GPa typed as Pa). They never refuse a scenario: `sable check` and `sable run` print them.

use glam::DVec3;
use sable::wall::Shape;

use crate::Scenario;

/// Young's moduli, Pa, outside which no solid lies: soft gels are about 1 kPa, diamond 1.2 TPa.
pub const YOUNG_RANGE: (f64, f64) = (1e3, 1.2e12);

/// Densities, kg/m³, outside which no solid lies: silica aerogel is about 1 kg/m³, osmium 22 590.
pub const DENSITY_RANGE: (f64, f64) = (1.0, 2.3e4);

/// How many times the size of the scene (domain, particles and insertion regions) a mesh may span
/// before it reads as a file in another unit.
pub const MESH_SCENE_RATIO: f64 = 100.0;

/// Coarse-grained grids from this many points on are said to be costly (a frame of 10⁶ points took 12 s
/// and 170 MB when measured).
pub const COSTLY_GRID_POINTS: usize = 100_000;

/// The warnings for `s`, each one line.
pub fn warnings(s: &Scenario) -> Vec<String> {
    let mut out = Vec::new();
    if let Some(g) = &s.granular {
        for m in g.materials.materials() {
            let name = &m.name;
            if !(YOUNG_RANGE.0..=YOUNG_RANGE.1).contains(&m.young) {
                out.push(format!(
                    "material '{name}': young = {:e} Pa is outside what any solid has ({:e} to {:e} Pa): a unit \
                     mistake (GPa is 1e9 Pa)?",
                    m.young, YOUNG_RANGE.0, YOUNG_RANGE.1
                ));
            }
            if !(DENSITY_RANGE.0..=DENSITY_RANGE.1).contains(&m.density) {
                out.push(format!(
                    "material '{name}': density = {:e} kg/m³ is outside what any solid has ({:e} to {:e} kg/m³): a \
                     unit mistake (g/cm³ is 1000 kg/m³)?",
                    m.density, DENSITY_RANGE.0, DENSITY_RANGE.1
                ));
            }
        }
        if let Some((lo, hi)) = scene(s) {
            let size = (hi - lo).max_element();
            for (w, name) in g.walls.iter().zip(&g.wall_names) {
                if let Shape::Mesh { mesh, .. } = &w.shape {
                    let (a, b) = mesh.bounds();
                    let span = (b - a).max_element();
                    if span > MESH_SCENE_RATIO * size {
                        out.push(format!(
                            "mesh '{name}' spans {span:.3e} m, {:.0} times the scene ({size:.3e} m: the domain, the \
                             particles and the insertion regions): a file in millimetres read without `scale = 0.001`?",
                            span / size
                        ));
                    }
                }
            }
        }
    }
    let g = s.field.gravity;
    if g.z > 0.0 && g.z > 0.5 * g.length() {
        out.push(format!("gravity = {g} m/s² points up (+z): particles will fall towards +z (a sign mistake?)"));
    }
    if let Some((lo, hi)) = s.domain {
        for m in &s.measures {
            let r = &m.region;
            if r.max.cmplt(lo).any() || r.min.cmpgt(hi).any() {
                out.push(format!(
                    "[[measure]] '{}' ({} to {} m) lies outside the domain ({lo} to {hi} m): it will measure nothing",
                    m.name, r.min, r.max
                ));
            }
        }
    }
    for cg in &s.coarse_grains {
        let n: usize = cg.grid.points.iter().product();
        if n >= COSTLY_GRID_POINTS {
            out.push(format!(
                "[[coarse_grain]] '{}' has {n} grid points: each frame costs about {:.1} s and {:.0} MB (10⁶ points \
                 took 12 s and 170 MB a frame): fewer points, or a longer interval",
                cg.name,
                12.0 * n as f64 / 1e6,
                170.0 * n as f64 / 1e6
            ));
        }
    }
    for (k, src) in s.sources.iter().enumerate() {
        let r = src.sizes.min;
        if !src.region.holds(r) {
            let (lo, hi) = src.region.bounds();
            out.push(format!(
                "[[insert]] {}: its region ({lo} to {hi} m) cannot hold a particle of its smallest radius {r:e} m: it \
                 will insert nothing (radii in millimetres typed as metres?)",
                k + 1
            ));
        }
    }
    out
}

/// The finite box that holds the domain's finite bounds, the particles and the insertion regions, m
/// (`None` when all of them are empty or unbounded).
fn scene(s: &Scenario) -> Option<(DVec3, DVec3)> {
    let mut lo = DVec3::INFINITY;
    let mut hi = DVec3::NEG_INFINITY;
    let mut add = |x: DVec3| {
        if x.is_finite() {
            lo = lo.min(x);
            hi = hi.max(x);
        }
    };
    if let Some((a, b)) = s.domain.filter(|(a, b)| a.is_finite() && b.is_finite()) {
        add(a);
        add(b);
    }
    for x in &s.particles.pos {
        add(*x);
    }
    for src in &s.sources {
        let (a, b) = src.region.bounds();
        add(a);
        add(b);
    }
    (lo.cmple(hi).all() && (hi - lo).max_element() > 0.0).then_some((lo, hi))
}
