//! The LogLuv pixel codings of seed App. E (Larson 1998, "LogLuv encoding for full-gamut,
//! high-dynamic range images") as libtiff's SGILOG codec (`libtiff/tif_luv.c`) defines
//! them: 16-bit log luminance with a sign bit (LogL16), the 32-bit LogLuv pixel (LogL16 plus
//! 8-bit u' and v'), the 24-bit pixel (10-bit log luminance plus a 14-bit index into a grid
//! of (u',v') cells), and the per-byte-plane run-length code of COMPRESSION_SGILOG.
//!
//! Decoding reproduces libtiff's arithmetic operation for operation (the same double
//! expressions, the same `float` constants widened to double, the same final rounding to
//! f32), so a pixel decodes to the same bits libtiff's SGILOGDATAFMT_FLOAT gives.
//!
//! Encoding is deterministic: libtiff's SGILOGENCODE_NODITHER rule, i.e. the real code
//! value is truncated (floored, as every value is positive there) and the decoder returns
//! the centre of the step, so the error is at most half a step. libtiff dithers randomly
//! by default for SGILOG24; we never do, so the same image always gives the same file,
//! bit for bit the one libtiff writes with SGILOGENCODE_NODITHER.

use std::f64::consts::{LN_2, PI};
use std::sync::OnceLock;

use crate::error::{ImageError, Position, Result};
use crate::runs::{run_length, skip_singletons};

/// u' of the neutral (equal-energy) white libtiff substitutes for black or invalid colour.
pub const U_NEUTRAL: f64 = 0.210526316;
/// v' of the neutral white.
pub const V_NEUTRAL: f64 = 0.473684211;
/// Scale between u', v' and the 8-bit codes of the 32-bit pixel (App. E Eq. 5).
pub const UV_SCALE: f64 = 410.0;

/// Side of a (u',v') cell of the 24-bit grid (App. E: "cell width and height are both set
/// to 0.0035"), as libtiff's `float` constant widened to double.
pub fn uv_cell_size() -> f64 {
    0.003500f64 as f32 as f64
}

/// v' of the bottom of the first grid row, as libtiff's `float` constant widened.
pub fn uv_v_start() -> f64 {
    0.016940f64 as f32 as f64
}

/// Number of grid rows (App. E: "163 to be exact").
pub const UV_ROWS: usize = 163;

/// Number of cells in the grid (just under 2^14, App. E).
pub const UV_CELLS: u32 = 16289;

/// One row of the 24-bit (u',v') grid.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct UvRow {
    /// u' of the left edge of the first cell (a `float` in libtiff, widened).
    pub u_start: f64,
    /// Number of cells in the row.
    pub cells: u32,
    /// Number of cells in all rows below (the index of this row's first cell).
    pub first_index: u32,
}

/// The grid rows of the 24-bit encoding (App. E Fig. 2), built from the row data file
/// `uv_rows.txt`: each row's first-cell u' and cell count. The cumulative indices and the
/// cell total are derived here. The row extents are Larson's 1997 data, which no formula
/// reproduces (they were fitted to his locus samples); they are kept as data because a
/// 24-bit file decodes correctly only with exactly these rows.
pub fn uv_grid() -> &'static [UvRow] {
    static GRID: OnceLock<Vec<UvRow>> = OnceLock::new();
    GRID.get_or_init(|| {
        let mut rows = Vec::with_capacity(UV_ROWS);
        let mut first = 0u32;
        for line in include_str!("uv_rows.txt").lines() {
            let mut t = line.split_whitespace();
            let (Some(a), Some(b)) = (t.next(), t.next()) else {
                continue;
            };
            let (Ok(u), Ok(n)) = (a.parse::<f64>(), b.parse::<u32>()) else {
                continue; // comment or heading line
            };
            rows.push(UvRow {
                u_start: u as f32 as f64,
                cells: n,
                first_index: first,
            });
            first += n;
        }
        assert_eq!(rows.len(), UV_ROWS, "uv_rows.txt must hold {UV_ROWS} rows");
        assert_eq!(first, UV_CELLS, "uv_rows.txt must hold {UV_CELLS} cells");
        rows
    })
}

/// Luminance of a 16-bit LogL code (App. E Eq. 4b): Y = 2^((Le + 0.5)/256 - 64) with the
/// sign bit (0x8000) applied, and Le = 0 meaning exactly 0 (libtiff `LogL16toY`).
#[inline]
pub fn logl16_to_y(p16: u16) -> f64 {
    let le = p16 & 0x7fff;
    let y = logl16_table()[le as usize];
    // Code 0 is +0 whatever its sign bit.
    if p16 & 0x8000 == 0 || le == 0 {
        y
    } else {
        -y
    }
}

/// |Y| of every 15-bit LogL code, computed once with libtiff's expression (the decoders
/// look codes up instead of calling `exp` per pixel; the values are the same).
fn logl16_table() -> &'static [f64; 0x8000] {
    static TABLE: OnceLock<Box<[f64; 0x8000]>> = OnceLock::new();
    TABLE.get_or_init(|| {
        let mut t = Box::new([0.0; 0x8000]);
        for (le, y) in t.iter_mut().enumerate().skip(1) {
            *y = (LN_2 / 256.0 * (le as f64 + 0.5) - LN_2 * 64.0).exp();
        }
        t
    })
}

