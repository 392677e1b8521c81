//! The `sable` command (the library `sable_cli` does the work).

fn main() -> std::process::ExitCode {
    sable_cli::main()
}
