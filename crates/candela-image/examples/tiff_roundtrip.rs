//! Raw float <-> TIFF converter for the conformance suite (`conformance/test_tiff.py`),
//! which checks `candela_image::tiff` against libtiff's tools and tifffile.
//!
//! ```text
//! tiff_roundtrip encode --width W --height H [--channels rgb|rgba|y]
//!     [--colorimetry xyz|srgb|radiance|aces] [--stonits S]
//!     [--encoding logluv32|logluv24|logl16|float32|uint16|uint8] [--big-endian]
//!     [--rows-per-strip N] IN.f32 OUT.tif
//! tiff_roundtrip decode IN.tif OUT.f32
//! tiff_roundtrip time IN.tif OUT.tif
//! ```
//!
//! `time` (benchmark) reads IN.tif, decodes it to floats, encodes them as 32-bit LogLuv
//! and writes OUT.tif, and prints the seconds of each step as JSON.
//!
//! Raw files are little-endian f32 values, interleaved, top row first, no header. `decode`
//! prints one JSON line describing the image and the file (encoding, compression, ...).

use std::process::ExitCode;

use candela_image::tiff::{self, ByteOrder, TiffEncoding, TiffWriteOptions};
use candela_image::{Channels, Colorimetry, Image};

fn usage() -> String {
    "usage: tiff_roundtrip encode --width W --height H [--channels rgb|rgba|y] \
     [--colorimetry xyz|srgb|radiance|aces] [--stonits S] \
     [--encoding logluv32|logluv24|logl16|float32|uint16|uint8] [--big-endian] \
     [--rows-per-strip N] IN.f32 OUT.tif\n       tiff_roundtrip decode IN.tif OUT.f32\n       \
     tiff_roundtrip time IN.tif OUT.tif"
        .into()
}

fn encode(args: &[String]) -> Result<(), String> {
    let (mut width, mut height) = (None, None);
    let mut channels = Channels::Rgb;
    let mut colorimetry = Colorimetry::srgb();
    let mut stonits = None;
    let mut opts = TiffWriteOptions::default();
    let mut files = Vec::new();
    let mut it = args.iter();
    while let Some(a) = it.next() {
        let mut value = || it.next().cloned().ok_or(format!("{a} needs a value"));
        match a.as_str() {
            "--width" => width = Some(value()?.parse::<u32>().map_err(|e| e.to_string())?),
            "--height" => height = Some(value()?.parse::<u32>().map_err(|e| e.to_string())?),
            "--channels" => {
                channels = match value()?.as_str() {
                    "rgb" => Channels::Rgb,
                    "rgba" => Channels::Rgba,
                    "y" => Channels::Y,
                    c => return Err(format!("unknown channels '{c}'")),
                }
            }
            "--colorimetry" => {
                colorimetry = match value()?.as_str() {
                    "xyz" => Colorimetry::Xyz,
                    "srgb" => Colorimetry::srgb(),
                    "radiance" => Colorimetry::radiance(),
                    "aces" => Colorimetry::from_space(&candela_color::RgbSpace::aces_ap0()),
                    c => return Err(format!("unknown colorimetry '{c}'")),
                }
            }
            "--stonits" => stonits = Some(value()?.parse::<f64>().map_err(|e| e.to_string())?),
            "--encoding" => {
                opts.encoding = match value()?.as_str() {
                    "logluv32" => TiffEncoding::LogLuv32,
                    "logluv24" => TiffEncoding::LogLuv24,
                    "logl16" => TiffEncoding::LogL16,
                    "float32" => TiffEncoding::Float32,
                    "uint16" => TiffEncoding::Uint16,
                    "uint8" => TiffEncoding::Uint8,
                    e => return Err(format!("unknown encoding '{e}'")),
                }
            }
            "--big-endian" => opts.byte_order = ByteOrder::BigEndian,
            "--rows-per-strip" => {
                opts.rows_per_strip = Some(value()?.parse::<u32>().map_err(|e| e.to_string())?)
            }
            f if !f.starts_with("--") => files.push(f.to_string()),
            f => return Err(format!("unknown option {f}")),
        }
    }
    let (Some(w), Some(h), [input, output]) = (width, height, files.as_slice()) else {
        return Err(usage());
    };
    let raw = std::fs::read(input).map_err(|e| format!("{input}: {e}"))?;
    let data: Vec<f32> = raw
        .chunks_exact(4)
        .map(|b| f32::from_le_bytes([b[0], b[1], b[2], b[3]]))
        .collect();
    let mut img = Image::from_data(w, h, channels, data).map_err(|e| e.to_string())?;
    img.colorimetry = colorimetry;
    if let Some(s) = stonits {
        img.photometric_scale = s;
    }
    let bytes = tiff::encode(&img, &opts).map_err(|e| e.to_string())?;
    std::fs::write(output, bytes).map_err(|e| format!("{output}: {e}"))
}