/// 16-bit LogL code of a luminance (App. E Eq. 4a): Le = floor(256 (log2 |Y| + 64)) with
/// the sign in bit 15; |Y| at or above 1.8371976e19 saturates to 0x7fff, |Y| at or below
/// 5.4136769e-20 (and NaN) is code 0 (libtiff `LogL16fromY`, no dithering). Y = 1 gives
/// 16384.
#[inline]
pub fn logl16_from_y(y: f64) -> u16 {
    if y >= 1.8371976e19 {
        return 0x7fff;
    }
    if y <= -1.8371976e19 {
        return 0xffff;
    }
    if y > 5.4136769e-20 {
        return logl16_magnitude(y);
    }
    if y < -5.4136769e-20 {
        return 0x8000 | logl16_magnitude(-y);
    }
    0
}

/// floor(256 (log2 y + 64)) for y inside LogL16's range, exactly as libtiff's
/// `(int)(256.*(log2(Y)+64.))` computes it, without a `log2` call for nearly every y.
///
/// y = 2^e · m with m in [1, 2), so the code is 256 (e + 64) + k with k the number of
/// the steps 2^(j/256), j = 1..=255, at or below m. The top eight mantissa bits give k
/// to within one or two steps (a table), one or two comparisons finish it. libtiff's
/// floating-point expression differs from the exact value by under 1e-11 code units, so
/// the two floors agree unless m lies within a relative 1e-9 of a step (about 4e-7
/// codes); only there is libtiff's expression evaluated, so the result is libtiff's
/// in every case.
#[inline]
fn logl16_magnitude(y: f64) -> u16 {
    let steps = log_steps();
    let bits = y.to_bits();
    let e = ((bits >> 52) & 0x7ff) as i32 - 1023;
    let m = f64::from_bits((bits & ((1u64 << 52) - 1)) | (1023u64 << 52));
    let mut k = steps.first_step[((bits >> 44) & 0xff) as usize] as usize;
    // A bucket (1/256 of an octave in m) holds at most two step boundaries; counting
    // without branches avoids mispredictions on noisy data.
    k += (m >= steps.value[k + 1]) as usize;
    k += (m >= steps.value[k + 1]) as usize;
    if m < steps.guard_above[k] || m > steps.guard_below[k + 1] {
        return (256.0 * (y.log2() + 64.0)) as i32 as u16;
    }
    (256 * (e + 64) + k as i32) as u16
}

/// The steps 2^(j/256) of a LogL16 octave and, per top-eight-bit mantissa bucket, the
/// step at the bucket's start.
struct LogSteps {
    value: [f64; 257],
    /// value · (1 + 1e-9) and value · (1 - 1e-9): the band around each step where
    /// libtiff's own expression decides.
    guard_above: [f64; 257],
    guard_below: [f64; 257],
    first_step: [u8; 256],
}

fn log_steps() -> &'static LogSteps {
    static STEPS: OnceLock<LogSteps> = OnceLock::new();
    STEPS.get_or_init(|| {
        let mut value = [0.0; 257];
        for (j, v) in value.iter_mut().enumerate() {
            *v = (j as f64 / 256.0).exp2();
        }
        value[0] = 1.0;
        value[256] = 2.0;
        let mut first_step = [0u8; 256];
        for (b, f) in first_step.iter_mut().enumerate() {
            let m = 1.0 + b as f64 / 256.0;
            *f = (0..256).rev().find(|&j| value[j] <= m).unwrap_or(0) as u8;
        }
        const BAND: f64 = 1e-9;
        LogSteps {
            value,
            guard_above: value.map(|v| v * (1.0 + BAND)),
            guard_below: value.map(|v| v * (1.0 - BAND)),
            first_step,
        }
    })
}

/// Luminance of a 10-bit log code of the 24-bit pixel (App. E Eq. 1b):
/// Y = 2^((Le + 0.5)/64 - 12), Le = 0 meaning 0 (libtiff `LogL10toY`).
#[inline]
pub fn logl10_to_y(p10: u16) -> f64 {
    if p10 == 0 {
        return 0.0;
    }
    (LN_2 / 64.0 * (p10 as f64 + 0.5) - LN_2 * 12.0).exp()
}

/// 10-bit log code of a luminance (App. E Eq. 1a): Le = floor(64 (log2 Y + 12)), 1023 at
/// or above 15.742, 0 at or below 0.00024283 (negative luminance cannot be coded).
#[inline]
pub fn logl10_from_y(y: f64) -> u16 {
    if y >= 15.742 {
        0x3ff
    } else if y <= 0.00024283 || y.is_nan() {
        0
    } else {
        // Truncation toward zero, as C's (int) cast: values just above the cut-off that
        // give a slightly negative code become 0.
        (64.0 * (y.log2() + 12.0)) as i32 as u16
    }
}

