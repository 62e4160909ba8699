//! Histogram adjustment (seed App. F §4): the histogram of log foveal adaptation
//! luminances (§4.2), its cumulative distribution (Eq. 2), the ceiling that keeps the
//! mapping's contrast at or below a linear operator's (Eq. 5c) or below human threshold
//! visibility (Eq. 7c), truncation with iteration (the `histogram_ceiling` pseudocode)
//! and the resulting brightness mapping (Eq. 4).

use crate::vision;

/// Number of histogram bins (the paper uses 100).
pub const BINS: usize = 100;
/// Lowest world luminance considered visible, cd/m² (pcond's `LMIN`).
pub const L_MIN: f64 = 1e-7;
/// Highest world luminance considered, cd/m² (Radiance 6 pcond's `LMAX`; the paper
/// takes the largest spot average, and nothing brighter than this is seen without harm).
pub const L_MAX: f64 = 1e7;
/// Iteration stops when fewer than this share of the samples were trimmed (§4.4: 2.5 %).
pub const TOLERANCE: f64 = 0.025;

/// Display characteristics the mapping targets.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct DisplayRange {
    /// Maximum display luminance Ldmax, cd/m².
    pub ld_max: f64,
    /// Display dynamic range Ldmax / Ldmin.
    pub ld_dyn: f64,
}

impl DisplayRange {
    /// Black level Ldmin = Ldmax / dynamic range.
    pub fn ld_min(&self) -> f64 {
        self.ld_max / self.ld_dyn
    }

    fn b_min(&self) -> f64 {
        self.ld_min().ln()
    }

    fn b_max(&self) -> f64 {
        self.ld_max.ln()
    }
}

impl Default for DisplayRange {
    /// A 100 cd/m² display with a 100:1 range (1 to 100 cd/m², the paper's Fig. 7 and
    /// Radiance 6 pcond's defaults).
    fn default() -> DisplayRange {
        DisplayRange {
            ld_max: 100.0,
            ld_dyn: 100.0,
        }
    }
}

/// Histogram of log adaptation luminance (natural log, cd/m²).
#[derive(Debug, Clone, PartialEq)]
pub struct Histogram {
    /// Counts (weights) per bin.
    pub bins: [f64; BINS],
    /// Total count T.
    pub total: f64,
    /// Lower edge of the first bin, log(cd/m²).
    pub b_min: f64,
    /// Upper edge of the last bin.
    pub b_max: f64,
    /// Weighted mean log luminance of the counted samples.
    pub b_mean: f64,
}

impl Histogram {
    /// Histogram of the luminances `lw` (cd/m²) with weights `weight`.
    ///
    /// Limits as §4.2 and pcond: the maximum is 1 % above the largest sample (capped at
    /// [`L_MAX`]); the minimum is the smallest sample, or [`L_MIN`] when below it. When
    /// the smallest sample sets the minimum, the range is widened by one bin and half
    /// of the second bin's count moved into the first, so that the darkest samples are
    /// not all piled on one edge. Samples at the limits are not counted.
    pub fn from_samples(lw: &[f64], weight: impl Fn(usize) -> f64) -> Histogram {
        Histogram::with_point_samples(lw, weight, &[])
    }

