//! Radiance scanlines: RGBE pixel arithmetic (`setcolr` / `colr_color`) and the three
//! scanline codings (flat, old repeat markers, new per-component run-length).
//!
//! Scanlines are held component-planar in memory (all R mantissas, then G, B and the
//! exponents, `n` bytes each): that is the layout of the run-length code, so literal
//! blocks are copies and runs are fills, and the float conversions become straight
//! loops the compiler vectorises.

use super::{Cursor, Encoding, MAX_RLE_WIDTH, MIN_RLE_WIDTH, MIN_RLE_WRITE_WIDTH, MIN_RUN};
use crate::error::{ImageError, Position, Result};
use crate::runs::{run_length, skip_singletons};

/// The largest f32 that Radiance's `d <= 1e-32` test (in double precision) sends to 0.
const ZERO_AT_OR_BELOW: f32 = {
    let t = 1e-32f32;
    if t as f64 <= 1e-32 {
        t
    } else {
        f32::from_bits(t.to_bits() - 1)
    }
};

/// RGBE bytes of a colour, as Radiance's `setcolr` makes them (truncated mantissas,
/// negative components 0; values past the exponent range saturate).
///
/// Branch-free so that row loops vectorise: Radiance computes `frexp(d) * 256 / d`,
/// which is exactly 2^(8 - e); for a normal f32 `d` the exponent e comes from its
/// exponent bits, and the products r · 2^(8-e) are exact in f32 as they are in
/// Radiance's double arithmetic.
#[inline(always)]
pub fn float_to_rgbe(c: [f32; 3]) -> [u8; 4] {
    // NaN and negatives become 0 (`f32::max` returns the other operand for NaN).
    let (r, g, b) = (c[0].max(0.0), c[1].max(0.0), c[2].max(0.0));
    let d = r.max(g).max(b);
    let biased = (d.to_bits() >> 23) & 0xff;
    let live = ((d > ZERO_AT_OR_BELOW) as u8).wrapping_neg();
    // Beyond the exponent byte (e + 128 > 255, infinities included): saturate.
    let saturated = ((biased >= 254) as u8).wrapping_neg();
    // 2^(8 - e) with e = biased - 126; the clamp only keeps dead lanes in range.
    let k = f32::from_bits((261 - biased.clamp(20, 253)) << 23);
    let m = |v: f32| {
        // v · k is in [0, 256) in live lanes; the clamp bounds the others (v ≥ 0 is never
        // NaN, k is a positive normal), so an unchecked conversion is exact and sound and
        // the loop vectorises without the checked conversion's scalar fix-ups.
        let x = (v * k).min(255.0);
        // SAFETY: x is in [0, 255], representable as i32.
        let t = unsafe { x.to_int_unchecked::<i32>() };
        (t as u8 & live) | saturated
    };
    [m(r), m(g), m(b), ((biased + 2) as u8 & live) | saturated]
}

/// frexp for positive finite normal or subnormal doubles: d = m · 2^e, m in [0.5, 1).
#[cfg(test)]
fn frexp(d: f64) -> (f64, i32) {
    let bits = d.to_bits();
    let exp_bits = ((bits >> 52) & 0x7ff) as i32;
    if exp_bits == 0 {
        let (m, e) = frexp(d * 2f64.powi(64));
        return (m, e - 64);
    }
    let e = exp_bits - 1022;
    let m = f64::from_bits((bits & !(0x7ff << 52)) | (1022u64 << 52));
    (m, e)
}

/// The colour of RGBE bytes, as Radiance's `colr_color` gives it: (m + 0.5) · 2^(e-136).
///
/// (m + 0.5) has 9 significant bits, so one f32 multiply by the exact 2^(e-136) rounds
/// the exact product just as Radiance's double product stored into a float does. For
/// exponent bytes below 10 that scale is subnormal; there the product is formed exactly
/// with 2^(e-72) and rounded once by a second multiply with 2^-64. Computed from bits
/// rather than a table so that row loops vectorise; e = 0 (black) masks the scale to 0.
#[inline(always)]
pub fn rgbe_to_float(p: [u8; 4]) -> [f32; 3] {
    let e = p[3] as u32;
    let live = 0u32.wrapping_sub((e != 0) as u32);
    let shift = ((e < 10) as u32) * 64;
    let k = f32::from_bits(((e + shift).wrapping_sub(9) << 23) & live);
    let unshift = f32::from_bits((127 - shift) << 23);
    [
        (p[0] as f32 + 0.5) * k * unshift,
        (p[1] as f32 + 0.5) * k * unshift,
        (p[2] as f32 + 0.5) * k * unshift,
    ]
}

