//! Checks every value of a scenario file before anything is built, collecting all the errors of the
//! file at once; each names the key, its line, the value and what is allowed.

use toml::Spanned;
use toml::de::{DeTable, DeValue};

use crate::file::{BOX_FACES, ParticleSection, ScenarioFile, Vec3};

/// Most particles a scenario may create (protects against a typo allocating without bound).
pub const MAX_PARTICLES: usize = 50_000_000;

/// Most steps a run may take (t_end / dt): a trillion steps is weeks of computing for a single particle,
/// so more is a typo (dt = 1e-300, t_end = 1e300), not a run.
pub const MAX_STEPS: f64 = 1e12;

/// Memory a particle needs in a run, in bytes, as measured on the dense benchmark (115 MB for 100 000
/// particles with their neighbour list, contact history and integrator buffers), rounded up.
pub const BYTES_PER_PARTICLE: u64 = 1200;

/// Memory this process may still use, in bytes: `SABLE_MEMORY_LIMIT` (bytes) when set, else the smaller of
/// the system's available memory (`MemAvailable` in `/proc/meminfo`) and the room left under the cgroup's
/// limit; `None` when none of these can be read.
pub fn available_memory() -> Option<u64> {
    if let Some(v) = std::env::var("SABLE_MEMORY_LIMIT").ok().and_then(|v| v.trim().parse::<f64>().ok()) {
        return Some(v.max(0.0) as u64);
    }
    let meminfo = std::fs::read_to_string("/proc/meminfo").ok().and_then(|t| {
        t.lines()
            .find(|l| l.starts_with("MemAvailable:"))
            .and_then(|l| l.split_whitespace().nth(1))
            .and_then(|kb| kb.parse::<u64>().ok())
            .map(|kb| kb * 1024)
    });
    let read = |f: &str| std::fs::read_to_string(f).ok().and_then(|t| t.trim().parse::<u64>().ok());
    let cgroup = read("/sys/fs/cgroup/memory.max")
        .map(|max| max.saturating_sub(read("/sys/fs/cgroup/memory.current").unwrap_or(0)));
    match (meminfo, cgroup) {
        (Some(a), Some(b)) => Some(a.min(b)),
        (a, b) => a.or(b),
    }
}

/// Most worker threads a run may ask for: far above any machine's core count today, and low enough that
/// starting them cannot exhaust the system (100 000 threads abort the process; 20 000 make every step
/// wait on them).
pub const MAX_THREADS: usize = 1024;

/// Finds the line of a key path (`simulation.dt`, `material.0.young`) in the TOML text.
pub struct Locator<'a> {
    text: &'a str,
    root: Option<Spanned<DeTable<'a>>>,
}

impl<'a> Locator<'a> {
    /// A locator over `text` (which must parse as TOML for lines to be found).
    pub fn new(text: &'a str) -> Self {
        Locator { text, root: DeTable::parse(text).ok() }
    }

    /// The parsed document (`None` when the text is not valid TOML).
    pub(crate) fn root(&self) -> Option<&DeTable<'a>> {
        self.root.as_ref().map(|r| r.get_ref())
    }

    /// Line (1-based) of the value at the dotted `path`; numeric segments index arrays.
    pub fn line(&self, path: &str) -> Option<usize> {
        let root = self.root.as_ref()?;
        let mut span = root.span();
        let mut table: Option<&DeTable<'_>> = Some(root.get_ref());
        let mut value: Option<&DeValue<'_>> = None;
        for seg in path.split('.') {
            let next = if let (Ok(i), Some(DeValue::Array(a))) = (seg.parse::<usize>(), value) {
                a.get(i)
            } else {
                table.and_then(|t| t.iter().find(|(k, _)| k.get_ref().as_ref() == seg).map(|(_, v)| v))
            };
            let v = next?;
            span = v.span();
            value = Some(v.get_ref());
            table = match v.get_ref() {
                DeValue::Table(t) => Some(t),
                _ => None,
            };
        }
        let start = span.start.min(self.text.len());
        Some(self.text[..start].matches('\n').count() + 1)
    }
}

/// The errors found so far.
pub struct Errors<'a> {
    loc: &'a Locator<'a>,
    /// One message per error, in file order of discovery.
    pub list: Vec<String>,
}

impl<'a> Errors<'a> {
    /// An empty list over `loc`.
    pub fn new(loc: &'a Locator<'a>) -> Self {
        Errors { loc, list: Vec::new() }
    }

