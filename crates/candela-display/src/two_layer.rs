//! The static two-layer HDR viewer: two stacked transparencies on a light box (seed,
//! course notes and slides "Static HDR Viewer" / "Viewer Image Preparation": a black-
//! and-white "scaling" layer behind a colour "detail" layer, two layers giving about
//! 1:10^4; "resolution difference avoids registration problems"; Ward 2002, "A wide
//! field, high dynamic range, stereographic viewer").
//!
//! The model, in units of the light box seen through clear film on both layers:
//!
//! 1. **Target.** The picture in cd/m² (Rec. 709), relative to its largest channel
//!    value `L_max`. The light box `L_box` is `L_max` times the headroom that the back
//!    layer (step 2) leaves the brightest pixels, so that `t = target / L_box` never
//!    needs more than clear front film: nothing clips at the top.
//! 2. **Back (scaling) layer.** `back = 10^G_σ(log10 clamp(M_2σ(sqrt(Y / L_max)),
//!    10^-D, 1))`: the square root of the luminance (half of the log range on each
//!    layer), spread by a square max filter of half-width 2σ so that blurring does not
//!    lower it much below the bright pixels' needs, then blurred in log transmittance
//!    by a Gaussian of σ = `--blur` pixels, so that a shift of a few pixels changes it
//!    by a bounded ratio everywhere.
//! 3. **Front (detail) layer.** `front_c = t_c / back`, clamped to `[10^-D, 1]`.
//! 4. **Film.** Each layer is written as 16-bit codes of log transmittance over the
//!    density range `D`: `code = round(65535 (D + log10 τ) / D)` (65535 clear, 0 the
//!    densest), `τ = 10^(D (code / 65535 − 1))`.
//! 5. **View.** `L_c(x, y) = L_box · τ_back(x + dx, y + dy) · τ_front,c(x, y)`: the
//!    front pixel at (x, y) lies over the back layer's point shifted by the
//!    misregistration (dx, dy) pixels (x right, y down), sampled bilinearly between
//!    pixel centres, edges clamped.

use std::path::{Path, PathBuf};

use candela_image::io::{self, WriteSpec};
use candela_image::{Channels, Colorimetry, Image};
use rayon::prelude::*;
use serde::Serialize;

use crate::fidelity::{self, FidelityReport, Target, REC709_Y};
use crate::sim_error::{SimError, SimResult};

/// Settings of the two-layer viewer.
#[derive(Debug, Clone, Copy)]
pub struct LayerParams {
    /// Standard deviation of the back layer's blur, pixels (0: no blur).
    pub blur_px: f64,
    /// Density range of each film layer (transmittance 10^-D to 1).
    pub density_range: f64,
    /// Misregistration of the back layer under the front one, pixels (x right, y down).
    pub misregister: [f64; 2],
}

impl Default for LayerParams {
    fn default() -> Self {
        LayerParams {
            blur_px: 12.0,
            density_range: 2.0,
            misregister: [0.0, 0.0],
        }
    }
}

/// 16-bit log-transmittance code of transmittance `t` on film of density range `d`.
#[inline]
pub fn film_code(t: f64, d: f64) -> u16 {
    let lt = if t > 0.0 { t.log10() } else { -d };
    let f = ((d + lt.clamp(-d, 0.0)) / d).clamp(0.0, 1.0);
    (f * 65535.0).round() as u16
}

/// Transmittance of a 16-bit film code on film of density range `d`.
#[inline]
pub fn film_transmittance(code: u16, d: f64) -> f64 {
    10f64.powf(d * (code as f64 / 65535.0 - 1.0))
}

/// Sample a one-channel picture bilinearly at (x, y) in pixel coordinates (pixel
/// centres at +0.5), edges clamped.
#[inline]
pub fn bilinear(v: &[f64], width: usize, height: usize, x: f64, y: f64) -> f64 {
    let fx = (x - 0.5).clamp(0.0, (width - 1) as f64);
    let fy = (y - 0.5).clamp(0.0, (height - 1) as f64);
    let (x0, y0) = (fx.floor() as usize, fy.floor() as usize);
    let (x1, y1) = ((x0 + 1).min(width - 1), (y0 + 1).min(height - 1));
    let (ax, ay) = (fx - x0 as f64, fy - y0 as f64);
    let top = v[y0 * width + x0] * (1.0 - ax) + v[y0 * width + x1] * ax;
    let bottom = v[y1 * width + x0] * (1.0 - ax) + v[y1 * width + x1] * ax;
    top * (1.0 - ay) + bottom * ay
}

