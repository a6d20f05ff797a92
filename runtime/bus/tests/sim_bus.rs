//! The simulated bus: arbitration, bit timing, clock, filters, faults and load statistics.

use std::time::Duration;

use ccl_bus::sim::{ClockMode, FaultConfig, SimBusConfig};
use ccl_bus::timing::{BitTiming, Stuffing, nominal_bits, worst_case_stuff_bits};
use ccl_bus::{CanBus, CanFilter, CanFrame, CanId, ReceivedFrame, SimBus, SimNetwork};

fn std_frame(id: u16, data: &[u8]) -> CanFrame {
    CanFrame::new(CanId::Standard(id), data).unwrap()
}

fn ext_frame(id: u32, data: &[u8]) -> CanFrame {
    CanFrame::new(CanId::Extended(id), data).unwrap()
}

fn drain(ep: &mut dyn CanBus) -> Vec<ReceivedFrame> {
    std::iter::from_fn(|| ep.recv(Some(Duration::ZERO)).unwrap()).collect()
}

fn duration_us(f: &CanFrame) -> u64 {
    BitTiming::default().frame_duration_ns(f) / 1000
}

#[test]
fn three_senders_at_time_zero_are_delivered_by_id_back_to_back() {
    let bus = SimBus::new("arm0", SimBusConfig::default()).unwrap();
    let mut a = bus.endpoint();
    let mut b = bus.endpoint();
    let mut c = bus.endpoint();
    let mut monitor = bus.endpoint();
    let fa = std_frame(0x300, &[1]);
    let fb = std_frame(0x100, &[2, 3]);
    let fc = std_frame(0x200, &[]);
    a.send(&fa).unwrap();
    b.send(&fb).unwrap();
    c.send(&fc).unwrap();
    assert_eq!(bus.advance_to(10_000), 3);

    let got = drain(&mut monitor);
    let ids: Vec<u32> = got.iter().map(|r| r.frame.id().raw()).collect();
    assert_eq!(ids, vec![0x100, 0x200, 0x300]);
    // At 1 Mbit/s a frame takes one microsecond per bit, and frames follow back to back.
    let (d1, d2, d3) = (duration_us(&fb), duration_us(&fc), duration_us(&fa));
    let times: Vec<u64> = got.iter().map(|r| r.timestamp_us).collect();
    assert_eq!(times, vec![d1, d1 + d2, d1 + d2 + d3]);
    for f in [fa, fb, fc] {
        let bits = u64::from(nominal_bits(&f));
        let d = duration_us(&f);
        assert!(d >= bits && d <= bits + u64::from(worst_case_stuff_bits(&f)), "{f}: {d}");
    }
    // Every node gets every frame except its own.
    let a_ids: Vec<u32> = drain(&mut a).iter().map(|r| r.frame.id().raw()).collect();
    assert_eq!(a_ids, vec![0x100, 0x200]);
    assert_eq!(bus.now_us(), 10_000);
    assert_eq!(bus.stats().frames, 3);
}

#[test]
fn worst_case_stuffing_gives_the_spec_durations() {
    let config = SimBusConfig { stuffing: Stuffing::WorstCase, ..SimBusConfig::default() };
    let bus = SimBus::new("wc", config).unwrap();
    let mut tx = bus.endpoint();
    let mut rx = bus.endpoint();
    tx.send(&std_frame(0x1, &[0; 8])).unwrap();
    tx.send(&ext_frame(0x1, &[0; 8])).unwrap();
    bus.run_until_idle();
    let times: Vec<u64> = drain(&mut rx).iter().map(|r| r.timestamp_us).collect();
    // 8-byte standard: 111 + 24 bits; 8-byte extended: 131 + 29 bits.
    assert_eq!(times, vec![135, 135 + 160]);
}

