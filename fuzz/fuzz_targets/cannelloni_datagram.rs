//! cannelloni UDP datagrams: decoded frames encode back to the same frames.
#![no_main]
use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    let d = ccl_bus::cannelloni::decode_datagram(data);
    if let Some(seq) = d.seq
        && !d.frames.is_empty()
        && let Ok(bytes) = ccl_bus::cannelloni::encode_datagram(seq, &d.frames)
    {
        let back = ccl_bus::cannelloni::decode_datagram(&bytes);
        assert_eq!(back.frames, d.frames);
        assert!(back.error.is_none());
    }
});
