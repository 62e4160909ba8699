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
    // The pixels of each cell: a window about its centre, less those whose scaled
    // position falls outside the cell. The tests only grow with the coordinate, so each
    // cell is a range of columns times a range of rows, found once per column and row.
    let cells = |n_out: usize, n_in: usize| -> Vec<(usize, usize)> {
        let scale = n_out as f64 / n_in as f64;
        let brad = (n_in / n_out / 2 + 1) as i64;
        (0..n_out)
            .map(|c| {
                let cent = ((c as f64 + 0.5) * n_in as f64 / n_out as f64) as i64;
                let mut range = (0usize, 0usize);
                let mut first = true;
                for i in (cent + 1 - brad)..=(cent + brad) {
                    if i < 0 || i >= n_in as i64 {
                        continue;
                    }
                    let d = if scale < 1.0 {
                        scale * i as f64 - (c as f64 + 0.5)
                    } else {
                        (i - cent) as f64
                    };
                    if d < -0.5 {
                        continue;
                    }
                    if d >= 0.5 {
                        break;
                    }
                    if first {
                        range = (i as usize, i as usize + 1);
                        first = false;
                    } else {
                        range.1 = i as usize + 1;
                    }
                }
                range
            })
            .collect()
    };
    let (columns, rows) = (cells(fw, width), cells(fh, height));
    let data: Vec<[f32; 3]> = (0..fw * fh)
        .into_par_iter()
        .map(|i| {
            let ((x0, x1), (y0, y1)) = (columns[i % fw], rows[i / fw]);
            let mut sum = cell_sum(rgb, width, (x0, x1), (y0, y1));
            let n = (x1 - x0) * (y1 - y0);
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

candela_image::cpu_dispatch! {
    /// Sum of the pixels of columns `x0..x1` and rows `y0..y1`, with four running sums a
    /// channel (pixels taken four at a time), so that the additions overlap.
    fn cell_sum(rgb: &[f32], width: usize, columns: (usize, usize), rows: (usize, usize)) -> [f32; 3] {
        let mut acc = [0f32; 12];
        for y in rows.0..rows.1 {
            let line = &rgb[(y * width + columns.0) * 3..(y * width + columns.1) * 3];
            let quads = line.chunks_exact(12);
            let rest = quads.remainder();
            for q in quads {
                for k in 0..12 {
                    acc[k] += q[k];
                }
            }
            for (k, &v) in rest.iter().enumerate() {
                acc[k] += v;
            }
        }
        std::array::from_fn(|c| (acc[c] + acc[3 + c]) + (acc[6 + c] + acc[9 + c]))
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

    /// The box filter pixel by pixel: every pixel of a window about each cell's centre
    /// tested on its scaled position.
    fn reference_box(
        rgb: &[f32],
        width: usize,
        height: usize,
        fw: usize,
        fh: usize,
    ) -> Vec<[f32; 3]> {
        let inside = |i: i64, n_in: usize, n_out: usize, c: usize| {
            let scale = n_out as f64 / n_in as f64;
            let cent = ((c as f64 + 0.5) * n_in as f64 / n_out as f64) as i64;
            let brad = (n_in / n_out / 2 + 1) as i64;
            let d = if scale < 1.0 {
                scale * i as f64 - (c as f64 + 0.5)
            } else {
                (i - cent) as f64
            };
            i >= 0
                && i < n_in as i64
                && (cent + 1 - brad..=cent + brad).contains(&i)
                && (-0.5..0.5).contains(&d)
        };
        (0..fw * fh)
            .map(|k| {
                let (c, r) = (k % fw, k / fw);
                let mut sum = [0f32; 3];
                let mut n = 0;
                for y in 0..height {
                    for x in 0..width {
                        if inside(y as i64, height, fh, r) && inside(x as i64, width, fw, c) {
                            for ch in 0..3 {
                                sum[ch] += rgb[(y * width + x) * 3 + ch];
                            }
                            n += 1;
                        }
                    }
                }
                if n > 1 {
                    let k = 1.0 / n as f32;
                    sum = sum.map(|v| v * k);
                }
                rgbe_to_float(float_to_rgbe(sum))
            })
            .collect()
    }

    #[test]
    fn cell_ranges_equal_the_pixel_tests() {
        for (w, h, fw, fh) in [
            (97, 61, 13, 7),
            (40, 30, 40, 30),
            (5, 3, 8, 6),
            (64, 32, 3, 2),
            (101, 7, 2, 2),
        ] {
            let rgb: Vec<f32> = (0..w * h * 3)
                .map(|i| ((i * 7919) % 1013) as f32 * 0.01)
                .collect();
            let got = box_downsample(&rgb, w, h, fw, fh);
            // The sums are taken in another order, so an RGBE rounding may differ by one
            // step (1/128 of the largest channel at most); a pixel too many or too few
            // moves these averages by several per cent.
            let want = reference_box(&rgb, w, h, fw, fh);
            for (g, r) in got.data.iter().zip(&want) {
                let step = r.iter().fold(0f32, |a, &v| a.max(v)) / 128.0;
                assert!(
                    g.iter().zip(r).all(|(a, b)| (a - b).abs() <= step),
                    "{w}x{h} -> {fw}x{fh}: {g:?} vs {r:?}"
                );
            }
        }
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
