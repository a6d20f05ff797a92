//! One tile's attachment to the backbone: what the `send`/`has_msg`/`recv` natives need.

use std::collections::VecDeque;
use std::time::Duration;

use super::{BackboneId, BackboneMessage, tile_filters};
use crate::bus::CanBus;
use crate::error::Result;

/// A tile on the backbone bus. It filters for frames addressed to it or broadcast, decodes
/// them, and counts (then drops) frames that do not decode, so a bad frame never stops a tile.
#[derive(Debug)]
pub struct BackboneNode<B: CanBus> {
    bus: B,
    tile: u16,
    inbox: VecDeque<BackboneMessage>,
    undecodable: u64,
}

impl<B: CanBus> BackboneNode<B> {
    /// Attaches tile `tile` (0-510) to `bus`, installing its receive filters.
    pub fn new(mut bus: B, tile: u16) -> Result<Self> {
        // Validates the tile id the same way a message source is validated.
        BackboneId::new(0, 0, tile, 0)?;
        bus.set_filters(&tile_filters(tile))?;
        Ok(BackboneNode { bus, tile, inbox: VecDeque::new(), undecodable: 0 })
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
        while let Some(rx) = self.bus.recv(Some(Duration::ZERO))? {
            match BackboneMessage::from_frame(&rx.frame) {
                Ok(m) if m.id.is_for(self.tile) => self.inbox.push_back(m),
                Ok(_) => {}
                Err(_) => self.undecodable += 1,
            }
        }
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

    /// Frames that reached this tile but did not decode as backbone messages.
    pub fn undecodable(&self) -> u64 {
        self.undecodable
    }

    /// The bus.
    pub fn bus_mut(&mut self) -> &mut B {
        &mut self.bus
    }
}

#[cfg(test)]
mod tests {
    use super::super::BROADCAST;
    use super::*;
    use crate::frame::{CanFrame, CanId};
    use crate::sim::{SimBus, SimBusConfig};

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
}
