//! VTK XML PolyData (`.vtp`) particle snapshots (and the meshes' surfaces, the contact network), image
//! data (`.vti`) of coarse-grained fields, and the `.pvd` collection that lists them with their times, as
//! ParaView and OVITO open them. Arrays are written inline in binary (base64, UInt64 headers).

use std::fmt::Write as _;
use std::path::Path;

use base64::Engine as _;
use base64::engine::general_purpose::STANDARD;
use glam::DVec3;

use sable::System;
use sable::wall::Shape;

use crate::CliError;
use crate::output::write_atomic;

fn encode(bytes: &[u8]) -> String {
    let mut raw = Vec::with_capacity(bytes.len() + 8);
    raw.extend_from_slice(&(bytes.len() as u64).to_le_bytes());
    raw.extend_from_slice(bytes);
    STANDARD.encode(raw)
}

fn f64_array(out: &mut String, name: &str, comps: usize, values: impl Iterator<Item = f64>) {
    let bytes: Vec<u8> = values.flat_map(f64::to_le_bytes).collect();
    let _ = writeln!(
        out,
        "<DataArray type=\"Float64\" Name=\"{name}\" NumberOfComponents=\"{comps}\" format=\"binary\">{}</DataArray>",
        encode(&bytes)
    );
}

/// An integer array: `vtk_type` names the type of the little-endian `bytes` (`Int32`, `Int64`).
fn int_array(out: &mut String, name: &str, vtk_type: &str, bytes: &[u8]) {
    let _ = writeln!(
        out,
        "<DataArray type=\"{vtk_type}\" Name=\"{name}\" NumberOfComponents=\"1\" format=\"binary\">{}</DataArray>",
        encode(bytes)
    );
}

fn vec_array(out: &mut String, name: &str, v: &[DVec3]) {
    f64_array(out, name, 3, v.iter().flat_map(|x| x.to_array()));
}

/// Writes the particles of `sys` (positions, radius, velocity, angular velocity, force, material, id) to
/// `path`. `force` is the contact force of the last evaluation (empty: zero).
pub fn write_vtp(path: &Path, sys: &System, force: &[DVec3]) -> Result<(), CliError> {
    let p = sys.particles();
    let n = p.len();
    let mut s = String::with_capacity(n * 200 + 1024);
    s.push_str("<?xml version=\"1.0\"?>\n");
    s.push_str(
        "<VTKFile type=\"PolyData\" version=\"1.0\" byte_order=\"LittleEndian\" header_type=\"UInt64\">\n<PolyData>\n",
    );
    let _ = writeln!(
        s,
        "<Piece NumberOfPoints=\"{n}\" NumberOfVerts=\"{n}\" NumberOfLines=\"0\" NumberOfStrips=\"0\" NumberOfPolys=\"0\">"
    );
    s.push_str("<PointData Scalars=\"radius\" Vectors=\"velocity\">\n");
    f64_array(&mut s, "radius", 1, p.radius.iter().copied());
    vec_array(&mut s, "velocity", &p.vel);
    vec_array(&mut s, "angular_velocity", &p.omega);
    if force.len() == n {
        vec_array(&mut s, "force", force);
    } else {
        f64_array(&mut s, "force", 3, std::iter::repeat_n(0.0, 3 * n));
    }
    // Integers, so that ParaView's thresholds and colour maps treat them as categories and exact ids.
    let material: Vec<u8> =
        p.material.iter().flat_map(|&m| i32::try_from(m).unwrap_or(i32::MAX).to_le_bytes()).collect();
    int_array(&mut s, "material", "Int32", &material);
    let id: Vec<u8> = p.id.iter().flat_map(|&i| i64::try_from(i).unwrap_or(i64::MAX).to_le_bytes()).collect();
    int_array(&mut s, "id", "Int64", &id);
    s.push_str("</PointData>\n<Points>\n");
    // In a periodic box the positions are written wrapped into it (between neighbour-list builds a
    // particle may be up to half the skin beyond a periodic face).
    match sys.contacts().and_then(|c| c.periodic()) {
        Some(b) => vec_array(&mut s, "Points", &p.pos.iter().map(|x| b.wrap(*x)).collect::<Vec<_>>()),
        None => vec_array(&mut s, "Points", &p.pos),
    }
    s.push_str("</Points>\n<Verts>\n");
    let conn: Vec<u8> = (0..n as i64).flat_map(i64::to_le_bytes).collect();
    let offs: Vec<u8> = (1..=n as i64).flat_map(i64::to_le_bytes).collect();
    let _ =
        writeln!(s, "<DataArray type=\"Int64\" Name=\"connectivity\" format=\"binary\">{}</DataArray>", encode(&conn));
    let _ = writeln!(s, "<DataArray type=\"Int64\" Name=\"offsets\" format=\"binary\">{}</DataArray>", encode(&offs));
    s.push_str("</Verts>\n</Piece>\n</PolyData>\n</VTKFile>\n");
    write_atomic(path, s.as_bytes())
}

