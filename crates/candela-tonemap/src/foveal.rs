//! The 1° foveal sample image of seed App. F §4.2: the picture box-filtered down to
//! pixels about one degree across (Eq. 1, `S = 2 tan(θ/2) / 0.01745` for a perspective
//! view), from which adaptation luminances, the veil and acuity are computed.

use candela_image::radiance::{float_to_rgbe, rgbe_to_float};
use candela_image::{Projection, View, ViewType};
use rayon::prelude::*;

/// Foveal diameter, radians (1°).
pub const FOVEAL_DIAMETER: f64 = std::f64::consts::PI / 180.0;

/// The view used to size the foveal image. A picture without a usable view (none, a
/// parallel view, or one under 5° wide) is taken as a 40° perspective view across its
/// longer side, as Radiance's pcond does.
pub fn effective_view(view: Option<&View>, width: u32, height: u32, pixel_aspect: f64) -> View {
    if let Some(v) = view {
        if v.kind != ViewType::Parallel && v.horiz > 5.0 && v.vert > 5.0 && v.projection().is_ok() {
            return *v;
        }
    }
    // tan(20°) = 0.3639702: a 40° field across the longer side.
    let t = 0.3639702;
    let (w, h) = (width as f64, height as f64);
    let mut v = View::default();
    if pixel_aspect * h < w {
        v.horiz = 40.0;
        v.vert = 2.0 * (t * pixel_aspect * h / w).atan().to_degrees();
    } else {
        v.vert = 40.0;
        v.horiz = 2.0 * (t * w / pixel_aspect / h).atan().to_degrees();
    }
    v
}

/// Foveal image size for a view: the image-plane width and height over 1° (Eq. 1),
/// rounded, at least 2 × 2.
pub fn foveal_size(p: &Projection) -> (usize, usize) {
    let n = |s: f64| ((s / FOVEAL_DIAMETER + 0.5) as usize).max(2);
    (n(p.h_size), n(p.v_size))
}

/// A small RGB image of foveal samples, top row first.
#[derive(Debug, Clone, PartialEq)]
pub struct FovealImage {
    /// Columns.
    pub width: usize,
    /// Rows.
    pub height: usize,
    /// Colour per sample, in the picture's units.
    pub data: Vec<[f32; 3]>,
}

impl FovealImage {
    /// Sample at column `x`, row `y`.
    pub fn at(&self, x: usize, y: usize) -> [f32; 3] {
        self.data[y * self.width + x]
    }
}

/// Box-filter an RGB picture (`width` × `height`, interleaved) to `fw` × `fh`.
///
/// Each output sample averages the input pixels whose index, scaled to the output
/// grid, falls in its cell, which is what Radiance's `pfilt -1 -b` computes; the
/// result is then rounded to RGBE precision, as pcond reads it back from pfilt.
pub fn box_downsample(
    rgb: &[f32],
    width: usize,
    height: usize,
    fw: usize,
    fh: usize,
) -> FovealImage {
    let x_c = fw as f64 / width as f64;
    let y_r = fh as f64 / height as f64;
    let xbrad = (width / fw / 2 + 1) as i64;
    let ybrad = (height / fh / 2 + 1) as i64;
    let data: Vec<[f32; 3]> = (0..fw * fh)
        .into_par_iter()
        .map(|i| {
            let (c, r) = (i % fw, i / fw);
            let xcent = ((c as f64 + 0.5) * width as f64 / fw as f64) as i64;
            let ycent = ((r as f64 + 0.5) * height as f64 / fh as f64) as i64;
            let mut sum = [0.0f32; 3];
            let mut n = 0u32;
            for y in (ycent + 1 - ybrad)..=(ycent + ybrad) {
                if y < 0 {
                    continue;
                }
                if y >= height as i64 {
                    break;
                }
                let d = if y_r < 1.0 {
                    y_r * y as f64 - (r as f64 + 0.5)
                } else {
                    (y - ycent) as f64
                };
                if d < -0.5 {
                    continue;
                }
                if d >= 0.5 {
                    break;
                }
                let row = &rgb[y as usize * width * 3..(y as usize + 1) * width * 3];
                for x in (xcent + 1 - xbrad)..=(xcent + xbrad) {
                    if x < 0 || x >= width as i64 {
                        continue;
                    }
                    let d = if x_c < 1.0 {
                        x_c * x as f64 - (c as f64 + 0.5)
                    } else {
                        (x - xcent) as f64
                    };
                    if d < -0.5 {
                        continue;
                    }
                    if d >= 0.5 {
                        break;
                    }
                    let p = &row[x as usize * 3..x as usize * 3 + 3];
                    sum[0] += p[0];
                    sum[1] += p[1];
                    sum[2] += p[2];
                    n += 1;
                }
            }
            if n > 1 {
                let k = 1.0 / n as f32;
                sum = [sum[0] * k, sum[1] * k, sum[2] * k];
            }
            rgbe_to_float(float_to_rgbe(sum))
        })
        .collect();
    FovealImage {
        width: fw,
        height: fh,
        data,
    }
}

/// Unit view direction through the centre of every foveal sample (zero outside a
/// fisheye's circle), top row first.
pub fn sample_directions(p: &Projection, fw: usize, fh: usize) -> Vec<[f64; 3]> {
    let mut out = Vec::with_capacity(fw * fh);
    for y in 0..fh {
        let v = 1.0 - (y as f64 + 0.5) / fh as f64;
        for x in 0..fw {
            let h = (x as f64 + 0.5) / fw as f64;
            out.push(p.ray(h, v).map(|(_, d)| d).unwrap_or([0.0; 3]));
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn equation_1_sizes_the_foveal_image() {
        // The paper's example: a 63° x 45° view gives 70 x 47 samples.
        let v = View {
            horiz: 63.0,
            vert: 45.0,
            ..View::default()
        };
        let (w, h) = foveal_size(&v.projection().unwrap());
        assert_eq!((w, h), (70, 47));
    }

    #[test]
    fn default_view_is_40_degrees_across_the_long_side() {
        let v = effective_view(None, 400, 200, 1.0);
        assert_eq!(v.horiz, 40.0);
        assert!((v.vert - 2.0 * (0.3639702f64 * 0.5).atan().to_degrees()).abs() < 1e-12);
        let tall = effective_view(None, 100, 300, 1.0);
        assert_eq!(tall.vert, 40.0);
        let par = View {
            kind: ViewType::Parallel,
            ..View::default()
        };
        assert!((effective_view(Some(&par), 10, 10, 1.0).horiz - 40.0).abs() < 1e-4);
    }

    #[test]
    fn box_filter_averages_exact_cells() {
        // 4 x 2 -> 2 x 1: each output averages a 2 x 2 block.
        let rgb: Vec<f32> = (0..8).flat_map(|i| [i as f32, 0.5, 1.0]).collect();
        let f = box_downsample(&rgb, 4, 2, 2, 1);
        let want_left = (0.0 + 1.0 + 4.0 + 5.0) / 4.0;
        assert!((f.at(0, 0)[0] - want_left).abs() < 0.02 * want_left);
        assert!((f.at(1, 0)[0] - 4.5).abs() < 0.02 * 4.5);
        // Non-integer ratio: every cell averages whole pixels (RGBE decoding puts 1.0
        // at the middle of its mantissa step, 1 + 1/256).
        let ones = vec![1.0f32; 7 * 5 * 3];
        let f = box_downsample(&ones, 7, 5, 3, 2);
        assert!(
            f.data.iter().all(|p| (p[0] - 1.0).abs() < 0.005),
            "{:?}",
            f.data
        );
    }
}
