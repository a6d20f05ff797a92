//! The `ccl arm` subcommands as a stand-alone program, wired the way the `ccl` binary should
//! wire them: `cargo run -p ccl-arm --example arm_cli -- fk 30 45 -60 -75 --json`.

use ccl_arm::cli::{ArmCommand, run};
use clap::Parser;

/// Arm kinematics and torque-minimising planning.
#[derive(Parser)]
#[command(name = "ccl arm")]
struct Args {
    #[command(subcommand)]
    cmd: ArmCommand,
}

fn main() {
    let args = Args::parse();
    if let Err(e) = run(args.cmd, &mut std::io::stdout().lock()) {
        eprintln!("error: {e}");
        std::process::exit(e.exit_code());
    }
}
