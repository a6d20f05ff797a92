//! Compiles the generated parser (`src/parser.c`, checked in so that building needs no
//! tree-sitter CLI) into the crate.

fn main() {
    let src_dir = std::path::Path::new("src");
    let parser = src_dir.join("parser.c");
    println!("cargo:rerun-if-changed={}", parser.display());
    cc::Build::new()
        .std("c11")
        .include(src_dir)
        // Generated code: its warnings (unused parameters and the like) are not ours to fix.
        .warnings(false)
        .file(&parser)
        .compile("tree-sitter-ccl");
}
