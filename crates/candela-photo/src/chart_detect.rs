//! Automatic location of a classic 24-patch ColorChecker in a picture, for
//! `candela calibrate chart` without `--corners`.
//!
//! 1. The picture is box-downsampled to at most [`WORK_SIZE`] pixels on its long side,
//!    normalised by its 99th percentile and gamma-encoded (1/2.2), then blurred 3 × 3.
//! 2. Patch mask: pixels whose 3 × 3 neighbourhood varies by less than a threshold set
//!    from the picture's median local variation (flat colour). Its 4-connected
//!    components of square shape (second moments near isotropic, area near that of a
//!    square with those moments) are patch candidates.
//! 3. Candidates of the most common size give the lattice directions (nearest-neighbour
//!    vectors folded modulo 90°) and pitch; a breadth-first walk links neighbours one
//!    pitch apart into integer lattice coordinates, and the largest linked group is the
//!    chart.
//! 4. Each of the 8 symmetries of the lattice (and every placement of the 6 × 4 window on
//!    it) is tried: a homography (DLT least squares) from chart coordinates to the
//!    candidates' centroids, the 24 patch colours sampled through it, the neutral row
//!    required to darken from white to black, and a 3 × 3 least-squares matrix from the
//!    sampled colours to the reference colours scored by its relative residual.
//! 5. The best hypothesis gives the corners (the homography's unit-square corners, in
//!    [`Corners`]' convention). Confidence: share of the 24 cells with a candidate times
//!    how well the colours match; too few patches, a poor colour match or a second
//!    hypothesis nearly as good is refused with [`DetectError`].

use candela_color::{illuminant, Grid, RgbSpace};
use candela_image::{Channels, Image};
use thiserror::Error;

use crate::chart::{self, Corners, COLUMNS, NEUTRALS, PATCHES, ROWS};

/// Long side of the working picture, in pixels.
pub const WORK_SIZE: u32 = 400;
/// Fewest of the 24 cells that must hold a detected patch.
pub const MIN_FOUND: usize = 14;
/// Lowest confidence accepted.
pub const MIN_CONFIDENCE: f64 = 0.5;

/// Why no chart was found.
#[derive(Debug, Error)]
pub enum DetectError {
    /// Nothing that looks like a grid of patches.
    #[error(
        "no colour chart found: {0} (give the corners with --corners xul,yul,xur,yur,xll,yll,xlr,ylr)"
    )]
    NotFound(String),
    /// A grid was found but it is not a confident ColorChecker match.
    #[error(
        "colour chart detection is unsure (confidence {confidence:.2}, {found} of 24 patches \
         found, colour residual {residual:.3}): {reason} (give the corners with --corners)"
    )]
    Unsure {
        /// The confidence reached.
        confidence: f64,
        /// Cells with a detected patch.
        found: usize,
        /// Relative residual of the colour match.
        residual: f64,
        /// What made it unsure.
        reason: String,
    },
}

/// A detected chart.
#[derive(Debug, Clone, PartialEq)]
pub struct Detection {
    /// The corners, as `--corners` takes them (Radiance coordinates, y up).
    pub corners: Corners,
    /// Confidence in 0..1.
    pub confidence: f64,
    /// Cells of the 6 × 4 grid with a detected patch.
    pub found: usize,
    /// Relative residual of the 3 × 3 colour match to the reference chart.
    pub residual: f64,
    /// Patch pitch in picture pixels.
    pub pitch: f64,
}

struct Work {
    w: usize,
    h: usize,
    lin: Vec<[f64; 3]>,
    f: f64,
}