/// The four component planes of a planar scanline of `n` pixels.
fn planes(line: &[u8], n: usize) -> (&[u8], &[u8], &[u8], &[u8]) {
    let (r, rest) = line[..4 * n].split_at(n);
    let (g, rest) = rest.split_at(n);
    let (b, e) = rest.split_at(n);
    (r, g, b, e)
}

/// The four component planes of a planar scanline of `n` pixels, writable.
fn planes_mut(line: &mut [u8], n: usize) -> (&mut [u8], &mut [u8], &mut [u8], &mut [u8]) {
    let (r, rest) = line[..4 * n].split_at_mut(n);
    let (g, rest) = rest.split_at_mut(n);
    let (b, e) = rest.split_at_mut(n);
    (r, g, b, e)
}

/// Pixel `i` of a planar scanline of `n` pixels.
#[inline]
pub(super) fn planar_pixel(line: &[u8], n: usize, i: usize) -> [u8; 4] {
    [line[i], line[n + i], line[2 * n + i], line[3 * n + i]]
}

crate::cpu_dispatch! {
    /// Decode a planar scanline of `n` pixels into interleaved RGB floats (`out`: 3n).
    pub(super) fn planes_to_floats(line: &[u8], n: usize, out: &mut [f32]) {
        let (r, g, b, e) = planes(line, n);
        for ((((o, &r), &g), &b), &e) in out.chunks_exact_mut(3).zip(r).zip(g).zip(b).zip(e) {
            o.copy_from_slice(&rgbe_to_float([r, g, b, e]));
        }
    }
}

crate::cpu_dispatch! {
    /// Encode `n` pixels of `STRIDE` interleaved floats each (RGB from the first three,
    /// or grey from the only one when `STRIDE` is 1) into a planar scanline.
    pub(super) fn floats_to_planes<const STRIDE: usize>(src: &[f32], n: usize, line: &mut [u8]) {
        let (r, g, b, e) = planes_mut(line, n);
        let pixels = src.chunks_exact(STRIDE).zip(r).zip(g).zip(b).zip(e);
        for ((((p, r), g), b), e) in pixels {
            let q = if STRIDE == 1 {
                float_to_rgbe([p[0], p[0], p[0]])
            } else {
                float_to_rgbe([p[0], p[1], p[2]])
            };
            (*r, *g, *b, *e) = (q[0], q[1], q[2], q[3]);
        }
    }
}

/// A colour change applied while streaming: a 3x3 matrix (in f32, as Radiance's
/// `colortrans` does) and then a scale factor (in double, as its `scalecolor`).
#[derive(Debug, Clone, Copy)]
pub(super) struct ColourEdit {
    /// Row-major matrix applied to (r, g, b); the identity when there is none.
    pub matrix: [[f32; 3]; 3],
    /// Whether the matrix is applied at all.
    pub has_matrix: bool,
    /// Scale factor applied last.
    pub factor: f64,
}

crate::cpu_dispatch! {
    /// Apply `edit` to a planar scanline of `n` pixels in place (RGBE → float → RGBE),
    /// through planar float blocks so that every step is a plain vector loop.
    pub(super) fn edit_planes(line: &mut [u8], n: usize, edit: &ColourEdit) {
        const BLOCK: usize = 64;
        let (r, g, b, e) = planes_mut(line, n);
        let m = &edit.matrix;
        let blocks = r.chunks_mut(BLOCK).zip(g.chunks_mut(BLOCK)).zip(b.chunks_mut(BLOCK));
        for (((r, g), b), e) in blocks.zip(e.chunks_mut(BLOCK)) {
            let len = r.len();
            let mut c = [[0f32; BLOCK]; 3];
            for i in 0..len {
                let v = rgbe_to_float([r[i], g[i], b[i], e[i]]);
                (c[0][i], c[1][i], c[2][i]) = (v[0], v[1], v[2]);
            }
            if edit.has_matrix {
                let [c0, c1, c2] = &mut c;
                for ((x, y), z) in c0[..len].iter_mut().zip(&mut c1[..len]).zip(&mut c2[..len]) {
                    let v = [*x, *y, *z];
                    *x = m[0][0] * v[0] + m[0][1] * v[1] + m[0][2] * v[2];
                    *y = m[1][0] * v[0] + m[1][1] * v[1] + m[1][2] * v[2];
                    *z = m[2][0] * v[0] + m[2][1] * v[1] + m[2][2] * v[2];
                }
            }
            if edit.factor != 1.0 {
                for v in c.iter_mut().flat_map(|p| &mut p[..len]) {
                    *v = (*v as f64 * edit.factor) as f32;
                }
            }
            for i in 0..len {
                let q = float_to_rgbe([c[0][i], c[1][i], c[2][i]]);
                (r[i], g[i], b[i], e[i]) = (q[0], q[1], q[2], q[3]);
            }
        }
    }
}

