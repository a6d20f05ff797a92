//! Language-server frames (`Content-Length` headers and JSON bodies) as `ccl lsp` reads them.
#![no_main]
use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    let mut r = std::io::BufReader::new(data);
    for _ in 0..16 {
        match ccl_lsp::transport::read_message(&mut r) {
            Ok(Some(_)) => {}
            Ok(None) | Err(_) => break,
        }
    }
});
