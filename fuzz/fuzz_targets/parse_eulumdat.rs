//! Any text through the EULUMDAT (`.ldt`) reader and the candela distribution built from
//! it: `cargo +nightly fuzz run parse_eulumdat`.
#![no_main]

use candela_scene::ies::{dist::Distribution, IesFile};

libfuzzer_sys::fuzz_target!(|data: &[u8]| {
    let text = String::from_utf8_lossy(data);
    if let Ok(f) = IesFile::parse_eulumdat(&text, "fuzz.ldt") {
        let d = Distribution::new(&f);
        let _ = d.total_lumens();
        let _ = d.max_candela();
        for (h, v) in [(0.0, 0.0), (45.0, 30.0), (90.0, 90.0), (200.0, 135.0)] {
            let _ = d.candela(h, v);
        }
        let _ = d.candela_dir([0.3, -0.4, -0.866]);
    }
});
