//! A PNG snapshot of the particles: a shaded orthographic view along +y (x to the right, z up), with a
//! depth buffer so that nearer spheres hide farther ones, coloured by material, inside axes in metres, with
//! the time, a scale bar, a legend of the materials and the walls drawn as their outlines in the view.

use std::path::Path;

use glam::DVec3;
use plotters::prelude::*;

use sable::System;
use sable::wall::Shape;

use crate::CliError;
use crate::output;

const PALETTE: [[f64; 3]; 6] = [
    [0.85, 0.55, 0.25],
    [0.30, 0.55, 0.85],
    [0.40, 0.75, 0.40],
    [0.80, 0.35, 0.40],
    [0.60, 0.45, 0.80],
    [0.75, 0.75, 0.30],
];

/// Margins around the plotting area, px: left (the z labels), right (the legend), top (the title),
/// bottom (the x labels).
const LEFT: u32 = 90;
const RIGHT: u32 = 190;
const TOP: u32 = 40;
const BOTTOM: u32 = 50;

fn err(path: &Path, e: impl std::fmt::Display) -> CliError {
    CliError::Output(format!("cannot draw {}: {e}", path.display()))
}

/// The walls still there as polylines in the (x, z) plane of the view, where their motion has taken them:
/// a plane seen edge-on as a long line, a cylinder along y as its circle (else its two side lines), a disc
/// or a rectangle as its outline, a mesh as its triangles' edges.
fn wall_lines(sys: &System, reach: f64) -> Vec<Vec<(f64, f64)>> {
    let mut lines = Vec::new();
    let xz = |p: DVec3| (p.x, p.z);
    let circle = |c: DVec3, n: DVec3, r: f64| -> Vec<(f64, f64)> {
        let u = n.any_orthonormal_vector();
        let v = n.cross(u);
        (0..=64)
            .map(|k| {
                let a = std::f64::consts::TAU * k as f64 / 64.0;
                xz(c + r * (a.cos() * u + a.sin() * v))
            })
            .collect()
    };
    // Walls taken away (`until`) are not drawn.
    for w in sys.contacts().map(|c| c.walls()).unwrap_or_default().iter().filter(|w| sys.time < w.until) {
        match w.at(sys.time).shape {
            Shape::Plane { point, normal } => {
                // Seen edge-on only when the normal lies (nearly) in the view plane.
                let d = DVec3::new(-normal.z, 0.0, normal.x);
                if d.length() > 1e-6 {
                    let d = d.normalize() * reach;
                    lines.push(vec![xz(point - d), xz(point + d)]);
                }
            }
            Shape::Cylinder { point, axis, radius, length } => {
                if axis.y.abs() > 0.999 {
                    lines.push(circle(point, axis, radius));
                } else {
                    let side = DVec3::new(-axis.z, 0.0, axis.x).normalize_or_zero() * radius;
                    let (a, b) = if length.is_finite() {
                        (point, point + axis * length)
                    } else {
                        (point - axis * reach, point + axis * reach)
                    };
                    lines.push(vec![xz(a + side), xz(b + side)]);
                    lines.push(vec![xz(a - side), xz(b - side)]);
                }
            }
            Shape::Disc { center, normal, radius, inner_radius } => {
                lines.push(circle(center, normal, radius));
                if inner_radius > 0.0 {
                    lines.push(circle(center, normal, inner_radius));
                }
            }
            Shape::Rectangle { center, normal, edge, half } => {
                let (u, v) = (edge * half[0], normal.cross(edge) * half[1]);
                let c = [center + u + v, center - u + v, center - u - v, center + u - v, center + u + v];
                lines.push(c.iter().map(|&p| xz(p)).collect());
            }
            Shape::Mesh { mesh, rotation, offset } => {
                for t in mesh.triangles() {
                    let p = t.map(|k| rotation * mesh.vertices()[k as usize] + offset);
                    lines.push(vec![xz(p[0]), xz(p[1]), xz(p[2]), xz(p[0])]);
                }
            }
        }
    }
    lines
}

/// The chart of the view, metres on both axes.
type ViewChart<'a, DB> =
    ChartContext<'a, DB, Cartesian2d<plotters::coord::types::RangedCoordf64, plotters::coord::types::RangedCoordf64>>;