/// The two layers, the simulated views and their reports.
#[derive(Debug, Clone)]
pub struct LayerResult {
    /// Width of the picture.
    pub width: usize,
    /// Height of the picture.
    pub height: usize,
    /// The settings.
    pub params: LayerParams,
    /// Light box luminance (clear film on both layers), cd/m².
    pub light_box: f64,
    /// The picture's largest channel value, cd/m².
    pub brightest: f64,
    /// Back layer codes, one per pixel.
    pub back_codes: Vec<u16>,
    /// Front layer codes, R, G, B per pixel.
    pub front_codes: Vec<u16>,
    /// The view with the misregistration, R, G, B in cd/m².
    pub sim: Vec<f32>,
    /// Report of the view with the misregistration.
    pub report: FidelityReport,
    /// Report of the view with the layers in register.
    pub report_aligned: FidelityReport,
}

/// Split `img` into the two layers and simulate the view (steps 1–5 of the module).
pub fn simulate(img: &Image, params: &LayerParams) -> SimResult<LayerResult> {
    let p = *params;
    if !(p.blur_px.is_finite() && p.blur_px >= 0.0 && p.blur_px <= 1000.0) {
        return Err(SimError::option(
            "--blur",
            p.blur_px,
            "a blur in pixels, 0 to 1000",
        ));
    }
    if !(p.density_range.is_finite() && p.density_range > 0.0 && p.density_range <= 6.0) {
        return Err(SimError::option(
            "--density-range",
            p.density_range,
            "a film density range above 0, at most 6",
        ));
    }
    if !p
        .misregister
        .iter()
        .all(|v| v.is_finite() && v.abs() <= 1e4)
    {
        return Err(SimError::option(
            "--misregister",
            format!("{},{}", p.misregister[0], p.misregister[1]),
            "DX,DY in pixels, finite",
        ));
    }
    let target = Target::from_image(img)?;
    let (w, h) = (target.width, target.height);
    let brightest = target
        .rgb
        .par_iter()
        .fold(|| 0f32, |a, &b| a.max(b))
        .reduce(|| 0.0, f32::max) as f64;
    if brightest.is_nan() || brightest <= 0.0 {
        return Err(SimError::Picture(
            "the picture is black: nothing to put on film".into(),
        ));
    }
    let d = p.density_range;
    let tmin = 10f64.powf(-d);

    // Step 2: back layer, from t relative to the brightest channel value.
    let sq: Vec<f32> = target
        .y
        .par_iter()
        .map(|&v| ((v as f64 / brightest).max(0.0)).sqrt() as f32)
        .collect();
    let spread = fidelity::max_filter(&sq, w, h, (2.0 * p.blur_px).ceil() as usize);
    // Blurred in log transmittance: the relative change under a shift is then bounded
    // by the blur everywhere, also in the dark tails beside bright regions.
    let log_spread: Vec<f32> = spread
        .par_iter()
        .map(|&b| (b as f64).clamp(tmin, 1.0).log10() as f32)
        .collect();
    let blurred = fidelity::gaussian_blur(&log_spread, w, h, p.blur_px);
    let back_codes: Vec<u16> = blurred
        .par_iter()
        .map(|&lb| film_code(10f64.powf(lb as f64).clamp(tmin, 1.0), d))
        .collect();
    let back: Vec<f64> = back_codes
        .par_iter()
        .map(|&c| film_transmittance(c, d))
        .collect();
    // The light box: bright enough that no channel needs more than clear front film
    // over the back layer as made (the blur leaves the back layer a little below the
    // brightest pixels' needs; this raises the box by that little).
    let headroom = target
        .rgb
        .par_chunks(3)
        .zip(back.par_iter())
        .map(|(p, &b)| p.iter().fold(0f32, |a, &v| a.max(v)) as f64 / brightest / b)
        .reduce(|| 1.0, f64::max)
        .max(1.0);
    let light_box = brightest * headroom;
    let t: Vec<f64> = target
        .rgb
        .par_iter()
        .map(|&v| v as f64 / light_box)
        .collect();
    let ty: Vec<f64> = target.y.par_iter().map(|&v| v as f64 / light_box).collect();

    // Step 3: front layer, with the counts of the two limits.
    let mut front_codes = vec![0u16; w * h * 3];
    let (clipped, raised) = front_codes
        .par_chunks_mut(3)
        .enumerate()
        .map(|(i, f)| {
            for (c, v) in f.iter_mut().enumerate() {
                *v = film_code((t[i * 3 + c] / back[i]).clamp(tmin, 1.0), d);
            }
            let need = ty[i] / back[i];
            (usize::from(need > 1.0 + 1e-6), usize::from(need < tmin))
        })
        .reduce(|| (0, 0), |a, b| (a.0 + b.0, a.1 + b.1));

    // Step 5: the views.
    let view = |shift: [f64; 2]| -> Vec<f32> {
        let mut out = vec![0f32; w * h * 3];
        out.par_chunks_mut(w * 3).enumerate().for_each(|(y, row)| {
            for x in 0..w {
                let b = if shift == [0.0, 0.0] {
                    back[y * w + x]
                } else {
                    bilinear(
                        &back,
                        w,
                        h,
                        x as f64 + 0.5 + shift[0],
                        y as f64 + 0.5 + shift[1],
                    )
                };
                for c in 0..3 {
                    let f = film_transmittance(front_codes[(y * w + x) * 3 + c], d);
                    row[x * 3 + c] = (light_box * b * f) as f32;
                }
            }
        });
        out
    };
    let aligned = view([0.0, 0.0]);
    let sim = if p.misregister == [0.0, 0.0] {
        aligned.clone()
    } else {
        view(p.misregister)
    };
    let halo = (4.0 * p.blur_px).ceil().max(1.0) as usize;
    let report_for = |s: &[f32]| {
        fidelity::report(
            &target.y,
            &fidelity::luminance(s),
            w,
            h,
            halo,
            clipped,
            raised,
        )
    };
    let report_aligned = report_for(&aligned);
    let report = report_for(&sim);
    Ok(LayerResult {
        width: w,
        height: h,
        params: p,
        light_box,
        brightest,
        back_codes,
        front_codes,
        sim,
        report,
        report_aligned,
    })
}

