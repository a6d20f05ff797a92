//! Command-line definitions (clap) and dispatch.

use clap::{Args, Parser, Subcommand, ValueEnum};
use std::path::PathBuf;

/// CCL, the guarded-command Computation and Control Language, and the Factory Floor Testbed.
#[derive(Parser, Debug)]
#[command(name = "ccl", version, about, long_about = None, after_help = EXAMPLES)]
pub struct Cli {
    /// The command (with none on a terminal: the REPL).
    #[command(subcommand)]
    pub command: Option<Command>,
}

const EXAMPLES: &str = "\
Examples:
  ccl run programs/examples/hello.ccl          run a program (its main, if any)
  ccl run counter.ccl --steps 10               stop after 10 steps
  ccl run p.ccl --scheduler random-epoch --seed 7
  ccl run args.ccl -- one two                  ARGV = { \"args.ccl\", \"one\", \"two\" }
  ccl check lib.ccl main.ccl                   parse and type-check only
  ccl test tests/                              run golden-output program tests
  ccl test tests/lang/lists.ccl --bless        accept the current output";

/// The subcommands.
#[derive(Subcommand, Debug)]
pub enum Command {
    /// Run a CCL file: its top-level statements, then its `main` program if there is one.
    Run(RunArgs),
    /// Parse and type-check files without running them (exit 0, or 65 on errors).
    Check(CheckArgs),
    /// Run golden-output program tests (`// expect:` lines, `NAME.out`, `// error:`).
    Test(TestArgs),
    /// Simulate the Factory Floor Testbed building a structure (default: 3x3, two floors).
    Sim(ccl_sim::cli::SimArgs),
    /// The physical world of a testbed as its own process, stepping `ccl tile` processes.
    World(ccl_sim::remote::world::WorldArgs),
    /// One tile's program as its own process, joining a `ccl world`.
    Tile(ccl_sim::remote::tile_proc::TileArgs),
    /// Fault campaigns: generate sweeps, run them in parallel (or sharded), merge, report.
    #[command(subcommand)]
    Campaign(ccl_campaign::cli::CampaignCommand),
    /// The interactive REPL (also what plain `ccl` starts on a terminal).
    Repl(ReplArgs),
    /// Format CCL files in the canonical layout (stdin to stdout when no file is given).
    Fmt(FmtArgs),
    /// The language server, over stdio.
    Lsp,
    /// CAN bus tools: dump, send and replay frames (sim://, socketcan://, cannelloni://).
    #[command(subcommand)]
    Bus(ccl_bus::cli::BusCommand),
    /// Arm kinematics: forward/inverse kinematics, static torques, torque-minimising plans.
    #[command(subcommand)]
    Arm(ccl_arm::cli::ArmCommand),
}

/// Options shared by commands that load programs.
#[derive(Args, Debug, Clone, Default)]
pub struct LoadArgs {
    /// Add a directory to the include search path (after the including file's directory).
    #[arg(short = 'I', value_name = "DIR")]
    pub include: Vec<PathBuf>,
    /// Deepest nesting of lambda calls before a "depth limit" error (at most 400000, what the
    /// interpreter's stack holds).
    #[arg(long, value_name = "N", default_value_t = 20_000,
          value_parser = clap::value_parser!(u32).range(1..=i64::from(ccl_runtime::machine::MAX_DEPTH)))]
    pub max_depth: u32,
    /// Memory the program's values may hold before a "memory limit" error (e.g. 512M, 2G).
    #[arg(long, value_name = "SIZE", default_value = "1G", value_parser = ccl_runtime::machine::parse_size)]
    pub max_memory: usize,
}

/// Reads `--max-step-time`: positive seconds, fractions allowed.
fn parse_seconds(s: &str) -> Result<std::time::Duration, String> {
    let shown = ccl_lang::diagnostic::clip(s, 20);
    let x: f64 = s.trim().parse().map_err(|_| format!("'{shown}' is not a number of seconds"))?;
    if !(x > 0.0 && x <= 1e9) {
        return Err(format!("'{shown}' is not between 0 and 1e9 seconds"));
    }
    Ok(std::time::Duration::from_secs_f64(x))
}

/// The scheduler choice.
#[derive(ValueEnum, Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum SchedulerArg {
    /// Every guarded command once per step, in textual order (the standard scheduler).
    #[default]
    Ordered,
    /// One guarded command per step, uniformly among those not yet run this epoch.
    RandomEpoch,
}

