//! Convert between raw float pixels and the OpenEXR, PFM, PNG and JPEG modules, for the
//! conformance suite (`conformance/test_exr_pfm_ldr.py`) and for trying the formats.
//!
//! A raw image is two files: `NAME` with the interleaved little-endian f32 values,
//! top row first, and `NAME.json` with
//! `{"width": W, "height": H, "channels": "rgb" | "rgba" | "y"}` and optionally
//! `"colorimetry"` (`"xyz"` or `{"primaries": [[x, y] x3], "white": [x, y]}`),
//! `"photometric_scale"`, `"exposure"`, `"pixel_aspect"`, `"view"` and `"header"` (a
//! list of lines).
//!
//! ```text
//! format_roundtrip write FORMAT RAW OUT [options]   FORMAT: exr | pfm | png | jpeg
//!     --half                  EXR half samples (default float)
//!     --compression C         EXR none | rle | zips | zip | piz (default zip)
//!     --big-endian            PFM big-endian (default little)
//!     --to-srgb               PFM: convert to sRGB primaries first (default: values unchanged)
//!     --png16                 PNG 16-bit (default 8)
//!     --quality Q             JPEG quality 1..100 (default 90)
//!     --exposure K            PNG/JPEG multiplier (default 1)
//!     --auto-exposure         PNG/JPEG: 99th percentile of max(R,G,B) -> 1
//! format_roundtrip read IN RAW                      format from the magic bytes;
//!                                                   RAW.json also gets "format", "info"
//! ```

use std::path::Path;
use std::process::ExitCode;

use candela_image::{ldr, openexr, pfm, Channels, Colorimetry, Image};
use serde_json::{json, Value};

type Res<T> = Result<T, String>;

fn sidecar(raw: &Path) -> std::path::PathBuf {
    let mut s = raw.as_os_str().to_owned();
    s.push(".json");
    s.into()
}

fn read_raw(raw: &Path) -> Res<Image> {
    let meta_text = std::fs::read_to_string(sidecar(raw)).map_err(|e| format!("sidecar: {e}"))?;
    let meta: Value = serde_json::from_str(&meta_text).map_err(|e| format!("sidecar: {e}"))?;
    let get_u32 = |k: &str| -> Res<u32> {
        meta[k]
            .as_u64()
            .and_then(|v| u32::try_from(v).ok())
            .ok_or(format!("sidecar needs integer '{k}'"))
    };
    let (w, h) = (get_u32("width")?, get_u32("height")?);
    let channels = match meta["channels"].as_str() {
        Some("rgb") => Channels::Rgb,
        Some("rgba") => Channels::Rgba,
        Some("y") => Channels::Y,
        other => return Err(format!("bad channels {other:?}")),
    };
    let bytes = std::fs::read(raw).map_err(|e| format!("{}: {e}", raw.display()))?;
    let data: Vec<f32> = bytes
        .chunks_exact(4)
        .map(|b| f32::from_le_bytes([b[0], b[1], b[2], b[3]]))
        .collect();
    let mut img = Image::from_data(w, h, channels, data).map_err(|e| e.to_string())?;
    match &meta["colorimetry"] {
        Value::Null => {}
        Value::String(s) if s == "xyz" => img.colorimetry = Colorimetry::Xyz,
        v => {
            let xy = |p: &Value| -> Res<[f64; 2]> {
                match (p[0].as_f64(), p[1].as_f64()) {
                    (Some(x), Some(y)) => Ok([x, y]),
                    _ => Err(format!("bad chromaticity {p}")),
                }
            };
            img.colorimetry = Colorimetry::Rgb {
                primaries: [
                    xy(&v["primaries"][0])?,
                    xy(&v["primaries"][1])?,
                    xy(&v["primaries"][2])?,
                ],
                white: xy(&v["white"])?,
            };
        }
    }
    if let Some(v) = meta["photometric_scale"].as_f64() {
        img.photometric_scale = v;
    }
    if let Some(v) = meta["exposure"].as_f64() {
        img.exposure = v;
    }
    if let Some(v) = meta["pixel_aspect"].as_f64() {
        img.pixel_aspect = v;
    }
    if let Some(v) = meta["view"].as_str() {
        img.view = Some(v.to_string());
    }
    if let Some(lines) = meta["header"].as_array() {
        img.header = lines
            .iter()
            .filter_map(|l| l.as_str().map(str::to_string))
            .collect();
    }
    Ok(img)
}

fn write_raw(img: &Image, raw: &Path, format: &str, info: Value) -> Res<()> {
    let bytes: Vec<u8> = img.data().iter().flat_map(|v| v.to_le_bytes()).collect();
    std::fs::write(raw, bytes).map_err(|e| format!("{}: {e}", raw.display()))?;
    let colorimetry = match img.colorimetry {
        Colorimetry::Xyz => json!("xyz"),
        Colorimetry::Rgb { primaries, white } => json!({"primaries": primaries, "white": white}),
    };
    let channels = match img.channels() {
        Channels::Rgb => "rgb",
        Channels::Rgba => "rgba",
        Channels::Y => "y",
    };
    let meta = json!({
        "width": img.width(),
        "height": img.height(),
        "channels": channels,
        "colorimetry": colorimetry,
        "photometric_scale": img.photometric_scale,
        "exposure": img.exposure,
        "pixel_aspect": img.pixel_aspect,
        "view": img.view,
        "header": img.header,
        "format": format,
        "info": info,
    });
    std::fs::write(sidecar(raw), meta.to_string()).map_err(|e| e.to_string())
}

