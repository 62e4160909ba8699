//! Rendering a picture: pixels sampled in passes over the whole image (so a stopped
//! render is a complete picture with fewer samples), rows in parallel with rayon,
//! optional adaptive sampling to a noise target, a per-pixel variance estimate, and a
//! progress callback.

use crate::denoise::{denoise, DenoiseOptions};
use crate::error::{RenderError, Result};
use crate::integrator::{
    radiance_and_features, radiance_cached, CachedIndirect, Features, Settings,
};
use crate::math::{Ray, V3};
use crate::sampler::{pixel_seed, Sampler};
use crate::scene::Scene;
use candela_image::view::{Projection, View};
use candela_image::{Channels, Colorimetry, Image};
use rayon::prelude::*;
use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};

/// Most pixels a render may have (refused before anything is allocated).
pub const MAX_PIXELS: u64 = 1 << 28;

/// What to render.
#[derive(Debug, Clone)]
pub struct RenderOptions {
    pub width: u32,
    pub height: u32,
    pub view: View,
    /// Samples per pixel (the most, with a noise target).
    pub spp: u32,
    /// Relative standard error of a pixel's luminance to stop at (adaptive sampling);
    /// `None` renders `spp` everywhere.
    pub noise: Option<f32>,
    pub seed: u32,
    /// Index in each pixel's sample sequence of the first sample taken: a render that
    /// continues another takes the samples after it (a spectral render's rounds do, so
    /// that every band traces the paths an RGB render of the same seed traces).
    pub first_sample: u32,
    pub settings: Settings,
    /// Filter the noise with the edge-avoiding à-trous wavelet filter
    /// ([`crate::denoise`]); the unfiltered picture is kept in [`Rendered::raw`].
    pub denoise: bool,
    /// Irradiance picture (rpict `-i`): each pixel holds the irradiance (W/m²) on the
    /// first surface its ray meets, facing the camera; black where the ray meets none.
    pub irradiance: bool,
    /// Wall-clock budget in seconds: no pass is started that would end after it
    /// (`spp` stays the most).
    pub time_limit: Option<f64>,
    /// Most bytes the render may hold ([`memory_estimate`]); `None`: the memory the
    /// system reports available (`MemAvailable`), where it reports it.
    pub max_memory: Option<u64>,
}

/// Bytes a render of `width × height` pixels holds at its peak: the per-pixel
/// accumulators (sum, luminance moments, count, denoiser guides, adaptive mask), the
/// means and variances, the output picture, and with `denoise` the filter's working
/// copies (demodulated colour, variance and its smoothed copy, albedo, the next level)
/// and the raw picture kept beside the filtered one. `extra_per_pixel` adds a caller's
/// own buffers (a spectral render's XYZ sums).
pub fn memory_estimate(width: u32, height: u32, denoise: bool, extra_per_pixel: u64) -> u64 {
    use std::mem::size_of;
    let accumulators = size_of::<[f64; 3]>()
        + 2 * size_of::<f64>()
        + size_of::<u32>()
        + size_of::<Features>()
        + size_of::<bool>();
    let results = size_of::<V3>() + size_of::<f32>() + 3 * size_of::<f32>();
    let filter = if denoise {
        4 * size_of::<V3>()
            + 3 * size_of::<f32>()
            + size_of::<Features>()
            + size_of::<bool>()
            + 3 * size_of::<f32>()
    } else {
        0
    };
    let per_pixel = (accumulators + results + filter) as u64 + extra_per_pixel;
    (width as u64) * (height as u64) * per_pixel
}

/// Memory the system reports available to a new allocation (Linux `MemAvailable`), in
/// bytes; `None` where it is not reported.
pub fn available_memory() -> Option<u64> {
    let text = std::fs::read_to_string("/proc/meminfo").ok()?;
    let line = text.lines().find(|l| l.starts_with("MemAvailable:"))?;
    let kib: u64 = line.split_whitespace().nth(1)?.parse().ok()?;
    kib.checked_mul(1024)
}

