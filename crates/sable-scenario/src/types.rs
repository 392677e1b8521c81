//! The type of every key of a scenario file, checked on the parsed TOML before serde reads it, so that
//! all the type errors and unknown keys of a file are reported at once with their lines (a misspelt key
//! with the one it may stand for); serde would stop at the first. The layout mirrors [`crate::file`]; the test
//! `every_documented_key_has_a_type` keeps the two in step.

use toml::de::{DeTable, DeValue};

use crate::validate::{Errors, Locator};

/// What a key holds.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) enum Ty {
    /// A number (integer or float).
    Num,
    /// A whole number ≥ 0.
    Count,
    /// `true` or `false`.
    Bool,
    /// A string.
    Str,
    /// `[x, y, z]` of numbers.
    Vec3,
    /// A list of `[x, y, z]`.
    Vec3s,
    /// A list of numbers.
    Nums,
    /// `[nx, ny, nz]` of whole numbers ≥ 0.
    Count3,
    /// Two strings.
    Str2,
    /// A list of strings.
    Strs,
    /// Three booleans.
    Bool3,
    /// Two whole numbers ≥ 0.
    Count2,
}

use Ty::*;

/// Keys of each section; `*` stands for the entries of an array of tables.
pub(crate) const SECTIONS: &[(&str, &[(&str, Ty)])] = &[
    (
        "simulation",
        &[
            ("integrator", Str),
            ("dt", Num),
            ("t_end", Num),
            ("skin", Num),
            ("impact_speed", Num),
            ("threads", Count),
            ("max_overlap", Num),
            ("allow_overlap", Bool),
            ("domain_min", Vec3),
            ("domain_max", Vec3),
        ],
    ),
    (
        "contact",
        &[
            ("law", Str),
            ("rolling", Bool),
            ("kn", Num),
            ("kt", Num),
            ("characteristic_velocity", Num),
            ("limit_force", Bool),
            ("tangential_damping", Bool),
            ("cohesion", Str),
            ("rolling_model", Str),
            ("dashpot", Str),
        ],
    ),
    (
        "material.*",
        &[
            ("name", Str),
            ("young", Num),
            ("poisson", Num),
            ("density", Num),
            ("restitution", Num),
            ("friction", Num),
            ("rolling_friction", Num),
            ("rigid", Bool),
            ("surface_energy", Num),
            ("cohesion_energy_density", Num),
        ],
    ),
    (
        "pair.*",
        &[
            ("materials", Str2),
            ("restitution", Num),
            ("friction", Num),
            ("rolling_friction", Num),
            ("work_of_adhesion", Num),
            ("cohesion_energy_density", Num),
        ],
    ),
    (
        "fields",
        &[
            ("gravity", Vec3),
            ("electric", Vec3),
            ("magnetic", Vec3),
            ("coulomb", Bool),
            ("dipole_interactions", Bool),
            ("dipole_cutoff", Num),
        ],
    ),
    ("fields.fixed_charge.*", &[("position", Vec3), ("charge", Num)]),
    ("fields.magnetic_wave.*", &[("amplitude", Vec3), ("frequency", Num), ("phase", Num)]),
    (
        "fluid",
        &[
            ("density", Num),
            ("viscosity", Num),
            ("velocity", Vec3),
            ("added_mass", Bool),
            ("hydrodynamic_interactions", Bool),
            ("lubrication_cutoff", Num),
            ("lubrication_min_gap", Num),
        ],
    ),
    ("capillary", &[("surface_tension", Num), ("capillary_length", Num), ("height", Num)]),
    (
        "spring.*",
        &[
            ("particles", Count2),
            ("stiffness", Num),
            ("damping", Num),
            ("rest_length", Num),
            ("amplitude", Num),
            ("frequency", Num),
            ("phase", Num),
        ],
    ),
    (
        "wall.*",
        &[
            ("kind", Str),
            ("point", Vec3),
            ("normal", Vec3),
            ("axis", Vec3),
            ("radius", Num),
            ("length", Num),
            ("inner_radius", Num),
            ("edge", Vec3),
            ("size", Nums),
            ("caps", Bool),
            ("velocity", Vec3),
            ("angular_velocity", Vec3),
            ("rotation_center", Vec3),
            ("amplitude", Vec3),
            ("frequency", Num),
            ("phase", Num),
            ("until", Num),
            ("servo_force", Num),
            ("servo_max_speed", Num),
            ("material", Str),
            ("name", Str),
            ("torque_about", Vec3),
        ],
    ),
    (
        "mesh.*",
        &[
            ("file", Str),
            ("scale", Num),
            ("offset", Vec3),
            ("velocity", Vec3),
            ("angular_velocity", Vec3),
            ("rotation_center", Vec3),
            ("amplitude", Vec3),
            ("frequency", Num),
            ("phase", Num),
            ("until", Num),
            ("material", Str),
            ("name", Str),
            ("torque_about", Vec3),
        ],
    ),
    ("box", &[("min", Vec3), ("max", Vec3), ("closed_top", Bool), ("material", Str), ("torque_about", Vec3)]),
    ("domain", &[("min", Vec3), ("max", Vec3), ("periodic", Bool3), ("open", Strs)]),
    ("outlet.*", &[("min", Vec3), ("max", Vec3)]),
    (
        "measure.*",
        &[("name", Str), ("min", Vec3), ("max", Vec3), ("every", Count), ("reduce", Strs), ("surface_bin", Num)],
    ),
    (
        "coarse_grain.*",
        &[
            ("name", Str),
            ("min", Vec3),
            ("max", Vec3),
            ("points", Count3),
            ("width", Num),
            ("kernel", Str),
            ("every", Count),
        ],
    ),
    (
        "insert.*",
        &[
            ("material", Str),
            ("region", Str),
            ("region_min", Vec3),
            ("region_max", Vec3),
            ("point", Vec3),
            ("axis", Vec3),
            ("region_radius", Num),
            ("length", Num),
            ("rate", Num),
            ("mass_rate", Num),
            ("per_event", Count),
            ("every", Count),
            ("start", Num),
            ("stop", Num),
            ("count", Count),
            ("radius", Num),
            ("radius_min", Num),
            ("radius_max", Num),
            ("distribution", Str),
            ("mean", Num),
            ("std", Num),
            ("median", Num),
            ("sigma", Num),
            ("by", Str),
            ("velocity", Vec3),
            ("seed", Count),
        ],
    ),
    (
        "output",
        &[
            ("dir", Str),
            ("vtk_every", Count),
            ("series_every", Count),
            ("plot", Bool),
            ("snapshot", Bool),
            ("checkpoint_every", Count),
            ("contact_network", Bool),
        ],
    ),
];

