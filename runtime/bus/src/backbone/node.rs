//! One tile's attachment to the backbone: what the `send`/`has_msg`/`recv` natives need.

use std::collections::VecDeque;

use super::{BackboneId, BackboneMessage, MAX_VALUES, decode_payload, tile_filters};
use crate::bus::CanBus;
use crate::error::Result;
use crate::frame::{CanFrame, CanId, FrameKind};

/// A tile on the backbone bus. It filters for frames addressed to it or broadcast, decodes
/// them, and counts (then drops) frames that do not decode, so a bad frame never stops a tile.
#[derive(Debug)]
pub struct BackboneNode<B: CanBus> {
    bus: B,
    tile: u16,
    inbox: VecDeque<BackboneMessage>,
    undecodable: u64,
    /// The message types whose repeats are not delivered ([`BackboneNode::skip_repeats`]).
    repeats: Vec<RepeatFilter>,
    /// Messages not delivered because they repeated the last one of their source and type.
    repeats_skipped: u64,
}

/// One message type whose repeats are not delivered: per source tile, the payload of the last
/// message of this type taken into the inbox (a node of a 400-tile testbed keeps one entry per
/// tile and type: nine bytes each, in one array, so that a look is one cache line).
#[derive(Debug)]
struct RepeatFilter {
    msg_type: u8,
    /// By source: the payload's eight bytes (zero beyond its length), then its number of
    /// values plus one (0 before the first message).
    last: Vec<[u8; 9]>,
}

impl RepeatFilter {
    fn new(msg_type: u8) -> RepeatFilter {
        RepeatFilter { msg_type, last: Vec::new() }
    }

    /// Whether a message from `source` whose payload is `data` (a whole number of values,
    /// at most four: one that decodes) says what the last message of its type from its
    /// source said; if not, it becomes that last message. Judged on the payload, before it
    /// is decoded: the values are its 16-bit little-endian pairs, so equal payloads are
    /// equal values.
    fn repeats(&mut self, source: u16, data: &[u8]) -> bool {
        let src = usize::from(source);
        if data.len() > 2 * MAX_VALUES {
            return false;
        }
        if self.last.len() <= src {
            self.last.resize(src + 1, [0; 9]);
        }
        let mut entry = [0u8; 9];
        entry[..data.len()].copy_from_slice(data);
        entry[8] = (data.len() / 2) as u8 + 1;
        if self.last[src] == entry {
            return true;
        }
        self.last[src] = entry;
        false
    }
}

/// What a node files frames into (its fields that [`BackboneNode::has_msg`] borrows while
/// the bus hands it the frames).
struct Filing<'a> {
    tile: u16,
    inbox: &'a mut VecDeque<BackboneMessage>,
    repeats: &'a mut Vec<RepeatFilter>,
    undecodable: &'a mut u64,
    repeats_skipped: &'a mut u64,
}

impl Filing<'_> {
    /// Files one frame off the bus: into the inbox when it decodes, is for this tile and is
    /// not a repeat to skip (judged before the payload is decoded: most frames a tile of a
    /// large testbed hears are repeats).
    fn take(&mut self, frame: &CanFrame) {
        let data = frame.data();
        let id = match frame.id() {
            CanId::Extended(raw) if frame.kind() == FrameKind::Data => BackboneId::decode(raw).ok(),
            _ => None,
        };
        let Some(id) = id.filter(|_| data.len().is_multiple_of(2) && data.len() <= 2 * MAX_VALUES) else {
            *self.undecodable += 1;
            return;
        };
        if !id.is_for(self.tile) {
            return;
        }
        let repeat = self.repeats.iter_mut().find(|f| f.msg_type == id.msg_type);
        if repeat.is_some_and(|f| f.repeats(id.source, data)) {
            *self.repeats_skipped += 1;
            return;
        }
        // (The identifier is decoded and the payload's length checked above: only the values
        // are left to read.)
        match decode_payload(data) {
            Ok(values) => self.inbox.push_back(BackboneMessage { id, values }),
            Err(_) => *self.undecodable += 1,
        }
    }
}

