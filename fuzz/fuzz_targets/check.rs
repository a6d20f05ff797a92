//! Parsing and type-checking (`ccl check`), every diagnostic rendered.
#![no_main]
use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    let text = ccl_fuzz::text(data);
    ccl_fuzz::on_big_stack(|| {
        let opts = ccl_runtime::session::SessionOptions::default();
        let c = ccl_runtime::check::check_text("fuzz.ccl", "<fuzz>", text.as_str(), &opts, false);
        for d in &c.diagnostics {
            ccl_fuzz::render_checked(&c.map, d);
        }
    });
});