/// The name of rank `rank`'s piece of the particle snapshot of step `step` in a run shared among ranks.
pub fn piece_name(step: u64, rank: usize) -> String {
    format!("particles_{step:09}_{rank}.vtp")
}

/// Writes the parallel collection `path` (`.pvtp`) of the particle snapshot of step `step`, written in
/// `ranks` pieces ([`piece_name`], in the same directory; their arrays as [`write_vtp`] writes them).
pub fn write_pvtp(path: &Path, step: u64, ranks: usize) -> Result<(), CliError> {
    let mut s = String::from("<?xml version=\"1.0\"?>\n");
    s.push_str("<VTKFile type=\"PPolyData\" version=\"1.0\" byte_order=\"LittleEndian\" header_type=\"UInt64\">\n");
    s.push_str("<PPolyData GhostLevel=\"0\">\n<PPointData Scalars=\"radius\" Vectors=\"velocity\">\n");
    for (name, ty, comps) in [
        ("radius", "Float64", 1),
        ("velocity", "Float64", 3),
        ("angular_velocity", "Float64", 3),
        ("force", "Float64", 3),
        ("material", "Int32", 1),
        ("id", "Int64", 1),
    ] {
        let _ = writeln!(s, "<PDataArray type=\"{ty}\" Name=\"{name}\" NumberOfComponents=\"{comps}\"/>");
    }
    s.push_str("</PPointData>\n<PPoints>\n<PDataArray type=\"Float64\" Name=\"Points\" NumberOfComponents=\"3\"/>\n</PPoints>\n");
    for r in 0..ranks {
        let _ = writeln!(s, "<Piece Source=\"{}\"/>", piece_name(step, r));
    }
    s.push_str("</PPolyData>\n</VTKFile>\n");
    write_atomic(path, s.as_bytes())
}

/// A simulated time as ParaView's time axis shows it: the clock's sum of steps rounded to 12 significant
/// digits (0.3 rather than 0.30000000000021737; steps of 1e-12 of the time are still told apart).
pub fn tidy_time(t: f64) -> f64 {
    format!("{t:.11e}").parse().unwrap_or(t)
}

/// Writes the `.pvd` collection of `(time, file name)` snapshots (times as [`tidy_time`]).
pub fn write_pvd(path: &Path, entries: &[(f64, String)]) -> Result<(), CliError> {
    // ParaView orders the snapshots by their times: a non-finite one is a bug upstream, not a file to write.
    if let Some((t, file)) = entries.iter().find(|(t, _)| !t.is_finite()) {
        return Err(CliError::Output(format!("cannot write {}: {file} has the time {t}", path.display())));
    }
    let mut s = String::from("<?xml version=\"1.0\"?>\n<VTKFile type=\"Collection\" version=\"0.1\">\n<Collection>\n");
    for (t, file) in entries {
        let _ = writeln!(s, "<DataSet timestep=\"{:e}\" part=\"0\" file=\"{file}\"/>", tidy_time(*t));
    }
    s.push_str("</Collection>\n</VTKFile>\n");
    write_atomic(path, s.as_bytes())
}

/// The entries of a `.pvd` collection's text (as [`write_pvd`] writes it) whose snapshot is of a step up to
/// `step` ([`snapshot_step`]), in order: what a resumed run keeps of it.
pub fn pvd_entries_up_to(text: &str, step: u64) -> Vec<(f64, String)> {
    let mut kept = Vec::new();
    for line in text.lines().filter(|l| l.starts_with("<DataSet")) {
        let attr = |name: &str| line.split(&format!("{name}=\"")).nth(1).and_then(|r| r.split('"').next());
        let (Some(t), Some(file)) = (attr("timestep"), attr("file")) else { continue };
        if let (Ok(t), Some(s)) = (t.parse::<f64>(), snapshot_step(file))
            && s <= step
        {
            kept.push((t, file.to_string()));
        }
    }
    kept
}