impl<B: CanBus> BackboneNode<B> {
    /// Attaches tile `tile` (0-510) to `bus`, installing its receive filters.
    pub fn new(mut bus: B, tile: u16) -> Result<Self> {
        // Validates the tile id the same way a message source is validated.
        BackboneId::new(0, 0, tile, 0)?;
        bus.set_filters(&tile_filters(tile))?;
        Ok(BackboneNode { bus, tile, inbox: VecDeque::new(), undecodable: 0, repeats: Vec::new(), repeats_skipped: 0 })
    }

    /// This tile's id.
    pub fn tile(&self) -> u16 {
        self.tile
    }

    /// Sends up to four values to `dest` (a tile id or [`super::BROADCAST`]).
    pub fn send(&mut self, dest: u16, msg_type: u8, priority: u8, values: &[i16]) -> Result<()> {
        let id = BackboneId::new(priority, msg_type, self.tile, dest)?;
        let frame = BackboneMessage::new(id, values)?.to_frame()?;
        self.bus.send(&frame)
    }

    /// Moves every frame available now into the inbox; returns whether a message is waiting.
    pub fn has_msg(&mut self) -> Result<bool> {
        let mut filing = Filing {
            tile: self.tile,
            inbox: &mut self.inbox,
            repeats: &mut self.repeats,
            undecodable: &mut self.undecodable,
            repeats_skipped: &mut self.repeats_skipped,
        };
        self.bus.recv_available(&mut |rx| filing.take(&rx.frame))?;
        Ok(!self.inbox.is_empty())
    }

    /// The messages already taken off the bus and waiting, oldest first (what `:world` of
    /// `ccl sim --inspect` shows).
    pub fn inbox(&self) -> impl Iterator<Item = &BackboneMessage> {
        self.inbox.iter()
    }

    /// Messages already taken off the bus and waiting, without looking at the bus again
    /// (`has_msg` looks).
    pub fn queued(&self) -> usize {
        self.inbox.len()
    }

    /// The oldest waiting message, if any.
    pub fn recv(&mut self) -> Result<Option<BackboneMessage>> {
        if self.inbox.is_empty() {
            self.has_msg()?;
        }
        Ok(self.inbox.pop_front())
    }

    /// From now on, a message of type `msg_type` whose values are those of the last message of
    /// that type from the same source is not delivered: a periodic re-announcement that says
    /// nothing new does not wake the tile (the first message of each source always comes
    /// through, and so does every change). Asking again starts afresh, as if no message of the
    /// type had come yet.
    pub fn skip_repeats(&mut self, msg_type: u8) {
        self.repeats.retain(|f| f.msg_type != msg_type);
        self.repeats.push(RepeatFilter::new(msg_type));
    }

    /// Delivers every message again, repeats or not (a tile program started afresh asks for
    /// what it needs itself).
    pub fn deliver_repeats(&mut self) {
        self.repeats.clear();
    }

    /// Messages not delivered because they repeated the last one of their source and type.
    pub fn repeats_skipped(&self) -> u64 {
        self.repeats_skipped
    }

    /// Frames that reached this tile but did not decode as backbone messages.
    pub fn undecodable(&self) -> u64 {
        self.undecodable
    }

    /// The bus.
    pub fn bus(&self) -> &B {
        &self.bus
    }

    /// The bus, to change.
    pub fn bus_mut(&mut self) -> &mut B {
        &mut self.bus
    }
}

#[cfg(test)]
mod tests {
    use super::super::BROADCAST;
    use super::*;
    use crate::frame::{CanFrame, CanId};
    use crate::sim::{SimBus, SimBusConfig, SimEndpoint};

