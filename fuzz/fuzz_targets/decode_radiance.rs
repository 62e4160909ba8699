//! Any bytes through the Radiance RGBE/XYZE reader, whole-file and streaming:
//! `cargo +nightly fuzz run decode_radiance`.
#![no_main]

use candela_image::radiance::{self, StreamEdit, WriteOptions};

libfuzzer_sys::fuzz_target!(|data: &[u8]| {
    let _ = radiance::decode(data);
    // The scanline-at-a-time converter behind `candela convert - -`.
    let _ = radiance::stream_convert(
        data,
        std::io::sink(),
        &StreamEdit::default(),
        &WriteOptions::default(),
    );
});