fn downsample(img: &Image) -> Work {
    let (w0, h0) = (img.width() as usize, img.height() as usize);
    let f = (w0.max(h0) as f64 / WORK_SIZE as f64).ceil().max(1.0) as usize;
    let (w, h) = (w0.div_ceil(f), h0.div_ceil(f));
    let mut lin = vec![[0.0; 3]; w * h];
    for y in 0..h {
        for x in 0..w {
            let mut s = [0.0; 3];
            let mut n = 0.0;
            for yy in y * f..((y + 1) * f).min(h0) {
                for xx in x * f..((x + 1) * f).min(w0) {
                    let c = img.rgb(xx as u32, yy as u32);
                    for k in 0..3 {
                        let v = c[k] as f64;
                        s[k] += if v.is_finite() { v.max(0.0) } else { 0.0 };
                    }
                    n += 1.0;
                }
            }
            lin[y * w + x] = [s[0] / n, s[1] / n, s[2] / n];
        }
    }
    Work {
        w,
        h,
        lin,
        f: f as f64,
    }
}

#[derive(Debug, Clone, Copy)]
struct Blob {
    x: f64,
    y: f64,
    area: f64,
}

fn percentile(v: &mut [f64], q: f64) -> f64 {
    if v.is_empty() {
        return 0.0;
    }
    let k = ((v.len() - 1) as f64 * q) as usize;
    *v.select_nth_unstable_by(k, |a, b| a.total_cmp(b)).1
}

fn blobs(wk: &Work) -> Vec<Blob> {
    let (w, h) = (wk.w, wk.h);
    let mut mx: Vec<f64> = wk.lin.iter().map(|c| c[0].max(c[1]).max(c[2])).collect();
    let top = percentile(&mut mx, 0.99).max(1e-12);
    let enc: Vec<[f64; 3]> = wk
        .lin
        .iter()
        .map(|c| c.map(|v| (v / top).min(4.0).powf(1.0 / 2.2)))
        .collect();
    // 3 x 3 box blur.
    let mut blur = vec![[0.0; 3]; w * h];
    for y in 0..h {
        for x in 0..w {
            let mut s = [0.0; 3];
            let mut n = 0.0;
            for yy in y.saturating_sub(1)..(y + 2).min(h) {
                for xx in x.saturating_sub(1)..(x + 2).min(w) {
                    for k in 0..3 {
                        s[k] += enc[yy * w + xx][k];
                    }
                    n += 1.0;
                }
            }
            blur[y * w + x] = s.map(|v| v / n);
        }
    }
    // Local variation: the 3 x 3 range, largest channel.
    let mut g = vec![f64::INFINITY; w * h];
    for y in 1..h.saturating_sub(1) {
        for x in 1..w.saturating_sub(1) {
            let mut r: f64 = 0.0;
            for k in 0..3 {
                let (mut lo, mut hi) = (f64::INFINITY, f64::NEG_INFINITY);
                for yy in y - 1..=y + 1 {
                    for xx in x - 1..=x + 1 {
                        let v = blur[yy * w + xx][k];
                        lo = lo.min(v);
                        hi = hi.max(v);
                    }
                }
                r = r.max(hi - lo);
            }
            g[y * w + x] = r;
        }
    }
    let mut finite: Vec<f64> = g.iter().copied().filter(|v| v.is_finite()).collect();
    let thr = (3.0 * percentile(&mut finite, 0.5)).clamp(0.02, 0.08);
    let mask: Vec<bool> = g.iter().map(|&v| v < thr).collect();
    // 4-connected components.
    let mut label = vec![false; w * h];
    let mut out = Vec::new();
    let mut stack = Vec::new();
    let max_area = (w * h) as f64 / 40.0;
    for start in 0..w * h {
        if !mask[start] || label[start] {
            continue;
        }
        label[start] = true;
        stack.push(start);
        let (mut n, mut sx, mut sy, mut sxx, mut syy, mut sxy) = (0.0, 0.0, 0.0, 0.0, 0.0, 0.0);
        let mut border = false;
        while let Some(i) = stack.pop() {
            let (x, y) = (i % w, i / w);
            let (fx, fy) = (x as f64, y as f64);
            n += 1.0;
            sx += fx;
            sy += fy;
            sxx += fx * fx;
            syy += fy * fy;
            sxy += fx * fy;
            if x <= 1 || y <= 1 || x + 2 >= w || y + 2 >= h {
                border = true;
            }
            let mut push = |j: usize| {
                if mask[j] && !label[j] {
                    label[j] = true;
                    stack.push(j);
                }
            };
            if x > 0 {
                push(i - 1);
            }
            if x + 1 < w {
                push(i + 1);
            }
            if y > 0 {
                push(i - w);
            }
            if y + 1 < h {
                push(i + w);
            }
        }
        if border || !(9.0..=max_area).contains(&n) {
            continue;
        }
        let (mx, my) = (sx / n, sy / n);
        let cxx = sxx / n - mx * mx + 1.0 / 12.0;
        let cyy = syy / n - my * my + 1.0 / 12.0;
        let cxy = sxy / n - mx * my;
        let tr = cxx + cyy;
        let det = cxx * cyy - cxy * cxy;
        let disc = (tr * tr / 4.0 - det).max(0.0).sqrt();
        let (l1, l2) = (tr / 2.0 + disc, tr / 2.0 - disc);
        if l2 <= 0.0 || l1 / l2 > 2.5 {
            continue;
        }
        // A filled square of area A has both second moments A / 12.
        let fill = n / (12.0 * (l1 * l2).sqrt());
        if !(0.75..=1.2).contains(&fill) {
            continue;
        }
        out.push(Blob {
            x: mx,
            y: my,
            area: n,
        });
    }
    out
}

