//! Mantiuk, Daly and Kerofsky, "Display adaptive tone mapping", ACM Transactions on
//! Graphics 27(3) (SIGGRAPH 2008), article 68.
//!
//! A global tone curve on log10 luminance, piecewise linear over nodes `δ = 0.1` log10
//! units apart (§4), is chosen so that the contrasts a viewer sees on the display are
//! as close as possible, in JND units, to those the viewer would see in the scene:
//!
//! - §4: a conditional contrast histogram `p(G | l, f)`: for every band `f` of a
//!   Laplacian (difference of Gaussians) decomposition of log10 luminance and every
//!   background level `l` (the band's low-pass, in δ bins), how often each band-pass
//!   contrast `G = k·δ` (|k| ≤ 7) occurs. Bands stop at the first one at or below 3
//!   cycles per degree.
//! - §3: the display, gamma-gain-offset with ambient reflection: it shows luminances
//!   from `Lblack + k·E/π` to `Lpeak + k·E/π`; the human visual system's contrast
//!   sensitivity is Daly's CSF, and contrast becomes JND units through the paper's
//!   transducer with contrast masking.
//! - §4: the node increments `d_i` (display log10 units per δ of input) minimise
//!   `Σ p(G | l, f) · (T(Σ d, S_display) − T(e · G, S_scene))²` subject to `d_i ≥ 0` and
//!   `Σ d_i ≤ log10` of the display's dynamic range; the transducer is linearised at the
//!   current solution and the quadratic program solved again until the curve stops
//!   moving (§4). The brightest node lands on the display's peak.
//!
//! Colour goes back by ratio with the saturation exponent. Defaults: display peak
//! from the display (100 cd/m²), black level peak / dynamic range, no ambient light
//! (reflectivity 0.01), 30 pixels per visual degree, contrast enhancement 1 (the
//! paper's contrast-preserving case), scene contrasts judged at their own background
//! luminance, saturation 1. pfstmo_mantiuk08's default display is an LCD of 200 cd/m²
//! with black 0.8 cd/m² in 60 lux; it judges every scene contrast at 1000 cd/m² and
//! replaces the saturation exponent by the contrast-dependent correction of Mantiuk et
//! al. 2009; its error terms also leave out the largest positive contrast bin (+0.7),
//! which candela keeps (see docs/tonemap_operators.md).

use candela_image::Image;
use rayon::prelude::*;

use super::{check, Prepared};
use crate::display::Display;
use crate::error::Result;

/// Node spacing of the tone curve and bin width of the histogram, log10 units (§4).
pub const DELTA: f64 = 0.1;
/// Lowest and highest log10 luminance the curve covers, cd/m².
const L_MIN: f64 = -8.0;
const L_MAX: f64 = 8.0;
/// Number of curve nodes over `[L_MIN, L_MAX]`.
const X_COUNT: usize = 161;
/// Largest band-pass contrast in the histogram, in δ bins (±0.7 log10 units).
const G_HALF: usize = 7;
const G_COUNT: usize = 2 * G_HALF + 1;
/// Detection threshold of log10 contrast: band-pass values between it and δ/2 count
/// as the smallest visible contrast instead of none (§4).
const THRESHOLD: f64 = 0.0043;

/// Parameters of [`mantiuk08`]: the display model (§3) and the optimisation's (§4).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Mantiuk08Options {
    /// Display peak luminance, cd/m²; `None`: the display's Ldmax.
    pub peak: Option<f64>,
    /// Display black level, cd/m²; `None`: peak / the display's dynamic range.
    pub black: Option<f64>,
    /// Ambient illuminance on the screen, lux (0 in the paper's dark room).
    pub ambient: f64,
    /// Diffuse reflectivity of the screen (0.01).
    pub reflectivity: f64,
    /// Pixels per visual degree (30), sets the bands' frequencies.
    pub pixels_per_degree: f64,
    /// Contrast enhancement factor `e` on the scene's contrasts (1: preserve).
    pub enhancement: f64,
    /// Adaptation luminance (cd/m²) at which the scene's contrasts are judged; `None`:
    /// each contrast at its own background, as §4 (pfstmo_mantiuk08 fixes 1000).
    pub scene_adaptation: Option<f64>,
    /// Colour saturation exponent.
    pub saturation: f64,
}

impl Default for Mantiuk08Options {
    fn default() -> Self {
        Mantiuk08Options {
            peak: None,
            black: None,
            ambient: 0.0,
            reflectivity: 0.01,
            pixels_per_degree: 30.0,
            enhancement: 1.0,
            scene_adaptation: None,
            saturation: 1.0,
        }
    }
}

