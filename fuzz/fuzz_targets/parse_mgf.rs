//! Any text through the MGF 1.1 parser with entity reduction to faces (the statistics
//! handler of `candela mgf stats`): `cargo +nightly fuzz run parse_mgf`.
//!
//! Includes (`i file`) are resolved against the current directory: run the fuzzer from an
//! empty one so that only the text under test is read. Curved surfaces are cut into two
//! segments per quarter circle (as in the crate's mutation test) to keep each input fast;
//! the reduction code is the same for any count.
#![no_main]

use candela_scene::mgf::{Parser, Stats};

libfuzzer_sys::fuzz_target!(|data: &[u8]| {
    let text = String::from_utf8_lossy(data);
    let mut p = Parser::new(Stats::new(true));
    p.nqcdivs = 2;
    let _ = p.load_str("fuzz.mgf", &text);
});
