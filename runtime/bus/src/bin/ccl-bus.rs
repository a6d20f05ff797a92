//! `ccl-bus`: the `ccl bus` subcommands as a standalone tool, so the bus layer can be exercised
//! (and tested across processes) without the language runtime.

use std::process::ExitCode;

use clap::Parser;

/// CAN bus tools: dump, send and replay frames on sim://, socketcan:// and cannelloni:// buses.
#[derive(Debug, Parser)]
#[command(name = "ccl-bus", version)]
struct Cli {
    #[command(subcommand)]
    command: ccl_bus::cli::BusCommand,
}

fn main() -> ExitCode {
    let cli = match Cli::try_parse() {
        Ok(c) => c,
        Err(e) => {
            let _ = e.print();
            return ExitCode::from(if e.use_stderr() { 64 } else { 0 });
        }
    };
    let mut out = std::io::stdout().lock();
    match ccl_bus::cli::run(cli.command, &mut out) {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("ccl-bus: {e}");
            ExitCode::from(u8::try_from(e.exit_code()).unwrap_or(1))
        }
    }
}