impl Mantiuk08Options {
    /// One line for `--verbose`.
    pub fn describe(&self) -> String {
        let cd = |v: Option<f64>, d: &str| v.map_or(d.to_string(), |v| format!("{v} cd/m2"));
        format!(
            "Mantiuk et al. 2008 display adaptive, peak {}, black {}, ambient {} lux, reflectivity {}, {} px/deg, enhancement {}, scene adaptation {}, saturation {}",
            cd(self.peak, "Ldmax"),
            cd(self.black, "Ldmax/Ldyn"),
            self.ambient,
            self.reflectivity,
            self.pixels_per_degree,
            self.enhancement,
            cd(self.scene_adaptation, "per background"),
            self.saturation
        )
    }
}

/// Daly's contrast sensitivity function (the CSF of the paper's §3): sensitivity at
/// spatial frequency `rho` (cycles per degree) and adaptation luminance `l` (cd/m²), for
/// a 1 deg² field seen from 0.5 m along a cardinal orientation, peak sensitivity 250.
pub fn csf_daly(rho: f64, l: f64) -> f64 {
    if !(rho > 0.0 && l > 0.0) {
        return 0.0;
    }
    let a = 0.801 * (1.0 + 0.7 / l).powf(-0.2);
    let b = 0.3 * (1.0 + 100.0 / l).powf(0.15);
    let eps = 0.9;
    let s1 = |r: f64| {
        let br = b * eps * r;
        ((3.23 * (r * r).powf(-0.3)).powi(5) + 1.0).powf(-0.2)
            * a
            * eps
            * r
            * (-br).exp()
            * (1.0 + 0.06 * br.exp()).sqrt()
    };
    // Accommodation at 0.5 m; no eccentricity; orientation factor 1 at θ = 0.
    let r_a = 0.856 * 0.5f64.powf(0.14);
    250.0 * s1(rho).min(s1(rho / r_a))
}

/// The transducer of a log10 contrast `g` into JND units at sensitivity `s`, with
/// contrast masking, as the paper's visual model uses it (§3).
pub fn transducer(g: f64, s: f64) -> f64 {
    let w = 10f64.powf(g.abs()) - 1.0;
    let sw = s * w;
    let t = 3.291 * ((1.0 + sw.powi(3)).cbrt() - 1.0) / (0.2599 * (3.433 + sw).powf(0.8));
    t.copysign(g)
}

/// Frequencies of the histogram's bands (cycles per degree), from the finest; the last
/// one is the first at or below 3 cpd (at most 8 bands).
fn band_frequencies(ppd: f64) -> Vec<f64> {
    let mut v = Vec::new();
    for f in 0..8 {
        let freq = 0.5 * ppd / (1u32 << f) as f64;
        v.push(freq);
        if freq <= 3.0 {
            break;
        }
    }
    v
}

/// Mirror an index into `[0, n)`.
fn mirror(i: isize, n: usize) -> usize {
    let n = n as isize;
    let mut i = i;
    if i < 0 {
        i = -i;
    }
    if i >= n {
        i = 2 * n - 2 - i;
    }
    i.clamp(0, n - 1) as usize
}

/// One level of the à-trous Gaussian pyramid: the 5-tap kernel (0.05, 0.25, 0.4, 0.25,
/// 0.05) with taps `step` pixels apart along rows then columns, edges mirrored.
fn gaussian_level(src: &[f32], dst: &mut [f32], tmp: &mut [f32], w: usize, step: usize) {
    const K: [f32; 5] = [0.05, 0.25, 0.4, 0.25, 0.05];
    tmp.par_chunks_mut(w)
        .zip(src.par_chunks(w))
        .for_each(|(o, row)| {
            for (x, v) in o.iter_mut().enumerate() {
                let mut s = 0.0;
                for (j, k) in K.iter().enumerate() {
                    let xx = mirror(x as isize + (j as isize - 2) * step as isize, w);
                    s += k * row[xx];
                }
                *v = s;
            }
        });
    let h = src.len() / w;
    dst.par_chunks_mut(w).enumerate().for_each(|(y, o)| {
        o.fill(0.0);
        for (j, k) in K.iter().enumerate() {
            let yy = mirror(y as isize + (j as isize - 2) * step as isize, h);
            for (a, b) in o.iter_mut().zip(&tmp[yy * w..(yy + 1) * w]) {
                *a += k * b;
            }
        }
    });
}

