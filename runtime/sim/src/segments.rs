//! The backbone as CAN segments joined by gateways (issue 17).
//!
//! A CAN segment holds a bounded number of nodes (transceivers: typically 64), so a testbed with
//! more tiles than `--segment-nodes` is split into segments, each its own simulated bus, and
//! every segment gets a gateway: a node on the segment and a node on the **trunk**, a bus that
//! joins the gateways. The tile program does not know: it sends and receives as on one bus.
//!
//! - **The split follows the columns**: whole columns per segment while a column fits (the tile
//!   program's unicast traffic, ARMS, REQ, PROGRESS, CENSUS, DROPPED, stays inside its column),
//!   a column cut into consecutive runs when it alone does not fit. A segment of a split
//!   backbone has at most `segment_nodes - 1` tiles, the gateway being its last node.
//! - **Forwarding**: a gateway forwards to the trunk the frames of its segment that some other
//!   segment needs (broadcasts, and frames addressed to a tile of another segment), and from
//!   the trunk onto its segment the frames its segment needs (broadcasts from another segment,
//!   frames addressed to one of its tiles). Everything else stays where it was sent.
//! - **Queue and latency**: store and forward at tick boundaries. A frame a gateway received
//!   during a tick is queued on the other bus at the end of that tick, so it goes out in the
//!   next: one tick (10 ms) per hop at most, two from segment to segment through the trunk.
//!   Each bus arbitrates its queue as every CAN controller does (lower id first); the gateway
//!   counts what it forwarded, its longest queue and what it dropped (queue full).
//! - **Faults**: `frame-loss` applies to every segment, each with its own seeded stream (the
//!   single-segment backbone keeps the run's seed); the trunk is not disturbed.
//!
//! With one segment (the default up to 64 tiles) there is no gateway and no trunk: the backbone
//! is one bus, exactly as before segments existed.

use ccl_bus::backbone::{BROADCAST, BackboneId};
use ccl_bus::sim::{FaultConfig, SimBusConfig};
use ccl_bus::{CanBus, SimBus, SimEndpoint};

/// Default nodes per segment (`--segment-nodes`).
pub const DEFAULT_SEGMENT_NODES: usize = 64;

/// Which segment each tile is on: tile ids (in slot order) to segment index.
pub fn split(tiles: &[(i32, i32, u16)], segment_nodes: usize) -> Vec<usize> {
    let mut seg = vec![0; tiles.len()];
    if tiles.len() <= segment_nodes {
        return seg;
    }
    // A gateway is a node of every segment.
    let cap = segment_nodes.saturating_sub(1).max(1);
    let mut order: Vec<usize> = (0..tiles.len()).collect();
    order.sort_by_key(|&i| (tiles[i].1, tiles[i].0));
    let mut cols: Vec<Vec<usize>> = Vec::new();
    for i in order {
        match cols.last_mut() {
            Some(c) if tiles[c[0]].1 == tiles[i].1 => c.push(i),
            _ => cols.push(vec![i]),
        }
    }
    let (mut current, mut used) = (0usize, 0usize);
    for col in cols {
        if col.len() <= cap {
            if used + col.len() > cap {
                current += 1;
                used = 0;
            }
            used += col.len();
            for i in col {
                seg[i] = current;
            }
        } else {
            if used > 0 {
                current += 1;
                used = 0;
            }
            for i in col {
                if used == cap {
                    current += 1;
                    used = 0;
                }
                seg[i] = current;
                used += 1;
            }
        }
    }
    seg
}

/// Traffic of one segment.
#[derive(Clone, Debug, serde::Serialize)]
pub struct SegmentStats {
    /// Bus name (`backbone` for a single segment, else `backbone0`, `backbone1`, ...).
    pub bus: String,
    /// Tiles on it.
    pub tiles: usize,
    /// Frames on its wire (frames forwarded onto it included).
    pub frames: u64,
    /// Highest load in a 10 ms window.
    pub peak_load: f64,
    /// Frames destroyed by injected loss.
    pub lost: u64,
}

