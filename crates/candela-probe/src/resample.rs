//! Resampling by direction: every output pixel is the mean of an n × n stratified grid of
//! sub-pixel samples, each looked up by its direction in the source. The grid size comes
//! from the two mappings' Jacobians ([`Geometry::density`]): n is the number of source
//! pixels that the output pixel's widest extent spans (the source's greatest pixel
//! density over the output's least), between [`ResampleOptions::min_samples`] and
//! [`ResampleOptions::max_samples`] per axis. Upsampling takes the minimum (2 × 2, a
//! box filter over the bilinear reconstruction); near the latlong poles or a mirror
//! ball's rim, where the source crowds many pixels into one output pixel, the grid grows
//! so the output averages over its footprint instead of aliasing (supersampling as a
//! stand-in for an elliptical footprint filter: Heckbert 1989, "Fundamentals of texture
//! mapping and image warping", §3.5).

use std::sync::atomic::{AtomicU32, Ordering};

use candela_image::Image;
use rayon::prelude::*;

use crate::error::{ProbeError, Result};
use crate::layout::{angular_view, Geometry, Layout};
use crate::map::EnvMap;
use crate::vector::{rotate_z, Vec3};

/// Called with (rows finished, rows in all) as the output fills; from any thread.
pub type Progress<'a> = &'a (dyn Fn(u32, u32) + Sync);

/// Supersampling limits.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ResampleOptions {
    /// Fewest samples per axis of an output pixel (2: a 2 × 2 stratified grid).
    pub min_samples: u32,
    /// Most samples per axis (16: up to 256 lookups for one output pixel).
    pub max_samples: u32,
}

impl Default for ResampleOptions {
    fn default() -> ResampleOptions {
        ResampleOptions {
            min_samples: 2,
            max_samples: 16,
        }
    }
}

impl ResampleOptions {
    fn check(&self) -> Result<()> {
        if self.min_samples == 0 || self.max_samples < self.min_samples || self.max_samples > 64 {
            return Err(ProbeError::BadOption(format!(
                "supersampling {}..{} per axis: need 1 <= min <= max <= 64",
                self.min_samples, self.max_samples
            )));
        }
        Ok(())
    }
}

/// Fill a picture of geometry `dst` with `channels` values per pixel from a source
/// looked up by direction. `density(d)` is the source's greatest pixel density at `d`
/// (pixels per radian); `sample(d, out)` writes the source's values at `d` and returns
/// their weight (0 where the source has nothing). Pixels that no sample reaches, and the
/// angular map's pixels outside its circle, are black.
pub(crate) fn render<D, S>(
    dst: &Geometry,
    channels: usize,
    opts: &ResampleOptions,
    density: D,
    sample: S,
    progress: Progress<'_>,
) -> Result<Vec<f32>>
where
    D: Fn(Vec3) -> f64 + Sync,
    S: Fn(Vec3, &mut [f64; 4]) -> f64 + Sync,
{
    opts.check()?;
    let (w, h) = (dst.width() as usize, dst.height() as usize);
    let mut data = vec![0f32; w * h * channels];
    let done = AtomicU32::new(0);
    data.par_chunks_mut(w * channels)
        .enumerate()
        .for_each(|(j, row)| {
            let mut val = [0.0f64; 4];
            for (i, px) in row.chunks_exact_mut(channels).enumerate() {
                let (i32_, j32) = (i as u32, j as u32);
                if !dst.is_valid(i32_, j32) {
                    continue;
                }
                let Some(centre) = dst.pixel_to_direction(i as f64 + 0.5, j as f64 + 0.5) else {
                    continue;
                };
                let ratio = density(centre) / dst.density(centre).0.max(1e-12);
                let n = if ratio.is_finite() {
                    (ratio.ceil() as u32).clamp(opts.min_samples, opts.max_samples)
                } else {
                    opts.max_samples
                };
                let step = 1.0 / n as f64;
                let mut acc = [0.0f64; 4];
                let mut wsum = 0.0;
                for b in 0..n {
                    let v = j as f64 + (b as f64 + 0.5) * step;
                    for a in 0..n {
                        let u = i as f64 + (a as f64 + 0.5) * step;
                        let Some(d) = dst.pixel_to_direction(u, v) else {
                            continue;
                        };
                        let wgt = sample(d, &mut val);
                        if wgt > 0.0 {
                            for k in 0..channels {
                                acc[k] += wgt * val[k];
                            }
                            wsum += wgt;
                        }
                    }
                }
                if wsum > 0.0 {
                    for k in 0..channels {
                        px[k] = (acc[k] / wsum) as f32;
                    }
                }
            }
            progress(done.fetch_add(1, Ordering::Relaxed) + 1, h as u32);
        });
    Ok(data)
}

/// A new picture for geometry `dst` that keeps `like`'s colorimetry, photometric scale,
/// exposure and header; angular maps get their Radiance VIEW line.
pub(crate) fn output_image(dst: &Geometry, like: &Image, data: Vec<f32>) -> Result<Image> {
    let mut img = Image::from_data(dst.width(), dst.height(), like.channels(), data)?;
    img.colorimetry = like.colorimetry;
    img.photometric_scale = like.photometric_scale;
    img.exposure = like.exposure;
    img.header = like.header.clone();
    img.view = (dst.layout() == Layout::Angular).then(|| angular_view().to_view_string());
    Ok(img)
}

