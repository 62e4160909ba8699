//! Exposure alignment by median threshold bitmaps (Ward, "Fast, robust image registration
//! for compositing high dynamic range photographs from hand-held exposures", Journal of
//! Graphics Tools 8(2), 2003).
//!
//! Each exposure's grey image is thresholded at its own median, which splits the pixels
//! in the same place whatever the exposure; pixels within `noise` codes of the median are
//! excluded (the exclusion bitmap), since noise flips them. The translation between two
//! exposures minimises the share of differing bits among the non-excluded ones. The
//! search runs on an image pyramid down to about 64 pixels: the coarsest level is
//! searched exhaustively over `max_shift`, then at each finer level the offset is doubled
//! and the offsets within two pixels of it are tried (Ward tries one; the exhaustive
//! coarse search and the wider window make the search robust where few pixels are
//! unclipped). Frames are aligned to their neighbour, working outward from the
//! middle exposure, and the offsets accumulated, as Ward recommends (neighbours have
//! the most similar bitmaps); a direct search against the middle exposure replaces the
//! chained offset where it matches better (a chain breaks where a pair of dark frames
//! shares little but noise). Pyramids and pair searches run in parallel (rayon).

use rayon::prelude::*;

use crate::frame::Frame;

/// Options of [`align`].
#[derive(Debug, Clone, Copy)]
pub struct AlignOptions {
    /// Largest shift between neighbouring exposures searched, pixels.
    pub max_shift: u32,
    /// Exclusion half-width around the median, in 8-bit grey codes.
    pub noise: u8,
}

impl Default for AlignOptions {
    fn default() -> Self {
        AlignOptions {
            max_shift: 64,
            noise: 4,
        }
    }
}

/// Coarsest pyramid level's shorter side, pixels (at least).
const COARSEST: usize = 64;

/// One pyramid level of a grey image, with its histogram.
struct Level {
    w: usize,
    h: usize,
    grey: Vec<u8>,
    hist: [usize; 256],
}

impl Level {
    fn new(w: usize, h: usize, grey: Vec<u8>) -> Level {
        let hist = histogram(&grey);
        Level { w, h, grey, hist }
    }
}

/// The threshold bitmap and the exclusion bitmap (1 where the pixel is far enough from
/// the threshold to count), packed 64 pixels to a word, rows padded to whole words with
/// zero exclusion bits, as Ward packs them: a shifted comparison is a funnel shift, an
/// XOR, an AND and a population count per 64 pixels.
struct Bitmaps {
    w: usize,
    h: usize,
    /// Words per row.
    wpr: usize,
    tb: Vec<u64>,
    eb: Vec<u64>,
}

fn half(l: &Level) -> Level {
    let (w, h) = ((l.w / 2).max(1), (l.h / 2).max(1));
    let mut grey = vec![0u8; w * h];
    grey.par_chunks_mut(w).enumerate().for_each(|(y, row)| {
        let y0 = (2 * y).min(l.h - 1);
        let y1 = (2 * y + 1).min(l.h - 1);
        for (x, v) in row.iter_mut().enumerate() {
            let x0 = (2 * x).min(l.w - 1);
            let x1 = (2 * x + 1).min(l.w - 1);
            let s = l.grey[y0 * l.w + x0] as u32
                + l.grey[y0 * l.w + x1] as u32
                + l.grey[y1 * l.w + x0] as u32
                + l.grey[y1 * l.w + x1] as u32;
            *v = ((s + 2) / 4) as u8;
        }
    });
    Level::new(w, h, grey)
}

/// The grey value at `percentile` (0..1) of a histogram.
fn percentile(hist: &[usize; 256], total: usize, p: f64) -> u8 {
    let rank = ((total as f64 * p) as usize).min(total.saturating_sub(1));
    let mut acc = 0;
    for (i, &c) in hist.iter().enumerate() {
        acc += c;
        if acc > rank {
            return i as u8;
        }
    }
    255
}

fn histogram(grey: &[u8]) -> [usize; 256] {
    grey.par_chunks(1 << 16)
        .map(|c| {
            let mut hist = [0usize; 256];
            for &v in c {
                hist[v as usize] += 1;
            }
            hist
        })
        .reduce(
            || [0usize; 256],
            |mut a, b| {
                for (x, y) in a.iter_mut().zip(b) {
                    *x += y;
                }
                a
            },
        )
}

