//! Hindley-Milner type inference with the reference's rules: integer/real unification,
//! polymorphic globals, monomorphic locals, records with rows, natives instantiated per call,
//! shared variables and program arguments unified across compositions.

pub mod arena;
pub mod checker;
pub mod display;
pub mod errors;
pub mod expr;
pub mod program;
pub mod shape;
pub mod suggest;

pub use arena::{Node, TypeArena, TypeId, VarKind};
pub use checker::{
    Checker, CheckerSnapshot, ExternalSig, GlobalId, GlobalInfo, GlobalKind, ProgramId, StmtOutcome, fun_as_lambda,
};
pub use display::{TypeNamer, show_type};
pub use program::{AtomicProg, Export, ProgNode, ProgramInfo, atomic_locals};
pub use shape::Shape;
pub use suggest::closest;
