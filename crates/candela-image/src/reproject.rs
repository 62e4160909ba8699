//! View interpolation by depth, as Radiance's `pinterp` does it (seed course notes "What
//! about animation?": in-between frames from rendered ones by reprojecting their pixels
//! with depth). Every pixel of every input picture is placed at its world point (its
//! centre ray times its depth), projected into the new view and drawn over the area its
//! neighbours span there, nearest first: a point farther than the `threshold` fraction
//! of the distance already drawn is hidden, one within it coincides and is averaged in
//! (or, with [`Coincide::First`], left out). Pixels whose ray met nothing (depth
//! [`NO_DEPTH`] or more: the sky) are reprojected by direction alone, behind everything
//! else. Pixels nothing lands on are holes; they are
//! left black or filled from the farther of the nearest drawn pixels left and right on
//! their row (what an opening in the foreground shows is background).

use crate::error::{ErrorKind, ImageError, Position, Result};
use crate::view::Projection;
use crate::{Channels, Image};

/// Depths at or above this mean the pixel's ray met nothing (Radiance writes `FHUGE`,
/// 1e10); such pixels are reprojected as points at infinity.
pub const NO_DEPTH: f32 = 1e9;

/// The distance recorded for a point at infinity.
const INFINITE: f64 = 1e10;

/// Largest area one input pixel may cover in the output, in output pixels per side
/// (pinterp's limit on stretching a pixel at a depth discontinuity).
const MOST_SPAN: f64 = 8.0;

/// What coincident points do (pinterp `-a` / `-q`).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Coincide {
    /// Averaged together (`-a`, the smooth result).
    Average,
    /// The first one drawn is kept (`-q`).
    First,
}

/// How holes are filled (pinterp `-f0` / `-fb`).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Fill {
    /// Left black, with no depth.
    None,
    /// From the farther of the nearest drawn pixels on the same row.
    Background,
}

/// Options of [`reproject`].
#[derive(Debug, Clone, Copy)]
pub struct Options {
    /// Relative depth difference under which two points coincide (pinterp `-t`, 0.02).
    pub threshold: f64,
    /// What coincident points do.
    pub coincide: Coincide,
    /// How holes are filled.
    pub fill: Fill,
}

impl Default for Options {
    fn default() -> Options {
        Options {
            threshold: 0.02,
            coincide: Coincide::Average,
            fill: Fill::Background,
        }
    }
}

/// One input: a picture, its depth (one value per pixel, top row first) and its view.
pub struct Source<'a> {
    /// The picture.
    pub image: &'a Image,
    /// Its depth, one value per pixel, top row first (`render -z`, `rpict -z`).
    pub depth: &'a [f32],
    /// The view it was rendered from.
    pub view: Projection,
}

/// The new view's picture, its depth and how many of its pixels were holes.
pub struct Reprojected {
    /// The new view's picture (RGB).
    pub image: Image,
    /// Its depth per pixel, top row first (1e10 where nothing landed).
    pub depth: Vec<f32>,
    /// Pixels nothing landed on, before filling.
    pub holes: usize,
    /// Per pixel, top row first: nothing landed on it (before filling).
    pub hole_mask: Vec<bool>,
}