/// Number of hue sectors of the out-of-gamut table.
const N_ANGLES: usize = 100;

/// Hue sector coordinate of (u', v') around the neutral point (libtiff `uv2ang`).
fn uv_angle(u: f64, v: f64) -> f64 {
    (N_ANGLES as f64 * 0.499999999 / PI) * (v - V_NEUTRAL).atan2(u - U_NEUTRAL)
        + 0.5 * N_ANGLES as f64
}

/// The cell used for a chromaticity outside the grid: the perimeter cell closest in hue
/// angle around the neutral point, found as libtiff's `oog_encode` finds it (a table of
/// 100 hue sectors, each holding the edge cell whose angle is nearest the sector centre).
fn out_of_gamut_index(u: f64, v: f64) -> u32 {
    static TABLE: OnceLock<[u32; N_ANGLES]> = OnceLock::new();
    let table = TABLE.get_or_init(|| {
        let grid = uv_grid();
        let (size, v0) = (uv_cell_size(), uv_v_start());
        let mut best = [2.0f64; N_ANGLES];
        let mut table = [0u32; N_ANGLES];
        for (vi, row) in grid.iter().enumerate().rev() {
            let va = v0 + (vi as f64 + 0.5) * size;
            // Only the two end cells of inner rows, every cell of the first and last row.
            let mut step = row.cells as i64 - 1;
            if vi == UV_ROWS - 1 || vi == 0 || step <= 0 {
                step = 1;
            }
            let mut ui = row.cells as i64 - 1;
            while ui >= 0 {
                let ua = row.u_start + (ui as f64 + 0.5) * size;
                let ang = uv_angle(ua, va);
                let i = ang as usize;
                let eps = (ang - (i as f64 + 0.5)).abs();
                if i < N_ANGLES && eps < best[i] {
                    table[i] = row.first_index + ui as u32;
                    best[i] = eps;
                }
                ui -= step;
            }
        }
        // Sectors no edge cell fell into take the nearest filled sector (ties go to the
        // lower sector, as libtiff's search compares i1 < i2).
        let filled = best;
        let snapshot = table;
        for i in (0..N_ANGLES).rev() {
            if filled[i] > 1.5 {
                let up = (1..N_ANGLES / 2)
                    .find(|&k| filled[(i + k) % N_ANGLES] < 1.5)
                    .unwrap_or(N_ANGLES / 2);
                let down = (1..N_ANGLES / 2)
                    .find(|&k| filled[(i + N_ANGLES - k) % N_ANGLES] < 1.5)
                    .unwrap_or(N_ANGLES / 2);
                table[i] = if up < down {
                    snapshot[(i + up) % N_ANGLES]
                } else {
                    snapshot[(i + N_ANGLES - down) % N_ANGLES]
                };
            }
        }
        table
    });
    let i = uv_angle(u, v) as usize;
    table[i.min(N_ANGLES - 1)]
}

/// The 14-bit cell index of a (u', v') chromaticity (App. E, "the total of the scanlines
/// below us plus the cells to the left in this scanline"); chromaticities outside the grid
/// get the edge cell of the nearest hue (libtiff `uv_encode`, no dithering). NaN is
/// coded as the neutral white.
pub fn uv_encode(u: f64, v: f64) -> u32 {
    let (u, v) = if u.is_nan() || v.is_nan() {
        (U_NEUTRAL, V_NEUTRAL)
    } else {
        (u, v)
    };
    let (size, v0) = (uv_cell_size(), uv_v_start());
    if v < v0 {
        return out_of_gamut_index(u, v);
    }
    let vi = ((v - v0) * (1.0 / size)) as i64;
    if vi < 0 || vi as usize >= UV_ROWS {
        return out_of_gamut_index(u, v);
    }
    let row = uv_grid()[vi as usize];
    if u < row.u_start {
        return out_of_gamut_index(u, v);
    }
    let ui = ((u - row.u_start) * (1.0 / size)) as i64;
    if ui >= row.cells as i64 {
        return out_of_gamut_index(u, v);
    }
    row.first_index + ui as u32
}

/// The (u', v') centre of cell `index`, or None past the last cell (libtiff `uv_decode`).
pub fn uv_decode(index: u32) -> Option<(f64, f64)> {
    if index >= UV_CELLS {
        return None;
    }
    let grid = uv_grid();
    let vi = grid.partition_point(|r| r.first_index <= index) - 1;
    let row = grid[vi];
    let ui = index - row.first_index;
    let size = uv_cell_size();
    Some((
        row.u_start + (ui as f64 + 0.5) * size,
        uv_v_start() + (vi as f64 + 0.5) * size,
    ))
}

/// XYZ of luminance `l` and chromaticity (u', v') (App. E Eq. 3), rounded to f32 as
/// libtiff does; zero for non-positive luminance.
#[inline]
fn xyz_from_luv(l: f64, u: f64, v: f64) -> [f32; 3] {
    if l <= 0.0 {
        return [0.0; 3];
    }
    let s = 1.0 / (6.0 * u - 16.0 * v + 12.0);
    let x = 9.0 * u * s;
    let y = 4.0 * v * s;
    [(x / y * l) as f32, l as f32, ((1.0 - x - y) / y * l) as f32]
}