/// Homography from chart coordinates (s, t in 0..1) to working-picture pixels.
#[derive(Debug, Clone, Copy)]
struct Homography {
    h: [f64; 8],
    mean: [f64; 2],
    scale: f64,
}

impl Homography {
    fn fit(src: &[[f64; 2]], dst: &[[f64; 2]]) -> Option<Homography> {
        let n = src.len() as f64;
        let mean = [
            dst.iter().map(|p| p[0]).sum::<f64>() / n,
            dst.iter().map(|p| p[1]).sum::<f64>() / n,
        ];
        let scale = (dst
            .iter()
            .map(|p| (p[0] - mean[0]).powi(2) + (p[1] - mean[1]).powi(2))
            .sum::<f64>()
            / n)
            .sqrt()
            .max(1e-9);
        let mut a = [[0.0; 9]; 8];
        for (s, d) in src.iter().zip(dst) {
            let (u, v) = (s[0], s[1]);
            let x = (d[0] - mean[0]) / scale;
            let y = (d[1] - mean[1]) / scale;
            let rows = [
                [u, v, 1.0, 0.0, 0.0, 0.0, -x * u, -x * v, x],
                [0.0, 0.0, 0.0, u, v, 1.0, -y * u, -y * v, y],
            ];
            for r in rows {
                for i in 0..8 {
                    for j in 0..9 {
                        a[i][j] += r[i] * r[j];
                    }
                }
            }
        }
        // Gaussian elimination with partial pivoting.
        for c in 0..8 {
            let p = (c..8).max_by(|&i, &j| a[i][c].abs().total_cmp(&a[j][c].abs()))?;
            if a[p][c].abs() < 1e-12 {
                return None;
            }
            a.swap(c, p);
            for r in 0..8 {
                if r != c {
                    let k = a[r][c] / a[c][c];
                    for j in c..9 {
                        a[r][j] -= k * a[c][j];
                    }
                }
            }
        }
        let mut h = [0.0; 8];
        for i in 0..8 {
            h[i] = a[i][8] / a[i][i];
        }
        Some(Homography { h, mean, scale })
    }

    fn map(&self, s: f64, t: f64) -> [f64; 2] {
        let h = &self.h;
        let d = h[6] * s + h[7] * t + 1.0;
        [
            self.mean[0] + self.scale * (h[0] * s + h[1] * t + h[2]) / d,
            self.mean[1] + self.scale * (h[3] * s + h[4] * t + h[5]) / d,
        ]
    }
}

