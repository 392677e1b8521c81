//! Coarse-grained continuum fields of a granular system on a grid: density, solid fraction, velocity and
//! stress (Goldhirsch 2010, *Granular Matter* 12:239; Weinhart, Thornton, Luding & Bokhove 2012, *Granular
//! Matter* 14:289 — the method of MercuryDPM's coarse-graining), with a Gaussian or a Lucy kernel φ of a
//! width you set.
//!
//! At a point r:
//!
//! - density ρ = Σ_i m_i φ(r − r_i), solid fraction ν = Σ_i V_i φ(r − r_i) (V_i the sphere's volume);
//! - velocity V = j / ρ with the momentum density j = Σ_i m_i v_i φ(r − r_i);
//! - kinetic stress σᵏ = Σ_i m_i v_i ⊗ v_i φ(r − r_i) − ρ V ⊗ V;
//! - contact stress σᶜ = Σ_contacts f_i ⊗ (r_i − r_o) ∫₀¹ φ(r − r_i − s (r_o − r_i)) ds, with f_i the force
//!   on particle i and r_o the other particle's centre (minimum image) or the nearest point of the wall's
//!   surface: the force is spread along the branch, so that the fields satisfy the momentum balance
//!   ∂(ρV)/∂t = −∇·σ + ρ g at every point (compressive positive: a bed at rest has σ_zz > 0 and
//!   ∂σ_zz/∂z = −ρ g).
//!
//! Axes with one grid point are averaged instead: there the kernel is the indicator of the grid's
//! `[min, max]` over its length, so a grid of `[1, 1, n]` points is a profile along z over the box's
//! cross-section (the particles whose centre is over it, the part of each branch inside), and `[1, 1, 1]`
//! the box's average. The kernel is over the resolved axes (d of them): the Gaussian
//! (2π w²)^(−d/2) exp(−|r|²/2w²), w its standard deviation, cut off at 5 w (it misses a share of the mass
//! below 1.6·10⁻⁵ in 3D, 5.7·10⁻⁷ in 1D; the branch integrals are not cut); the Lucy kernel
//! (1 + 3 r/c)(1 − r/c)³ normalised in d dimensions, c = the width its cut-off radius (its standard
//! deviation along one axis is c √(2/21) = 0.309 c). Along a branch, the Gaussian is integrated in closed
//! form (erf), the Lucy kernel by 8-point Gauss–Legendre on each side of the branch's point nearest to r
//! (exact along the branch's direction in 1D, where the kernel is a polynomial there).
//!
//! In a periodic box the particles are taken wrapped into it, and their images and those of the branches
//! count where the kernel reaches across a periodic face.

use glam::{DMat3, DVec3};

use crate::System;
use crate::measure::Region;

/// The smoothing function of [`Grid`].
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Kernel {
    /// exp(−r²/2w²), w the width (standard deviation), cut off at 5 w.
    Gaussian,
    /// Lucy's polynomial (1 + 3 r/c)(1 − r/c)³, zero beyond c = the width.
    Lucy,
}

impl std::fmt::Display for Kernel {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(match self {
            Kernel::Gaussian => "gaussian",
            Kernel::Lucy => "lucy",
        })
    }
}

impl std::str::FromStr for Kernel {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, String> {
        match s {
            "gaussian" => Ok(Kernel::Gaussian),
            "lucy" => Ok(Kernel::Lucy),
            _ => Err(format!("unknown kernel '{s}': gaussian or lucy")),
        }
    }
}

/// Where the fields are evaluated: `points` evenly spaced points along each axis from `region.min` to
/// `region.max` (ends included), an axis with one point being averaged over (see the module's text).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Grid {
    /// The box, m.
    pub region: Region,
    /// Points along x, y and z (each at least 1).
    pub points: [usize; 3],
    /// The smoothing function.
    pub kernel: Kernel,
    /// The kernel's width: the Gaussian's standard deviation or the Lucy kernel's cut-off radius, m.
    pub width: f64,
}

impl Grid {
    /// Whether each axis is resolved (more than one point) rather than averaged.
    pub fn resolved(&self) -> [bool; 3] {
        self.points.map(|n| n > 1)
    }

    /// The number of points.
    pub fn len(&self) -> usize {
        self.points.iter().product()
    }

