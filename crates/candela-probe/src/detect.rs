//! Finding the mirror ball in a photograph: the largest circle with a strong edge all
//! round.
//!
//! 1. The picture's log-luminance, reduced to at most 400 pixels a side, and its Sobel
//!    gradient; the strongest quarter of the gradients (and at least 2 % contrast per
//!    pixel) are edge points.
//! 2. Each edge point votes for centres along its gradient line at every radius in
//!    range (the gradient Hough transform for circles: Kimme, Ballard & Sklansky 1975,
//!    "Finding circles by an array of accumulators", CACM 18(2)).
//! 3. For each of the twelve strongest centres, every ring of radius r is scored by the
//!    gradient its radially-pointing edges keep over three quarters of 64 sectors of its
//!    rim (the 25th percentile of each sector's strongest edge); the circle of that
//!    centre is the outermost ring scoring at least 0.6 of its best (the rim, not a
//!    circle in the reflection).
//! 4. Among circles scoring at least 0.6 of the best circle (and a 3 % log-luminance
//!    gradient per reduced pixel), the largest wins; it is refused when another of them,
//!    of nearly its size, stands elsewhere (two balls?).
//! 5. At full resolution the edge is located along 256 rays through the circle (largest
//!    log-luminance slope within a few pixels of it, to a quarter pixel with a parabola)
//!    and a circle fitted to those points by least squares (Kåsa 1976), dropping
//!    outliers twice. The fit must explain at least half of the rays to within
//!    max(1 px, 1 % of the radius) RMS, or the ball is refused as uncertain.

use candela_image::Image;
use rayon::prelude::*;

use crate::error::{ProbeError, Result};
use crate::mirror_ball::Ball;

/// A found ball, with how well the picture supports it.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
pub struct Detection {
    /// The circle (pixels, y from the top).
    pub ball: Ball,
    /// Share of the 256 rays whose edge point fits the circle.
    pub support: f64,
    /// RMS distance of those edge points from the circle, pixels.
    pub rms_px: f64,
}

const SECTORS: u32 = 64;
/// Least log-luminance gradient (per reduced pixel, Sobel / 8) a rim must keep over
/// three quarters of its circumference.
const MIN_STRENGTH: f64 = 0.03;
const RAYS: usize = 256;

struct Small {
    w: usize,
    h: usize,
    k: usize,
    log: Vec<f64>,
}

fn luminance_floor(y: &[f64]) -> f64 {
    let mut pos: Vec<f64> = y.iter().copied().filter(|v| *v > 0.0).collect();
    if pos.is_empty() {
        return 1e-30;
    }
    let mid = pos.len() / 2;
    let (_, m, _) = pos.select_nth_unstable_by(mid, f64::total_cmp);
    (*m * 1e-3).max(1e-30)
}

fn reduce(y: &[f64], w: usize, h: usize, floor: f64) -> Small {
    let k = w.max(h).div_ceil(400).max(1);
    let (sw, sh) = (w / k, h / k);
    let mut log = vec![0.0; sw * sh];
    for j in 0..sh {
        for i in 0..sw {
            let mut s = 0.0;
            for b in 0..k {
                let row = &y[(j * k + b) * w + i * k..(j * k + b) * w + i * k + k];
                s += row.iter().sum::<f64>();
            }
            log[j * sw + i] = (s / (k * k) as f64).max(floor).ln();
        }
    }
    Small {
        w: sw,
        h: sh,
        k,
        log,
    }
}

struct Edge {
    x: f64,
    y: f64,
    gx: f64,
    gy: f64,
    mag: f64,
}

