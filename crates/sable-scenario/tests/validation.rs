//! Every scenario value is checked before the first step, and all errors of a file are reported at once.

use std::path::Path;

use proptest::prelude::*;
use sable_scenario::{Scenario, ScenarioError};

fn parse(text: &str) -> Result<Scenario, ScenarioError> {
    Scenario::from_toml(text, Path::new("."), "test")
}

const GOOD: &str = r#"
[simulation]
dt = 1e-6
t_end = 1e-3

[[material]]
name = "glass"
young = 1e7
poisson = 0.25
density = 2500.0
restitution = 0.5
friction = 0.4

[box]
min = [0.0, 0.0, 0.0]
max = [0.02, 0.02, 0.02]
material = "glass"

[[particles]]
kind = "lattice"
material = "glass"
origin = [0.002, 0.002, 0.002]
spacing = 0.004
count = [4, 4, 4]
radius = 0.001
"#;

#[test]
fn a_valid_file_passes() {
    let s = parse(GOOD).unwrap();
    assert_eq!(s.particles.len(), 64);
    assert!(s.initial_overlap.is_none());
}

#[test]
fn all_errors_are_reported_at_once_with_key_line_value_and_allowed_range() {
    let bad = GOOD
        .replace("dt = 1e-6", "dt = -1e-6\nfoo = 1")
        .replace("poisson = 0.25", "poisson = 0.5")
        .replace("restitution = 0.5", "restitution = 0.0")
        .replace("friction = 0.4", "friction = -0.1")
        .replace("material = \"glass\"\norigin", "material = \"sand\"\norigin");
    let err = parse(&bad).unwrap_err().to_string();
    for want in [
        "6 errors",
        "line 3: simulation.dt: -0.000001 is not allowed: must be a finite number > 0",
        "line 4: simulation.foo: unknown key",
        "line 10: material.0.poisson: 0.5 is not allowed: must be in (-1, 0.5)",
        "line 12: material.0.restitution: 0 is not allowed: must be in (0, 1]",
        "line 13: material.0.friction: -0.1 is not allowed: must be a finite number >= 0",
        "line 22: particles.0.material: unknown material 'sand' (known: glass)",
    ] {
        assert!(err.contains(want), "'{want}' missing from:\n{err}");
    }
}

#[test]
fn initial_overlaps_above_one_percent_are_refused_unless_allowed() {
    // Spacing 1.97 mm for 1 mm radii: overlap 0.03 mm = 3% of the radius.
    let overlapping = GOOD.replace("spacing = 0.004", "spacing = 0.00197");
    let err = parse(&overlapping).unwrap_err().to_string();
    assert!(err.contains("overlap by 3.00% of the smaller radius"), "{err}");
    let allowed = overlapping.replace("t_end = 1e-3", "t_end = 1e-3\nallow_overlap = true");
    let s = parse(&allowed).unwrap();
    let (ratio, _, _) = s.initial_overlap.unwrap();
    assert!((ratio - 0.03).abs() < 1e-9, "{ratio}");
    // 0.5% passes, and is reported.
    let small = GOOD.replace("spacing = 0.004", "spacing = 0.001995");
    assert!((parse(&small).unwrap().initial_overlap.unwrap().0 - 0.005).abs() < 1e-9);
}

#[test]
fn particles_overlapping_walls_or_outside_the_domain_are_refused() {
    let through_floor = GOOD.replace("origin = [0.002, 0.002, 0.002]", "origin = [0.002, 0.002, 0.0005]");
    let err = parse(&through_floor).unwrap_err().to_string();
    assert!(err.contains("overlaps wall 'zmin'"), "{err}");
    let outside = GOOD.replace("origin = [0.002, 0.002, 0.002]", "origin = [0.002, 0.002, -0.01]");
    let err = parse(&outside).unwrap_err().to_string();
    assert!(err.contains("outside the domain"), "{err}");
}

/// A misspelt key is named with its line and the key it may stand for, required or not, and a misspelt
/// optional key does not hide the values' errors; a missing required key names its table's line.
#[test]
fn misspelt_and_missing_keys_are_named_with_their_line_and_what_was_meant() {
    let bad = GOOD.replace("friction = 0.4", "frction = 0.4");
    let err = parse(&bad).unwrap_err().to_string();
    assert!(err.contains("line 12: material.0.frction: unknown key (did you mean `friction`?)"), "{err}");
    assert!(!err.contains("missing"), "the misspelling is the one mistake: {err}");
    let bad = GOOD.replace("poisson = 0.25", "poison = 0.25").replace("dt = 1e-6", "dt = -1").replace("[box]", "[bx]");
    let err = parse(&bad).unwrap_err().to_string();
    for want in [
        "line 3: simulation.dt: -1 is not allowed",
        "line 9: material.0.poison: unknown key (did you mean `poisson`?)",
        "line 14: bx: unknown section (did you mean `box`?)",
    ] {
        assert!(err.contains(want), "'{want}' missing from:\n{err}");
    }
    let err = parse(&GOOD.replace("friction = 0.4\n", "")).unwrap_err().to_string();
    assert_eq!(err, "line 6: [[material]]: missing key `friction`, which is required");
    // Ties go to the key sharing the longer start; nothing close: the known keys are listed.
    let err = parse(&GOOD.replace("t_end = 1e-3", "t_end = 1e-3\nskn = 1e-4")).unwrap_err().to_string();
    assert!(err.contains("simulation.skn: unknown key (did you mean `skin`?)"), "{err}");
    let err = parse(&GOOD.replace("t_end = 1e-3", "t_end = 1e-3\nzzzzzz = 1")).unwrap_err().to_string();
    assert!(err.contains("simulation.zzzzzz: unknown key (known: integrator, dt, t_end,"), "{err}");
}

/// A long list of errors shows the first 30 in file order and counts the rest.
#[test]
fn a_long_list_of_errors_says_how_many_more() {
    let outside = GOOD.replace("origin = [0.002, 0.002, 0.002]", "origin = [0.002, 0.002, -0.05]");
    let err = parse(&outside).unwrap_err().to_string();
    assert!(err.starts_with("64 errors:"), "{err}");
    assert_eq!(err.matches("is outside the domain").count(), 30, "{err}");
    assert!(err.ends_with("\n  … and 34 more"), "{err}");
}