#[test]
fn standard_beats_extended_with_the_same_base_id() {
    let bus = SimBus::new("mix", SimBusConfig::default()).unwrap();
    let mut e1 = bus.endpoint();
    let mut e2 = bus.endpoint();
    let mut e3 = bus.endpoint();
    let mut rx = bus.endpoint();
    e1.send(&ext_frame(0x0400_0000, &[])).unwrap(); // base 0x100
    e2.send(&std_frame(0x100, &[])).unwrap();
    e3.send(&ext_frame(0x03FF_FFFF, &[])).unwrap(); // base 0x0FF
    bus.run_until_idle();
    let order: Vec<CanId> = drain(&mut rx).iter().map(|r| r.frame.id()).collect();
    assert_eq!(order, vec![CanId::Extended(0x03FF_FFFF), CanId::Standard(0x100), CanId::Extended(0x0400_0000)]);
}

#[test]
fn a_transmission_in_progress_is_not_preempted_and_senders_keep_fifo_order() {
    let bus = SimBus::new("fifo", SimBusConfig::default()).unwrap();
    let mut a = bus.endpoint();
    let mut b = bus.endpoint();
    let mut rx = bus.endpoint();
    a.send(&std_frame(0x700, &[])).unwrap();
    bus.advance_to(10); // 0x700 is on the wire now
    b.send(&std_frame(0x001, &[])).unwrap();
    a.send(&std_frame(0x002, &[])).unwrap();
    bus.advance_to(5_000);
    let order: Vec<u32> = drain(&mut rx).iter().map(|r| r.frame.id().raw()).collect();
    assert_eq!(order, vec![0x700, 0x001, 0x002]);

    // One sender's queue is FIFO: its head competes, not its lowest id.
    a.send(&std_frame(0x300, &[])).unwrap();
    a.send(&std_frame(0x050, &[])).unwrap();
    b.send(&std_frame(0x200, &[])).unwrap();
    bus.advance_to(10_000);
    let order: Vec<u32> = drain(&mut rx).iter().map(|r| r.frame.id().raw()).collect();
    assert_eq!(order, vec![0x200, 0x300, 0x050]);
}

#[test]
fn bitrate_scales_durations() {
    let config = SimBusConfig { bitrate: 250_000, ..SimBusConfig::default() };
    let bus = SimBus::new("slow", config).unwrap();
    let mut tx = bus.endpoint();
    let mut rx = bus.endpoint();
    let f = std_frame(0x123, &[0xDE, 0xAD]);
    tx.send(&f).unwrap();
    bus.run_until_idle();
    let r = rx.recv(None).unwrap().unwrap();
    assert_eq!(r.timestamp_us, 4 * duration_us(&f));
}

#[test]
fn filters_select_frames_per_endpoint() {
    let bus = SimBus::new("filt", SimBusConfig::default()).unwrap();
    let mut tx = bus.endpoint();
    let mut only_reports = bus.endpoint();
    only_reports.set_filters(&[CanFilter::new(0x200, ccl_bus::CAN_EFF_FLAG | 0x700)]).unwrap();
    for id in [0x115, 0x215, 0x715, 0x221] {
        tx.send(&std_frame(id, &[0, 0])).unwrap();
    }
    bus.run_until_idle();
    let ids: Vec<u32> = drain(&mut only_reports).iter().map(|r| r.frame.id().raw()).collect();
    assert_eq!(ids, vec![0x215, 0x221]);
}

#[test]
fn who_receives_an_id_follows_every_change_of_ports_and_filters() {
    // The bus remembers who receives each id: a filter set, a port attached or dropped after
    // an id was delivered must count for its next frame.
    let bus = SimBus::new("again", SimBusConfig::default()).unwrap();
    let mut tx = bus.endpoint();
    let mut a = bus.endpoint();
    let send = |tx: &mut dyn CanBus| {
        tx.send(&std_frame(0x215, &[1])).unwrap();
        bus.run_until_idle();
    };
    send(&mut tx);
    assert_eq!(drain(&mut a).len(), 1);
    a.set_filters(&[CanFilter::new(0x100, 0x700)]).unwrap();
    send(&mut tx);
    assert!(drain(&mut a).is_empty(), "a filter set after the id was delivered");
    let mut b = bus.endpoint();
    send(&mut tx);
    assert_eq!(drain(&mut b).len(), 1, "a port attached after the id was delivered");
    a.set_filters(&[]).unwrap();
    drop(b);
    send(&mut tx);
    assert_eq!(drain(&mut a).len(), 1, "filters taken away again");
    let mut c = bus.endpoint();
    send(&mut tx);
    assert_eq!((drain(&mut a).len(), drain(&mut c).len()), (1, 1), "after a port was dropped");
}