/// The conditional contrast histogram of §4: counts indexed
/// `[band][background bin][contrast bin]`, flattened.
#[derive(Debug, Clone)]
pub struct ContrastHistogram {
    /// Band frequencies, cycles per degree.
    pub bands: Vec<f64>,
    /// Counts, `(f · X_COUNT + x) · G_COUNT + g`.
    pub counts: Vec<f64>,
}

impl ContrastHistogram {
    fn at(&self, f: usize, x: usize, g: usize) -> f64 {
        self.counts[(f * X_COUNT + x) * G_COUNT + g]
    }
}

/// Bin of a log10 luminance on the curve's nodes.
fn x_bin(l: f64) -> usize {
    (((l - L_MIN) / DELTA).round().max(0.0) as usize).min(X_COUNT - 1)
}

/// Compute the conditional contrast histogram of a log10 luminance plane `log_l`
/// (§4): band `f` is the difference between Gaussian levels `f` and `f + 1`,
/// binned by the coarser level's value.
pub fn contrast_histogram(log_l: &[f32], w: usize, h: usize, ppd: f64) -> ContrastHistogram {
    let bands = band_frequencies(ppd);
    let per_band = X_COUNT * G_COUNT;
    let mut counts = vec![0.0f64; bands.len() * per_band];
    let mut high = log_l.to_vec();
    let mut low = vec![0.0f32; w * h];
    let mut tmp = vec![0.0f32; w * h];
    let centre = G_HALF;
    for (f, hist) in counts.chunks_mut(per_band).enumerate() {
        gaussian_level(&high, &mut low, &mut tmp, w, 1 << f);
        let part = high
            .par_chunks(w)
            .zip(low.par_chunks(w))
            .fold(
                || vec![0u32; per_band],
                |mut acc, (hr, lr)| {
                    for (&hv, &lv) in hr.iter().zip(lr) {
                        let g = (hv - lv) as f64;
                        let x = x_bin(lv as f64);
                        let gi = if g > THRESHOLD && g < DELTA / 2.0 {
                            centre + 1
                        } else if g < -THRESHOLD && g > -DELTA / 2.0 {
                            centre - 1
                        } else {
                            let r = ((g + G_HALF as f64 * DELTA) / DELTA).round();
                            if !(0.0..G_COUNT as f64).contains(&r) {
                                continue;
                            }
                            r as usize
                        };
                        acc[x * G_COUNT + gi] += 1;
                    }
                    acc
                },
            )
            .reduce(
                || vec![0u32; per_band],
                |mut a, b| {
                    a.iter_mut().zip(&b).for_each(|(x, y)| *x += y);
                    a
                },
            );
        for (o, c) in hist.iter_mut().zip(&part) {
            *o = *c as f64;
        }
        // A background level that holds only flat regions gets the smallest contrasts
        // of both signs, so that its node stays tied to its neighbours.
        for x in 0..X_COUNT {
            let row = &mut hist[x * G_COUNT..(x + 1) * G_COUNT];
            let flat = row[centre] > 0.0;
            if flat
                && row
                    .iter()
                    .enumerate()
                    .all(|(g, &c)| g == centre || c == 0.0)
            {
                row[centre - 1] += 1.0;
                row[centre + 1] += 1.0;
            }
        }
        std::mem::swap(&mut high, &mut low);
    }
    ContrastHistogram { bands, counts }
}

/// A quadratic program `min ½ xᵀHx + cᵀx` subject to `x ≥ 0` and `Σ x ≤ d`, solved by
/// a primal active-set method (Nocedal and Wright, Alg. 16.3) with a warm start.
///
/// Written here rather than taken from a crate: the problem has one variable per curve
/// segment (about 100) with bound constraints and a single sum constraint, and a dense
/// Cholesky factorisation per step is all it needs.
struct Qp {
    n: usize,
    /// Variables held at 0.
    at_zero: Vec<bool>,
    /// The sum constraint is in the working set.
    sum_active: bool,
    // Scratch.
    chol: Vec<f64>,
    free: Vec<usize>,
}

// Dense linear algebra on index sets reads clearer with explicit indices.
#[allow(clippy::needless_range_loop)]
impl Qp {
    fn new(n: usize) -> Qp {
        Qp {
            n,
            at_zero: vec![false; n],
            sum_active: true,
            chol: vec![0.0; n * n],
            free: Vec::with_capacity(n),
        }
    }

