//! The `ccl` command.

/// Counts live heap bytes, for the memory budget of values (`--max-memory`).
#[global_allocator]
static ALLOC: ccl_runtime::budget::CountingAlloc = ccl_runtime::budget::CountingAlloc;

fn main() {
    std::process::exit(ccl_cli::main_with_args(std::env::args_os().collect()));
}
