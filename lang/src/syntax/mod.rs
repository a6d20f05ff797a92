//! Concrete syntax: the logos token stream, the fast hand-written parser over it, and the pest
//! parser (the reference and the error path).

mod descent;
mod hints;
pub mod lexer;
pub mod parser;
mod pest_errors;
mod pest_tree;
mod pratt;

pub use parser::{parse_expr, parse_file, unescape};
#[doc(hidden)]
pub use parser::{parse_expr_fast, parse_expr_pest, parse_file_fast, parse_file_pest};
