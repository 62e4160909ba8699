//! Full spectral rendering: 81 wavelengths every 5 nm from 380 to 780 nm (the MGF grid
//! and its midpoints), three per run of the renderer in band mode
//! ([`crate::colour::ColourSetup::with_bands`]), integrated with the CIE 1931
//! colour-matching functions into XYZ ([`crate::colour::cmf_at`]) and written in linear
//! sRGB (the reference the prefiltered RGB modes of seed App. C are judged against).
//!
//! The samples are taken in rounds (1/8, 1/8, 1/4 and 1/2 of them), each round over
//! every band, so that a render stopped early still holds every wavelength: each band's
//! value is the mean of the samples it got, per pixel, and the picture is complete, only
//! noisier. A stop before the first round has reached every band leaves no picture.
//! Every band takes the samples of each pixel's sequence that an RGB render of the same
//! seed takes, so where the paths do not depend on colour (the component choice and
//! Russian roulette use the scalar MGF weights) they are the same paths, and the
//! difference from an RGB render is the colour error alone, not noise.

use std::sync::atomic::{AtomicBool, Ordering};

use candela_image::{Channels, Colorimetry, Image};

use crate::colour::{band_triples, cmf_at};
use crate::error::{RenderError, Result};
use crate::render::{check_memory, RenderOptions, Rendered};
use crate::scene::Scene;

/// A spectral picture and what it took.
#[derive(Debug, Clone)]
pub struct SpectralRendered {
    /// Linear sRGB (D65) radiance, W/sr/m² at 179 lm/W.
    pub image: Image,
    /// Samples taken over all bands and rounds.
    pub total_samples: u64,
    /// Rounds completed over every band (the last one may be partial when stopped).
    pub rounds: usize,
    /// Stopped before the planned samples were taken.
    pub stopped: bool,
}

/// Sample counts per pixel of each round for `spp` in all (at least one round; the
/// counts add up to `spp`).
pub fn rounds_of(spp: u32) -> Vec<u32> {
    let spp = spp.max(1);
    let mut rounds = Vec::new();
    let mut left = spp;
    for share in [8, 8, 4] {
        let k = (spp / share).min(left);
        if k > 0 {
            rounds.push(k);
            left -= k;
        }
    }
    if left > 0 {
        rounds.push(left);
    }
    rounds
}

/// Bytes per pixel a spectral render adds to one band's render: each band's running
/// sum and sample count, and the XYZ total.
pub fn extra_bytes_per_pixel() -> u64 {
    let bands = band_triples().len() as u64;
    bands * (3 * 4 + 4) + 3 * 8
}

/// Renders `opts` spectrally. `load_band` builds the scene in band mode for a wavelength
/// triple; `render_band` renders one band-round (it is [`crate::render()`] with the
/// caller's progress display and `stop`, given the band index, the round and the
/// options of that run). `stop` is checked between runs too.
pub fn render_spectral(
    opts: &RenderOptions,
    stop: &AtomicBool,
    mut load_band: impl FnMut(usize, [f64; 3]) -> Result<Scene>,
    mut render_band: impl FnMut(&Scene, &RenderOptions, usize, usize) -> Result<Rendered>,
) -> Result<SpectralRendered> {
    if opts.denoise {
        return Err(RenderError::Options(
            "spectral rendering makes the reference without filtering; leave out denoising".into(),
        ));
    }
    check_memory(
        opts.width,
        opts.height,
        false,
        extra_bytes_per_pixel(),
        opts.max_memory,
    )?;
    let triples = band_triples();
    let nb = triples.len();
    let n = opts.width as usize * opts.height as usize;
    let rounds = rounds_of(opts.spp);
    let mut sums = vec![[0f32; 3]; n * nb];
    let mut counts = vec![0u32; n * nb];
    let mut total_samples = 0u64;
    let mut stopped = false;
    let mut done_rounds = 0;
    'rounds: for (r, &spp) in rounds.iter().enumerate() {
        for (k, band) in triples.iter().enumerate() {
            if stop.load(Ordering::Relaxed) {
                stopped = true;
                break 'rounds;
            }
            let scene = load_band(k, *band)?;
            let mut o = opts.clone();
            o.spp = spp;
            // The same seed and the next samples of each pixel's sequence: after every
            // round each band has taken samples 0..k, the ones an RGB render of this
            // seed takes, so band and RGB renders trace the same paths (seed App. C:
            // "taking care to retrace exactly the same ray paths").
            o.first_sample = opts.first_sample + rounds[..r].iter().sum::<u32>();
            o.time_limit = opts
                .time_limit
                .map(|t| t * spp as f64 / opts.spp.max(1) as f64 / nb as f64);
            let got = render_band(&scene, &o, k, r)?;
            total_samples += got.total_samples;
            for (i, px) in got.image.data().chunks_exact(3).enumerate() {
                let c = got.samples[i];
                if c > 0 {
                    let s = &mut sums[i * nb + k];
                    for ch in 0..3 {
                        s[ch] += px[ch] * c as f32;
                    }
                    counts[i * nb + k] += c;
                }
            }
            if got.stopped {
                stopped = true;
                break 'rounds;
            }
        }
        done_rounds = r + 1;
    }
    if counts.contains(&0) {
        return Err(RenderError::Options(
            "stopped before every wavelength band had a sample in every pixel: no spectral picture"
                .into(),
        ));
    }
    let cmf: Vec<[[f64; 3]; 3]> = triples.iter().map(|b| b.map(cmf_at)).collect();
    let m = candela_color::RgbSpace::srgb().from_xyz_matrix();
    let mut image = Image::new(opts.width, opts.height, Channels::Rgb)?;
    image.colorimetry = Colorimetry::srgb();
    image.view = Some(opts.view.to_view_string());
    for (i, px) in image.data_mut().chunks_exact_mut(3).enumerate() {
        let mut xyz = [0f64; 3];
        for k in 0..nb {
            let c = counts[i * nb + k] as f64;
            let s = sums[i * nb + k];
            for ch in 0..3 {
                let v = s[ch] as f64 / c;
                for (x, w) in xyz.iter_mut().zip(cmf[k][ch]) {
                    *x += v * w;
                }
            }
        }
        let o = m.apply(xyz);
        px.copy_from_slice(&[o[0] as f32, o[1] as f32, o[2] as f32]);
    }
    Ok(SpectralRendered {
        image,
        total_samples,
        rounds: done_rounds,
        stopped,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn rounds_add_up_and_start_small() {
        for spp in [1, 2, 7, 8, 9, 64, 100, 1000] {
            let r = rounds_of(spp);
            assert_eq!(r.iter().sum::<u32>(), spp, "{spp}: {r:?}");
            assert!(r.iter().all(|&k| k > 0));
        }
        assert_eq!(rounds_of(64), vec![8, 8, 16, 32]);
        assert_eq!(rounds_of(1), vec![1]);
    }
}
