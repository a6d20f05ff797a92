//! cannelloni over UDP and TCP between endpoints on 127.0.0.1 (OS-assigned ports).

use std::io::{Read, Write};
use std::net::{SocketAddr, TcpStream, UdpSocket};
use std::time::Duration;

use ccl_bus::cannelloni::{CannelloniTcp, CannelloniUdp, encode_datagram};
use ccl_bus::{CanBus, CanFilter, CanFrame, CanId, open_bus};

const WAIT: Option<Duration> = Some(Duration::from_secs(5));

fn loopback() -> SocketAddr {
    "127.0.0.1:0".parse().unwrap()
}

fn frame(id: u16, data: &[u8]) -> CanFrame {
    CanFrame::new(CanId::Standard(id), data).unwrap()
}

#[test]
fn two_udp_endpoints_exchange_frames() {
    let mut a = CannelloniUdp::open(None, loopback()).unwrap();
    let mut b = CannelloniUdp::open(Some(a.local_addr()), loopback()).unwrap();
    let sent = [
        frame(0x123, &[0xDE, 0xAD, 0xBE, 0xEF]),
        CanFrame::new(CanId::Extended(0x1ABCDE), &[1, 2]).unwrap(),
        CanFrame::remote(CanId::Standard(0x7FF), 4).unwrap(),
    ];
    for f in &sent {
        b.send(f).unwrap();
    }
    let got: Vec<CanFrame> = (0..3).map(|_| a.recv(WAIT).unwrap().expect("frame within 5 s").frame).collect();
    assert_eq!(got, sent);
    // `a` learned its peer from the first datagram and can answer.
    assert_eq!(a.remote(), Some(b.local_addr()));
    a.send(&frame(0x321, &[7])).unwrap();
    assert_eq!(b.recv(WAIT).unwrap().unwrap().frame, frame(0x321, &[7]));
    assert_eq!(a.stats().rx_frames, 3);
    assert_eq!(b.stats().tx_frames, 3);
    assert_eq!(a.name(), "cannelloni0");
    assert!(a.recv(Some(Duration::from_millis(20))).unwrap().is_none());
}

#[test]
fn uri_opened_udp_endpoints_talk_and_filter() {
    let mut a = CannelloniUdp::open(None, loopback()).unwrap();
    let uri = format!("cannelloni://{}?bind=127.0.0.1:0", a.local_addr());
    let mut b = open_bus(&uri).unwrap();
    a.set_filters(&[CanFilter::standard(0x002)]).unwrap();
    b.send(&frame(0x001, &[])).unwrap();
    b.send(&frame(0x002, &[2])).unwrap();
    assert_eq!(a.recv(WAIT).unwrap().unwrap().frame, frame(0x002, &[2]));
}

#[test]
fn malformed_and_truncated_datagrams_are_counted_and_dropped() {
    let mut rx = CannelloniUdp::open(None, loopback()).unwrap();
    let raw = UdpSocket::bind(loopback()).unwrap();
    let to = rx.local_addr();
    let good = encode_datagram(1, &[frame(0x10, &[1]), frame(0x11, &[2])]).unwrap();
    let mut wrong_version = good.clone();
    wrong_version[0] = 3;
    let mut wrong_op = good.clone();
    wrong_op[1] = 2;
    let truncated = good[..good.len() - 1].to_vec(); // second frame cut short
    for d in [&[0x02u8, 0x00][..], &wrong_version, &wrong_op, &truncated, &good] {
        raw.send_to(d, to).unwrap();
    }
    let mut got = Vec::new();
    while got.len() < 3 {
        match rx.recv(WAIT).unwrap() {
            Some(r) => got.push(r.frame.id().raw()),
            None => panic!("timed out after {got:?}"),
        }
    }
    // The truncated datagram keeps its first frame; the good one gives both.
    assert_eq!(got, vec![0x10, 0x10, 0x11]);
    assert_eq!(rx.stats().malformed, 4);
}

#[test]
fn tcp_client_and_listener_exchange_frames_after_the_handshake() {
    let mut server = CannelloniTcp::listen(loopback()).unwrap();
    let mut client = CannelloniTcp::connect(server.local_addr()).unwrap();
    // Sent before the listener accepted: held and delivered once the peer is there.
    server.send(&frame(0x001, &[1])).unwrap();
    client.send(&frame(0x123, &[0xDE, 0xAD])).unwrap();
    let r = server.recv(WAIT).unwrap().unwrap();
    assert_eq!(r.frame, frame(0x123, &[0xDE, 0xAD]));
    assert!(server.is_connected());
    assert_eq!(client.recv(WAIT).unwrap().unwrap().frame, frame(0x001, &[1]));
    let ext = CanFrame::new(CanId::Extended(0x1ABCDE), &[]).unwrap();
    server.send(&ext).unwrap();
    assert_eq!(client.recv(WAIT).unwrap().unwrap().frame, ext);

    // The client reports a closed connection; the listener waits for a new peer.
    drop(server);
    let e = loop {
        match client.recv(WAIT) {
            Ok(Some(_)) => continue,
            Ok(None) => panic!("no disconnect seen"),
            Err(e) => break e,
        }
    };
    assert!(e.to_string().ends_with("closed the connection"), "{e}");
}

