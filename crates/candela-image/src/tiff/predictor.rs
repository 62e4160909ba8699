//! The TIFF predictors, undone (reading) and applied (writing) one row at a time:
//!
//! * Predictor 2, horizontal differencing (TIFF 6.0 Section 14): each sample is stored as
//!   its difference from the same channel of the pixel to its left, modulo 2^bits. As
//!   libtiff does, the differences are taken on whole sample words of the sample's size
//!   (8, 16, 32 or 64 bits) in the file's byte order, floats included (their bit
//!   patterns are differenced as integers).
//! * Predictor 3, the floating-point predictor (Adobe Photoshop TIFF Technical Note 3,
//!   2005): the bytes of the row's samples are regrouped into byte planes, most
//!   significant byte first whatever the file's byte order, and the row of bytes is then
//!   differenced byte by byte with a stride of one pixel (samples per pixel bytes).
//!
//! A row holds `samples` samples of `size` bytes (pixels times samples per pixel, or one
//! plane's samples when planes are separate, where the stride is 1).

/// Undo horizontal differencing on one row: `row` is `stride`-interleaved samples of
/// `size` bytes (1, 2, 4 or 8) in big- (`big`) or little-endian order.
pub(super) fn undo_horizontal(row: &mut [u8], stride: usize, size: usize, big: bool) {
    match size {
        1 => {
            for i in stride..row.len() {
                row[i] = row[i].wrapping_add(row[i - stride]);
            }
        }
        2 => undo_words::<2>(row, stride, big),
        4 => undo_words::<4>(row, stride, big),
        _ => undo_words::<8>(row, stride, big),
    }
}

/// Apply horizontal differencing to one row (the inverse of [`undo_horizontal`]).
pub(super) fn apply_horizontal(row: &mut [u8], stride: usize, size: usize, big: bool) {
    match size {
        1 => {
            for i in (stride..row.len()).rev() {
                row[i] = row[i].wrapping_sub(row[i - stride]);
            }
        }
        2 => apply_words::<2>(row, stride, big),
        4 => apply_words::<4>(row, stride, big),
        _ => apply_words::<8>(row, stride, big),
    }
}

#[inline]
fn get<const N: usize>(row: &[u8], i: usize, big: bool) -> u64 {
    let b = &row[i * N..i * N + N];
    let mut v = 0u64;
    if big {
        for &x in b {
            v = v << 8 | x as u64;
        }
    } else {
        for &x in b.iter().rev() {
            v = v << 8 | x as u64;
        }
    }
    v
}

/// Store the low N bytes of `v` (so sums wrap modulo 2^(8N)).
#[inline]
fn put<const N: usize>(row: &mut [u8], i: usize, v: u64, big: bool) {
    let b = &mut row[i * N..i * N + N];
    for (k, x) in b.iter_mut().enumerate() {
        let shift = if big { 8 * (N - 1 - k) } else { 8 * k };
        *x = (v >> shift) as u8;
    }
}

fn undo_words<const N: usize>(row: &mut [u8], stride: usize, big: bool) {
    let n = row.len() / N;
    for i in stride..n {
        let v = get::<N>(row, i, big).wrapping_add(get::<N>(row, i - stride, big));
        put::<N>(row, i, v, big);
    }
}

fn apply_words<const N: usize>(row: &mut [u8], stride: usize, big: bool) {
    let n = row.len() / N;
    for i in (stride..n).rev() {
        let v = get::<N>(row, i, big).wrapping_sub(get::<N>(row, i - stride, big));
        put::<N>(row, i, v, big);
    }
}

/// Undo the floating-point predictor on one row of `size`-byte floats (2, 4 or 8),
/// leaving the samples in the file's byte order (`big`) like the rest of the reader
/// expects. `scratch` is reused between rows.
pub(super) fn undo_float(
    row: &mut [u8],
    stride: usize,
    size: usize,
    big: bool,
    scratch: &mut Vec<u8>,
) {
    for i in stride..row.len() {
        row[i] = row[i].wrapping_add(row[i - stride]);
    }
    let n = row.len() / size;
    scratch.clear();
    scratch.extend_from_slice(&row[..n * size]);
    // Byte plane b holds byte b (most significant first) of every sample.
    for s in 0..n {
        for b in 0..size {
            let at = if big { b } else { size - 1 - b };
            row[s * size + at] = scratch[b * n + s];
        }
    }
}