/// Reprojects `sources` into `target` at `width × height` pixels.
pub fn reproject(
    sources: &[Source],
    target: &Projection,
    width: u32,
    height: u32,
    opts: &Options,
) -> Result<Reprojected> {
    if !target.can_locate() {
        return Err(ImageError::new(
            ErrorKind::Unsupported,
            "view interpolation needs a perspective (-vtv) or parallel (-vtl) output view",
            Position::None,
        ));
    }
    let (w, h) = (width as usize, height as usize);
    let mut sum = vec![[0f64; 3]; w * h];
    let mut count = vec![0u32; w * h];
    let mut zbuf = vec![f32::INFINITY; w * h];
    for s in sources {
        let (sw, sh) = (s.image.width() as usize, s.image.height() as usize);
        if s.depth.len() != sw * sh {
            return Err(ImageError::new(
                ErrorKind::BadDimensions,
                format!(
                    "depth has {} values for a {sw} x {sh} picture",
                    s.depth.len()
                ),
                Position::None,
            ));
        }
        let c = s.image.channels().count();
        let data = s.image.data();
        // Where the centre of source pixel (x, y) lands at depth z, in output pixels.
        let land = |x: f64, y: f64, z: f64| -> Option<([f64; 2], f64)> {
            let (o, d) = s.view.ray(x / sw as f64, 1.0 - y / sh as f64)?;
            let ([u, v], dist) = if z >= INFINITE {
                (target.locate_direction(d)?, INFINITE)
            } else {
                target.locate([o[0] + z * d[0], o[1] + z * d[1], o[2] + z * d[2]])?
            };
            Some(([u * w as f64, (1.0 - v) * h as f64], dist))
        };
        for y in 0..sh {
            for x in 0..sw {
                let z = s.depth[y * sw + x];
                if z.is_nan() || z <= 0.0 {
                    continue;
                }
                let z = if z >= NO_DEPTH { INFINITE } else { z as f64 };
                let (cx, cy) = (x as f64 + 0.5, y as f64 + 0.5);
                let Some(([fx, fy], dist)) = land(cx, cy, z) else {
                    continue;
                };
                // The pixel's footprint: where its neighbours' centres would land at
                // the same depth.
                let span = |p: Option<([f64; 2], f64)>, k: usize| {
                    p.map_or(1.0, |(q, _)| (q[k] - [fx, fy][k]).abs())
                        .clamp(1.0, MOST_SPAN)
                };
                let rx = span(land(cx + 1.0, cy, z), 0) / 2.0;
                let ry = span(land(cx, cy + 1.0, z), 1) / 2.0;
                let px = &data[(y * sw + x) * c..(y * sw + x) * c + 3.min(c)];
                let rgb = if c >= 3 {
                    [px[0] as f64, px[1] as f64, px[2] as f64]
                } else {
                    [px[0] as f64; 3]
                };
                let x0 = (fx - rx).round().max(0.0) as usize;
                let x1 = ((fx + rx).round() as isize).clamp(0, w as isize) as usize;
                let y0 = (fy - ry).round().max(0.0) as usize;
                let y1 = ((fy + ry).round() as isize).clamp(0, h as isize) as usize;
                for ty in y0..y1.max(y0) {
                    for tx in x0..x1.max(x0) {
                        let i = ty * w + tx;
                        let old = zbuf[i] as f64;
                        if count[i] == 0 || (dist < old * (1.0 - opts.threshold) && old > 0.0) {
                            sum[i] = rgb;
                            count[i] = 1;
                            zbuf[i] = dist as f32;
                        } else if dist <= old * (1.0 + opts.threshold)
                            && opts.coincide == Coincide::Average
                        {
                            for k in 0..3 {
                                sum[i][k] += rgb[k];
                            }
                            count[i] += 1;
                        }
                    }
                }
            }
        }
    }
    let hole_mask: Vec<bool> = count.iter().map(|&n| n == 0).collect();
    let holes = hole_mask.iter().filter(|&&h| h).count();
    if opts.fill == Fill::Background {
        fill_from_background(&mut sum, &mut count, &mut zbuf, w);
    }
    let mut image = Image::new(width, height, Channels::Rgb)?;
    if let Some(first) = sources.first() {
        image.colorimetry = first.image.colorimetry;
        image.header = first.image.header.clone();
    }
    image.view = Some(target.view.to_view_string());
    for (i, px) in image.data_mut().chunks_exact_mut(3).enumerate() {
        if count[i] > 0 {
            let n = count[i] as f64;
            for k in 0..3 {
                px[k] = (sum[i][k] / n) as f32;
            }
        }
    }
    let depth = zbuf
        .iter()
        .zip(&count)
        .map(|(&z, &n)| if n > 0 { z } else { INFINITE as f32 })
        .collect();
    Ok(Reprojected {
        image,
        depth,
        holes,
        hole_mask,
    })
}

