//! Structure files (`.grs`) and the preconditions checked against a testbed.
#![no_main]
use ccl_lang::SourceMap;
use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    let text = ccl_fuzz::text(data);
    let mut map = SourceMap::new();
    let id = map.add("fuzz.grs", text.clone());
    match ccl_sim::grs::parse(id, &text) {
        Ok(grs) => {
            let tb = ccl_sim::map::TestbedMap::rect(grs.rows, grs.cols);
            if let Err(d) = ccl_sim::preconditions::check(&tb, &grs, ccl_lang::Span::new(id, 0, 0), None) {
                ccl_fuzz::render_checked(&map, &d);
            }
        }
        Err(d) => ccl_fuzz::render_checked(&map, &d),
    }
});