fn edges(s: &Small) -> Vec<Edge> {
    let (w, h) = (s.w, s.h);
    let l = |i: usize, j: usize| s.log[j * w + i];
    let mut grads = Vec::with_capacity(w * h);
    for j in 1..h - 1 {
        for i in 1..w - 1 {
            let gx = (l(i + 1, j - 1) + 2.0 * l(i + 1, j) + l(i + 1, j + 1)
                - l(i - 1, j - 1)
                - 2.0 * l(i - 1, j)
                - l(i - 1, j + 1))
                / 8.0;
            let gy = (l(i - 1, j + 1) + 2.0 * l(i, j + 1) + l(i + 1, j + 1)
                - l(i - 1, j - 1)
                - 2.0 * l(i, j - 1)
                - l(i + 1, j - 1))
                / 8.0;
            grads.push((i, j, gx, gy, gx.hypot(gy)));
        }
    }
    let mut mags: Vec<f64> = grads.iter().map(|g| g.4).collect();
    if mags.is_empty() {
        return Vec::new();
    }
    let q = mags.len() * 3 / 4;
    let (_, p75, _) = mags.select_nth_unstable_by(q, f64::total_cmp);
    let mut t = p75.max(0.02);
    // Keep at most 40 000 edge points (raise the threshold if needed).
    if grads.iter().filter(|g| g.4 >= t).count() > 40_000 {
        let q = mags.len() - 40_000;
        let (_, v, _) = mags.select_nth_unstable_by(q, f64::total_cmp);
        t = t.max(*v);
    }
    grads
        .into_iter()
        .filter(|g| g.4 >= t && g.4 > 0.0)
        .map(|(i, j, gx, gy, m)| Edge {
            x: i as f64,
            y: j as f64,
            gx: gx / m,
            gy: gy / m,
            mag: m,
        })
        .collect()
}

#[derive(Debug, Clone, Copy)]
struct Candidate {
    cx: f64,
    cy: f64,
    r: f64,
    /// Gradient (log-luminance per small pixel) the ring holds over 3/4 of its rim.
    strength: f64,
}

fn candidates(s: &Small, edges: &[Edge], rmin: usize, rmax: usize) -> Vec<Candidate> {
    let (w, h) = (s.w, s.h);
    let mut acc = vec![0u32; w * h];
    for e in edges {
        for r in rmin..=rmax {
            for sign in [-1.0, 1.0] {
                let cx = (e.x + sign * r as f64 * e.gx).round();
                let cy = (e.y + sign * r as f64 * e.gy).round();
                if cx >= 0.0 && cy >= 0.0 && (cx as usize) < w && (cy as usize) < h {
                    acc[cy as usize * w + cx as usize] += 1;
                }
            }
        }
    }
    // 3 × 3 box smoothing, then local maxima.
    let mut sm = vec![0u32; w * h];
    for j in 1..h - 1 {
        for i in 1..w - 1 {
            let mut v = 0;
            for b in j - 1..=j + 1 {
                for a in i - 1..=i + 1 {
                    v += acc[b * w + a];
                }
            }
            sm[j * w + i] = v;
        }
    }
    let top = sm.iter().copied().max().unwrap_or(0);
    if top == 0 {
        return Vec::new();
    }
    let mut peaks: Vec<(u32, usize, usize)> = Vec::new();
    for j in 2..h - 2 {
        for i in 2..w - 2 {
            let v = sm[j * w + i];
            if v * 5 < top {
                continue;
            }
            let mut is_max = true;
            'n: for b in j - 2..=j + 2 {
                for a in i - 2..=i + 2 {
                    if sm[b * w + a] > v || (sm[b * w + a] == v && (b * w + a) < j * w + i) {
                        is_max = false;
                        break 'n;
                    }
                }
            }
            if is_max {
                peaks.push((v, i, j));
            }
        }
    }
    peaks.sort_by_key(|p| std::cmp::Reverse(p.0));
    let sep = (rmin as f64 * 0.5).max(3.0);
    let mut kept: Vec<(usize, usize)> = Vec::new();
    for &(_, i, j) in &peaks {
        if kept.len() >= 12 {
            break;
        }
        if kept
            .iter()
            .all(|&(a, b)| ((a as f64 - i as f64).hypot(b as f64 - j as f64)) >= sep)
        {
            kept.push((i, j));
        }
    }
    let mut strength = vec![[0f32; SECTORS as usize]; rmax + 3];
    let mut ring = [0f32; SECTORS as usize];
    kept.iter()
        .filter_map(|&(i, j)| {
            strength.iter_mut().for_each(|s| s.fill(0.0));
            let (cx, cy) = (i as f64, j as f64);
            for e in edges {
                let (dx, dy) = (e.x - cx, e.y - cy);
                let dist = dx.hypot(dy);
                if dist < rmin as f64 - 1.0 || dist > rmax as f64 + 1.0 {
                    continue;
                }
                if (e.gx * dx + e.gy * dy).abs() < 0.9 * dist {
                    continue;
                }
                let bin = dist.round() as usize;
                let a = dy.atan2(dx) + std::f64::consts::PI;
                let sector = ((a / (2.0 * std::f64::consts::PI) * SECTORS as f64) as usize)
                    .min(SECTORS as usize - 1);
                let cell = &mut strength[bin][sector];
                *cell = cell.max(e.mag as f32);
            }
            // The strength a ring keeps over three quarters of its rim.
            let mut q = vec![0f32; rmax + 2];
            for r in rmin.max(1)..=rmax {
                for (k, o) in ring.iter_mut().enumerate() {
                    *o = strength[r - 1][k]
                        .max(strength[r][k])
                        .max(strength[r + 1][k]);
                }
                ring.sort_by(f32::total_cmp);
                q[r] = ring[SECTORS as usize / 4];
            }
            let top = q.iter().copied().fold(0f32, f32::max);
            if top <= 0.0 {
                return None;
            }
            // The outermost ring nearly as strong as the strongest: the ball's rim,
            // not a circle in its reflection.
            let r = (rmin.max(1)..=rmax).rev().find(|&r| q[r] >= 0.6 * top)?;
            Some(Candidate {
                cx,
                cy,
                r: r as f64,
                strength: q[r] as f64,
            })
        })
        .collect()
}