/// Relative residual of the best affine map (3 x 3 matrix and offset) taking `s` to `r`,
/// both cube-root encoded (a perceptual scale, so dark patches count and a camera's
/// tone curve matters less); relative to the references' spread.
fn colour_residual(s: &[[f64; 3]], r: &[[f64; 3]]) -> f64 {
    let top = s
        .iter()
        .flat_map(|p| p.iter().copied())
        .fold(0.0, f64::max)
        .max(1e-30);
    let enc = |v: f64| v.max(0.0).cbrt();
    let x: Vec<[f64; 4]> = s
        .iter()
        .map(|p| [enc(p[0] / top), enc(p[1] / top), enc(p[2] / top), 1.0])
        .collect();
    let y: Vec<[f64; 3]> = r.iter().map(|p| p.map(enc)).collect();
    let mut ata = [[0.0; 4]; 4];
    for p in &x {
        for i in 0..4 {
            for j in 0..4 {
                ata[i][j] += p[i] * p[j];
            }
        }
    }
    let mut err = 0.0;
    let mut tot = 0.0;
    for c in 0..3 {
        let mut a = [[0.0; 5]; 4];
        for i in 0..4 {
            a[i][..4].copy_from_slice(&ata[i]);
            a[i][4] = x.iter().zip(&y).map(|(p, q)| p[i] * q[c]).sum();
        }
        for k in 0..4 {
            let piv = (k..4)
                .max_by(|&i, &j| a[i][k].abs().total_cmp(&a[j][k].abs()))
                .unwrap_or(k);
            if a[piv][k].abs() < 1e-12 {
                return f64::INFINITY;
            }
            a.swap(k, piv);
            for i in 0..4 {
                if i != k {
                    let f = a[i][k] / a[k][k];
                    for j in k..5 {
                        a[i][j] -= f * a[k][j];
                    }
                }
            }
        }
        let m: Vec<f64> = (0..4).map(|i| a[i][4] / a[i][i]).collect();
        let mean = y.iter().map(|q| q[c]).sum::<f64>() / y.len() as f64;
        for (p, q) in x.iter().zip(&y) {
            let v: f64 = (0..4).map(|i| m[i] * p[i]).sum();
            err += (v - q[c]).powi(2);
            tot += (q[c] - mean).powi(2);
        }
    }
    (err / tot.max(1e-30)).sqrt()
}

struct Hypothesis {
    homography: Homography,
    found: usize,
    residual: f64,
    cost: f64,
}

