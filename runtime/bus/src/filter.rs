//! Receive filters as id/mask pairs, with SocketCAN's matching rule.

use crate::frame::{CAN_EFF_FLAG, CAN_ERR_FLAG, CanFrame, MAX_EXTENDED_ID};

/// One receive filter: a frame passes when `frame.canid() & mask == id & mask`, as in SocketCAN
/// (`struct can_filter`). `id` and `mask` are Linux `canid_t` values, so they may include the
/// EFF/RTR flag bits to match on frame type. With `inverted`, the filter passes the frames that
/// do *not* match (SocketCAN's `CAN_INV_FILTER`).
///
/// A list of filters passes a frame when any filter passes it; an empty list passes everything.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub struct CanFilter {
    /// Identifier (with optional flag bits) to compare against.
    pub id: u32,
    /// Which bits of the identifier and flags take part in the comparison.
    pub mask: u32,
    /// Pass the frames that do not match instead.
    pub inverted: bool,
}

impl CanFilter {
    /// A filter passing `(canid & mask) == (id & mask)`.
    pub fn new(id: u32, mask: u32) -> Self {
        CanFilter { id, mask, inverted: false }
    }

    /// Exactly one standard identifier (data or remote frames), never extended ones.
    pub fn standard(id: u16) -> Self {
        CanFilter::new(u32::from(id), CAN_EFF_FLAG | 0x7FF)
    }

    /// Exactly one extended identifier (data or remote frames).
    pub fn extended(id: u32) -> Self {
        CanFilter::new(CAN_EFF_FLAG | (id & MAX_EXTENDED_ID), CAN_EFF_FLAG | MAX_EXTENDED_ID)
    }

    /// The same filter with the sense reversed.
    pub fn invert(self) -> Self {
        CanFilter { inverted: !self.inverted, ..self }
    }

    /// Whether this filter passes `frame`.
    pub fn matches(&self, frame: &CanFrame) -> bool {
        let hit = (frame.canid() & self.mask) == (self.id & self.mask);
        hit != self.inverted
    }

    /// The filter as SocketCAN's `(can_id, can_mask)` pair, with `CAN_INV_FILTER` folded in.
    pub fn to_socketcan(&self) -> (u32, u32) {
        // SocketCAN reuses the ERR flag bit position in a filter id to mean "inverted".
        let id = if self.inverted { self.id | CAN_ERR_FLAG } else { self.id & !CAN_ERR_FLAG };
        (id, self.mask)
    }
}

/// Whether a filter list passes a frame: any filter passing it, or no filters at all.
pub fn passes(filters: &[CanFilter], frame: &CanFrame) -> bool {
    filters.is_empty() || filters.iter().any(|f| f.matches(frame))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::frame::CanId;

    fn data(id: CanId) -> CanFrame {
        CanFrame::new(id, &[1]).unwrap()
    }

    #[test]
    fn standard_filter_matches_only_that_id() {
        let f = CanFilter::standard(0x123);
        assert!(f.matches(&data(CanId::Standard(0x123))));
        assert!(!f.matches(&data(CanId::Standard(0x124))));
        // Same low bits but extended: must not pass a standard filter.
        assert!(!f.matches(&data(CanId::Extended(0x123))));
        assert!(f.matches(&CanFrame::remote(CanId::Standard(0x123), 2).unwrap()));
    }

    #[test]
    fn masks_select_groups_and_inversion_flips() {
        // Everything with function 0x2 (position reports 0x2xx).
        let reports = CanFilter::new(0x200, CAN_EFF_FLAG | 0x700);
        assert!(reports.matches(&data(CanId::Standard(0x215))));
        assert!(!reports.matches(&data(CanId::Standard(0x715))));
        assert!(reports.invert().matches(&data(CanId::Standard(0x715))));
    }

    #[test]
    fn empty_list_passes_all_and_lists_are_unions() {
        let f = data(CanId::Standard(0x42));
        assert!(passes(&[], &f));
        assert!(!passes(&[CanFilter::standard(0x41)], &f));
        assert!(passes(&[CanFilter::standard(0x41), CanFilter::standard(0x42)], &f));
    }

    #[test]
    fn socketcan_pair_carries_inversion_bit() {
        let f = CanFilter::standard(0x10);
        assert_eq!(f.to_socketcan(), (0x10, CAN_EFF_FLAG | 0x7FF));
        assert_eq!(f.invert().to_socketcan().0, 0x10 | CAN_ERR_FLAG);
    }
}