/// Whether `sys` has triangle meshes among its walls (their surfaces then go to `meshes_<step>.vtp`).
pub fn has_meshes(sys: &System) -> bool {
    sys.contacts().is_some_and(|c| c.walls().iter().any(|w| matches!(w.shape, Shape::Mesh { .. })))
}

/// Writes the triangle meshes among the walls of `sys`, where their motions have taken them at its time,
/// to `path`: one polygon per triangle, with the wall's index as cell data (`wall`), so that ParaView
/// shows a moving drum or hopper beside the particles.
pub fn write_meshes(path: &Path, sys: &System) -> Result<(), CliError> {
    let (mut points, mut conn, mut wall) = (Vec::new(), Vec::new(), Vec::new());
    for (k, w) in sys.contacts().map(|c| c.walls()).unwrap_or_default().iter().enumerate() {
        let Shape::Mesh { mesh, rotation, offset } = w.at(sys.time).shape else { continue };
        let first = points.len() as i64;
        points.extend(mesh.vertices().iter().map(|&v| rotation * v + offset));
        for t in mesh.triangles() {
            conn.extend(t.map(|v| first + i64::from(v)));
            wall.push(k as i32);
        }
    }
    let (n, m) = (points.len(), wall.len());
    let mut s = String::with_capacity(n * 80 + m * 40 + 1024);
    s.push_str("<?xml version=\"1.0\"?>\n");
    s.push_str(
        "<VTKFile type=\"PolyData\" version=\"1.0\" byte_order=\"LittleEndian\" header_type=\"UInt64\">\n<PolyData>\n",
    );
    let _ = writeln!(
        s,
        "<Piece NumberOfPoints=\"{n}\" NumberOfVerts=\"0\" NumberOfLines=\"0\" NumberOfStrips=\"0\" NumberOfPolys=\"{m}\">"
    );
    let ids: Vec<u8> = wall.iter().flat_map(|w| w.to_le_bytes()).collect();
    s.push_str("<CellData Scalars=\"wall\">\n");
    let _ = writeln!(s, "<DataArray type=\"Int32\" Name=\"wall\" format=\"binary\">{}</DataArray>", encode(&ids));
    s.push_str("</CellData>\n<Points>\n");
    vec_array(&mut s, "Points", &points);
    s.push_str("</Points>\n<Polys>\n");
    let conn: Vec<u8> = conn.iter().flat_map(|c| c.to_le_bytes()).collect();
    let offs: Vec<u8> = (1..=m as i64).flat_map(|k| (3 * k).to_le_bytes()).collect();
    let _ =
        writeln!(s, "<DataArray type=\"Int64\" Name=\"connectivity\" format=\"binary\">{}</DataArray>", encode(&conn));
    let _ = writeln!(s, "<DataArray type=\"Int64\" Name=\"offsets\" format=\"binary\">{}</DataArray>", encode(&offs));
    s.push_str("</Polys>\n</Piece>\n</PolyData>\n</VTKFile>\n");
    write_atomic(path, s.as_bytes())
}

/// The step of a snapshot file this module writes (`particles_`, `meshes_`, `contacts_<step>.vtp`,
/// `cg_<name>_<step>.vti`, and in a run shared among ranks `particles_<step>.pvtp` with its pieces
/// `particles_<step>_<rank>.vtp`; the step in 9 or more digits), `None` for any other name.
pub fn snapshot_step(name: &str) -> Option<u64> {
    let digits = match name.strip_prefix("cg_") {
        Some(rest) => rest.strip_suffix(".vti")?.rsplit_once('_')?.1,
        None => {
            let rest = ["particles_", "meshes_", "contacts_"].iter().find_map(|p| name.strip_prefix(p))?;
            match rest.strip_suffix(".pvtp").filter(|_| name.starts_with("particles_")) {
                Some(step) => step,
                None => {
                    let stem = rest.strip_suffix(".vtp")?;
                    match stem.split_once('_') {
                        // A rank's piece: the rank after the step.
                        Some((step, rank)) if name.starts_with("particles_") => {
                            (!rank.is_empty() && rank.bytes().all(|b| b.is_ascii_digit())).then_some(step)?
                        }
                        Some(_) => return None,
                        None => stem,
                    }
                }
            }
        }
    };
    (digits.len() >= 9 && digits.bytes().all(|b| b.is_ascii_digit())).then(|| digits.parse().ok()).flatten()
}

