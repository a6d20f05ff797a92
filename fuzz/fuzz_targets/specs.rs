//! `--fault` and `--hil` specifications.
#![no_main]
use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    let text = ccl_fuzz::text(data);
    for line in text.lines() {
        if let Ok(f) = ccl_sim::faults::Fault::parse(line) {
            // What it prints reads back as the same fault.
            assert_eq!(ccl_sim::faults::Fault::parse(&f.to_string()).ok(), Some(f));
        }
        let _ = ccl_sim::hil::HilSpec::parse(line);
    }
});
