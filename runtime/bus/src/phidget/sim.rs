//! A simulated input board whose states the simulator sets.

use std::sync::{Arc, Mutex};

use super::{DigitalInputs, ELEVATOR_BOTTOM_INPUT, ELEVATOR_TOP_INPUT, PhidgetError, TILE_INPUT_COUNT, cradle_input};

/// Settable inputs. Clones share the states, so the simulator keeps one handle and gives the
/// tile runtime another.
#[derive(Debug, Clone)]
pub struct SimulatedBoard {
    states: Arc<Mutex<Vec<bool>>>,
}

impl Default for SimulatedBoard {
    fn default() -> Self {
        SimulatedBoard::new(TILE_INPUT_COUNT)
    }
}

impl SimulatedBoard {
    /// A board with `count` inputs, all open (false).
    pub fn new(count: usize) -> Self {
        SimulatedBoard { states: Arc::new(Mutex::new(vec![false; count])) }
    }

    fn states(&self) -> std::sync::MutexGuard<'_, Vec<bool>> {
        // Plain booleans cannot be left half-updated, so a poisoned lock is still usable.
        self.states.lock().unwrap_or_else(|p| p.into_inner())
    }

    /// Sets input `index`.
    pub fn set(&self, index: usize, closed: bool) -> Result<(), PhidgetError> {
        let mut s = self.states();
        let count = s.len();
        let slot = s.get_mut(index).ok_or(PhidgetError::NoSuchInput { index, count })?;
        *slot = closed;
        Ok(())
    }

    /// Sets the contact switch of cradle `pos` (1-13).
    pub fn set_cradle(&self, pos: u8, occupied: bool) -> Result<(), PhidgetError> {
        let index = cradle_input(pos)
            .ok_or(PhidgetError::NoSuchInput { index: usize::from(pos).wrapping_sub(1), count: self.count() })?;
        self.set(index, occupied)
    }

    /// Sets the elevator limit switches.
    pub fn set_elevator_limits(&self, top: bool, bottom: bool) -> Result<(), PhidgetError> {
        self.set(ELEVATOR_TOP_INPUT, top)?;
        self.set(ELEVATOR_BOTTOM_INPUT, bottom)
    }

    /// Opens every input (an empty floor, elevator between the limits).
    pub fn clear(&self) {
        self.states().iter_mut().for_each(|s| *s = false);
    }
}

impl DigitalInputs for SimulatedBoard {
    fn count(&self) -> usize {
        self.states().len()
    }

    fn read(&self, index: usize) -> Result<bool, PhidgetError> {
        let s = self.states();
        s.get(index).copied().ok_or(PhidgetError::NoSuchInput { index, count: s.len() })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn clones_share_states_and_ranges_are_checked() {
        let sim = SimulatedBoard::default();
        let tile: Box<dyn DigitalInputs> = Box::new(sim.clone());
        assert_eq!(tile.count(), 16);
        sim.set_cradle(7, true).unwrap();
        assert!(tile.read(6).unwrap());
        assert!(!tile.read(7).unwrap());
        sim.set_elevator_limits(true, false).unwrap();
        assert!(tile.read(13).unwrap());
        assert!(!tile.read(14).unwrap());
        assert_eq!(tile.read(16), Err(PhidgetError::NoSuchInput { index: 16, count: 16 }));
        assert!(sim.set_cradle(0, true).is_err());
        assert_eq!(tile.read(99).unwrap_err().to_string(), "digital input 99 does not exist (the board has 16)");
        sim.clear();
        assert!(!tile.read(6).unwrap());
    }
}