/// Whether `name` is a collection or table that goes with the snapshots: `particles.pvd`, `meshes.pvd`,
/// `contacts.pvd`, and a `[[coarse_grain]]`'s `cg_<name>.pvd` and `cg_<name>.csv`.
fn is_snapshot_index(name: &str) -> bool {
    ["particles.pvd", "meshes.pvd", "contacts.pvd"].contains(&name)
        || (name.starts_with("cg_") && (name.ends_with(".pvd") || name.ends_with(".csv")))
}

/// Removes from `dir` the snapshots (see [`snapshot_step`]) of steps after `after` (`None`: all of them,
/// and the `.pvd` collections and coarse-grained profiles): those of an earlier run, which ParaView would show with this one's. Returns
/// the names removed, sorted.
pub fn clear_snapshots(dir: &Path, after: Option<u64>) -> Result<Vec<String>, CliError> {
    let Ok(entries) = std::fs::read_dir(dir) else { return Ok(Vec::new()) };
    let mut removed = Vec::new();
    for e in entries.flatten() {
        let name = e.file_name().to_string_lossy().into_owned();
        let stale = match (snapshot_step(&name), after) {
            (Some(step), Some(after)) => step > after,
            (Some(_), None) => true,
            (None, None) => is_snapshot_index(&name),
            (None, Some(_)) => false,
        };
        if stale && e.file_type().is_ok_and(|t| t.is_file()) {
            std::fs::remove_file(e.path())
                .map_err(|err| CliError::Output(format!("cannot remove {}: {err}", e.path().display())))?;
            removed.push(name);
        }
    }
    removed.sort();
    Ok(removed)
}

/// Writes the contact network of `sys` to `path`: one line cell per contact of
/// [`sable::granular::Contacts::records`], from the particle's centre to the other particle's (minimum
/// image: the line may reach out of a periodic box) or to the nearest point of the wall's surface. Cell
/// data: `force` (on the first particle, N), `normal_force` and `tangential_force` (magnitudes, N), `overlap`
/// (m), `id_i` and `id_j` (the particles' ids; a wall contact has `id_j` = −1 − the wall's index), as
/// LIGGGHTS' `compute pair/gran/local` gives them, so that ParaView draws force chains (a Tube filter
/// scaled by `normal_force`).
pub fn write_contacts(path: &Path, sys: &System) -> Result<(), CliError> {
    let p = sys.particles();
    let records = sys.contacts().map(|c| c.records(p, sys.time)).unwrap_or_default();
    let periodic = sys.contacts().and_then(|c| c.periodic());
    let m = records.len();
    let mut points = Vec::with_capacity(2 * m);
    let (mut force, mut fn_, mut ft, mut overlap, mut id_i, mut id_j) =
        (Vec::with_capacity(m), Vec::new(), Vec::new(), Vec::new(), Vec::new(), Vec::new());
    for c in &records {
        let x = periodic.map_or(p.pos[c.i], |b| b.wrap(p.pos[c.i]));
        points.push(x);
        points.push(x + c.branch);
        let normal = c.force.dot(c.normal);
        force.push(c.force);
        fn_.push(normal);
        ft.push((c.force - normal * c.normal).length());
        overlap.push(c.overlap);
        id_i.push(i64::try_from(p.id[c.i]).unwrap_or(i64::MAX));
        id_j.push(match c.other {
            sable::granular::Other::Particle(j) => i64::try_from(p.id[j]).unwrap_or(i64::MAX),
            sable::granular::Other::Wall(w) => -1 - w as i64,
        });
    }
    let mut s = String::with_capacity(m * 200 + 1024);
    s.push_str("<?xml version=\"1.0\"?>\n");
    s.push_str(
        "<VTKFile type=\"PolyData\" version=\"1.0\" byte_order=\"LittleEndian\" header_type=\"UInt64\">\n<PolyData>\n",
    );
    let _ = writeln!(
        s,
        "<Piece NumberOfPoints=\"{}\" NumberOfVerts=\"0\" NumberOfLines=\"{m}\" NumberOfStrips=\"0\" NumberOfPolys=\"0\">",
        2 * m
    );
    s.push_str("<CellData Scalars=\"normal_force\" Vectors=\"force\">\n");
    vec_array(&mut s, "force", &force);
    f64_array(&mut s, "normal_force", 1, fn_.into_iter());
    f64_array(&mut s, "tangential_force", 1, ft.into_iter());
    f64_array(&mut s, "overlap", 1, overlap.into_iter());
    let bytes = |v: &[i64]| -> Vec<u8> { v.iter().flat_map(|x| x.to_le_bytes()).collect() };
    int_array(&mut s, "id_i", "Int64", &bytes(&id_i));
    int_array(&mut s, "id_j", "Int64", &bytes(&id_j));
    s.push_str("</CellData>\n<Points>\n");
    vec_array(&mut s, "Points", &points);
    s.push_str("</Points>\n<Lines>\n");
    let conn: Vec<u8> = (0..2 * m as i64).flat_map(i64::to_le_bytes).collect();
    let offs: Vec<u8> = (1..=m as i64).flat_map(|k| (2 * k).to_le_bytes()).collect();
    let _ =
        writeln!(s, "<DataArray type=\"Int64\" Name=\"connectivity\" format=\"binary\">{}</DataArray>", encode(&conn));
    let _ = writeln!(s, "<DataArray type=\"Int64\" Name=\"offsets\" format=\"binary\">{}</DataArray>", encode(&offs));
    s.push_str("</Lines>\n</Piece>\n</PolyData>\n</VTKFile>\n");
    write_atomic(path, s.as_bytes())
}