    /// Whether the grid has no point.
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    /// The spacing between points along each axis (0 along averaged axes), m.
    pub fn spacing(&self) -> DVec3 {
        let d = self.region.max - self.region.min;
        DVec3::from_array(std::array::from_fn(|k| {
            if self.points[k] > 1 { d[k] / (self.points[k] - 1) as f64 } else { 0.0 }
        }))
    }

    /// The first point: `region.min` along resolved axes, the middle of the box along averaged ones, m.
    pub fn origin(&self) -> DVec3 {
        let mid = (self.region.min + self.region.max) * 0.5;
        DVec3::from_array(std::array::from_fn(|k| if self.points[k] > 1 { self.region.min[k] } else { mid[k] }))
    }

    /// The point of index `n` (x fastest, then y, then z, as VTK image data orders them), m.
    pub fn point(&self, n: usize) -> DVec3 {
        let [nx, ny, _] = self.points;
        let idx = [n % nx, (n / nx) % ny, n / (nx * ny)];
        self.origin() + self.spacing() * DVec3::from_array(idx.map(|i| i as f64))
    }

    /// How far from a particle or branch the kernel reaches, m.
    fn reach(&self) -> f64 {
        match self.kernel {
            Kernel::Gaussian => GAUSS_CUT * self.width,
            Kernel::Lucy => self.width,
        }
    }

    /// The kernel's dimension: the number of resolved axes.
    fn dims(&self) -> i32 {
        self.resolved().iter().filter(|&&r| r).count() as i32
    }

    /// The product of the averaged axes' lengths (m^(3 − d)), which the sums are divided by.
    fn averaged_measure(&self) -> f64 {
        let d = self.region.max - self.region.min;
        (0..3).filter(|&k| self.points[k] <= 1).map(|k| d[k]).product()
    }
}

/// Where the Gaussian is cut off, in widths.
const GAUSS_CUT: f64 = 5.0;

/// The coarse-grained fields at the points of a [`Grid`] (index as [`Grid::point`]).
#[derive(Debug, Clone, PartialEq)]
pub struct Fields {
    /// Where they were evaluated.
    pub grid: Grid,
    /// Density, kg/m³.
    pub density: Vec<f64>,
    /// Solid fraction (volume of the spheres per volume).
    pub solid_fraction: Vec<f64>,
    /// Velocity, the momentum density over the density (zero where the density is), m/s.
    pub velocity: Vec<DVec3>,
    /// The kinetic part of the stress, Pa (symmetric).
    pub kinetic_stress: Vec<DMat3>,
    /// The contact part of the stress as summed (f ⊗ branch: row the force's component), Pa.
    pub contact_stress: Vec<DMat3>,
}

impl Fields {
    /// The stress at point `n`, contact and kinetic parts, symmetrised (compressive positive), Pa.
    pub fn stress(&self, n: usize) -> DMat3 {
        let s = self.contact_stress[n] + self.kinetic_stress[n];
        (s + s.transpose()) * 0.5
    }
}

/// The fields of `sys` at the points of `grid` (see the module's text for the formulas).
pub fn coarse_grain(sys: &System, grid: &Grid) -> Fields {
    let p = sys.particles();
    let contacts = sys.contacts();
    let periodic = contacts.and_then(|c| c.periodic());
    let at = |i: usize| periodic.map_or(p.pos[i], |b| b.wrap(p.pos[i]));
    let n = grid.len();
    let (mut rho, mut nu, mut mom) = (vec![0.0; n], vec![0.0; n], vec![DVec3::ZERO; n]);
    let (mut kin, mut con) = (vec![DMat3::ZERO; n], vec![DMat3::ZERO; n]);
    let k = KernelEval::new(grid);
    let shifts = periodic.map_or(vec![DVec3::ZERO], |b| images(b.lengths(), k.reach));
    for i in 0..p.len() {
        let (m, v) = (p.mass[i], p.vel[i]);
        let volume = 4.0 / 3.0 * std::f64::consts::PI * p.radius[i].powi(3);
        for s in &shifts {
            let x = at(i) + *s;
            if !k.averaged_inside(x) {
                continue;
            }
            k.each_point(x, x, |idx, r| {
                let phi = k.value(r - x);
                rho[idx] += m * phi;
                nu[idx] += volume * phi;
                mom[idx] += m * phi * v;
                kin[idx] += outer(m * phi * v, v);
            });
        }
    }
    for c in contacts.map(|c| c.records(p, sys.time)).unwrap_or_default() {
        let tensor = -outer(c.force, c.branch);
        for s in &shifts {
            let a = at(c.i) + *s;
            let Some((s0, s1)) = k.averaged_span(a, c.branch) else { continue };
            k.each_point(a, a + c.branch, |idx, r| {
                let w = k.along(r - a, c.branch, s0, s1);
                if w != 0.0 {
                    con[idx] += tensor * w;
                }
            });
        }
    }
    let per = 1.0 / grid.averaged_measure();
    let mut velocity = vec![DVec3::ZERO; n];
    for idx in 0..n {
        rho[idx] *= per;
        nu[idx] *= per;
        let v = if rho[idx] > 0.0 { mom[idx] * per / rho[idx] } else { DVec3::ZERO };
        velocity[idx] = v;
        kin[idx] = kin[idx] * per - outer(rho[idx] * v, v);
        con[idx] *= per;
    }
    Fields { grid: *grid, density: rho, solid_fraction: nu, velocity, kinetic_stress: kin, contact_stress: con }
}