fn write(args: &[String]) -> Res<()> {
    let [format, raw, out, rest @ ..] = args else {
        return Err("write FORMAT RAW OUT [options]".into());
    };
    let img = read_raw(Path::new(raw))?;
    let mut exr = openexr::WriteOptions::default();
    let mut pfm_opts = pfm::WriteOptions::default();
    let mut ldr_opts = ldr::WriteOptions::default();
    let mut it = rest.iter();
    while let Some(flag) = it.next() {
        let mut value = || it.next().cloned().ok_or(format!("{flag} needs a value"));
        match flag.as_str() {
            "--half" => exr.pixel_type = openexr::PixelType::Half,
            "--compression" => {
                exr.compression = match value()?.as_str() {
                    "none" => openexr::Compression::None,
                    "rle" => openexr::Compression::Rle,
                    "zips" => openexr::Compression::Zips,
                    "zip" => openexr::Compression::Zip,
                    "piz" => openexr::Compression::Piz,
                    other => return Err(format!("unknown compression {other}")),
                }
            }
            "--big-endian" => pfm_opts.endian = pfm::Endian::Big,
            "--to-srgb" => pfm_opts.convert_to_srgb = true,
            "--png16" => ldr_opts.encoding = ldr::LdrEncoding::Png16,
            "--quality" => ldr_opts.quality = value()?.parse().map_err(|e| format!("{e}"))?,
            "--exposure" => ldr_opts.exposure = value()?.parse().map_err(|e| format!("{e}"))?,
            "--auto-exposure" => ldr_opts.auto_exposure = true,
            other => return Err(format!("unknown option {other}")),
        }
    }
    let bytes = match format.as_str() {
        "exr" => openexr::encode(&img, &exr),
        "pfm" => pfm::encode(&img, &pfm_opts),
        "png" => ldr::encode(&img, &ldr_opts),
        "jpeg" | "jpg" => {
            ldr_opts.encoding = ldr::LdrEncoding::Jpeg;
            ldr::encode(&img, &ldr_opts)
        }
        other => return Err(format!("unknown format {other}")),
    }
    .map_err(|e| e.to_string())?;
    std::fs::write(out, bytes).map_err(|e| format!("{out}: {e}"))
}

fn read(args: &[String]) -> Res<()> {
    let [input, raw] = args else {
        return Err("read IN RAW".into());
    };
    let bytes = std::fs::read(input).map_err(|e| format!("{input}: {e}"))?;
    // "KIND: message", the kind first so scripts can check it.
    let err = |e: candela_image::ImageError| format!("{:?}: {}", e.kind.clone(), e.in_file(input));
    if openexr::sniff(&bytes) {
        let (img, i) = openexr::decode(&bytes).map_err(err)?;
        let info = json!({
            "part": i.part, "part_count": i.part_count, "part_name": i.part_name,
            "channels": i.channels, "ignored_channels": i.ignored_channels,
            "sample_types": i.sample_types.iter().map(|t| format!("{t:?}")).collect::<Vec<_>>(),
            "compression": i.compression, "tiled": i.tiled, "levels": i.levels,
            "data_window_origin": i.data_window_origin,
            "chromaticities": i.chromaticities, "white_luminance": i.white_luminance,
        });
        write_raw(&img, Path::new(raw), "exr", info)
    } else if pfm::sniff(&bytes) {
        let (img, i) = pfm::decode(&bytes).map_err(err)?;
        let info = json!({
            "endian": format!("{:?}", i.endian), "scale": i.scale, "grey": i.grey,
        });
        write_raw(&img, Path::new(raw), "pfm", info)
    } else if ldr::sniff(&bytes) {
        let (img, i) = ldr::decode(&bytes).map_err(err)?;
        let info = json!({
            "format": format!("{:?}", i.format), "bit_depth": i.bit_depth,
            "transfer": format!("{:?}", i.transfer), "tag": format!("{:?}", i.tag),
            "alpha": i.alpha,
        });
        write_raw(&img, Path::new(raw), "ldr", info)
    } else {
        Err(format!("{input}: not an OpenEXR, PFM, PNG or JPEG file"))
    }
}

fn main() -> ExitCode {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let result = match args.first().map(String::as_str) {
        Some("write") => write(&args[1..]),
        Some("read") => read(&args[1..]),
        _ => Err("usage: format_roundtrip write FORMAT RAW OUT [options] | read IN RAW".into()),
    };
    match result {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("format_roundtrip: {e}");
            ExitCode::FAILURE
        }
    }
}
