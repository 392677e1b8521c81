//! PNG plots with plotters: an exercise's schemes against the exact solution, and convergence studies.

use std::path::Path;
use std::sync::Once;

use plotters::prelude::*;

use sable::Scheme;
use sable::convergence::Study;
use sable::exercise::Trajectory;

use crate::CliError;
use crate::output;

/// Smallest error drawn on a log axis (exact schemes sit at round-off).
const ERROR_FLOOR: f64 = 1e-17;

pub fn register_font() {
    static ONCE: Once = Once::new();
    ONCE.call_once(|| {
        // The embedded DejaVu font: plots render the same on every machine, with no system font lookup.
        let _ = plotters::style::register_font("sans-serif", FontStyle::Normal, dejavu::sans::regular());
    });
}

/// Line width: leapfrog-kdk is drawn wider, so that it stays visible where leapfrog-dkd coincides with it.
fn width(scheme: Scheme) -> u32 {
    if scheme == Scheme::LeapfrogKdk { 6 } else { 2 }
}

fn color(scheme: Scheme) -> RGBColor {
    match scheme {
        Scheme::Euler => RGBColor(214, 39, 40),
        Scheme::Trapezoid => RGBColor(255, 127, 14),
        Scheme::LeapfrogKdk => RGBColor(44, 160, 44),
        Scheme::LeapfrogDkd => RGBColor(31, 119, 180),
        Scheme::Yoshida4 => RGBColor(148, 103, 189),
    }
}

fn plot_err(path: &Path, e: impl std::fmt::Display) -> CliError {
    CliError::Output(format!("cannot draw {}: {e}", path.display()))
}

/// Range of finite values, padded; a unit range around a constant.
fn range(values: impl Iterator<Item = f64>) -> (f64, f64) {
    let (lo, hi) =
        values.filter(|v| v.is_finite()).fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), v| (a.min(v), b.max(v)));
    if !lo.is_finite() {
        return (0.0, 1.0);
    }
    let pad = if hi > lo { 0.05 * (hi - lo) } else { 0.5 * lo.abs().max(1e-30) };
    (lo - pad, hi + pad)
}

fn log_range(values: impl Iterator<Item = f64>) -> (f64, f64) {
    let (lo, hi) = values
        .filter(|v| v.is_finite() && *v > 0.0)
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), v| (a.min(v), b.max(v)));
    if !lo.is_finite() {
        (ERROR_FLOOR, 1.0)
    } else if hi > lo {
        (lo / 1.5, hi * 1.5)
    } else {
        (lo / 10.0, hi * 10.0)
    }
}