/// Keys of each kind of `[[particles]]` source, besides `kind` and `material`.
pub(crate) const PARTICLE_KINDS: &[(&str, &[(&str, Ty)])] = &[
    (
        "lattice",
        &[
            ("origin", Vec3),
            ("spacing", Num),
            ("count", Count3),
            ("radius", Num),
            ("velocity", Vec3),
            ("moment", Vec3),
            ("susceptibility", Num),
            ("meniscus", Num),
        ],
    ),
    (
        "random",
        &[
            ("count", Count),
            ("region_min", Vec3),
            ("region_max", Vec3),
            ("radius_min", Num),
            ("radius_max", Num),
            ("seed", Count),
            ("velocity", Vec3),
            ("moment", Vec3),
            ("susceptibility", Num),
            ("meniscus", Num),
        ],
    ),
    ("csv", &[("file", Str), ("walls_from_box", Bool), ("moment", Vec3), ("susceptibility", Num), ("meniscus", Num)]),
    (
        "list",
        &[
            ("positions", Vec3s),
            ("velocities", Vec3s),
            ("angular_velocities", Vec3s),
            ("radii", Nums),
            ("radius", Num),
            ("masses", Nums),
            ("density", Num),
            ("charges", Nums),
            ("moments", Vec3s),
            ("moment", Vec3),
            ("susceptibility", Num),
            ("meniscus", Num),
        ],
    ),
];

fn is_num(v: &DeValue<'_>) -> bool {
    v.is_float() || v.is_integer()
}

fn is_count(v: &DeValue<'_>) -> bool {
    v.as_integer().is_some_and(|i| u64::from_str_radix(i.as_str().trim_start_matches('+'), i.radix()).is_ok())
}

fn items<'a, 'i>(v: &'a DeValue<'i>) -> Option<impl Iterator<Item = &'a DeValue<'i>>> {
    v.as_array().map(|a| a.iter().map(|x| x.get_ref()))
}

