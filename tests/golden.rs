//! The project's language tests: every `.ccl` file with expectations under `tests/lang` and
//! `programs/examples`, run through the same mechanism as `ccl test`, one test each.
//!
//! Regenerate expectations after an intended change: `cargo run -- test tests/lang --bless`.

use libtest_mimic::{Arguments, Failed, Trial};
use std::path::PathBuf;

fn main() {
    let args = Arguments::from_args();
    let root = PathBuf::from(env!("CARGO_MANIFEST_DIR"));
    let files = ccl_cli::golden::discover(&[root.join("tests/lang"), root.join("programs/examples")]);
    let trials = files
        .into_iter()
        .map(|f| {
            let name = f.strip_prefix(&root).unwrap_or(&f).display().to_string();
            Trial::test(name, move || match ccl_cli::golden::check_test(&f, &[], false) {
                Ok(_) => Ok(()),
                Err(report) => Err(Failed::from(report)),
            })
        })
        .collect();
    libtest_mimic::run(&args, trials).exit();
}
