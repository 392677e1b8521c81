//! STL files (ASCII and binary) into triangles with welded vertices.
//!
//! Read here rather than with a general STL crate because the ASCII coordinates must be kept as f64: a
//! contact's overlap is often nanometres to micrometres, less than the f32 rounding of a coordinate
//! of 0.1 m (7.5e-9 m), so a tilted plane read in f32 is not flat at the scale of the overlap and the
//! force jumps at its edges. Binary STL is f32 by its format; its coordinates are widened exactly.

use std::collections::HashMap;

use glam::DVec3;

/// Triangles as vertex indices into welded vertices (equal coordinates are one vertex), m.
#[derive(Debug, Clone, PartialEq)]
pub struct Stl {
    /// The distinct vertices, in order of first appearance.
    pub vertices: Vec<DVec3>,
    /// Each triangle's three vertices, in file order.
    pub triangles: Vec<[u32; 3]>,
}

/// Parses an STL file's bytes: binary when its size is that of a binary STL of the triangle count its
/// header gives (whatever the header's text), else ASCII (`solid` … `endsolid`). The error says why it is
/// not an STL, with the line (ASCII) or the sizes (binary).
pub fn parse(bytes: &[u8]) -> Result<Stl, String> {
    let binary_size = (bytes.len() >= 84).then(|| {
        let count = u32::from_le_bytes([bytes[80], bytes[81], bytes[82], bytes[83]]) as usize;
        (count, 84 + 50 * count)
    });
    let mut welded = Welder::default();
    if let Some((count, size)) = binary_size
        && size == bytes.len()
    {
        for t in 0..count {
            let at = 84 + 50 * t + 12;
            let corner = |k: usize| {
                let f = |j: usize| {
                    let o = at + 12 * k + 4 * j;
                    f64::from(f32::from_le_bytes([bytes[o], bytes[o + 1], bytes[o + 2], bytes[o + 3]]))
                };
                DVec3::new(f(0), f(1), f(2))
            };
            welded.triangle([corner(0), corner(1), corner(2)]);
        }
        return Ok(welded.done());
    }
    let text = match std::str::from_utf8(bytes) {
        Ok(t) if t.trim_start().starts_with("solid") => t,
        _ => {
            return Err(match binary_size {
                Some((count, size)) => format!(
                    "not an STL file: it does not start with 'solid' (ASCII), and a binary STL of {count} triangles \
                     (its header's count) has {size} bytes, this file {}",
                    bytes.len()
                ),
                None => format!("not an STL file ({} bytes, neither ASCII nor binary STL)", bytes.len()),
            });
        }
    };
    let mut corners = Vec::with_capacity(3);
    let mut facets = 0;
    for (n, line) in text.lines().enumerate() {
        let mut words = line.split_whitespace();
        match words.next() {
            Some("vertex") => {
                let xyz: Vec<f64> = words
                    .map(str::parse)
                    .collect::<Result<_, _>>()
                    .map_err(|e| format!("line {}: '{}' is not a vertex of three numbers ({e})", n + 1, line.trim()))?;
                if xyz.len() != 3 {
                    return Err(format!("line {}: '{}' is not a vertex of three numbers", n + 1, line.trim()));
                }
                corners.push(DVec3::new(xyz[0], xyz[1], xyz[2]));
            }
            Some("endfacet") => {
                if corners.len() != 3 {
                    return Err(format!(
                        "line {}: facet {facets} has {} vertices, a triangle has 3",
                        n + 1,
                        corners.len()
                    ));
                }
                welded.triangle([corners[0], corners[1], corners[2]]);
                corners.clear();
                facets += 1;
            }
            _ => {}
        }
    }
    if facets == 0 {
        return Err("an ASCII STL without a facet".into());
    }
    Ok(welded.done())
}

/// Collects triangles, giving equal coordinates one vertex.
#[derive(Default)]
struct Welder {
    index: HashMap<[u64; 3], u32>,
    out: Vec<DVec3>,
    triangles: Vec<[u32; 3]>,
}

impl Welder {
    fn triangle(&mut self, corners: [DVec3; 3]) {
        let t = corners.map(|c| {
            // -0.0 and 0.0 are one coordinate.
            let key = (c + DVec3::ZERO).to_array().map(f64::to_bits);
            let next = self.out.len() as u32;
            *self.index.entry(key).or_insert_with(|| {
                self.out.push(c);
                next
            })
        });
        self.triangles.push(t);
    }

    fn done(self) -> Stl {
        Stl { vertices: self.out, triangles: self.triangles }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const SQUARE: &str = "solid square
facet normal 0 0 1
  outer loop
    vertex 0 0 0
    vertex 0.1 0 0
    vertex 0.1 0.1 0
  endloop
endfacet
facet normal 0 0 1
  outer loop
    vertex 0 0 0
    vertex 0.1 0.1 0
    vertex -0.0 0.1 0.000000000000001
  endloop
endfacet
endsolid square
";

    fn binary(tris: &[[[f32; 3]; 3]], header: &[u8]) -> Vec<u8> {
        let mut b = vec![0u8; 80];
        b[..header.len()].copy_from_slice(header);
        b.extend((tris.len() as u32).to_le_bytes());
        for t in tris {
            b.extend([0u8; 12]);
            for c in t {
                for x in c {
                    b.extend(x.to_le_bytes());
                }
            }
            b.extend([0u8; 2]);
        }
        b
    }

    #[test]
    fn ascii_keeps_every_digit_and_welds_equal_corners() {
        let s = parse(SQUARE.as_bytes()).unwrap();
        assert_eq!(s.triangles, [[0, 1, 2], [0, 2, 3]]);
        assert_eq!(s.vertices[3], DVec3::new(0.0, 0.1, 1e-15), "f64, not f32");
    }

    #[test]
    fn binary_is_read_by_its_size_even_with_a_header_that_starts_with_solid() {
        let t =
            [[[0.0, 0.0, 0.0], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0]], [[1.0, 0.0, 0.0], [1.0, 1.0, 0.0], [0.0, 1.0, 0.0]]];
        for header in [&b"binary"[..], &b"solid exported"[..]] {
            let s = parse(&binary(&t, header)).unwrap();
            assert_eq!(s.vertices.len(), 4);
            assert_eq!(s.triangles, [[0, 1, 2], [1, 3, 2]]);
        }
    }

    #[test]
    fn what_is_not_an_stl_says_why() {
        let mut b = binary(&[[[0.0; 3]; 3]], b"x");
        b.pop();
        assert!(
            parse(&b)
                .unwrap_err()
                .contains("a binary STL of 1 triangles (its header's count) has 134 bytes, this file 133")
        );
        assert!(parse(b"hello").unwrap_err().contains("not an STL file"));
        let torn = SQUARE.replace("vertex 0.1 0 0", "vertex 0.1 zero 0");
        assert!(parse(torn.as_bytes()).unwrap_err().starts_with("line 5:"));
        let short = SQUARE.replacen("    vertex 0 0 0\n", "", 1);
        assert!(parse(short.as_bytes()).unwrap_err().contains("facet 0 has 2 vertices"));
        assert!(parse(b"solid empty\nendsolid empty\n").unwrap_err().contains("without a facet"));
    }
}