/// Bilinear log-luminance of the full picture at (x, y) (pixel centres at half-integers).
fn log_at(y: &[f64], w: usize, h: usize, floor: f64, px: f64, py: f64) -> f64 {
    let (x, yy) = (px - 0.5, py - 0.5);
    let (i0, j0) = (x.floor(), yy.floor());
    let (fx, fy) = (x - i0, yy - j0);
    let at = |i: f64, j: f64| {
        let i = (i as i64).clamp(0, w as i64 - 1) as usize;
        let j = (j as i64).clamp(0, h as i64 - 1) as usize;
        y[j * w + i]
    };
    let v = (1.0 - fx) * (1.0 - fy) * at(i0, j0)
        + fx * (1.0 - fy) * at(i0 + 1.0, j0)
        + (1.0 - fx) * fy * at(i0, j0 + 1.0)
        + fx * fy * at(i0 + 1.0, j0 + 1.0);
    v.max(floor).ln()
}

/// The circle through three points, or `None` when they are (nearly) collinear.
fn circle_through(a: (f64, f64), b: (f64, f64), c: (f64, f64)) -> Option<(f64, f64, f64)> {
    let (bx, by) = (b.0 - a.0, b.1 - a.1);
    let (cx, cy) = (c.0 - a.0, c.1 - a.1);
    let d = 2.0 * (bx * cy - by * cx);
    if d.abs() < 1e-9 {
        return None;
    }
    let (b2, c2) = (bx * bx + by * by, cx * cx + cy * cy);
    let ux = (cy * b2 - by * c2) / d;
    let uy = (bx * c2 - cx * b2) / d;
    Some((a.0 + ux, a.1 + uy, ux.hypot(uy)))
}