/// Writes coarse-grained `fields` to `path` as VTK image data: the grid's points (an averaged axis has one,
/// at the box's middle, and the box's length as its spacing), point data `density` (kg/m³),
/// `solid_fraction`, `velocity` (m/s), `stress` (9 components, symmetrised, compressive positive, Pa),
/// `pressure` and `deviatoric_stress` (von Mises q, Pa).
pub fn write_vti(path: &Path, fields: &sable::coarse::Fields) -> Result<(), CliError> {
    let g = &fields.grid;
    let n = g.len();
    let [nx, ny, nz] = g.points;
    let (o, h) = (g.origin(), g.spacing());
    let length = g.region.max - g.region.min;
    let h = DVec3::from_array(std::array::from_fn(|k| if g.points[k] > 1 { h[k] } else { length[k] }));
    let extent = format!("0 {} 0 {} 0 {}", nx - 1, ny - 1, nz - 1);
    let mut s = String::with_capacity(n * 250 + 1024);
    s.push_str("<?xml version=\"1.0\"?>\n");
    s.push_str("<VTKFile type=\"ImageData\" version=\"1.0\" byte_order=\"LittleEndian\" header_type=\"UInt64\">\n");
    let _ = writeln!(
        s,
        "<ImageData WholeExtent=\"{extent}\" Origin=\"{:e} {:e} {:e}\" Spacing=\"{:e} {:e} {:e}\">",
        o.x, o.y, o.z, h.x, h.y, h.z
    );
    let _ = writeln!(s, "<Piece Extent=\"{extent}\">");
    s.push_str("<PointData Scalars=\"density\" Vectors=\"velocity\" Tensors=\"stress\">\n");
    f64_array(&mut s, "density", 1, fields.density.iter().copied());
    f64_array(&mut s, "solid_fraction", 1, fields.solid_fraction.iter().copied());
    vec_array(&mut s, "velocity", &fields.velocity);
    let stress: Vec<glam::DMat3> = (0..n).map(|k| fields.stress(k)).collect();
    f64_array(&mut s, "stress", 9, stress.iter().flat_map(|m| m.to_cols_array()));
    f64_array(&mut s, "pressure", 1, stress.iter().map(sable::measure::pressure));
    f64_array(&mut s, "deviatoric_stress", 1, stress.iter().map(sable::measure::deviatoric));
    s.push_str("</PointData>\n<CellData>\n</CellData>\n</Piece>\n</ImageData>\n</VTKFile>\n");
    write_atomic(path, s.as_bytes())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn snapshot_names_give_their_steps_and_nothing_else_does() {
        let steps: Vec<Option<u64>> = [
            "particles_000001200.vtp",
            "particles_000001200.pvtp",
            "particles_000001200_3.vtp",
            "meshes_000001200.vtp",
            "contacts_000001200.vtp",
            "cg_bed_000001200.vti",
            "meshes_000001200_3.vtp",
            "meshes_000001200.pvtp",
            "particles_000001200_.vtp",
            "particles_000001200_x.vtp",
            "particles_1200.vtp",
            "particles.pvd",
        ]
        .iter()
        .map(|n| snapshot_step(n))
        .collect();
        let s = Some(1200);
        assert_eq!(steps, vec![s, s, s, s, s, s, None, None, None, None, None, None]);
        assert_eq!(piece_name(1200, 3), "particles_000001200_3.vtp");
    }
}
