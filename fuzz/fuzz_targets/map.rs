//! Testbed maps (`--map FILE`) and sizes (`--testbed RxC`).
#![no_main]
use ccl_lang::SourceMap;
use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    let text = ccl_fuzz::text(data);
    let mut map = SourceMap::new();
    let id = map.add("fuzz.map", text.clone());
    match ccl_sim::map::TestbedMap::parse(id, &text) {
        Ok(m) => {
            assert!(m.tile_count() <= 511);
            let _ = m.check_complete();
        }
        Err(d) => ccl_fuzz::render_checked(&map, &d),
    }
    if let Ok((r, c)) = ccl_sim::map::TestbedMap::parse_dims(&text) {
        assert!(r * c <= 511);
    }
});