/// Least-squares circle through points (Kåsa): x² + y² + D x + E y + F = 0.
fn fit_circle(pts: &[(f64, f64)]) -> Option<(f64, f64, f64)> {
    if pts.len() < 3 {
        return None;
    }
    let n = pts.len() as f64;
    let (mx, my) = pts
        .iter()
        .fold((0.0, 0.0), |a, p| (a.0 + p.0 / n, a.1 + p.1 / n));
    let mut m = [[0.0f64; 4]; 3];
    for &(x, y) in pts {
        let (x, y) = (x - mx, y - my);
        let row = [x, y, 1.0];
        let rhs = -(x * x + y * y);
        for a in 0..3 {
            for b in 0..3 {
                m[a][b] += row[a] * row[b];
            }
            m[a][3] += row[a] * rhs;
        }
    }
    // Gaussian elimination with partial pivoting.
    for c in 0..3 {
        let p = (c..3).max_by(|&a, &b| m[a][c].abs().total_cmp(&m[b][c].abs()))?;
        m.swap(c, p);
        if m[c][c].abs() < 1e-12 {
            return None;
        }
        for r in 0..3 {
            if r != c {
                let f = m[r][c] / m[c][c];
                let pivot = m[c];
                for (v, p) in m[r].iter_mut().zip(pivot).skip(c) {
                    *v -= f * p;
                }
            }
        }
    }
    let (d, e, f) = (m[0][3] / m[0][0], m[1][3] / m[1][1], m[2][3] / m[2][2]);
    let (cx, cy) = (-d / 2.0, -e / 2.0);
    let r2 = cx * cx + cy * cy - f;
    (r2 > 0.0 && r2.is_finite()).then(|| (cx + mx, cy + my, r2.sqrt()))
}

/// Most edge candidates kept along one ray.
const PER_RAY: usize = 12;

/// Robust circle through `pts`: a least-squares fit, then twice refitted without the
/// points farther from it than 2.5 robust standard deviations (at least 0.75 px).
fn robust_fit(pts: &[(f64, f64)]) -> Option<(f64, f64, f64)> {
    let mut fit = fit_circle(pts)?;
    for _ in 0..2 {
        let res: Vec<f64> = pts
            .iter()
            .map(|p| ((p.0 - fit.0).hypot(p.1 - fit.1) - fit.2).abs())
            .collect();
        let mut sorted = res.clone();
        sorted.sort_by(f64::total_cmp);
        let mad = sorted[sorted.len() / 2] * 1.4826;
        let lim = (2.5 * mad).max(0.75);
        let kept: Vec<(f64, f64)> = pts
            .iter()
            .zip(&res)
            .filter(|(_, e)| **e <= lim)
            .map(|(p, _)| *p)
            .collect();
        fit = fit_circle(&kept)?;
    }
    Some(fit)
}

