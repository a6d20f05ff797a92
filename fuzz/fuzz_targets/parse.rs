//! Parsing (the descent parser, pest when it gives up) and the pretty printer on what parses.
#![no_main]
use ccl_lang::SourceMap;
use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    let text = ccl_fuzz::text(data);
    ccl_fuzz::on_big_stack(|| {
        let mut map = SourceMap::new();
        let id = map.add("fuzz.ccl", text.clone());
        match ccl_lang::syntax::parse_file(id, &text) {
            Ok(stmts) => {
                for s in &stmts {
                    if let ccl_lang::ast::Stmt::Expr(e) = s {
                        let _ = ccl_lang::pretty::expr_to_string(e);
                    }
                }
            }
            Err(d) => ccl_fuzz::render_checked(&map, &d),
        }
        if let Err(d) = ccl_lang::syntax::parse_expr(id, &text) {
            ccl_fuzz::render_checked(&map, &d);
        }
    });
});