/// The end offset of a valid new-RLE scanline of `n` pixels starting at `pos`, or None
/// when it is not a run-length scanline or its codes are not valid.
pub(super) fn rle_scanline_end(bytes: &[u8], pos: usize, n: usize) -> Option<usize> {
    match bytes.get(pos..pos + 4) {
        Some(&[2, 2, hi, lo])
            if (MIN_RLE_WIDTH..=MAX_RLE_WIDTH).contains(&n)
                && hi & 0x80 == 0
                && ((hi as usize) << 8 | lo as usize) == n => {}
        _ => return None,
    }
    let mut p = pos + 4;
    for _ in 0..4 {
        let mut i = 0;
        while i < n {
            let code = *bytes.get(p)? as usize;
            p += 1;
            if code > 128 {
                i += code - 128;
                p += 1;
            } else {
                if code == 0 {
                    return None;
                }
                i += code;
                p += code;
            }
            if i > n {
                return None;
            }
        }
    }
    (p <= bytes.len()).then_some(p)
}

/// Decode one scanline of `n` pixels into `out` as planes (4n bytes); returns the
/// encoding it used.
pub(super) fn read_scanline(
    c: &mut Cursor,
    n: usize,
    out: &mut [u8],
    s: usize,
) -> Result<Encoding> {
    let head = c.bytes.get(c.pos..c.pos + 4);
    if let Some(&[2, 2, hi, lo]) = head {
        if (MIN_RLE_WIDTH..=MAX_RLE_WIDTH).contains(&n) && hi & 0x80 == 0 {
            let len = ((hi as usize) << 8) | lo as usize;
            if len != n {
                return Err(ImageError::malformed(
                    format!("run-length scanline of {len} pixels in a {n}-pixel picture"),
                    Position::Scanline(s),
                ));
            }
            c.pos += 4;
            for (comp, plane) in out[..4 * n].chunks_exact_mut(n).enumerate() {
                let mut i = 0;
                while i < n {
                    let code = c.byte("a run-length scanline")? as usize;
                    if code > 128 {
                        let run = code - 128;
                        let v = c.byte("a run-length scanline")?;
                        if i + run > n {
                            return Err(ImageError::malformed(
                                format!("run of {run} goes past the end of the scanline (component {comp}, pixel {i})"),
                                Position::Byte(c.pos as u64 - 2),
                            ));
                        }
                        plane[i..i + run].fill(v);
                        i += run;
                    } else {
                        if code == 0 || i + code > n {
                            return Err(ImageError::malformed(
                                format!(
                                    "bad literal count {code} at pixel {i} of component {comp}"
                                ),
                                Position::Byte(c.pos as u64 - 1),
                            ));
                        }
                        plane[i..i + code].copy_from_slice(c.take(code, "a run-length scanline")?);
                        i += code;
                    }
                }
            }
            return Ok(Encoding::NewRle);
        }
    }
    // Flat pixels, possibly with old-style repeat markers.
    let mut encoding = Encoding::Flat;
    let mut i = 0;
    let mut shift = 0u32;
    while i < n {
        let p = c.take(4, "a scanline")?;
        if p[0] == 1 && p[1] == 1 && p[2] == 1 {
            if i == 0 {
                return Err(ImageError::malformed(
                    "repeat marker with no pixel before it",
                    Position::Byte(c.pos as u64 - 4),
                ));
            }
            encoding = Encoding::OldRle;
            let count = (p[3] as usize)
                .checked_shl(shift)
                .filter(|_| shift < 32)
                .unwrap_or(usize::MAX);
            if count > n - i {
                return Err(ImageError::malformed(
                    format!("repeat of {count} pixels goes past the end of the scanline"),
                    Position::Byte(c.pos as u64 - 4),
                ));
            }
            for plane in out[..4 * n].chunks_exact_mut(n) {
                let prev = plane[i - 1];
                plane[i..i + count].fill(prev);
            }
            i += count;
            shift += 8;
        } else {
            for (k, &v) in p.iter().enumerate() {
                out[k * n + i] = v;
            }
            i += 1;
            shift = 0;
        }
    }
    Ok(encoding)
}