/// Fills each run of holes on a row from the farther of the drawn pixels at its ends.
fn fill_from_background(sum: &mut [[f64; 3]], count: &mut [u32], zbuf: &mut [f32], w: usize) {
    for row in 0..count.len() / w.max(1) {
        let base = row * w;
        let mut x = 0;
        while x < w {
            if count[base + x] > 0 {
                x += 1;
                continue;
            }
            let start = x;
            while x < w && count[base + x] == 0 {
                x += 1;
            }
            let left = start.checked_sub(1).map(|l| base + l);
            let right = (x < w).then_some(base + x);
            let from = match (left, right) {
                (Some(l), Some(r)) => Some(if zbuf[l] >= zbuf[r] { l } else { r }),
                (a, b) => a.or(b),
            };
            if let Some(f) = from {
                let (s, n, z) = (sum[f], count[f], zbuf[f]);
                for i in base + start..base + x {
                    sum[i] = s;
                    count[i] = n;
                    zbuf[i] = z;
                }
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::view::View;

    fn flat_wall(view: &str, w: u32, h: u32) -> (Image, Vec<f32>, Projection) {
        // A wall at y = 5 facing the eye; each pixel's colour is its world x.
        let proj = View::from_words(view, None).unwrap().projection().unwrap();
        let mut img = Image::new(w, h, Channels::Rgb).unwrap();
        let mut depth = vec![0f32; (w * h) as usize];
        for y in 0..h {
            for x in 0..w {
                let (o, d) = proj
                    .ray(
                        (x as f64 + 0.5) / w as f64,
                        1.0 - (y as f64 + 0.5) / h as f64,
                    )
                    .unwrap();
                let t = (5.0 - o[1]) / d[1];
                let i = (y * w + x) as usize;
                depth[i] = t as f32;
                let px = o[0] + t * d[0];
                img.data_mut()[3 * i..3 * i + 3].copy_from_slice(&[px as f32 + 10.0; 3]);
            }
        }
        (img, depth, proj)
    }

    #[test]
    fn a_wall_seen_from_beside_lands_where_it_is() {
        let (img, depth, proj) = flat_wall("-vtv -vp 0 0 0 -vd 0 1 0 -vh 60 -vv 60", 64, 64);
        let target = View::from_words("-vtv -vp 0.3 0 0 -vd 0 1 0 -vh 40 -vv 40", None)
            .unwrap()
            .projection()
            .unwrap();
        let src = [Source {
            image: &img,
            depth: &depth,
            view: proj,
        }];
        let opts = Options {
            fill: Fill::None,
            ..Options::default()
        };
        let out = reproject(&src, &target, 32, 32, &opts).unwrap();
        assert_eq!(out.holes, 0);
        for y in 0..32 {
            for x in 0..32 {
                let (o, d) = target
                    .ray((x as f64 + 0.5) / 32.0, 1.0 - (y as f64 + 0.5) / 32.0)
                    .unwrap();
                let t = (5.0 - o[1]) / d[1];
                let want = o[0] + t * d[0] + 10.0;
                let got = out.image.data()[3 * (y * 32 + x)] as f64;
                // Within the width of one source pixel on the wall.
                assert!((got - want).abs() < 0.1, "({x}, {y}): {got} vs {want}");
                assert!((out.depth[y * 32 + x] as f64 - t).abs() < 0.05 * t);
            }
        }
    }

    #[test]
    fn nearer_points_hide_farther_ones_and_holes_are_filled_from_behind() {
        let mut sum = vec![[1.0; 3], [0.0; 3], [0.0; 3], [5.0; 3]];
        let mut count = vec![1, 0, 0, 1];
        let mut z = vec![2.0, f32::INFINITY, f32::INFINITY, 9.0];
        fill_from_background(&mut sum, &mut count, &mut z, 4);
        assert_eq!(sum[1], [5.0; 3]);
        assert_eq!(z[2], 9.0);
        let (img, depth, proj) = flat_wall("-vtv -vp 0 0 0 -vd 0 1 0 -vh 60 -vv 60", 8, 8);
        let near: Vec<f32> = depth.iter().map(|d| d * 0.5).collect();
        let mut bright = img.clone();
        bright.data_mut().iter_mut().for_each(|v| *v = 100.0);
        let src = [
            Source {
                image: &img,
                depth: &depth,
                view: proj,
            },
            Source {
                image: &bright,
                depth: &near,
                view: proj,
            },
        ];
        let out = reproject(&src, &proj, 8, 8, &Options::default()).unwrap();
        assert!(out.image.data().iter().all(|&v| v == 100.0));
    }

    #[test]
    fn mismatched_depth_and_fisheye_targets_are_errors() {
        let (img, depth, proj) = flat_wall("-vtv -vp 0 0 0 -vd 0 1 0 -vh 60 -vv 60", 8, 8);
        let src = [Source {
            image: &img,
            depth: &depth[..10],
            view: proj,
        }];
        assert!(reproject(&src, &proj, 8, 8, &Options::default()).is_err());
        let fish = View::from_words("-vth -vh 180 -vv 180", None)
            .unwrap()
            .projection()
            .unwrap();
        assert!(reproject(&[], &fish, 8, 8, &Options::default()).is_err());
    }
}