/// The threshold percentile for a pair: the median (Ward's choice) unless it lies in
/// the clipped or black codes of either image, then the percentile nearest 50 % whose
/// values are clear of both ends in both images (Ward 2003 §3 suggests this for very
/// bright or dark exposures).
fn pair_percentile(ha: &[usize; 256], hb: &[usize; 256], count: usize, noise: u8) -> f64 {
    let ok = |v: u8| v as i32 > 4 * noise as i32 && (v as i32) < 255 - 4 * noise as i32;
    for p in [
        0.5, 0.4, 0.6, 0.3, 0.7, 0.2, 0.8, 0.1, 0.9, 0.05, 0.95, 0.02, 0.98, 0.01, 0.99,
    ] {
        if ok(percentile(ha, count, p)) && ok(percentile(hb, count, p)) {
            return p;
        }
    }
    0.5
}

fn bitmaps(l: &Level, noise: u8, p: f64) -> Bitmaps {
    let median = percentile(&l.hist, l.grey.len(), p) as i32;
    let wpr = l.w.div_ceil(64);
    let mut tb = vec![0u64; wpr * l.h];
    let mut eb = vec![0u64; wpr * l.h];
    tb.par_chunks_mut(wpr)
        .zip(eb.par_chunks_mut(wpr))
        .enumerate()
        .for_each(|(y, (t, e))| {
            let row = &l.grey[y * l.w..(y + 1) * l.w];
            for (k, chunk) in row.chunks(64).enumerate() {
                // 0/1 bytes first (vectorised), then eight at a time into bits.
                let (mut tb8, mut eb8) = ([0u8; 64], [0u8; 64]);
                for (i, &v) in chunk.iter().enumerate() {
                    let v = v as i32;
                    tb8[i] = (v > median) as u8;
                    eb8[i] = ((v - median).abs() > noise as i32) as u8;
                }
                t[k] = pack64(&tb8);
                e[k] = pack64(&eb8);
            }
        });
    Bitmaps {
        w: l.w,
        h: l.h,
        wpr,
        tb,
        eb,
    }
}

/// Sixty-four 0/1 bytes to the bits of a word (byte i to bit i): eight bytes at a time
/// by one multiplication that gathers each byte's low bit into the top byte.
#[inline]
fn pack64(bytes: &[u8; 64]) -> u64 {
    let mut w = 0u64;
    for g in 0..8 {
        let mut b = [0u8; 8];
        b.copy_from_slice(&bytes[8 * g..8 * g + 8]);
        let packed = u64::from_le_bytes(b).wrapping_mul(0x0102_0408_1020_4080) >> 56;
        w |= packed << (8 * g);
    }
    w
}

/// Word `k` of a packed row shifted so that bit x holds the row's bit x − s.
#[inline]
fn shifted_word(row: &[u64], k: usize, s: i64) -> u64 {
    let get = |i: i64| -> u64 {
        if i >= 0 && (i as usize) < row.len() {
            row[i as usize]
        } else {
            0
        }
    };
    let o = s.div_euclid(64);
    let r = s.rem_euclid(64) as u32;
    let k = k as i64;
    if r == 0 {
        get(k - o)
    } else {
        (get(k - o) << r) | (get(k - o - 1) >> (64 - r))
    }
}

/// Grey pyramid of a frame, finest first, down to [`COARSEST`] pixels on the shorter
/// side (at most seven levels).
fn pyramid(frame: &Frame) -> Vec<Level> {
    let mut level = Level::new(frame.width as usize, frame.height as usize, frame.grey8());
    let mut out = Vec::new();
    for _ in 0..7 {
        let next = (level.w.min(level.h) >= 2 * COARSEST).then(|| half(&level));
        out.push(level);
        match next {
            Some(n) => level = n,
            None => break,
        }
    }
    out
}

/// Differing and comparable (non-excluded in both) bits with `b` shifted by (dx, dy):
/// compares `a(x, y)` with `b(x − dx, y − dy)` over the overlap (bits shifted in from
/// outside `b` have zero exclusion bits, so they never count).
fn difference(a: &Bitmaps, b: &Bitmaps, dx: i64, dy: i64) -> (u64, u64) {
    let (w, h) = (a.w as i64, a.h as i64);
    let y0 = dy.max(0);
    let y1 = (h + dy.min(0)).min(h);
    if dx.abs() >= w || y1 <= y0 {
        return (0, 0);
    }
    let wpr = a.wpr;
    (y0..y1)
        .into_par_iter()
        .map(|y| {
            let ra = y as usize * wpr;
            let rb = (y - dy) as usize * wpr;
            let (ta, ea) = (&a.tb[ra..ra + wpr], &a.eb[ra..ra + wpr]);
            let (tb, eb) = (&b.tb[rb..rb + wpr], &b.eb[rb..rb + wpr]);
            let (mut n, mut v) = (0u64, 0u64);
            for k in 0..wpr {
                let e = ea[k] & shifted_word(eb, k, dx);
                n += ((ta[k] ^ shifted_word(tb, k, dx)) & e).count_ones() as u64;
                v += e.count_ones() as u64;
            }
            (n, v)
        })
        .reduce(|| (0, 0), |p, q| (p.0 + q.0, p.1 + q.1))
}

