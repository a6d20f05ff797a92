//! The CCL runtime: compiled evaluation, program composition, schedulers, natives and the
//! bundled standard library. [`session::Session`] is the entry point used by the CLI, the REPL
//! and the simulator.

pub mod budget;
pub mod check;
pub mod compile;
pub mod jit;
pub mod limits;
pub mod list;
pub mod loader;
pub mod machine;
mod memo;
pub mod natives;
pub mod program;
pub mod sched;
pub mod session;
pub mod stdlib;
pub mod symbols;
pub mod trap;
pub mod value;
pub mod value_text;
