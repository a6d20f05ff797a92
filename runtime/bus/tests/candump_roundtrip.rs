//! candump logs: write, parse back, equal; for fixed cases and random frames.

use ccl_bus::candump::{CandumpWriter, LogEntry, format_line, parse_frame, parse_line, parse_log};
use ccl_bus::{CanFrame, CanId};
use proptest::prelude::*;

fn any_frame() -> impl Strategy<Value = CanFrame> {
    let id = prop_oneof![(0u16..=0x7FF).prop_map(CanId::Standard), (0u32..=0x1FFF_FFFF).prop_map(CanId::Extended),];
    prop_oneof![
        (id.clone(), proptest::collection::vec(any::<u8>(), 0..=8))
            .prop_map(|(id, data)| CanFrame::new(id, &data).unwrap()),
        (id, 0usize..=8).prop_map(|(id, len)| CanFrame::remote(id, len).unwrap()),
        (0u32..=0x1FFF_FFFF, proptest::collection::vec(any::<u8>(), 0..=8))
            .prop_map(|(class, data)| CanFrame::error(class, &data).unwrap()),
    ]
}

proptest! {
    #[test]
    fn random_frames_round_trip(
        frame in any_frame(),
        ts in 0u64..=4_000_000_000_000_000,
        iface in "[a-z][a-z0-9_]{0,14}",
    ) {
        let line = format_line(ts, &iface, &frame);
        let back = parse_line(&line).unwrap();
        prop_assert_eq!(back, LogEntry { timestamp_us: ts, iface, frame });
        let frame_text = line.rsplit(' ').next().unwrap();
        prop_assert_eq!(parse_frame(frame_text).unwrap(), frame);
        // Uppercase hex, and standard/extended ids in 3/8 digits.
        prop_assert!(!frame_text.chars().any(|c| c.is_ascii_lowercase()));
        let id_len = frame_text.find('#').unwrap();
        let expected = if frame.id().is_extended() { 8 } else { 3 };
        prop_assert_eq!(id_len, expected);
    }

    #[test]
    fn arbitrary_text_never_panics(line in "\\PC{0,60}") {
        let _ = parse_line(&line);
        let _ = parse_frame(&line);
    }
}

#[test]
fn a_whole_log_round_trips() {
    let entries = vec![
        LogEntry {
            timestamp_us: 1_735_270_496_916_858,
            iface: "can0".into(),
            frame: CanFrame::new(CanId::Standard(0x123), &[0xDE, 0xAD, 0xBE, 0xEF]).unwrap(),
        },
        LogEntry {
            timestamp_us: 1_735_270_496_917_000,
            iface: "can0".into(),
            frame: CanFrame::remote(CanId::Standard(0x7FF), 4).unwrap(),
        },
        LogEntry {
            timestamp_us: 0,
            iface: "backbone".into(),
            frame: CanFrame::new(CanId::Extended(0x1ABCDE), &[1, 2]).unwrap(),
        },
    ];
    let mut w = CandumpWriter::new(Vec::new());
    for e in &entries {
        w.write_entry(e).unwrap();
    }
    let text = String::from_utf8(w.into_inner()).unwrap();
    assert_eq!(
        text,
        "(1735270496.916858) can0 123#DEADBEEF\n\
         (1735270496.917000) can0 7FF#R4\n\
         (0.000000) backbone 001ABCDE#0102\n"
    );
    assert_eq!(parse_log(&text).unwrap(), entries);
}