/// The shifts to the periodic images that may reach the grid: the combinations of −m L … m L on the
/// periodic axes, m = ⌈reach / L⌉ + 1 (a grid may extend past the box; the points out of reach of an image
/// are skipped at once).
fn images(len: DVec3, reach: f64) -> Vec<DVec3> {
    let mut shifts = vec![DVec3::ZERO];
    for k in 0..3 {
        if len[k] > 0.0 {
            let m = (reach / len[k]).ceil() as i32 + 1;
            let step = DVec3::from_array(std::array::from_fn(|a| if a == k { len[k] } else { 0.0 }));
            shifts = shifts.iter().flat_map(|&s| (-m..=m).map(move |j| s + step * f64::from(j))).collect();
        }
    }
    shifts
}

/// a ⊗ b: the matrix whose element (row r, column c) is a_r b_c.
fn outer(a: DVec3, b: DVec3) -> DMat3 {
    DMat3::from_cols(a * b.x, a * b.y, a * b.z)
}

/// The standard normal distribution's cumulative function.
fn gauss_cdf(x: f64) -> f64 {
    0.5 * libm::erfc(-x / std::f64::consts::SQRT_2)
}

/// 8-point Gauss–Legendre nodes on [−1, 1] (positive half) and their weights.
const GL_NODES: [f64; 4] =
    [0.183_434_642_495_649_8, 0.525_532_409_916_329, 0.796_666_477_413_626_7, 0.960_289_856_497_536_3];
const GL_WEIGHTS: [f64; 4] =
    [0.362_683_783_378_362, 0.313_706_645_877_887_3, 0.222_381_034_453_374_5, 0.101_228_536_290_376_3];

/// The kernel of one grid, its normalisation, resolved axes and points' geometry worked out once.
struct KernelEval {
    grid: Grid,
    /// The grid's first point and spacing, m.
    origin: DVec3,
    spacing: DVec3,
    resolved: DVec3,
    dims: i32,
    width: f64,
    reach: f64,
    /// The kernel's value at r = 0 (Gaussian) or its normalisation (Lucy), 1/m^d.
    norm: f64,
}

impl KernelEval {
    fn new(grid: &Grid) -> Self {
        let dims = grid.dims();
        let w = grid.width;
        let norm = match (grid.kernel, dims) {
            (_, 0) => 1.0,
            (Kernel::Gaussian, d) => (std::f64::consts::TAU * w * w).powf(-f64::from(d) / 2.0),
            (Kernel::Lucy, 1) => 5.0 / (4.0 * w),
            (Kernel::Lucy, 2) => 5.0 / (std::f64::consts::PI * w * w),
            (Kernel::Lucy, _) => 105.0 / (16.0 * std::f64::consts::PI * w.powi(3)),
        };
        let resolved = DVec3::from_array(grid.resolved().map(|r| if r { 1.0 } else { 0.0 }));
        KernelEval {
            grid: *grid,
            origin: grid.origin(),
            spacing: grid.spacing(),
            resolved,
            dims,
            width: w,
            reach: grid.reach(),
            norm,
        }
    }