/// (u', v') of XYZ (App. E Eq. 2), or the neutral white when luminance is not coded or
/// X + 15Y + 3Z is not positive.
#[inline]
fn uv_of_xyz(xyz: [f64; 3], luminance_coded: bool) -> (f64, f64) {
    let s = xyz[0] + 15.0 * xyz[1] + 3.0 * xyz[2];
    if !luminance_coded || s <= 0.0 || !s.is_finite() {
        (U_NEUTRAL, V_NEUTRAL)
    } else {
        (4.0 * xyz[0] / s, 9.0 * xyz[1] / s)
    }
}

/// Replace NaN by 0 and infinities by the largest finite f32, so codes are defined.
#[inline]
fn clean(xyz: [f32; 3]) -> [f64; 3] {
    xyz.map(|c| {
        if c.is_nan() {
            0.0
        } else {
            c.clamp(-f32::MAX, f32::MAX) as f64
        }
    })
}

/// XYZ of a 32-bit LogLuv pixel (sign and 15-bit Le in the top 16 bits, then ue, ve;
/// App. E Eqs. 4b, 5c, 5d; libtiff `LogLuv32toXYZ`). Negative luminance decodes to black,
/// as in libtiff.
#[inline]
pub fn logluv32_to_xyz(p: u32) -> [f32; 3] {
    let l = logl16_to_y((p >> 16) as u16);
    if l <= 0.0 {
        return [0.0; 3];
    }
    // X/Y and Z/Y of the (ue, ve) cell, as xyz_from_luv computes them.
    let [xr, zr] = uv32_ratios()[(p & 0xffff) as usize];
    [(xr * l) as f32, l as f32, (zr * l) as f32]
}

/// x/y and (1 - x - y)/y for every (ue, ve) byte pair of the 32-bit format, computed
/// once with the arithmetic of `xyz_from_luv` (libtiff's), so decoding multiplies
/// instead of dividing three times per pixel and gives the same values.
fn uv32_ratios() -> &'static [[f64; 2]] {
    static TABLE: OnceLock<Vec<[f64; 2]>> = OnceLock::new();
    TABLE.get_or_init(|| {
        (0..0x10000u32)
            .map(|c| {
                let u = 1.0 / UV_SCALE * ((c >> 8) as f64 + 0.5);
                let v = 1.0 / UV_SCALE * ((c & 0xff) as f64 + 0.5);
                let s = 1.0 / (6.0 * u - 16.0 * v + 12.0);
                let x = 9.0 * u * s;
                let y = 4.0 * v * s;
                [x / y, (1.0 - x - y) / y]
            })
            .collect()
    })
}

/// The 32-bit LogLuv pixel of XYZ (libtiff `LogLuv32fromXYZ`, no dithering): LogL16 of Y,
/// ue = floor(410 u'), ve = floor(410 v') clamped to 0..=255.
#[inline]
pub fn logluv32_from_xyz(xyz: [f32; 3]) -> u32 {
    let c = clean(xyz);
    let le = logl16_from_y(c[1]) as u32;
    let (u, v) = uv_of_xyz(c, le != 0);
    let code = |t: f64| -> u32 {
        if t <= 0.0 {
            0
        } else {
            ((UV_SCALE * t) as i64).min(255) as u32
        }
    };
    (le << 16) | (code(u) << 8) | code(v)
}

/// XYZ of a 24-bit LogLuv pixel (10-bit Le above the 14-bit cell index; libtiff
/// `LogLuv24toXYZ`); an index past the grid decodes as the neutral white.
#[inline]
pub fn logluv24_to_xyz(p: u32) -> [f32; 3] {
    let l = logl10_to_y(((p >> 14) & 0x3ff) as u16);
    if l <= 0.0 {
        return [0.0; 3];
    }
    let (u, v) = uv_decode(p & 0x3fff).unwrap_or((U_NEUTRAL, V_NEUTRAL));
    xyz_from_luv(l, u, v)
}

/// The 24-bit LogLuv pixel of XYZ (libtiff `LogLuv24fromXYZ`, no dithering).
#[inline]
pub fn logluv24_from_xyz(xyz: [f32; 3]) -> u32 {
    let c = clean(xyz);
    let le = logl10_from_y(c[1]) as u32;
    let (u, v) = uv_of_xyz(c, le != 0);
    (le << 14) | uv_encode(u, v)
}

/// XYZ of a 48-bit (L, u, v) triple: libtiff's SGILOGDATAFMT_16BIT layout, which is what
/// LogLuv data becomes when copied without compression (`tiffcp -c none`): a LogL16 code
/// and u', v' times 2^15 (truncated by libtiff, so the bin centre +0.5 is used here).
#[inline]
pub fn luv48_to_xyz(p: [u16; 3]) -> [f32; 3] {
    let l = logl16_to_y(p[0]);
    let scale = 1.0 / 32768.0;
    let u = (p[1] as i16 as f64 + 0.5) * scale;
    let v = (p[2] as i16 as f64 + 0.5) * scale;
    xyz_from_luv(l, u, v)
}