    /// As [`Histogram::from_samples`], plus single-pixel luminances `points` that
    /// together weigh as much as the foveal samples (Radiance 6 pcond adds 16 random
    /// pixels per foveal sample this way; the paper uses foveal samples only).
    pub fn with_point_samples(
        lw: &[f64],
        weight: impl Fn(usize) -> f64,
        points: &[f32],
    ) -> Histogram {
        let mut lo = f64::INFINITY;
        let mut hi = 0.0f64;
        for l in lw.iter().copied().chain(points.iter().map(|&p| p as f64)) {
            if l.is_finite() {
                lo = lo.min(l);
                hi = hi.max(l);
            }
        }
        let mut hi = (hi * 1.01).min(L_MAX);
        if !(hi > L_MIN) {
            hi = L_MIN * 10.0;
        }
        let b_max = hi.ln();
        let (b_min, lo, duplicated) = if !(lo >= L_MIN) {
            (L_MIN.ln(), L_MIN, false)
        } else {
            let b = b_max - (b_max - lo.ln()) * BINS as f64 / (BINS - 1) as f64;
            (b, b.exp(), true)
        };
        let mut h = Histogram {
            bins: [0.0; BINS],
            total: 0.0,
            b_min,
            b_max,
            b_mean: 0.0,
        };
        let mut sum_b = 0.0;
        let mut add = |h: &mut Histogram, l: f64, w: f64| {
            if !(l >= lo + 1e-6) || l >= hi - 1e-6 {
                return;
            }
            let b = l.ln();
            let k = h.bin_of(b);
            sum_b += w * b;
            h.bins[k] += w;
            h.total += w;
        };
        for (i, &l) in lw.iter().enumerate() {
            add(&mut h, l, weight(i));
        }
        if !points.is_empty() {
            let w = h.total / points.len() as f64;
            for &p in points {
                add(&mut h, p as f64, w);
            }
        }
        h.b_mean = if h.total > 0.0 {
            sum_b / h.total
        } else {
            0.5 * (b_min + b_max)
        };
        if duplicated {
            h.bins[1] *= 0.5;
            h.bins[0] += h.bins[1];
        }
        h
    }

    /// Bin index of log luminance `b` (clamped into range).
    pub fn bin_of(&self, b: f64) -> usize {
        let i = (BINS as f64 * (b - self.b_min) / (self.b_max - self.b_min)) as i64;
        i.clamp(0, BINS as i64 - 1) as usize
    }

    /// Width of one bin, Δb.
    pub fn bin_width(&self) -> f64 {
        (self.b_max - self.b_min) / BINS as f64
    }
}

/// Which contrast ceiling limits the histogram.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Ceiling {
    /// Never exceed a linear operator's contrast (Eq. 5a–5c).
    Linear,
    /// Never exceed human threshold visibility (Eq. 7a–7c).
    Human,
}

/// The brightness mapping: world luminance to display luminance (Eq. 4 over the
/// adjusted histogram).
#[derive(Debug, Clone, PartialEq)]
pub struct BrightnessMap {
    /// The adjusted (trimmed) histogram.
    pub adjusted: [f64; BINS],
    /// Cumulative distribution P at the bin edges (Eq. 2), `BINS + 1` values.
    pub cumulative: [f64; BINS + 1],
    /// Histogram limits, log(cd/m²).
    pub b_min: f64,
    /// Upper limit.
    pub b_max: f64,
    /// The display.
    pub display: DisplayRange,
    /// Trimming iterations done.
    pub iterations: usize,
}

impl BrightnessMap {
    fn cdf(adjusted: &[f64; BINS]) -> ([f64; BINS + 1], f64) {
        let total: f64 = adjusted.iter().sum();
        let mut c = [0.0; BINS + 1];
        let mut sum = 0.0;
        for i in 0..BINS {
            c[i] = sum / total;
            sum += adjusted[i];
        }
        c[BINS] = 1.0;
        (c, total)
    }

    /// Adjust `hist` to the ceiling by truncation and iteration (§4.4 pseudocode).
    /// `None` when the display range already holds the world range (the iteration
    /// would not converge): then a linear operator is the right choice.
    pub fn build(
        hist: &Histogram,
        display: DisplayRange,
        ceiling: Ceiling,
    ) -> Option<BrightnessMap> {
        Self::build_with(hist, display, ceiling, false)
    }

