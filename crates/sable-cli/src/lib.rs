//! The `sable` command as a library: a thin layer over the `sable` library that parses arguments and
//! writes tables, JSON, CSV files and plots. The binary (`src/main.rs`) calls [`main`]; the Python
//! package (`crates/sable-py`) uses the run's tables ([`simulate::tables`]), the state summary and the
//! commands' JSON reports ([`json_of`]).

mod coarse_grain;
mod convergence_cmd;
mod exercise_cmd;
pub mod output;
mod plot;
mod ranks;
mod render;
mod run_cmd;
pub mod simulate;
mod verify_cmd;
pub mod vtk;

use std::path::PathBuf;
use std::process::ExitCode;

use clap::error::{ContextKind, ContextValue, ErrorKind};
use clap::{Args, CommandFactory, Parser, Subcommand};
use sable::{ParamError, Scheme};

/// sable: a discrete element method engine. Integration schemes verified against exact solutions.
#[derive(Debug, Parser)]
#[command(name = "sable", version, about, long_about = None)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Debug, Subcommand)]
enum Command {
    /// Run one of the lecture's exercises and compare the schemes with the exact solution.
    #[command(subcommand)]
    Exercise(exercise_cmd::Exercise),
    /// Measure each scheme's order of convergence on problems with exact solutions.
    Convergence(convergence_cmd::ConvergenceArgs),
    /// Run a scenario file (TOML): particles, contacts, walls, fields, outputs.
    Run(run_cmd::RunArgs),
    /// Validate a scenario file without running it, and print time-step advice.
    Check(run_cmd::CheckArgs),
    /// Run the shared granular benchmark on an initial packing; prints particle_steps_per_s last.
    Bench(run_cmd::BenchArgs),
    /// Run the benchmark on several packings: time per step against the number of particles.
    Scaling(run_cmd::ScalingArgs),
    /// Run the verification suite: exercises, orders of convergence, Chung & Ooi, slip cessation,
    /// LIGGGHTS' contact check, second-order dashpots; exit status 4 when a case fails.
    Verify(verify_cmd::VerifyArgs),
}

/// Options shared by every exercise.
#[derive(Debug, Clone, Args)]
pub struct Common {
    /// Integration scheme (default: every scheme, one result each).
    /// Valid: euler, trapezoid, leapfrog-kdk, leapfrog-dkd, yoshida4.
    #[arg(long, value_name = "ID")]
    pub scheme: Option<Scheme>,
    /// Time step, in s (default: the exercise's).
    #[arg(long, value_parser = positive, allow_hyphen_values = true)]
    pub dt: Option<f64>,
    /// End time, in s (default: the exercise's).
    #[arg(long = "t-end", value_parser = positive, allow_hyphen_values = true)]
    pub t_end: Option<f64>,
    /// Write a CSV trajectory per scheme and a PNG comparison plot into this directory.
    #[arg(long, value_name = "DIR")]
    pub out: Option<PathBuf>,
    /// Print a machine-readable JSON result on stdout (and nothing else there).
    #[arg(long)]
    pub json: bool,
}

impl Common {
    /// The schemes to run: the one asked for, or all of them.
    pub fn schemes(&self) -> Vec<Scheme> {
        self.scheme.map_or_else(|| Scheme::ALL.to_vec(), |s| vec![s])
    }
}

/// A failure, carried to `main` and printed once.
#[derive(Debug)]
pub enum CliError {
    /// Bad input: exit status 2.
    Input(String),
    /// Failure to write an output: exit status 1.
    Output(String),
    /// The simulation blew up (non-finite state, excessive overlap, particle out of the domain): exit 3.
    BlowUp(String),
    /// Stopped by SIGINT or SIGTERM after a clean checkpoint: exit 130.
    Interrupted(String),
    /// A verification case failed (`sable verify`): exit 4.
    Failed(String),
}

impl CliError {
    /// The message, without the kind.
    pub fn message(&self) -> &str {
        match self {
            CliError::Input(m)
            | CliError::Output(m)
            | CliError::BlowUp(m)
            | CliError::Interrupted(m)
            | CliError::Failed(m) => m,
        }
    }
}

impl From<ParamError> for CliError {
    fn from(e: ParamError) -> Self {
        CliError::Input(e.to_string())
    }
}