/// The files [`LayerResult::write`] writes for `PREFIX`.
#[derive(Debug, Clone)]
pub struct LayerFiles {
    /// `PREFIX_back.tif`: the scaling layer, 16-bit grey.
    pub back: PathBuf,
    /// `PREFIX_front.tif`: the detail layer, 16-bit RGB.
    pub front: PathBuf,
    /// `PREFIX_sim.hdr`: the view with the misregistration.
    pub sim: PathBuf,
    /// `PREFIX.json`: the viewer model and the reports.
    pub json: PathBuf,
}

#[derive(Serialize)]
struct LayersJson<'a> {
    model: &'static str,
    input: String,
    width: usize,
    height: usize,
    light_box_cd_m2: f64,
    brightest_cd_m2: f64,
    target: &'static str,
    luminance_weights: [f64; 3],
    blur_px: f64,
    max_filter_half_width_px: usize,
    density_range: f64,
    film_code: &'static str,
    back: LayerFileJson,
    front: LayerFileJson,
    misregister_px: [f64; 2],
    view: &'static str,
    sim: String,
    sim_values: &'static str,
    report: &'a FidelityReport,
    report_aligned: &'a FidelityReport,
}

#[derive(Serialize)]
struct LayerFileJson {
    file: String,
    channels: usize,
    rule: &'static str,
}