    /// Cholesky factor of `H` restricted to the free variables (lower, row-major in
    /// `chol`); false when not positive definite.
    fn factor(&mut self, hm: &[f64]) -> bool {
        let (n, m) = (self.n, self.free.len());
        for a in 0..m {
            for b in 0..=a {
                let mut s = hm[self.free[a] * n + self.free[b]];
                for k in 0..b {
                    s -= self.chol[a * m + k] * self.chol[b * m + k];
                }
                if a == b {
                    if !(s > 0.0) {
                        return false;
                    }
                    self.chol[a * m + a] = s.sqrt();
                } else {
                    self.chol[a * m + b] = s / self.chol[b * m + b];
                }
            }
        }
        true
    }

    /// Solve `H_FF z = r` in place with the factor.
    fn solve(&self, r: &mut [f64]) {
        let m = self.free.len();
        for a in 0..m {
            let mut s = r[a];
            for k in 0..a {
                s -= self.chol[a * m + k] * r[k];
            }
            r[a] = s / self.chol[a * m + a];
        }
        for a in (0..m).rev() {
            let mut s = r[a];
            for k in a + 1..m {
                s -= self.chol[k * m + a] * r[k];
            }
            r[a] = s / self.chol[a * m + a];
        }
    }

    /// Minimise from the feasible point `x` (updated in place).
    fn minimise(&mut self, hm: &[f64], c: &[f64], d: f64, x: &mut [f64]) {
        let n = self.n;
        let tol = 1e-12 * (1.0 + d);
        let mut g = vec![0.0; n];
        let mut a = vec![0.0; n];
        let mut b = vec![0.0; n];
        let mut p = vec![0.0; n];
        // The working set must hold only constraints active at x.
        for i in 0..n {
            self.at_zero[i] = self.at_zero[i] && x[i] <= 0.0;
        }
        let sum: f64 = x.iter().sum();
        self.sum_active = self.sum_active && sum >= d - tol;
        for _ in 0..(20 * n + 100) {
            for i in 0..n {
                g[i] = c[i] + (0..n).map(|j| hm[i * n + j] * x[j]).sum::<f64>();
            }
            self.free.clear();
            self.free.extend((0..n).filter(|&i| !self.at_zero[i]));
            if self.free.is_empty() {
                self.sum_active = false;
            }
            let m = self.free.len();
            p.fill(0.0);
            let mut mu_sum = 0.0;
            if m > 0 {
                if !self.factor(hm) {
                    return;
                }
                for (k, &i) in self.free.iter().enumerate() {
                    a[k] = -g[i];
                    b[k] = 1.0;
                }
                self.solve(&mut a[..m]);
                if self.sum_active {
                    self.solve(&mut b[..m]);
                    let sa: f64 = a[..m].iter().sum();
                    let sb: f64 = b[..m].iter().sum();
                    mu_sum = sa / sb;
                }
                for (k, &i) in self.free.iter().enumerate() {
                    p[i] = a[k] - if self.sum_active { mu_sum * b[k] } else { 0.0 };
                }
            }
            let pmax = p.iter().fold(0.0f64, |s, v| s.max(v.abs()));
            if pmax <= 1e-12 * (1.0 + d) {
                // Multipliers: bounds g_i + μ_sum, the sum constraint μ_sum.
                let mut worst = (0.0, None);
                for i in 0..n {
                    if self.at_zero[i] {
                        let mu = g[i] + mu_sum;
                        if mu < worst.0 {
                            worst = (mu, Some(i));
                        }
                    }
                }
                let mut drop_sum = false;
                if self.sum_active && mu_sum < worst.0 {
                    drop_sum = true;
                }
                let scale = g.iter().fold(1e-300f64, |s, v| s.max(v.abs()));
                if drop_sum && mu_sum < -1e-10 * scale {
                    self.sum_active = false;
                } else if let (mu, Some(i)) = worst {
                    if mu < -1e-10 * scale {
                        self.at_zero[i] = false;
                    } else {
                        return;
                    }
                } else {
                    return;
                }
                continue;
            }
            // Step to the first blocking constraint.
            let mut alpha = 1.0;
            let mut block = None;
            for i in 0..n {
                if !self.at_zero[i] && p[i] < 0.0 {
                    let t = x[i].max(0.0) / -p[i];
                    if t < alpha {
                        alpha = t;
                        block = Some(i);
                    }
                }
            }
            let mut block_sum = false;
            if !self.sum_active {
                let sp: f64 = p.iter().sum();
                if sp > 0.0 {
                    let sx: f64 = x.iter().sum();
                    let t = ((d - sx) / sp).max(0.0);
                    if t < alpha {
                        alpha = t;
                        block_sum = true;
                    }
                }
            }
            for i in 0..n {
                x[i] = (x[i] + alpha * p[i]).max(0.0);
            }
            if block_sum {
                self.sum_active = true;
            } else if let Some(i) = block {
                x[i] = 0.0;
                self.at_zero[i] = true;
            }
        }
    }
}

