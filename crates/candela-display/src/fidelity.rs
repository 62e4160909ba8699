//! What the two display simulations share: the target picture in absolute Rec. 709
//! cd/m², the error report of a simulated display against its target (log-luminance
//! RMS, share of pixels over one just-noticeable difference by the threshold-versus-
//! intensity function of seed App. F, clipped highlights, halo light beside bright
//! edges), square max and Gaussian filters, and atomic writers for the side files.

use std::path::Path;

use candela_image::{Channels, Colorimetry, Image};
use candela_tonemap::vision::threshold;
use rayon::prelude::*;
use serde::Serialize;

use crate::sim_error::{SimError, SimResult};

/// Rec. 709 luminance weights of linear R, G, B (ITU-R BT.709, D65 white).
pub const REC709_Y: [f64; 3] = [0.2126, 0.7152, 0.0722];

/// Contrast between a bright pixel and a dark one beside it that makes the dark one part
/// of the halo zone ("near a bright edge"): one decade.
pub const HALO_CONTRAST: f32 = 10.0;

/// Luminance floor of the log-luminance RMS, cd/m²: the smallest threshold of the App. F
/// TVI (10^-2.86, constant below 10^-3.94 cd/m²); differences below it are invisible.
pub fn log_floor() -> f64 {
    threshold(0.0)
}

/// A picture as a display has to show it: linear Rec. 709 RGB in cd/m², interleaved,
/// non-finite and negative values set to 0, with its luminance.
#[derive(Debug, Clone)]
pub struct Target {
    /// Width in pixels.
    pub width: usize,
    /// Height in pixels.
    pub height: usize,
    /// R, G, B in cd/m² per pixel, top row first.
    pub rgb: Vec<f32>,
    /// Luminance in cd/m² per pixel.
    pub y: Vec<f32>,
}

impl Target {
    /// The picture in absolute cd/m² (value × photometric scale / exposure), converted
    /// to Rec. 709 primaries with Bradford adaptation (grey pictures: R = G = B = Y).
    pub fn from_image(img: &Image) -> SimResult<Target> {
        let mut img = img.clone();
        if img.channels() != Channels::Y {
            img.convert_colorimetry(Colorimetry::srgb())?;
        }
        let k = img.cd_per_unit();
        if !(k.is_finite() && k > 0.0) {
            return Err(SimError::Picture(format!(
                "the picture's photometric scale over exposure is {k}, not a positive number"
            )));
        }
        let (width, height) = (img.width() as usize, img.height() as usize);
        let c = img.channels().count();
        let grey = img.channels() == Channels::Y;
        let mut rgb = vec![0f32; width * height * 3];
        rgb.par_chunks_mut(3)
            .zip(img.data().par_chunks(c))
            .for_each(|(o, p)| {
                for (i, v) in o.iter_mut().enumerate() {
                    let s = if grey { p[0] } else { p[i] } as f64 * k;
                    *v = if s.is_finite() && s > 0.0 {
                        s as f32
                    } else {
                        0.0
                    };
                }
            });
        let y = luminance(&rgb);
        Ok(Target {
            width,
            height,
            rgb,
            y,
        })
    }
}

/// Rec. 709 luminance of interleaved RGB.
pub fn luminance(rgb: &[f32]) -> Vec<f32> {
    rgb.par_chunks(3)
        .map(|p| {
            (REC709_Y[0] * p[0] as f64 + REC709_Y[1] * p[1] as f64 + REC709_Y[2] * p[2] as f64)
                as f32
        })
        .collect()
}

/// How well a simulated display shows its target. Shares are fractions of all pixels
/// (the halo figures: of the halo zone).
#[derive(Debug, Clone, Serialize)]
pub struct FidelityReport {
    /// Pixels compared.
    pub pixels: usize,
    /// RMS of log10(simulated / target luminance), both floored at [`log_floor`].
    pub log_rms: f64,
    /// The floor of `log_rms`, cd/m².
    pub log_floor_cd_m2: f64,
    /// Share of pixels whose simulated luminance differs from the target by more than
    /// the App. F threshold ΔL(La) at adaptation La = the target pixel's luminance.
    pub jnd_share: f64,
    /// Share of pixels whose target needs more than the front layer's full transmittance
    /// (highlights the display cannot reach there).
    pub clipped_share: f64,
    /// Share of pixels whose target needs less than the front layer's least
    /// transmittance (blacks raised by leakage).
    pub raised_black_share: f64,
    /// Radius of the halo zone, pixels: dark pixels within it of a pixel
    /// [`HALO_CONTRAST`] times brighter (square window).
    pub halo_radius_px: usize,
    /// Share of all pixels in the halo zone.
    pub halo_zone_share: f64,
    /// Light added in the halo zone: Σ max(0, simulated − target) / Σ target there.
    pub halo_energy: f64,
    /// Share of the halo zone brighter than its target by more than one threshold.
    pub halo_jnd_share: f64,
    /// Largest target luminance, cd/m².
    pub target_max_cd_m2: f64,
    /// Smallest positive target luminance, cd/m².
    pub target_min_positive_cd_m2: f64,
    /// Largest simulated luminance, cd/m².
    pub sim_max_cd_m2: f64,
}

