//! Parse + type-check throughput (`ccl check`'s work) on generated CCL: copies of
//! `scripts/bench/parse/block.ccl.txt`, the same text `scripts/compare.sh` generates.
//! Run with `cargo bench --bench check`; divan reports bytes per second.

use ccl_runtime::check::check_text;
use ccl_runtime::session::SessionOptions;

fn main() {
    divan::main();
}

/// `include standard` then `blocks` copies of the block template (see gen.py).
fn generated(blocks: usize) -> String {
    let template = include_str!("../scripts/bench/parse/block.ccl.txt");
    let mut text = String::from("include standard\n\n");
    for i in 0..blocks {
        let m = (i * 37) % 101 + 3;
        text.push_str(&template.replace("@I@", &i.to_string()).replace("@M@", &m.to_string()));
    }
    text
}

/// 24 lines per block: 100 blocks = 2.4k lines, 1000 blocks = 24k lines.
#[divan::bench(args = [100, 1000], sample_count = 10)]
fn check(bencher: divan::Bencher, blocks: usize) {
    let text = generated(blocks);
    let opts = SessionOptions::default();
    let c = check_text("big.ccl", "big.ccl", text.as_str(), &opts, false);
    assert!(c.diagnostics.is_empty(), "generated CCL has errors: {:?}", c.diagnostics.first().map(|d| &d.message));
    bencher
        .counter(divan::counter::BytesCount::new(text.len()))
        .bench_local(|| check_text("big.ccl", "big.ccl", text.as_str(), &opts, false).diagnostics.len());
}