    /// Records an error at `path`, with its line; a key that is not in the file (a required one missing,
    /// one of a choice none of which is given) takes the line of the section that lacks it.
    pub fn add(&mut self, path: &str, msg: impl std::fmt::Display) {
        let mut line = self.loc.line(path);
        let mut within = path;
        while line.is_none()
            && let Some((parent, _)) = within.rsplit_once('.')
        {
            within = parent;
            line = self.loc.line(within);
        }
        match line {
            Some(l) => self.list.push(format!("line {l}: {path}: {msg}")),
            None => self.list.push(format!("{path}: {msg}")),
        }
    }

    fn positive(&mut self, path: &str, v: f64) {
        if !(v.is_finite() && v > 0.0) {
            self.add(path, format!("{v} is not allowed: must be a finite number > 0"));
        }
    }

    fn non_negative(&mut self, path: &str, v: f64) {
        if !(v.is_finite() && v >= 0.0) {
            self.add(path, format!("{v} is not allowed: must be a finite number >= 0"));
        }
    }

    fn finite(&mut self, path: &str, v: f64) {
        if !v.is_finite() {
            self.add(path, format!("{v} is not allowed: must be a finite number"));
        }
    }

    fn vec(&mut self, path: &str, v: Vec3) {
        if !v.iter().all(|x| x.is_finite()) {
            self.add(path, format!("{v:?} is not allowed: components must be finite"));
        }
    }

    fn restitution(&mut self, path: &str, e: f64) {
        if !(e.is_finite() && e > 0.0 && e <= 1.0) {
            self.add(path, format!("{e} is not allowed: must be in (0, 1]"));
        }
    }

    fn optional(&mut self, path: &str, v: Option<f64>, check: fn(&mut Self, &str, f64)) {
        if let Some(v) = v {
            check(self, path, v);
        }
    }
}

/// The names the walls get, in the order the scenario builds them: the faces of each CSV source's
/// `walls_from_box` (open top), then the `[[wall]]`s, then the `[[mesh]]`es, then the `[box]`'s faces; each with the key that
/// gives it (for messages; it ends in `.name` for the walls the scenario names itself).
pub fn wall_names(f: &ScenarioFile) -> Vec<(String, String)> {
    let mut out = Vec::new();
    for (k, src) in f.particles.iter().enumerate() {
        if let ParticleSection::Csv { walls_from_box: true, .. } = src {
            out.extend(BOX_FACES[..5].iter().map(|n| (n.to_string(), format!("particles.{k}.walls_from_box"))));
        }
    }
    for (k, w) in f.walls.iter().enumerate() {
        let key = if w.name.is_some() { format!("wall.{k}.name") } else { format!("wall.{k}") };
        out.extend(crate::walls::names(w, k).into_iter().map(|n| (n, key.clone())));
    }
    for (k, m) in f.meshes.iter().enumerate() {
        let key = if m.name.is_some() { format!("mesh.{k}.name") } else { format!("mesh.{k}") };
        out.push((crate::walls::mesh_name(m, k), key));
    }
    if let Some(b) = &f.box_walls {
        let faces = if b.closed_top { 6 } else { 5 };
        out.extend(BOX_FACES[..faces].iter().map(|n| (n.to_string(), "box".to_string())));
    }
    out
}

/// Wall names: letters, digits, `_`, `-` (they become CSV column names), and no two walls alike.
fn check_wall_names(f: &ScenarioFile, errors: &mut Errors<'_>) {
    let names = wall_names(f);
    for (k, (name, key)) in names.iter().enumerate() {
        if name.is_empty() || !name.chars().all(|c| c.is_ascii_alphanumeric() || c == '_' || c == '-') {
            errors.add(key, format!("wall name '{name}' is not allowed: use letters, digits, '_' and '-' only"));
        } else if let Some((_, first)) = names[..k].iter().find(|(n, _)| n == name) {
            errors.add(
                key,
                format!(
                    "wall name '{name}' is already taken (by {first}): each wall needs its own name (the faces of \
                     a box are named {})",
                    BOX_FACES.join(", ")
                ),
            );
        }
    }
}