/// Compare simulated luminance with the target luminance (both cd/m², `width` ×
/// `height`). `clipped` and `raised` are the pixel counts of the two transmittance
/// limits, counted by the caller that knows them.
pub fn report(
    target: &[f32],
    sim: &[f32],
    width: usize,
    height: usize,
    halo_radius: usize,
    clipped: usize,
    raised: usize,
) -> FidelityReport {
    let n = target.len().max(1);
    let floor = log_floor();
    #[derive(Default, Clone, Copy)]
    struct Acc {
        sq: f64,
        jnd: usize,
        zone: usize,
        excess: f64,
        zone_target: f64,
        zone_jnd: usize,
        tmax: f64,
        tmin: f64,
        smax: f64,
    }
    let local_max = max_filter(target, width, height, halo_radius);
    let acc = target
        .par_iter()
        .zip(sim.par_iter())
        .zip(local_max.par_iter())
        .fold(
            || Acc {
                tmin: f64::INFINITY,
                ..Default::default()
            },
            |mut a, ((&t, &s), &m)| {
                let (t, s) = (t as f64, s as f64);
                let d = (s.max(floor) / t.max(floor)).log10();
                a.sq += d * d;
                let dl = threshold(t);
                if (s - t).abs() > dl {
                    a.jnd += 1;
                }
                if m as f64 > HALO_CONTRAST as f64 * t.max(floor) {
                    a.zone += 1;
                    a.excess += (s - t).max(0.0);
                    a.zone_target += t.max(floor);
                    if s - t > dl {
                        a.zone_jnd += 1;
                    }
                }
                a.tmax = a.tmax.max(t);
                if t > 0.0 {
                    a.tmin = a.tmin.min(t);
                }
                a.smax = a.smax.max(s);
                a
            },
        )
        .reduce(
            || Acc {
                tmin: f64::INFINITY,
                ..Default::default()
            },
            |a, b| Acc {
                sq: a.sq + b.sq,
                jnd: a.jnd + b.jnd,
                zone: a.zone + b.zone,
                excess: a.excess + b.excess,
                zone_target: a.zone_target + b.zone_target,
                zone_jnd: a.zone_jnd + b.zone_jnd,
                tmax: a.tmax.max(b.tmax),
                tmin: a.tmin.min(b.tmin),
                smax: a.smax.max(b.smax),
            },
        );
    let nf = n as f64;
    FidelityReport {
        pixels: target.len(),
        log_rms: (acc.sq / nf).sqrt(),
        log_floor_cd_m2: floor,
        jnd_share: acc.jnd as f64 / nf,
        clipped_share: clipped as f64 / nf,
        raised_black_share: raised as f64 / nf,
        halo_radius_px: halo_radius,
        halo_zone_share: acc.zone as f64 / nf,
        halo_energy: if acc.zone_target > 0.0 {
            acc.excess / acc.zone_target
        } else {
            0.0
        },
        halo_jnd_share: if acc.zone > 0 {
            acc.zone_jnd as f64 / acc.zone as f64
        } else {
            0.0
        },
        target_max_cd_m2: acc.tmax,
        target_min_positive_cd_m2: if acc.tmin.is_finite() { acc.tmin } else { 0.0 },
        sim_max_cd_m2: acc.smax,
    }
}