fn lossy_run(seed: u64) -> (Vec<u32>, u64) {
    let config = SimBusConfig {
        seed,
        faults: FaultConfig { loss_probability: 0.3, max_extra_delay_us: 0 },
        ..SimBusConfig::default()
    };
    let bus = SimBus::new("lossy", config).unwrap();
    let mut tx = bus.endpoint();
    let mut rx = bus.endpoint();
    for i in 0..200u32 {
        tx.send(&ext_frame(i, &[])).unwrap();
    }
    bus.run_until_idle();
    let got: Vec<u32> = drain(&mut rx).iter().map(|r| r.frame.id().raw()).collect();
    (got, bus.stats().lost)
}

#[test]
fn fault_injection_is_deterministic_per_seed() {
    let (first, lost1) = lossy_run(42);
    let (again, lost2) = lossy_run(42);
    let (other, _) = lossy_run(43);
    assert_eq!(first, again);
    assert_eq!(lost1, lost2);
    assert_ne!(first, other);
    assert_eq!(first.len() as u64 + lost1, 200);
    assert!((30..=90).contains(&lost1), "lost {lost1} of 200 at p=0.3");
}

fn delayed_times(seed: u64) -> Vec<u64> {
    let config = SimBusConfig {
        seed,
        faults: FaultConfig { loss_probability: 0.0, max_extra_delay_us: 5_000 },
        ..SimBusConfig::default()
    };
    let bus = SimBus::new("late", config).unwrap();
    let mut senders: Vec<_> = (0..4).map(|_| bus.endpoint()).collect();
    let mut rx = bus.endpoint();
    for (i, s) in senders.iter_mut().enumerate() {
        s.send(&std_frame(i as u16, &[])).unwrap();
    }
    bus.advance_to(20_000);
    drain(&mut rx).iter().map(|r| r.timestamp_us).collect()
}

#[test]
fn injected_delays_are_deterministic_and_bounded() {
    let a = delayed_times(7);
    assert_eq!(a, delayed_times(7));
    assert_eq!(a.len(), 4);
    assert!(a.iter().all(|t| *t <= 5_000 + 4 * 200));
    // Undelayed, four frames would all finish within about 200 us.
    assert!(a.iter().any(|t| *t > 300), "{a:?}");
}

#[test]
fn faults_can_change_mid_run() {
    let bus = SimBus::new("switch", SimBusConfig::default()).unwrap();
    let mut tx = bus.endpoint();
    let mut rx = bus.endpoint();
    tx.send(&std_frame(1, &[])).unwrap();
    bus.advance_by(1_000);
    bus.set_faults(FaultConfig { loss_probability: 1.0, max_extra_delay_us: 0 }).unwrap();
    tx.send(&std_frame(2, &[])).unwrap();
    bus.advance_by(1_000);
    assert_eq!(drain(&mut rx).len(), 1);
    assert_eq!(tx.stats().dropped, 1);
    assert!(bus.set_faults(FaultConfig { loss_probability: 2.0, max_extra_delay_us: 0 }).is_err());
}

#[test]
fn bus_load_is_busy_time_over_elapsed_with_a_peak_per_window() {
    let bus = SimBus::new("load", SimBusConfig::default()).unwrap();
    let mut tx = bus.endpoint();
    let _rx = bus.endpoint();
    let f = std_frame(0x55, &[0x55; 8]);
    for _ in 0..100 {
        tx.send(&f).unwrap();
    }
    bus.advance_to(100_000);
    let s = bus.stats();
    let busy = 100 * duration_us(&f);
    assert_eq!(s.busy_us, busy);
    assert!((s.load - busy as f64 / 100_000.0).abs() < 1e-9);
    // Over 10 ms of back-to-back frames: the first 10 ms window is saturated.
    assert!((s.peak_load - 1.0).abs() < 1e-9, "{}", s.peak_load);
    let es = tx.stats();
    assert_eq!(es.tx_frames, 100);
    assert_eq!(es.tx_bytes, 800);
    assert!((es.load() - s.load).abs() < 1e-9);
}