/// A particle resting on a wall overlaps it a little, as a settled packing's particles do: up to 1% of its
/// radius passes (as between particles); more is refused with the overlap as a positive percentage, unless
/// `allow_overlap`.
#[test]
fn particles_may_start_overlapping_a_wall_by_up_to_one_percent() {
    // The bottom layer's centres at 0.995 mm and 0.97 mm from the floor, radius 1 mm.
    let small = GOOD.replace("origin = [0.002, 0.002, 0.002]", "origin = [0.002, 0.002, 0.000995]");
    parse(&small).unwrap();
    let large = GOOD.replace("origin = [0.002, 0.002, 0.002]", "origin = [0.002, 0.002, 0.00097]");
    let err = parse(&large).unwrap_err().to_string();
    assert!(err.starts_with("16 errors:") && err.contains("overlaps wall 'zmin' by 3.00% of its radius"), "{err}");
    parse(&large.replace("t_end = 1e-3", "t_end = 1e-3\nallow_overlap = true")).unwrap();
    let behind = GOOD.replace("origin = [0.002, 0.002, 0.002]", "origin = [0.002, 0.002, -0.0005]");
    let err = parse(&behind.replace("[box]", "[domain]\nmin = [-1.0, -1.0, -1.0]\nmax = [1.0, 1.0, 1.0]\n\n[box]"))
        .unwrap_err()
        .to_string();
    assert!(err.contains("with its centre 5.0000e-4 m behind the wall's surface"), "{err}");
}

#[test]
fn unknown_keys_inside_a_particle_source_name_the_key_and_line() {
    let bad = GOOD.replace("radius = 0.001", "radius = 0.001\nradiuss = 2");
    let err = parse(&bad).unwrap_err().to_string();
    assert!(err.contains("line 26: particles.0.radiuss: unknown key"), "{err}");
}

#[test]
fn a_huge_lattice_is_refused_before_allocating() {
    let bad = GOOD.replace("count = [4, 4, 4]", "count = [100000, 100000, 100000]");
    let err = parse(&bad).unwrap_err().to_string();
    assert!(err.contains("at most"), "{err}");
}

