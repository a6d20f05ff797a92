//! cannelloni TCP streams: the handshake, then frames, arriving in arbitrary pieces (the first
//! byte of the input chooses the piece size). Any split gives the same frames.
#![no_main]
use ccl_bus::cannelloni::StreamState;
use libfuzzer_sys::fuzz_target;

fn feed(data: &[u8], piece: usize) -> (Vec<ccl_bus::CanFrame>, Result<u64, ccl_bus::cannelloni::BadHandshake>) {
    let mut state = StreamState::default();
    let mut rx = Vec::new();
    let mut frames = Vec::new();
    let mut malformed = 0;
    for chunk in data.chunks(piece.max(1)) {
        rx.extend_from_slice(chunk);
        match state.take(&mut rx, |f| frames.push(f)) {
            Ok(n) => malformed += n,
            Err(e) => return (frames, Err(e)),
        }
        assert!(rx.len() < 4096, "a partial frame is short");
    }
    (frames, Ok(malformed))
}

fuzz_target!(|data: &[u8]| {
    let Some((&k, rest)) = data.split_first() else { return };
    let whole = feed(rest, rest.len());
    let pieces = feed(rest, usize::from(k % 17) + 1);
    assert_eq!(whole.1.is_ok(), pieces.1.is_ok());
    if whole.1.is_ok() {
        assert_eq!(whole, pieces);
    }
});