/// Draws the comparison plot of an exercise: path of each scheme with the exact one (top) and the error
/// against time on a log scale (bottom).
pub fn exercise(path: &Path, name: &str, runs: &[(Scheme, &Trajectory)]) -> Result<(), CliError> {
    register_font();
    let Some((_, first)) = runs.first() else { return Ok(()) };
    let pc = first.plot;
    let mut pixels = vec![0u8; 1000 * 1100 * 3];
    {
        let root = BitMapBackend::with_buffer(&mut pixels, (1000, 1100)).into_drawing_area();
        root.fill(&WHITE).map_err(|e| plot_err(path, e))?;
        let (top, bottom) = root.split_vertically(600);
        let (top, legend_area) = top.split_horizontally(800);
        let mut entries = vec![("exact".to_string(), BLACK)];
        let xs = runs.iter().flat_map(|(_, t)| t.rows().flat_map(move |r| [r[pc.path.0], r[pc.exact_path.0]]));
        let ys = runs.iter().flat_map(|(_, t)| t.rows().flat_map(move |r| [r[pc.path.1], r[pc.exact_path.1]]));
        let (x0, x1) = range(xs);
        let (y0, y1) = range(ys);
        let mut chart = ChartBuilder::on(&top)
            .caption(format!("{name}: schemes against the exact solution"), ("sans-serif", 26))
            .margin(15)
            .x_label_area_size(45)
            .y_label_area_size(90)
            .build_cartesian_2d(x0..x1, y0..y1)
            .map_err(|e| plot_err(path, e))?;
        chart
            .configure_mesh()
            .x_desc(words(first.columns[pc.path.0]))
            .y_desc(words(first.columns[pc.path.1]))
            .x_label_formatter(&|v| tick(*v, x1 - x0))
            .y_label_formatter(&|v| tick(*v, y1 - y0))
            .label_style(("sans-serif", 16))
            .draw()
            .map_err(|e| plot_err(path, e))?;
        let exact: Vec<(f64, f64)> = first.rows().map(|r| (r[pc.exact_path.0], r[pc.exact_path.1])).collect();
        chart.draw_series(LineSeries::new(exact, BLACK.stroke_width(5))).map_err(|e| plot_err(path, e))?;
        for (scheme, t) in runs {
            let c = color(*scheme);
            let pts: Vec<(f64, f64)> = t
                .rows()
                .map(|r| (r[pc.path.0], r[pc.path.1]))
                .filter(|(a, b)| a.is_finite() && b.is_finite())
                .collect();
            chart.draw_series(LineSeries::new(pts, c.stroke_width(width(*scheme)))).map_err(|e| plot_err(path, e))?;
            entries.push((scheme.id().to_string(), c));
        }
        side_legend(&legend_area, &entries).map_err(|e| plot_err(path, e))?;

        let (t_scale, t_unit) = time_unit(runs.iter().flat_map(|(_, t)| t.rows().map(|r| r[0])).fold(0.0, f64::max));
        let (t0, t1) = range(runs.iter().flat_map(|(_, t)| t.rows().map(|r| r[0] * t_scale)));
        let errs = || runs.iter().flat_map(|(_, t)| t.rows().map(move |r| r[pc.error].abs().max(ERROR_FLOOR)));
        let (e0, e1) = log_range(errs());
        let mut chart = ChartBuilder::on(&bottom)
            .caption("error against time", ("sans-serif", 22))
            .margin(15)
            .x_label_area_size(45)
            .y_label_area_size(90)
            .build_cartesian_2d(t0..t1, (e0..e1).log_scale())
            .map_err(|e| plot_err(path, e))?;
        chart
            .configure_mesh()
            .x_desc(format!("time ({t_unit})"))
            .x_label_formatter(&|v| tick(*v, t1 - t0))
            .y_desc(format!("|{}|", words(first.columns[pc.error])))
            .y_label_formatter(&|v| format!("{v:.0e}"))
            .label_style(("sans-serif", 16))
            .draw()
            .map_err(|e| plot_err(path, e))?;
        for (scheme, t) in runs {
            let pts: Vec<(f64, f64)> = t
                .rows()
                .map(|r| (r[0] * t_scale, r[pc.error].abs().max(ERROR_FLOOR)))
                .filter(|(_, e)| e.is_finite())
                .collect();
            chart
                .draw_series(LineSeries::new(pts, color(*scheme).stroke_width(width(*scheme))))
                .map_err(|e| plot_err(path, e))?;
        }
        root.present().map_err(|e| plot_err(path, e))?;
    }
    output::write_png(path, pixels, 1000, 1100)
}

/// Draws the log-log plot of error against dt of a convergence study, one line per scheme.
pub fn convergence(path: &Path, study: &Study) -> Result<(), CliError> {
    register_font();
    let mut pixels = vec![0u8; 900 * 700 * 3];
    {
        let root = BitMapBackend::with_buffer(&mut pixels, (900, 700)).into_drawing_area();
        root.fill(&WHITE).map_err(|e| plot_err(path, e))?;
        let (d0, d1) = log_range(study.results.iter().flat_map(|r| r.dts.iter().copied()));
        let (e0, e1) = log_range(study.results.iter().flat_map(|r| r.errors.iter().map(|e| e.max(ERROR_FLOOR))));
        let mut chart = ChartBuilder::on(&root)
            .caption(format!("convergence: {} (T = {} s)", study.problem, study.t_end), ("sans-serif", 26))
            .margin(15)
            .x_label_area_size(50)
            .y_label_area_size(90)
            .build_cartesian_2d((d0..d1).log_scale(), (e0..e1).log_scale())
            .map_err(|e| plot_err(path, e))?;
        chart
            .configure_mesh()
            .x_desc("dt (s)")
            .x_labels(6)
            .y_desc(study.error)
            .x_label_formatter(&|v| format!("{v:.1e}"))
            .y_label_formatter(&|v| format!("{v:.0e}"))
            .label_style(("sans-serif", 16))
            .draw()
            .map_err(|e| plot_err(path, e))?;
        for r in &study.results {
            let c = color(r.scheme);
            let pts: Vec<(f64, f64)> = r
                .dts
                .iter()
                .zip(&r.errors)
                .map(|(d, e)| (*d, e.max(ERROR_FLOOR)))
                .filter(|(_, e)| e.is_finite())
                .collect();
            let label = match (r.exact, r.observed_order) {
                (true, _) => format!("{} (exact)", r.scheme),
                (false, Some(o)) => format!("{} (order {o:.2})", r.scheme),
                (false, None) => r.scheme.to_string(),
            };
            chart
                .draw_series(LineSeries::new(pts.clone(), c.stroke_width(width(r.scheme))))
                .map_err(|e| plot_err(path, e))?
                .label(label)
                .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], c.stroke_width(2)));
            chart.draw_series(pts.into_iter().map(|p| Circle::new(p, 4, c.filled()))).map_err(|e| plot_err(path, e))?;
        }
        chart
            .configure_series_labels()
            .position(SeriesLabelPosition::LowerRight)
            .background_style(WHITE.mix(0.8))
            .border_style(BLACK)
            .label_font(("sans-serif", 16))
            .draw()
            .map_err(|e| plot_err(path, e))?;
        root.present().map_err(|e| plot_err(path, e))?;
    }
    output::write_png(path, pixels, 900, 700)
}