/// The chart of the view: drawn twice (the axes under the particles, the walls and legend over them), so
/// one builder, that both passes map the same metres to the same pixels.
fn view<'a, DB: DrawingBackend>(
    root: &'a DrawingArea<DB, plotters::coord::Shift>,
    caption: &str,
    x: std::ops::Range<f64>,
    z: std::ops::Range<f64>,
) -> Result<ViewChart<'a, DB>, DrawingAreaErrorKind<DB::ErrorType>> {
    ChartBuilder::on(root)
        .caption(caption, ("sans-serif", 20))
        .margin_top(8)
        .margin_right(RIGHT)
        .set_label_area_size(LabelAreaPosition::Left, LEFT)
        .set_label_area_size(LabelAreaPosition::Bottom, BOTTOM)
        .build_cartesian_2d(x, z)
}

/// A round length for a scale bar of about a fifth of `span` (m): 1, 2 or 5 × 10^k, and its label.
fn scale_bar(span: f64) -> (f64, String) {
    let target = span / 5.0;
    let k = target.log10().floor();
    let base = 10f64.powf(k);
    let len = [5.0, 2.0, 1.0].into_iter().map(|m| m * base).find(|&l| l <= target).unwrap_or(base);
    let label = match len {
        l if l >= 1.0 => format!("{} m", l),
        l if l >= 1e-3 => format!("{} mm", (l * 1e3 * 1e6).round() / 1e6),
        l => format!("{} µm", (l * 1e6 * 1e6).round() / 1e6),
    };
    (len, label)
}