/// The display's luminance range `[Lmin, Lmax]` in cd/m², ambient reflection included
/// (the gamma-gain-offset model of §3).
fn display_range(opts: &Mantiuk08Options, display: &Display) -> (f64, f64, f64, f64) {
    let peak = opts.peak.unwrap_or(display.range.ld_max);
    let black = opts.black.unwrap_or(peak / display.range.ld_dyn);
    let refl = opts.reflectivity * opts.ambient / std::f64::consts::PI;
    (peak, black, black + refl, peak + refl)
}

/// The optimal tone curve (§4): display log10 luminance (cd/m²) at each of the
/// nodes `L_MIN + i·δ`, for a histogram and the display's range `[lo, hi]` cd/m²; the
/// scene's contrasts are judged at `scene_adaptation` cd/m² if given, else at their
/// background.
pub fn tone_curve(
    hist: &ContrastHistogram,
    lo: f64,
    hi: f64,
    enhancement: f64,
    scene_adaptation: Option<f64>,
) -> Vec<f64> {
    let nb = hist.bands.len();
    let d_dr = (hi / lo).log10();
    // Terms: (band, background bin, from, to, weight). `from..to` are the intervals
    // (segment i joins nodes i and i + 1) the contrast spans.
    let mut terms: Vec<(usize, usize, usize, usize, f64)> = Vec::new();
    let mut used = [false; X_COUNT - 1];
    let (mut first, mut last) = (X_COUNT, 0usize);
    for f in 0..nb {
        for x in 0..X_COUNT {
            for gi in 0..G_COUNT {
                let n = hist.at(f, x, gi);
                let j = x as isize + gi as isize - G_HALF as isize;
                if gi == G_HALF || n == 0.0 || j < 0 || j >= X_COUNT as isize {
                    continue;
                }
                let (from, to) = (x.min(j as usize), x.max(j as usize));
                terms.push((f, x, from, to, n));
                used[from..to].iter_mut().for_each(|u| *u = true);
                first = first.min(from);
                last = last.max(to);
            }
        }
    }
    let mut y = vec![hi.log10(); X_COUNT];
    if terms.is_empty() {
        return y;
    }
    let total: f64 = terms.iter().map(|t| t.4).sum();
    // Variables: each used segment, and each run of unused segments (a luminance gap
    // without contrasts) as one, anchored to its scene contrast with weight 0.1.
    let mut var_of = [usize::MAX; X_COUNT - 1];
    let mut nvar = 0;
    let mut s = first;
    while s < last {
        if used[s] {
            var_of[s] = nvar;
            s += 1;
        } else {
            let start = s;
            while s < last && !used[s] {
                var_of[s] = nvar;
                s += 1;
            }
            terms.push((nb - 1, s, start, s, 0.1 * total));
        }
        nvar += 1;
    }
    let n = nvar;
    // Scene side of each term: T(e·G, S(f, scene background)), fixed.
    let sens_scene: Vec<f64> = terms
        .iter()
        .map(|&(f, x, from, to, _)| {
            let g = (to - from) as f64 * DELTA * enhancement;
            let la = scene_adaptation.unwrap_or(10f64.powf(L_MIN + x as f64 * DELTA));
            transducer(g, csf_daly(hist.bands[f], la))
        })
        .collect();
    let weights: Vec<f64> = terms.iter().map(|t| t.4 / total).collect();
    // Variable ranges of each term (contiguous in variable space).
    let ranges: Vec<(usize, usize)> = terms
        .iter()
        .map(|&(_, _, from, to, _)| (var_of[from], var_of[to - 1] + 1))
        .collect();
    // Segments per variable, to spread a run's increment over its segments.
    let mut width = vec![0usize; n];
    for s in first..last {
        width[var_of[s]] += 1;
    }
    let mut xv = vec![d_dr / n as f64; n];
    let mut qp = Qp::new(n);
    let mut hm = vec![0.0; n * n];
    let mut c = vec![0.0; n];
    let mut prev = xv.clone();
    let curve = |xv: &[f64], y: &mut [f64]| {
        let sum: f64 = xv.iter().sum();
        let mut cy = lo.log10() + (d_dr - sum);
        for (i, yi) in y.iter_mut().enumerate() {
            *yi = cy;
            if i >= first && i < last {
                let v = var_of[i];
                cy += xv[v] / width[v] as f64;
            }
        }
    };
    for _ in 0..100 {
        curve(&xv, &mut y);
        hm.fill(0.0);
        c.fill(0.0);
        for (t, &(f, x, _, _, _)) in terms.iter().enumerate() {
            let (r0, r1) = ranges[t];
            let ax: f64 = xv[r0..r1].iter().sum();
            let s = csf_daly(hist.bands[f], 10f64.powf(y[x]));
            let k = if ax.abs() < 1e-4 {
                transducer(1e-4, s) / 1e-4
            } else {
                transducer(ax, s) / ax
            };
            let wk = weights[t] * k;
            for a in r0..r1 {
                c[a] -= wk * sens_scene[t];
                for b in r0..r1 {
                    hm[a * n + b] += wk * k;
                }
            }
        }
        // A tiny ridge keeps the factorisation defined where a variable has no weight.
        let ridge = 1e-9 * (0..n).map(|i| hm[i * n + i]).fold(1e-300, f64::max);
        for i in 0..n {
            hm[i * n + i] += ridge;
        }
        prev.copy_from_slice(&xv);
        qp.minimise(&hm, &c, d_dr, &mut xv);
        let moved = xv
            .iter()
            .zip(&prev)
            .fold(0.0f64, |m, (a, b)| m.max((a - b).abs()));
        if moved <= DELTA / 10.0 {
            break;
        }
    }
    curve(&xv, &mut y);
    y
}