/// A column name in words with its unit, for axis labels and legends (`kinetic_translational_J` →
/// "kinetic energy, translational (J)"; `x_m` → "x (m)").
pub fn words(column: &str) -> String {
    match column {
        "time_s" | "t_s" => "time (s)".into(),
        "kinetic_translational_J" => "kinetic energy, translational (J)".into(),
        "kinetic_rotational_J" => "kinetic energy, rotational (J)".into(),
        "potential_J" => "potential energy of the fields (J)".into(),
        "elastic_J" => "elastic energy in the contacts (J)".into(),
        "dissipated_J" => "energy dissipated (J)".into(),
        "contacts" => "contacts".into(),
        "max_overlap_ratio" => "largest overlap / radius".into(),
        _ => match (column.strip_suffix("_m_s"), column.rsplit_once('_')) {
            (Some(name), _) => format!("{} (m/s)", name.replace('_', " ")),
            (None, Some((name, unit)))
                if matches!(unit, "m" | "s" | "J" | "N" | "Pa" | "kg" | "rad" | "T" | "V" | "C") =>
            {
                format!("{} ({unit})", name.replace('_', " "))
            }
            _ => column.replace('_', " "),
        },
    }
}

/// A tick label: "0" for what is zero at the axis' scale (no "-5.00e-31" beside 1e-3), plain digits for
/// ordinary magnitudes, else three significant digits with an exponent.
pub fn tick(v: f64, span: f64) -> String {
    let a = v.abs();
    if a <= 1e-9 * span || a == 0.0 {
        "0".into()
    } else if (1e-3..1e4).contains(&a) {
        let s = format!("{v:.5}");
        s.trim_end_matches('0').trim_end_matches('.').to_string()
    } else {
        format!("{v:.2e}")
    }
}

/// The unit in which times up to `t_max` (s) read best, as (factor, name): nanoseconds for `exercise
/// thomson`, seconds for a pour.
fn time_unit(t_max: f64) -> (f64, &'static str) {
    match t_max.abs() {
        t if t < 1e-6 => (1e9, "ns"),
        t if t < 1e-3 => (1e6, "µs"),
        t if t < 1.0 => (1e3, "ms"),
        _ => (1.0, "s"),
    }
}

/// The colours of a panel's curves, in order.
const PALETTE: [RGBColor; 5] = [
    RGBColor(31, 119, 180),
    RGBColor(255, 127, 14),
    RGBColor(44, 160, 44),
    RGBColor(214, 39, 40),
    RGBColor(148, 103, 189),
];

/// Draws a legend in its own area (right of the curves, so that it never covers them): a line of each
/// colour and its label.
fn side_legend<DB: DrawingBackend>(
    area: &DrawingArea<DB, plotters::coord::Shift>,
    entries: &[(String, RGBColor)],
) -> Result<(), DrawingAreaErrorKind<DB::ErrorType>> {
    for (k, (label, color)) in entries.iter().enumerate() {
        let y = 30 + 24 * k as i32;
        area.draw(&PathElement::new(vec![(5, y), (30, y)], color.stroke_width(3)))?;
        area.draw(&Text::new(label.clone(), (36, y - 8), ("sans-serif", 14)))?;
    }
    Ok(())
}

