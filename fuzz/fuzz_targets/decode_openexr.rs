//! Any bytes through the OpenEXR reader: `cargo +nightly fuzz run decode_openexr`.
#![no_main]

libfuzzer_sys::fuzz_target!(|data: &[u8]| {
    let _ = candela_image::openexr::decode(data);
});
