//! `sable verify`: the verification suite (`sable::verify`), pass or fail per case.

use std::fmt::Write as _;
use std::path::PathBuf;

use clap::Args;
use serde_json::json;

use sable::Scheme;
use sable::contact::Dashpot;
use sable::convergence::{Problem, study};

use crate::{CliError, output, plot};

/// Arguments of `sable verify`.
#[derive(Debug, Args)]
pub struct VerifyArgs {
    /// Print `{"cases":[...],"passed","failed"}` on stdout.
    #[arg(long)]
    json: bool,
    /// Write a report (report.md, a PNG of each convergence study, restitution.png, tangential.png,
    /// energy.png) into this directory.
    #[arg(long, value_name = "DIR")]
    out: Option<PathBuf>,
}

/// One plot of the report: file stem, title, axis labels, the curve of each dashpot, the report's caption.
struct Figure(&'static str, &'static str, (&'static str, &'static str), fn(Dashpot) -> Vec<(f64, f64)>, &'static str);

/// Runs every case; exit status 4 when one fails.
pub fn run(a: VerifyArgs) -> Result<(), CliError> {
    let cases = sable::verify::run();
    let passed = cases.iter().filter(|c| c.pass).count();
    let failed = cases.len() - passed;
    if let Some(dir) = &a.out {
        output::ensure_dir(dir)?;
        let mut md = String::from("# sable verify\n\n");
        let _ = writeln!(md, "{passed} cases pass, {failed} fail.\n");
        md.push_str("| case | value | reference | tolerance | result | source |\n|---|---|---|---|---|---|\n");
        for c in &cases {
            let _ = writeln!(
                md,
                "| {} | {:.10e} | {:.10e} | {:e} ({}) | {} | {} |",
                c.name,
                c.value,
                c.reference,
                c.tolerance,
                c.kind,
                if c.pass { "pass" } else { "**FAIL**" },
                c.source
            );
        }
        md.push_str("\nConvergence studies (error against dt, each scheme):\n\n");
        for p in Problem::ALL {
            let st = study(p, None, &Scheme::ALL)?;
            let file = format!("convergence_{}.png", p.id());
            plot::convergence(&dir.join(&file), &st)?;
            let _ = writeln!(md, "![{}]({file})", p.id());
        }
        // Each curve, lagged against second-order dashpots: (file, title, axes, curve, what the report says).
        let figures: [Figure; 3] = [
            Figure(
                "restitution",
                "restitution error, Hertz-Mindlin pair, e = 0.3, leapfrog-dkd",
                ("steps per contact", "|e_measured / e - 1| (mean of 8 phases)"),
                sable::verify::restitution_curve,
                "Restitution error against the steps per contact (lagged: first order; second-order)",
            ),
            Figure(
                "tangential",
                "tangential restitution error, oblique impact on a wall, e = 0.6, LIGGGHTS' default model",
                ("steps per contact", "|e_t - e_t(8000 steps)| (mean of 8 phases)"),
                sable::verify::tangential_curve,
                "Tangential restitution error against the steps per contact (lagged: first order; second-order: \
                 second order, docs/GRANULAR.md, Tangential restitution)",
            ),
            Figure(
                "energy",
                "energy balance: dissipated energy of an elastic frictionless drop (e = 1, mu = 0)",
                ("dt (us)", "largest |D| / energy"),
                sable::verify::energy_curve,
                "Dissipated energy where nothing dissipates (the scheme's error, second order), against dt",
            ),
        ];
        for Figure(name, title, axes, curve, caption) in figures {
            let lines: Vec<(String, Vec<(f64, f64)>)> = [Dashpot::Lagged, Dashpot::SecondOrder]
                .into_iter()
                .map(|d| (format!("{} dashpots", d.id()), curve(d)))
                .collect();
            plot::loglog(&dir.join(format!("{name}.png")), title, axes, &lines)?;
            let _ = writeln!(md, "\n{caption}:\n\n![{name}]({name}.png)");
        }
        output::write_atomic(&dir.join("report.md"), md.as_bytes())?;
    }
    if a.json {
        let doc = json!({ "cases": cases, "passed": passed, "failed": failed });
        output::print_json(&doc)?;
    } else {
        for c in &cases {
            println!(
                "{}  {}: {:.8e} (reference {:.8e}, {} tolerance {:e})",
                if c.pass { "pass" } else { "FAIL" },
                c.name,
                c.value,
                c.reference,
                c.kind,
                c.tolerance
            );
        }
        println!("{passed} passed, {failed} failed");
        if let Some(dir) = &a.out {
            println!(
                "wrote {}/report.md, the convergence plots, restitution.png, tangential.png and energy.png",
                dir.display()
            );
        }
    }
    if failed > 0 {
        let names: Vec<&str> = cases.iter().filter(|c| !c.pass).map(|c| c.name.as_str()).collect();
        return Err(CliError::Failed(format!("{failed} verification cases failed: {}", names.join("; "))));
    }
    Ok(())
}