/// Tone-map `img` with display adaptive tone mapping (§3–4): histogram, optimal curve,
/// the curve applied to every pixel, colour back by ratio.
pub fn mantiuk08(img: &Image, opts: &Mantiuk08Options, display: &Display) -> Result<Image> {
    if let Some(p) = opts.peak {
        check("peak", p, 1e-3, 1e7)?;
    }
    if let Some(b) = opts.black {
        check("black", b, 0.0, 1e7)?;
    }
    check("ambient", opts.ambient, 0.0, 1e6)?;
    check("reflectivity", opts.reflectivity, 0.0, 1.0)?;
    check("pixels per degree", opts.pixels_per_degree, 1.0, 1e4)?;
    check("enhancement", opts.enhancement, 0.01, 100.0)?;
    check("saturation", opts.saturation, 0.0, 10.0)?;
    if let Some(a) = opts.scene_adaptation {
        check("scene adaptation", a, 1e-6, 1e8)?;
    }
    let (peak, black, lo, hi) = display_range(opts, display);
    if !(lo > 0.0 && hi > lo && peak > black) {
        return Err(crate::error::TonemapError::Invalid(format!(
            "display from {lo} to {hi} cd/m2 (peak {peak}, black {black}): needs 0 < black + ambient < peak"
        )));
    }
    let p = Prepared::new(img)?;
    let (w, h) = (p.width, p.height);
    // Smallest positive luminance: black pixels take it (log10 of 0 is undefined).
    let min_pos = p
        .lum
        .par_iter()
        .cloned()
        .filter(|&l| l > 0.0)
        .reduce(|| f32::INFINITY, f32::min);
    if !min_pos.is_finite() {
        return p.finish(&vec![0.0; p.len()], opts.saturation, display);
    }
    let (lo_clamp, hi_clamp) = (10f32.powf(L_MIN as f32), 10f32.powf(L_MAX as f32));
    let floor = min_pos.max(lo_clamp);
    let log_l: Vec<f32> = p
        .lum
        .par_iter()
        .map(|&l| l.max(floor).min(hi_clamp).log10())
        .collect();
    let hist = contrast_histogram(&log_l, w, h, opts.pixels_per_degree);
    let y = tone_curve(&hist, lo, hi, opts.enhancement, opts.scene_adaptation);
    // Display-relative output: (L − Lmin) / (peak − black), 1 = display white.
    let nodes: Vec<f32> = y
        .iter()
        .map(|&v| ((10f64.powf(v) - lo) / (peak - black)).clamp(0.0, 1.0) as f32)
        .collect();
    let inv = (1.0 / DELTA) as f32;
    let mut ld = vec![0.0f32; p.len()];
    ld.par_chunks_mut(w)
        .zip(log_l.par_chunks(w))
        .for_each(|(o, row)| {
            for (v, &l) in o.iter_mut().zip(row) {
                let t = ((l - L_MIN as f32) * inv).clamp(0.0, (X_COUNT - 1) as f32);
                let i = (t as usize).min(X_COUNT - 2);
                let fr = t - i as f32;
                *v = nodes[i] + (nodes[i + 1] - nodes[i]) * fr;
            }
        });
    p.finish(&ld, opts.saturation, display)
}

#[cfg(test)]
mod tests {
    use super::super::test_util::*;
    use super::*;