/// `ccl run`.
#[derive(Args, Debug, Clone)]
pub struct RunArgs {
    /// The program file.
    pub file: PathBuf,
    /// Stop after this many steps (status 0).
    #[arg(long, value_name = "N")]
    pub steps: Option<u64>,
    /// The scheduler.
    #[arg(long, value_enum, default_value_t = SchedulerArg::Ordered)]
    pub scheduler: SchedulerArg,
    /// Seed of the random-epoch scheduler and of rand().
    #[arg(long, value_name = "S", default_value_t = 0)]
    pub seed: u64,
    /// Print each guarded command that fires (to stderr).
    #[arg(long)]
    pub trace: bool,
    /// Stop with an error when one step (a top-level statement, an initializer, a scheduler
    /// step) runs longer than this many seconds.
    #[arg(long, value_name = "SECONDS", value_parser = parse_seconds)]
    pub max_step_time: Option<std::time::Duration>,
    /// Stop with an error when one step makes more than this many calls.
    #[arg(long, value_name = "N")]
    pub max_step_calls: Option<u64>,
    /// Attach the program's `bus` natives (stdlib/bus.ccl) to this bus: sim://NAME,
    /// socketcan://IFACE, cannelloni://HOST:PORT?bind=HOST:PORT, cannelloni+tcp://HOST:PORT[?listen].
    #[arg(long, value_name = "URI")]
    pub bus: Option<String>,
    /// This process's node id on the bus (0..510; the source of the messages it sends).
    #[arg(long, value_name = "N", default_value_t = 0, allow_negative_numbers = true)]
    pub node: i64,
    #[command(flatten)]
    pub load: LoadArgs,
    /// Arguments for the program (ARGV after the file name).
    #[arg(last = true, value_name = "ARGS")]
    pub args: Vec<String>,
}

/// `ccl check`.
#[derive(Args, Debug, Clone)]
pub struct CheckArgs {
    /// Files to check.
    #[arg(required = true)]
    pub files: Vec<PathBuf>,
    #[command(flatten)]
    pub load: LoadArgs,
}

/// `ccl test`.
#[derive(Args, Debug, Clone)]
pub struct TestArgs {
    /// Files or directories (searched recursively for `.ccl` files with expectations).
    #[arg(default_value = "tests")]
    pub paths: Vec<PathBuf>,
    /// Write the actual output as the new expectation.
    #[arg(long)]
    pub bless: bool,
    /// Only run tests whose path contains this text.
    #[arg(long, value_name = "TEXT")]
    pub filter: Option<String>,
    #[command(flatten)]
    pub load: LoadArgs,
}

/// `ccl repl`.
#[derive(Args, Debug, Clone, Default)]
pub struct ReplArgs {
    /// Files to load first.
    pub files: Vec<PathBuf>,
    #[command(flatten)]
    pub load: LoadArgs,
}

/// `ccl fmt`.
#[derive(Args, Debug, Clone, Default)]
pub struct FmtArgs {
    /// List the files that would change and exit 1 if any would; change nothing.
    #[arg(long)]
    pub check: bool,
    /// Files to format in place (stdin to stdout when none).
    pub files: Vec<PathBuf>,
}

/// Runs a parsed command line; returns the exit status.
pub fn dispatch(cli: Cli) -> i32 {
    match cli.command {
        Some(Command::Run(a)) => crate::run_cmd::run(&a),
        Some(Command::Check(a)) => crate::check_cmd::check(&a),
        Some(Command::Test(a)) => crate::golden::run_cli(&a),
        Some(Command::Sim(a)) if a.inspect.is_some() => crate::inspect::run(&a, crate::term::stderr_color()),
        Some(Command::Sim(a)) => {
            use std::io::IsTerminal;
            ccl_sim::cli::run(&a, crate::term::stderr_color(), std::io::stderr().is_terminal())
        }
        Some(Command::World(w)) => {
            use std::io::IsTerminal;
            ccl_sim::remote::world::run_world(&w, crate::term::stderr_color(), std::io::stderr().is_terminal())
        }
        Some(Command::Tile(t)) => ccl_sim::remote::tile_proc::run(&t),
        Some(Command::Campaign(c)) => match std::env::current_exe() {
            Ok(exe) => ccl_campaign::cli::run(c, exe),
            Err(e) => {
                eprintln!("ccl campaign: cannot find the ccl executable: {e}");
                71
            }
        },
        Some(Command::Repl(a)) => crate::repl::run(&a),
        Some(Command::Fmt(a)) => crate::fmt_cmd::run(&a),
        Some(Command::Lsp) => ccl_lsp::serve_stdio(),
        Some(Command::Bus(c)) => {
            let mut out = std::io::stdout().lock();
            match ccl_bus::cli::run(c, &mut out) {
                Ok(()) => 0,
                Err(e) => {
                    eprintln!("ccl bus: {e}");
                    e.exit_code()
                }
            }
        }
        Some(Command::Arm(c)) => {
            let mut out = std::io::stdout().lock();
            match ccl_arm::cli::run(c, &mut out) {
                Ok(()) => 0,
                Err(e) => {
                    eprintln!("ccl arm: {e}");
                    e.exit_code()
                }
            }
        }
        None => {
            use std::io::IsTerminal;
            if std::io::stdin().is_terminal() {
                crate::repl::run(&ReplArgs::default())
            } else {
                // `ccl < prog.ccl`: the program on standard input runs as `ccl run -` would.
                match Cli::try_parse_from(["ccl", "run", "-"]) {
                    Ok(Cli { command: Some(Command::Run(a)), .. }) => crate::run_cmd::run(&a),
                    _ => 64,
                }
            }
        }
    }
}
