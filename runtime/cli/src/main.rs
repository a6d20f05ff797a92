//! The `ccl` command.

fn main() {
    std::process::exit(ccl_cli::main_with_args(std::env::args_os().collect()));
}
