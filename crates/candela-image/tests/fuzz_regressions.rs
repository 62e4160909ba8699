//! Inputs the coverage-guided fuzz targets (`fuzz/`, docs/fuzzing.md) found, kept as
//! regression tests: each must give its typed error, and quickly, without the decoder
//! allocating the picture its header claims. Files are in `tests/fuzz_inputs/`.

use candela_image::io::{self, Format, WriteSpec};
use candela_image::{ldr, openexr, Channels, ErrorKind, Image, ImageError, Position};

fn assert_truncated(e: &ImageError, words: &str) {
    assert_eq!(e.kind, ErrorKind::Truncated, "{e}");
    assert!(e.to_string().contains(words), "{e}");
    assert!(matches!(e.position, Position::Byte(_)), "{e}");
}

/// An 82-byte PNG whose IHDR claims 4157 x 139271 grey + alpha pixels (1.16 GB of
/// scanlines) with 20 bytes of IDAT: refused before the decoder allocates the scanlines.
#[test]
fn png_header_larger_than_its_data_is_refused() {
    let bytes = include_bytes!("fuzz_inputs/png_huge_ihdr.png");
    let e = ldr::decode(bytes).unwrap_err();
    assert_truncated(&e, "4157 x 139271 PNG");
    assert_eq!(e.position, Position::Byte(33));
    assert_truncated(&io::decode(bytes).unwrap_err(), "IDAT");
    // The same check, for readers that decode PNG and JPEG themselves.
    assert_truncated(
        &ldr::check_data_size(bytes, 4157, 139271).unwrap_err(),
        "IDAT",
    );
    assert!(ldr::check_data_size(bytes, 16, 16).is_ok());
}

/// JPEG frame headers far larger than the data behind them: a 527-byte progressive file
/// claiming 18505 x 21060 pixels (1.17 GB to allocate), a 435-byte four-component one
/// claiming 16395 x 60423, and a 683-byte baseline one claiming 41227 x 2055 whose
/// 85 million pixels took the decoder longer than ten seconds to fill in, and a
/// 699-byte one claiming 242 x 16634 with stray bytes between its marker segments (which
/// decoders skip, and so must the walk that finds the frame header). Each is refused
/// before decoding.
#[test]
fn jpeg_header_larger_than_its_data_is_refused() {
    for (bytes, size) in [
        (
            &include_bytes!("fuzz_inputs/jpeg_huge_sof.jpg")[..],
            "18505 x 21060",
        ),
        (
            &include_bytes!("fuzz_inputs/jpeg_huge_cmyk.jpg")[..],
            "16395 x 60423",
        ),
        (
            &include_bytes!("fuzz_inputs/jpeg_slow_sof.jpg")[..],
            "41227 x 2055",
        ),
        (
            &include_bytes!("fuzz_inputs/jpeg_stray_bytes.jpg")[..],
            "242 x 16634",
        ),
    ] {
        let e = ldr::decode(bytes).unwrap_err();
        assert_truncated(&e, &format!("{size} JPEG"));
        assert_truncated(&io::decode(bytes).unwrap_err(), "bits of coded blocks");
    }
}

/// OpenEXR files (1470 and 1175 bytes) whose first chunk states a data size of more
/// than a gigabyte, within the largest block their header allows: refused before the
/// `exr` crate allocates that size.
#[test]
fn exr_chunk_larger_than_the_file_is_refused() {
    for bytes in [
        &include_bytes!("fuzz_inputs/exr_chunk_size_a.exr")[..],
        &include_bytes!("fuzz_inputs/exr_chunk_size_b.exr")[..],
    ] {
        let e = openexr::decode(bytes).unwrap_err();
        assert_truncated(&e, "past the end of the");
        assert_truncated(
            &io::decode(bytes).unwrap_err(),
            "invalid OpenEXR pixel data",
        );
    }
}

/// An OpenEXR file whose offset table holds offsets near the top of the address range:
/// the chunk-size check above overflowed adding the chunk prefix to them (a panic in
/// builds with overflow checks). Such offsets are left to the `exr` crate to refuse.
#[test]
fn exr_offsets_near_the_address_limit_are_errors() {
    let bytes = include_bytes!("fuzz_inputs/exr_offset_overflow.exr");
    let e = openexr::decode(bytes).unwrap_err();
    assert_eq!(e.kind, ErrorKind::Malformed, "{e}");
    assert!(e.to_string().contains("invalid OpenEXR pixel data"), "{e}");
}