/// Append one component of a scanline in Radiance's adaptive run-length code: runs of
/// at least four equal bytes become run codes (up to 127), everything between them
/// literal blocks of up to 128; a short run of 2 or 3 right before a long one is also
/// coded as a run, exactly as Radiance's `fwritecolrs` chooses.
fn rle_component(bytes: &[u8], out: &mut Vec<u8>) {
    let n = bytes.len();
    let mut j = 0;
    while j < n {
        // Find the next run of at least MIN_RUN starting at or after j.
        let mut beg = j;
        let mut cnt = 0;
        while beg < n {
            beg = skip_singletons(bytes, beg);
            if beg >= n {
                cnt = 0;
                break;
            }
            cnt = run_length(&bytes[beg..(beg + 127).min(n)]);
            if cnt >= MIN_RUN {
                break;
            }
            beg += cnt;
        }
        // A short run of identical bytes filling all of j..beg is sent as a run.
        if beg - j > 1 && beg - j < MIN_RUN && bytes[j + 1..beg].iter().all(|&b| b == bytes[j]) {
            out.push((128 + beg - j) as u8);
            out.push(bytes[j]);
            j = beg;
        }
        while j < beg {
            let c = (beg - j).min(128);
            out.push(c as u8);
            out.extend_from_slice(&bytes[j..j + c]);
            j += c;
        }
        if cnt >= MIN_RUN && beg < n {
            out.push((128 + cnt) as u8);
            out.push(bytes[beg]);
            j = beg + cnt;
        } else {
            j = beg;
        }
    }
}

/// Encode one planar scanline of `n` RGBE pixels.
pub(super) fn encode_scanline(line: &[u8], n: usize, encoding: Encoding, out: &mut Vec<u8>) {
    if encoding != Encoding::NewRle || !(MIN_RLE_WRITE_WIDTH..=MAX_RLE_WIDTH).contains(&n) {
        if encoding == Encoding::OldRle {
            encode_old_rle(line, n, out);
        } else {
            out.extend((0..n).flat_map(|i| planar_pixel(line, n, i)));
        }
        return;
    }
    out.extend_from_slice(&[2, 2, (n >> 8) as u8, (n & 0xff) as u8]);
    for plane in line[..4 * n].chunks_exact(n) {
        rle_component(plane, out);
    }
}