/// Largest value within the square window of half-width `r` around each pixel (edges:
/// the window is cut at the picture's border). Separable, rows in parallel.
pub fn max_filter(v: &[f32], width: usize, height: usize, r: usize) -> Vec<f32> {
    if r == 0 || v.is_empty() {
        return v.to_vec();
    }
    let mut horizontal = vec![0f32; v.len()];
    horizontal
        .par_chunks_mut(width)
        .zip(v.par_chunks(width))
        .for_each(|(out, row)| {
            out.copy_from_slice(row);
            for k in 1..=r.min(width - 1) {
                // out[x] = max(out[x], row[x + k], row[x - k]) over the valid part.
                for x in 0..width - k {
                    out[x] = out[x].max(row[x + k]);
                }
                for x in k..width {
                    out[x] = out[x].max(row[x - k]);
                }
            }
        });
    let mut result = vec![0f32; v.len()];
    result
        .par_chunks_mut(width)
        .enumerate()
        .for_each(|(y, out)| {
            let y0 = y.saturating_sub(r);
            let y1 = (y + r).min(height - 1);
            out.copy_from_slice(&horizontal[y0 * width..(y0 + 1) * width]);
            for yy in y0 + 1..=y1 {
                for (o, &h) in out
                    .iter_mut()
                    .zip(&horizontal[yy * width..(yy + 1) * width])
                {
                    *o = o.max(h);
                }
            }
        });
    result
}

/// Gaussian blur of standard deviation `sigma` pixels (kernel to 3σ, normalised,
/// edges clamped). Separable, rows in parallel. `sigma` 0 returns the input.
pub fn gaussian_blur(v: &[f32], width: usize, height: usize, sigma: f64) -> Vec<f32> {
    if sigma.is_nan() || sigma <= 0.0 || v.is_empty() {
        return v.to_vec();
    }
    let radius = (3.0 * sigma).ceil() as usize;
    let mut kernel: Vec<f32> = (0..=2 * radius)
        .map(|i| {
            let d = i as f64 - radius as f64;
            (-(d * d) / (2.0 * sigma * sigma)).exp() as f32
        })
        .collect();
    let sum: f32 = kernel.iter().sum();
    kernel.iter_mut().for_each(|k| *k /= sum);
    let mut horizontal = vec![0f32; v.len()];
    horizontal
        .par_chunks_mut(width)
        .zip(v.par_chunks(width))
        .for_each(|(out, row)| {
            for (x, o) in out.iter_mut().enumerate() {
                let mut s = 0f32;
                for (i, &k) in kernel.iter().enumerate() {
                    let xx = (x + i).saturating_sub(radius).min(width - 1);
                    s += k * row[xx];
                }
                *o = s;
            }
        });
    let mut result = vec![0f32; v.len()];
    result
        .par_chunks_mut(width)
        .enumerate()
        .for_each(|(y, out)| {
            out.iter_mut().for_each(|o| *o = 0.0);
            for (i, &k) in kernel.iter().enumerate() {
                let yy = (y + i).saturating_sub(radius).min(height - 1);
                for (o, &h) in out
                    .iter_mut()
                    .zip(&horizontal[yy * width..(yy + 1) * width])
                {
                    *o += k * h;
                }
            }
        });
    result
}

/// Write bytes to `path` through a temporary file beside it and a rename.
pub fn write_atomic(path: &Path, bytes: &[u8]) -> SimResult<()> {
    candela_image::io::write_bytes(path, bytes).map_err(SimError::from)
}

/// Write a value as pretty JSON, atomically.
pub fn write_json<T: Serialize>(path: &Path, value: &T) -> SimResult<()> {
    let mut text = serde_json::to_string_pretty(value).map_err(|e| SimError::Io {
        path: path.to_path_buf(),
        source: std::io::Error::other(e),
    })?;
    text.push('\n');
    write_atomic(path, text.as_bytes())
}

/// Encode grey or RGB integer codes as a PNG of 8 or 16 bits per sample; `sbit` is the
/// number of significant bits recorded in an `sBIT` chunk (16-bit files whose codes were
/// shifted up from fewer bits), written atomically.
pub fn write_png_codes(
    path: &Path,
    width: usize,
    height: usize,
    channels: usize,
    codes: &[u16],
    bits16: bool,
    sbit: Option<u8>,
) -> SimResult<()> {
    let err = |e: png::EncodingError| SimError::Png {
        path: path.to_path_buf(),
        why: e.to_string(),
    };
    let mut bytes = Vec::new();
    {
        let mut enc = png::Encoder::new(&mut bytes, width as u32, height as u32);
        enc.set_color(if channels == 1 {
            png::ColorType::Grayscale
        } else {
            png::ColorType::Rgb
        });
        enc.set_depth(if bits16 {
            png::BitDepth::Sixteen
        } else {
            png::BitDepth::Eight
        });
        let mut w = enc.write_header().map_err(err)?;
        if let Some(s) = sbit {
            w.write_chunk(png::chunk::sBIT, &vec![s; channels])
                .map_err(err)?;
        }
        let data: Vec<u8> = if bits16 {
            codes.iter().flat_map(|c| c.to_be_bytes()).collect()
        } else {
            codes.iter().map(|&c| c.min(255) as u8).collect()
        };
        w.write_image_data(&data).map_err(err)?;
        w.finish().map_err(err)?;
    }
    write_atomic(path, &bytes)
}