/// Traffic of one gateway.
#[derive(Clone, Debug, Default, serde::Serialize)]
pub struct GatewayStats {
    /// The segment it serves.
    pub segment: usize,
    /// Frames it forwarded from its segment to the trunk.
    pub to_trunk: u64,
    /// Frames it forwarded from the trunk onto its segment.
    pub from_trunk: u64,
    /// Frames it dropped because a queue was full.
    pub dropped: u64,
    /// The most frames it had waiting on either bus at the end of a tick.
    pub peak_queue: usize,
}

struct Gateway {
    on_segment: SimEndpoint,
    on_trunk: SimEndpoint,
    stats: GatewayStats,
}

/// The backbone: one bus, or segments, their gateways and the trunk.
pub struct Backbone {
    segments: Vec<SimBus>,
    /// Segment of each tile id (`usize::MAX`: no such tile).
    seg_of_id: Vec<usize>,
    tiles_per_segment: Vec<usize>,
    trunk: Option<SimBus>,
    gateways: Vec<Gateway>,
}

impl Backbone {
    /// A backbone for `tiles` (row, col, id in slot order); `seg` from [`split`].
    pub fn new(tiles: &[(i32, i32, u16)], seg: &[usize], config: SimBusConfig) -> Result<Backbone, String> {
        let n = seg.iter().copied().max().map_or(1, |m| m + 1);
        let mut segments = Vec::new();
        for s in 0..n {
            let name = if n == 1 { "backbone".to_string() } else { format!("backbone{s}") };
            // Each segment its own stream of losses; one segment keeps the run's seed.
            let cfg = SimBusConfig { seed: config.seed ^ (s as u64).wrapping_mul(0x9E37_79B9_7F4A_7C15), ..config };
            segments.push(SimBus::new(&name, cfg).map_err(|e| e.to_string())?);
        }
        let max_id = tiles.iter().map(|t| usize::from(t.2)).max().unwrap_or(0);
        let mut seg_of_id = vec![usize::MAX; max_id + 1];
        let mut tiles_per_segment = vec![0; n];
        for (t, &s) in tiles.iter().zip(seg) {
            seg_of_id[usize::from(t.2)] = s;
            tiles_per_segment[s] += 1;
        }
        let (trunk, gateways) = if n > 1 {
            let cfg = SimBusConfig { faults: FaultConfig::default(), ..config };
            let trunk = SimBus::new("trunk", cfg).map_err(|e| e.to_string())?;
            let gateways = segments
                .iter()
                .enumerate()
                .map(|(s, bus)| Gateway {
                    on_segment: bus.endpoint(),
                    on_trunk: trunk.endpoint(),
                    stats: GatewayStats { segment: s, ..GatewayStats::default() },
                })
                .collect();
            (Some(trunk), gateways)
        } else {
            (None, Vec::new())
        };
        Ok(Backbone { segments, seg_of_id, tiles_per_segment, trunk, gateways })
    }

    /// The bus a tile's node attaches to.
    pub fn segment_of(&self, id: u16) -> &SimBus {
        &self.segments[self.segment_index(id)]
    }

    /// The segments' buses, in order.
    pub fn segments(&self) -> &[SimBus] {
        &self.segments
    }

    /// The index of a tile's segment.
    pub fn segment_index(&self, id: u16) -> usize {
        self.seg_of_id.get(usize::from(id)).copied().filter(|&s| s != usize::MAX).unwrap_or(0)
    }

    /// The buses, for trace monitors: (interface name, bus), segments first, then the trunk.
    pub fn buses(&self) -> Vec<(String, SimBus)> {
        let mut v: Vec<(String, SimBus)> = self.segments.iter().map(|b| (b.name().to_string(), b.clone())).collect();
        if let Some(t) = &self.trunk {
            v.push(("trunk".to_string(), t.clone()));
        }
        v
    }

    /// Moves every bus to `end_us` (the end of a tick), then lets the gateways forward what they
    /// received: it goes out in the next tick.
    pub fn advance_to(&mut self, end_us: u64) {
        for s in &self.segments {
            s.advance_to(end_us);
        }
        self.advance_trunk(end_us);
    }