/// Checks every value of `f`; returns all the errors (empty when valid).
pub fn check_file(f: &ScenarioFile, errors: &mut Errors<'_>) {
    let sim = &f.simulation;
    if let Some(id) = &sim.integrator
        && id.parse::<sable::Scheme>().is_err()
    {
        errors.add(
            "simulation.integrator",
            format!("'{id}' is not a scheme (valid ids: {})", sable::Scheme::valid_ids()),
        );
    }
    errors.positive("simulation.dt", sim.dt);
    errors.positive("simulation.t_end", sim.t_end);
    let steps = sim.t_end / sim.dt;
    if sim.dt > 0.0 && sim.t_end > 0.0 && (steps.is_nan() || steps > MAX_STEPS) {
        errors.add(
            "simulation.dt",
            format!(
                "{:e} is not allowed with t_end = {:e} s: that is {steps:e} steps, at most {MAX_STEPS:e} are allowed",
                sim.dt, sim.t_end
            ),
        );
    }
    errors.optional("simulation.skin", sim.skin, Errors::non_negative);
    errors.optional("simulation.impact_speed", sim.impact_speed, Errors::positive);
    errors.optional("simulation.max_overlap", sim.max_overlap, Errors::positive);
    if let Some(t) = sim.threads
        && t > MAX_THREADS
    {
        errors.add(
            "simulation.threads",
            format!("{t} is not allowed: must be a whole number from 0 (all cores) to {MAX_THREADS}"),
        );
    }
    match (sim.domain_min, sim.domain_max) {
        (Some(lo), Some(hi)) => {
            errors.vec("simulation.domain_min", lo);
            errors.vec("simulation.domain_max", hi);
            if !(0..3).all(|k| lo[k] < hi[k]) {
                errors.add("simulation.domain_max", format!("{hi:?} must be above domain_min {lo:?} on every axis"));
            }
        }
        (None, None) => {}
        _ => errors.add("simulation", "give both domain_min and domain_max, or neither"),
    }

    if let Some(d) = &f.domain {
        errors.vec("domain.min", d.min);
        errors.vec("domain.max", d.max);
        if !(0..3).all(|k| d.min[k] < d.max[k]) || !(0..3).all(|k| (d.max[k] - d.min[k]).is_finite()) {
            errors.add(
                "domain.max",
                format!("{:?} must be above min {:?} on every axis, by a finite length", d.max, d.min),
            );
        }
        if sim.domain_min.is_some() || sim.domain_max.is_some() {
            errors.add("domain", "give the domain once: [domain], or simulation.domain_min/domain_max");
        }
        for (k, face) in d.open.iter().enumerate() {
            match BOX_FACES.iter().position(|f| f == face) {
                None => errors.add(
                    &format!("domain.open.{k}"),
                    format!("'{face}' is not a face (valid: {})", BOX_FACES.join(", ")),
                ),
                Some(i) if d.periodic[i / 2] => errors.add(
                    &format!("domain.open.{k}"),
                    format!(
                        "'{face}' is on a periodic axis: particles crossing it come back through the opposite face"
                    ),
                ),
                Some(_) if d.open[..k].contains(face) => {
                    errors.add(&format!("domain.open.{k}"), format!("'{face}' is given twice"))
                }
                Some(_) => {}
            }
        }
        let periodic = d.periodic.iter().any(|&p| p);
        if periodic {
            if f.materials.is_empty() {
                errors.add("domain.periodic", "periodic boundaries need contacts (at least one [[material]])");
            }
            if f.box_walls.is_some() {
                errors.add(
                    "box",
                    "a [box] puts walls on every side, across the periodic axes too: use [[wall]]s on the \
                     non-periodic axes",
                );
            }
            if f.fields.coulomb {
                errors.add(
                    "fields.coulomb",
                    "Coulomb forces between particles are not periodic: not allowed with periodic axes",
                );
            }
            for k in 0..f.meshes.len() {
                errors.add(&format!("mesh.{k}"), "meshes are not allowed with periodic axes yet");
            }
            for (k, w) in f.walls.iter().enumerate() {
                let Ok(built) = crate::walls::build(w, k, 0) else { continue };
                if built.iter().any(|wall| wall.crosses(d.periodic)) {
                    let (at, why) = match crate::walls::kind(w) {
                        "plane" => (
                            format!("wall.{k}.normal"),
                            format!(
                                "{:?} crosses a periodic axis: a plane's normal must be 0 along every periodic axis (and the plane must not turn)",
                                w.normal.unwrap_or_default()
                            ),
                        ),
                        kind => (
                            format!("wall.{k}.kind"),
                            format!(
                                "a {kind} wall is not allowed with periodic axes (only planes along them, and infinite cylinders along the one periodic axis)"
                            ),
                        ),
                    };
                    errors.add(&at, why);
                }
            }
            for (k, src) in f.particles.iter().enumerate() {
                if let ParticleSection::Csv { walls_from_box: true, .. } = src {
                    errors.add(
                        &format!("particles.{k}.walls_from_box"),
                        "puts walls across the periodic axes: not allowed with periodic axes",
                    );
                }
            }
        }
    }

    let c = &f.contact;
    if c.law != "hertz-mindlin" && c.law != "hooke" {
        errors.add("contact.law", format!("'{}' is not a contact law (valid laws: hertz-mindlin, hooke)", c.law));
    }
    errors.optional("contact.kn", c.kn, Errors::positive);
    errors.optional("contact.kt", c.kt, Errors::non_negative);
    errors.optional("contact.characteristic_velocity", c.characteristic_velocity, Errors::positive);
    match c.cohesion.as_str() {
        "none" | "sjkr" => {}
        "jkr" if c.law == "hooke" => errors.add(
            "contact.cohesion",
            "'jkr' replaces the Hertz normal force: it needs law = \"hertz-mindlin\" (sjkr works with hooke)",
        ),
        "jkr" => {}
        other => errors.add("contact.cohesion", format!("'{other}' is not a cohesion model (valid: none, jkr, sjkr)")),
    }
    if !matches!(c.dashpot.as_str(), "lagged" | "second-order") {
        errors.add("contact.dashpot", format!("'{}' is not a dashpot (valid: lagged, second-order)", c.dashpot));
    }
    if !matches!(c.rolling_model.as_str(), "constant" | "epsd2") {
        errors.add(
            "contact.rolling_model",
            format!("'{}' is not a rolling model (valid: constant, epsd2)", c.rolling_model),
        );
    }
    // A cohesion model without anything cohesive would run silently without cohesion.
    let (jkr, sjkr) = (c.cohesion == "jkr", c.cohesion == "sjkr");
    let any_w = f.materials.iter().any(|m| m.surface_energy > 0.0)
        || f.pairs.iter().any(|p| p.work_of_adhesion.is_some_and(|w| w > 0.0));
    let any_k = f.materials.iter().any(|m| m.cohesion_energy_density > 0.0)
        || f.pairs.iter().any(|p| p.cohesion_energy_density.is_some_and(|k| k > 0.0));
    if jkr && !any_w && !f.materials.is_empty() {
        errors.add(
            "contact.cohesion",
            "'jkr' needs a material surface_energy or a [[pair]] work_of_adhesion above 0 (J/m²)",
        );
    }
    if sjkr && !any_k && !f.materials.is_empty() {
        errors.add("contact.cohesion", "'sjkr' needs a material or [[pair]] cohesion_energy_density above 0 (J/m³)");
    }

    let names: Vec<&str> = f.materials.iter().map(|m| m.name.as_str()).collect();
    for (k, m) in f.materials.iter().enumerate() {
        let at = |key: &str| format!("material.{k}.{key}");
        if names[..k].contains(&m.name.as_str()) {
            errors.add(&at("name"), format!("'{}' is defined twice", m.name));
        }
        if !m.rigid {
            match m.young {
                Some(e) => errors.positive(&at("young"), e),
                None => errors.add(&format!("material.{k}"), format!("'{}': missing key 'young' (Pa)", m.name)),
            }
            match m.poisson {
                Some(nu) if !(nu > -1.0 && nu < 0.5) => {
                    errors.add(&at("poisson"), format!("{nu} is not allowed: must be in (-1, 0.5)"));
                }
                Some(_) => {}
                None => errors.add(&format!("material.{k}"), format!("'{}': missing key 'poisson'", m.name)),
            }
        }
        errors.optional(&at("density"), m.density, Errors::positive);
        errors.restitution(&at("restitution"), m.restitution);
        errors.non_negative(&at("friction"), m.friction);
        errors.non_negative(&at("rolling_friction"), m.rolling_friction);
        errors.non_negative(&at("surface_energy"), m.surface_energy);
        errors.non_negative(&at("cohesion_energy_density"), m.cohesion_energy_density);
    }
    let known = |errors: &mut Errors<'_>, path: &str, name: &Option<String>| {
        if let Some(n) = name
            && !names.contains(&n.as_str())
        {
            if names.is_empty() {
                errors.add(path, format!("material '{n}' given but the scenario defines no [[material]]"));
            } else {
                errors.add(path, format!("unknown material '{n}' (known: {})", names.join(", ")));
            }
        }
    };
    for (k, p) in f.pairs.iter().enumerate() {
        for (m, name) in p.materials.iter().enumerate() {
            known(errors, &format!("pair.{k}.materials.{m}"), &Some(name.clone()));
        }
        if let Some(e) = p.restitution {
            errors.restitution(&format!("pair.{k}.restitution"), e);
        }
        errors.optional(&format!("pair.{k}.friction"), p.friction, Errors::non_negative);
        errors.optional(&format!("pair.{k}.rolling_friction"), p.rolling_friction, Errors::non_negative);
        errors.optional(&format!("pair.{k}.work_of_adhesion"), p.work_of_adhesion, Errors::non_negative);
        errors.optional(&format!("pair.{k}.cohesion_energy_density"), p.cohesion_energy_density, Errors::non_negative);
    }

    errors.vec("fields.gravity", f.fields.gravity);
    errors.vec("fields.electric", f.fields.electric);
    errors.vec("fields.magnetic", f.fields.magnetic);
    for (k, q) in f.fields.fixed_charge.iter().enumerate() {
        errors.vec(&format!("fields.fixed_charge.{k}.position"), q.position);
        errors.finite(&format!("fields.fixed_charge.{k}.charge"), q.charge);
    }
    if let Some(fl) = &f.fluid {
        errors.non_negative("fluid.density", fl.density);
        errors.positive("fluid.viscosity", fl.viscosity);
        errors.vec("fluid.velocity", fl.velocity);
    }

    for (k, w) in f.walls.iter().enumerate() {
        if let Err(list) = crate::walls::build(w, k, 0) {
            for (key, msg) in list {
                errors.add(&key, msg);
            }
        }
        known(errors, &format!("wall.{k}.material"), &w.material);
    }
    for (k, m) in f.meshes.iter().enumerate() {
        if let Err(list) = crate::walls::check_mesh(m, k) {
            for (key, msg) in list {
                errors.add(&key, msg);
            }
        }
        known(errors, &format!("mesh.{k}.material"), &m.material);
    }
    if let Some(b) = &f.box_walls {
        errors.vec("box.min", b.min);
        errors.vec("box.max", b.max);
        if !(0..3).all(|k| b.min[k] < b.max[k]) {
            errors.add("box.max", format!("{:?} must be above min {:?} on every axis", b.max, b.min));
        }
        known(errors, "box.material", &b.material);
    }
    check_wall_names(f, errors);
    for (k, sec) in f.inserts.iter().enumerate() {
        if let Err(list) = crate::insert::build(sec, k, 0, 1.0, 1.0) {
            for (key, msg) in list {
                errors.add(&key, msg);
            }
        }
        known(errors, &format!("insert.{k}.material"), &sec.material);
        if f.materials.is_empty() {
            errors.add(&format!("insert.{k}"), "inserting particles needs contacts (at least one [[material]])");
        }
    }
    for (k, o) in f.outlets.iter().enumerate() {
        errors.vec(&format!("outlet.{k}.min"), o.min);
        errors.vec(&format!("outlet.{k}.max"), o.max);
        if !(0..3).all(|a| o.min[a] <= o.max[a]) {
            errors
                .add(&format!("outlet.{k}.max"), format!("{:?} must not be below min {:?} on any axis", o.max, o.min));
        }
    }
    let mut measured: Vec<&str> = Vec::new();
    for (k, m) in f.measures.iter().enumerate() {
        errors.vec(&format!("measure.{k}.min"), m.min);
        errors.vec(&format!("measure.{k}.max"), m.max);
        if !(0..3).all(|a| m.min[a] < m.max[a]) {
            errors.add(&format!("measure.{k}.max"), format!("{:?} must be above min {:?} on every axis", m.max, m.min));
        }
        if !file_name_part(&m.name) {
            errors.add(
                &format!("measure.{k}.name"),
                format!(
                    "'{}' is not allowed: 1 to 64 letters, digits, '-' or '_' (it names measure_<name>.csv)",
                    m.name
                ),
            );
        } else if measured.contains(&m.name.as_str()) {
            errors.add(&format!("measure.{k}.name"), format!("'{}' names another [[measure]] already", m.name));
        }
        measured.push(&m.name);
        match (m.every, f.output.series_every) {
            (Some(0), _) => errors.add(&format!("measure.{k}.every"), "0 is not allowed: a number of steps >= 1"),
            (None, None | Some(0)) => errors.add(
                &format!("measure.{k}"),
                "needs 'every' (steps between rows) when [output] has no series_every to take it from",
            ),
            _ => {}
        }
        if f.materials.is_empty() {
            errors.add(&format!("measure.{k}"), "measurements need contacts (at least one [[material]])");
        }
        errors.optional(&format!("measure.{k}.surface_bin"), m.surface_bin, Errors::positive);
        for (j, r) in m.reduce.iter().enumerate() {
            if let Err(e) = r.parse::<sable::measure::Reduction>() {
                errors.add(&format!("measure.{k}.reduce.{j}"), e);
            }
        }
    }
    let mut grained: Vec<&str> = Vec::new();
    for (k, c) in f.coarse_grains.iter().enumerate() {
        let at = |key: &str| format!("coarse_grain.{k}.{key}");
        errors.vec(&at("min"), c.min);
        errors.vec(&at("max"), c.max);
        if !(0..3).all(|a| c.min[a] < c.max[a]) {
            errors.add(&at("max"), format!("{:?} must be above min {:?} on every axis", c.max, c.min));
        }
        if !file_name_part(&c.name) {
            errors.add(
                &at("name"),
                format!("'{}' is not allowed: 1 to 64 letters, digits, '-' or '_' (it names cg_<name>.vti)", c.name),
            );
        } else if grained.contains(&c.name.as_str()) {
            errors.add(&at("name"), format!("'{}' names another [[coarse_grain]] already", c.name));
        }
        grained.push(&c.name);
        if c.points.contains(&0) {
            errors.add(&at("points"), format!("{:?}: at least 1 point on every axis (1: averaged over it)", c.points));
        } else if c.points.iter().map(|&n| n as u128).product::<u128>() > 10_000_000 {
            errors.add(&at("points"), format!("{:?} is more than 10 000 000 points", c.points));
        }
        errors.positive(&at("width"), c.width);
        if let Some(Err(e)) = c.kernel.as_deref().map(str::parse::<sable::coarse::Kernel>) {
            errors.add(&at("kernel"), e);
        }
        match (c.every, f.output.vtk_every) {
            (Some(0), _) => errors.add(&at("every"), "0 is not allowed: a number of steps >= 1"),
            (None, None | Some(0)) => errors.add(
                &format!("coarse_grain.{k}"),
                "needs 'every' (steps between outputs) when [output] has no vtk_every to take it from",
            ),
            _ => {}
        }
        if f.materials.is_empty() {
            errors.add(&format!("coarse_grain.{k}"), "coarse-graining needs contacts (at least one [[material]])");
        }
    }
    if names.is_empty() && (!f.walls.is_empty() || !f.meshes.is_empty() || f.box_walls.is_some()) {
        let at = if !f.walls.is_empty() {
            "wall"
        } else if !f.meshes.is_empty() {
            "mesh"
        } else {
            "box"
        };
        errors.add(at, "walls need at least one [[material]] (contacts are off without materials)");
    }

    let mut total = 0usize;
    for (k, src) in f.particles.iter().enumerate() {
        let at = |key: &str| format!("particles.{k}.{key}");
        match src {
            ParticleSection::Lattice { material, origin, spacing, count, radius, velocity, .. } => {
                known(errors, &at("material"), material);
                errors.vec(&at("origin"), *origin);
                errors.positive(&at("spacing"), *spacing);
                errors.positive(&at("radius"), *radius);
                errors.vec(&at("velocity"), *velocity);
                let n = count.iter().try_fold(1usize, |a, &c| a.checked_mul(c)).unwrap_or(usize::MAX);
                total = total.saturating_add(n);
            }
            ParticleSection::Random {
                material,
                count,
                region_min,
                region_max,
                radius_min,
                radius_max,
                velocity,
                ..
            } => {
                known(errors, &at("material"), material);
                errors.vec(&at("region_min"), *region_min);
                errors.vec(&at("region_max"), *region_max);
                if !(0..3).all(|d| region_min[d] < region_max[d]) {
                    errors.add(&at("region_max"), format!("{region_max:?} must be above region_min {region_min:?}"));
                }
                errors.positive(&at("radius_min"), *radius_min);
                errors.positive(&at("radius_max"), *radius_max);
                if (0..3).any(|d| region_max[d] - region_min[d] < 2.0 * radius_max) {
                    errors.add(
                        &at("region_max"),
                        format!(
                            "the region [{region_min:?}, {region_max:?}] is smaller than a particle of radius \
                             radius_max = {radius_max} on some axis"
                        ),
                    );
                }
                if radius_max < radius_min {
                    errors.add(&at("radius_max"), format!("{radius_max} is below radius_min {radius_min}"));
                }
                errors.vec(&at("velocity"), *velocity);
                total = total.saturating_add(*count);
            }
            ParticleSection::Csv { material, file, .. } => {
                known(errors, &at("material"), material);
                if file.is_empty() {
                    errors.add(&at("file"), "must name a file");
                }
            }
            ParticleSection::List {
                material,
                positions,
                velocities,
                angular_velocities,
                radii,
                radius,
                masses,
                density,
                charges,
                ..
            } => {
                known(errors, &at("material"), material);
                let n = positions.len();
                total = total.saturating_add(n);
                for (key, len) in [
                    ("velocities", velocities.as_ref().map(Vec::len)),
                    ("angular_velocities", angular_velocities.as_ref().map(Vec::len)),
                    ("radii", radii.as_ref().map(Vec::len)),
                    ("masses", masses.as_ref().map(Vec::len)),
                    ("charges", charges.as_ref().map(Vec::len)),
                ] {
                    if let Some(l) = len
                        && l != n
                    {
                        errors.add(&at(key), format!("{l} entries for {n} positions"));
                    }
                }
                for (i, p) in positions.iter().enumerate() {
                    errors.vec(&at(&format!("positions.{i}")), *p);
                }
                for (key, list) in [("velocities", velocities), ("angular_velocities", angular_velocities)] {
                    for (i, v) in list.iter().flatten().enumerate() {
                        errors.vec(&at(&format!("{key}.{i}")), *v);
                    }
                }
                for (i, &r) in radii.iter().flatten().enumerate() {
                    errors.non_negative(&at(&format!("radii.{i}")), r);
                }
                errors.optional(&at("radius"), *radius, Errors::non_negative);
                for (i, &m) in masses.iter().flatten().enumerate() {
                    errors.positive(&at(&format!("masses.{i}")), m);
                }
                errors.optional(&at("density"), *density, Errors::positive);
                for (i, &q) in charges.iter().flatten().enumerate() {
                    errors.finite(&at(&format!("charges.{i}")), q);
                }
            }
        }
    }
    for (k, src) in f.particles.iter().enumerate() {
        let at = |key: &str| format!("particles.{k}.{key}");
        let (moment, chi, moments) = src.magnetic();
        errors.vec(&at("moment"), moment);
        errors.finite(&at("susceptibility"), chi);
        if let Some(list) = moments {
            if moment != [0.0; 3] {
                errors.add(&at("moments"), "give `moment` (the same for all) or `moments` (one each), not both");
            }
            if let ParticleSection::List { positions, .. } = src
                && list.len() != positions.len()
            {
                errors.add(&at("moments"), format!("{} entries for {} positions", list.len(), positions.len()));
            }
            for (i, m) in list.iter().enumerate() {
                errors.vec(&at(&format!("moments.{i}")), *m);
            }
        }
    }
    for (k, src) in f.particles.iter().enumerate() {
        errors.finite(&format!("particles.{k}.meniscus"), src.meniscus());
    }
    if let Some(c) = &f.capillary {
        errors.positive("capillary.surface_tension", c.surface_tension);
        errors.positive("capillary.capillary_length", c.capillary_length);
        errors.finite("capillary.height", c.height);
        if !f.particles.iter().any(|s| s.meniscus() != 0.0) {
            errors.add("capillary", "no particle source has a meniscus: nothing floats");
        }
    } else if let Some(k) = f.particles.iter().position(|s| s.meniscus() != 0.0) {
        errors.add(
            &format!("particles.{k}.meniscus"),
            "floating beads need a [capillary] section (surface_tension, capillary_length)",
        );
    }
    let magnetic = f.particles.iter().any(|s| {
        let (m, chi, list) = s.magnetic();
        m != [0.0; 3] || chi != 0.0 || list.is_some_and(|l| l.iter().any(|m| *m != [0.0; 3]))
    });
    for (k, w) in f.fields.magnetic_wave.iter().enumerate() {
        errors.vec(&format!("fields.magnetic_wave.{k}.amplitude"), w.amplitude);
        errors.non_negative(&format!("fields.magnetic_wave.{k}.frequency"), w.frequency);
        errors.finite(&format!("fields.magnetic_wave.{k}.phase"), w.phase);
    }
    errors.non_negative("fields.dipole_cutoff", f.fields.dipole_cutoff);
    if !magnetic && !f.fields.magnetic_wave.is_empty() {
        errors.add(
            "fields.magnetic_wave",
            "acts on magnetic dipoles only, and no particle has a moment or a susceptibility",
        );
    }
    for (k, s) in f.springs.iter().enumerate() {
        let at = |key: &str| format!("spring.{k}.{key}");
        if s.particles[0] == s.particles[1] {
            errors.add(&at("particles"), format!("{:?} joins a particle to itself", s.particles));
        }
        errors.non_negative(&at("stiffness"), s.stiffness);
        errors.non_negative(&at("damping"), s.damping);
        errors.optional(&at("rest_length"), s.rest_length, Errors::non_negative);
        errors.finite(&at("amplitude"), s.amplitude);
        errors.non_negative(&at("frequency"), s.frequency);
        errors.finite(&at("phase"), s.phase);
    }
    if let Some(fl) = &f.fluid {
        errors.optional("fluid.lubrication_cutoff", fl.lubrication_cutoff, Errors::positive);
        errors.optional("fluid.lubrication_min_gap", fl.lubrication_min_gap, Errors::positive);
        let walls = !f.walls.is_empty()
            || f.box_walls.is_some()
            || f.particles.iter().any(|p| matches!(p, ParticleSection::Csv { walls_from_box: true, .. }));
        if fl.lubrication_cutoff.is_some() && (!walls || f.materials.is_empty()) {
            errors.add(
                "fluid.lubrication_cutoff",
                "the film acts between particles and walls: it needs walls ([[wall]] or [box]) and a [[material]]",
            );
        }
        if fl.lubrication_min_gap.is_some() && fl.lubrication_cutoff.is_none() {
            errors.add("fluid.lubrication_min_gap", "needs lubrication_cutoff (the film is off without it)");
        }
        if let (Some(c), Some(m)) = (fl.lubrication_cutoff, fl.lubrication_min_gap)
            && m >= c
        {
            errors.add("fluid.lubrication_min_gap", format!("{m} is not below lubrication_cutoff {c}"));
        }
    }
    if f.fluid.as_ref().is_some_and(|fl| fl.hydrodynamic_interactions) {
        for (k, src) in f.particles.iter().enumerate() {
            if let ParticleSection::List { radius, radii, .. } = src
                && (radius.is_some_and(|r| r <= 0.0) || radii.iter().flatten().any(|&r| r <= 0.0))
            {
                errors.add(&format!("particles.{k}"), "hydrodynamic interactions need particles of radius > 0");
            }
        }
    }
    check_memory(f, total, errors);
}

