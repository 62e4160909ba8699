//! Conformance helper for the Radiance format (used by `conformance/test_radiance.py`):
//!
//! `rgbe_tool decode IN.hdr OUT.f32` writes the decoded pixels as raw little-endian f32
//! RGB, top row first, and prints `width height exposure format`.
//!
//! `rgbe_tool roundtrip IN.hdr OUT.hdr` decodes and re-encodes in memory (benchmark).
//!
//! `rgbe_tool encode IN.f32 WIDTH HEIGHT OUT.hdr [flat|old|rle] [ORIENTATION 0-7] [xyz]`
//! writes raw top-down RGB floats as a Radiance picture; ORIENTATION bits are
//! 1 = X major, 2 = major axis positive, 4 = minor axis positive (0 is `-Y N +X M`... with
//! the standard `-Y N +X M` being 4).

use candela_image::radiance::{self, Encoding, Orientation, WriteOptions};
use candela_image::{Channels, Colorimetry, Image};

fn fail(msg: String) -> ! {
    eprintln!("rgbe_tool: {msg}");
    std::process::exit(2)
}

fn main() {
    let a: Vec<String> = std::env::args().collect();
    match a.get(1).map(String::as_str) {
        Some("decode") if a.len() == 4 => {
            let bytes = std::fs::read(&a[2]).unwrap_or_else(|e| fail(format!("{}: {e}", a[2])));
            let (img, info) = radiance::decode(&bytes).unwrap_or_else(|e| fail(format!("{}: {e}", a[2])));
            let raw: Vec<u8> = img.data().iter().flat_map(|v| v.to_le_bytes()).collect();
            std::fs::write(&a[3], raw).unwrap_or_else(|e| fail(format!("{}: {e}", a[3])));
            println!("{} {} {} {:?} {:?}", img.width(), img.height(), img.exposure, info.format, info.encoding);
        }
        Some("roundtrip") if a.len() == 4 => {
            // Benchmark: read the file, decode, encode, write; prints the seconds taken.
            let t = std::time::Instant::now();
            let bytes = std::fs::read(&a[2]).unwrap_or_else(|e| fail(format!("{}: {e}", a[2])));
            let t_read = t.elapsed().as_secs_f64();
            let (img, _) = radiance::decode(&bytes).unwrap_or_else(|e| fail(format!("{}: {e}", a[2])));
            let t_decode = t.elapsed().as_secs_f64();
            let out = radiance::encode(&img, &WriteOptions::default()).unwrap_or_else(|e| fail(e.to_string()));
            let t_encode = t.elapsed().as_secs_f64();
            std::fs::write(&a[3], out).unwrap_or_else(|e| fail(format!("{}: {e}", a[3])));
            let total = t.elapsed().as_secs_f64();
            println!("{total}");
            eprintln!(
                "read {t_read:.3} s, decode {:.3} s, encode {:.3} s, write {:.3} s",
                t_decode - t_read,
                t_encode - t_decode,
                total - t_encode
            );
        }
        Some("encode") if a.len() >= 6 => {
            let bytes = std::fs::read(&a[2]).unwrap_or_else(|e| fail(format!("{}: {e}", a[2])));
            let w: u32 = a[3].parse().unwrap_or_else(|_| fail("WIDTH".into()));
            let h: u32 = a[4].parse().unwrap_or_else(|_| fail("HEIGHT".into()));
            let data: Vec<f32> = bytes.chunks_exact(4).map(|c| f32::from_le_bytes([c[0], c[1], c[2], c[3]])).collect();
            let mut img = Image::from_data(w, h, Channels::Rgb, data).unwrap_or_else(|e| fail(e.to_string()));
            let encoding = match a.get(6).map(String::as_str) {
                None | Some("rle") => Encoding::NewRle,
                Some("flat") => Encoding::Flat,
                Some("old") => Encoding::OldRle,
                Some(o) => fail(format!("unknown encoding {o}")),
            };
            let bits: u8 = a.get(7).map_or(4, |s| s.parse().unwrap_or_else(|_| fail("ORIENTATION".into())));
            if a.get(8).map(String::as_str) == Some("xyz") {
                img.colorimetry = Colorimetry::Xyz;
            }
            let opts = WriteOptions {
                encoding,
                orientation: Orientation {
                    x_major: bits & 1 != 0,
                    major_positive: bits & 2 != 0,
                    minor_positive: bits & 4 != 0,
                },
                software: String::new(),
            };
            let out = radiance::encode(&img, &opts).unwrap_or_else(|e| fail(e.to_string()));
            std::fs::write(&a[5], out).unwrap_or_else(|e| fail(format!("{}: {e}", a[5])));
        }
        _ => fail("usage: rgbe_tool decode IN.hdr OUT.f32 | encode IN.f32 W H OUT.hdr [flat|old|rle] [0-7] [xyz]".into()),
    }
}