fn refine(y: &[f64], w: usize, h: usize, floor: f64, c: Candidate, k: usize) -> Option<Detection> {
    let kf = k as f64;
    let (cx, cy, r) = ((c.cx + 0.5) * kf, (c.cy + 0.5) * kf, c.r * kf);
    let reach = 4.0 * kf + 6.0;
    let step = 0.25;
    let steps = ((2.0 * reach) / step) as usize + 1;
    // Per ray, the strongest local maxima of the radial log-luminance slope (at least
    // 0.1 of the ray's largest), to a quarter pixel with a parabola, strongest first.
    let mut rays: Vec<[Option<(f64, f64)>; PER_RAY]> = Vec::with_capacity(RAYS);
    let mut profile = Vec::with_capacity(steps);
    let mut peaks: Vec<(f64, f64)> = Vec::with_capacity(steps);
    for ray in 0..RAYS {
        let a = ray as f64 / RAYS as f64 * 2.0 * std::f64::consts::PI;
        let (ca, sa) = (a.cos(), a.sin());
        profile.clear();
        for s in 0..steps {
            let rho = (r - reach + s as f64 * step).max(0.0);
            profile.push(log_at(y, w, h, floor, cx + rho * ca, cy + rho * sa));
        }
        let slope = |s: usize| (profile[s + 1] - profile[s - 1]).abs();
        let top = (1..steps - 1).map(slope).fold(0.0, f64::max);
        let mut found = [None; PER_RAY];
        if top > 0.0 {
            peaks.clear();
            for at in 2..steps - 2 {
                let v = slope(at);
                if v >= 0.1 * top && v >= slope(at - 1) && v > slope(at + 1) {
                    let (a0, a2) = (slope(at - 1), slope(at + 1));
                    let den = a0 - 2.0 * v + a2;
                    let off = if den.abs() > 1e-12 {
                        (0.5 * (a0 - a2) / den).clamp(-1.0, 1.0)
                    } else {
                        0.0
                    };
                    let rho = r - reach + (at as f64 + off) * step;
                    peaks.push((v, rho));
                }
            }
            peaks.sort_by(|a, b| b.0.total_cmp(&a.0));
            for (o, (_, rho)) in found.iter_mut().zip(&peaks) {
                *o = Some((cx + rho * ca, cy + rho * sa));
            }
        }
        rays.push(found);
    }
    // RANSAC (Fischler & Bolles 1981): circles through edges on three rays spread
    // round the rim, scored by how many rays hold an edge within a pixel of them; the
    // rim is the one circle consistent all round, whatever edges lie inside or outside.
    let tol = 1.0f64.max(0.002 * r);
    let count = |fit: (f64, f64, f64)| -> usize {
        rays.iter()
            .filter(|cands| {
                cands
                    .iter()
                    .flatten()
                    .any(|p| ((p.0 - fit.0).hypot(p.1 - fit.1) - fit.2).abs() <= tol)
            })
            .count()
    };
    let mut seed = 0x9e37_79b9_7f4a_7c15u64;
    let mut next = |n: usize| {
        seed = seed
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        ((seed >> 33) as usize) % n
    };
    let mut hypotheses: Vec<((f64, f64, f64), usize)> = Vec::with_capacity(3000);
    for _ in 0..3000 {
        let r0 = next(RAYS);
        let r1 = (r0 + RAYS / 3 + next(RAYS / 6) - RAYS / 12) % RAYS;
        let r2 = (r0 + 2 * RAYS / 3 + next(RAYS / 6) - RAYS / 12) % RAYS;
        let mut pick = |ray: usize| {
            let n = rays[ray].iter().flatten().count();
            (n > 0).then(|| rays[ray][next(n)]).flatten()
        };
        let (Some(a), Some(b), Some(c3)) = (pick(r0), pick(r1), pick(r2)) else {
            continue;
        };
        let Some(fit) = circle_through(a, b, c3) else {
            continue;
        };
        if (fit.2 - r).abs() > reach || (fit.0 - cx).hypot(fit.1 - cy) > reach {
            continue;
        }
        hypotheses.push((fit, count(fit)));
    }
    // The ball's reflection near the rim images whatever lies behind it as thin rings
    // that can be as consistent as the rim: of the circles nearly as well supported as
    // the best, the outermost is the rim.
    let top = hypotheses.iter().map(|h| h.1).max()?;
    let mut fit = hypotheses
        .iter()
        .filter(|h| h.1 * 4 >= top * 3)
        .max_by(|a, b| a.0 .2.total_cmp(&b.0 .2))?
        .0;
    let nearest = |fit: (f64, f64, f64)| -> Vec<(f64, f64, f64)> {
        rays.iter()
            .filter_map(|cands| {
                cands
                    .iter()
                    .flatten()
                    .map(|p| (p.0, p.1, ((p.0 - fit.0).hypot(p.1 - fit.1) - fit.2).abs()))
                    .min_by(|a, b| a.2.total_cmp(&b.2))
            })
            .collect()
    };
    for _ in 0..2 {
        let pts: Vec<(f64, f64)> = nearest(fit)
            .iter()
            .filter(|p| p.2 <= 2.0 * tol)
            .map(|p| (p.0, p.1))
            .collect();
        fit = robust_fit(&pts)?;
    }
    let close: Vec<f64> = nearest(fit)
        .iter()
        .map(|p| p.2)
        .filter(|e| *e <= tol)
        .collect();
    let rms = (close.iter().map(|e| e * e).sum::<f64>() / close.len().max(1) as f64).sqrt();
    Some(Detection {
        ball: Ball {
            x: fit.0,
            y: fit.1,
            radius: fit.2,
        },
        support: close.len() as f64 / RAYS as f64,
        rms_px: rms,
    })
}

