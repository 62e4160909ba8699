//! Any bytes through the 8/16-bit reader, seeded with PNG files (iCCP, gAMA, cHRM, tEXt
//! chunks): `cargo +nightly fuzz run decode_png`.
#![no_main]

libfuzzer_sys::fuzz_target!(|data: &[u8]| {
    let _ = candela_image::ldr::decode(data);
});
