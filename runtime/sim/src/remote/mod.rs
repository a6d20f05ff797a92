//! Tiles as processes of their own, as on the real testbed where every tile computer runs its
//! own copy of the tile program: `ccl world` runs the physical world (cradles, lifts, feeders,
//! the arms and their buses, the backbone, faults) and `ccl tile` one tile's program, which
//! calls its bindings in the world over TCP ([`wire`]).
//!
//! With the lockstep clock the world steps the tile processes one after another in tile-id
//! order, exactly as `ccl sim` steps its runtimes, so the run is `ccl sim`'s, byte for byte.

pub mod children;
pub mod connection;
pub mod tile_proc;
pub mod wire;
pub mod world;

/// A digest of a tile program's sources (FNV-1a over the texts), so that the world refuses a
/// tile process that runs another program than its own.
pub fn program_digest(program: &crate::tile::ProgramSource) -> Result<String, String> {
    let mut h: u64 = 0xcbf2_9ce4_8422_2325;
    let mut eat = |bytes: &[u8]| {
        for b in bytes {
            h = (h ^ *b as u64).wrapping_mul(0x100_0000_01b3);
        }
    };
    match program {
        crate::tile::ProgramSource::Bundled => {
            for (name, text) in crate::tile::BUNDLED {
                eat(name.as_bytes());
                eat(text.as_bytes());
            }
        }
        crate::tile::ProgramSource::File(p) => {
            let text =
                std::fs::read(p).map_err(|e| format!("cannot read '{}': {}", p.display(), ccl_bus::io_reason(&e)))?;
            eat(&text);
        }
    }
    Ok(format!("{h:016x}"))
}
