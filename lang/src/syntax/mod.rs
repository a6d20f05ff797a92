//! Concrete syntax: the logos token stream and the pest parser.

pub mod lexer;
pub mod parser;
mod pratt;

pub use parser::{parse_expr, parse_file, unescape};