/// Old-style repeat markers for runs of identical pixels (for writing test files).
fn encode_old_rle(line: &[u8], n: usize, out: &mut Vec<u8>) {
    let px = |i| planar_pixel(line, n, i);
    let mut i = 0;
    while i < n {
        let p = px(i);
        out.extend_from_slice(&p);
        let mut run = 0;
        while i + 1 + run < n && px(i + 1 + run) == p && run < 255 {
            run += 1;
        }
        if run >= 2 && p[..3] != [1, 1, 1] {
            out.extend_from_slice(&[1, 1, 1, run as u8]);
            i += 1 + run;
        } else {
            i += 1;
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn rgbe_conversion_matches_radiance_rules() {
        assert_eq!(float_to_rgbe([1.0, 0.5, 0.25]), [128, 64, 32, 129]);
        assert_eq!(float_to_rgbe([0.0, 0.0, 0.0]), [0, 0, 0, 0]);
        assert_eq!(float_to_rgbe([-1.0, 1.0, f32::NAN]), [0, 128, 0, 129]);
        assert_eq!(float_to_rgbe([f32::INFINITY, 0.0, 0.0]), [255; 4]);
        assert_eq!(float_to_rgbe([f32::MAX, 1.0, 0.0]), [255; 4]);
        assert_eq!(float_to_rgbe([ZERO_AT_OR_BELOW, 0.0, 0.0]), [0; 4]);
        assert_eq!(rgbe_to_float([17, 3, 9, 0]), [0.0; 3]);
        assert_eq!(
            rgbe_to_float([128, 64, 32, 129]),
            [1.003_906_3, 0.503_906_25, 0.253_906_25]
        );
        // Decoding then encoding is the identity on canonical pixels.
        for p in [[200u8, 13, 0, 140], [255, 255, 255, 200], [128, 1, 77, 100]] {
            assert_eq!(float_to_rgbe(rgbe_to_float(p)), p);
        }
        assert_eq!(frexp(1.0), (0.5, 1));
        assert_eq!(frexp(3.0), (0.75, 2));
        let (m, e) = frexp(1e-310);
        assert!((0.5..1.0).contains(&m) && e == -1029, "{m} {e}");
    }

    /// Radiance's setcolr in double precision, written out literally.
    fn setcolr_reference(c: [f32; 3]) -> [u8; 4] {
        let clean = |v: f32| {
            if v.is_nan() || v <= 0.0 {
                0.0
            } else {
                v as f64
            }
        };
        let (r, g, b) = (clean(c[0]), clean(c[1]), clean(c[2]));
        let d = r.max(g).max(b);
        if d <= 1e-32 {
            return [0, 0, 0, 0];
        }
        let (m, e) = frexp(d);
        if e + 128 > 255 {
            return [255, 255, 255, 255];
        }
        let k = m * 256.0 / d;
        [(r * k) as u8, (g * k) as u8, (b * k) as u8, (e + 128) as u8]
    }

    proptest::proptest! {
        #[test]
        fn encoding_equals_radiance_double_arithmetic(
            r in proptest::num::f32::ANY, g in proptest::num::f32::ANY, b in proptest::num::f32::ANY,
            s in 0.0f32..1.0, k in -40i32..40) {
            proptest::prop_assert_eq!(float_to_rgbe([r, g, b]), setcolr_reference([r, g, b]));
            // Values near one another (the common case) and across the exponent range.
            let base = 10f32.powi(k);
            let c = [base, base * s, base * s * s];
            proptest::prop_assert_eq!(float_to_rgbe(c), setcolr_reference(c));
        }
    }

    #[test]
    fn encoding_near_the_zero_threshold_and_exponent_edges() {
        // Every exponent, and the neighbours of the 1e-32 threshold.
        let mut values = vec![
            ZERO_AT_OR_BELOW,
            f32::from_bits(ZERO_AT_OR_BELOW.to_bits() + 1),
        ];
        values.extend((1..255u32).map(|e| f32::from_bits(e << 23 | 0x2a_aaaa)));
        for v in values {
            for c in [[v, 0.0, 0.0], [v * 0.3, v, v * 0.7], [0.0, 0.0, v]] {
                assert_eq!(float_to_rgbe(c), setcolr_reference(c), "{c:?}");
            }
        }
    }

    #[test]
    fn decoding_equals_the_rounded_exact_product_for_every_byte_pair() {
        for e in 0..=255u8 {
            for m in 0..=255u8 {
                let want = if e == 0 {
                    0.0
                } else {
                    ((m as f64 + 0.5) * 2f64.powi(e as i32 - 136)) as f32
                };
                let got = rgbe_to_float([m, m, m, e]);
                assert_eq!(got[0].to_bits(), want.to_bits(), "m {m} e {e}");
            }
        }
    }

    #[test]
    fn row_conversions_match_the_pixel_functions() {
        let n = 37;
        let src: Vec<f32> = (0..3 * n)
            .map(|i| (i as f32 * 0.37).sin() * 10f32.powi(i as i32 % 9 - 4))
            .collect();
        let mut line = vec![0u8; 4 * n];
        floats_to_planes::<3>(&src, n, &mut line);
        let mut back = vec![0f32; 3 * n];
        planes_to_floats(&line, n, &mut back);
        for i in 0..n {
            let q = float_to_rgbe([src[3 * i], src[3 * i + 1], src[3 * i + 2]]);
            assert_eq!(planar_pixel(&line, n, i), q);
            assert_eq!(back[3 * i..3 * i + 3], rgbe_to_float(q));
        }
        floats_to_planes::<1>(&src[..n], n, &mut line);
        assert_eq!(planar_pixel(&line, n, 5), float_to_rgbe([src[5]; 3]));
    }

    #[test]
    fn rle_runs_are_coded_like_radiance() {
        let mut out = Vec::new();
        rle_component(&[5, 5, 5, 5, 5, 1, 2, 3, 3, 9], &mut out);
        assert_eq!(out, vec![133, 5, 5, 1, 2, 3, 3, 9]);
        out.clear();
        // A short run (2) right before a long run is sent as a run.
        rle_component(&[7, 7, 4, 4, 4, 4], &mut out);
        assert_eq!(out, vec![130, 7, 132, 4]);
        out.clear();
        rle_component(&[1; 300], &mut out);
        assert_eq!(out, vec![255, 1, 255, 1, 174, 1]);
    }
}