/// Append one row of pixels in SGILOG run-length code: the pixels' bytes are split into
/// `planes` byte streams, most significant first (4 for 32-bit LogLuv, 2 for LogL16), and
/// each stream is coded as runs (a byte 128 + n - 2 and the value, n = 4..=129) and
/// literal blocks (a count 1..=127 and that many bytes). The choices are those of
/// libtiff's `LogLuvEncode32` / `LogL16Encode`, so files match libtiff's byte for byte:
/// runs shorter than four are sent literally, except a run of two or three that fills
/// all the space before a long run. For LogL16 (2 planes) libtiff compares the high bytes
/// as sign-extended 16-bit values against a masked one, so a high byte of 0x80 or more
/// (a negative luminance) never starts a run; that is reproduced too (it only costs a
/// little compression).
pub fn rle_encode_row(pixels: &[u32], planes: usize, out: &mut Vec<u8>) {
    let mut plane_bytes = vec![0u8; pixels.len()];
    for plane in (0..planes).rev() {
        let shift = 8 * plane as u32;
        for (b, &p) in plane_bytes.iter_mut().zip(pixels) {
            *b = (p >> shift) as u8;
        }
        rle_encode_plane(&plane_bytes, planes == 2 && plane == 1, out);
    }
}

/// One byte plane of an SGILOG row (see `rle_encode_row`); `signed_top` marks the LogL16
/// high-byte plane, whose bytes of 0x80 or more never run.
fn rle_encode_plane(bytes: &[u8], signed_top: bool, out: &mut Vec<u8>) {
    const MIN_RUN: usize = 4;
    const MAX_RUN: usize = 129;
    const MAX_LITERAL: usize = 127;
    let n = bytes.len();
    // Whether byte j continues a run of byte i's value.
    let same = |i: usize, j: usize| bytes[j] == bytes[i] && !(signed_top && bytes[i] >= 0x80);
    let mut i = 0;
    while i < n {
        // Find the next run of at least MIN_RUN at or after i.
        let mut beg = i;
        let mut run = 0;
        while beg < n {
            beg = skip_singletons(bytes, beg);
            if beg >= n {
                run = 0;
                break;
            }
            run = if signed_top && bytes[beg] >= 0x80 {
                1
            } else {
                run_length(&bytes[beg..(beg + MAX_RUN).min(n)])
            };
            if run >= MIN_RUN {
                break;
            }
            beg += run;
        }
        // A short run filling everything between i and the long run.
        if beg - i > 1 && beg - i < MIN_RUN && (i + 1..beg).all(|j| same(i, j)) {
            out.push((128 - 2 + beg - i) as u8);
            out.push(bytes[i]);
            i = beg;
        }
        while i < beg {
            let count = (beg - i).min(MAX_LITERAL);
            out.push(count as u8);
            out.extend_from_slice(&bytes[i..i + count]);
            i += count;
        }
        if run >= MIN_RUN {
            out.push((128 - 2 + run) as u8);
            out.push(bytes[beg]);
            i = beg + run;
        }
    }
}