/// Find the mirror ball: the largest circle whose edge is strong all round (module
/// notes). Refuses with [`ProbeError::BallNotFound`], saying why, when no circle is
/// convincing, when two circles of about the same size compete, or when the fitted edge
/// is ragged.
pub fn find_ball(image: &Image) -> Result<Detection> {
    let (w, h) = (image.width() as usize, image.height() as usize);
    if w < 24 || h < 24 {
        return Err(ProbeError::BallNotFound(format!(
            "a {w} x {h} picture is too small to search"
        )));
    }
    let y = image.luminance_values()?;
    let floor = luminance_floor(&y);
    let small = reduce(&y, w, h, floor);
    if small.w < 16 || small.h < 16 {
        return Err(ProbeError::BallNotFound(format!(
            "a {w} x {h} picture is too narrow to search"
        )));
    }
    let e = edges(&small);
    if e.is_empty() {
        return Err(ProbeError::BallNotFound(
            "the picture has no edges (it is flat)".into(),
        ));
    }
    let side = small.w.min(small.h);
    let rmin = (side / 25).max(4);
    let rmax = side / 2;
    let cands = candidates(&small, &e, rmin, rmax);
    let k = small.k as f64;
    let Some(best_any) = cands
        .iter()
        .copied()
        .max_by(|a, b| a.strength.total_cmp(&b.strength))
    else {
        return Err(ProbeError::BallNotFound(
            "no circle gathers votes from the edges".into(),
        ));
    };
    if best_any.strength < MIN_STRENGTH {
        return Err(ProbeError::BallNotFound(format!(
            "no circle has a clear edge all round (the best, centre {:.0}, {:.0} radius {:.0}, changes by {:.1} % per pixel over 3/4 of its rim; {:.0} % needed)",
            (best_any.cx + 0.5) * k,
            (best_any.cy + 0.5) * k,
            best_any.r * k,
            100.0 * best_any.strength,
            100.0 * MIN_STRENGTH
        )));
    }
    let confident: Vec<Candidate> = cands
        .iter()
        .copied()
        .filter(|c| c.strength >= 0.6 * best_any.strength)
        .collect();
    let best = confident
        .iter()
        .copied()
        .max_by(|a, b| a.r.total_cmp(&b.r).then(a.strength.total_cmp(&b.strength)))
        .unwrap_or(best_any);
    if let Some(rival) = confident
        .iter()
        .find(|c| c.r >= 0.85 * best.r && (c.cx - best.cx).hypot(c.cy - best.cy) > 0.5 * best.r)
    {
        return Err(ProbeError::BallNotFound(format!(
            "two circles of about the same size: centre {:.0}, {:.0} radius {:.0} and centre {:.0}, {:.0} radius {:.0}",
            (best.cx + 0.5) * k,
            (best.cy + 0.5) * k,
            best.r * k,
            (rival.cx + 0.5) * k,
            (rival.cy + 0.5) * k,
            rival.r * k
        )));
    }
    // Refine the largest circles of the shortlist at full resolution (the coarse
    // centre can sit a few pixels off where the background is busy) and keep the best
    // supported fit, the larger one when two are about as good.
    let mut shortlist = confident.clone();
    shortlist.sort_by(|a, b| b.r.total_cmp(&a.r));
    shortlist.retain(|c| c.r >= 0.8 * best.r);
    shortlist.truncate(6);
    let refined: Vec<Detection> = shortlist
        .par_iter()
        .filter_map(|c| refine(&y, w, h, floor, *c, small.k))
        .collect();
    let mut found: Option<Detection> = None;
    for d in refined {
        let better = match &found {
            None => true,
            Some(f) => {
                d.support > f.support + 0.05
                    || (d.support > f.support - 0.05 && d.ball.radius > f.ball.radius + 1.0)
            }
        };
        if better {
            found = Some(d);
        }
    }
    let found = found.ok_or_else(|| {
        ProbeError::BallNotFound(format!(
            "the circle near centre {:.0}, {:.0} radius {:.0} has no clear edge at full resolution",
            (best.cx + 0.5) * k,
            (best.cy + 0.5) * k,
            best.r * k
        ))
    })?;
    let b = found.ball;
    if found.support < 0.6 || found.rms_px > (0.002 * b.radius).max(0.75) {
        return Err(ProbeError::BallNotFound(format!(
            "the edge of the circle near centre {:.1}, {:.1} radius {:.1} is ragged ({:.0} % of the rays fit, {:.2} px RMS)",
            b.x,
            b.y,
            b.radius,
            100.0 * found.support,
            found.rms_px
        )));
    }
    if b.check_inside(w as u32, h as u32).is_err() {
        return Err(ProbeError::BallNotFound(format!(
            "the circle found (centre {:.1}, {:.1} radius {:.1}) reaches outside the picture",
            b.x, b.y, b.radius
        )));
    }
    Ok(found)
}

