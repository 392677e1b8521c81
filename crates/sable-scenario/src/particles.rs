//! Particle sources: lattice, random non-overlapping insertion, CSV files, explicit lists.

use std::collections::HashMap;

use glam::DVec3;
use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;

/// One particle before its mass and material are attached.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Sphere {
    /// Position, m.
    pub pos: DVec3,
    /// Radius, m.
    pub radius: f64,
}

/// Centres of a `count[0] × count[1] × count[2]` simple cubic lattice starting at `origin`.
pub fn lattice(origin: DVec3, spacing: f64, count: [usize; 3], radius: f64) -> Vec<Sphere> {
    let mut out = Vec::with_capacity(count.iter().product());
    for k in 0..count[2] {
        for j in 0..count[1] {
            for i in 0..count[0] {
                let pos = origin + DVec3::new(i as f64, j as f64, k as f64) * spacing;
                out.push(Sphere { pos, radius });
            }
        }
    }
    out
}

/// `count` non-overlapping spheres with radii uniform in [r_min, r_max], lying wholly inside the region,
/// placed by random sequential insertion with the given seed (ChaCha8, reproducible on every platform).
/// Fails when 100 000 attempts in a row find no free place (the region is full).
pub fn random(count: usize, lo: DVec3, hi: DVec3, r_min: f64, r_max: f64, seed: u64) -> Result<Vec<Sphere>, String> {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let cell = 2.0 * r_max;
    let mut grid: HashMap<(i64, i64, i64), Vec<usize>> = HashMap::new();
    let key = |x: DVec3| {
        let c = (x / cell).floor();
        (c.x as i64, c.y as i64, c.z as i64)
    };
    let mut out: Vec<Sphere> = Vec::with_capacity(count);
    // Give up after this many failures in a row: the region is full (bounds the time on any input).
    let budget = 100_000u64;
    let mut attempts = 0u64;
    while out.len() < count {
        attempts += 1;
        if attempts > budget {
            return Err(format!(
                "could place only {} of {count} particles without overlap in the region ({budget} attempts in a \
                 row failed): enlarge the region or reduce the count",
                out.len()
            ));
        }
        let r = if r_max > r_min { rng.random_range(r_min..r_max) } else { r_min };
        let (a, b) = (lo + DVec3::splat(r), hi - DVec3::splat(r));
        if a.cmpgt(b).any() {
            return Err(format!("the region is smaller than a particle of radius {r}"));
        }
        let pos = DVec3::new(
            if b.x > a.x { rng.random_range(a.x..b.x) } else { a.x },
            if b.y > a.y { rng.random_range(a.y..b.y) } else { a.y },
            if b.z > a.z { rng.random_range(a.z..b.z) } else { a.z },
        );
        let (cx, cy, cz) = key(pos);
        let mut free = true;
        'search: for dz in -1..=1 {
            for dy in -1..=1 {
                for dx in -1..=1 {
                    if let Some(list) = grid.get(&(cx + dx, cy + dy, cz + dz)) {
                        for &k in list {
                            let o = out[k];
                            let d = o.radius + r;
                            if (o.pos - pos).length_squared() < d * d {
                                free = false;
                                break 'search;
                            }
                        }
                    }
                }
            }
        }
        if free {
            grid.entry((cx, cy, cz)).or_default().push(out.len());
            out.push(Sphere { pos, radius: r });
            attempts = 0;
        }
    }
    Ok(out)
}

/// The contents of a CSV particle file: an optional first line `# box xlo xhi ylo yhi zlo zhi`, a header
/// line naming the columns, then one sphere per line (SI units). The header is required; it has `x,y,z,r`
/// (the shared benchmark's format) and may add, in any order, `vx,vy,vz` (velocity, m/s), `wx,wy,wz`
/// (angular velocity, rad/s), `material` (a material's name) and `id` (a whole number, unique).
#[derive(Debug, Clone, PartialEq)]
pub struct CsvParticles {
    /// The spheres.
    pub spheres: Vec<Sphere>,
    /// The box of the `# box` line, as (min, max).
    pub bounds: Option<(DVec3, DVec3)>,
    /// Each sphere's velocity (m/s), with the `vx,vy,vz` columns.
    pub velocities: Option<Vec<[f64; 3]>>,
    /// Each sphere's angular velocity (rad/s), with the `wx,wy,wz` columns.
    pub angular_velocities: Option<Vec<[f64; 3]>>,
    /// Each sphere's material name, with the `material` column.
    pub materials: Option<Vec<String>>,
    /// Each sphere's id, with the `id` column (unique).
    pub ids: Option<Vec<u64>>,
}