/// Draws the time series of a run, one panel per kind of quantity, each labelled in words with its unit
/// and its legend beside it: the kinetic energies (on a log scale when they fall over more than two
/// decades), the potential, elastic and dissipated energies, and, when there were contacts, the number of
/// contacts and the largest overlap ratio.
pub fn series(path: &Path, name: &str, columns: &[&str; 8], rows: &[[f64; 8]]) -> Result<(), CliError> {
    register_font();
    // A quantity that stays zero (no contacts, no spin) gets no curve, and a panel without curves is left out.
    let nonzero = |c: usize| rows.iter().any(|r| r[c] != 0.0);
    let groups: Vec<(&str, Vec<usize>)> = [
        ("kinetic energy (J)", vec![1, 2]),
        ("energy (J)", vec![3, 6, 7]),
        ("contacts", vec![4]),
        ("largest overlap / radius", vec![5]),
    ]
    .into_iter()
    .map(|(label, cols)| (label, cols.into_iter().filter(|&c| nonzero(c)).collect::<Vec<_>>()))
    .filter(|(_, cols)| !cols.is_empty())
    .collect();
    if groups.is_empty() {
        return Ok(());
    }
    let (w, h) = (1100u32, 40 + 260 * groups.len() as u32);
    let mut pixels = vec![0u8; (w * h * 3) as usize];
    {
        let root = BitMapBackend::with_buffer(&mut pixels, (w, h)).into_drawing_area();
        root.fill(&WHITE).map_err(|e| plot_err(path, e))?;
        let (title, body) = root.split_vertically(40);
        title.titled(&format!("{name}: time series"), ("sans-serif", 24)).map_err(|e| plot_err(path, e))?;
        let panels = body.split_evenly((groups.len(), 1));
        let (t_scale, t_unit) = time_unit(rows.iter().map(|r| r[0]).fold(0.0, f64::max));
        let (t0, t1) = range(rows.iter().map(|r| r[0] * t_scale));
        let colors = PALETTE;
        for (panel, (label, cols)) in panels.iter().zip(&groups) {
            let cols = cols.as_slice();
            let (plot_area, legend_area) = panel.split_horizontally(w - 300);
            let values = || rows.iter().flat_map(|r| cols.iter().map(move |&c| r[c]));
            let positive: Vec<f64> = values().filter(|v| *v > 0.0).collect();
            let (lo, hi) = positive.iter().fold((f64::INFINITY, 0.0f64), |(a, b), &v| (a.min(v), b.max(v)));
            // Kinetic energies that decay over decades read on a log scale (one that grows, a free fall's,
            // reads on a linear one).
            let last = cols.iter().filter_map(|&c| rows.last().map(|r| r[c])).fold(0.0, f64::max);
            let log = label.starts_with("kinetic") && !positive.is_empty() && hi > 100.0 * last.max(lo);
            let t_desc = format!("time ({t_unit})");
            let mut entries = Vec::new();
            if log {
                let (y0, y1) = log_range(positive.iter().copied().map(|v| v.max(hi * 1e-12)));
                let mut chart = ChartBuilder::on(&plot_area)
                    .margin(10)
                    .x_label_area_size(35)
                    .y_label_area_size(90)
                    .build_cartesian_2d(t0..t1, (y0..y1).log_scale())
                    .map_err(|e| plot_err(path, e))?;
                chart
                    .configure_mesh()
                    .x_desc(t_desc.as_str())
                    .y_desc(format!("{label}, log scale"))
                    .x_label_formatter(&|v| tick(*v, t1 - t0))
                    .y_label_formatter(&|v| format!("{v:.0e}"))
                    .label_style(("sans-serif", 14))
                    .draw()
                    .map_err(|e| plot_err(path, e))?;
                for (n, &c) in cols.iter().enumerate() {
                    let color = colors[n % colors.len()];
                    let pts = rows.iter().filter(|r| r[c] > 0.0).map(|r| (r[0] * t_scale, r[c].max(y0)));
                    chart.draw_series(LineSeries::new(pts, color.stroke_width(2))).map_err(|e| plot_err(path, e))?;
                    entries.push((words(columns[c]), color));
                }
            } else {
                let (y0, y1) = range(values());
                let span = (y1 - y0).abs().max(y0.abs()).max(y1.abs());
                let mut chart = ChartBuilder::on(&plot_area)
                    .margin(10)
                    .x_label_area_size(35)
                    .y_label_area_size(90)
                    .build_cartesian_2d(t0..t1, y0..y1)
                    .map_err(|e| plot_err(path, e))?;
                chart
                    .configure_mesh()
                    .x_desc(t_desc.as_str())
                    .y_desc(*label)
                    .x_label_formatter(&|v| tick(*v, t1 - t0))
                    .y_label_formatter(&|v| tick(*v, span))
                    .label_style(("sans-serif", 14))
                    .draw()
                    .map_err(|e| plot_err(path, e))?;
                for (n, &c) in cols.iter().enumerate() {
                    let color = colors[n % colors.len()];
                    let pts = rows.iter().map(|r| (r[0] * t_scale, r[c]));
                    chart.draw_series(LineSeries::new(pts, color.stroke_width(2))).map_err(|e| plot_err(path, e))?;
                    entries.push((words(columns[c]), color));
                }
            }
            side_legend(&legend_area, &entries).map_err(|e| plot_err(path, e))?;
        }
        root.present().map_err(|e| plot_err(path, e))?;
    }
    output::write_png(path, pixels, w, h)
}