/// Search radius at each intermediate level around the doubled coarser offset (Ward uses
/// 1; 2 lets a finer level undo a one-pixel mistake of the coarser one, where little of
/// the frame is unclipped, at 25 instead of 9 tries per level). The finest level, the
/// costly one, tries Ward's 9.
const SEARCH: i64 = 2;

/// The shift (dx, dy) of `b` relative to `a`: `b` shows `a`'s pixel (x, y) at
/// (x − dx, y − dy).
fn shift_between(a: &[Bitmaps], b: &[Bitmaps], max_shift: u32) -> (i32, i32) {
    let (mut dx, mut dy) = (0i64, 0i64);
    let levels = a.len().min(b.len());
    for l in (0..levels).rev() {
        dx *= 2;
        dy *= 2;
        // The coarsest level is searched exhaustively over the whole range.
        // (At most a quarter of the shorter side: larger shifts leave too little overlap
        // to compare.)
        let quarter = (a[l].w.min(a[l].h) / 4) as i64;
        let r = if l + 1 == levels {
            ((max_shift as i64 >> l) + 1).min(quarter.max(1))
        } else if l == 0 {
            1
        } else {
            SEARCH
        };
        let mut best = (u64::MAX, 0i64, 0i64);
        for j in -r..=r {
            for i in -r..=r {
                let (cx, cy) = (dx + i, dy + j);
                if cx.abs() > quarter.max(1) << 1 || cy.abs() > quarter.max(1) << 1 {
                    continue;
                }
                let (d, valid) = difference(&a[l], &b[l], cx, cy);
                // The share of comparable bits that differ, so shifts that push the
                // informative parts out of the overlap are not favoured.
                if valid < 16 {
                    continue;
                }
                let score = d.saturating_mul(1 << 24) / valid;
                if score < best.0
                    || (score == best.0 && cx.abs() + cy.abs() < best.1.abs() + best.2.abs())
                {
                    best = (score, cx, cy);
                }
            }
        }
        dx = best.1;
        dy = best.2;
    }
    (dx as i32, dy as i32)
}

/// Score (share of differing comparable bits, finest level) of `b` at shift `d`
/// relative to `a`.
fn pair_score(a: &Bitmaps, b: &Bitmaps, d: (i32, i32)) -> f64 {
    let (n, valid) = difference(a, b, d.0 as i64, d.1 as i64);
    if valid < 16 {
        f64::INFINITY
    } else {
        n as f64 / valid as f64
    }
}

