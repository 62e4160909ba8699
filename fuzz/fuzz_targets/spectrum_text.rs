//! Any text through the spectrum reader: `cargo +nightly fuzz run spectrum_text`.
#![no_main]

libfuzzer_sys::fuzz_target!(|data: &[u8]| {
    if let Ok(text) = std::str::from_utf8(data) {
        let _ = candela_color::spectrum_csv::parse_spectrum_text(text);
    }
});