/// Find a classic ColorChecker in `img` and return its corners.
pub fn detect(img: &Image) -> Result<Detection, DetectError> {
    if img.channels() == Channels::Y || img.width() < 24 || img.height() < 16 {
        return Err(DetectError::NotFound(
            "the picture is too small or has one channel".into(),
        ));
    }
    let wk = downsample(img);
    let all = blobs(&wk);
    if all.len() < MIN_FOUND {
        return Err(DetectError::NotFound(format!(
            "only {} square patches of flat colour",
            all.len()
        )));
    }
    // Most common size.
    let mut best = (0, 0.0);
    for b in &all {
        let c = all
            .iter()
            .filter(|o| o.area >= b.area / 1.6 && o.area <= b.area * 1.6)
            .count();
        if c > best.0 || (c == best.0 && b.area > best.1) {
            best = (c, b.area);
        }
    }
    let a0 = best.1;
    let cand: Vec<Blob> = all
        .iter()
        .copied()
        .filter(|o| o.area >= a0 / 2.2 && o.area <= a0 * 2.2)
        .collect();
    // Nearest-neighbour vectors: direction (mod 90 degrees) and pitch.
    let mut nn = Vec::new();
    for (i, b) in cand.iter().enumerate() {
        let mut bd = f64::INFINITY;
        let mut bv = [0.0, 0.0];
        for (j, o) in cand.iter().enumerate() {
            if i != j {
                let v = [o.x - b.x, o.y - b.y];
                let d = v[0].hypot(v[1]);
                if d < bd {
                    bd = d;
                    bv = v;
                }
            }
        }
        if bd < 3.0 * a0.sqrt() {
            nn.push((bd, bv));
        }
    }
    if nn.len() < MIN_FOUND {
        return Err(DetectError::NotFound(
            "no regular grid of patches of one size".into(),
        ));
    }
    let mut lens: Vec<f64> = nn.iter().map(|v| v.0).collect();
    let pitch = percentile(&mut lens, 0.5);
    let (mut cs, mut sn) = (0.0, 0.0);
    for (d, v) in &nn {
        if *d > 0.7 * pitch && *d < 1.4 * pitch {
            let a = 4.0 * v[1].atan2(v[0]);
            cs += a.cos();
            sn += a.sin();
        }
    }
    let theta = sn.atan2(cs) / 4.0;
    let e1 = [pitch * theta.cos(), pitch * theta.sin()];
    let e2 = [-e1[1], e1[0]];
    // Breadth-first lattice walk from every unvisited candidate; keep the largest group.
    let mut group_of = vec![usize::MAX; cand.len()];
    let mut coords = vec![(0i32, 0i32); cand.len()];
    let mut groups: Vec<Vec<usize>> = Vec::new();
    for seed in 0..cand.len() {
        if group_of[seed] != usize::MAX {
            continue;
        }
        let gid = groups.len();
        group_of[seed] = gid;
        coords[seed] = (0, 0);
        let mut members = vec![seed];
        let mut k = 0;
        while k < members.len() {
            let m = members[k];
            k += 1;
            let (i, j) = coords[m];
            for (di, dj, v) in [(1, 0, e1), (-1, 0, e1), (0, 1, e2), (0, -1, e2)] {
                let sgn = (di + dj) as f64;
                let q = [cand[m].x + sgn * v[0], cand[m].y + sgn * v[1]];
                let mut bo = None;
                let mut bd = 0.35 * pitch;
                for (o, c) in cand.iter().enumerate() {
                    let d = (c.x - q[0]).hypot(c.y - q[1]);
                    if d < bd {
                        bd = d;
                        bo = Some(o);
                    }
                }
                if let Some(o) = bo {
                    if group_of[o] == usize::MAX {
                        group_of[o] = gid;
                        coords[o] = (i + di, j + dj);
                        members.push(o);
                    }
                }
            }
        }
        groups.push(members);
    }
    let members = groups
        .into_iter()
        .max_by_key(|g| g.len())
        .unwrap_or_default();
    if members.len() < MIN_FOUND {
        return Err(DetectError::NotFound(format!(
            "the largest grid of patches has {} of the 24 needed",
            members.len()
        )));
    }
    let e = illuminant::cie_e(&Grid::visible_5nm());
    let refs = chart::references(&e, &RgbSpace::radiance())
        .map_err(|err| DetectError::NotFound(err.to_string()))?;
    let lum = |c: [f64; 3]| 0.2126 * c[0] + 0.7152 * c[1] + 0.0722 * c[2];
    // Every symmetry and placement of the 6 x 4 window.
    let mut hyps: Vec<Hypothesis> = Vec::new();
    for swap in [false, true] {
        for fa in [false, true] {
            for fb in [false, true] {
                let cr: Vec<(i32, i32)> = members
                    .iter()
                    .map(|&m| {
                        let (i, j) = coords[m];
                        let (a, b) = if swap { (j, i) } else { (i, j) };
                        (if fa { -a } else { a }, if fb { -b } else { b })
                    })
                    .collect();
                let cmin = cr.iter().map(|c| c.0).min().unwrap_or(0);
                let cmax = cr.iter().map(|c| c.0).max().unwrap_or(0);
                let rmin = cr.iter().map(|c| c.1).min().unwrap_or(0);
                let rmax = cr.iter().map(|c| c.1).max().unwrap_or(0);
                for oc in (-cmax)..=(COLUMNS as i32 - 1 - cmin) {
                    for or in (-rmax)..=(ROWS as i32 - 1 - rmin) {
                        let mut src = Vec::new();
                        let mut dst = Vec::new();
                        for (k, &(c, r)) in cr.iter().enumerate() {
                            let (c, r) = (c + oc, r + or);
                            if (0..COLUMNS as i32).contains(&c) && (0..ROWS as i32).contains(&r) {
                                src.push([
                                    (c as f64 + 0.5) / COLUMNS as f64,
                                    (r as f64 + 0.5) / ROWS as f64,
                                ]);
                                let b = cand[members[k]];
                                dst.push([b.x, b.y]);
                            }
                        }
                        if src.len() < MIN_FOUND {
                            continue;
                        }
                        let Some(hm) = Homography::fit(&src, &dst) else {
                            continue;
                        };
                        let fit_err = src
                            .iter()
                            .zip(&dst)
                            .map(|(s, d)| {
                                let q = hm.map(s[0], s[1]);
                                (q[0] - d[0]).hypot(q[1] - d[1])
                            })
                            .fold(0.0, f64::max);
                        if fit_err > 0.3 * pitch {
                            continue;
                        }
                        let Some(cols) = sample_patches(&wk, &hm, pitch) else {
                            continue;
                        };
                        let y: Vec<f64> = NEUTRALS.iter().map(|&i| lum(cols[i])).collect();
                        // Black to white: each step brighter (equal allowed for a clipped white).
                        let rising = y.windows(2).all(|w| w[1] >= w[0] * 1.02)
                            || y.windows(2).take(4).all(|w| w[1] >= w[0] * 1.02)
                                && y[5] >= y[4] * 0.999;
                        if !rising || y[5] < 4.0 * y[0] {
                            continue;
                        }
                        let residual = colour_residual(&cols, &refs);
                        let missing = (PATCHES - src.len()) as f64 / PATCHES as f64;
                        hyps.push(Hypothesis {
                            homography: hm,
                            found: src.len(),
                            residual,
                            cost: residual + 0.3 * missing,
                        });
                    }
                }
            }
        }
    }
    hyps.sort_by(|a, b| a.cost.total_cmp(&b.cost));
    let Some(best) = hyps.first() else {
        return Err(DetectError::NotFound(format!(
            "a grid of {} patches was found but no placement of the chart on it has a \
             neutral row that darkens from white to black",
            members.len()
        )));
    };
    let confidence =
        (best.found as f64 / PATCHES as f64) * (1.0 - (best.residual / 0.7).powi(2)).max(0.0);
    let unsure = |reason: String| DetectError::Unsure {
        confidence,
        found: best.found,
        residual: best.residual,
        reason,
    };
    if confidence < MIN_CONFIDENCE {
        return Err(unsure("the patch colours do not match the chart's".into()));
    }
    if let Some(second) = hyps.get(1) {
        if second.cost < best.cost * 1.3 {
            return Err(unsure(format!(
                "another placement matches nearly as well (cost {:.3} against {:.3})",
                second.cost, best.cost
            )));
        }
    }
    let f = wk.f;
    let full_h = img.height() as f64;
    let (wmax, hmax) = ((img.width() - 1) as f64, full_h - 1.0);
    let corner = |s: f64, t: f64| {
        let q = best.homography.map(s, t);
        let x = f * q[0] + (f - 1.0) / 2.0;
        let y = f * q[1] + (f - 1.0) / 2.0;
        [x.clamp(0.0, wmax), (hmax - y).clamp(0.0, hmax)]
    };
    Ok(Detection {
        corners: Corners {
            ul: corner(0.0, 0.0),
            ur: corner(1.0, 0.0),
            ll: corner(0.0, 1.0),
            lr: corner(1.0, 1.0),
        },
        confidence,
        found: best.found,
        residual: best.residual,
        pitch: pitch * f,
    })
}

