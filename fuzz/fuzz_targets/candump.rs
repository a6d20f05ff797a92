//! candump log lines and frame texts (`ccl bus replay`, `ccl bus send`).
#![no_main]
use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    let text = ccl_fuzz::text(data);
    for line in text.lines() {
        if let Ok(e) = ccl_bus::candump::parse_line(line) {
            let again = ccl_bus::candump::format_line(e.timestamp_us, &e.iface, &e.frame);
            let back = ccl_bus::candump::parse_line(&again).expect("a formatted line parses");
            assert_eq!(back.frame, e.frame);
        }
        if let Ok(f) = ccl_bus::candump::parse_frame(line) {
            let back = ccl_bus::candump::parse_frame(&ccl_bus::candump::format_frame(&f)).expect("reparses");
            assert_eq!(back, f);
        }
    }
});
