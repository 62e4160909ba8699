//! Any bytes through the 8/16-bit reader, seeded with JPEG files (APP segments, Exif):
//! `cargo +nightly fuzz run decode_jpeg`.
#![no_main]

libfuzzer_sys::fuzz_target!(|data: &[u8]| {
    let _ = candela_image::ldr::decode(data);
});