/// The columns a CSV particle file may have.
pub const CSV_COLUMNS: [&str; 12] = ["x", "y", "z", "r", "vx", "vy", "vz", "wx", "wy", "wz", "material", "id"];

/// Parses a CSV particle file (see [`CsvParticles`]); errors name the line and the field.
pub fn parse_csv(text: &str) -> Result<CsvParticles, String> {
    let mut bounds = None;
    let mut spheres = Vec::new();
    // Where each known column is in a row, from the header.
    let mut at: Option<[Option<usize>; 12]> = None;
    let mut width = 0;
    let (mut vel, mut omega, mut mats, mut ids) = (Vec::new(), Vec::new(), Vec::new(), Vec::new());
    let mut seen_ids = std::collections::HashMap::new();
    for (k, line) in text.lines().enumerate() {
        let line_no = k + 1;
        let line = line.trim();
        if line.is_empty() {
            continue;
        }
        if let Some(rest) = line.strip_prefix('#') {
            let mut words = rest.split_whitespace();
            if words.next() == Some("box") {
                let v: Result<Vec<f64>, _> = words.map(str::parse::<f64>).collect();
                match v {
                    Ok(v)
                        if v.len() == 6
                            && v.iter().all(|x| x.is_finite())
                            && v[0] < v[1]
                            && v[2] < v[3]
                            && v[4] < v[5] =>
                    {
                        bounds = Some((DVec3::new(v[0], v[2], v[4]), DVec3::new(v[1], v[3], v[5])));
                    }
                    _ => {
                        return Err(format!(
                            "line {line_no}: '# box' needs six finite numbers xlo xhi ylo yhi zlo zhi with lo < hi"
                        ));
                    }
                }
            }
            continue;
        }
        let fields: Vec<&str> = line.split(',').map(str::trim).collect();
        let Some(cols) = at else {
            at = Some(header(&fields, line_no, line)?);
            width = fields.len();
            continue;
        };
        if fields.len() != width {
            return Err(format!("line {line_no}: expected {width} fields as in the header, found {}", fields.len()));
        }
        let num = |c: usize| -> Result<f64, String> {
            let text = cols[c].map_or("", |i| fields[i]);
            match text.parse::<f64>() {
                Ok(x) if x.is_finite() => Ok(x),
                _ => Err(format!("line {line_no}, field {}: '{text}' is not a finite number", CSV_COLUMNS[c])),
            }
        };
        let v = [num(0)?, num(1)?, num(2)?, num(3)?];
        if v[3] <= 0.0 {
            return Err(format!("line {line_no}, field r: radius {} must be > 0", v[3]));
        }
        spheres.push(Sphere { pos: DVec3::new(v[0], v[1], v[2]), radius: v[3] });
        if cols[4].is_some() {
            vel.push([num(4)?, num(5)?, num(6)?]);
        }
        if cols[7].is_some() {
            omega.push([num(7)?, num(8)?, num(9)?]);
        }
        if let Some(c) = cols[10] {
            mats.push(fields[c].to_string());
        }
        if let Some(c) = cols[11] {
            let id = fields[c]
                .parse::<u64>()
                .map_err(|_| format!("line {line_no}, field id: '{}' is not a whole number >= 0", fields[c]))?;
            if let Some(first) = seen_ids.insert(id, line_no) {
                return Err(format!("line {line_no}, field id: id {id} is already that of line {first}"));
            }
            ids.push(id);
        }
    }
    let Some(cols) = at else {
        return Err("no header line (x,y,z,r, and optionally vx,vy,vz, wx,wy,wz, material, id)".into());
    };
    let given = |c: usize, v| cols[c].is_some().then_some(v);
    Ok(CsvParticles {
        spheres,
        bounds,
        velocities: given(4, vel),
        angular_velocities: given(7, omega),
        materials: cols[10].is_some().then_some(mats),
        ids: cols[11].is_some().then_some(ids),
    })
}