#[test]
fn on_demand_clock_advances_itself_in_simulated_time() {
    let net = SimNetwork::new(SimBusConfig::on_demand()).unwrap();
    let bus = net.bus("od").unwrap();
    assert_eq!(bus.config().clock, ClockMode::OnDemand);
    let mut tx = bus.endpoint();
    let mut rx = bus.endpoint();
    let f = std_frame(0x10, &[1, 2]);
    tx.send(&f).unwrap();
    let r = rx.recv(Some(Duration::ZERO)).unwrap().unwrap();
    assert_eq!(r.timestamp_us, duration_us(&f));
    assert_eq!(bus.now_us(), duration_us(&f));
    // Nothing pending: the timeout passes in simulated time, not wall time.
    let before = std::time::Instant::now();
    assert!(rx.recv(Some(Duration::from_secs(5))).unwrap().is_none());
    assert!(before.elapsed() < Duration::from_secs(1));
    assert_eq!(bus.now_us(), duration_us(&f) + 5_000_000);
    assert!(rx.recv(None).unwrap().is_none());
}

#[test]
fn manual_clock_recv_only_returns_delivered_frames() {
    let bus = SimBus::new("man", SimBusConfig::default()).unwrap();
    let mut tx = bus.endpoint();
    let mut rx = bus.endpoint();
    tx.send(&std_frame(1, &[])).unwrap();
    assert!(rx.recv(Some(Duration::from_secs(1))).unwrap().is_none());
    assert_eq!(bus.now_us(), 0);
    assert_eq!(bus.next_completion_us(), Some(duration_us(&std_frame(1, &[]))));
    bus.advance_to(1_000);
    assert!(rx.recv(None).unwrap().is_some());
    // Going back in time is a no-op.
    assert_eq!(bus.advance_to(10), 0);
    assert_eq!(bus.now_us(), 1_000);
}

#[test]
fn a_dropped_endpoint_still_transmits_what_it_queued() {
    let bus = SimBus::new("bye", SimBusConfig::default()).unwrap();
    let mut rx = bus.endpoint();
    {
        let mut tx = bus.endpoint();
        tx.send(&std_frame(9, &[9])).unwrap();
    }
    bus.run_until_idle();
    assert_eq!(rx.recv(None).unwrap().unwrap().frame, std_frame(9, &[9]));
    assert_eq!(bus.stats().endpoints, 1);
}

#[test]
fn full_receive_queues_drop_and_count() {
    let config = SimBusConfig { rx_queue_limit: 3, tx_queue_limit: 5, ..SimBusConfig::default() };
    let bus = SimBus::new("small", config).unwrap();
    let mut tx = bus.endpoint();
    let mut rx = bus.endpoint();
    for i in 0..5 {
        tx.send(&std_frame(i, &[])).unwrap();
    }
    let e = tx.send(&std_frame(6, &[])).unwrap_err();
    assert_eq!(e.to_string(), "sim bus 'small': transmit queue full (5 frames)");
    bus.run_until_idle();
    assert_eq!(drain(&mut rx).len(), 3);
    assert_eq!(rx.stats().dropped, 2);
    assert_eq!(bus.stats().overflowed, 2);
}

#[test]
fn sim_uris_resolve_in_the_given_network() {
    let net = SimNetwork::default();
    let mut a = ccl_bus::open_bus_in("sim://backbone", &net).unwrap();
    let mut b = ccl_bus::open_bus_in("sim://backbone", &net).unwrap();
    assert_eq!(a.name(), "backbone");
    a.send(&std_frame(0x42, &[])).unwrap();
    net.advance_all_to(1_000);
    assert_eq!(b.recv(None).unwrap().unwrap().frame.id().raw(), 0x42);
    assert!(ccl_bus::open_bus_in("sim://bad name", &net).is_err());
}