#[cfg(test)]
mod tests {
    use super::*;
    use candela_image::Channels;

    fn noise(seed: &mut u64) -> f64 {
        *seed = seed
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        (*seed >> 11) as f64 / (1u64 << 53) as f64
    }

    /// A textured ball on a textured background, anti-aliased at its edge.
    fn picture(w: u32, h: u32, cx: f64, cy: f64, r: f64, second: Option<(f64, f64, f64)>) -> Image {
        let mut seed = 7;
        let mut data = Vec::with_capacity((w * h) as usize);
        for j in 0..h {
            for i in 0..w {
                let bg = 0.3 * (1.0 + 0.3 * ((i as f64) * 0.05).sin() + 0.1 * noise(&mut seed));
                let mut cover = 0.0;
                for (bx, by, br) in std::iter::once((cx, cy, r)).chain(second) {
                    let mut c = 0.0;
                    for a in 0..4 {
                        for b in 0..4 {
                            let x = i as f64 + (a as f64 + 0.5) / 4.0;
                            let y = j as f64 + (b as f64 + 0.5) / 4.0;
                            if (x - bx).hypot(y - by) <= br {
                                c += 1.0 / 16.0;
                            }
                        }
                    }
                    cover += c;
                }
                let inside = 2.0 * (1.0 + 0.5 * ((i as f64 * 0.3).sin() * (j as f64 * 0.2).cos()));
                data.push((bg * (1.0 - cover) + inside * cover) as f32);
            }
        }
        Image::from_data(w, h, Channels::Y, data).unwrap()
    }

    #[test]
    fn finds_a_ball_to_a_fraction_of_a_pixel() {
        let img = picture(640, 480, 301.3, 247.8, 171.6, None);
        let d = find_ball(&img).unwrap();
        assert!((d.ball.x - 301.3).abs() < 0.5, "{d:?}");
        assert!((d.ball.y - 247.8).abs() < 0.5, "{d:?}");
        assert!((d.ball.radius - 171.6).abs() < 0.5, "{d:?}");
    }

    #[test]
    fn refuses_when_unsure() {
        let flat = Image::from_data(100, 100, Channels::Y, vec![1.0; 10000]).unwrap();
        assert!(matches!(find_ball(&flat), Err(ProbeError::BallNotFound(_))));
        let mut seed = 3;
        let data: Vec<f32> = (0..200 * 200)
            .map(|_| noise(&mut seed) as f32 + 0.1)
            .collect();
        let speckle = Image::from_data(200, 200, Channels::Y, data).unwrap();
        assert!(matches!(
            find_ball(&speckle),
            Err(ProbeError::BallNotFound(_))
        ));
        let two = picture(640, 320, 160.0, 160.0, 120.0, Some((480.0, 160.0, 118.0)));
        let e = find_ball(&two).unwrap_err().to_string();
        assert!(e.contains("two circles"), "{e}");
        assert!(find_ball(&Image::new(10, 10, Channels::Rgb).unwrap()).is_err());
    }
}