fn all_of(v: &DeValue<'_>, n: Option<usize>, each: fn(&DeValue<'_>) -> bool) -> bool {
    items(v).is_some_and(|mut it| {
        let len = v.as_array().map_or(0, |a| a.len());
        n.is_none_or(|n| n == len) && it.all(each)
    })
}

fn is_vec3(v: &DeValue<'_>) -> bool {
    all_of(v, Some(3), is_num)
}

/// Whether `v` has type `ty`.
fn fits(v: &DeValue<'_>, ty: Ty) -> bool {
    match ty {
        Num => is_num(v),
        Count => is_count(v),
        Bool => v.is_bool(),
        Str => v.is_str(),
        Vec3 => is_vec3(v),
        Vec3s => all_of(v, None, is_vec3),
        Nums => all_of(v, None, is_num),
        Count3 => all_of(v, Some(3), is_count),
        Str2 => all_of(v, Some(2), |x| x.is_str()),
        Strs => all_of(v, None, |x| x.is_str()),
        Bool3 => all_of(v, Some(3), |x| x.is_bool()),
        Count2 => all_of(v, Some(2), is_count),
    }
}

fn expected(ty: Ty) -> &'static str {
    match ty {
        Num => "a number",
        Count => "a whole number >= 0",
        Bool => "true or false",
        Str => "a string",
        Vec3 => "[x, y, z] (three numbers)",
        Vec3s => "a list of [x, y, z]",
        Nums => "a list of numbers",
        Count3 => "[nx, ny, nz] (three whole numbers >= 0)",
        Str2 => "two strings",
        Strs => "a list of strings",
        Bool3 => "[x, y, z] (three booleans)",
        Count2 => "[i, j] (two whole numbers >= 0)",
    }
}

/// What `v` is, for messages.
fn found(v: &DeValue<'_>) -> String {
    match v {
        DeValue::String(s) => format!("the string \"{s}\""),
        DeValue::Integer(i) => format!("the integer {i}"),
        DeValue::Float(x) => format!("the number {x}"),
        DeValue::Boolean(b) => format!("{b}"),
        DeValue::Datetime(d) => format!("the date {d}"),
        DeValue::Array(a) => format!("a list of {} items", a.len()),
        DeValue::Table(_) => "a table".into(),
    }
}

fn check_table(t: &DeTable<'_>, path: &str, keys: &[(&str, Ty)], errors: &mut Errors<'_>) {
    for (k, v) in t.iter() {
        let name = k.get_ref().as_ref();
        if let Some(&(_, ty)) = keys.iter().find(|(n, _)| *n == name)
            && !fits(v.get_ref(), ty)
        {
            errors.add(&format!("{path}.{name}"), format!("expected {}, found {}", expected(ty), found(v.get_ref())));
        }
    }
}

/// The tables at `path` (`a.*.b` walks arrays of tables), with their dotted paths.
fn tables_at<'a, 'i>(root: &'a DeTable<'i>, path: &str) -> Vec<(String, &'a DeTable<'i>)> {
    let mut out: Vec<(String, &'a DeTable<'i>)> = vec![(String::new(), root)];
    let mut arrays: Vec<(String, &'a DeValue<'i>)> = Vec::new();
    for seg in path.split('.') {
        if seg == "*" {
            out = arrays
                .drain(..)
                .flat_map(|(p, v)| {
                    v.as_array()
                        .into_iter()
                        .flat_map(|a| a.iter().enumerate())
                        .filter_map(move |(i, x)| x.get_ref().as_table().map(|t| (format!("{p}.{i}"), t)))
                })
                .collect();
            continue;
        }
        let mut next = Vec::new();
        for (p, t) in out.drain(..) {
            let Some((_, v)) = t.iter().find(|(k, _)| k.get_ref().as_ref() == seg) else { continue };
            let p = if p.is_empty() { seg.to_string() } else { format!("{p}.{seg}") };
            match v.get_ref() {
                DeValue::Table(t) => next.push((p, t)),
                other => arrays.push((p, other)),
            }
        }
        out = next;
    }
    out
}

