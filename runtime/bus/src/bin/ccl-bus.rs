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
    let cli = Cli::parse();
    let mut out = std::io::stdout().lock();
    match ccl_bus::cli::run(cli.command, &mut out) {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("ccl-bus: {e}");
            ExitCode::FAILURE
        }
    }
}