    /// Whether `x` is within the grid's range along every averaged axis.
    fn averaged_inside(&self, x: DVec3) -> bool {
        let (lo, hi) = (self.grid.region.min, self.grid.region.max);
        (0..3).all(|k| self.resolved[k] > 0.0 || (x[k] >= lo[k] && x[k] <= hi[k]))
    }

    /// The part [s0, s1] of the branch from `a` to `a + b` (s from 0 to 1) inside the grid's range along
    /// every averaged axis; `None` if there is none.
    fn averaged_span(&self, a: DVec3, b: DVec3) -> Option<(f64, f64)> {
        let (lo, hi) = (self.grid.region.min, self.grid.region.max);
        let (mut s0, mut s1) = (0.0f64, 1.0f64);
        for k in (0..3).filter(|&k| self.resolved[k] == 0.0) {
            if b[k] == 0.0 {
                if a[k] < lo[k] || a[k] > hi[k] {
                    return None;
                }
            } else {
                let (t0, t1) = ((lo[k] - a[k]) / b[k], (hi[k] - a[k]) / b[k]);
                s0 = s0.max(t0.min(t1));
                s1 = s1.min(t0.max(t1));
            }
        }
        (s1 > s0).then_some((s0, s1))
    }

    /// The kernel at the offset `d` (its averaged components ignored), 1/m^d.
    fn value(&self, d: DVec3) -> f64 {
        let r2 = (d * self.resolved).length_squared();
        let w = self.width;
        match self.grid.kernel {
            Kernel::Gaussian => {
                if r2 > (GAUSS_CUT * w).powi(2) {
                    0.0
                } else {
                    self.norm * (-0.5 * r2 / (w * w)).exp()
                }
            }
            Kernel::Lucy => self.lucy(r2.sqrt()),
        }
    }

    fn lucy(&self, r: f64) -> f64 {
        let t = r / self.width;
        if t >= 1.0 { 0.0 } else { self.norm * (1.0 + 3.0 * t) * (1.0 - t).powi(3) }
    }

    /// ∫_{s0}^{s1} φ(d − s b) ds: the kernel along the branch `b` seen from the offset `d` of the point
    /// from the branch's start (averaged components ignored), 1/m^d.
    fn along(&self, d: DVec3, b: DVec3, s0: f64, s1: f64) -> f64 {
        let (d, b) = (d * self.resolved, b * self.resolved);
        let len = b.length();
        if self.dims == 0 || len < 1e-12 * self.width {
            return self.value(d) * (s1 - s0);
        }
        let t0 = d.dot(b) / len;
        let perp2 = (d.length_squared() - t0 * t0).max(0.0);
        let (x0, x1) = (s0 * len, s1 * len);
        let w = self.width;
        match self.grid.kernel {
            Kernel::Gaussian => {
                let across = (std::f64::consts::TAU * w * w).powf(-f64::from(self.dims - 1) / 2.0);
                across * (-0.5 * perp2 / (w * w)).exp() * (gauss_cdf((x1 - t0) / w) - gauss_cdf((x0 - t0) / w)) / len
            }
            Kernel::Lucy => {
                if perp2 >= w * w {
                    return 0.0;
                }
                let half = (w * w - perp2).sqrt();
                let (lo, hi) = (x0.max(t0 - half), x1.min(t0 + half));
                let mut sum = 0.0;
                // Each side of the nearest point, where the integrand is smooth.
                for (a, b) in [(lo, hi.min(t0)), (lo.max(t0), hi)] {
                    if b > a {
                        let (mid, rad) = (0.5 * (a + b), 0.5 * (b - a));
                        for (x, wt) in GL_NODES.iter().zip(GL_WEIGHTS) {
                            for u in [mid - rad * x, mid + rad * x] {
                                sum += wt * rad * self.lucy((perp2 + (u - t0) * (u - t0)).sqrt());
                            }
                        }
                    }
                }
                sum / len
            }
        }
    }