/// Refuses a render whose [`memory_estimate`] exceeds `limit` (or the available memory
/// when `limit` is `None`), naming both.
pub fn check_memory(
    width: u32,
    height: u32,
    denoise: bool,
    extra_per_pixel: u64,
    limit: Option<u64>,
) -> Result<()> {
    let need = memory_estimate(width, height, denoise, extra_per_pixel);
    let (limit, what) = match limit {
        Some(l) => (l, "--max-memory"),
        None => match available_memory() {
            Some(l) => (l, "the memory available"),
            None => return Ok(()),
        },
    };
    if need > limit {
        let gib = |b: u64| b as f64 / (1u64 << 30) as f64;
        return Err(RenderError::Options(format!(
            "resolution {width} x {height} needs about {:.2} GiB, more than {what} ({:.2} GiB); \
             render fewer pixels (-x, -y) or raise --max-memory",
            gib(need),
            gib(limit)
        )));
    }
    Ok(())
}

/// Progress of a render.
#[derive(Debug, Clone, Copy)]
pub struct Progress {
    /// Samples taken so far, and the most there can be.
    pub samples: u64,
    pub total: u64,
    /// Rays traced so far (camera, scattered and shadow rays are counted as paths of
    /// samples; this is the sample count times an average path length estimate).
    pub pass: u32,
}

/// A finished (or stopped) render.
#[derive(Debug, Clone)]
pub struct Rendered {
    /// Output picture: linear sRGB primaries, D65 white, W/sr/m^2 with 179 lm/W.
    pub image: Image,
    /// Per-pixel variance of the mean luminance estimate (Radiance units²).
    pub variance: Vec<f32>,
    /// Samples per pixel taken.
    pub samples: Vec<u32>,
    /// The unfiltered picture when the output was denoised.
    pub raw: Option<Image>,
    /// Was it stopped before the end?
    pub stopped: bool,
    pub total_samples: u64,
}

/// Irradiance on the first surface along a camera ray, on its side facing the camera
/// (thin panes are looked through, as rpict -i does with glass).
fn irradiance_at_hit(
    scene: &Scene,
    ray: &Ray,
    smp: &mut Sampler,
    s: &Settings,
    cache: Option<&CachedIndirect>,
) -> V3 {
    let mut r = *ray;
    for _ in 0..16 {
        let Some(h) = scene.intersect(&r, f32::INFINITY) else {
            return V3::ZERO;
        };
        if scene.materials[h.material as usize].is_pane() {
            r = Ray::new(crate::math::offset_origin(h.p, h.ng, r.d), r.d);
            continue;
        }
        let n = if h.front { h.ns } else { -h.ns };
        let p = crate::math::offset_origin(h.p, h.ng, -r.d);
        return match cache {
            Some(c) => crate::integrator::irradiance_cached(scene, p, n, smp, c, s),
            None => crate::integrator::irradiance(scene, p, n, smp, s),
        };
    }
    V3::ZERO
}

/// Radiance's `normaspect` with square pixels: shrinks one of `x`, `y` so the
/// picture has the view's aspect.
pub fn fit_resolution(view_aspect: f64, x: u32, y: u32) -> (u32, u32) {
    let (xf, yf) = (x as f64, y as f64);
    if view_aspect * xf > yf {
        (((yf / view_aspect) + 0.5).max(1.0) as u32, y)
    } else {
        (x, ((xf * view_aspect) + 0.5).max(1.0) as u32)
    }
}

/// One image row's accumulators, handed to a worker.
type RowSlices<'a> = (
    usize,
    &'a mut [[f64; 3]],
    &'a mut [f64],
    &'a mut [f64],
    &'a mut [u32],
    &'a [bool],
    &'a mut [Features],
);

struct Accum {
    sum: Vec<[f64; 3]>,
    lum: Vec<f64>,
    lum2: Vec<f64>,
    n: Vec<u32>,
    features: Vec<Features>,
}

/// Renders `scene`; `progress` is called after each pass, `stop` ends early.
pub fn render(
    scene: &Scene,
    opts: &RenderOptions,
    stop: &AtomicBool,
    progress: &(dyn Fn(Progress) + Sync),
) -> Result<Rendered> {
    render_pixels(scene, opts, None, stop, progress)
}

/// As [`render`], for only the pixels where `pixels` holds (row-major, top row first;
/// `None`: all); the others stay black with no samples. View interpolation renders its
/// holes this way.
pub fn render_pixels(
    scene: &Scene,
    opts: &RenderOptions,
    pixels: Option<&[bool]>,
    stop: &AtomicBool,
    progress: &(dyn Fn(Progress) + Sync),
) -> Result<Rendered> {
    render_impl(scene, opts, pixels, None, stop, progress)
}