/// A DWAA block whose leading counters state more coefficients than its pixels can
/// have: the `exr` crate allocated buffers of the stated size (a 29 KB file asked for
/// 2 TB, which aborts the process rather than failing). Built here from a valid 16 x 8
/// DWAA file by raising its DC coefficient count, the tenth of the block's eleven u64
/// counters; the first file the fuzzer found raised its RLE raw size, the eighth.
#[test]
fn exr_dwa_counters_beyond_the_block_are_refused() {
    use exr::prelude::{
        Encoding, Image as ExrImage, Layer, LayerAttributes, LineOrder, SpecificChannels, Vec2,
        WritableImage,
    };
    let layer = Layer::new(
        (16, 8),
        LayerAttributes::default(),
        Encoding {
            compression: exr::compression::Compression::DWAA(None),
            blocks: exr::image::Blocks::ScanLines,
            line_order: LineOrder::Increasing,
        },
        SpecificChannels::rgb(|p: Vec2<usize>| (p.0 as f32 * 0.1, p.1 as f32 * 0.2, 0.5f32)),
    );
    let mut good = std::io::Cursor::new(Vec::new());
    ExrImage::from_layer(layer)
        .write()
        .to_buffered(&mut good)
        .unwrap();
    let good = good.into_inner();
    assert_eq!(openexr::decode(&good).unwrap().0.width(), 16);
    // One block: the offset table is one u64 pointing just past itself; the chunk there
    // is its row (i32), its size (i32) and the DWA counters.
    let table = (8..good.len() - 8)
        .find(|&p| u64::from_le_bytes(good[p..p + 8].try_into().unwrap()) == p as u64 + 8)
        .expect("offset table");
    let counters = table + 16;
    for (index, what) in [(7, "RLE raw size"), (9, "DC coefficient count")] {
        let mut bytes = good.clone();
        let at = counters + 8 * index;
        bytes[at..at + 8].copy_from_slice(&(1u64 << 54).to_le_bytes());
        let e = openexr::decode(&bytes).unwrap_err();
        assert_eq!(e.kind, ErrorKind::Malformed, "{e}");
        assert!(
            e.to_string()
                .contains(&format!("18014398509481984 as its {what}")),
            "{e}"
        );
    }
}

/// The bounds refuse only what no valid file can be: flat pictures, which compress
/// best, still read in every format the bounds apply to.
#[test]
fn flat_pictures_compress_within_the_bounds() {
    let (w, h) = (1024, 768);
    let img = Image::from_data(w, h, Channels::Rgb, vec![0.25; (w * h * 3) as usize]).unwrap();
    for (format, compression) in [
        (Format::Png, None),
        (Format::Jpeg, None),
        (Format::OpenExr, Some("zip")),
        (Format::OpenExr, Some("piz")),
        (Format::OpenExr, Some("rle")),
    ] {
        let spec = WriteSpec {
            format,
            compression: compression.map(str::to_string),
            ..Default::default()
        };
        let bytes = io::encode(&img, &spec).unwrap();
        let back = io::decode(&bytes).unwrap_or_else(|e| panic!("{format:?}: {e}"));
        assert_eq!((back.image.width(), back.image.height()), (w, h));
    }
}

/// Every input the campaign saved as a crash, an out-of-memory or a timeout, as found
/// (`fuzz_inputs/campaign/TARGET/`; the PNGs with their chunk CRCs recomputed, since fuzz
/// builds skip the CRC check): each goes through the target's decoder and through
/// `io::decode` to a typed error, quickly. The tests above explain the causes; these
/// files keep the variants the fuzzer found of each.
#[test]
fn every_saved_campaign_input_is_refused() {
    let dir = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/fuzz_inputs/campaign");
    let mut seen = 0;
    for target in [
        "decode_png",
        "decode_jpeg",
        "decode_openexr",
        "decode_image",
    ] {
        let mut files: Vec<_> = std::fs::read_dir(dir.join(target))
            .unwrap()
            .map(|e| e.unwrap().path())
            .collect();
        files.sort();
        assert!(!files.is_empty(), "{target}");
        for path in files {
            let bytes = std::fs::read(&path).unwrap();
            let own = match target {
                "decode_png" | "decode_jpeg" => ldr::decode(&bytes).map(|_| ()),
                "decode_openexr" => openexr::decode(&bytes).map(|_| ()),
                _ => io::decode(&bytes).map(|_| ()),
            };
            assert!(own.is_err(), "{}", path.display());
            assert!(io::decode(&bytes).is_err(), "{}", path.display());
            seen += 1;
        }
    }
    assert_eq!(seen, 62);
}
