//! Any bytes through the portable float map reader: `cargo +nightly fuzz run decode_pfm`.
#![no_main]

libfuzzer_sys::fuzz_target!(|data: &[u8]| {
    let _ = candela_image::pfm::decode(data);
});
