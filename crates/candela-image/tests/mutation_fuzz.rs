//! Mutation fuzzing of every decoder through `io::decode`: tens of thousands of mutated
//! copies of valid files (bytes flipped, runs of bytes overwritten, truncations, sizes
//! rewritten) with a fixed seed. The property: decoding returns Ok or a typed error —
//! never a panic, never an unbounded allocation (sizes above the limits are refused
//! before allocating). `fuzz/` has cargo-fuzz targets for longer runs.

use candela_image::io::{self, Format, WriteSpec};
use candela_image::{Channels, Colorimetry, Image};

/// A small xorshift generator: deterministic, no dependency.
struct Rng(u64);

impl Rng {
    fn next(&mut self) -> u64 {
        self.0 ^= self.0 << 13;
        self.0 ^= self.0 >> 7;
        self.0 ^= self.0 << 17;
        self.0
    }

    fn below(&mut self, n: usize) -> usize {
        (self.next() % n.max(1) as u64) as usize
    }
}

fn sample_image(w: u32, h: u32) -> Image {
    let mut data = Vec::new();
    for y in 0..h {
        for x in 0..w {
            let v = (x as f32 + 1.0) * 0.37 * 10f32.powi((y % 5) as i32 - 2);
            data.extend_from_slice(&[v, v * 0.5, if x < w / 2 { 0.25 } else { v * 2.0 }]);
        }
    }
    Image::from_data(w, h, Channels::Rgb, data).unwrap()
}

/// Valid files to mutate: every format and encoding `io` can write.
fn corpus() -> Vec<(String, Vec<u8>)> {
    let img = sample_image(41, 7);
    let mut xyz = img.clone();
    xyz.convert_colorimetry(Colorimetry::Xyz).unwrap();
    let mut files = Vec::new();
    for (name, image, spec) in [
        (
            "rle.hdr",
            &img,
            WriteSpec {
                format: Format::Radiance,
                ..Default::default()
            },
        ),
        (
            "flat.hdr",
            &img,
            WriteSpec {
                format: Format::Radiance,
                compression: Some("flat".into()),
                ..Default::default()
            },
        ),
        (
            "old.hdr",
            &img,
            WriteSpec {
                format: Format::Radiance,
                compression: Some("old".into()),
                ..Default::default()
            },
        ),
        (
            "xyze.hdr",
            &xyz,
            WriteSpec {
                format: Format::Radiance,
                ..Default::default()
            },
        ),
    ] {
        files.push((name.to_string(), io::encode(image, &spec).unwrap()));
    }
    for (name, format, compression) in [
        ("logluv32.tif", Format::Tiff, "logluv"),
        ("logluv24.tif", Format::Tiff, "logluv24"),
        ("float.tif", Format::Tiff, "float"),
        ("uint16.tif", Format::Tiff, "uint16"),
        ("zip.exr", Format::OpenExr, "float-zip"),
        ("piz.exr", Format::OpenExr, "half-piz"),
        ("rle.exr", Format::OpenExr, "half-rle"),
        ("little.pfm", Format::Pfm, "little"),
        ("big.pfm", Format::Pfm, "big"),
        ("a.png", Format::Png, "16"),
    ] {
        let spec = WriteSpec {
            format,
            compression: Some(compression.into()),
            ..Default::default()
        };
        files.push((name.to_string(), io::encode(&img, &spec).unwrap()));
    }
    let grey = Image::from_data(
        13,
        5,
        Channels::Y,
        (0..65).map(|i| i as f32 * 0.1).collect(),
    )
    .unwrap();
    let spec = WriteSpec {
        format: Format::Tiff,
        compression: Some("logl16".into()),
        ..Default::default()
    };
    files.push(("logl16.tif".into(), io::encode(&grey, &spec).unwrap()));
    let jpeg = WriteSpec {
        format: Format::Jpeg,
        ..Default::default()
    };
    files.push(("a.jpg".into(), io::encode(&img, &jpeg).unwrap()));
    files
}

fn mutate(rng: &mut Rng, good: &[u8]) -> Vec<u8> {
    let mut b = good.to_vec();
    match rng.below(6) {
        0 => {
            for _ in 0..1 + rng.below(8) {
                let i = rng.below(b.len());
                b[i] = rng.next() as u8;
            }
        }
        1 => b.truncate(rng.below(b.len())),
        2 => {
            // Overwrite a run with one value (long RLE runs, zero fields).
            let i = rng.below(b.len());
            let n = rng.below(64).min(b.len() - i);
            let v = rng.next() as u8;
            b[i..i + n].fill(v);
        }
        3 => {
            // Rewrite decimal numbers in the text part (sizes, exposures).
            let text_end = b.iter().position(|&c| c == 0).unwrap_or(b.len()).min(200);
            let s = String::from_utf8_lossy(&b[..text_end]).into_owned();
            let big = ["0", "-1", "99999999", "4294967296", "1e308", "nan"][rng.below(6)];
            let replaced = s.replacen(|c: char| c.is_ascii_digit(), big, 1);
            let mut out = replaced.into_bytes();
            out.extend_from_slice(&b[text_end..]);
            b = out;
        }
        4 => {
            // Insert random bytes.
            let i = rng.below(b.len());
            let extra: Vec<u8> = (0..1 + rng.below(16)).map(|_| rng.next() as u8).collect();
            b.splice(i..i, extra);
        }
        _ => {
            // Duplicate a slice (repeated headers, runs).
            let i = rng.below(b.len());
            let n = rng.below(32).min(b.len() - i);
            let chunk = b[i..i + n].to_vec();
            b.splice(i..i, chunk);
        }
    }
    b
}

#[test]
fn decoders_survive_mutated_files() {
    const PER_FILE: usize = 20_000;
    let mut rng = Rng(0x5eed_cafe_f00d_1234);
    for (name, good) in corpus() {
        assert!(
            io::decode(&good).is_ok(),
            "{name} must decode before mutation"
        );
        let (mut ok, mut err) = (0, 0);
        for _ in 0..PER_FILE {
            let bytes = mutate(&mut rng, &good);
            match io::decode(&bytes) {
                Ok(d) => {
                    ok += 1;
                    assert!(d.image.width() > 0 && d.image.height() > 0);
                }
                Err(e) => {
                    err += 1;
                    assert!(!e.message.is_empty(), "{name}: empty error message");
                }
            }
        }
        assert_eq!(ok + err, PER_FILE, "{name}");
    }
}