/// Parses a finite number > 0.
pub fn positive(s: &str) -> Result<f64, String> {
    let x = finite(s)?;
    if x > 0.0 { Ok(x) } else { Err(format!("{s} is not allowed: must be a finite number > 0")) }
}

/// Parses a finite number ≥ 0.
pub fn non_negative(s: &str) -> Result<f64, String> {
    let x = finite(s)?;
    if x >= 0.0 { Ok(x) } else { Err(format!("{s} is not allowed: must be a finite number >= 0")) }
}

/// Parses a finite number.
pub fn finite(s: &str) -> Result<f64, String> {
    match s.trim().parse::<f64>() {
        Ok(x) if x.is_finite() => Ok(x),
        Ok(_) => Err(format!("{s} is not allowed: must be a finite number")),
        Err(_) => Err(format!("'{s}' is not a number")),
    }
}

/// Turns a clap error into one line naming the value and what is allowed.
fn one_line(err: &clap::Error) -> String {
    let args: Vec<String> = std::env::args().skip(1).collect();
    one_line_of(err, &args)
}

/// [`one_line`] for the command line `args` (without the program's name).
fn one_line_of(err: &clap::Error, args: &[String]) -> String {
    let rendered = err.to_string();
    let mut line = rendered.lines().next().unwrap_or("error: invalid arguments").trim_end().to_string();
    if let Some(ContextValue::Strings(valid)) = err.get(ContextKind::ValidValue)
        && !valid.is_empty()
    {
        line.push_str(&format!(" (allowed: {})", valid.join(", ")));
    }
    // clap's suggestion (`--thread`: "a similar argument exists: '--threads'") is on a later line.
    let suggested = match err.get(ContextKind::SuggestedArg) {
        Some(ContextValue::String(s)) => Some(s.clone()),
        Some(ContextValue::Strings(v)) => v.first().cloned(),
        _ => None,
    };
    if let Some(s) = suggested {
        line.push_str(&format!(" (did you mean {s}?)"));
    }
    if let Some(ContextValue::Strings(s)) = err.get(ContextKind::SuggestedSubcommand)
        && let Some(s) = s.first()
    {
        line.push_str(&format!(" (did you mean {s}?)"));
    }
    let missing = err.kind() == ErrorKind::DisplayHelpOnMissingArgumentOrSubcommand;
    if missing {
        line = "error: a subcommand is required".to_string();
    }
    if missing || err.kind() == ErrorKind::InvalidSubcommand || err.kind() == ErrorKind::MissingSubcommand {
        let mut cmd = Cli::command();
        // Find the deepest subcommand named on the command line, to list its subcommands.
        for a in args {
            match cmd.find_subcommand(a) {
                Some(sub) => cmd = sub.clone(),
                None => break,
            }
        }
        let names: Vec<String> =
            cmd.get_subcommands().map(|c| c.get_name().to_string()).filter(|n| n != "help").collect();
        if !names.is_empty() {
            line.push_str(&format!(" (allowed: {})", names.join(", ")));
        }
    }
    if err.kind() == ErrorKind::MissingRequiredArgument {
        // clap's first line ends with a colon, the arguments on the lines after it.
        if let Some(ContextValue::Strings(args)) = err.get(ContextKind::InvalidArg) {
            line = format!("error: missing {}", args.join(", "));
        }
        let sub = args.first().cloned().unwrap_or_default();
        if sub == "bench" {
            line.push_str(" (or --generate dense|loose N: the benchmark's packing of N spheres, generated)");
        }
        if sub == "run" || sub == "check" {
            line.push_str(&format!(
                "\nA scenario file is needed, for example: sable {sub} examples/settling-column.toml (the examples \
                 are in examples/; docs/SCENARIOS.md describes the format)"
            ));
        }
    }
    line
}

/// Lets a closed pipe end the process quietly, as it does other command-line tools (`sable check FILE |
/// head`): Rust ignores SIGPIPE, so a write to a closed pipe would otherwise fail and `println!` panic.
fn die_quietly_on_sigpipe() {
    use signal_hook::consts::SIGPIPE;
    // SAFETY: the handler only restores the default action and raises the signal again, which is what
    // `emulate_default_handler` is documented to do from inside a handler.
    let _ = unsafe {
        signal_hook::low_level::register(SIGPIPE, || {
            let _ = signal_hook::low_level::emulate_default_handler(SIGPIPE);
        })
    };
}