#[test]
fn tcp_stream_bytes_match_the_spec() {
    let mut server = CannelloniTcp::listen(loopback()).unwrap();
    let mut raw = TcpStream::connect(server.local_addr()).unwrap();
    raw.set_read_timeout(WAIT).unwrap();
    raw.write_all(b"CANNELLONIv1").unwrap();
    // The spec's second vector without the datagram header, split across writes.
    raw.write_all(&[0x80, 0x1A, 0xBC]).unwrap();
    raw.write_all(&[0xDE, 0x02, 0x01, 0x02, 0x40, 0x00, 0x07, 0xFF, 0x04]).unwrap();
    let a = server.recv(WAIT).unwrap().unwrap().frame;
    let b = server.recv(WAIT).unwrap().unwrap().frame;
    assert_eq!(a, CanFrame::new(CanId::Extended(0x1ABCDE), &[1, 2]).unwrap());
    assert_eq!(b, CanFrame::remote(CanId::Standard(0x7FF), 4).unwrap());
    server.send(&frame(0x123, &[0xDE, 0xAD, 0xBE, 0xEF])).unwrap();
    let mut buf = [0u8; 21];
    raw.read_exact(&mut buf).unwrap();
    assert_eq!(&buf[..12], b"CANNELLONIv1");
    assert_eq!(&buf[12..], &[0, 0, 1, 0x23, 4, 0xDE, 0xAD, 0xBE, 0xEF]);
}

#[test]
fn tcp_listener_drops_a_peer_without_the_handshake_and_serves_the_next() {
    let mut server = CannelloniTcp::listen(loopback()).unwrap();
    let mut raw = TcpStream::connect(server.local_addr()).unwrap();
    raw.write_all(b"HELLO there!").unwrap();
    // The bad peer is dropped (counted as malformed); the listener goes on waiting.
    let deadline = std::time::Instant::now() + Duration::from_secs(5);
    while server.stats().malformed == 0 && std::time::Instant::now() < deadline {
        assert!(server.recv(Some(Duration::from_millis(50))).unwrap().is_none());
    }
    assert_eq!(server.stats().malformed, 1);
    assert!(!server.is_connected());
    // The dropped peer sees its connection closed.
    let mut buf = [0u8; 64];
    raw.set_read_timeout(WAIT).unwrap();
    let mut seen = 0;
    loop {
        match raw.read(&mut buf) {
            Ok(0) | Err(_) => break,
            Ok(n) => seen += n,
        }
    }
    assert!(seen <= 12, "only the handshake may come back");
    let mut client = CannelloniTcp::connect(server.local_addr()).unwrap();
    client.send(&frame(0x42, &[7])).unwrap();
    assert_eq!(server.recv(WAIT).unwrap().unwrap().frame, frame(0x42, &[7]));
}

#[test]
fn tcp_client_reports_a_listener_without_the_handshake() {
    let listener = std::net::TcpListener::bind(loopback()).unwrap();
    let addr = listener.local_addr().unwrap();
    let t = std::thread::spawn(move || {
        let (mut s, _) = listener.accept().unwrap();
        s.write_all(b"HELLO there!").unwrap();
        std::thread::sleep(Duration::from_millis(500));
    });
    let mut client = CannelloniTcp::connect(addr).unwrap();
    let e = client.recv(WAIT).unwrap_err();
    assert_eq!(e.to_string(), format!("cannelloni+tcp: {addr} did not send the CANNELLONIv1 handshake"));
    t.join().unwrap();
}

#[test]
fn tcp_port_in_use_and_refused_connections_are_named() {
    let server = CannelloniTcp::listen(loopback()).unwrap();
    let addr = server.local_addr();
    let e = CannelloniTcp::listen(addr).unwrap_err();
    assert_eq!(e.to_string(), format!("cannelloni+tcp: cannot bind {addr}: address in use"));
    drop(server);
    let e = open_bus(&format!("cannelloni+tcp://{addr}")).err().unwrap();
    assert_eq!(e.to_string(), format!("cannelloni+tcp: cannot connect to {addr}: connection refused"));
}