    #[test]
    fn csf_and_transducer_by_hand() {
        // Daly's CSF peaks near 2–5 cpd and rises with luminance.
        let s = |r| csf_daly(r, 100.0);
        assert!(s(3.0) > s(0.5) && s(3.0) > s(20.0));
        assert!(csf_daly(4.0, 1000.0) > csf_daly(4.0, 1.0));
        assert_eq!(csf_daly(0.0, 10.0), 0.0);
        // At S = 100, G = 0.1: W = 10^0.1 − 1 = 0.2589254, SW = 25.89254;
        // (1 + SW³)^(1/3) − 1 = 24.89304; (3.433 + SW)^0.8 = 14.92096;
        // T = 3.291 · 24.89304 / (0.2599 · 14.92096) = 21.12529.
        let want = 3.291 * 24.89304 / (0.2599 * 14.92096);
        let t = transducer(0.1, 100.0);
        assert!((t - want).abs() < 1e-5 * want, "{t} {want}");
        assert_eq!(transducer(-0.1, 100.0), -t);
        // Monotonic in contrast.
        assert!(transducer(0.2, 100.0) > t);
    }

    #[test]
    fn qp_matches_known_solutions() {
        // min ½|x − t|², x ≥ 0, Σx ≤ 1, t = (0.8, 0.6, −0.2): the projection onto the
        // simplex face: x = (0.6, 0.4, 0).
        let hm = [1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0];
        let c = [-0.8, -0.6, 0.2];
        let mut x = [1.0 / 3.0; 3];
        Qp::new(3).minimise(&hm, &c, 1.0, &mut x);
        for (a, b) in x.iter().zip([0.6, 0.4, 0.0]) {
            assert!((a - b).abs() < 1e-9, "{x:?}");
        }
        // Sum constraint inactive: t = (0.2, 0.3, −1): x = (0.2, 0.3, 0).
        let c = [-0.2, -0.3, 1.0];
        let mut x = [1.0 / 3.0; 3];
        Qp::new(3).minimise(&hm, &c, 1.0, &mut x);
        for (a, b) in x.iter().zip([0.2, 0.3, 0.0]) {
            assert!((a - b).abs() < 1e-9, "{x:?}");
        }
    }

    #[test]
    fn qp_meets_the_optimality_conditions() {
        // Random positive definite problems (H = BᵀB + 0.01 I), checked against the
        // KKT conditions: feasible, free variables share one gradient −μ, variables at
        // zero have gradient ≥ −μ, μ ≥ 0 and μ (d − Σx) = 0.
        let mut seed = 12345u64;
        let mut rnd = || {
            seed = seed
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            ((seed >> 11) as f64 / (1u64 << 53) as f64) * 2.0 - 1.0
        };
        for (n, d) in [(5, 0.3), (30, 1.0), (30, 50.0), (60, 2.0)] {
            let b: Vec<f64> = (0..n * n).map(|_| rnd()).collect();
            let mut hm = vec![0.0; n * n];
            for i in 0..n {
                for j in 0..n {
                    hm[i * n + j] = (0..n).map(|k| b[k * n + i] * b[k * n + j]).sum::<f64>()
                        + if i == j { 0.01 } else { 0.0 };
                }
            }
            let c: Vec<f64> = (0..n).map(|_| 3.0 * rnd()).collect();
            let mut x = vec![d / n as f64; n];
            Qp::new(n).minimise(&hm, &c, d, &mut x);
            let g: Vec<f64> = (0..n)
                .map(|i| c[i] + (0..n).map(|j| hm[i * n + j] * x[j]).sum::<f64>())
                .collect();
            let sum: f64 = x.iter().sum();
            assert!(
                x.iter().all(|&v| v >= 0.0) && sum <= d + 1e-9,
                "{n} {d}: {sum}"
            );
            let free: Vec<usize> = (0..n).filter(|&i| x[i] > 1e-12).collect();
            assert!(!free.is_empty());
            let mu = -free.iter().map(|&i| g[i]).sum::<f64>() / free.len() as f64;
            let scale = g.iter().fold(1.0f64, |s, v| s.max(v.abs()));
            let tol = 1e-7 * scale;
            assert!(mu >= -tol, "{n} {d}: mu {mu}");
            assert!(mu.abs() <= tol || (d - sum).abs() <= 1e-9, "{n} {d}: slack");
            for i in 0..n {
                if x[i] > 1e-12 {
                    assert!((g[i] + mu).abs() <= tol, "{n} {d}: free {i} {}", g[i] + mu);
                } else {
                    assert!(g[i] + mu >= -tol, "{n} {d}: bound {i} {}", g[i] + mu);
                }
            }
        }
    }