    /// As [`BrightnessMap::build`]; with `current_total_tolerance` the iteration stops
    /// when under 2.5 % of the *current* total was trimmed (Radiance 6 pcond) rather
    /// than 2.5 % of the original total (the paper's pseudocode).
    pub fn build_with(
        hist: &Histogram,
        display: DisplayRange,
        ceiling: Ceiling,
        current_total_tolerance: bool,
    ) -> Option<BrightnessMap> {
        if !(hist.total > 0.0) {
            return None;
        }
        let mut map = BrightnessMap {
            adjusted: hist.bins,
            cumulative: [0.0; BINS + 1],
            b_min: hist.b_min,
            b_max: hist.b_max,
            display,
            iterations: 0,
        };
        let db = hist.bin_width();
        let tolerance = hist.total * TOLERANCE;
        for _ in 0..10_000 {
            let (c, total) = Self::cdf(&map.adjusted);
            map.cumulative = c;
            if total <= tolerance {
                return None;
            }
            map.iterations += 1;
            let t_db = total * db;
            let mut trimmings = 0.0;
            for i in 0..BINS {
                let b = map.b_min + (i as f64 + 0.5) * db;
                let ceil = t_db * map.ceiling_factor(b.exp(), ceiling);
                if map.adjusted[i] > ceil {
                    trimmings += map.adjusted[i] - ceil;
                    map.adjusted[i] = ceil;
                }
            }
            let limit = if current_total_tolerance {
                total * TOLERANCE
            } else {
                tolerance
            };
            if trimmings <= limit {
                // The mapping keeps the distribution this last pass was checked
                // against (the trimmed counts differ from it by under 2.5 %), as
                // Radiance's pcond does.
                return Some(map);
            }
        }
        None
    }

    /// The ceiling on f(b) over T·Δb at world luminance `lw` (Eq. 5c or Eq. 7c), for the
    /// current mapping.
    fn ceiling_factor(&self, lw: f64, ceiling: Ceiling) -> f64 {
        let b_ld = self.display_brightness(lw);
        let ld = b_ld.exp();
        let ratio = match ceiling {
            Ceiling::Human => vision::threshold(ld) / vision::threshold(lw),
            Ceiling::Linear => ld / lw,
        };
        ratio / (ld * (self.display.b_max() - self.display.b_min()) / lw)
    }

    /// Cumulative distribution at log luminance `b`, interpolated linearly (§4.2.1).
    pub fn cumulative_at(&self, b: f64) -> f64 {
        let x = BINS as f64 * (b - self.b_min) / (self.b_max - self.b_min);
        let i = (x as usize).min(BINS - 1);
        let f = x - i as f64;
        self.cumulative[i] * (1.0 - f) + self.cumulative[i + 1] * f
    }

    /// Display brightness log(Ld) for world luminance `lw` cd/m² (Eq. 4).
    pub fn display_brightness(&self, lw: f64) -> f64 {
        let (bd_min, bd_max) = (self.display.b_min(), self.display.b_max());
        if !(lw > L_MIN) {
            return bd_min;
        }
        let b = lw.ln();
        if b <= self.b_min + 1e-6 {
            return bd_min;
        }
        if b >= self.b_max - 1e-6 {
            return bd_max;
        }
        bd_min + self.cumulative_at(b) * (bd_max - bd_min)
    }

    /// Display luminance Ld in cd/m² for world luminance `lw`.
    pub fn display_luminance(&self, lw: f64) -> f64 {
        self.display_brightness(lw).exp()
    }