    /// Calls `f(index, point)` for the grid points within the kernel's reach of the segment from `a` to
    /// `b` (its bounding box grown by the reach along the resolved axes).
    fn each_point(&self, a: DVec3, b: DVec3, mut f: impl FnMut(usize, DVec3)) {
        let (o, h, pts) = (self.origin, self.spacing, self.grid.points);
        let mut range = [(0usize, 0usize); 3];
        for k in 0..3 {
            if pts[k] > 1 {
                let lo = ((a[k].min(b[k]) - self.reach - o[k]) / h[k]).ceil().max(0.0);
                let hi = ((a[k].max(b[k]) + self.reach - o[k]) / h[k]).floor().min((pts[k] - 1) as f64);
                if hi < lo {
                    return;
                }
                range[k] = (lo as usize, hi as usize);
            }
        }
        for iz in range[2].0..=range[2].1 {
            for iy in range[1].0..=range[1].1 {
                for ix in range[0].0..=range[0].1 {
                    let idx = ix + pts[0] * (iy + pts[1] * iz);
                    f(idx, o + h * DVec3::new(ix as f64, iy as f64, iz as f64));
                }
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn grid(kernel: Kernel, points: [usize; 3], width: f64) -> Grid {
        Grid { region: Region { min: DVec3::ZERO, max: DVec3::ONE }, points, kernel, width }
    }

    /// Each kernel integrates to 1 over its resolved axes (midpoint sums over a fine lattice).
    #[test]
    fn the_kernels_are_normalised_in_one_two_and_three_dimensions() {
        for kernel in [Kernel::Gaussian, Kernel::Lucy] {
            for (points, d) in [([1, 1, 9], 1), ([1, 9, 9], 2), ([9, 9, 9], 3)] {
                let k = KernelEval::new(&grid(kernel, points, 0.1));
                let (h, m) = (0.004, 150i32);
                let mut sum = 0.0;
                let axes: Vec<usize> = (0..3).filter(|&a| points[a] > 1).collect();
                let cells = (2 * m) as usize;
                for c in 0..cells.pow(d) {
                    let mut x = DVec3::ZERO;
                    for (j, &a) in axes.iter().enumerate() {
                        let ia = (c / cells.pow(j as u32)) % cells;
                        x[a] = (ia as f64 - f64::from(m) + 0.5) * h;
                    }
                    sum += k.value(x) * h.powi(d as i32);
                }
                assert!((sum - 1.0).abs() < 2e-4, "{kernel} in {d}D: {sum}");
            }
        }
    }

    /// The branch integral against a fine midpoint sum of the kernel along the branch, at points near and
    /// across it, in 1, 2 and 3 dimensions.
    #[test]
    fn the_branch_integrals_match_a_fine_sum_along_the_branch() {
        let b = DVec3::new(0.03, -0.05, 0.08);
        for kernel in [Kernel::Gaussian, Kernel::Lucy] {
            for points in [[1, 1, 9], [9, 1, 9], [9, 9, 9]] {
                let k = KernelEval::new(&grid(kernel, points, 0.1));
                for d in [DVec3::ZERO, DVec3::new(0.02, 0.01, 0.05), DVec3::new(-0.06, 0.07, -0.03), b * 0.5] {
                    let (s0, s1) = (0.1, 0.9);
                    let exact = k.along(d, b, s0, s1);
                    let m = 20000;
                    let sum: f64 = (0..m)
                        .map(|j| {
                            let s = s0 + (s1 - s0) * (j as f64 + 0.5) / m as f64;
                            k.value(d - s * b)
                        })
                        .sum::<f64>()
                        * (s1 - s0)
                        / m as f64;
                    assert!(
                        (exact - sum).abs() < 1e-6 * sum.abs().max(k.norm),
                        "{kernel} {points:?} {d}: {exact} vs {sum}"
                    );
                }
            }
        }
    }

    #[test]
    fn the_grid_orders_its_points_x_first_and_centres_averaged_axes() {
        let g = Grid {
            region: Region { min: DVec3::new(0.0, 1.0, 2.0), max: DVec3::new(1.0, 3.0, 4.0) },
            points: [3, 1, 5],
            kernel: Kernel::Gaussian,
            width: 0.1,
        };
        assert_eq!(g.len(), 15);
        assert_eq!(g.point(0), DVec3::new(0.0, 2.0, 2.0));
        assert_eq!(g.point(2), DVec3::new(1.0, 2.0, 2.0));
        assert_eq!(g.point(3), DVec3::new(0.0, 2.0, 2.5));
        assert_eq!(g.point(14), DVec3::new(1.0, 2.0, 4.0));
        assert_eq!("lucy".parse::<Kernel>(), Ok(Kernel::Lucy));
        assert!("box".parse::<Kernel>().unwrap_err().contains("gaussian or lucy"));
    }
}