/// The known name closest to a misspelt `name` (`frction` → `friction`), if one is close enough to be
/// what was meant.
pub(crate) fn closest<'k>(name: &str, known: impl IntoIterator<Item = &'k str>) -> Option<&'k str> {
    known
        .into_iter()
        .map(|k| (strsim::damerau_levenshtein(name, k), strsim::jaro_winkler(name, k), k))
        .filter(|&(d, _, k)| d <= 2.max(k.len() / 4) && d < k.len())
        // Ties (`sed`: `seed` and `std`) to the one sharing the longer start.
        .min_by(|a, b| a.0.cmp(&b.0).then(b.1.total_cmp(&a.1)))
        .map(|(_, _, k)| k)
}

/// "unknown key", with the known key it may be a misspelling of, or the list of the known ones.
fn unknown_key(name: &str, known: &[&str]) -> String {
    match closest(name, known.iter().copied()) {
        Some(k) => format!("unknown key (did you mean `{k}`?)"),
        None => format!("unknown key (known: {})", known.join(", ")),
    }
}

/// The sections of the file's top level (`box`, `material` for `[[material]]`, …).
fn top_sections() -> Vec<&'static str> {
    let mut top: Vec<&str> = SECTIONS.iter().map(|(s, _)| s.split('.').next().unwrap_or(s)).collect();
    top.push("particles");
    top.dedup();
    top
}

/// A value of the type a key of that name holds (the first section that has it), as TOML text: what a
/// missing required key is filled with to read on and find the next one.
pub(crate) fn placeholder(key: &str) -> Option<&'static str> {
    let ty = SECTIONS.iter().chain(PARTICLE_KINDS).flat_map(|(_, keys)| keys.iter()).find(|(n, _)| *n == key)?.1;
    Some(match ty {
        Num => "0.0",
        Count => "0",
        Bool => "false",
        Str => "\"\"",
        Vec3 => "[0.0, 0.0, 0.0]",
        Vec3s | Nums | Strs => "[]",
        Count3 => "[0, 0, 0]",
        Str2 => "[\"\", \"\"]",
        Bool3 => "[false, false, false]",
        Count2 => "[0, 0]",
    })
}

/// What [`check`] found besides the messages it added.
#[derive(Debug, Default)]
pub(crate) struct Checked {
    /// Values of the wrong type and malformed tables (serde cannot read the file then).
    pub type_errors: usize,
    /// Unknown keys and sections.
    pub unknown: usize,
    /// The keys suggested for unknown ones (`friction` for `frction`): serde's "missing field" for one
    /// of them is the same mistake.
    pub suggested: Vec<String>,
}

/// Every type error of the file and every unknown key, with their lines (the unknown ones with the key
/// they may be a misspelling of).
pub(crate) fn check(loc: &Locator<'_>, errors: &mut Errors<'_>) -> Checked {
    let mut found_here = Checked::default();
    let Some(root) = loc.root() else { return found_here };
    let before = errors.list.len();
    check_all(root, errors, &mut found_here);
    found_here.type_errors = errors.list.len() - before - found_here.unknown;
    found_here
}