/// The force on each wall against time (`walls.csv`): the magnitude of the force of each wall, by name, in
/// one panel (N). `rows` are `walls.csv`'s rows: the time, then six columns per wall of `names`.
pub fn walls(path: &Path, name: &str, names: &[String], rows: &[Vec<f64>]) -> Result<(), CliError> {
    register_font();
    let magnitude = |r: &[f64], w: usize| {
        let f = &r[1 + 6 * w..4 + 6 * w];
        (f[0] * f[0] + f[1] * f[1] + f[2] * f[2]).sqrt()
    };
    let rows: Vec<&Vec<f64>> = rows.iter().filter(|r| r.len() == 1 + 6 * names.len()).collect();
    let mut pixels = vec![0u8; 1000 * 500 * 3];
    {
        let root = BitMapBackend::with_buffer(&mut pixels, (1000, 500)).into_drawing_area();
        root.fill(&WHITE).map_err(|e| plot_err(path, e))?;
        let (t0, t1) = range(rows.iter().map(|r| r[0]));
        let (y0, y1) = range(rows.iter().flat_map(|r| (0..names.len()).map(move |w| magnitude(r, w))));
        let mut chart = ChartBuilder::on(&root)
            .caption(format!("{name}: force on each wall"), ("sans-serif", 24))
            .margin(12)
            .x_label_area_size(35)
            .y_label_area_size(90)
            .build_cartesian_2d(t0..t1, y0.max(0.0)..y1)
            .map_err(|e| plot_err(path, e))?;
        chart
            .configure_mesh()
            .x_desc("time (s)")
            .y_desc("force on the wall, magnitude (N)")
            .y_label_formatter(&|v| format!("{v:.2e}"))
            .label_style(("sans-serif", 15))
            .draw()
            .map_err(|e| plot_err(path, e))?;
        for (w, wall) in names.iter().enumerate() {
            let color = Palette99::pick(w).to_rgba();
            chart
                .draw_series(LineSeries::new(rows.iter().map(|r| (r[0], magnitude(r, w))), color.stroke_width(2)))
                .map_err(|e| plot_err(path, e))?
                .label(wall.as_str())
                .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], color.stroke_width(2)));
        }
        chart
            .configure_series_labels()
            .background_style(WHITE.mix(0.8))
            .border_style(BLACK)
            .label_font(("sans-serif", 14))
            .draw()
            .map_err(|e| plot_err(path, e))?;
        root.present().map_err(|e| plot_err(path, e))?;
    }
    output::write_png(path, pixels, 1000, 500)
}

/// Log-log plot of the time per step (s) against the number of particles, with a line of slope 1
/// (linear scaling) through the smallest case.
pub fn scaling(path: &Path, points: &[(f64, f64)]) -> Result<(), CliError> {
    register_font();
    let mut pixels = vec![0u8; 900 * 700 * 3];
    {
        let root = BitMapBackend::with_buffer(&mut pixels, (900, 700)).into_drawing_area();
        root.fill(&WHITE).map_err(|e| plot_err(path, e))?;
        let (n0, n1) = log_range(points.iter().map(|p| p.0));
        let (t0, t1) = log_range(points.iter().map(|p| p.1));
        let mut chart = ChartBuilder::on(&root)
            .caption("sable bench, dense packings: time per step", ("sans-serif", 26))
            .margin(15)
            .x_label_area_size(50)
            .y_label_area_size(90)
            .build_cartesian_2d((n0..n1).log_scale(), (t0..t1).log_scale())
            .map_err(|e| plot_err(path, e))?;
        chart
            .configure_mesh()
            .x_desc("particles N")
            .y_desc("seconds per step")
            .x_label_formatter(&|v| format!("{v:.0e}"))
            .y_label_formatter(&|v| format!("{v:.0e}"))
            .label_style(("sans-serif", 16))
            .draw()
            .map_err(|e| plot_err(path, e))?;
        let blue = RGBColor(31, 119, 180);
        chart
            .draw_series(LineSeries::new(points.iter().copied(), blue.stroke_width(2)))
            .map_err(|e| plot_err(path, e))?
            .label("measured")
            .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], blue.stroke_width(2)));
        chart.draw_series(points.iter().map(|p| Circle::new(*p, 5, blue.filled()))).map_err(|e| plot_err(path, e))?;
        if let Some(&(n, t)) = points.first() {
            let line: Vec<(f64, f64)> = [n0, n1].iter().map(|&x| (x, t * x / n)).collect();
            chart
                .draw_series(LineSeries::new(line, BLACK.stroke_width(1)))
                .map_err(|e| plot_err(path, e))?
                .label("linear in N")
                .legend(|(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], BLACK.stroke_width(1)));
        }
        chart
            .configure_series_labels()
            .position(SeriesLabelPosition::UpperLeft)
            .background_style(WHITE.mix(0.8))
            .border_style(BLACK)
            .label_font(("sans-serif", 16))
            .draw()
            .map_err(|e| plot_err(path, e))?;
        root.present().map_err(|e| plot_err(path, e))?;
    }
    output::write_png(path, pixels, 900, 700)
}

