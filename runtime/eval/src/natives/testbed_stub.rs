//! Signatures of the host bindings that only exist inside a host, registered as stubs so that
//! `ccl check`, the REPL and the language server accept programs including them:
//!
//! - the `tile` module (declared by `stdlib/testbed.ccl`), real only inside `ccl sim`, which
//!   replaces the stub with its own module (`ccl-sim` tests that its module has exactly the
//!   symbols and arities of [`TILE_SIGNATURES`]);
//! - the `bus` module (declared by `stdlib/bus.ccl`), real in `ccl run --bus URI`, which
//!   replaces the stub with a module attached to that bus.
//!
//! Every stub function fails with a message saying where the real binding lives.

use super::{NativeModule, stub_module};

/// The symbols and arities of the `tile` module (testbed.md section 5).
pub const TILE_SIGNATURES: &[(&str, usize)] = &[
    ("tile_row", 0),
    ("tile_col", 0),
    ("tile_id", 0),
    ("testbed_rows", 0),
    ("testbed_cols", 0),
    ("tile_exists", 2),
    ("grs", 0),
    ("floor", 0),
    ("floors", 0),
    ("preconditions_ok", 0),
    ("now", 0),
    ("rules", 0),
    ("take", 2),
    ("pass", 1),
    ("pass_front", 1),
    ("put_back", 1),
    ("place", 2),
    ("arm_state", 1),
    ("arm_holding", 1),
    ("sense", 1),
    ("lift", 0),
    ("cancel_lift", 0),
    ("lifted", 0),
    ("last_error", 0),
    ("send", 3),
    ("has_msg", 0),
    ("recv", 0),
    ("skip_repeats", 1),
    ("event", 2),
];

/// Why a stub `tile` function fails.
pub const TILE_UNAVAILABLE: &str = "the tile bindings are only available inside `ccl sim`";

/// The symbols and arities of the `bus` module (declared by `stdlib/bus.ccl`).
pub const BUS_SIGNATURES: &[(&str, usize)] =
    &[("send", 3), ("has_msg", 0), ("recv", 0), ("bus_node", 0), ("bus_wait", 1)];

/// Why a stub `bus` function fails.
pub const BUS_UNAVAILABLE: &str = "no bus attached: run with --bus URI";

/// The `tile` module for checking: every call fails with [`TILE_UNAVAILABLE`].
pub fn tile_stub() -> NativeModule {
    stub_module(TILE_SIGNATURES, TILE_UNAVAILABLE)
}

/// The `bus` module when no bus is attached: every call fails with [`BUS_UNAVAILABLE`].
pub fn bus_stub() -> NativeModule {
    stub_module(BUS_SIGNATURES, BUS_UNAVAILABLE)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn stubs_have_every_symbol_and_fail_with_their_reason() {
        for (m, sigs, why) in
            [(tile_stub(), TILE_SIGNATURES, TILE_UNAVAILABLE), (bus_stub(), BUS_SIGNATURES, BUS_UNAVAILABLE)]
        {
            assert_eq!(m.functions.len(), sigs.len(), "duplicate symbols in the table");
            for (name, n) in sigs {
                let def = &m.functions[*name];
                assert_eq!((def.min_args, def.max_args), (*n, Some(*n)));
                let args = vec![crate::value::Value::Int(0); *n];
                assert_eq!((def.func)(&args).err(), Some(super::super::NativeError::msg(why)));
            }
        }
    }
}