/// The output geometry for `layout`: `width` when given, otherwise the width that keeps
/// the detail of a source as fine as a latlong map `detail_width` wide
/// ([`Layout::width_for_detail`]).
pub fn output_geometry(layout: Layout, width: Option<u32>, detail_width: f64) -> Result<Geometry> {
    let w = width.unwrap_or_else(|| layout.width_for_detail(detail_width));
    Geometry::with_width(layout, w)
}

/// Resample `src` into `dst`, turned by `rotate_deg` about +z (counter-clockwise seen
/// from above: what was north moves to the west for +90°; in a latlong map everything
/// shifts left by a quarter of the width). Each output pixel averages a stratified
/// grid of bilinear lookups sized from the Jacobians (module notes).
pub fn resample(
    src: &EnvMap,
    dst: &Geometry,
    rotate_deg: f64,
    opts: &ResampleOptions,
    progress: Progress<'_>,
) -> Result<Image> {
    if !rotate_deg.is_finite() {
        return Err(ProbeError::BadOption(format!(
            "rotation {rotate_deg}: not a number of degrees"
        )));
    }
    // The output at direction d shows what the input held at R(-angle) d.
    let (sin, cos) = (-rotate_deg.to_radians()).sin_cos();
    let g = *src.geometry();
    let channels = src.image().channels().count();
    let data = render(
        dst,
        channels,
        opts,
        |d| g.density(rotate_z(d, cos, sin)).1,
        |d, out| {
            if src.sample(rotate_z(d, cos, sin), out) {
                1.0
            } else {
                0.0
            }
        },
        progress,
    )?;
    output_image(dst, src.image(), data)
}

#[cfg(test)]
mod tests {
    use super::*;
    use candela_image::Channels;

    fn blob_map() -> EnvMap {
        // A soft spot of light to the north-east, above the horizon.
        let g = Geometry::with_width(Layout::LatLong, 128).unwrap();
        let centre = crate::vector::normalize([1.0, 1.0, 0.5]).unwrap();
        let mut data = Vec::new();
        for j in 0..g.height() {
            for i in 0..g.width() {
                let d = g
                    .pixel_to_direction(i as f64 + 0.5, j as f64 + 0.5)
                    .unwrap();
                let a = crate::vector::angle_between(d, centre);
                let v = 0.1 + 5.0 * (-(a * a) / 0.05).exp();
                data.extend_from_slice(&[v as f32, (0.5 * v) as f32, 0.2]);
            }
        }
        let img = Image::from_data(g.width(), g.height(), Channels::Rgb, data).unwrap();
        EnvMap::new(img, Layout::LatLong).unwrap()
    }

    fn none(_: u32, _: u32) {}

    #[test]
    fn a_full_turn_is_the_identity() {
        let src = blob_map();
        let g = *src.geometry();
        let o = ResampleOptions::default();
        let a = resample(&src, &g, 0.0, &o, &none).unwrap();
        let b = resample(&src, &g, 360.0, &o, &none).unwrap();
        let c = resample(&src, &g, -720.0, &o, &none).unwrap();
        for ((x, y), z) in a.data().iter().zip(b.data()).zip(c.data()) {
            assert!((x - y).abs() <= 1e-5 * x.abs().max(1e-3), "{x} {y}");
            assert!((x - z).abs() <= 1e-5 * x.abs().max(1e-3), "{x} {z}");
        }
    }

    #[test]
    fn rotation_turns_counter_clockwise_seen_from_above() {
        let src = blob_map();
        let g = *src.geometry();
        let out = resample(&src, &g, 90.0, &ResampleOptions::default(), &none).unwrap();
        let rotated = EnvMap::new(out, Layout::LatLong).unwrap();
        // The spot was north-east (azimuth 45°): turned 90° counter-clockwise it is
        // north-west (azimuth 315°).
        let nw = crate::vector::normalize([-1.0, 1.0, 0.5]).unwrap();
        let ne = crate::vector::normalize([1.0, 1.0, 0.5]).unwrap();
        let mut at = [0.0; 4];
        rotated.sample(nw, &mut at);
        let mut off = [0.0; 4];
        rotated.sample(ne, &mut off);
        assert!(at[0] > 4.0 && off[0] < 0.2, "{at:?} {off:?}");
    }

    #[test]
    fn round_trips_through_every_layout_keep_a_smooth_map() {
        let src = blob_map();
        for layout in [Layout::Angular, Layout::Cube, Layout::Octahedral] {
            let o = ResampleOptions::default();
            let mid_g = output_geometry(layout, None, src.geometry().detail_width()).unwrap();
            let mid = resample(&src, &mid_g, 0.0, &o, &none).unwrap();
            let mid = EnvMap::new(mid, layout).unwrap();
            let back = resample(&mid, src.geometry(), 0.0, &o, &none).unwrap();
            let (mut se, mut peak) = (0.0f64, 0.0f64);
            for (a, b) in src.image().data().iter().zip(back.data()) {
                se += ((a - b) as f64).powi(2);
                peak = peak.max(*a as f64);
            }
            let mse = se / src.image().data().len() as f64;
            let psnr = 10.0 * (peak * peak / mse).log10();
            assert!(psnr > 40.0, "{layout:?}: {psnr} dB");
        }
    }
}