    /// The per-pixel multiplier `(Ld − Ldmin) / (Ldmax − Ldmin) · k / Lw` tabulated over
    /// log world luminance, for mapping millions of pixels without an `exp` each.
    pub fn multiplier_table(&self, k: f64) -> MultiplierTable {
        let n = MultiplierTable::NODES;
        let (ld_min, ld_max) = (self.display.ld_min(), self.display.ld_max);
        let step = (self.b_max - self.b_min) / n as f64;
        let f = |b: f64| {
            let lw = b.exp();
            (self.display_luminance(lw) - ld_min) / (ld_max - ld_min) * k / lw
        };
        // Nodes just inside the limits, where the mapping is continuous.
        let values: Vec<f64> = (0..=n)
            .map(|i| {
                let b = (self.b_min + i as f64 * step).clamp(self.b_min + 2e-6, self.b_max - 2e-6);
                f(b)
            })
            .collect();
        // The f32 table: nodes at the luminances whose low `shift` bits are zero, from
        // the cell of the black limit to the cell after the white limit's, at least as
        // many a factor of two as the nodes above have (2^k, k = 6..13).
        let black_at = ((self.b_min + 1e-6).exp() as f32).max(L_MIN as f32);
        let white_from = ((self.b_max - 1e-6).exp() as f32).max(black_at);
        let octaves = ((white_from / black_at) as f64).log2().max(1.0);
        let per_octave = (n as f64 / octaves).log2().ceil().clamp(6.0, 13.0) as u32;
        let shift = 23 - per_octave;
        let first = black_at.to_bits() >> shift;
        let last = (white_from.to_bits() >> shift) - first;
        let nodes = (first..=first + last + 1)
            .map(|i| {
                let lw = f32::from_bits(i << shift) as f64;
                let b = lw.ln().clamp(self.b_min + 2e-6, self.b_max - 2e-6);
                f(b) as f32
            })
            .collect();
        let lanes = Lanes {
            shift,
            first,
            last,
            black_at,
            white_from,
            high_end: k as f32,
            nodes,
        };
        MultiplierTable {
            b_min: self.b_min,
            b_max: self.b_max,
            inv_step: 1.0 / step,
            values,
            high_end: k,
            lanes,
        }
    }
}

/// [`BrightnessMap::multiplier_table`]: the multiplier at evenly spaced log luminances,
/// linearly interpolated (relative error under 1e-4 at 16384 nodes).
#[derive(Debug, Clone)]
pub struct MultiplierTable {
    b_min: f64,
    b_max: f64,
    inv_step: f64,
    values: Vec<f64>,
    high_end: f64,
    lanes: Lanes,
}

/// The table in f32 for [`MultiplierTable::fill`], indexed by the bits of the luminance
/// itself, without a logarithm: the nodes lie at the f32 values whose lowest `shift`
/// bits are zero (2^(23 − shift) a factor of two, at least as fine as the f64 table's
/// nodes), and within a cell, whose values share an exponent, the low bits are linear
/// in the luminance.
#[derive(Debug, Clone)]
struct Lanes {
    /// Mantissa bits below the cell index.
    shift: u32,
    /// Cell of the first node, `bits >> shift`.
    first: u32,
    /// Index of the last cell.
    last: u32,
    /// Luminances at or below: black (Ld = Ldmin, and below [`L_MIN`]).
    black_at: f32,
    /// Luminances from here: white (Ld = Ldmax).
    white_from: f32,
    high_end: f32,
    /// The multiplier at each node, one past the last cell.
    nodes: Vec<f32>,
}

impl MultiplierTable {
    /// Table size.
    pub const NODES: usize = 16384;

    /// [`MultiplierTable::at`] for many luminances at once, in f32 (loops that
    /// vectorise): `out[i]` is the multiplier at `lw[i]`, linearly interpolated in the
    /// luminance between nodes at most 0.14 % apart (as close to the exact mapping as
    /// `at`).
    #[inline(always)]
    pub fn fill(&self, lw: &[f32], out: &mut [f32]) {
        // Three loops per chunk: the cells and fractions from the bits (vector code), the
        // table reads (scalar), and the blend and limits (vector code); one loop with
        // the reads inside would stay scalar.
        const CHUNK: usize = 64;
        let t = &self.lanes;
        let low = (1u32 << t.shift) - 1;
        let scale = 1.0 / (1u32 << t.shift) as f32;
        for (out, lw) in out.chunks_mut(CHUNK).zip(lw.chunks(CHUNK)) {
            let mut cell = [0u32; CHUNK];
            let mut x = [0f32; CHUNK];
            for ((cell, x), &l) in cell.iter_mut().zip(x.iter_mut()).zip(lw) {
                let bits = l.to_bits();
                // Out of range (black, white, NaN) lands in a valid cell and is replaced.
                *cell = (bits >> t.shift).wrapping_sub(t.first).min(t.last);
                *x = (bits & low) as f32 * scale;
            }
            let mut v0 = [0f32; CHUNK];
            let mut dv = [0f32; CHUNK];
            for ((&c, v0), dv) in cell.iter().zip(v0.iter_mut()).zip(dv.iter_mut()) {
                let c = c as usize;
                *v0 = t.nodes[c];
                *dv = t.nodes[c + 1] - t.nodes[c];
            }
            for (k, (m, &l)) in out.iter_mut().zip(lw).enumerate() {
                let inside = v0[k] + x[k] * dv[k];
                let v = if l >= t.white_from {
                    t.high_end / l
                } else {
                    inside
                };
                *m = if !(l > t.black_at) { 0.0 } else { v };
            }
        }
    }

