//! The Factory Floor Testbed simulator (`ccl sim`): structure files, testbed maps, the
//! preconditions, a deterministic world (arms, feeders, cradles, elevators), one CCL runtime
//! per tile with the tile bindings, buses (a backbone and one arm bus per tile, simulated or
//! real), injected faults, and the run's outputs.

pub mod armbus;
pub mod cli;
pub mod clock;
pub mod config;
pub mod diagnosis;
pub mod engine;
pub mod events;
pub mod faults;
pub mod geometry;
pub mod grs;
pub mod hil;
pub mod inspect;
pub mod map;
pub mod natives;
pub mod preconditions;
pub mod remote;
pub mod report;
pub mod segments;
pub mod shared;
pub mod slot;
pub mod summary;
pub mod tile;
pub mod viewer;
pub mod world;