/// Decode one row of SGILOG run-length code from `data[*pos..]` into `out` (whose length
/// is the row width), with `planes` byte planes, advancing `*pos`. `base` is the file
/// offset of `data[0]`, for error positions. A zero literal count is a no-op, as in
/// libtiff; a run or literal that would pass the end of the row, or data ending inside the
/// row, is an error (libtiff would silently drop or misread such bytes).
pub fn rle_decode_row(
    data: &[u8],
    pos: &mut usize,
    out: &mut [u32],
    planes: usize,
    base: u64,
) -> Result<()> {
    let n = out.len();
    out.iter_mut().for_each(|p| *p = 0);
    let at = |p: usize| Position::Byte(base + p as u64);
    for plane in (0..planes).rev() {
        let shift = 8 * plane as u32;
        let mut i = 0;
        while i < n {
            let Some(&code) = data.get(*pos) else {
                return Err(ImageError::truncated(
                    "an SGILOG run-length row",
                    base + *pos as u64,
                ));
            };
            if code >= 128 {
                let run = code as usize - 126;
                let Some(&b) = data.get(*pos + 1) else {
                    return Err(ImageError::truncated(
                        "an SGILOG run-length row",
                        base + *pos as u64,
                    ));
                };
                if i + run > n {
                    return Err(ImageError::malformed(
                        format!(
                            "SGILOG run of {run} at pixel {i} goes past the end of the {n}-pixel row (byte plane {})",
                            planes - 1 - plane
                        ),
                        at(*pos),
                    ));
                }
                for p in &mut out[i..i + run] {
                    *p |= (b as u32) << shift;
                }
                i += run;
                *pos += 2;
            } else {
                let count = code as usize;
                if i + count > n {
                    return Err(ImageError::malformed(
                        format!(
                            "SGILOG literal of {count} at pixel {i} goes past the end of the {n}-pixel row (byte plane {})",
                            planes - 1 - plane
                        ),
                        at(*pos),
                    ));
                }
                let Some(lit) = data.get(*pos + 1..*pos + 1 + count) else {
                    return Err(ImageError::truncated(
                        "an SGILOG literal block",
                        base + data.len() as u64,
                    ));
                };
                for (p, &b) in out[i..i + count].iter_mut().zip(lit) {
                    *p |= (b as u32) << shift;
                }
                i += count;
                *pos += 1 + count;
            }
        }
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn logl16_known_codes() {
        // Y = 1 is Le = 256 * 64 (App. E Eq. 4a).
        assert_eq!(logl16_from_y(1.0), 16384);
        assert_eq!(logl16_from_y(2.0), 16384 + 256);
        assert_eq!(logl16_from_y(0.5), 16384 - 256);
        assert_eq!(logl16_from_y(-1.0), 0x8000 | 16384);
        assert_eq!(logl16_from_y(0.0), 0);
        assert_eq!(logl16_from_y(f64::NAN), 0);
        assert_eq!(logl16_from_y(1e30), 0x7fff);
        assert_eq!(logl16_from_y(-1e30), 0xffff);
        assert_eq!(logl16_from_y(1e-25), 0);
        // Decoding returns the centre of the step: 2^(0.5/256).
        assert!((logl16_to_y(16384) / 2f64.powf(0.5 / 256.0) - 1.0).abs() < 1e-13);
        assert_eq!(logl16_to_y(0), 0.0);
        assert_eq!(logl16_to_y(0x8000), 0.0);
        assert!(logl16_to_y(0x8000 | 16384) < 0.0);
        // Range of App. E: about 5.4e-20 to 1.8e19.
        assert!((logl16_to_y(1) - 5.44e-20).abs() < 0.01e-20);
        assert!((logl16_to_y(0x7fff) / 1.84e19 - 1.0).abs() < 0.01);
    }

    #[test]
    fn logl16_every_code_round_trips() {
        // Every code but the last below saturation decodes to a value that codes back to
        // it; 0x7ffe decodes above libtiff's saturation limit 1.8371976e19 and so codes
        // as 0x7fff (libtiff behaves the same).
        for le in 1u16..0x7ffe {
            for sign in [0, 0x8000] {
                let p = le | sign;
                assert_eq!(logl16_from_y(logl16_to_y(p)), p, "code {p:#x}");
            }
        }
        assert_eq!(logl16_from_y(logl16_to_y(0x7ffe)), 0x7fff);
        assert_eq!(logl16_to_y(0x8000).to_bits(), 0f64.to_bits());
    }

    #[test]
    fn logl16_coding_equals_libtiffs_expression() {
        let libtiff = |y: f64| (256.0 * (y.log2() + 64.0)) as i32 as u16;
        // Every step boundary and its neighbours in several octaves, then a sweep.
        for e in [-60, -20, -1, 0, 1, 7, 40, 62] {
            for j in 0..=256 {
                let t = 2f64.powi(e) * (j as f64 / 256.0).exp2();
                let mut v = t;
                for _ in 0..4 {
                    v = f64::from_bits(v.to_bits() - 1);
                }
                for _ in 0..9 {
                    if v > 5.4136769e-20 && v < 1.8371976e19 {
                        assert_eq!(logl16_from_y(v), libtiff(v), "{v:e}");
                        assert_eq!(logl16_from_y(-v), 0x8000 | libtiff(v), "{v:e}");
                    }
                    v = f64::from_bits(v.to_bits() + 1);
                }
            }
        }
        let mut y = 6e-20f64;
        while y < 1.8e19 {
            assert_eq!(logl16_from_y(y), libtiff(y), "{y:e}");
            y *= 1.000_37;
        }
    }

    #[test]
    fn logluv32_table_decoding_equals_the_formula() {
        for le in [1u32, 9000, 16384, 20000, 0x7ffe, 0x8000 | 16384] {
            for uv in (0..0x10000u32).step_by(7) {
                let p = le << 16 | uv;
                let l = logl16_to_y(le as u16);
                let u = 1.0 / UV_SCALE * ((uv >> 8) as f64 + 0.5);
                let v = 1.0 / UV_SCALE * ((uv & 0xff) as f64 + 0.5);
                assert_eq!(logluv32_to_xyz(p), xyz_from_luv(l, u, v), "{p:#x}");
            }
        }
    }

    #[test]
    fn logl10_known_codes_and_round_trip() {
        // Le = 1 is 0.000248 and 1023 is 15.9 (App. E).
        assert!((logl10_to_y(1) - 0.000248).abs() < 0.0000005);
        assert!((logl10_to_y(1023) - 15.9).abs() < 0.05);
        assert_eq!(logl10_from_y(1.0), 768);
        assert_eq!(logl10_from_y(100.0), 1023);
        assert_eq!(logl10_from_y(-1.0), 0);
        // As for LogL16, the last code below saturation (1022) decodes above libtiff's
        // limit of 15.742 and codes back as 1023.
        for le in 1u16..1022 {
            assert_eq!(logl10_from_y(logl10_to_y(le)), le);
        }
        assert_eq!(logl10_from_y(logl10_to_y(1022)), 1023);
    }

    #[test]
    fn uv_grid_is_consistent() {
        let g = uv_grid();
        assert_eq!(g.len(), UV_ROWS);
        assert_eq!(g[0].first_index, 0);
        assert_eq!(g[1].first_index, 4);
        assert_eq!(g[162].first_index + g[162].cells, UV_CELLS);
        const { assert!(UV_CELLS < 1 << 14) };
        // The rows reach v' = 0.587, the top of the spectral locus.
        let top = uv_v_start() + UV_ROWS as f64 * uv_cell_size();
        assert!((top - 0.58744).abs() < 1e-5, "{top}");
        for r in g {
            assert!(r.cells > 0 && r.u_start >= 0.0 && r.u_start < 0.63);
        }
    }

    #[test]
    fn every_uv_cell_round_trips() {
        for c in 0..UV_CELLS {
            let (u, v) = uv_decode(c).unwrap();
            assert_eq!(uv_encode(u, v), c, "cell {c} at ({u}, {v})");
        }
        assert_eq!(uv_decode(UV_CELLS), None);
        assert_eq!(uv_decode(0x3fff), None);
    }

    #[test]
    fn out_of_gamut_colours_get_an_edge_cell_of_similar_hue() {
        for k in 0..360 {
            let a = k as f64 * PI / 180.0;
            let (u, v) = (U_NEUTRAL + 0.8 * a.cos(), V_NEUTRAL + 0.8 * a.sin());
            let c = uv_encode(u, v);
            let (cu, cv) = uv_decode(c).unwrap();
            let got = (cv - V_NEUTRAL).atan2(cu - U_NEUTRAL);
            let mut d = (got - a).abs();
            if d > PI {
                d = 2.0 * PI - d;
            }
            // Only the end cells of the rows are candidates, and near the top of the
            // gamut they lie up to 14 degrees apart: allow 9 degrees.
            assert!(d < 9f64.to_radians(), "angle {k}: cell {c} at {d} rad");
        }
        assert_eq!(uv_encode(f64::NAN, 0.3), uv_encode(U_NEUTRAL, V_NEUTRAL));
    }

    #[test]
    fn spectral_locus_is_inside_the_grid() {
        // Every chromaticity of the CIE 1931 spectral locus (400-700 nm) falls in a grid
        // cell within one cell size of it, so the grid covers the visible gamut.
        let cmfs = candela_color::observer::Observer::Cie1931TwoDegree.cmfs();
        for (i, &[x, y, z]) in cmfs.table().iter().enumerate() {
            let nm = cmfs.grid().wavelength(i);
            if !(400.0..=700.0).contains(&nm) {
                continue;
            }
            let s = x + 15.0 * y + 3.0 * z;
            let (u, v) = (4.0 * x / s, 9.0 * y / s);
            let (cu, cv) = uv_decode(uv_encode(u, v)).unwrap();
            let d = ((cu - u).powi(2) + (cv - v).powi(2)).sqrt();
            assert!(
                d < 1.5 * uv_cell_size(),
                "{nm} nm: ({u}, {v}) -> ({cu}, {cv})"
            );
        }
    }

    /// Largest relative Y error and u'v' error of `codec` over (Y, u', v') samples.
    fn max_round_trip_error(
        samples: impl Iterator<Item = (f64, f64, f64)>,
        codec: impl Fn([f32; 3]) -> [f32; 3],
    ) -> (f64, f64) {
        let (mut max_y, mut max_uv) = (0f64, 0f64);
        for (y, u, v) in samples {
            let d = 6.0 * u - 16.0 * v + 12.0;
            let (x, yy) = (9.0 * u / d, 4.0 * v / d);
            let xyz = [
                (x / yy * y) as f32,
                y as f32,
                ((1.0 - x - yy) / yy * y) as f32,
            ];
            let back = codec(xyz);
            max_y = max_y.max((back[1] as f64 / xyz[1] as f64 - 1.0).abs());
            let s = back[0] as f64 + 15.0 * back[1] as f64 + 3.0 * back[2] as f64;
            let (bu, bv) = (4.0 * back[0] as f64 / s, 9.0 * back[1] as f64 / s);
            max_uv = max_uv.max((bu - u).abs().max((bv - v).abs()));
        }
        (max_y, max_uv)
    }

    #[test]
    fn logluv32_round_trip_accuracy() {
        let samples = (0..2000).map(|i| {
            let t = i as f64 / 2000.0;
            let u = 0.05 + 0.5 * ((i * 7) % 97) as f64 / 97.0;
            (10f64.powf(-8.0 + 16.0 * t), u, 0.1 + 0.45 * t)
        });
        let (max_y, max_uv) =
            max_round_trip_error(samples, |c| logluv32_to_xyz(logluv32_from_xyz(c)));
        // Half a step of 2^(1/256) (0.27 %), half of 1/410 in u' and v'.
        assert!(max_y < 0.00136, "{max_y}");
        assert!(max_uv < 0.5 / 410.0 + 1e-6, "{max_uv}");
    }

    #[test]
    fn logluv24_round_trip_accuracy() {
        // Chromaticities well inside the gamut: around the white point.
        let samples = (0..2000).map(|i| {
            let t = i as f64 / 2000.0;
            let u = 0.16 + 0.12 * ((i * 7) % 97) as f64 / 97.0;
            (10f64.powf(-3.5 + 4.6 * t), u, 0.38 + 0.12 * t)
        });
        let (max_y, max_uv) =
            max_round_trip_error(samples, |c| logluv24_to_xyz(logluv24_from_xyz(c)));
        // Half a step of 2^(1/64) (1.1 %), half a 0.0035 cell.
        assert!(max_y < 0.0055, "{max_y}");
        assert!(max_uv < 0.5 * 0.0035 + 1e-6, "{max_uv}");
    }

    #[test]
    fn black_and_bad_values_code_as_neutral_black() {
        assert_eq!(logluv32_from_xyz([0.0; 3]), (86 << 8) | 194);
        assert_eq!(logluv32_to_xyz(logluv32_from_xyz([0.0; 3])), [0.0; 3]);
        assert_eq!(
            logluv32_from_xyz([f32::NAN; 3]),
            logluv32_from_xyz([0.0; 3])
        );
        let big = logluv32_from_xyz([f32::INFINITY; 3]);
        assert_eq!(big >> 16, 0x7fff);
        assert_eq!(logluv24_to_xyz(logluv24_from_xyz([0.0; 3])), [0.0; 3]);
        // Neutral white (1,1,1) keeps its chromaticity (u' = 4/19, v' = 9/19).
        let w = logluv32_from_xyz([1.0, 1.0, 1.0]);
        assert_eq!(w, (16384 << 16) | (86 << 8) | 194);
    }

    #[test]
    fn rle_matches_libtiff_choices() {
        let row: Vec<u32> = [5u32, 5, 5, 5, 5, 1, 2, 3, 3, 9].to_vec();
        let mut out = Vec::new();
        rle_encode_row(&row, 1, &mut out);
        assert_eq!(out, vec![128 + 5 - 2, 5, 5, 1, 2, 3, 3, 9]);
        out.clear();
        rle_encode_row(&[7, 7, 4, 4, 4, 4], 1, &mut out);
        assert_eq!(out, vec![128, 7, 130, 4]);
        out.clear();
        rle_encode_row(&[1; 300], 1, &mut out);
        assert_eq!(out, vec![255, 1, 255, 1, 128 + 42 - 2, 1]);
        out.clear();
        let lit: Vec<u32> = (0..200).collect();
        rle_encode_row(&lit, 1, &mut out);
        assert_eq!(out[0], 127);
        assert_eq!(out[128], 73);
        assert_eq!(out.len(), 202);
        // Planes are coded most significant byte first.
        out.clear();
        rle_encode_row(&[0x0102_0304; 4], 4, &mut out);
        assert_eq!(out, vec![130, 1, 130, 2, 130, 3, 130, 4]);
    }

    #[test]
    fn logl16_negative_high_bytes_never_run() {
        // -1.0 is 0xc000: libtiff sends the high bytes literally, the low bytes as a run.
        let mut out = Vec::new();
        rle_encode_row(&[0xc000; 5], 2, &mut out);
        assert_eq!(out, vec![5, 0xc0, 0xc0, 0xc0, 0xc0, 0xc0, 128 + 5 - 2, 0]);
        out.clear();
        rle_encode_row(&[0x4000; 5], 2, &mut out);
        assert_eq!(out, vec![131, 0x40, 131, 0]);
    }

    #[test]
    fn rle_round_trips_and_rejects_overruns() {
        let row: Vec<u32> = (0..1000u32)
            .map(|i| {
                if i % 50 < 20 {
                    0x3f00_5a90
                } else {
                    i.wrapping_mul(2654435761)
                }
            })
            .collect();
        let mut out = Vec::new();
        rle_encode_row(&row, 4, &mut out);
        let mut back = vec![0; 1000];
        let mut pos = 0;
        rle_decode_row(&out, &mut pos, &mut back, 4, 0).unwrap();
        assert_eq!(back, row);
        assert_eq!(pos, out.len());
        // Truncated.
        let mut pos = 0;
        let e = rle_decode_row(&out[..out.len() - 1], &mut pos, &mut back, 4, 100).unwrap_err();
        assert_eq!(e.kind, crate::error::ErrorKind::Truncated);
        // A run past the end of a 3-pixel row.
        let mut pos = 0;
        let e = rle_decode_row(&[200, 1], &mut pos, &mut [0; 3], 1, 10).unwrap_err();
        assert_eq!(e.position, Position::Byte(10));
        assert!(e.to_string().contains("past the end"), "{e}");
        // A zero literal count is a no-op.
        let mut pos = 0;
        let mut px = [0u32; 2];
        rle_decode_row(&[0, 2, 7, 8], &mut pos, &mut px, 1, 0).unwrap();
        assert_eq!(px, [7, 8]);
    }
}