/// Mean linear colour of a small square at each patch centre.
fn sample_patches(wk: &Work, hm: &Homography, pitch: f64) -> Option<[[f64; 3]; PATCHES]> {
    let r = (0.15 * pitch).round().max(1.0) as i64;
    let mut out = [[0.0; 3]; PATCHES];
    for p in 0..PATCHES {
        let (row, col) = (p / COLUMNS, p % COLUMNS);
        let q = hm.map(
            (col as f64 + 0.5) / COLUMNS as f64,
            (row as f64 + 0.5) / ROWS as f64,
        );
        let (cx, cy) = (q[0].round() as i64, q[1].round() as i64);
        if cx - r < 0 || cy - r < 0 || cx + r >= wk.w as i64 || cy + r >= wk.h as i64 {
            return None;
        }
        let mut s = [0.0; 3];
        let mut n = 0.0;
        for y in cy - r..=cy + r {
            for x in cx - r..=cx + r {
                let c = wk.lin[y as usize * wk.w + x as usize];
                for k in 0..3 {
                    s[k] += c[k];
                }
                n += 1.0;
            }
        }
        out[p] = s.map(|v| v / n);
    }
    Some(out)
}

#[cfg(test)]
mod tests {
    use super::*;
    use candela_color::Mat3;

    /// A chart (black body, 24 patches) drawn through the projective map of `corners`
    /// (picture coordinates, y down: ul, ur, ll, lr) on a noisy grey background.
    pub(crate) fn draw(w: u32, h: u32, quad: [[f64; 2]; 4]) -> Image {
        let refs = chart::references(
            &illuminant::cie_e(&Grid::visible_5nm()),
            &RgbSpace::radiance(),
        )
        .unwrap();
        draw_patches(w, h, quad, &refs)
    }

