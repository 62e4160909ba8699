//! Any bytes through every image decoder: `cargo +nightly fuzz run decode_image`.
#![no_main]

libfuzzer_sys::fuzz_target!(|data: &[u8]| {
    let _ = candela_image::io::decode(data);
});