/// Translation of every frame relative to the middle one (frames sorted by exposure):
/// frame `q` shows reference pixel (x, y) at (x − dx, y − dy).
///
/// Each frame has two candidates: its neighbour's shift plus the pair shift (Ward's
/// chaining) and its shift found directly against the middle frame; the one whose
/// bitmaps agree better with the neighbour's and the middle frame's at the finest level
/// (sum of the two disagreement shares) is kept. Bitmap pyramids are built once per
/// frame and threshold percentile.
pub fn align(frames: &[Frame], opts: &AlignOptions) -> Vec<(i32, i32)> {
    let pyramids: Vec<Vec<Level>> = frames.par_iter().map(pyramid).collect();
    let count = pyramids[0][0].grey.len();
    let n = frames.len();
    let reference = n / 2;
    let neighbour = |q: usize| if q < reference { q + 1 } else { q - 1 };
    // The pairs compared: (a, b) = (neighbour, q) and (reference, q).
    let mut pairs: Vec<(usize, usize)> = Vec::new();
    for q in (0..n).filter(|&q| q != reference) {
        pairs.push((neighbour(q), q));
        if neighbour(q) != reference {
            pairs.push((reference, q));
        }
    }
    let percentile_of = |a: usize, b: usize| {
        pair_percentile(
            &pyramids[a][0].hist,
            &pyramids[b][0].hist,
            count,
            opts.noise,
        )
    };
    let key = |f: usize, p: f64| (f, p.to_bits());
    let mut keys: Vec<(usize, u64)> = Vec::new();
    for &(a, b) in &pairs {
        let p = percentile_of(a, b);
        for k in [key(a, p), key(b, p)] {
            if !keys.contains(&k) {
                keys.push(k);
            }
        }
    }
    let built: Vec<Vec<Bitmaps>> = keys
        .par_iter()
        .map(|&(f, p)| {
            pyramids[f]
                .iter()
                .map(|l| bitmaps(l, opts.noise, f64::from_bits(p)))
                .collect()
        })
        .collect();
    let bitmaps_of = |a: usize, b: usize| -> (&[Bitmaps], &[Bitmaps]) {
        let p = percentile_of(a, b);
        let find = |k| &built[keys.iter().position(|x| *x == k).expect("built above")];
        (find(key(a, p)), find(key(b, p)))
    };
    let shifts_found: Vec<(i32, i32)> = pairs
        .par_iter()
        .map(|&(a, b)| {
            let (ba, bb) = bitmaps_of(a, b);
            shift_between(ba, bb, opts.max_shift)
        })
        .collect();
    let found =
        |a: usize, b: usize| shifts_found[pairs.iter().position(|x| *x == (a, b)).expect("pair")];
    let mut shifts = vec![(0, 0); n];
    let order: Vec<usize> = (0..reference).rev().chain(reference + 1..n).collect();
    for q in order {
        let k = neighbour(q);
        let pair = found(k, q);
        let chained = (shifts[k].0 + pair.0, shifts[k].1 + pair.1);
        let direct = if k == reference {
            chained
        } else {
            found(reference, q)
        };
        shifts[q] = if chained == direct {
            chained
        } else {
            let rel = |s: (i32, i32)| (s.0 - shifts[k].0, s.1 - shifts[k].1);
            let score = |s: (i32, i32)| {
                let (na, nb) = bitmaps_of(k, q);
                let (ra, rb) = bitmaps_of(reference, q);
                pair_score(&na[0], &nb[0], rel(s)) + pair_score(&ra[0], &rb[0], s)
            };
            let (sc, sd) = (score(chained), score(direct));
            if sd < sc {
                direct
            } else {
                chained
            }
        };
    }
    shifts
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A textured frame seen through a window offset by (ox, oy), with brightness `k`.
    fn textured(ox: i64, oy: i64, k: f64) -> Frame {
        let (w, h) = (160u32, 120u32);
        let mut codes = Vec::with_capacity((w * h * 3) as usize);
        for y in 0..h as i64 {
            for x in 0..w as i64 {
                let (u, v) = ((x - ox) as f64, (y - oy) as f64);
                let cell = ((u.div_euclid(5.0) as i64 * 7919) ^ (v.div_euclid(5.0) as i64 * 104729))
                    as u64;
                let hash =
                    (cell.wrapping_mul(0x9e37_79b9_7f4a_7c15) >> 40) as f64 / (1u64 << 24) as f64;
                let s = 0.25 + 0.35 * hash + 0.15 * ((u + v) * 0.031).sin();
                let c = ((s * k).clamp(0.0, 1.0) * 255.0).round() as u16;
                codes.extend([c, c, c]);
            }
        }
        Frame::from_codes("t", w, h, 256, codes, k).unwrap()
    }

    #[test]
    fn packed_comparison_matches_a_direct_count() {
        let (w, h) = (150usize, 7usize);
        let grey = |seed: u64| -> Level {
            let mut r = crate::simulate::Rng::new(seed);
            Level::new(
                w,
                h,
                (0..w * h).map(|_| (r.uniform() * 255.0) as u8).collect(),
            )
        };
        let (la, lb) = (grey(1), grey(2));
        let (a, b) = (bitmaps(&la, 4, 0.5), bitmaps(&lb, 4, 0.5));
        let ma = percentile(&la.hist, la.grey.len(), 0.5) as i32;
        let mb = percentile(&lb.hist, lb.grey.len(), 0.5) as i32;
        for (dx, dy) in [
            (0i64, 0i64),
            (1, 0),
            (-1, 2),
            (63, 1),
            (64, -1),
            (-65, 0),
            (100, 3),
        ] {
            let (mut n, mut v) = (0u64, 0u64);
            for y in 0..h as i64 {
                for x in 0..w as i64 {
                    let (bx, by) = (x - dx, y - dy);
                    if bx < 0 || by < 0 || bx >= w as i64 || by >= h as i64 {
                        continue;
                    }
                    let pa = la.grey[(y * w as i64 + x) as usize] as i32;
                    let pb = lb.grey[(by * w as i64 + bx) as usize] as i32;
                    if (pa - ma).abs() > 4 && (pb - mb).abs() > 4 {
                        v += 1;
                        n += ((pa > ma) != (pb > mb)) as u64;
                    }
                }
            }
            assert_eq!(difference(&a, &b, dx, dy), (n, v), "shift ({dx}, {dy})");
        }
    }

    #[test]
    fn finds_translations_between_exposures() {
        let frames = vec![
            textured(7, -3, 0.5),
            textured(0, 0, 1.0),
            textured(-12, 9, 1.6),
        ];
        let s = align(&frames, &AlignOptions::default());
        // Frame content at reference (x, y) appears at (x + ox, y + oy): dx = -ox.
        assert_eq!(s, vec![(-7, 3), (0, 0), (12, -9)]);
    }
}
