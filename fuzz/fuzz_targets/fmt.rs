//! The formatter (`ccl fmt`): what it accepts it formats to a fixed point.
#![no_main]
use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    let text = ccl_fuzz::text(data);
    ccl_fuzz::on_big_stack(|| {
        if let Ok(once) = ccl_lang::format::format_source(&text) {
            let twice = ccl_lang::format::format_source(&once).expect("formatted text parses");
            assert_eq!(once, twice, "formatting is idempotent");
        }
    });
});