fn decode(args: &[String]) -> Result<(), String> {
    let [input, output] = args else {
        return Err(usage());
    };
    let bytes = std::fs::read(input).map_err(|e| format!("{input}: {e}"))?;
    let (img, info) = tiff::decode(&bytes).map_err(|e| e.in_file(input).to_string())?;
    let raw: Vec<u8> = img.data().iter().flat_map(|v| v.to_le_bytes()).collect();
    std::fs::write(output, raw).map_err(|e| format!("{output}: {e}"))?;
    let colorimetry = match img.colorimetry {
        Colorimetry::Xyz => serde_json::json!("xyz"),
        Colorimetry::Rgb { primaries, white } => {
            serde_json::json!({"primaries": primaries, "white": white})
        }
    };
    let line = serde_json::json!({
        "width": img.width(),
        "height": img.height(),
        "channels": format!("{:?}", img.channels()).to_lowercase(),
        "encoding": format!("{:?}", info.encoding),
        "compression": format!("{:?}", info.compression),
        "byte_order": format!("{:?}", info.byte_order),
        "sgilog_data_format": info.sgilog_data_format.map(|f| format!("{f:?}")),
        "stonits": info.stonits,
        "photometric_scale": img.photometric_scale,
        "colorimetry": colorimetry,
        "orientation": info.orientation,
        "rows_per_strip": info.rows_per_strip,
        "planar_separate": info.planar_separate,
    });
    println!("{line}");
    Ok(())
}

fn time(args: &[String]) -> Result<(), String> {
    let [input, output] = args else {
        return Err(usage());
    };
    let t = std::time::Instant::now();
    let bytes = std::fs::read(input).map_err(|e| format!("{input}: {e}"))?;
    let t_read = t.elapsed().as_secs_f64();
    let (img, _) = tiff::decode(&bytes).map_err(|e| e.in_file(input).to_string())?;
    let t_decode = t.elapsed().as_secs_f64();
    let opts = TiffWriteOptions {
        encoding: TiffEncoding::LogLuv32,
        ..TiffWriteOptions::default()
    };
    let out = tiff::encode(&img, &opts).map_err(|e| e.to_string())?;
    let t_encode = t.elapsed().as_secs_f64();
    std::fs::write(output, out).map_err(|e| format!("{output}: {e}"))?;
    let t_write = t.elapsed().as_secs_f64();
    let line = serde_json::json!({
        "read": t_read,
        "decode": t_decode - t_read,
        "encode": t_encode - t_decode,
        "write": t_write - t_encode,
    });
    println!("{line}");
    // The pictures are not freed one by one: the process ends here.
    std::mem::forget(img);
    Ok(())
}

fn main() -> ExitCode {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let result = match args.first().map(String::as_str) {
        Some("encode") => encode(&args[1..]),
        Some("decode") => decode(&args[1..]),
        Some("time") => time(&args[1..]),
        _ => Err(usage()),
    };
    match result {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("tiff_roundtrip: {e}");
            ExitCode::FAILURE
        }
    }
}