/// Apply the floating-point predictor to one row (the inverse of [`undo_float`]).
pub(super) fn apply_float(
    row: &mut [u8],
    stride: usize,
    size: usize,
    big: bool,
    scratch: &mut Vec<u8>,
) {
    let n = row.len() / size;
    scratch.clear();
    scratch.extend_from_slice(&row[..n * size]);
    for s in 0..n {
        for b in 0..size {
            let at = if big { b } else { size - 1 - b };
            row[b * n + s] = scratch[s * size + at];
        }
    }
    for i in (stride..row.len()).rev() {
        row[i] = row[i].wrapping_sub(row[i - stride]);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn horizontal_by_hand() {
        // Two RGB pixels of 8-bit samples: (10, 20, 30), (15, 5, 40) stored as
        // (10, 20, 30), (5, -15, 10).
        let mut row = [10u8, 20, 30, 5, 241, 10];
        undo_horizontal(&mut row, 3, 1, false);
        assert_eq!(row, [10, 20, 30, 15, 5, 40]);
        apply_horizontal(&mut row, 3, 1, false);
        assert_eq!(row, [10, 20, 30, 5, 241, 10]);
        // 16-bit grey, big-endian: 0x0102, 0x0203 -> 0x0102, 0x0101; the difference of
        // 0x0001 after 0xffff wraps.
        let mut row = [1u8, 2, 1, 1, 0xff, 0xfe];
        undo_horizontal(&mut row, 1, 2, true);
        assert_eq!(row, [1, 2, 2, 3, 2, 1]);
        // The same words little-endian.
        let mut row = [2u8, 1, 1, 1, 0xfe, 0xff];
        undo_horizontal(&mut row, 1, 2, false);
        assert_eq!(row, [2, 1, 3, 2, 1, 2]);
        // 64-bit words: the carry crosses all bytes.
        let a = 0x00ff_ffff_ffff_ffffu64;
        let mut row = [a.to_le_bytes(), 1u64.to_le_bytes()].concat();
        undo_horizontal(&mut row, 1, 8, false);
        assert_eq!(&row[8..], &0x0100_0000_0000_0000u64.to_le_bytes());
        for size in [2usize, 4, 8] {
            for big in [false, true] {
                let orig: Vec<u8> = (0..48u32).map(|i| (i * 97 + 13) as u8).collect();
                let mut row = orig.clone();
                apply_horizontal(&mut row, 2, size, big);
                undo_horizontal(&mut row, 2, size, big);
                assert_eq!(row, orig, "{size} {big}");
            }
        }
    }

    #[test]
    fn floating_point_by_hand() {
        // Two grey float32 samples 1.0 (3f800000) and 2.0 (40000000): byte planes
        // [3f 40] [80 00] [00 00] [00 00], then byte differences
        // 3f, 01, 40, 80, 00, 00, 00, 00 (mod 256: 40-3f = 01, 80-40 = 40, 00-80 = 80).
        let stored = [0x3fu8, 0x01, 0x40, 0x80, 0x00, 0x00, 0x00, 0x00];
        let mut scratch = Vec::new();
        for big in [false, true] {
            let mut row = stored;
            undo_float(&mut row, 1, 4, big, &mut scratch);
            let read = |b: &[u8]| {
                let a = [b[0], b[1], b[2], b[3]];
                f32::from_bits(if big {
                    u32::from_be_bytes(a)
                } else {
                    u32::from_le_bytes(a)
                })
            };
            assert_eq!((read(&row[..4]), read(&row[4..])), (1.0, 2.0));
            apply_float(&mut row, 1, 4, big, &mut scratch);
            assert_eq!(row, stored);
        }
        // RGB stride: the differences run over each pixel's bytes.
        let orig: Vec<u8> = (0..3 * 5 * 8).map(|i| (i * 31 % 256) as u8).collect();
        let mut row = orig.clone();
        apply_float(&mut row, 3, 8, true, &mut scratch);
        undo_float(&mut row, 3, 8, true, &mut scratch);
        assert_eq!(row, orig);
    }
}
