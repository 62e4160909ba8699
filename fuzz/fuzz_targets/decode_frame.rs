//! Any bytes as one exposure of a bracket (8/16-bit PNG, JPEG or integer TIFF decoded to
//! codes, Exif read): `cargo +nightly fuzz run decode_frame`.
#![no_main]

use std::path::Path;

libfuzzer_sys::fuzz_target!(|data: &[u8]| {
    let _ = candela_photo::Frame::decode(Path::new("fuzz.png"), data);
});