    /// Once every segment is at `end_us` ([`Backbone::advance_to`] advances them; each is a
    /// bus of its own, so they may advance in any order and on any thread): the trunk, and
    /// what the gateways hand over between the trunk and the segments.
    pub fn advance_trunk(&mut self, end_us: u64) {
        let Some(trunk) = &self.trunk else { return };
        trunk.advance_to(end_us);
        let seg_of_id = &self.seg_of_id;
        let dest_segment = |raw: u32| -> Option<usize> {
            let id = BackboneId::decode(raw & 0x1FFF_FFFF).ok()?;
            if id.dest == BROADCAST { None } else { seg_of_id.get(usize::from(id.dest)).copied() }
        };
        for (s, g) in self.gateways.iter_mut().enumerate() {
            // From the trunk: broadcasts from elsewhere and frames for a tile of this segment.
            while let Ok(Some(rx)) = g.on_trunk.recv(Some(std::time::Duration::ZERO)) {
                let wanted = match dest_segment(rx.frame.id().raw()) {
                    None => true,
                    Some(d) => d == s,
                };
                if wanted {
                    match g.on_segment.send(&rx.frame) {
                        Ok(()) => g.stats.from_trunk += 1,
                        Err(_) => g.stats.dropped += 1,
                    }
                }
            }
            // From the segment: what another segment needs. (A frame the gateway itself put
            // on the segment is not received back: own frames are never received.)
            while let Ok(Some(rx)) = g.on_segment.recv(Some(std::time::Duration::ZERO)) {
                let wanted = match dest_segment(rx.frame.id().raw()) {
                    None => true,
                    Some(d) => d != s && d != usize::MAX,
                };
                if wanted {
                    match g.on_trunk.send(&rx.frame) {
                        Ok(()) => g.stats.to_trunk += 1,
                        Err(_) => g.stats.dropped += 1,
                    }
                }
            }
        }
        // Queue lengths at the end of the tick, per gateway (its frames on both buses).
        for g in &mut self.gateways {
            g.stats.peak_queue = g.stats.peak_queue.max(g.on_segment.pending() + g.on_trunk.pending());
        }
    }

    /// Per-segment traffic.
    pub fn segment_stats(&self) -> Vec<SegmentStats> {
        self.segments
            .iter()
            .zip(&self.tiles_per_segment)
            .map(|(b, &tiles)| {
                let st = b.stats();
                SegmentStats {
                    bus: b.name().to_string(),
                    tiles,
                    frames: st.frames,
                    peak_load: st.peak_load,
                    lost: st.lost,
                }
            })
            .collect()
    }

    /// The trunk's traffic, when there is one.
    pub fn trunk_stats(&self) -> Option<SegmentStats> {
        self.trunk.as_ref().map(|t| {
            let st = t.stats();
            SegmentStats { bus: "trunk".into(), tiles: 0, frames: st.frames, peak_load: st.peak_load, lost: st.lost }
        })
    }

    /// Per-gateway traffic.
    pub fn gateway_stats(&self) -> Vec<GatewayStats> {
        self.gateways.iter().map(|g| g.stats.clone()).collect()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn rect(rows: i32, cols: i32) -> Vec<(i32, i32, u16)> {
        (0..rows).flat_map(|r| (0..cols).map(move |c| (r, c, (r * cols + c) as u16))).collect()
    }

    #[test]
    fn whole_columns_per_segment_and_a_gateway_node_each() {
        // Up to the limit: one segment.
        assert!(split(&rect(8, 8), 64).iter().all(|&s| s == 0));
        // 20x20 with 64 nodes: 3 columns (60 tiles) and the gateway per segment, 7 segments.
        let t = rect(20, 20);
        let seg = split(&t, 64);
        assert_eq!(seg.iter().max(), Some(&6));
        for (i, &(_, c, _)) in t.iter().enumerate() {
            assert_eq!(seg[i], (c / 3) as usize);
        }
        // A column longer than a segment is cut into runs of at most N - 1 tiles.
        let seg = split(&rect(10, 1), 4);
        assert_eq!(seg, vec![0, 0, 0, 1, 1, 1, 2, 2, 2, 3]);
    }
}
