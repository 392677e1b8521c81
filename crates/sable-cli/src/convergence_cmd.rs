//! `sable convergence`: errors against Δt for every scheme, and the observed orders.

use std::path::PathBuf;

use clap::Args;
use serde_json::Value;

use sable::Scheme;
use sable::convergence::{self, Problem, Study};

use crate::{CliError, output, plot, positive};

/// Arguments of `sable convergence`.
#[derive(Debug, Args)]
pub struct ConvergenceArgs {
    /// Problem: oscillator, damped, gyration, free-fall, charges, sinking, or all.
    #[arg(long, default_value = "all", value_name = "PROBLEM")]
    problem: String,
    /// Run only this scheme (default: every scheme).
    #[arg(long, value_name = "ID")]
    scheme: Option<Scheme>,
    /// Coarsest time step, in s (default: the problem's); the study runs dt, dt/2, dt/4, dt/8.
    #[arg(long, value_parser = positive, allow_hyphen_values = true)]
    dt: Option<f64>,
    /// Write a log-log PNG of error against dt (and a CSV) per problem into this directory.
    #[arg(long, value_name = "DIR")]
    out: Option<PathBuf>,
    /// Print a machine-readable JSON result on stdout (and nothing else there).
    #[arg(long)]
    json: bool,
}

/// Runs the study and writes its report.
pub fn run(args: ConvergenceArgs) -> Result<(), CliError> {
    let problems: Vec<Problem> =
        if args.problem == "all" { Problem::ALL.to_vec() } else { vec![args.problem.parse::<Problem>()?] };
    let schemes = args.scheme.map_or_else(|| Scheme::ALL.to_vec(), |s| vec![s]);
    let studies: Vec<Study> =
        problems.iter().map(|&p| convergence::study(p, args.dt, &schemes)).collect::<Result<_, _>>()?;
    if let Some(dir) = &args.out {
        output::ensure_dir(dir)?;
        for s in &studies {
            plot::convergence(&dir.join(format!("convergence_{}.png", s.problem)), s)?;
            output::write_atomic(&dir.join(format!("convergence_{}.csv", s.problem)), csv_of(s).as_bytes())?;
        }
    }
    let to_json = |s: &Study| serde_json::to_value(s).map_err(|e| CliError::Output(e.to_string()));
    if args.json {
        let doc = if args.problem == "all" {
            Value::Array(studies.iter().map(to_json).collect::<Result<_, _>>()?)
        } else {
            to_json(&studies[0])?
        };
        return output::print_json(&doc);
    }
    for s in &studies {
        println!("problem {}: T = {} s, error = {}", s.problem, s.t_end, s.error);
        let rows: Vec<Value> = s
            .results
            .iter()
            .map(|r| {
                let mut m = serde_json::Map::new();
                m.insert("scheme".into(), Value::String(r.scheme.to_string()));
                for (dt, e) in r.dts.iter().zip(&r.errors) {
                    m.insert(format!("err(dt={dt:.3e})"), serde_json::json!(e));
                }
                let order = match (r.exact, r.observed_order) {
                    (true, _) => Value::String("exact".into()),
                    (false, Some(o)) => Value::String(format!("{o:.3}")),
                    (false, None) => Value::Null,
                };
                m.insert("observed_order".into(), order);
                Value::Object(m)
            })
            .collect();
        output::print_table(&rows);
        println!();
    }
    if let Some(dir) = &args.out {
        println!("wrote {}/convergence_<problem>.png and .csv", dir.display());
    }
    Ok(())
}

fn csv_of(s: &Study) -> String {
    let mut out = String::from("scheme,dt_s,error\n");
    for r in &s.results {
        for (dt, e) in r.dts.iter().zip(&r.errors) {
            out.push_str(&format!("{},{dt:e},{e:e}\n", r.scheme));
        }
    }
    out
}