    #[test]
    fn histogram_counts_band_contrasts() {
        // A step edge of 0.3 log10 units: contrasts in the first band, background
        // around the middle of the two levels.
        let (w, h) = (32, 8);
        let lum: Vec<f32> = (0..w * h)
            .map(|i| if i % w < w / 2 { 0.0 } else { 0.3 })
            .collect();
        let hist = contrast_histogram(&lum, w, h, 30.0);
        assert_eq!(hist.bands, vec![15.0, 7.5, 3.75, 1.875]);
        let band0: f64 = (0..X_COUNT)
            .flat_map(|x| (0..G_COUNT).filter(|&g| g != G_HALF).map(move |g| (x, g)))
            .map(|(x, g)| hist.at(0, x, g))
            .sum();
        assert!(band0 >= 2.0 * h as f64, "{band0}");
        // Every pixel lands in each band once.
        for f in 0..hist.bands.len() {
            let n: f64 = hist.counts[f * X_COUNT * G_COUNT..(f + 1) * X_COUNT * G_COUNT]
                .iter()
                .sum();
            assert!(n >= (w * h) as f64 && n <= (w * h) as f64 + 2.0 * X_COUNT as f64);
        }
    }

    #[test]
    fn curve_compresses_to_the_display_range() {
        let img = hdr_scene(96, 64);
        let p = Prepared::new(&img).unwrap();
        let log_l: Vec<f32> = p.lum.iter().map(|&l| l.max(1e-3).log10()).collect();
        let hist = contrast_histogram(&log_l, 96, 64, 30.0);
        let y = tone_curve(&hist, 1.0, 100.0, 1.0, None);
        // Non-decreasing, within the display's range, the brightest at the peak.
        assert!(y.windows(2).all(|v| v[1] >= v[0] - 1e-12));
        assert!(y.iter().all(|&v| (-1e-9..=2.0 + 1e-9).contains(&v)));
        assert!((y[X_COUNT - 1] - 2.0).abs() < 1e-9);
        // 7 decades into 2: the whole range used.
        assert!(y[0].abs() < 1e-6, "{}", y[0]);
    }

    #[test]
    fn small_range_keeps_contrast() {
        // A picture of 0.6 log10 units on a display of 2: no compression needed; the
        // curve's slope over the picture's range stays near 1.
        let (w, h) = (64, 64);
        let lum: Vec<f32> = (0..w * h)
            .map(|i| {
                let (x, y) = ((i % w) as f32, (i / w) as f32);
                20.0 * 10f32.powf(0.3 * ((x * 0.4).sin() + (y * 0.3).cos()) * 0.5 + 0.3)
            })
            .collect();
        let log_l: Vec<f32> = lum.iter().map(|l| l.log10()).collect();
        let hist = contrast_histogram(&log_l, w, h, 30.0);
        let y = tone_curve(&hist, 1.0, 100.0, 1.0, None);
        let (a, b) = (
            x_bin(log_l.iter().cloned().fold(9.0, f32::min) as f64),
            x_bin(log_l.iter().cloned().fold(-9.0, f32::max) as f64),
        );
        let slope = (y[b] - y[a]) / ((b - a) as f64 * DELTA);
        assert!(slope > 0.6 && slope < 1.6, "{slope}");
    }

    #[test]
    fn operator_is_monotonic_and_fills_the_display() {
        let img = hdr_scene(80, 40);
        let out = mantiuk08(&img, &Mantiuk08Options::default(), &linear_display()).unwrap();
        assert_displayable(&out);
        // Row 0 is a left-to-right ramp (away from the bright spot).
        let row: Vec<f32> = (0..80).map(|x| out.data()[3 * x + 1]).collect();
        assert!(row.windows(2).all(|v| v[1] >= v[0] - 1e-4), "{row:?}");
        let max = out.data().iter().cloned().fold(0.0, f32::max);
        assert!(max > 0.9, "{max}");
    }

    #[test]
    fn bad_input_is_defined() {
        for img in bad_inputs() {
            let out = mantiuk08(&img, &Mantiuk08Options::default(), &linear_display()).unwrap();
            assert_displayable(&out);
        }
        let o = Mantiuk08Options {
            reflectivity: 2.0,
            ..Default::default()
        };
        assert!(mantiuk08(&grey(1, 1, &[1.0]), &o, &linear_display()).is_err());
        let o = Mantiuk08Options {
            black: Some(500.0),
            ..Default::default()
        };
        assert!(mantiuk08(&grey(1, 1, &[1.0]), &o, &linear_display()).is_err());
    }
}