/// As [`render`], with diffuse indirect light at the first diffuse vertex of each path
/// interpolated from an irradiance cache ([`crate::ambient`]); its records should have
/// been placed for this view first ([`crate::ambient::placement::view_sites`]), or
/// every lookup computes its own.
pub fn render_cached(
    scene: &Scene,
    opts: &RenderOptions,
    cache: &CachedIndirect,
    stop: &AtomicBool,
    progress: &(dyn Fn(Progress) + Sync),
) -> Result<Rendered> {
    if scene.medium.is_some() {
        return Err(RenderError::Options(
            "the irradiance cache does not handle participating media; leave out --medium or the ambient options".into(),
        ));
    }
    render_impl(scene, opts, None, Some(cache), stop, progress)
}

fn render_impl(
    scene: &Scene,
    opts: &RenderOptions,
    pixels: Option<&[bool]>,
    cache: Option<&CachedIndirect>,
    stop: &AtomicBool,
    progress: &(dyn Fn(Progress) + Sync),
) -> Result<Rendered> {
    let (w, h) = (opts.width, opts.height);
    if w == 0 || h == 0 || (w as u64) * (h as u64) > MAX_PIXELS {
        return Err(RenderError::Options(format!(
            "resolution {w} x {h}: need at least 1 x 1 and at most {MAX_PIXELS} pixels"
        )));
    }
    if opts.spp == 0 {
        return Err(RenderError::Options("--spp must be at least 1".into()));
    }
    check_memory(w, h, opts.denoise, 0, opts.max_memory)?;
    let proj: Projection = opts.view.projection()?;
    let colour = scene
        .colour
        .as_ref()
        .ok_or_else(|| RenderError::Options("scene has no colour setup".into()))?;
    let n = (w * h) as usize;
    let mut acc = Accum {
        sum: vec![[0.0; 3]; n],
        lum: vec![0.0; n],
        lum2: vec![0.0; n],
        n: vec![0; n],
        features: vec![Features::default(); n],
    };
    let mut active: Vec<bool> = match pixels {
        Some(p) if p.len() == n => p.to_vec(),
        Some(p) => {
            return Err(RenderError::Options(format!(
                "a pixel mask of {} values for {w} x {h} pixels",
                p.len()
            )))
        }
        None => vec![true; n],
    };
    let total = opts.spp as u64 * active.iter().filter(|&&a| a).count() as u64;
    let done = AtomicU64::new(0);
    let mut taken = 0u32;
    let mut pass = 0u32;
    let mut stopped = false;
    let t0 = std::time::Instant::now();
    while taken < opts.spp {
        if stop.load(Ordering::Relaxed) {
            stopped = true;
            break;
        }
        // Passes of 1, 1, 2, 4, 8, ... samples (at most 16), so that early pictures
        // come fast and later passes amortise the noise test.
        let mut batch = if pass < 2 {
            1
        } else {
            (1u32 << (pass - 1)).min(16)
        }
        .min(opts.spp - taken);
        if let (Some(limit), true) = (opts.time_limit, taken > 0) {
            let elapsed = t0.elapsed().as_secs_f64();
            let per_sample = elapsed / taken as f64;
            // Shrink the last pass to what fits; stop when not even one sample does.
            let fits = ((limit - elapsed) / per_sample).floor();
            if fits < 1.0 {
                break;
            }
            batch = batch.min(fits as u32);
        }
        let rows: Vec<RowSlices> = acc
            .sum
            .chunks_mut(w as usize)
            .zip(acc.lum.chunks_mut(w as usize))
            .zip(acc.lum2.chunks_mut(w as usize))
            .zip(acc.n.chunks_mut(w as usize))
            .zip(active.chunks(w as usize))
            .zip(acc.features.chunks_mut(w as usize))
            .enumerate()
            .map(|(y, (((((s, l), l2), c), a), f))| (y, s, l, l2, c, a, f))
            .collect();
        rows.into_par_iter()
            .for_each(|(y, sum, lum, lum2, cnt, act, feat)| {
                if stop.load(Ordering::Relaxed) {
                    return;
                }
                let mut local = 0u64;
                for x in 0..w as usize {
                    if !act[x] {
                        continue;
                    }
                    let seed = pixel_seed(x as u32, y as u32, opts.seed);
                    for _ in 0..batch {
                        let mut smp = Sampler::new(seed, opts.first_sample.wrapping_add(cnt[x]));
                        let (jx, jy) = smp.next2();
                        let px = (x as f64 + jx as f64) / w as f64;
                        let py = 1.0 - (y as f64 + jy as f64) / h as f64;
                        let c = match proj.ray(px, py) {
                            Some((o, d)) => {
                                let ray = Ray::new(V3::from_f64(o), V3::from_f64(d).normalized());
                                let (c, f) = match (opts.irradiance, cache) {
                                    (true, _) => (
                                        irradiance_at_hit(
                                            scene,
                                            &ray,
                                            &mut smp,
                                            &opts.settings,
                                            cache,
                                        ),
                                        Features::default(),
                                    ),
                                    (false, None) => radiance_and_features(
                                        scene,
                                        ray,
                                        &mut smp,
                                        &opts.settings,
                                        opts.denoise,
                                    ),
                                    (false, Some(c)) => radiance_cached(
                                        scene,
                                        ray,
                                        &mut smp,
                                        &opts.settings,
                                        opts.denoise,
                                        c,
                                    ),
                                };
                                if opts.denoise {
                                    let a = &mut feat[x];
                                    a.albedo += f.albedo;
                                    a.normal += f.normal;
                                    a.depth += f.depth;
                                }
                                if c.is_finite() {
                                    c
                                } else {
                                    V3::ZERO
                                }
                            }
                            None => V3::ZERO,
                        };
                        sum[x][0] += c.x as f64;
                        sum[x][1] += c.y as f64;
                        sum[x][2] += c.z as f64;
                        let yl = colour.luminance([c.x, c.y, c.z]) as f64;
                        lum[x] += yl;
                        lum2[x] += yl * yl;
                        cnt[x] += 1;
                        local += 1;
                    }
                }
                done.fetch_add(local, Ordering::Relaxed);
            });
        taken += batch;
        pass += 1;
        if let Some(target) = opts.noise {
            // A pixel is done when the standard error of its mean luminance is below
            // `target` of the mean (after at least 8 samples).
            let mut left = 0usize;
            for (i, act) in active.iter_mut().enumerate() {
                if !*act {
                    continue;
                }
                let k = acc.n[i] as f64;
                if k >= 8.0 {
                    let mean = acc.lum[i] / k;
                    let var = (acc.lum2[i] / k - mean * mean).max(0.0) / (k - 1.0);
                    if var.sqrt() <= target as f64 * mean.abs().max(1e-9) {
                        *act = false;
                        continue;
                    }
                }
                left += 1;
            }
            if left == 0 {
                break;
            }
        }
        progress(Progress {
            samples: done.load(Ordering::Relaxed),
            total,
            pass,
        });
    }
    if stop.load(Ordering::Relaxed) {
        stopped = true;
    }
    let mut means = vec![V3::ZERO; n];
    let mut variance = vec![0f32; n];
    for i in 0..n {
        let k = acc.n[i].max(1) as f64;
        means[i] = V3::from_f64(acc.sum[i].map(|v| v / k));
        let mean = acc.lum[i] / k;
        variance[i] = if k > 1.0 {
            ((acc.lum2[i] / k - mean * mean).max(0.0) / (k - 1.0)) as f32
        } else {
            0.0
        };
    }
    let picture = |values: &[V3]| -> Result<Image> {
        let mut img = Image::new(w, h, Channels::Rgb)?;
        img.colorimetry = Colorimetry::srgb();
        img.view = Some(opts.view.to_view_string());
        for (px, c) in img.data_mut().chunks_exact_mut(3).zip(values) {
            px.copy_from_slice(&colour.to_output([c.x, c.y, c.z]));
        }
        Ok(img)
    };
    let raw = picture(&means)?;
    let (img, raw) = if opts.denoise {
        let feats: Vec<Features> = acc
            .features
            .iter()
            .zip(&acc.n)
            .map(|(f, &k)| {
                let k = k.max(1) as f32;
                Features {
                    albedo: f.albedo / k,
                    normal: f.normal.normalized(),
                    depth: f.depth / k,
                }
            })
            .collect();
        // The filter's luminance weights want the variance of the rendered value in
        // rendering-space units; pixel variance is of output luminance, which is the
        // same quantity up to the output matrix's luminance row (close to 1).
        let filtered = denoise(
            w as usize,
            h as usize,
            &means,
            &variance,
            &feats,
            &DenoiseOptions::default(),
        );
        (picture(&filtered)?, Some(raw))
    } else {
        (raw, None)
    };
    Ok(Rendered {
        image: img,
        raw,
        variance,
        samples: acc.n,
        stopped,
        total_samples: done.load(Ordering::Relaxed),
    })
}