/// Number of cases: `PROPTEST_CASES` when set (for longer fuzzing campaigns), else `default`.
fn cases(default: u32) -> u32 {
    std::env::var("PROPTEST_CASES").ok().and_then(|v| v.parse().ok()).unwrap_or(default)
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(cases(2000)))]

    /// Arbitrary text never panics the scenario reader.
    #[test]
    fn arbitrary_text_never_panics(text in ".{0,400}") {
        let _ = parse(&text);
    }

    /// Valid files with one value replaced by an arbitrary token never panic either.
    #[test]
    fn mutated_files_never_panic(line in 0usize..30, token in "[-+0-9.eEa-z\\[\\], \"]{0,12}") {
        let mut lines: Vec<String> = GOOD.lines().map(String::from).collect();
        let k = line % lines.len();
        if let Some((key, _)) = lines[k].clone().split_once('=') {
            lines[k] = format!("{key}= {token}");
        }
        let _ = parse(&lines.join("\n"));
    }

    /// Arbitrary bytes in a scenario file (invalid UTF-8 included) never panic the file reader.
    #[test]
    fn arbitrary_bytes_in_a_file_never_panic(bytes in prop::collection::vec(any::<u8>(), 0..300)) {
        let dir = std::env::temp_dir().join(format!("sable-fuzz-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let path = dir.join("fuzz.toml");
        std::fs::write(&path, &bytes).unwrap();
        let _ = Scenario::from_file(&path);
    }

    /// Arbitrary CSV particle files never panic.
    #[test]
    fn arbitrary_csv_never_panics(text in "(#? ?[-0-9.,eExyzrbo ]{0,40}\n){0,10}") {
        let _ = sable_scenario::particles::parse_csv(&text);
    }
}

/// A file with every section, for the unknown-key checks.
const FULL: &str = r#"
[simulation]
dt = 1e-6
t_end = 1e-5

[contact]
law = "hertz-mindlin"

[[material]]
name = "glass"
young = 1e7
poisson = 0.25
density = 2500.0
restitution = 0.5
friction = 0.4

[[pair]]
materials = ["glass", "glass"]
friction = 0.3

[fields]
gravity = [0.0, 0.0, -9.81]

[[fields.fixed_charge]]
position = [1.0, 1.0, 1.0]
charge = 1e-9

[fluid]
density = 1000.0
viscosity = 1e-3

[[wall]]
point = [0.0, 0.0, -0.01]
normal = [0.0, 0.0, 1.0]

[box]
min = [-0.02, -0.02, -0.02]
max = [0.02, 0.02, 0.02]

[[particles]]
kind = "list"
positions = [[0.0, 0.0, 0.0]]
radius = 0.001

[output]
series_every = 10
"#;

#[test]
fn the_full_file_is_valid() {
    parse(FULL).unwrap();
}

/// `file` with the unknown key `key` added at the top of its `section`-th section (modulo their count),
/// and the "line N: path" its error must begin with.
fn with_unknown_key(file: &str, section: usize, key: &str) -> (String, String) {
    let headers: Vec<(usize, &str)> = file.lines().enumerate().filter(|(_, l)| l.starts_with('[')).collect();
    let (at, header) = headers[section % headers.len()];
    let mut lines: Vec<String> = file.lines().map(String::from).collect();
    lines.insert(at + 1, format!("{key} = 1"));
    let path = header.trim_matches(|c| c == '[' || c == ']');
    (lines.join("\n"), format!("line {}: {path}", at + 2))
}

/// `file` with every number of the value on its `line`-th line (modulo their count) replaced by the
/// extreme numbers `x` then `y`: numbers and vectors alike.
fn with_extremes(file: &str, line: usize, x: &str, y: &str) -> String {
    let mut lines: Vec<String> = file.lines().map(String::from).collect();
    let k = line % lines.len();
    if let Some((key, value)) = lines[k].clone().split_once('=') {
        let v = value.trim();
        lines[k] = if v.starts_with("[[") {
            format!("{key}= [[{x}, {y}, 0.0]]")
        } else if v.starts_with('[') {
            format!("{key}= [{x}, {y}, 0.0]")
        } else {
            format!("{key}= {x}")
        };
    }
    lines.join("\n")
}

/// Extreme but finite numbers that found panics (issue 12).
const EXTREMES: [&str; 10] =
    ["1e308", "-1e308", "1.7976931348623157e308", "5e-324", "-5e-324", "1e-300", "1e-120", "0.0", "-0.0", "1e300"];

proptest! {
    #![proptest_config(ProptestConfig::with_cases(cases(2000)))]

    /// An unknown key in any section (table or array of tables) is reported with its own line and path.
    #[test]
    fn unknown_keys_are_reported_with_their_line_in_every_section(section in 0usize..11, key in "[a-y]{1,8}") {
        let key = format!("{key}_x");
        let (text, want) = with_unknown_key(FULL, section, &key);
        let err = parse(&text).unwrap_err().to_string();
        prop_assert!(err.contains(&want) && err.contains(&key), "'{want}' ... '{key}' not in {err}");
    }

    /// Extreme finite numbers in any value, and spans that overflow, are refused with a message or run
    /// (a few steps through the library), never panic.
    #[test]
    fn extreme_numbers_never_panic(line in 0usize..60, pick in 0usize..10, second in 0usize..10) {
        if let Ok(s) = parse(&with_extremes(FULL, line, EXTREMES[pick], EXTREMES[second])) {
            let mut sys = s.build().unwrap();
            let mut it = sable::Integrator::new(s.scheme, s.dt).unwrap().with_domain(s.domain);
            for _ in 0..3 {
                it.step(&mut sys);
                let _ = sys.health(s.domain);
            }
        }
    }
}

#[test]
fn liggghts_contact_options_are_read_and_checked() {
    let on = FULL
        .replace("law = \"hertz-mindlin\"", "law = \"hertz-mindlin\"\nlimit_force = true\ntangential_damping = false");
    let model = parse(&on).unwrap().granular.unwrap().model;
    assert!(model.limit_force && !model.tangential_damping);
    let model = parse(FULL).unwrap().granular.unwrap().model;
    assert!(!model.limit_force && model.tangential_damping, "the defaults are LIGGGHTS'");
    let bad = FULL
        .replace("law = \"hertz-mindlin\"", "law = \"hertz-mindlin\"\nlimit_force = \"on\"\ntangential_damping = 0");
    let err = parse(&bad).unwrap_err().to_string();
    assert!(err.contains("line 8: contact.limit_force: expected true or false"), "{err}");
    assert!(err.contains("line 9: contact.tangential_damping: expected true or false"), "{err}");
}

#[test]
fn a_periodic_domain_is_read_checked_and_wraps_the_particles() {
    let bed =
        std::fs::read_to_string(concat!(env!("CARGO_MANIFEST_DIR"), "/../../examples/periodic-bed.toml")).unwrap();
    // A lattice source that reaches beyond the periodic faces: its particles are wrapped into the box.
    let lattice = bed.replace(
        "kind = \"random\"",
        "kind = \"lattice\"\norigin = [0.015, 0.015, 0.003]\nspacing = 0.0033\ncount = [6, 6, 2]\nradius = 0.0012\n# ",
    );
    let lattice: String = lattice
        .lines()
        .filter(|l| !["count = 600", "region_", "radius_m", "seed"].iter().any(|k| l.starts_with(k)))
        .collect::<Vec<_>>()
        .join("\n");
    let s = parse(&lattice).unwrap();
    let b = s.periodic.expect("periodic in x and y");
    assert_eq!(b.axes(), [true, true, false]);
    for x in &s.particles.pos {
        assert!(x.x >= 0.0 && x.x < 0.02 && x.y >= 0.0 && x.y < 0.02, "{x}");
    }
    assert!(s.particles.pos.iter().any(|x| x.x < 0.005), "some were wrapped from beyond x = 0.02");
    // The health check's domain is unbounded along the periodic axes.
    let (lo, hi) = s.domain.unwrap();
    assert!(lo.x.is_infinite() && hi.y.is_infinite() && lo.z == 0.0 && hi.z == 0.1);
    // A run: the bed settles on the floor, the particles stay in the box (within half a skin).
    let mut sim = s.simulation().unwrap();
    sim.run(3000, &mut [], None, None).unwrap();
    assert!(sim.system.health(s.domain).is_none());
    let skin = s.granular.as_ref().unwrap().skin;
    for x in &sim.system.particles().pos {
        assert!(x.x > -0.5 * skin && x.x < 0.02 + 0.5 * skin, "{x}");
    }
    // What periodic axes do not allow, each with its line.
    for (edit, want) in [
        ("[[wall]]\npoint = [0.0, 0.0, 0.0]\nnormal = [0.0, 0.0, 1.0]", "line 24: wall.0.normal"),
        ("[domain]", "line 23: box"),
        ("[fields]", "line 8: fields.coulomb"),
        ("[simulation]", "line 5: domain"),
        ("max = [0.02, 0.02, 0.1]", "line 22: domain.max"),
    ] {
        let to = match want {
            "line 24: wall.0.normal" => "[[wall]]\npoint = [0.0, 0.0, 0.0]\nnormal = [1.0, 0.0, 1.0]".to_string(),
            "line 23: box" => "[box]\nmin = [0.0, 0.0, 0.0]\nmax = [0.02, 0.02, 0.1]\n[domain]".to_string(),
            "line 8: fields.coulomb" => "[fields]\ncoulomb = true".to_string(),
            "line 5: domain" => "[simulation]\ndomain_min = [0.0, 0.0, 0.0]\ndomain_max = [1.0, 1.0, 1.0]".to_string(),
            _ => "max = [0.005, 0.02, 0.1]".to_string(),
        };
        let err = parse(&bed.replacen(edit, &to, 1)).unwrap_err().to_string();
        let key = want.split(": ").nth(1).unwrap();
        assert!(err.contains(key) && err.lines().any(|l| l.contains(key) && l.contains("line ")), "{want}: {err}");
    }
}

/// Two glass beads touching, at rest, with `cohesion = COHESION` and the material's `EXTRA` lines.
fn cohesive(cohesion: &str, extra: &str, law: &str) -> String {
    format!(
        r#"
[simulation]
dt = 2e-7
t_end = 0.04

[contact]
law = "{law}"
cohesion = "{cohesion}"

[[material]]
name = "glass"
young = 1e7
poisson = 0.3
density = 2500.0
restitution = 0.3
friction = 0.3
{extra}

[[particles]]
kind = "list"
material = "glass"
positions = [[0.0, 0.0, 0.0], [0.001999999, 0.0, 0.0]]
radius = 0.001
"#
    )
}

#[test]
fn cohesion_keys_build_the_model_and_bad_values_are_refused_with_their_line() {
    use sable::contact::{Cohesion, RollingModel};
    let s = parse(&cohesive("jkr", "surface_energy = 0.05", "hertz-mindlin")).unwrap();
    let sys = s.build().unwrap();
    let c = sys.contacts().unwrap();
    assert_eq!(c.model().cohesion, Cohesion::Jkr);
    assert_eq!(c.model().rolling_model, RollingModel::Constant);
    assert_eq!(c.materials().pair(0, 0).work_of_adhesion, 0.1);
    let s = parse(&cohesive("sjkr", "cohesion_energy_density = 1e5", "hooke")).unwrap();
    assert_eq!(s.build().unwrap().contacts().unwrap().model().cohesion, Cohesion::Sjkr);

    let err = |text: String| parse(&text).unwrap_err().to_string();
    let e = err(cohesive("jk", "surface_energy = 0.05", "hertz-mindlin"));
    assert!(e.contains("line 8: contact.cohesion: 'jk' is not a cohesion model (valid: none, jkr, sjkr)"), "{e}");
    let e = err(cohesive("jkr", "surface_energy = 0.05", "hooke"));
    assert!(e.contains("line 8: contact.cohesion") && e.contains("hertz-mindlin"), "{e}");
    let e = err(cohesive("jkr", "", "hertz-mindlin"));
    assert!(e.contains("contact.cohesion: 'jkr' needs a material surface_energy"), "{e}");
    let e = err(cohesive("sjkr", "surface_energy = 0.05", "hertz-mindlin"));
    assert!(e.contains("'sjkr' needs a material or [[pair]] cohesion_energy_density"), "{e}");
    let e = err(cohesive("jkr", "surface_energy = -1.0", "hertz-mindlin"));
    assert!(e.contains("line 17: material.0.surface_energy: -1 is not allowed"), "{e}");
    let e = err(cohesive("none", "", "hertz-mindlin").replace("cohesion = \"none\"", "rolling_model = \"epsd\""));
    assert!(e.contains("line 8: contact.rolling_model: 'epsd' is not a rolling model (valid: constant, epsd2)"), "{e}");
    let with_pair = cohesive("jkr", "", "hertz-mindlin")
        + "\n[[pair]]\nmaterials = [\"glass\", \"glass\"]\nwork_of_adhesion = -0.2\n";
    let e = err(with_pair);
    assert!(e.contains("pair.0.work_of_adhesion: -0.2 is not allowed"), "{e}");
}

/// The scenario path end to end: two JKR beads set touching settle at the JKR equilibrium overlap
/// a0²/(3R*), a0 = (9π w R*² / (2E*))^(1/3); with `[[pair]] work_of_adhesion` replacing 2 √(γ γ).
#[test]
fn two_jkr_beads_from_a_scenario_settle_at_the_equilibrium_overlap() {
    for (extra, w) in [
        ("surface_energy = 0.05", 0.1),
        ("surface_energy = 0.05\n[[pair]]\nmaterials = [\"glass\", \"glass\"]\nwork_of_adhesion = 0.3", 0.3),
    ] {
        let s = parse(&cohesive("jkr", extra, "hertz-mindlin")).unwrap();
        let mut sys = s.build().unwrap();
        let mut it = sable::Integrator::new(s.scheme, s.dt).unwrap();
        for _ in 0..s.steps() {
            it.step(&mut sys);
        }
        let e_star = sys.contacts().unwrap().materials().pair(0, 0).e_star;
        let r_eff = 0.0005;
        let a0 = (9.0 * std::f64::consts::PI * w * r_eff * r_eff / (2.0 * e_star)).cbrt();
        let want = a0 * a0 / (3.0 * r_eff);
        let x = &sys.particles().pos;
        let got = 0.002 - (x[1] - x[0]).length();
        assert!((got / want - 1.0).abs() < 1e-3, "w = {w}: overlap {got:e} vs {want:e}");
    }
}

#[test]
fn issue_14_keys_are_checked_with_their_lines() {
    let base = r#"
[simulation]
dt = 1e-4
t_end = 1e-3

[fluid]
density = 0.0
viscosity = 1e-3

[[particles]]
kind = "list"
positions = [[0.0, 0.0, 0.0], [1e-3, 0.0, 0.0]]
radius = 1e-4
density = 1000.0
"#;
    let err = |extra: &str| parse(&format!("{base}{extra}")).unwrap_err().to_string();
    let e = err("meniscus = 1e-5\n");
    assert!(e.contains("line 15: particles.0.meniscus: floating beads need a [capillary] section"), "{e}");
    let e = err("\n[[fields.magnetic_wave]]\namplitude = [1e-3, 0.0, 0.0]\nfrequency = 5.0\n");
    assert!(e.contains("fields.magnetic_wave: acts on magnetic dipoles only"), "{e}");
    let e = err("\n[[spring]]\nparticles = [1, 1]\nstiffness = 1.0\n");
    assert!(e.contains("line 17: spring.0.particles: [1, 1] joins a particle to itself"), "{e}");
    let e = err("\n[[spring]]\nparticles = [0, 5]\nstiffness = 1.0\n");
    assert!(e.contains("spring.0.particles.1: particle 5 does not exist (the sources create 2 particles)"), "{e}");
    let e = err("moments = [[0.0, 0.0, 1e-6]]\n");
    assert!(e.contains("line 15: particles.0.moments: 1 entries for 2 positions"), "{e}");
    let e = err("susceptibility = 1.0\n\n[fields]\ndipole_cutoff = -1.0\n");
    assert!(e.contains("fields.dipole_cutoff: -1 is not allowed"), "{e}");
    let e = err("meniscus = 1e-5\n\n[capillary]\nsurface_tension = 0.07\ncapillary_length = 2.7e-3\nheight = 1.0\n");
    assert!(
        e.contains("line 15: particles.0.meniscus: particle 0 floats but starts at z = 0e0 m, off the interface"),
        "{e}"
    );
    let e = parse(&base.replace("viscosity = 1e-3", "viscosity = 1e-3\nlubrication_cutoff = 1e-4"))
        .unwrap_err()
        .to_string();
    assert!(e.contains("fluid.lubrication_cutoff: the film acts between particles and walls"), "{e}");
    // And a valid file with all of them builds the body forces, hydrodynamics and lubrication (walls and a
    // material for the film).
    let ok = parse(&format!(
        "{}{}",
        base.replace("viscosity = 1e-3", "viscosity = 1e-3\nhydrodynamic_interactions = true\nlubrication_cutoff = 1e-4")
            .replace("density = 1000.0\n", "density = 1000.0\nmaterial = \"m\"\n")
            + "\n[[material]]\nname = \"m\"\nyoung = 1e7\npoisson = 0.3\ndensity = 1000.0\nrestitution = 0.5\nfriction = 0.3\n\n[[wall]]\npoint = [0.0, 0.0, -1e-3]\nnormal = [0.0, 0.0, 1.0]\nmaterial = \"m\"\n\n[[particles]]\nkind = \"list\"\npositions = [[5e-3, 0.0, 0.0]]\nradius = 1e-4\nmaterial = \"m\"\n",
        "susceptibility = 1.0\nmeniscus = 1e-5\n\n[capillary]\nsurface_tension = 0.072\ncapillary_length = 2.7e-3\n\n[[spring]]\nparticles = [0, 1]\nstiffness = 1.0\n"
    ))
    .unwrap();
    let field = &ok.build().unwrap().field().clone();
    let names: Vec<&str> = field.body.iter().map(|b| b.name()).collect();
    assert_eq!(names, ["capillary", "springs", "magnetic dipoles"]);
    assert!(field.hydrodynamic_interactions && field.lubrication.is_some_and(|l| (l.min_gap - 1e-7).abs() < 1e-20));
}

/// `GOOD` without its box, with `walls` instead (the lattice sits in 0 < x, y, z < 0.016).
fn with_walls(walls: &str) -> String {
    let start = GOOD.find("[box]").unwrap();
    let end = GOOD.find("[[particles]]").unwrap();
    format!("{}{walls}\n{}", &GOOD[..start], &GOOD[end..])
}

#[test]
fn walls_of_every_kind_are_built_with_their_motion_and_names() {
    let s = parse(&with_walls(
        r#"
[[wall]]
name = "floor"
point = [0.0, 0.0, 0.0]
normal = [0.0, 0.0, 2.0]

[[wall]]
kind = "cylinder"
name = "drum"
point = [0.008, 0.008, -0.001]
axis = [0.0, 0.0, 1.0]
radius = 0.02
length = 0.03
caps = true
angular_velocity = [0.0, 0.0, 3.0]

[[wall]]
kind = "disc"
point = [0.008, 0.008, 0.025]
normal = [0.0, 0.0, -1.0]
radius = 0.01
inner_radius = 0.002
amplitude = [0.0, 0.0, 0.001]
frequency = 20.0

[[wall]]
kind = "rectangle"
point = [0.008, 0.008, 0.027]
normal = [0.0, 0.0, 1.0]
edge = [1.0, 0.0, 1.0]
size = [0.004, 0.002]
velocity = [0.0, 0.0, 0.1]
"#,
    ))
    .unwrap();
    let g = s.granular.unwrap();
    assert_eq!(g.wall_names, ["floor", "drum", "drum_bottom", "drum_top", "wall2", "wall3"]);
    use sable::wall::Shape;
    assert!(matches!(g.walls[0].shape, Shape::Plane { normal, .. } if normal == glam::DVec3::Z));
    // The drum turns about its own axis (rotation_center defaults to its point): it moves, its surface
    // stays; its caps turn with it.
    assert!(g.walls[1].moves() && !g.walls[1].sweeps());
    assert!(matches!(g.walls[3].shape, Shape::Disc { center, .. } if (center.z - 0.029).abs() < 1e-15));
    assert!(g.walls[3].moves() && !g.walls[3].sweeps());
    assert!(g.walls[4].sweeps());
    // The edge's component along the normal is dropped.
    assert!(
        matches!(g.walls[5].shape, Shape::Rectangle { edge, half, .. } if edge == glam::DVec3::X && half == [0.002, 0.001])
    );
}

#[test]
fn wall_keys_are_checked_for_their_kind_with_their_line() {
    let err = parse(&with_walls(
        r#"
[[wall]]
kind = "cylinder"
point = [0.0, 0.0, 0.0]
normal = [0.0, 0.0, 1.0]
radius = 0.02

[[wall]]
kind = "disc"
point = [0.0, 0.0, 0.0]
normal = [0.0, 0.0, 1.0]
radius = 0.01
inner_radius = 0.02

[[wall]]
kind = "cone"
point = [0.0, 0.0, 0.0]

[[wall]]
kind = "cylinder"
point = [0.0, 0.0, 0.0]
axis = [0.0, 0.0, 1.0]
radius = 0.03
caps = true
"#,
    ))
    .unwrap_err()
    .to_string();
    for want in [
        "wall.0: a cylinder wall needs `axis`",
        "wall.0.normal: is not a key of a cylinder wall (it is one of: plane, disc, rectangle)",
        "wall.1.inner_radius: 0.02 m must be >= 0 and below the radius 0.01 m",
        "wall.2.kind: 'cone' is not a wall kind (valid: plane, cylinder, disc, rectangle)",
        "wall.3.caps: an infinite cylinder has no ends to close: give `length`",
    ] {
        assert!(err.contains(want), "missing '{want}' in:\n{err}");
    }
    assert!(err.contains("line 26: wall.1.inner_radius"), "{err}");
}

#[test]
fn gates_and_servo_walls_are_built_and_checked() {
    let s = parse(&with_walls(
        r#"
[[wall]]
point = [0.0, 0.0, 0.0]
normal = [0.0, 0.0, 1.0]
until = 0.5

[[wall]]
point = [0.0, 0.0, 0.03]
normal = [0.0, 0.0, -1.0]
servo_force = 2.0
servo_max_speed = 0.01
"#,
    ))
    .unwrap();
    let g = s.granular.unwrap();
    assert_eq!(g.walls[0].until, 0.5);
    assert_eq!(g.walls[1].servo, Some(sable::wall::Servo { force: 2.0, max_speed: 0.01 }));
    let err = parse(&with_walls(
        r#"
[[wall]]
point = [0.0, 0.0, 0.0]
normal = [0.0, 0.0, 1.0]
until = -1.0
servo_force = 2.0

[[wall]]
kind = "cylinder"
point = [0.0, 0.0, 0.0]
axis = [0.0, 0.0, 1.0]
radius = 0.05
servo_force = 2.0
servo_max_speed = 0.01
"#,
    ))
    .unwrap_err()
    .to_string();
    for want in [
        "wall.0.until: -1 s must be a finite time > 0",
        "wall.0.servo_force: needs `servo_max_speed` (m/s)",
        "wall.1.servo_force: a servo moves a wall along its normal: a plane, disc or rectangle",
    ] {
        assert!(err.contains(want), "missing '{want}' in:\n{err}");
    }
}

#[test]
fn an_insertion_region_must_lie_in_the_domain() {
    let insert = |min: &str, max: &str| {
        format!("{GOOD}\n[[insert]]\nregion_min = {min}\nregion_max = {max}\nrate = 100.0\nradius = 0.001\n")
    };
    assert!(parse(&insert("[0.0, 0.0, 0.01]", "[0.02, 0.02, 0.05]")).is_ok(), "the box's open top is unbounded");
    let err = parse(&insert("[-0.01, 0.0, 0.01]", "[0.02, 0.02, 0.05]")).unwrap_err().to_string();
    assert!(err.contains("insert.0") && err.contains("reaches outside the domain"), "{err}");
}

/// A `[[mesh]]` whose STL file is missing, not an STL, or has a degenerate or non-finite triangle, and
/// one that starts overlapping a particle: each refused with the key, the file and the triangle.
#[test]
fn bad_meshes_are_refused_with_the_file_and_the_triangle() {
    let dir = std::env::temp_dir().join(format!("sable-mesh-validation-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let facet = |a: [f64; 3], b: [f64; 3], c: [f64; 3]| {
        format!(
            "facet normal 0 0 1\nouter loop\nvertex {} {} {}\nvertex {} {} {}\nvertex {} {} {}\nendloop\nendfacet\n",
            a[0], a[1], a[2], b[0], b[1], b[2], c[0], c[1], c[2]
        )
    };
    let good = facet([0.0, 0.0, 0.0], [0.02, 0.0, 0.0], [0.0, 0.02, 0.0]);
    let files = [
        (
            "flat.stl",
            format!("solid s\n{good}{}endsolid s\n", facet([0.02, 0.0, 0.0], [0.02, 0.02, 0.0], [0.0, 0.02, 0.0])),
        ),
        (
            "degenerate.stl",
            format!("solid s\n{good}{}endsolid s\n", facet([0.0; 3], [0.01, 0.0, 0.0], [0.02, 0.0, 0.0])),
        ),
        ("nan.stl", format!("solid s\n{good}{}endsolid s\n", facet([0.0; 3], [f64::NAN, 0.0, 0.0], [0.0, 0.02, 0.0]))),
        ("picture.stl", "\u{89}PNG not a mesh".to_string()),
    ];
    for (name, text) in &files {
        std::fs::write(dir.join(name), text).unwrap();
    }
    let with = |file: &str, z: f64| {
        GOOD.replace(
            "[box]",
            &format!("[[mesh]]\nfile = \"{file}\"\nname = \"plate\"\noffset = [0.0, 0.0, {z}]\n\n[box]"),
        )
    };
    let err = |file: &str, z: f64| match Scenario::from_toml(&with(file, z), &dir, "test") {
        Err(e) => e.to_string(),
        Ok(_) => panic!("{file} at z = {z} accepted"),
    };
    // Below the particles (the lowest are at z = 0.002 with radius 0.001), it is fine.
    assert!(Scenario::from_toml(&with("flat.stl", 0.0005), &dir, "test").is_ok());
    let e = err("missing.stl", 0.0);
    assert!(e.contains("mesh.0.file") && e.contains("missing.stl") && e.contains("cannot read"), "{e}");
    let e = err("picture.stl", 0.0);
    assert!(e.contains("picture.stl") && e.contains("not an STL file"), "{e}");
    let e = err("degenerate.stl", 0.0);
    assert!(e.contains("degenerate.stl, triangle 1") && e.contains("degenerate"), "{e}");
    let e = err("nan.stl", 0.0);
    assert!(e.contains("nan.stl, triangle 1") && e.contains("not finite"), "{e}");
    // Moved up through the first layer of particles: the overlaps are named, with the triangle.
    let e = err("flat.stl", 0.0025);
    assert!(e.contains("overlaps wall 'plate', triangle") && e.contains("of its STL file"), "{e}");
    let zero = with("flat.stl", 0.0).replace("offset", "scale = 0.0\noffset");
    let e = Scenario::from_toml(&zero, &dir, "test").unwrap_err().to_string();
    assert!(e.contains("mesh.0.scale") && e.contains("factor > 0"), "{e}");
    std::fs::remove_dir_all(&dir).ok();
}

/// A CSV particle file may name, after x,y,z,r and in any order, the velocity, the angular velocity, the
/// material and the id of each particle: they are the particles' at the start (ids kept, the other
/// sources' particles numbered after the largest), and a bad value names its line.
#[test]
fn csv_particles_carry_their_velocity_spin_material_and_id() {
    let dir = std::env::temp_dir().join(format!("sable-csv-columns-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    std::fs::write(
        dir.join("p.csv"),
        "id,x,y,z,r,vx,vy,vz,wx,wy,wz,material\n\
         40,0.005,0.005,0.018,0.001,0.1,0.0,-0.2,0.0,3.0,0.0,sand\n\
         12,0.010,0.005,0.018,0.001,0.0,0.0,0.0,0.0,0.0,0.0,glass\n",
    )
    .unwrap();
    let text = GOOD.replace("[box]", "[[material]]\nname = \"sand\"\nyoung = 1e7\npoisson = 0.3\ndensity = 1600.0\nrestitution = 0.5\nfriction = 0.6\n\n[box]")
        + "\n[[particles]]\nkind = \"csv\"\nmaterial = \"glass\"\nfile = \"p.csv\"\n";
    let s = Scenario::from_toml(&text, &dir, "csv").unwrap();
    let p = &s.particles;
    assert_eq!(p.len(), 66);
    // The lattice first (ids 41.. after the largest given), then the file's two.
    assert_eq!(&p.id[64..], &[40, 12]);
    assert_eq!((p.id[0], p.id[63], p.next_id), (41, 104, 105));
    assert_eq!(p.vel[64], glam::DVec3::new(0.1, 0.0, -0.2));
    assert_eq!(p.omega[64], glam::DVec3::new(0.0, 3.0, 0.0));
    assert_eq!((p.material[64], p.material[65]), (1, 0));
    let sand_mass = 1600.0 * 4.0 / 3.0 * std::f64::consts::PI * 1e-9;
    assert!((p.mass[64] - sand_mass).abs() < 1e-15 * sand_mass);
    let mut sys = s.build().unwrap();
    let mut it = sable::Integrator::new(s.scheme, s.dt).unwrap();
    for _ in 0..10 {
        it.step(&mut sys);
    }
    assert_eq!(&sys.particles().id[64..], &[40, 12]);
    // A material that does not exist, with the file's key line.
    std::fs::write(dir.join("p.csv"), "x,y,z,r,material\n0.005,0.005,0.018,0.001,clay\n").unwrap();
    let err = Scenario::from_toml(&text, &dir, "csv").unwrap_err().to_string();
    assert!(err.contains("unknown material 'clay' (known: glass, sand)") && err.starts_with("line 38:"), "{err}");
    // The lattice's ids come after the file's largest, so ids never collide; a spring with ids is refused.
    std::fs::write(dir.join("p.csv"), "x,y,z,r,id\n0.005,0.005,0.018,0.001,3\n").unwrap();
    let spring = text.clone() + "\n[[spring]]\nparticles = [0, 1]\nstiffness = 1.0\n";
    let err = Scenario::from_toml(&spring, &dir, "csv").unwrap_err().to_string();
    assert!(err.contains("cannot be combined with [[spring]]"), "{err}");
}

/// `[[measure]]` entries are checked with their lines: a region with a positive extent on every axis, a
/// name that can name a file and no other measure's, an interval of at least one step (or the series').
#[test]
fn measure_entries_are_checked_with_their_lines() {
    let good =
        format!("{GOOD}\n[[measure]]\nname = \"bulk\"\nmin = [0.0, 0.0, 0.0]\nmax = [0.02, 0.02, 0.01]\nevery = 10\n");
    let s = parse(&good).unwrap();
    assert_eq!(s.measures.len(), 1);
    assert_eq!((s.measures[0].name.as_str(), s.measures[0].every), ("bulk", Some(10)));
    assert_eq!(s.measures[0].region.max, glam::DVec3::new(0.02, 0.02, 0.01));
    let bad = format!(
        "{GOOD}\n[[measure]]\nname = \"a/b\"\nmin = [0.0, 0.0, 0.0]\nmax = [0.02, 0.0, 0.01]\nevery = 0\n\n\
         [[measure]]\nname = \"bulk\"\nmin = [0.0, 0.0, 0.0]\nmax = [0.02, 0.02, 0.01]\n\n\
         [[measure]]\nname = \"bulk\"\nmin = [0.0, 0.0, 0.0]\nmax = [0.02, 0.02, 0.01]\nevery = 5\n\
         reduce = [\"max:speed\", \"median:z\", \"sum:temperature\", \"speed\"]\n"
    );
    let err = parse(&bad).unwrap_err().to_string();
    for want in [
        "line 28: measure.0.name: 'a/b' is not allowed: 1 to 64 letters, digits, '-' or '_'",
        "line 30: measure.0.max: [0.02, 0.0, 0.01] must be above min [0.0, 0.0, 0.0] on every axis",
        "line 31: measure.0.every: 0 is not allowed",
        "line 33: measure.1: needs 'every' (steps between rows) when [output] has no series_every",
        "line 39: measure.2.name: 'bulk' names another [[measure]] already",
        "measure.2.reduce.1: 'median' is not a reduction (allowed: sum, mean, min, max)",
        "measure.2.reduce.2: 'temperature' is not a particle quantity (allowed: x, y, z,",
        "measure.2.reduce.3: 'speed' is not op:quantity (e.g. max:speed)",
    ] {
        assert!(err.contains(want), "'{want}' missing from:\n{err}");
    }
}

/// `[[coarse_grain]]` entries are checked with their lines: the region, the name, at least one point per
/// axis, a positive width, a known kernel, an interval (or the VTK snapshots').
#[test]
fn coarse_grain_entries_are_checked_with_their_lines() {
    let good = format!(
        "{GOOD}\n[[coarse_grain]]\nname = \"z\"\nmin = [0.0, 0.0, 0.0]\nmax = [0.02, 0.02, 0.01]\npoints = [1, 1, 11]\n\
         width = 1e-3\nkernel = \"lucy\"\nevery = 10\n"
    );
    let s = parse(&good).unwrap();
    let cg = &s.coarse_grains[0];
    assert_eq!((cg.name.as_str(), cg.every, cg.grid.points), ("z", Some(10), [1, 1, 11]));
    assert_eq!((cg.grid.kernel, cg.grid.width), (sable::coarse::Kernel::Lucy, 1e-3));
    let bad = format!(
        "{GOOD}\n[[coarse_grain]]\nname = \"a b\"\nmin = [0.0, 0.0, 0.0]\nmax = [0.02, 0.0, 0.01]\npoints = [0, 1, 11]\n\
         width = -1.0\nkernel = \"box\"\nevery = 0\n\n\
         [[coarse_grain]]\nname = \"z\"\nmin = [0.0, 0.0, 0.0]\nmax = [0.02, 0.02, 0.01]\npoints = [1000, 1000, 1000]\nwidth = 1e-3\n\n\
         [[coarse_grain]]\nname = \"z\"\nmin = [0.0, 0.0, 0.0]\nmax = [0.02, 0.02, 0.01]\npoints = [1, 1, 3]\nwidth = 1e-3\nevery = 5\n"
    );
    let err = parse(&bad).unwrap_err().to_string();
    for want in [
        "line 28: coarse_grain.0.name: 'a b' is not allowed: 1 to 64 letters, digits, '-' or '_' (it names cg_<name>.vti)",
        "line 30: coarse_grain.0.max: [0.02, 0.0, 0.01] must be above min [0.0, 0.0, 0.0] on every axis",
        "line 31: coarse_grain.0.points: [0, 1, 11]: at least 1 point on every axis (1: averaged over it)",
        "line 32: coarse_grain.0.width: -1 is not allowed: must be a finite number > 0",
        "line 33: coarse_grain.0.kernel: unknown kernel 'box': gaussian or lucy",
        "line 34: coarse_grain.0.every: 0 is not allowed",
        "coarse_grain.1: needs 'every' (steps between outputs) when [output] has no vtk_every",
        "line 40: coarse_grain.1.points: [1000, 1000, 1000] is more than 10 000 000 points",
        "coarse_grain.2.name: 'z' names another [[coarse_grain]] already",
    ] {
        assert!(err.contains(want), "'{want}' missing from:\n{err}");
    }
}

/// Several required keys missing are all reported, each at its own table's line as written (serde stops
/// at the first; each one found is filled in and the file read again).
#[test]
fn every_missing_required_key_is_reported() {
    let bad = GOOD.replace("t_end = 1e-3\n", "").replace("friction = 0.4\n", "").replace("restitution = 0.5\n", "");
    let err = parse(&bad).unwrap_err().to_string();
    for want in [
        "line 2: [simulation]: missing key `t_end`, which is required",
        "line 5: [[material]]: missing key `restitution`, which is required",
        "line 5: [[material]]: missing key `friction`, which is required",
    ] {
        assert!(err.contains(want), "'{want}' missing from:\n{err}");
    }
    assert!(err.starts_with("3 errors:"), "{err}");
}

/// A file with the sections of particles that come and go and of what is measured: a mesh, an
/// `[[insert]]`, an `[[outlet]]` and an open face, a `[[measure]]`, a `[[coarse_grain]]` (issue 31's
/// fuzzing).
const PROTOCOL: &str = r#"
[simulation]
dt = 1e-5
t_end = 1e-4

[[material]]
name = "glass"
young = 1e7
poisson = 0.25
density = 2500.0
restitution = 0.5
friction = 0.4

[fields]
gravity = [0.0, 0.0, -9.81]

[domain]
min = [-0.02, -0.02, -0.01]
max = [0.02, 0.02, 0.04]
open = ["zmin"]

[[mesh]]
file = "../../examples/meshes/hopper.stl"
material = "glass"

[[insert]]
region_min = [-0.005, -0.005, 0.02]
region_max = [0.005, 0.005, 0.03]
rate = 100000
every = 2
radius = 0.001

[[outlet]]
min = [-0.02, -0.02, -0.01]
max = [0.02, 0.02, -0.005]

[[measure]]
name = "box"
every = 2
min = [-0.01, -0.01, 0.0]
max = [0.01, 0.01, 0.02]

[[coarse_grain]]
name = "grid"
every = 2
min = [-0.01, -0.01, 0.0]
max = [0.01, 0.01, 0.02]
points = [3, 3, 3]
width = 0.002

[[particles]]
kind = "list"
positions = [[0.0, 0.0, 0.025]]
radius = 0.001

[output]
series_every = 10
"#;

/// Runs a few steps of `s`'s simulation, its sources and outlets included, with its measures and
/// coarse-grained fields sampled: nothing may panic.
fn run_a_little(s: &Scenario) {
    let mut sim = s.simulation().unwrap();
    for _ in 0..4 {
        let step = sim.system.steps + 1;
        if sim.run(step, &mut [], None, None).is_err() {
            return;
        }
        for m in &s.measures {
            let _ = sable::measure::sample(&sim.system, &m.region);
        }
        for g in &s.coarse_grains {
            let _ = sable::coarse::coarse_grain(&sim.system, &g.grid);
        }
    }
}

#[test]
fn the_protocol_file_is_valid_and_inserts() {
    let s = parse(PROTOCOL).unwrap();
    let mut sim = s.simulation().unwrap();
    sim.run(10, &mut [], None, None).unwrap();
    assert!(sim.system.inserted().count > 0, "the insertion placed particles");
    run_a_little(&s);
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(cases(1000)))]

    /// An unknown key in any of these sections is reported with its own line and path.
    #[test]
    fn unknown_keys_in_the_protocol_sections_are_reported_with_their_line(section in 0usize..10, key in "[a-y]{1,8}") {
        let key = format!("{key}_x");
        let (text, want) = with_unknown_key(PROTOCOL, section, &key);
        let err = parse(&text).unwrap_err().to_string();
        prop_assert!(err.contains(&want) && err.contains(&key), "'{want}' ... '{key}' not in {err}");
    }

    /// Extreme finite numbers in any value of these sections are refused with a message or run a few
    /// steps (inserting, removing, measuring, coarse-graining), never panic.
    #[test]
    fn extreme_numbers_in_the_protocol_sections_never_panic(line in 0usize..70, pick in 0usize..10, second in 0usize..10) {
        if let Ok(s) = parse(&with_extremes(PROTOCOL, line, EXTREMES[pick], EXTREMES[second])) {
            run_a_little(&s);
        }
    }
}
