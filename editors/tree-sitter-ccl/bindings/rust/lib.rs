//! The tree-sitter grammar of CCL, the guarded-command Computation and Control Language.
//!
//! [`LANGUAGE`] is the parser, for a [`tree_sitter::Parser`]; [`HIGHLIGHTS_QUERY`],
//! [`LOCALS_QUERY`] and [`INDENTS_QUERY`] are the queries editors read (written with Helix's
//! capture names). The grammar itself is `grammar.js`; `src/parser.c` is generated from it by
//! the tree-sitter CLI (see the README).
//!
//! ```
//! let mut parser = tree_sitter::Parser::new();
//! parser.set_language(&tree_sitter_ccl::LANGUAGE.into()).expect("the ABI is supported");
//! let tree = parser.parse("program main() := { x := 0; x < 3 : { x := x + 1 } };", None).unwrap();
//! assert!(!tree.root_node().has_error());
//! assert_eq!(tree.root_node().child(0).unwrap().kind(), "program_declaration");
//! ```
//!
//! [`tree_sitter::Parser`]: https://docs.rs/tree-sitter/latest/tree_sitter/struct.Parser.html

use tree_sitter_language::LanguageFn;

unsafe extern "C" {
    fn tree_sitter_ccl() -> *const ();
}

/// The tree-sitter [`LanguageFn`] of CCL (convert it with `.into()` into a
/// `tree_sitter::Language`).
// SAFETY: `tree_sitter_ccl` is the language function of the generated parser compiled by
// build.rs; it takes no argument and returns a pointer to a static `TSLanguage`.
pub const LANGUAGE: LanguageFn = unsafe { LanguageFn::from_raw(tree_sitter_ccl) };

/// The node types of the grammar (`src/node-types.json`).
pub const NODE_TYPES: &str = include_str!("../../src/node-types.json");

/// The syntax highlighting query (`queries/highlights.scm`).
pub const HIGHLIGHTS_QUERY: &str = include_str!("../../queries/highlights.scm");

/// The local-scopes query (`queries/locals.scm`): uses of parameters and bound names are
/// coloured as their definitions.
pub const LOCALS_QUERY: &str = include_str!("../../queries/locals.scm");

/// The indentation query (`queries/indents.scm`, Helix's captures).
pub const INDENTS_QUERY: &str = include_str!("../../queries/indents.scm");