/// Memory a point of a `[[coarse_grain]]` grid needs while its fields are computed and written, in
/// bytes (measured: 170 MB for a grid of 10⁶ points), rounded up.
pub const BYTES_PER_GRID_POINT: u64 = 200;

/// Refuses a scenario whose particles (the `total` placed at the start and what the insertions can add
/// by `t_end`) or coarse-grained grids need more memory than the machine has, before anything is
/// allocated.
fn check_memory(f: &ScenarioFile, total: usize, errors: &mut Errors<'_>) {
    let sim = &f.simulation;
    let mut inserted = 0.0f64;
    for (k, sec) in f.inserts.iter().enumerate() {
        let density =
            f.materials.iter().find(|m| Some(&m.name) == sec.material.as_ref()).and_then(|m| m.density).unwrap_or(1.0);
        if let Ok(ins) = crate::insert::build(sec, k, 0, density, sim.dt) {
            inserted += ins.most_inserted(sim.t_end, sim.dt);
        }
    }
    // Outlets take particles away: then the domain's capacity bounds what is present at once.
    let outlets = !f.outlets.is_empty() || f.domain.as_ref().is_some_and(|d| !d.open.is_empty());
    if outlets && inserted > 0.0 {
        let domain = f.domain.as_ref().map(|d| (d.min, d.max)).or(sim.domain_min.zip(sim.domain_max));
        let r_min = f.inserts.iter().filter_map(|s| s.radius.or(s.radius_min)).fold(f64::INFINITY, f64::min);
        if let Some((lo, hi)) = domain {
            let volume: f64 = (0..3).map(|a| (hi[a] - lo[a]).max(0.0)).product();
            inserted = inserted.min((0.74 * volume / (4.0 / 3.0 * std::f64::consts::PI * r_min.powi(3))).floor());
        }
    }
    let particles = total as f64 + inserted;
    let from_inserts =
        if inserted > 0.0 { format!("; {inserted:.0} of them from [[insert]] by t_end") } else { String::new() };
    if particles > MAX_PARTICLES as f64 {
        let at = if inserted > 0.0 { "insert" } else { "particles" };
        let why =
            if inserted > 0.0 { format!(" ({inserted:.0} of them from [[insert]] by t_end)") } else { String::new() };
        errors.add(at, format!("{particles:.0} particles requested{why}: at most {MAX_PARTICLES} are allowed"));
        return;
    }
    let points: f64 = f.coarse_grains.iter().map(|c| c.points.iter().map(|&n| n as f64).product::<f64>()).sum();
    let Some(free) = available_memory() else { return };
    let need = particles * BYTES_PER_PARTICLE as f64 + points * BYTES_PER_GRID_POINT as f64;
    if need > free as f64 {
        let grids = if points > 0.0 {
            format!("; and {points:.0} coarse-grained grid points, {BYTES_PER_GRID_POINT} bytes each")
        } else {
            String::new()
        };
        let at = if points * BYTES_PER_GRID_POINT as f64 > particles * BYTES_PER_PARTICLE as f64 {
            "coarse_grain"
        } else if inserted > total as f64 {
            "insert"
        } else {
            "particles"
        };
        errors.add(
            at,
            format!(
                "{particles:.0} particles need about {:.1} GB ({BYTES_PER_PARTICLE} bytes each{from_inserts}{grids}), \
                 more than the {:.1} GB this machine has available (SABLE_MEMORY_LIMIT overrides the figure)",
                need / 1e9,
                free as f64 / 1e9
            ),
        );
    }
}

/// Whether `name` may name an output file: 1 to 64 letters, digits, `-` or `_`.
fn file_name_part(name: &str) -> bool {
    !name.is_empty() && name.len() <= 64 && name.chars().all(|c| c.is_ascii_alphanumeric() || c == '-' || c == '_')
}