/// Renders the particles of `sys` (the materials named `materials`) into a PNG whose view is at most
/// `size` pixels on its longer side.
pub fn snapshot(path: &Path, sys: &System, materials: &[String], size: u32) -> Result<(), CliError> {
    crate::plot::register_font();
    let p = sys.particles();
    let n = p.len();
    let (mut lo, mut hi) = ([f64::INFINITY; 2], [f64::NEG_INFINITY; 2]);
    for i in 0..n {
        let (x, z, r) = (p.pos[i].x, p.pos[i].z, p.radius[i].max(0.0));
        if !(x.is_finite() && z.is_finite()) {
            continue;
        }
        lo = [lo[0].min(x - r), lo[1].min(z - r)];
        hi = [hi[0].max(x + r), hi[1].max(z + r)];
    }
    if !lo[0].is_finite() {
        lo = [0.0, 0.0];
        hi = [1.0, 1.0];
    }
    let span = (hi[0] - lo[0]).max(hi[1] - lo[1]).max(1e-12);
    let margin = 0.05 * span;
    let (x0, x1, z0, z1) = (lo[0] - margin, hi[0] + margin, lo[1] - margin, hi[1] + margin);
    let scale = f64::from(size) / (span + 2.0 * margin);
    let (w, h) = (
        ((x1 - x0) * scale).ceil().max(1.0) as u32 + LEFT + RIGHT,
        ((z1 - z0) * scale).ceil().max(1.0) as u32 + TOP + BOTTOM,
    );
    let mut pixels = vec![250u8; (w * h * 3) as usize];
    let caption = format!("t = {:e} s, {} particles", crate::vtk::tidy_time(sys.time), n);
    // The axes first: they fix where the plotting area is, in pixels.
    let (cols, rows) = {
        let root = BitMapBackend::with_buffer(&mut pixels, (w, h)).into_drawing_area();
        root.fill(&RGBColor(250, 250, 250)).map_err(|e| err(path, e))?;
        let mut chart = view(&root, &caption, x0..x1, z0..z1).map_err(|e| err(path, e))?;
        chart
            .configure_mesh()
            .disable_mesh()
            .x_desc("x (m)")
            .y_desc("z (m)")
            .x_label_formatter(&|v| crate::plot::tick(*v, x1 - x0))
            .y_label_formatter(&|v| crate::plot::tick(*v, z1 - z0))
            .label_style(("sans-serif", 13))
            .draw()
            .map_err(|e| err(path, e))?;
        root.present().map_err(|e| err(path, e))?;
        chart.plotting_area().get_pixel_range()
    };
    // Then the particles, into the plotting area's pixels.
    let (left, top) = (cols.start.max(0) as u32, rows.start.max(0) as u32);
    let (pw, ph) = ((cols.end - cols.start).max(1) as u32, (rows.end - rows.start).max(1) as u32);
    let (sx, sz) = (f64::from(pw) / (x1 - x0), f64::from(ph) / (z1 - z0));
    let mut depth = vec![f64::INFINITY; (pw * ph) as usize];
    let light = DVec3::new(-0.4, -0.8, 0.45).normalize();
    for i in 0..n {
        let (c, r) = (p.pos[i], p.radius[i]);
        if !c.is_finite() || r <= 0.0 {
            continue;
        }
        let (px, pz) = ((c.x - x0) * sx, (z1 - c.z) * sz);
        let (rx, rz) = ((r * sx).max(0.7), (r * sz).max(0.7));
        let color = PALETTE[p.material[i] as usize % PALETTE.len()];
        let (ax, bx) = ((px - rx).floor().max(0.0) as u32, ((px + rx).ceil().max(0.0) as u32).min(pw));
        let (ay, by) = ((pz - rz).floor().max(0.0) as u32, ((pz + rz).ceil().max(0.0) as u32).min(ph));
        for y in ay..by {
            for x in ax..bx {
                let dx = (f64::from(x) + 0.5 - px) / rx;
                let dz = (f64::from(y) + 0.5 - pz) / rz;
                let q = dx * dx + dz * dz;
                if q > 1.0 {
                    continue;
                }
                let dy = (1.0 - q).sqrt();
                // The visible surface faces the viewer, who looks along +y: its normal has y = −dy.
                let surface = c.y - dy * r;
                let k = (y * pw + x) as usize;
                if surface >= depth[k] {
                    continue;
                }
                depth[k] = surface;
                let shade = 0.25 + 0.75 * DVec3::new(dx, -dy, -dz).dot(light).max(0.0);
                let at = (((y + top) * w + x + left) * 3) as usize;
                for (ch, v) in color.iter().enumerate() {
                    pixels[at + ch] = (255.0 * (v * shade).min(1.0)) as u8;
                }
            }
        }
    }
    // Then the walls, the scale bar and the legend over them (the same chart, without redrawing the axes).
    {
        let root = BitMapBackend::with_buffer(&mut pixels, (w, h)).into_drawing_area();
        let mut chart = view(&root, &caption, x0..x1, z0..z1).map_err(|e| err(path, e))?;
        let grey = RGBColor(60, 60, 60);
        for line in wall_lines(sys, 10.0 * span) {
            chart.draw_series(LineSeries::new(line, grey.stroke_width(2))).map_err(|e| err(path, e))?;
        }
        let used: std::collections::BTreeSet<u32> = p.material.iter().copied().collect();
        // The scale bar in the legend's column, under the materials.
        let (len, label) = scale_bar(x1 - x0);
        let (bx, by) = ((w - RIGHT + 20) as i32, (TOP + 40 + 24 * used.len() as u32) as i32);
        let bar = (len * sx).round() as i32;
        root.draw(&PathElement::new(vec![(bx, by), (bx + bar, by)], BLACK.stroke_width(4)))
            .map_err(|e| err(path, e))?;
        root.draw(&Text::new(label, (bx, by + 8), ("sans-serif", 15))).map_err(|e| err(path, e))?;
        for (k, m) in used.iter().enumerate() {
            let c = PALETTE[*m as usize % PALETTE.len()].map(|v| (255.0 * v) as u8);
            let (x, y) = ((w - RIGHT + 20) as i32, (TOP + 20 + 24 * k as u32) as i32);
            root.draw(&Circle::new((x, y), 7, RGBColor(c[0], c[1], c[2]).filled())).map_err(|e| err(path, e))?;
            let name = materials.get(*m as usize).cloned().unwrap_or_else(|| format!("material {m}"));
            root.draw(&Text::new(name, (x + 14, y - 8), ("sans-serif", 15))).map_err(|e| err(path, e))?;
        }
        root.present().map_err(|e| err(path, e))?;
    }
    output::write_png(path, pixels, w, h)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_scale_bar_is_a_round_length_of_about_a_fifth_of_the_view() {
        assert_eq!(scale_bar(0.03), (0.005, "5 mm".to_string()));
        assert_eq!(scale_bar(0.012).1, "2 mm");
        assert_eq!(scale_bar(7.0), (1.0, "1 m".to_string()));
        assert_eq!(scale_bar(4e-4).1, "50 µm");
    }
}