/// The position of each of [`CSV_COLUMNS`] in a header line: x, y, z, r required, the velocity and the
/// angular velocity as all three components or none, every name known and given once.
fn header(fields: &[&str], line_no: usize, line: &str) -> Result<[Option<usize>; 12], String> {
    let mut at = [None; 12];
    for (i, name) in fields.iter().enumerate() {
        let Some(c) = CSV_COLUMNS.iter().position(|k| k == name) else {
            return Err(format!(
                "line {line_no}: '{name}' is not a column of a particle file (header '{line}'; the columns are {})",
                CSV_COLUMNS.join(", ")
            ));
        };
        if at[c].replace(i).is_some() {
            return Err(format!("line {line_no}: the column '{name}' is given twice"));
        }
    }
    let missing: Vec<&str> = (0..4).filter(|&c| at[c].is_none()).map(|c| CSV_COLUMNS[c]).collect();
    if !missing.is_empty() {
        return Err(format!(
            "line {line_no}: expected a header with the columns x,y,z,r (found '{line}': {} missing)",
            missing.join(", ")
        ));
    }
    for (first, what) in [(4, "the velocity"), (7, "the angular velocity")] {
        let n = (first..first + 3).filter(|&c| at[c].is_some()).count();
        if n != 0 && n != 3 {
            return Err(format!(
                "line {line_no}: {what} needs the three columns {}",
                CSV_COLUMNS[first..first + 3].join(", ")
            ));
        }
    }
    Ok(at)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn random_insertion_is_reproducible_and_never_overlaps() {
        let (lo, hi) = (DVec3::ZERO, DVec3::splat(0.02));
        let a = random(300, lo, hi, 0.0005, 0.001, 7).unwrap();
        assert_eq!(a, random(300, lo, hi, 0.0005, 0.001, 7).unwrap());
        assert_ne!(a, random(300, lo, hi, 0.0005, 0.001, 8).unwrap());
        for (i, p) in a.iter().enumerate() {
            assert!(
                (p.pos - DVec3::splat(p.radius)).cmpge(lo).all() && (p.pos + DVec3::splat(p.radius)).cmple(hi).all()
            );
            for q in &a[i + 1..] {
                assert!((p.pos - q.pos).length() >= p.radius + q.radius);
            }
        }
        assert!(random(200, lo, hi, 0.002, 0.002, 1).unwrap_err().contains("could place only"));
    }

    #[test]
    fn csv_errors_name_line_and_field() {
        let ok = "# box 0 1 0 1 0 2\nx,y,z,r\n0.1,0.2,0.3,0.01\n";
        let p = parse_csv(ok).unwrap();
        assert_eq!(p.spheres.len(), 1);
        assert_eq!(p.bounds, Some((DVec3::ZERO, DVec3::new(1.0, 1.0, 2.0))));
        assert_eq!(
            parse_csv("x,y,z,r\n0.1,abc,0.3,0.01\n").unwrap_err(),
            "line 2, field y: 'abc' is not a finite number"
        );
        assert!(parse_csv("x,y,z,r\n0.1,0.2\n").unwrap_err().starts_with("line 2: expected 4 fields"));
        assert!(parse_csv("x,y,z\n").unwrap_err().contains("r missing"));
        assert!(parse_csv("x,y,z,r,vx\n").unwrap_err().contains("the velocity needs the three columns vx, vy, vz"));
        assert!(parse_csv("x,y,z,r,q\n").unwrap_err().contains("'q' is not a column"));
        assert!(parse_csv("x,y,z,r,r\n").unwrap_err().contains("given twice"));
        assert_eq!(
            parse_csv("id,x,y,z,r\n3,0,0,0,1\n3,1,0,0,1\n").unwrap_err(),
            "line 3, field id: id 3 is already that of line 2"
        );
        assert!(parse_csv("id,x,y,z,r\n-3,0,0,0,1\n").unwrap_err().contains("not a whole number"));
        assert!(parse_csv("x,y,z,r\n0.1,0.2,0.3,-1\n").unwrap_err().contains("field r"));
        assert!(parse_csv("a,b\n").unwrap_err().contains("header"));
    }

    #[test]
    fn csv_optional_columns_are_read_in_any_order() {
        let text = "id,material,r,x,y,z,wz,wy,wx,vz,vy,vx\n7,sand,0.01,1,2,3,0.3,0.2,0.1,-3,-2,-1\n2,glass,0.02,4,5,6,0,0,0,0,0,0\n";
        let p = parse_csv(text).unwrap();
        assert_eq!(p.spheres[0], Sphere { pos: DVec3::new(1.0, 2.0, 3.0), radius: 0.01 });
        assert_eq!(p.velocities.unwrap()[0], [-1.0, -2.0, -3.0]);
        assert_eq!(p.angular_velocities.unwrap()[0], [0.1, 0.2, 0.3]);
        assert_eq!(p.materials.unwrap(), ["sand", "glass"]);
        assert_eq!(p.ids.unwrap(), [7, 2]);
        let plain = parse_csv("x,y,z,r\n0,0,0,1\n").unwrap();
        assert!(plain.velocities.is_none() && plain.materials.is_none() && plain.ids.is_none());
    }
}
