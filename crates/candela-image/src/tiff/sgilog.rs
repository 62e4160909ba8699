//! The SGILOG codec glue between the TIFF container and the pixel codings of
//! [`super::logluv`]: which strip layout libtiff's SGILOG (34676) and SGILOG24 (34677)
//! compressions give for the LogLuv (32845) and LogL (32844) photometric
//! interpretations, what SGILOGDATAFMT libtiff would pick for a program that does not
//! set it, and the coding of whole rows (seed App. E; libtiff `tif_luv.c`:
//! `LogLuvDecode32`, `LogLuvDecode24`, `LogL16Decode` and their encoders).

use super::ifd::{
    Reader, PHOTOMETRIC_LOGL, SAMPLE_FORMAT_IEEEFP, SAMPLE_FORMAT_INT, SAMPLE_FORMAT_UINT,
    SAMPLE_FORMAT_VOID,
};
use super::logluv;
use super::strips::{Kind, Layout};
use super::{Compression, SgiLogDataFmt, TiffEncoding};
use crate::error::Result;

/// The SGILOGDATAFMT libtiff guesses for a LogLuv or LogL directory.
pub(super) fn guess_data_format(
    photometric: u64,
    bps: u64,
    sf: u64,
    spp: usize,
) -> Option<SgiLogDataFmt> {
    let sf = if sf == 0 { SAMPLE_FORMAT_VOID } else { sf };
    if photometric == PHOTOMETRIC_LOGL {
        if spp != 1 {
            return None;
        }
        return match (bps, sf) {
            (32, SAMPLE_FORMAT_IEEEFP) => Some(SgiLogDataFmt::Float),
            (16, SAMPLE_FORMAT_VOID | SAMPLE_FORMAT_INT | SAMPLE_FORMAT_UINT) => {
                Some(SgiLogDataFmt::Bits16)
            }
            (8, SAMPLE_FORMAT_VOID | SAMPLE_FORMAT_UINT) => Some(SgiLogDataFmt::Bits8),
            _ => None,
        };
    }
    let guess = match (bps, sf) {
        (32, SAMPLE_FORMAT_IEEEFP) => SgiLogDataFmt::Float,
        (32, SAMPLE_FORMAT_VOID | SAMPLE_FORMAT_UINT | SAMPLE_FORMAT_INT) => SgiLogDataFmt::Raw,
        (16, SAMPLE_FORMAT_VOID | SAMPLE_FORMAT_INT | SAMPLE_FORMAT_UINT) => SgiLogDataFmt::Bits16,
        (8, SAMPLE_FORMAT_VOID | SAMPLE_FORMAT_UINT) => SgiLogDataFmt::Bits8,
        _ => return None,
    };
    match (spp, guess) {
        (1, SgiLogDataFmt::Raw) => Some(guess),
        (3, g) if g != SgiLogDataFmt::Raw => Some(g),
        _ => None,
    }
}

/// The strip layout and encoding of LogLuv (`logl` false) or LogL data with this
/// compression and these samples; None where libtiff has no such layout.
pub(super) fn strip_kind(
    compression: Compression,
    logl: bool,
    bps: u64,
    spp: usize,
) -> Option<(Kind, TiffEncoding)> {
    match (compression, logl) {
        (Compression::SgiLog | Compression::SgiLog24, true) => {
            Some((Kind::Rle { planes: 2 }, TiffEncoding::LogL16))
        }
        (Compression::SgiLog, false) => Some((Kind::Rle { planes: 4 }, TiffEncoding::LogLuv32)),
        (Compression::SgiLog24, false) => Some((Kind::Luv24, TiffEncoding::LogLuv24)),
        (Compression::None, true) if bps == 16 && spp == 1 => {
            Some((Kind::L16Raw, TiffEncoding::LogL16))
        }
        (Compression::None, false) if bps == 16 && spp == 3 => {
            Some((Kind::Luv48, TiffEncoding::LogLuv48))
        }
        _ => None,
    }
}

/// Decode one strip of LogLuv or LogL data (a [`Kind`] other than `Samples`) of `rows`
/// rows into `out`: float XYZ (3 values a pixel) or Y (1), as libtiff's
/// SGILOGDATAFMT_FLOAT gives them.
pub(super) fn decode_strip(
    l: &Layout,
    src: &[u8],
    base: u64,
    rows: usize,
    out: &mut [f32],
) -> Result<()> {
    let w = l.width;
    let nch = l.nch;
    let r = Reader {
        bytes: src,
        big: l.big,
    };
    match l.kind {
        Kind::Rle { planes } => {
            let mut px = vec![0u32; w];
            let mut pos = 0;
            for row in out.chunks_exact_mut(w * nch).take(rows) {
                logluv::rle_decode_row(src, &mut pos, &mut px, planes, base)?;
                if planes == 4 {
                    for (d, &p) in row.chunks_exact_mut(3).zip(&px) {
                        d.copy_from_slice(&logluv::logluv32_to_xyz(p));
                    }
                } else {
                    for (d, &p) in row.iter_mut().zip(&px) {
                        *d = logluv::logl16_to_y(p as u16) as f32;
                    }
                }
            }
        }
        Kind::Luv24 => {
            for (row, s) in out
                .chunks_exact_mut(w * 3)
                .zip(src.chunks_exact(w * 3))
                .take(rows)
            {
                for (d, b) in row.chunks_exact_mut(3).zip(s.chunks_exact(3)) {
                    let p = (b[0] as u32) << 16 | (b[1] as u32) << 8 | b[2] as u32;
                    d.copy_from_slice(&logluv::logluv24_to_xyz(p));
                }
            }
        }
        Kind::Luv48 => {
            for (d, b) in out.chunks_exact_mut(3).zip(src.chunks_exact(6)) {
                let p = [r.u16(&b[0..2]), r.u16(&b[2..4]), r.u16(&b[4..6])];
                d.copy_from_slice(&logluv::luv48_to_xyz(p));
            }
        }
        Kind::L16Raw => {
            for (d, b) in out.iter_mut().zip(src.chunks_exact(2)) {
                *d = logluv::logl16_to_y(r.u16(b)) as f32;
            }
        }
        Kind::Samples { .. } => {}
    }
    Ok(())
}

/// Append one row of XYZ pixels coded as `encoding` (LogLuv32 with the SGILOG run-length
/// code, otherwise LogLuv24's three bytes a pixel); `codes` is scratch of the row's length.
pub(super) fn encode_xyz_row(
    encoding: TiffEncoding,
    xyz_row: &[[f32; 3]],
    codes: &mut [u32],
    out: &mut Vec<u8>,
) {
    if encoding == TiffEncoding::LogLuv32 {
        for (c, &p) in codes.iter_mut().zip(xyz_row.iter()) {
            *c = logluv::logluv32_from_xyz(p);
        }
        logluv::rle_encode_row(codes, 4, out);
    } else {
        for &p in xyz_row.iter() {
            let c = logluv::logluv24_from_xyz(p);
            out.extend_from_slice(&[(c >> 16) as u8, (c >> 8) as u8, c as u8]);
        }
    }
}

/// Append one row of luminance values as SGILOG-coded LogL16; `codes` is scratch of the
/// row's length.
pub(super) fn encode_y_row(ys: &[f32], codes: &mut [u32], out: &mut Vec<u8>) {
    for (c, &v) in codes.iter_mut().zip(ys) {
        *c = logluv::logl16_from_y(v as f64) as u32;
    }
    logluv::rle_encode_row(codes, 2, out);
}