/// One line of a [`sweep`] plot: a scheme's measured points.
pub struct SweepLine {
    /// The scheme whose colour and name the line takes.
    pub scheme: Scheme,
    /// The points (x, y).
    pub points: Vec<(f64, f64)>,
}

/// Draws a quantity against a swept parameter: one line with markers per scheme, and a reference curve
/// in black (dashed-looking thin line with hollow markers) when given.
pub fn sweep(
    path: &Path,
    title: &str,
    (x_desc, y_desc): (&str, &str),
    lines: &[SweepLine],
    reference: Option<(&str, &[(f64, f64)])>,
    legend: SeriesLabelPosition,
) -> Result<(), CliError> {
    register_font();
    let mut pixels = vec![0u8; 1000 * 700 * 3];
    {
        let root = BitMapBackend::with_buffer(&mut pixels, (1000, 700)).into_drawing_area();
        root.fill(&WHITE).map_err(|e| plot_err(path, e))?;
        let refs = reference.map(|(_, r)| r).unwrap_or(&[]);
        let all = || lines.iter().flat_map(|l| l.points.iter()).chain(refs.iter());
        let (x0, x1) = range(all().map(|p| p.0));
        let (y0, y1) = range(all().map(|p| p.1).chain([0.0]));
        let mut chart = ChartBuilder::on(&root)
            .caption(title, ("sans-serif", 24))
            .margin(15)
            .x_label_area_size(50)
            .y_label_area_size(100)
            .build_cartesian_2d(x0..x1, y0..y1)
            .map_err(|e| plot_err(path, e))?;
        chart
            .configure_mesh()
            .x_desc(x_desc)
            .y_desc(y_desc)
            .y_label_formatter(&|v| format!("{v:.2e}"))
            .label_style(("sans-serif", 16))
            .draw()
            .map_err(|e| plot_err(path, e))?;
        if let Some((label, pts)) = reference {
            let pts: Vec<(f64, f64)> = pts.iter().copied().filter(|(a, b)| a.is_finite() && b.is_finite()).collect();
            chart
                .draw_series(LineSeries::new(pts.clone(), BLACK.stroke_width(1)))
                .map_err(|e| plot_err(path, e))?
                .label(label)
                .legend(|(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], BLACK.stroke_width(1)));
            chart
                .draw_series(pts.into_iter().map(|p| Circle::new(p, 5, BLACK.stroke_width(1))))
                .map_err(|e| plot_err(path, e))?;
        }
        for l in lines {
            let c = color(l.scheme);
            let pts: Vec<(f64, f64)> =
                l.points.iter().copied().filter(|(a, b)| a.is_finite() && b.is_finite()).collect();
            chart
                .draw_series(LineSeries::new(pts.clone(), c.stroke_width(width(l.scheme))))
                .map_err(|e| plot_err(path, e))?
                .label(l.scheme.id())
                .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], c.stroke_width(2)));
            chart.draw_series(pts.into_iter().map(|p| Circle::new(p, 4, c.filled()))).map_err(|e| plot_err(path, e))?;
        }
        chart
            .configure_series_labels()
            .position(legend)
            .background_style(WHITE.mix(0.8))
            .border_style(BLACK)
            .label_font(("sans-serif", 16))
            .draw()
            .map_err(|e| plot_err(path, e))?;
        root.present().map_err(|e| plot_err(path, e))?;
    }
    output::write_png(path, pixels, 1000, 700)
}