    #[test]
    fn tiles_exchange_messages_and_skip_garbage() {
        let bus = SimBus::new("backbone", SimBusConfig::default()).unwrap();
        let mut t0 = BackboneNode::new(bus.endpoint(), 0).unwrap();
        let mut t1 = BackboneNode::new(bus.endpoint(), 1).unwrap();
        let mut t2 = BackboneNode::new(bus.endpoint(), 2).unwrap();
        let mut rogue = bus.endpoint();
        t0.send(1, 0x10, 3, &[1, -2]).unwrap();
        t0.send(BROADCAST, 0x11, 3, &[42]).unwrap();
        // Addressed to tile 1 but with an odd payload: counted and dropped.
        let bad = CanFrame::new(CanId::Extended(1), &[1, 2, 3]).unwrap();
        rogue.send(&bad).unwrap();
        bus.run_until_idle();
        assert!(t1.has_msg().unwrap());
        let m = t1.recv().unwrap().unwrap();
        assert_eq!((m.id.source, m.id.msg_type, m.values), (0, 0x10, vec![1, -2]));
        assert_eq!(t1.recv().unwrap().unwrap().values, vec![42]);
        assert_eq!(t1.recv().unwrap(), None);
        assert_eq!(t1.undecodable(), 1);
        // Tile 2 only sees the broadcast.
        assert_eq!(t2.recv().unwrap().unwrap().id.msg_type, 0x11);
        assert_eq!(t2.recv().unwrap(), None);
        assert!(t0.send(1, 0, 8, &[]).is_err());
        assert!(t0.send(1, 0, 0, &[1, 2, 3, 4, 5]).is_err());
        assert!(BackboneNode::new(bus.endpoint(), 511).is_err());
    }

    #[test]
    fn repeats_of_a_skipped_type_are_not_delivered_and_changes_are() {
        let bus = SimBus::new("backbone", SimBusConfig::default()).unwrap();
        let mut t0 = BackboneNode::new(bus.endpoint(), 0).unwrap();
        let mut t1 = BackboneNode::new(bus.endpoint(), 1).unwrap();
        let mut t2 = BackboneNode::new(bus.endpoint(), 2).unwrap();
        t2.skip_repeats(10);
        let heard = |t2: &mut BackboneNode<SimEndpoint>| {
            bus.run_until_idle();
            let mut got = Vec::new();
            while let Some(m) = t2.recv().unwrap() {
                got.push((m.id.source, m.id.msg_type, m.values));
            }
            got
        };
        // The first of each source comes through; so does another type, repeated or not.
        t0.send(BROADCAST, 10, 3, &[1, 2]).unwrap();
        t1.send(BROADCAST, 10, 3, &[1, 2]).unwrap();
        t0.send(BROADCAST, 11, 3, &[5]).unwrap();
        t0.send(BROADCAST, 11, 3, &[5]).unwrap();
        assert_eq!(heard(&mut t2), [(0, 10, vec![1, 2]), (1, 10, vec![1, 2]), (0, 11, vec![5]), (0, 11, vec![5])]);
        // A repeat is skipped, a change comes, and going back to the old values is a change.
        t0.send(BROADCAST, 10, 3, &[1, 2]).unwrap();
        t0.send(BROADCAST, 10, 3, &[1, 3]).unwrap();
        t0.send(BROADCAST, 10, 3, &[1, 2]).unwrap();
        assert_eq!(heard(&mut t2), [(0, 10, vec![1, 3]), (0, 10, vec![1, 2])]);
        assert_eq!(t2.repeats_skipped(), 1);
        // Asking again forgets what came; delivering everything again stops skipping.
        t2.skip_repeats(10);
        t1.send(BROADCAST, 10, 3, &[1, 2]).unwrap();
        t1.send(BROADCAST, 10, 3, &[1, 2]).unwrap();
        assert_eq!(heard(&mut t2), [(1, 10, vec![1, 2])]);
        t2.deliver_repeats();
        t1.send(BROADCAST, 10, 3, &[1, 2]).unwrap();
        assert_eq!(heard(&mut t2), [(1, 10, vec![1, 2])]);
        // Tile 1 asked for nothing: it hears every repeat.
        let mut n = 0;
        while t1.recv().unwrap().is_some() {
            n += 1;
        }
        assert_eq!(n, 6);
    }
}
