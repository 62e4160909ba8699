//! Any bytes through the TIFF reader (LogLuv 32/24, LogL16, float, 8/16-bit integer):
//! `cargo +nightly fuzz run decode_tiff`.
#![no_main]

libfuzzer_sys::fuzz_target!(|data: &[u8]| {
    let _ = candela_image::tiff::decode(data);
});