/// A log-log plot of named lines (x, y > 0), with markers: e.g. an error against the resolution.
pub fn loglog(
    path: &Path,
    title: &str,
    (x_desc, y_desc): (&str, &str),
    lines: &[(String, Vec<(f64, f64)>)],
) -> Result<(), CliError> {
    register_font();
    let mut pixels = vec![0u8; 900 * 700 * 3];
    {
        let root = BitMapBackend::with_buffer(&mut pixels, (900, 700)).into_drawing_area();
        root.fill(&WHITE).map_err(|e| plot_err(path, e))?;
        let (x0, x1) = log_range(lines.iter().flat_map(|l| l.1.iter().map(|p| p.0)));
        let (y0, y1) = log_range(lines.iter().flat_map(|l| l.1.iter().map(|p| p.1)));
        let mut chart = ChartBuilder::on(&root)
            .caption(title, ("sans-serif", 24))
            .margin(15)
            .x_label_area_size(50)
            .y_label_area_size(90)
            .build_cartesian_2d((x0..x1).log_scale(), (y0..y1).log_scale())
            .map_err(|e| plot_err(path, e))?;
        chart
            .configure_mesh()
            .x_desc(x_desc)
            .y_desc(y_desc)
            .x_label_formatter(&|v| format!("{v:.0}"))
            .y_label_formatter(&|v| format!("{v:.0e}"))
            .label_style(("sans-serif", 16))
            .draw()
            .map_err(|e| plot_err(path, e))?;
        let colors = [RGBColor(214, 39, 40), RGBColor(31, 119, 180), RGBColor(44, 160, 44), RGBColor(148, 103, 189)];
        for (k, (label, pts)) in lines.iter().enumerate() {
            let c = colors[k % colors.len()];
            let pts: Vec<(f64, f64)> = pts.iter().copied().filter(|(a, b)| *a > 0.0 && *b > 0.0).collect();
            chart
                .draw_series(LineSeries::new(pts.clone(), c.stroke_width(2)))
                .map_err(|e| plot_err(path, e))?
                .label(label.as_str())
                .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], c.stroke_width(2)));
            chart.draw_series(pts.into_iter().map(|p| Circle::new(p, 4, c.filled()))).map_err(|e| plot_err(path, e))?;
        }
        chart
            .configure_series_labels()
            .position(SeriesLabelPosition::UpperRight)
            .background_style(WHITE.mix(0.8))
            .border_style(BLACK)
            .label_font(("sans-serif", 16))
            .draw()
            .map_err(|e| plot_err(path, e))?;
        root.present().map_err(|e| plot_err(path, e))?;
    }
    output::write_png(path, pixels, 900, 700)
}

/// A `[[measure]]`'s time series (`measure_<name>.csv`): the stress (σ_zz, the pressure and the deviatoric
/// stress, Pa), the packing fraction and the coordination number of the region against time, one panel
/// each. `rows` are the file's rows (the columns of `simulate::MEASURE_COLUMNS`).
pub fn measure(path: &Path, scenario: &str, name: &str, rows: &[Vec<f64>]) -> Result<(), CliError> {
    register_font();
    let rows: Vec<&Vec<f64>> = rows.iter().filter(|r| r.len() >= 16).collect();
    let (w, h) = (1000u32, 900u32);
    let mut pixels = vec![0u8; (w * h * 3) as usize];
    {
        let root = BitMapBackend::with_buffer(&mut pixels, (w, h)).into_drawing_area();
        root.fill(&WHITE).map_err(|e| plot_err(path, e))?;
        let (title, body) = root.split_vertically(40);
        title.titled(&format!("{scenario}: measure '{name}'"), ("sans-serif", 24)).map_err(|e| plot_err(path, e))?;
        let panels = body.split_evenly((3, 1));
        let (t0, t1) = range(rows.iter().map(|r| r[0]));
        let curves: [(&str, &[(usize, &str)]); 3] = [
            ("stress (Pa)", &[(10, "vertical stress σ_zz"), (14, "pressure p"), (15, "deviatoric stress q")]),
            ("packing fraction", &[(2, "packing fraction")]),
            ("contacts per particle", &[(3, "coordination number")]),
        ];
        for (panel, (label, series)) in panels.iter().zip(curves) {
            let (plot_area, legend_area) = panel.split_horizontally(w - 230);
            let (y0, y1) = range(rows.iter().flat_map(|r| series.iter().map(move |(c, _)| r[*c])));
            let mut chart = ChartBuilder::on(&plot_area)
                .margin(10)
                .x_label_area_size(35)
                .y_label_area_size(90)
                .build_cartesian_2d(t0..t1, y0..y1)
                .map_err(|e| plot_err(path, e))?;
            chart
                .configure_mesh()
                .x_desc("time (s)")
                .y_desc(label)
                .y_label_formatter(&|v| tick(*v, y1 - y0))
                .label_style(("sans-serif", 14))
                .draw()
                .map_err(|e| plot_err(path, e))?;
            let mut entries = Vec::new();
            for ((c, what), color) in series.iter().zip(PALETTE) {
                chart
                    .draw_series(LineSeries::new(rows.iter().map(|r| (r[0], r[*c])), color.stroke_width(2)))
                    .map_err(|e| plot_err(path, e))?;
                entries.push((what.to_string(), color));
            }
            side_legend(&legend_area, &entries).map_err(|e| plot_err(path, e))?;
        }
        root.present().map_err(|e| plot_err(path, e))?;
    }
    output::write_png(path, pixels, w, h)
}