    /// Multiplier at world luminance `lw` (0 below [`L_MIN`]).
    pub fn at(&self, lw: f64) -> f64 {
        if !(lw >= L_MIN) {
            return 0.0;
        }
        let b = (lw as f32).ln() as f64;
        if b <= self.b_min + 1e-6 {
            // Ld = Ldmin: black.
            return 0.0;
        }
        if b >= self.b_max - 1e-6 {
            // Ld = Ldmax.
            return self.high_end / lw;
        }
        let x = (b - self.b_min) * self.inv_step;
        let i = (x as usize).min(Self::NODES - 1);
        let f = x - i as f64;
        self.values[i] * (1.0 - f) + self.values[i + 1] * f
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn two_cluster_samples() -> Vec<f64> {
        // A window office: most samples spread over 1-300 cd/m² inside, a cluster over
        // 1000-30000 cd/m² through the window, nothing in between.
        let mut v: Vec<f64> = (0..900).map(|i| 300f64.powf(i as f64 / 899.0)).collect();
        v.extend((0..100).map(|i| 1000.0 * 30f64.powf(i as f64 / 99.0)));
        v
    }

    #[test]
    fn histogram_limits_and_counts() {
        let s = two_cluster_samples();
        let h = Histogram::from_samples(&s, |_| 1.0);
        assert!((h.b_max - (30000.0f64 * 1.01).ln()).abs() < 1e-9);
        // The range was widened by one bin below the smallest sample (1 cd/m²).
        let db = h.b_max / 99.0;
        assert!((h.b_min + db).abs() < 1e-9);
        assert!(h.total > 990.0 && h.total <= 1000.0);
        // Samples below 1e-7 cd/m² clamp the lower limit.
        let dark = Histogram::from_samples(&[0.0, 1e-9, 1.0, 10.0], |_| 1.0);
        assert_eq!(dark.b_min, L_MIN.ln());
    }

    #[test]
    fn linear_ceiling_caps_every_bin_within_tolerance() {
        let s = two_cluster_samples();
        let h = Histogram::from_samples(&s, |_| 1.0);
        let d = DisplayRange::default();
        let m = BrightnessMap::build(&h, d, Ceiling::Linear).expect("compression needed");
        // Eq. 5c: f(b) <= T Δb / (log Ldmax - log Ldmin), T the adjusted total.
        let t: f64 = m.adjusted.iter().sum();
        let ceiling = t * h.bin_width() / (d.ld_max.ln() - d.ld_min().ln());
        let over: f64 = m.adjusted.iter().map(|&f| (f - ceiling).max(0.0)).sum();
        assert!(over <= TOLERANCE * h.total + 1e-9, "over {over}");
        // Monotone, order preserving, display range respected.
        let mut last = 0.0;
        for i in 0..200 {
            let lw = (h.b_min + (h.b_max - h.b_min) * i as f64 / 199.0).exp();
            let ld = m.display_luminance(lw);
            assert!(ld >= last - 1e-12);
            assert!(ld >= d.ld_min() * 0.999999 && ld <= d.ld_max * 1.000001);
            last = ld;
        }
        // The slope of the mapping never exceeds Ld/Lw by more than the tolerance allows:
        // check that the gap between the clusters was compressed (ratio of display
        // luminances well below the world ratio of ~100).
        let ratio = m.display_luminance(1000.0) / m.display_luminance(300.0);
        assert!(ratio < 1.2, "{ratio}");
    }

    #[test]
    fn multiplier_lanes_match_the_mapping() {
        // Compared as display values (multiplier × luminance / k, 0..1): near black the
        // multiplier's relative error grows without bound while its effect vanishes.
        // Both tables interpolate a mapping with kinks (the cumulative distribution is
        // linear between bin edges), so both are first-order accurate at the kinks:
        // within 5e-5 of the exact display value, an eightieth of an 8-bit step.
        let s = two_cluster_samples();
        let h = Histogram::from_samples(&s, |_| 1.0);
        let d = DisplayRange::default();
        let m = BrightnessMap::build(&h, d, Ceiling::Human).unwrap();
        let t = m.multiplier_table(179.0);
        let mut lw: Vec<f32> = (0..20_000)
            .map(|i| (h.b_min - 1.0 + (h.b_max - h.b_min + 2.0) * i as f64 / 20_000.0).exp() as f32)
            .collect();
        lw.extend([0.0, 1e-9, 1e-7, 3e38, f32::NAN]);
        let mut got = vec![0f32; lw.len()];
        t.fill(&lw, &mut got);
        let mut worst = [0f64; 2];
        for (&l, &g) in lw.iter().zip(&got) {
            let l = l as f64;
            if !(l > 0.0) || (l.ln() - h.b_min).abs() < 1e-5 || (l.ln() - h.b_max).abs() < 1e-5 {
                // No luminance, or at a limit, where the mapping steps.
                assert!(g == 0.0 || l.is_finite(), "{l}: {g}");
                continue;
            }
            let exact = if l.ln() <= h.b_min {
                0.0
            } else {
                (m.display_luminance(l) - d.ld_min()) / (d.ld_max - d.ld_min())
            };
            worst[0] = worst[0].max((g as f64 * l / 179.0 - exact).abs());
            worst[1] = worst[1].max((t.at(l) * l / 179.0 - exact).abs());
        }
        assert!(
            worst[0] < 5e-5 && worst[1] < 5e-5,
            "lanes, table: {worst:?}"
        );
        let mut ends = [0f32; 3];
        t.fill(&[f32::INFINITY, 0.0, f32::NAN], &mut ends);
        assert_eq!(ends, [0.0; 3]);
    }

    #[test]
    fn multiplier_table_matches_the_mapping() {
        let s = two_cluster_samples();
        let h = Histogram::from_samples(&s, |_| 1.0);
        let d = DisplayRange::default();
        let m = BrightnessMap::build(&h, d, Ceiling::Linear).unwrap();
        let t = m.multiplier_table(179.0);
        for i in 0..5000 {
            let lw = (h.b_min + (h.b_max - h.b_min) * (i as f64 + 0.5) / 5000.0).exp();
            let want =
                (m.display_luminance(lw) - d.ld_min()) / (d.ld_max - d.ld_min()) * 179.0 / lw;
            let got = t.at(lw);
            assert!(
                (got - want).abs() <= 2e-4 * want.abs() + 1e-12,
                "{lw}: {got} vs {want}"
            );
        }
        assert_eq!(t.at(0.0), 0.0);
        assert!((t.at(1e6) - 179.0 / 1e6).abs() < 1e-15);
    }

    #[test]
    fn no_compression_when_the_display_holds_the_range() {
        let s: Vec<f64> = (0..500).map(|i| 10.0 + (i % 10) as f64).collect();
        let h = Histogram::from_samples(&s, |_| 1.0);
        assert!(BrightnessMap::build(&h, DisplayRange::default(), Ceiling::Linear).is_none());
    }

    #[test]
    fn human_ceiling_darkens_a_dim_scene() {
        // §4.5, Fig. 13: at 1/100th the light, the human ceiling lowers display values.
        let s: Vec<f64> = two_cluster_samples().iter().map(|l| l / 1000.0).collect();
        let h = Histogram::from_samples(&s, |_| 1.0);
        let d = DisplayRange::default();
        let lin = BrightnessMap::build(&h, d, Ceiling::Linear).unwrap();
        let hum = BrightnessMap::build(&h, d, Ceiling::Human).unwrap();
        let at = 0.03;
        assert!(hum.display_luminance(at) < lin.display_luminance(at));
    }
}
