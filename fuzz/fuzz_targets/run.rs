//! Running programs (`ccl run`): top-level statements, then `main` for a few steps, bounded by
//! the step budget, the memory budget and the depth limit.
#![no_main]
use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    let text = ccl_fuzz::text(data);
    ccl_fuzz::on_big_stack(|| ccl_fuzz::run_program(&text));
});