fn check_all(root: &DeTable<'_>, errors: &mut Errors<'_>, found_here: &mut Checked) {
    let top = top_sections();
    for (k, _) in root.iter() {
        let name = k.get_ref().as_ref();
        if !top.contains(&name) {
            let msg = match closest(name, top.iter().copied()) {
                Some(s) => format!("unknown section (did you mean `{s}`?)"),
                None => format!("unknown section (known: {})", top.join(", ")),
            };
            errors.add(name, msg);
            found_here.unknown += 1;
        }
    }
    for (section, keys) in SECTIONS {
        // A section written with the wrong type (`simulation = 3`).
        if !section.contains('*')
            && let Some((_, v)) = root.iter().find(|(k, _)| k.get_ref().as_ref() == *section)
            && !v.get_ref().is_table()
        {
            errors.add(section, format!("expected a table [{section}], found {}", found(v.get_ref())));
        }
        // Sub-tables of this section that have their own entry (`fields.fixed_charge` in `fields`).
        let nested: Vec<&str> = SECTIONS
            .iter()
            .filter_map(|(s, _)| s.strip_prefix(section)?.strip_prefix('.')?.split('.').next())
            .collect();
        for (path, t) in tables_at(root, section) {
            check_table(t, &path, keys, errors);
            for (k, _) in t.iter() {
                let name = k.get_ref().as_ref();
                if !keys.iter().any(|(n, _)| *n == name) && !nested.contains(&name) {
                    let mut known: Vec<&str> = keys.iter().map(|(n, _)| *n).collect();
                    known.extend(&nested);
                    errors.add(&format!("{path}.{name}"), unknown_key(name, &known));
                    found_here.unknown += 1;
                    found_here.suggested.extend(closest(name, known.iter().copied()).map(String::from));
                }
            }
        }
    }
    let Some((_, sources)) = root.iter().find(|(k, _)| k.get_ref().as_ref() == "particles") else { return };
    let Some(sources) = sources.get_ref().as_array() else {
        errors.add("particles", format!("expected [[particles]] tables, found {}", found(sources.get_ref())));
        return;
    };
    let kinds: Vec<&str> = PARTICLE_KINDS.iter().map(|(k, _)| *k).collect();
    for (i, src) in sources.iter().enumerate() {
        let path = format!("particles.{i}");
        let Some(t) = src.get_ref().as_table() else {
            errors.add(&path, format!("expected a table, found {}", found(src.get_ref())));
            continue;
        };
        let kind = t.iter().find(|(k, _)| k.get_ref().as_ref() == "kind").map(|(_, v)| v.get_ref());
        let Some(keys) = kind.and_then(DeValue::as_str).and_then(|k| PARTICLE_KINDS.iter().find(|(n, _)| *n == k))
        else {
            let what = kind.map_or_else(|| "no 'kind'".to_string(), |k| format!("kind {}", found(k)));
            errors.add(&path, format!("{what}: a source needs kind = one of {}", kinds.join(", ")));
            continue;
        };
        let mut all = keys.1.to_vec();
        all.extend([("kind", Str), ("material", Str)]);
        check_table(t, &path, &all, errors);
        for (k, _) in t.iter() {
            let name = k.get_ref().as_ref();
            if !all.iter().any(|(n, _)| *n == name) {
                let known: Vec<&str> = all.iter().map(|(n, _)| *n).collect();
                let msg = match closest(name, known.iter().copied()) {
                    Some(k) => format!("unknown key for a '{}' source (did you mean `{k}`?)", keys.0),
                    None => format!("unknown key for a '{}' source (known: {})", keys.0, known.join(", ")),
                };
                errors.add(&format!("{path}.{name}"), msg);
                found_here.unknown += 1;
                found_here.suggested.extend(closest(name, known.iter().copied()).map(String::from));
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The scenario of docs/SCENARIOS.md, which shows every key.
    fn documented() -> String {
        let doc = include_str!("../../../docs/SCENARIOS.md");
        let start = doc.find("```toml\n").expect("a toml block") + 8;
        doc[start..start + doc[start..].find("```").expect("its end")].to_string()
    }

    #[test]
    fn every_documented_key_has_a_type() {
        let text = documented();
        let loc = Locator::new(&text);
        let root = loc.root().expect("the documented scenario is TOML");
        let mut errors = Errors::new(&loc);
        check(&loc, &mut errors);
        assert!(errors.list.is_empty(), "{:?}", errors.list);
        let mut seen = 0;
        for (section, keys) in SECTIONS {
            for (_, t) in tables_at(root, section) {
                for (k, v) in t.iter() {
                    let name = k.get_ref().as_ref();
                    let nested = v.get_ref().is_table()
                        || v.get_ref()
                            .as_array()
                            .is_some_and(|a| a.iter().all(|x| x.get_ref().is_table()) && !a.is_empty());
                    assert!(nested || keys.iter().any(|(n, _)| *n == name), "{section}.{name} has no type");
                    seen += 1;
                }
            }
        }
        assert!(seen > 40, "only {seen} keys seen");
    }

    #[test]
    fn a_value_of_the_wrong_type_is_named_with_what_was_expected() {
        let text =
            "[simulation]\ndt = \"a\"\nt_end = [1]\nthreads = -1\n[[particles]]\nkind = \"lattice\"\ncount = [1, 2]\n";
        let loc = Locator::new(text);
        let mut errors = Errors::new(&loc);
        check(&loc, &mut errors);
        let all = errors.list.join("\n");
        for want in [
            "line 2: simulation.dt: expected a number, found the string \"a\"",
            "line 3: simulation.t_end: expected a number, found a list of 1 items",
            "line 4: simulation.threads: expected a whole number >= 0, found the integer -1",
            "line 7: particles.0.count: expected [nx, ny, nz]",
        ] {
            assert!(all.contains(want), "'{want}' not in:\n{all}");
        }
    }
}