/// The file `PREFIX` + `suffix` (the prefix may name a folder and a stem).
pub fn prefixed(prefix: &Path, suffix: &str) -> std::path::PathBuf {
    let mut s = prefix.as_os_str().to_os_string();
    s.push(suffix);
    s.into()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn max_filter_matches_brute_force() {
        let (w, h) = (13, 7);
        let v: Vec<f32> = (0..w * h).map(|i| ((i * 37) % 19) as f32).collect();
        for r in [0, 1, 2, 5, 20] {
            let m = max_filter(&v, w, h, r);
            for y in 0..h {
                for x in 0..w {
                    let mut want = f32::MIN;
                    for yy in y.saturating_sub(r)..=(y + r).min(h - 1) {
                        for xx in x.saturating_sub(r)..=(x + r).min(w - 1) {
                            want = want.max(v[yy * w + xx]);
                        }
                    }
                    assert_eq!(m[y * w + x], want, "r {r} at {x},{y}");
                }
            }
        }
    }

    #[test]
    fn gaussian_blur_keeps_mean_and_spreads_a_point() {
        let (w, h) = (41, 41);
        let mut v = vec![0f32; w * h];
        v[20 * w + 20] = 1.0;
        let b = gaussian_blur(&v, w, h, 3.0);
        let sum: f32 = b.iter().sum();
        assert!((sum - 1.0).abs() < 1e-4, "{sum}");
        // Second moment along x is sigma².
        let var: f64 = (0..h)
            .flat_map(|y| (0..w).map(move |x| (x, y)))
            .map(|(x, y)| b[y * w + x] as f64 * (x as f64 - 20.0).powi(2))
            .sum();
        assert!((var - 9.0).abs() < 0.3, "{var}");
        let flat = vec![2.5f32; w * h];
        assert!(gaussian_blur(&flat, w, h, 4.0)
            .iter()
            .all(|&x| (x - 2.5).abs() < 1e-5));
    }

    #[test]
    fn report_of_a_perfect_display_is_zero_and_errors_count() {
        let (w, h) = (20, 10);
        let t: Vec<f32> = (0..w * h).map(|i| 100.0 + (i % 7) as f32 * 100.0).collect();
        let r = report(&t, &t, w, h, 2, 0, 0);
        assert_eq!(r.log_rms, 0.0);
        assert_eq!(r.jnd_share, 0.0);
        assert_eq!(r.halo_energy, 0.0);
        // Ten per cent too bright everywhere: over the threshold (5.6 % at and above
        // 80 cd/m²), log error log10(1.1).
        let s: Vec<f32> = t.iter().map(|v| v * 1.1).collect();
        let r = report(&t, &s, w, h, 2, 3, 4);
        assert!((r.log_rms - 1.1f64.log10()).abs() < 1e-6, "{}", r.log_rms);
        assert_eq!(r.jnd_share, 1.0);
        assert_eq!(r.clipped_share, 3.0 / 200.0);
        assert_eq!(r.raised_black_share, 4.0 / 200.0);
        // 1 % too bright at 1000 cd/m² is under one threshold.
        let t2 = vec![1000f32; 4];
        let s2 = vec![1010f32; 4];
        assert_eq!(report(&t2, &s2, 2, 2, 1, 0, 0).jnd_share, 0.0);
    }

    #[test]
    fn halo_zone_is_the_dark_side_of_a_bright_edge() {
        let (w, h) = (30, 4);
        let t: Vec<f32> = (0..w * h)
            .map(|i| if i % w < 10 { 1000.0 } else { 1.0 })
            .collect();
        // Light spills 3 pixels into the dark side.
        let s: Vec<f32> = (0..w * h)
            .map(|i| {
                let x = i % w;
                if (10..13).contains(&x) {
                    11.0
                } else {
                    t[i]
                }
            })
            .collect();
        let r = report(&t, &s, w, h, 5, 0, 0);
        // Zone: x in 10..15 (within 5 of x = 9), 5 of 30 columns.
        assert!((r.halo_zone_share - 5.0 / 30.0).abs() < 1e-12);
        // Excess 3 × 10 over 5 × 1 per row.
        assert!((r.halo_energy - 6.0).abs() < 1e-9, "{}", r.halo_energy);
        assert!((r.halo_jnd_share - 0.6).abs() < 1e-12);
    }
}