    fn draw_patches(w: u32, h: u32, quad: [[f64; 2]; 4], refs: &[[f64; 3]; PATCHES]) -> Image {
        let cam = Mat3([[0.8, 0.15, 0.05], [0.1, 0.8, 0.1], [0.05, 0.2, 0.75]]);
        // Picture -> chart: inverse of the square-to-quad map.
        let c = Corners {
            ul: quad[0],
            ur: quad[1],
            ll: quad[2],
            lr: quad[3],
        };
        let inv = Homography::fit(
            &[c.ul, c.ur, c.ll, c.lr],
            &[[0.0, 0.0], [1.0, 0.0], [0.0, 1.0], [1.0, 1.0]],
        )
        .unwrap();
        let mut seed = 99u64;
        let mut rnd = || {
            seed = seed
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            ((seed >> 11) as f64 / (1u64 << 53) as f64) - 0.5
        };
        let mut data = vec![0.0f32; (w * h * 3) as usize];
        for y in 0..h {
            for x in 0..w {
                let q = inv.map(x as f64, y as f64);
                let (s, t) = (q[0], q[1]);
                let mut v = [0.18; 3];
                if (-0.02..1.02).contains(&s) && (-0.03..1.03).contains(&t) {
                    v = [0.012; 3];
                    let (u, vv) = (s * 6.0, t * 4.0);
                    let (col, row) = (u.floor(), vv.floor());
                    let (fu, fv) = (u - col, vv - row);
                    if (0.0..6.0).contains(&u)
                        && (0.0..4.0).contains(&vv)
                        && (0.1..0.9).contains(&fu)
                        && (0.1..0.9).contains(&fv)
                    {
                        let m = cam.apply(refs[row as usize * 6 + col as usize]);
                        v = [
                            0.7 * m[0].max(0.0).powf(1.1),
                            0.7 * m[1].max(0.0),
                            0.7 * m[2].max(0.0).powf(0.9),
                        ];
                    }
                }
                let px = ((y * w + x) * 3) as usize;
                for k in 0..3 {
                    data[px + k] = (v[k] * (1.0 + 0.02 * rnd())) as f32;
                }
            }
        }
        Image::from_data(w, h, Channels::Rgb, data).unwrap()
    }