/// Runs the `sable` command on the process's arguments and returns its exit status.
pub fn main() -> ExitCode {
    die_quietly_on_sigpipe();
    let cli = match Cli::try_parse() {
        Ok(cli) => cli,
        Err(e) => {
            if matches!(e.kind(), ErrorKind::DisplayHelp | ErrorKind::DisplayVersion) {
                e.exit();
            }
            eprintln!("{}", one_line(&e));
            return ExitCode::from(2);
        }
    };
    // MPI starts (with the `mpi` feature) for the commands a job may share among its ranks, and ends
    // when `_session` is dropped, after the result is printed.
    let _session = ranks::start(matches!(cli.command, Command::Run(_) | Command::Bench(_) | Command::Scaling(_)));
    let (rank, ranks) = ranks::rank_and_size();
    let result = match cli.command {
        Command::Exercise(ex) => exercise_cmd::run(ex),
        Command::Convergence(args) => convergence_cmd::run(args),
        Command::Run(args) => run_cmd::run(args),
        Command::Check(args) => run_cmd::check(args),
        Command::Bench(args) => run_cmd::bench(args),
        Command::Scaling(args) => run_cmd::scaling(args),
        Command::Verify(args) => verify_cmd::run(args),
    };
    if ranks > 1 {
        // The ranks of a distributed run reach the same end and rank 0 tells it; they wait for each other
        // before leaving (rank 0 may still be writing the last checkpoint). An error of the input or of
        // an output may be one rank's alone, with the others waiting for it: rank 0 aborts the job with
        // its code, another rank leaves at once (and the MPI launcher ends the job).
        let code = exit_code(&result);
        let local = matches!(result, Err(CliError::Input(_) | CliError::Output(_)));
        if rank > 0 {
            if !local {
                ranks::barrier();
            }
            return ExitCode::from(code);
        }
        if local {
            report(result);
            ranks::abort(i32::from(code));
            return ExitCode::from(code);
        }
        let exit = report(result);
        ranks::barrier();
        return exit;
    }
    report(result)
}

/// Runs `sable ARGS...` for a command that prints JSON — `exercise NAME --json`, `convergence --json`,
/// `verify --json` — and returns that JSON's text instead of printing it (the Python package's
/// `sable.exercise`, `convergence`, `verify`). Bad arguments are an input error with the command's
/// one-line message; a verification case that fails still returns the report (its `failed` counts it).
pub fn json_of(args: &[String]) -> Result<String, CliError> {
    let argv = std::iter::once("sable".to_string()).chain(args.iter().cloned());
    let cli = Cli::try_parse_from(argv)
        .map_err(|e| CliError::Input(one_line_of(&e, args).trim_start_matches("error: ").to_string()))?;
    if !args.iter().any(|a| a == "--json") {
        return Err(CliError::Input("--json is needed to return a report".into()));
    }
    let (result, text) = match cli.command {
        Command::Exercise(ex) => output::capture_json(|| exercise_cmd::run(ex)),
        Command::Convergence(a) => output::capture_json(|| convergence_cmd::run(a)),
        Command::Verify(a) => output::capture_json(|| verify_cmd::run(a)),
        _ => return Err(CliError::Input(format!("{}: not a command with a JSON report here", args[0]))),
    };
    match result {
        Ok(()) | Err(CliError::Failed(_)) if !text.is_empty() => Ok(text),
        Ok(()) => Err(CliError::Output("the command printed no JSON".into())),
        Err(e) => Err(e),
    }
}

/// The exit status of a command's result (see [`CliError`]).
fn exit_code(result: &Result<(), CliError>) -> u8 {
    match result {
        Ok(()) => 0,
        Err(CliError::Input(_)) => 2,
        Err(CliError::Output(_)) => 1,
        Err(CliError::BlowUp(_)) => 3,
        Err(CliError::Interrupted(_)) => 130,
        Err(CliError::Failed(_)) => 4,
    }
}

/// Prints a command's error, if any, and returns its exit status.
fn report(result: Result<(), CliError>) -> ExitCode {
    let code = exit_code(&result);
    match result {
        Ok(()) => {}
        Err(CliError::Interrupted(msg)) => eprintln!("{msg}"),
        Err(CliError::Input(msg) | CliError::Output(msg) | CliError::BlowUp(msg) | CliError::Failed(msg)) => {
            eprintln!("error: {msg}")
        }
    }
    ExitCode::from(code)
}
