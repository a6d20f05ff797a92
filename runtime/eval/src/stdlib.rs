//! The bundled `.ccl` libraries (found by `include` after the search path).

/// `(name, text)` of every bundled library.
pub const FILES: &[(&str, &str)] = &[
    ("standard.ccl", include_str!("../../../stdlib/standard.ccl")),
    ("math.ccl", include_str!("../../../stdlib/math.ccl")),
    ("udp.ccl", include_str!("../../../stdlib/udp.ccl")),
    ("testbed.ccl", include_str!("../../../stdlib/testbed.ccl")),
    ("arm.ccl", include_str!("../../../stdlib/arm.ccl")),
    ("bus.ccl", include_str!("../../../stdlib/bus.ccl")),
];

/// Extra bundled libraries registered by other crates (the testbed's bindings).
pub fn lookup(name: &str, extra: &[(&'static str, &'static str)]) -> Option<(&'static str, &'static str)> {
    FILES.iter().chain(extra.iter()).find(|(n, _)| *n == name).copied()
}