impl LayerResult {
    /// Write `PREFIX_back.tif`, `PREFIX_front.tif`, `PREFIX_sim.hdr` and `PREFIX.json`
    /// (each atomically).
    pub fn write(&self, prefix: &Path, input: &str, header: &[String]) -> SimResult<LayerFiles> {
        let files = LayerFiles {
            back: fidelity::prefixed(prefix, "_back.tif"),
            front: fidelity::prefixed(prefix, "_front.tif"),
            sim: fidelity::prefixed(prefix, "_sim.hdr"),
            json: fidelity::prefixed(prefix, ".json"),
        };
        let (w, h) = (self.width as u32, self.height as u32);
        let as_unit =
            |codes: &[u16]| -> Vec<f32> { codes.par_iter().map(|&c| c as f32 / 65535.0).collect() };
        let uint16 = |path: &Path| WriteSpec::for_path(path, None, Some("uint16"));
        let mut back = Image::from_data(w, h, Channels::Y, as_unit(&self.back_codes))?;
        back.photometric_scale = 1.0;
        io::write(&files.back, &back, &uint16(&files.back)?)?;
        let mut front = Image::from_data(w, h, Channels::Rgb, as_unit(&self.front_codes))?;
        front.photometric_scale = 1.0;
        front.colorimetry = Colorimetry::srgb();
        io::write(&files.front, &front, &uint16(&files.front)?)?;
        let scale = candela_image::image::RADIANCE_SCALE;
        let mut sim = Image::from_data(
            w,
            h,
            Channels::Rgb,
            self.sim
                .par_iter()
                .map(|&v| (v as f64 / scale) as f32)
                .collect(),
        )?;
        sim.colorimetry = Colorimetry::srgb();
        sim.header = header.to_vec();
        io::write(
            &files.sim,
            &sim,
            &WriteSpec::for_path(&files.sim, None, None)?,
        )?;
        let name = |p: &Path| {
            p.file_name()
                .map(|n| n.to_string_lossy().into_owned())
                .unwrap_or_default()
        };
        let json = LayersJson {
            model: "static two-layer HDR viewer: two stacked transparencies on a light box (seed course notes, Static HDR Viewer)",
            input: input.to_string(),
            width: self.width,
            height: self.height,
            light_box_cd_m2: self.light_box,
            brightest_cd_m2: self.brightest,
            target: "picture cd/m², Rec. 709 (Bradford), t = target / light_box",
            luminance_weights: REC709_Y,
            blur_px: self.params.blur_px,
            max_filter_half_width_px: (2.0 * self.params.blur_px).ceil() as usize,
            density_range: self.params.density_range,
            film_code: "tau = 10^(density_range * (code / 65535 - 1)); 65535 clear film",
            back: LayerFileJson {
                file: name(&files.back),
                channels: 1,
                rule: "10^(Gaussian(blur_px) of log10 clamp(square max filter (half-width max_filter_half_width_px) of sqrt(Y / brightest_cd_m2), 10^-D, 1))",
            },
            front: LayerFileJson {
                file: name(&files.front),
                channels: 3,
                rule: "t_c / tau_back, clamped to [10^-D, 1]",
            },
            misregister_px: self.params.misregister,
            view: "L_c(x, y) = light_box * tau_back(x + dx, y + dy) * tau_front_c(x, y); tau_back bilinear between pixel centres (col + 0.5, row + 0.5), edges clamped",
            sim: name(&files.sim),
            sim_values: "Radiance RGBE, Rec. 709 primaries, pixel value = cd/m² / 179",
            report: &self.report,
            report_aligned: &self.report_aligned,
        };
        fidelity::write_json(&files.json, &json)?;
        Ok(files)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn grey(w: usize, h: usize, f: impl Fn(usize, usize) -> f32) -> Image {
        let data: Vec<f32> = (0..w * h)
            .flat_map(|i| {
                let v = f(i % w, i / w);
                [v, v, v]
            })
            .collect();
        let mut img = Image::from_data(w as u32, h as u32, Channels::Rgb, data).unwrap();
        img.colorimetry = Colorimetry::srgb();
        img.photometric_scale = 1.0;
        img
    }

    #[test]
    fn film_codes_cover_the_density_range() {
        assert_eq!(film_code(1.0, 2.0), 65535);
        assert_eq!(film_code(0.01, 2.0), 0);
        assert_eq!(film_code(1e-9, 2.0), 0);
        assert_eq!(film_code(0.0, 2.0), 0);
        assert_eq!(film_code(0.1, 2.0), 32768);
        for c in [0u16, 1, 1000, 40000, 65535] {
            assert_eq!(film_code(film_transmittance(c, 3.0), 3.0), c);
        }
        assert!((film_transmittance(0, 2.0) - 0.01).abs() < 1e-15);
    }

    #[test]
    fn bilinear_interpolates_between_centres() {
        let v = [0.0, 1.0, 2.0, 3.0];
        assert_eq!(bilinear(&v, 2, 2, 0.5, 0.5), 0.0);
        assert_eq!(bilinear(&v, 2, 2, 1.0, 0.5), 0.5);
        assert_eq!(bilinear(&v, 2, 2, 1.0, 1.0), 1.5);
        assert_eq!(bilinear(&v, 2, 2, -5.0, 9.0), 2.0);
    }

    #[test]
    fn layers_multiply_back_to_the_target_within_the_density_range() {
        // 10^4 : 1 steps: two layers of density 2 cover it.
        let (w, h) = (192, 96);
        let bright = |x: usize, y: usize| (80..120).contains(&x) && (30..60).contains(&y);
        let img = grey(w, h, |x, y| {
            if bright(x, y) {
                10000.0
            } else if x < 20 {
                3.0
            } else {
                30.0 + x as f32
            }
        });
        let r = simulate(
            &img,
            &LayerParams {
                blur_px: 3.0,
                ..Default::default()
            },
        )
        .unwrap();
        assert!(
            r.light_box >= 10000.0 && r.light_box < 11000.0,
            "{}",
            r.light_box
        );
        assert_eq!(r.report.clipped_share, 0.0);
        // The back layer is smooth: neighbouring codes differ little.
        let max_step = (1..w)
            .map(|x| (r.back_codes[45 * w + x] as i32 - r.back_codes[45 * w + x - 1] as i32).abs())
            .max()
            .unwrap();
        assert!(max_step < 6000, "{max_step}");
        // Away from the bright square's halo the view is the target within a threshold.
        assert!(r.report.jnd_share < 0.2, "{}", r.report.jnd_share);
        let sim_y = fidelity::luminance(&r.sim);
        for &(x, y, t) in &[
            (40usize, 5usize, 70.0f64),
            (100, 45, 10000.0),
            (3, 80, 3.0),
            (170, 80, 200.0),
        ] {
            let s = sim_y[y * w + x] as f64;
            assert!((s / t - 1.0).abs() < 0.01, "{x},{y}: {s} vs {t}");
        }
    }

    #[test]
    fn blur_hides_misregistration() {
        let (w, h) = (256, 192);
        let img = grey(w, h, |x, y| {
            let r2 = (x as f32 - 128.0).powi(2) + (y as f32 - 96.0).powi(2);
            if r2 < 256.0 {
                5000.0
            } else if (x / 16) % 2 == 0 {
                20.0
            } else {
                5.0
            }
        });
        let shift = [3.0, -2.0];
        let sharp = simulate(
            &img,
            &LayerParams {
                blur_px: 0.0,
                misregister: shift,
                ..Default::default()
            },
        )
        .unwrap();
        let blurred = simulate(
            &img,
            &LayerParams {
                blur_px: 8.0,
                misregister: shift,
                ..Default::default()
            },
        )
        .unwrap();
        // What the shift adds to each split's error.
        let added = |r: &LayerResult| {
            (
                r.report.jnd_share - r.report_aligned.jnd_share,
                r.report.log_rms - r.report_aligned.log_rms,
            )
        };
        let (sharp_jnd, sharp_log) = added(&sharp);
        let (blur_jnd, blur_log) = added(&blurred);
        assert!(sharp_jnd > 0.1, "{sharp_jnd}");
        assert!(
            sharp_jnd > 3.0 * blur_jnd,
            "sharp {sharp_jnd} blurred {blur_jnd}"
        );
        assert!(
            sharp_log > 3.0 * blur_log,
            "sharp {sharp_log} blurred {blur_log}"
        );
        // In register, the sharp split is exact within film quantisation.
        assert!(
            sharp.report_aligned.log_rms < 1e-3,
            "{}",
            sharp.report_aligned.log_rms
        );
    }

    #[test]
    fn bad_options_and_black_pictures_are_refused() {
        let img = grey(8, 8, |_, _| 1.0);
        for p in [
            LayerParams {
                blur_px: -1.0,
                ..Default::default()
            },
            LayerParams {
                blur_px: f64::NAN,
                ..Default::default()
            },
            LayerParams {
                density_range: 0.0,
                ..Default::default()
            },
            LayerParams {
                density_range: f64::INFINITY,
                ..Default::default()
            },
            LayerParams {
                misregister: [f64::NAN, 0.0],
                ..Default::default()
            },
        ] {
            assert!(
                matches!(simulate(&img, &p), Err(SimError::Option { .. })),
                "{p:?}"
            );
        }
        let black = grey(8, 8, |_, _| 0.0);
        assert!(matches!(
            simulate(&black, &LayerParams::default()),
            Err(SimError::Picture(_))
        ));
    }

    #[test]
    fn written_layers_read_back_as_their_codes() {
        let dir = std::env::temp_dir().join(format!("candela-layers-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let img = grey(40, 30, |x, y| 0.5 + (x * y) as f32 * 10.0);
        let r = simulate(
            &img,
            &LayerParams {
                blur_px: 3.0,
                misregister: [1.5, 0.5],
                ..Default::default()
            },
        )
        .unwrap();
        let files = r.write(&dir.join("v"), "test", &[]).unwrap();
        let back = io::read(&files.back).unwrap().image;
        assert_eq!(back.channels(), Channels::Y);
        for i in [0usize, 77, 1199] {
            assert_eq!((back.data()[i] * 65535.0).round() as u16, r.back_codes[i]);
        }
        let front = io::read(&files.front).unwrap().image;
        assert_eq!(front.channels(), Channels::Rgb);
        assert_eq!(
            (front.data()[300] * 65535.0).round() as u16,
            r.front_codes[300]
        );
        let json: serde_json::Value =
            serde_json::from_slice(&std::fs::read(&files.json).unwrap()).unwrap();
        assert_eq!(json["misregister_px"][0], 1.5);
        assert_eq!(json["density_range"], 2.0);
        std::fs::remove_dir_all(&dir).ok();
    }
}