/// A panel's axis label and its curves (each a legend label and its values).
type Panel<'a> = (&'a str, Vec<(&'a str, Vec<f64>)>);

/// The last profile of a `[[coarse_grain]]` along `axis` (its coordinate upwards): solid fraction, normal
/// stresses and velocity, three panels side by side.
pub fn profile(
    path: &Path,
    scenario: &str,
    name: &str,
    axis: usize,
    f: &sable::coarse::Fields,
    time: f64,
) -> Result<(), CliError> {
    register_font();
    let n = f.grid.len();
    let at: Vec<f64> = (0..n).map(|k| f.grid.point(k)[axis]).collect();
    let stress: Vec<glam::DMat3> = (0..n).map(|k| f.stress(k)).collect();
    let panels_data: [Panel; 3] = [
        ("solid fraction", vec![("solid fraction", f.solid_fraction.clone())]),
        (
            "normal stress (Pa)",
            vec![
                ("σ_xx", stress.iter().map(|s| s.x_axis.x).collect()),
                ("σ_yy", stress.iter().map(|s| s.y_axis.y).collect()),
                ("σ_zz", stress.iter().map(|s| s.z_axis.z).collect()),
            ],
        ),
        (
            "velocity (m/s)",
            vec![
                ("v_x", f.velocity.iter().map(|v| v.x).collect()),
                ("v_y", f.velocity.iter().map(|v| v.y).collect()),
                ("v_z", f.velocity.iter().map(|v| v.z).collect()),
            ],
        ),
    ];
    let (w, h) = (1200u32, 700u32);
    let mut pixels = vec![0u8; (w * h * 3) as usize];
    {
        let root = BitMapBackend::with_buffer(&mut pixels, (w, h)).into_drawing_area();
        root.fill(&WHITE).map_err(|e| plot_err(path, e))?;
        let (title, body) = root.split_vertically(40);
        title
            .titled(
                &format!(
                    "{scenario}: coarse-grained '{name}' at t = {} s ({} kernel, width {:.3e} m)",
                    tick(time, time),
                    f.grid.kernel,
                    f.grid.width
                ),
                ("sans-serif", 20),
            )
            .map_err(|e| plot_err(path, e))?;
        let (a0, a1) = range(at.iter().copied());
        let axis_label = format!("{} (m)", ["x", "y", "z"][axis]);
        for (panel, (label, curves)) in body.split_evenly((1, 3)).iter().zip(panels_data) {
            // The legend below the panel's curves, never over them.
            let (plot_area, legend_area) = panel.split_vertically(h - 40 - 100);
            let (x0, x1) = range(curves.iter().flat_map(|(_, v)| v.iter().copied()));
            let mut chart = ChartBuilder::on(&plot_area)
                .margin(12)
                .x_label_area_size(40)
                .y_label_area_size(70)
                .build_cartesian_2d(x0..x1, a0..a1)
                .map_err(|e| plot_err(path, e))?;
            chart
                .configure_mesh()
                .x_desc(label)
                .y_desc(axis_label.as_str())
                .x_labels(4)
                .x_label_formatter(&|v| tick(*v, x1 - x0))
                .y_label_formatter(&|v| tick(*v, a1 - a0))
                .label_style(("sans-serif", 14))
                .draw()
                .map_err(|e| plot_err(path, e))?;
            let mut entries = Vec::new();
            for ((what, values), color) in curves.iter().zip(PALETTE) {
                chart
                    .draw_series(LineSeries::new(values.iter().zip(&at).map(|(x, y)| (*x, *y)), color.stroke_width(2)))
                    .map_err(|e| plot_err(path, e))?;
                entries.push((what.to_string(), color));
            }
            if entries.len() > 1 {
                side_legend(&legend_area, &entries).map_err(|e| plot_err(path, e))?;
            }
        }
        root.present().map_err(|e| plot_err(path, e))?;
    }
    output::write_png(path, pixels, w, h)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn labels_are_words_with_units_and_ticks_read_as_numbers() {
        assert_eq!(words("kinetic_translational_J"), "kinetic energy, translational (J)");
        assert_eq!(words("x_m"), "x (m)");
        assert_eq!(words("position_error_m"), "position error (m)");
        assert_eq!(words("time_s"), "time (s)");
        assert_eq!(words("max_speed_m_s"), "max speed (m/s)");
        // Zero at the axis' scale reads 0, not "-5.00e-31".
        assert_eq!(tick(-5e-31, 1e-3), "0");
        assert_eq!(tick(0.005, 0.04), "0.005");
        assert_eq!(tick(2500.0, 5000.0), "2500");
        assert_eq!(tick(1.5e-7, 1e-6), "1.50e-7");
        assert_eq!(time_unit(5e-9), (1e9, "ns"));
        assert_eq!(time_unit(3e-4), (1e6, "µs"));
        assert_eq!(time_unit(0.3), (1e3, "ms"));
        assert_eq!(time_unit(12.0), (1.0, "s"));
    }
}