    fn rotated(cx: f64, cy: f64, cw: f64, deg: f64) -> [[f64; 2]; 4] {
        let ch = cw * 2.0 / 3.0;
        let (c, s) = (deg.to_radians().cos(), deg.to_radians().sin());
        let p = |dx: f64, dy: f64| [cx + c * dx - s * dy, cy + s * dx + c * dy];
        [
            p(-cw / 2.0, -ch / 2.0),
            p(cw / 2.0, -ch / 2.0),
            p(-cw / 2.0, ch / 2.0),
            p(cw / 2.0, ch / 2.0),
        ]
    }

    fn check(w: u32, h: u32, quad: [[f64; 2]; 4]) -> Detection {
        let img = draw(w, h, quad);
        let d = detect(&img).unwrap_or_else(|e| panic!("{quad:?}: {e}"));
        let size = (quad[1][0] - quad[0][0]).hypot(quad[1][1] - quad[0][1]);
        let top = (h - 1) as f64;
        let got = [d.corners.ul, d.corners.ur, d.corners.ll, d.corners.lr];
        let mut worst: f64 = 0.0;
        for (g, t) in got.iter().zip(&quad) {
            let err = (g[0] - t[0]).hypot(top - g[1] - t[1]);
            worst = worst.max(err / size);
            assert!(err < 0.02 * size, "{quad:?}: {got:?} error {err}");
        }
        eprintln!(
            "{w}x{h} chart {size:.0} px: worst corner error {:.2} % of the width, confidence {:.3}, residual {:.4}",
            100.0 * worst,
            d.confidence,
            d.residual
        );
        d
    }

    #[test]
    fn finds_upright_and_rotated_charts() {
        for (w, h, cw, deg) in [
            (400, 300, 240.0, 0.0),
            (800, 600, 300.0, 10.0),
            (1200, 900, 700.0, -20.0),
            (640, 480, 300.0, 30.0),
            (640, 480, 280.0, 180.0),
            (640, 480, 250.0, 95.0),
        ] {
            let d = check(w, h, rotated(w as f64 / 2.0, h as f64 / 2.0, cw, deg));
            assert!(d.confidence > 0.8 && d.found == 24, "{d:?}");
        }
    }

    #[test]
    fn finds_a_chart_in_perspective() {
        check(
            640,
            480,
            [
                [150.0, 110.0],
                [520.0, 140.0],
                [170.0, 330.0],
                [480.0, 380.0],
            ],
        );
    }

    #[test]
    fn refuses_a_picture_without_a_chart() {
        let mut data = vec![0.0f32; 300 * 200 * 3];
        let mut seed = 7u64;
        for (i, v) in data.iter_mut().enumerate() {
            seed = seed.wrapping_mul(6364136223846793005).wrapping_add(1);
            let x = (i / 3) % 300;
            *v = 0.2 + 0.1 * (x as f32 / 300.0) + 0.01 * ((seed >> 40) as f32 / 16777216.0);
        }
        let img = Image::from_data(300, 200, Channels::Rgb, data).unwrap();
        assert!(detect(&img).is_err());
    }

    #[test]
    fn refuses_a_grid_of_other_colours() {
        // 24 patches of arbitrary colours, with a neutral row in order: not the chart.
        let mut refs = [[0.0; 3]; PATCHES];
        let mut seed = 11u64;
        for (p, c) in refs.iter_mut().enumerate() {
            for v in c.iter_mut() {
                seed = seed
                    .wrapping_mul(6364136223846793005)
                    .wrapping_add(1442695040888963407);
                *v = 0.03 + 0.6 * (seed >> 11) as f64 / (1u64 << 53) as f64;
            }
            if p >= 18 {
                *c = [0.9 * 0.6f64.powi(p as i32 - 18); 3];
            }
        }
        let img = draw_patches(640, 480, rotated(320.0, 240.0, 300.0, 12.0), &refs);
        let e = detect(&img).unwrap_err();
        eprintln!("{e}");
        assert!(matches!(e, DetectError::Unsure { .. }), "{e}");
    }
}
