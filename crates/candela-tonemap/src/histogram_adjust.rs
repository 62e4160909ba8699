//! The complete histogram-adjustment operator of seed App. F, in the order of §6
//! (`match_visibility`): foveal samples, veil, veiled adaptation samples, veiled
//! picture, acuity blur, colour loss, histogram, ceiling, mapping, display RGB.
//!
//! Every step can be switched on alone, as with Radiance's `pcond` (`-a -v -s -c -w
//! -l -e`); steps that would change nothing are skipped the way pcond skips them (no
//! veil when the world range is under 4.5 log units; no acuity loss when the darkest
//! 5 % are still resolved finer than the pixels; no colour loss when they are
//! photopic; a linear operator when the display range already holds the world range).

use candela_image::{Channels, Colorimetry, Image, View};
use rayon::prelude::*;

use crate::acuity::{AcuityMap, Pyramid};
use crate::calibration::MacbethCalibration;
use crate::display::{white_balanced_matrix, Display};
use crate::error::{Result, TonemapError};
use crate::foveal::{self, FovealImage};
use crate::histogram::{BrightnessMap, Ceiling, Histogram, BINS};
use crate::mesopic::{ColourLoss, ScotopicModel};
use crate::pixel_pass::{Output, PixelSteps, RowMapper, RowScratch, Scale, Veil};
use crate::point_samples::{self, Drand48};
use crate::veil;
use crate::vision;
use std::sync::atomic::{AtomicBool, Ordering};

/// Equal-energy white luminous efficacy of Radiance RGB, lm/W (the 179 of pcond).
const RADIANCE_EFFICACY: f64 = candela_color::photometry::RADIANCE_WHITE_EFFICACY_LM_PER_W;

/// Where the paper and Radiance's pcond choose different constants.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Constants {
    /// Peripheral share of adaptation in the veil (paper 0.087, pcond 0.08).
    pub veil_share: f64,
    /// Scotopic luminance estimate for RGB pictures.
    pub scotopic: ScotopicModel,
    /// Radiance 6 pcond's choices beyond the paper: 16 random single-pixel samples per
    /// foveal sample in the histogram at equal total weight, trimming stopped at 2.5 % of
    /// the current total, luminance taken after adapting the picture's white to equal
    /// energy with Radiance's tabulated Sharp matrices (also for the display matrix), and
    /// the gamut-clip grey weighed with the Radiance standard primaries.
    pub pcond_compatible: bool,
}

impl Constants {
    /// The paper's values (Eq. 8–12 and Eq. 13 on XYZ).
    pub const PAPER: Constants = Constants {
        veil_share: veil::PAPER_VEIL_SHARE,
        scotopic: ScotopicModel::PaperXyz,
        pcond_compatible: false,
    };
    /// Radiance pcond's values.
    pub const RADIANCE: Constants = Constants {
        veil_share: veil::RADIANCE_VEIL_SHARE,
        scotopic: ScotopicModel::RadianceRgb,
        pcond_compatible: true,
    };
}

/// What the operator should do.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Options {
    /// Visual acuity loss (§5.3), pcond `-a`.
    pub acuity: bool,
    /// Veiling glare (§5.1), pcond `-v`.
    pub veil: bool,
    /// Human contrast sensitivity ceiling (§4.5) instead of the linear one, pcond `-s`.
    pub contrast: bool,
    /// Mesopic colour loss (§5.2), pcond `-c`.
    pub colour: bool,
    /// Weight the histogram toward the centre of the view, pcond `-w`.
    pub centre_weighted: bool,
    /// A linear operator (the scale factor chosen from the mean adaptation), pcond `-l`.
    pub linear: bool,
    /// Fixed linear scale instead (implies `linear`): display value = exposure × value
    /// in Radiance RGB radiance units, pcond `-e`.
    pub exposure: Option<f64>,
    /// Constants.
    pub constants: Constants,
}

impl Default for Options {
    /// Histogram adjustment with the linear ceiling and nothing else (pcond without flags).
    fn default() -> Options {
        Options {
            acuity: false,
            veil: false,
            contrast: false,
            colour: false,
            centre_weighted: false,
            linear: false,
            exposure: None,
            constants: Constants::PAPER,
        }
    }
}

impl Options {
    /// All human-vision effects (pcond `-h`).
    pub fn human() -> Options {
        Options {
            acuity: true,
            veil: true,
            contrast: true,
            colour: true,
            ..Options::default()
        }
    }
}

/// What was done, for `-v` and tests.
#[derive(Debug, Clone)]
pub struct Report {
    /// The view the foveal image was sized from.
    pub view: View,
    /// Foveal image size.
    pub foveal_size: (usize, usize),
    /// Histogram of (veiled) adaptation luminances.
    pub histogram: Histogram,
    /// The steps actually applied (after the skips).
    pub applied: Options,
    /// Why steps asked for were skipped.
    pub notes: Vec<String>,
    /// The brightness mapping, when not linear.
    pub map: Option<BrightnessMap>,
    /// Linear scale factor applied to the values (linear mode).
    pub linear_scale: Option<f64>,
    /// cd/m² per unit Y of the input values.
    pub cd_per_unit: f64,
    /// Display range.
    pub display: Display,
    /// Seconds spent in each stage.
    pub timings: Vec<(&'static str, f64)>,
}

impl Report {
    /// The mapping at the histogram bin centres: (world cd/m², display cd/m²).
    pub fn mapping_table(&self) -> Vec<(f64, f64)> {
        let h = &self.histogram;
        let r = &self.display.range;
        (0..BINS)
            .map(|i| {
                let lw = (h.b_min + (i as f64 + 0.5) * h.bin_width()).exp();
                let ld = match (&self.map, self.linear_scale) {
                    (Some(m), _) => m.display_luminance(lw),
                    (None, Some(s)) => {
                        (lw * s / self.cd_per_unit * r.ld_max).clamp(r.ld_min(), r.ld_max)
                    }
                    (None, None) => r.ld_min(),
                };
                (lw, ld)
            })
            .collect()
    }

    /// A human-readable account, one step a line.
    pub fn describe(&self) -> Vec<String> {
        let mut out = vec![
            format!(
                "foveal image {}x{} (1 degree samples) for view {}",
                self.foveal_size.0,
                self.foveal_size.1,
                self.view.to_view_string()
            ),
            format!(
                "adaptation histogram {:.4e} .. {:.4e} cd/m2, {} bins, log-mean {:.4e} cd/m2",
                self.histogram.b_min.exp(),
                self.histogram.b_max.exp(),
                BINS,
                self.histogram.b_mean.exp()
            ),
        ];
        let a = &self.applied;
        let on = |b: bool| if b { "on" } else { "off" };
        out.push(format!(
            "veil {}, acuity {}, colour {}, centre weighting {}",
            on(a.veil),
            on(a.acuity),
            on(a.colour),
            on(a.centre_weighted)
        ));
        out.extend(self.notes.iter().cloned());
        match (&self.map, self.linear_scale) {
            (Some(m), _) => out.push(format!(
                "histogram adjustment with the {} ceiling, {} trimming pass(es)",
                if a.contrast {
                    "human contrast sensitivity"
                } else {
                    "linear"
                },
                m.iterations
            )),
            (None, Some(s)) => out.push(format!("linear mapping, scale {s:.6e}")),
            _ => {}
        }
        out.push(format!(
            "display {} cd/m2, dynamic range {}:1",
            self.display.range.ld_max, self.display.range.ld_dyn
        ));
        let stages: Vec<String> = self
            .timings
            .iter()
            .map(|(name, t)| format!("{name} {t:.3} s"))
            .collect();
        out.push(format!("stages: {}", stages.join(", ")));
        out
    }
}

/// The input as RGB triples with unusable values (NaN, ±inf, negative) set to 0;
/// borrowed when the picture is RGB and clean already.
fn clean_rgb(img: &Image) -> std::borrow::Cow<'_, [f32]> {
    // Whole chunks folded without short-circuiting, so that the test vectorises (a
    // per-value `all` stops at each value); the range excludes NaN, +inf and negatives.
    let ok = |c: &[f32]| {
        c.iter()
            .fold(true, |a, &v| a & (0.0..=f32::MAX).contains(&v))
    };
    if img.channels() == Channels::Rgb && img.data().par_chunks(1 << 16).all(ok) {
        return std::borrow::Cow::Borrowed(img.data());
    }
    std::borrow::Cow::Owned(cleaned_copy(img))
}

fn cleaned_copy(img: &Image) -> Vec<f32> {
    let c = img.channels().count();
    let n = img.width() as usize * img.height() as usize;
    let mut out = vec![0.0f32; n * 3];
    let ok = |v: f32| if v.is_finite() && v > 0.0 { v } else { 0.0 };
    out.par_chunks_mut(3)
        .zip(img.data().par_chunks(c))
        .for_each(|(o, p)| {
            if c == 1 {
                let v = ok(p[0]);
                o.copy_from_slice(&[v, v, v]);
            } else {
                o.copy_from_slice(&[ok(p[0]), ok(p[1]), ok(p[2])]);
            }
        });
    out
}

fn centre_weight(x: usize, y: usize, w: usize, h: usize) -> f64 {
    // Paraboloid, 0 at 90 samples (degrees) from the centre.
    let xr = (x as f64 - 0.5 * (w as f64 - 1.0)) / 90.0;
    let yr = (y as f64 - 0.5 * (h as f64 - 1.0)) / 90.0;
    (1.0 - xr * xr - yr * yr).max(0.0)
}

/// Tone-map `img` for `display` with histogram adjustment and the human-vision
/// effects in `opts`. The result holds display values (1 = Ldmax) in the display's
/// primaries, clipped to its gamut.
pub fn histogram_adjust(img: &Image, opts: &Options, display: &Display) -> Result<(Image, Report)> {
    histogram_adjust_calibrated(img, opts, display, None)
}

/// As [`histogram_adjust`], with the display colours corrected by a `macbethcal` file
/// (pcond `-f`) instead of converted to the display primaries: the corrected values are
/// the device's own.
pub fn histogram_adjust_calibrated(
    img: &Image,
    opts: &Options,
    display: &Display,
    calibration: Option<&MacbethCalibration>,
) -> Result<(Image, Report)> {
    let (mapper, mut report) = prepare(img, opts, display, calibration)?;
    let clock = std::time::Instant::now();
    let (w, h) = (mapper.width(), mapper.height());
    let mut out = candela_image::image::pixel_buffer(w * h * 3);
    out.par_chunks_mut(w * 3)
        .enumerate()
        .for_each_init(RowScratch::default, |scratch, (y, row)| {
            mapper.map_row(y, row, scratch)
        });
    report
        .timings
        .push(("pixels", clock.elapsed().as_secs_f64()));
    let mut result = Image::from_data(img.width(), img.height(), Channels::Rgb, out)?;
    result.view = img.view.clone();
    result.pixel_aspect = img.pixel_aspect;
    result.header = img.header.clone();
    Ok((as_display_picture(result, display), report))
}

/// As [`histogram_adjust_calibrated`], taking the picture: its pixels are mapped in
/// place (when it holds clean RGB), so that no second picture is allocated.
pub fn histogram_adjust_owned(
    img: Image,
    opts: &Options,
    display: &Display,
    calibration: Option<&MacbethCalibration>,
) -> Result<(Image, Report)> {
    let clock = std::time::Instant::now();
    let cleaned = match clean_rgb(&img) {
        std::borrow::Cow::Borrowed(_) => None,
        std::borrow::Cow::Owned(v) => Some(v),
    };
    let input_time = clock.elapsed().as_secs_f64();
    let (steps, mut report) = {
        let rgb = cleaned.as_deref().unwrap_or(img.data());
        prepare_steps(&img, rgb, opts, display, calibration)?
    };
    report.timings[0].1 += input_time;
    let clock = std::time::Instant::now();
    let mut work = match cleaned {
        Some(data) => {
            let mut out = Image::from_data(img.width(), img.height(), Channels::Rgb, data)?;
            out.view = img.view;
            out.pixel_aspect = img.pixel_aspect;
            out.header = img.header;
            out
        }
        None => img,
    };
    let w = steps.width;
    work.data_mut()
        .par_chunks_mut(w * 3)
        .enumerate()
        .for_each_init(RowScratch::default, |scratch, (y, row)| {
            steps.map_in_place(y, row, scratch)
        });
    report
        .timings
        .push(("pixels", clock.elapsed().as_secs_f64()));
    Ok((as_display_picture(work, display), report))
}

/// Label mapped values as display values: the display's colorimetry, Ldmax per unit.
fn as_display_picture(mut img: Image, display: &Display) -> Image {
    img.colorimetry = display.colorimetry;
    img.photometric_scale = display.range.ld_max;
    img.exposure = 1.0;
    img
}

/// Histogram adjustment up to the pixel pass: every picture-wide step (foveal image,
/// veil, histogram, ceiling, acuity pyramid), and the [`RowMapper`] that maps each row
/// to display values, for writers that take rows straight to their output (8-bit codes)
/// instead of a float picture. `report.timings` covers the steps done here.
pub fn prepare<'a>(
    img: &'a Image,
    opts: &Options,
    display: &Display,
    calibration: Option<&'a MacbethCalibration>,
) -> Result<(RowMapper<'a>, Report)> {
    let clock = std::time::Instant::now();
    let rgb = clean_rgb(img);
    let input_time = clock.elapsed().as_secs_f64();
    let (steps, mut report) = prepare_steps(img, &rgb, opts, display, calibration)?;
    report.timings[0].1 += input_time;
    Ok((RowMapper { steps, rgb }, report))
}

/// [`prepare`] on the picture's cleaned RGB values `rgb`.
fn prepare_steps<'a>(
    img: &Image,
    rgb: &[f32],
    opts: &Options,
    display: &Display,
    calibration: Option<&'a MacbethCalibration>,
) -> Result<(PixelSteps<'a>, Report)> {
    let range = display.range;
    let usable = |v: f64, min: f64| v > min && v.is_finite();
    if !(usable(range.ld_max, 0.0) && usable(range.ld_dyn, 1.0)) {
        return Err(TonemapError::Invalid(format!(
            "display maximum {} cd/m2 and dynamic range {} must be positive (range > 1)",
            range.ld_max, range.ld_dyn
        )));
    }
    let cdu = img.cd_per_unit();
    if !(cdu > 0.0 && cdu.is_finite()) {
        return Err(TonemapError::Invalid(format!(
            "the picture's scale ({} cd/m2 per unit) is unusable",
            cdu
        )));
    }
    let (w, h) = (img.width() as usize, img.height() as usize);
    let grey = img.channels() == Channels::Y;
    let colorimetry = if grey {
        Colorimetry::Xyz
    } else {
        img.colorimetry
    };
    let to_xyz = colorimetry.to_xyz_matrix()?;
    // Luminance is the picture's physical Y. pcond first adapts RGB of a non-equal-energy
    // white to equal energy (von Kries in Sharp RGB) and takes Y after that; the Radiance
    // constants do the same.
    let k = if opts.constants.pcond_compatible {
        crate::display::radiance_white_balanced_matrix(&colorimetry, &Colorimetry::Xyz)?.0[1]
    } else {
        to_xyz.0[1]
    };
    let lum =
        move |c: [f32; 3]| (k[0] * c[0] as f64 + k[1] * c[1] as f64 + k[2] * c[2] as f64) * cdu;
    let clock = std::time::Instant::now();
    let mut timings = Vec::new();
    let lap = |name: &'static str, timings: &mut Vec<(&'static str, f64)>| {
        timings.push((name, clock.elapsed().as_secs_f64()));
    };
    lap("input", &mut timings);

    let mut notes = Vec::new();
    let parsed = match img.view.as_deref().map(View::parse) {
        Some(Ok(v)) => Some(v),
        Some(Err(e)) => {
            notes.push(format!(
                "the picture's VIEW is unusable ({e}); a 40 degree view is assumed"
            ));
            None
        }
        None => None,
    };
    let view = foveal::effective_view(parsed.as_ref(), img.width(), img.height(), img.pixel_aspect);
    let proj = view.projection()?;
    let (fw, fh) = foveal::foveal_size(&proj);
    let weight = |i: usize| {
        if opts.centre_weighted {
            centre_weight(i % fw, i / fw, fw, fh)
        } else {
            1.0
        }
    };
    // pcond's random pixels (Radiance constants), drawn once for each histogram. Each
    // draw is a serial walk over the picture that depends only on the picture and the
    // generator's state, so both run, one after the other, on a thread of their own
    // from the start: the first beside the box filter, the second (when a veil is asked
    // for, which may still be skipped) beside the tests and the veil sum; the same
    // pixels, in the same order, as pcond draws them.
    let n_points = fw * fh * 16;
    let draw_points = opts.constants.pcond_compatible;
    let second_wanted = draw_points && opts.veil;
    let stop_flag = AtomicBool::new(false);
    let stop = &stop_flag;
    let share = opts.constants.veil_share;
    let hist_of = |fov: &FovealImage, points: &[f32]| {
        let lw: Vec<f64> = fov.data.iter().map(|&c| lum(c)).collect();
        (Histogram::with_point_samples(&lw, weight, points), lw)
    };
    let (fov, hist, lw, mut applied, dirs, veil_img) = std::thread::scope(|scope| {
        let (first_tx, first_rx) = std::sync::mpsc::channel();
        let walker = draw_points.then(|| {
            scope.spawn(move || {
                let mut rng = Drand48::default();
                let first = point_samples::draw(rgb, w, h, n_points, &mut rng, lum);
                // The receiver only goes away by a panic, which the join reports.
                let _ = first_tx.send(first);
                second_wanted
                    .then(|| point_samples::draw_unless(rgb, w, h, n_points, &mut rng, lum, stop))
            })
        });
        let mut fov = foveal::box_downsample(rgb, w, h, fw, fh);
        // Nothing arrives only when the walker panicked: the join below reports it.
        let first_points = first_rx.recv().unwrap_or_default();
        let join_walker = || {
            walker
                .map(|t| t.join().unwrap_or_else(|e| std::panic::resume_unwind(e)))
                .unwrap_or_default()
        };
        let (mut hist, mut lw) = hist_of(&fov, &first_points);
        lap("foveal image and histogram", &mut timings);
        let mut applied = *opts;
        applied.linear |= opts.exposure.is_some();
        let world_range = hist.b_max - hist.b_min;
        let display_range = range.ld_dyn.ln();
        if world_range <= display_range && !applied.linear {
            applied.linear = true;
            notes.push("the display range holds the world range: linear mapping".into());
        }
        if applied.veil && world_range < 4.5 {
            applied.veil = false;
            notes.push(format!(
                "veil skipped: world range {:.2} log units is under 4.5",
                world_range
            ));
        }
        if applied.acuity || applied.colour {
            let mut left = hist.total * 0.05;
            let mut i = 0;
            while i < BINS {
                left -= hist.bins[i];
                if left <= 0.0 {
                    break;
                }
                i += 1;
            }
            let l5 = (hist.b_min + (i as f64 + 0.5) * hist.bin_width()).exp();
            let pixels_per_degree = (w as f64 / proj.h_size + h as f64 / proj.v_size)
                / (2.0 * 180.0 / std::f64::consts::PI);
            if applied.acuity && vision::acuity(l5) >= pixels_per_degree {
                applied.acuity = false;
                notes.push(format!(
                    "acuity skipped: at {l5:.3e} cd/m2 (5th percentile) the eye resolves {:.1} cycles/degree, finer than the picture's {pixels_per_degree:.1} pixels/degree",
                    vision::acuity(l5)
                ));
            }
            if applied.colour && l5 >= vision::TOP_MESOPIC {
                applied.colour = false;
                notes.push(format!(
                    "colour loss skipped: the 5th percentile {l5:.3e} cd/m2 is photopic"
                ));
            }
        }

        let dirs = if applied.veil || applied.acuity {
            foveal::sample_directions(&proj, fw, fh)
        } else {
            Vec::new()
        };

        if !applied.veil {
            stop.store(true, Ordering::Relaxed);
        }
        let veil_img = if applied.veil {
            let v = veil::compute(&fov, &dirs, share);
            let points = join_walker().unwrap_or_default();
            veil::add_to_samples(&mut fov, &v, share);
            (hist, lw) = hist_of(&fov, &points);
            Some(v)
        } else {
            join_walker();
            None
        };
        lap("veil", &mut timings);
        (fov, hist, lw, applied, dirs, veil_img)
    });
    let ceiling = if applied.contrast {
        Ceiling::Human
    } else {
        Ceiling::Linear
    };
    let map = if applied.linear {
        None
    } else {
        let m = BrightnessMap::build_with(&hist, range, ceiling, opts.constants.pcond_compatible);
        if m.is_none() {
            applied.linear = true;
            notes.push("no compression needed: linear mapping".into());
        }
        m
    };
    let linear_scale = if applied.linear {
        Some(match opts.exposure {
            Some(e) => e * img.photometric_scale / RADIANCE_EFFICACY,
            None => {
                let mid = (0.5 * (range.ld_max.ln() + range.ld_min().ln())).exp();
                let avg = hist.b_mean.exp();
                let ratio = if applied.contrast {
                    vision::threshold(mid) / vision::threshold(avg)
                } else {
                    mid / avg
                };
                ratio * cdu / range.ld_max
            }
        })
    } else {
        None
    };

    let acuity = applied.acuity.then(|| {
        let amap = AcuityMap::new(&fov, &lw, &dirs, w, h);
        let pyr = Pyramid::build(rgb, w, h, amap.levels_needed());
        (amap, pyr)
    });
    let colour = applied.colour.then(|| {
        ColourLoss::new(
            to_xyz,
            cdu,
            opts.constants.scotopic,
            colorimetry == Colorimetry::Xyz,
        )
    });
    let to_display = if opts.constants.pcond_compatible {
        crate::display::radiance_white_balanced_matrix(&colorimetry, &display.colorimetry)?
    } else {
        white_balanced_matrix(&colorimetry, &display.colorimetry)?
    };
    // The grey a gamut clip desaturates toward: the display's luminance; pcond weighs it
    // with the Radiance standard primaries whatever the display (its `bright()`).
    let y_row = if opts.constants.pcond_compatible {
        Colorimetry::radiance().luminance_coefficients()?
    } else {
        display.colorimetry.luminance_coefficients()?
    };
    let table = map.as_ref().map(|m| m.multiplier_table(cdu));

    lap("mapping and acuity set-up", &mut timings);
    // Stage durations from the cumulative laps.
    let mut last = 0.0;
    for t in timings.iter_mut() {
        let cum = t.1;
        t.1 = cum - last;
        last = cum;
    }
    let f32_row = |r: [f64; 3]| r.map(|v| v as f32);
    let steps = PixelSteps {
        width: w,
        height: h,
        acuity,
        veil: veil_img.map(|image| Veil {
            positions: veil::row_positions(w, &image),
            image,
            share,
        }),
        colour,
        luminance: f32_row(k.map(|v| v * cdu)),
        scale: match (table, linear_scale) {
            (Some(t), _) => Scale::Table(t),
            (None, Some(s)) => Scale::Linear(s as f32),
            (None, None) => Scale::Linear(0.0),
        },
        output: match calibration {
            Some(calibration) => Output::Calibrated {
                calibration,
                luminance_row: k,
            },
            None => Output::Matrix {
                to_display,
                grey_row: y_row,
            },
        },
    };
    let report = Report {
        view,
        foveal_size: (fw, fh),
        histogram: hist,
        applied,
        notes,
        map,
        linear_scale,
        cd_per_unit: cdu,
        display: *display,
        timings,
    };
    Ok((steps, report))
}

#[cfg(test)]
mod tests {
    use super::*;

    fn picture(w: u32, h: u32, f: impl Fn(u32, u32) -> [f32; 3]) -> Image {
        let mut data = Vec::with_capacity((w * h * 3) as usize);
        for y in 0..h {
            for x in 0..w {
                data.extend_from_slice(&f(x, y));
            }
        }
        Image::from_data(w, h, Channels::Rgb, data).unwrap()
    }

    fn all_options() -> Vec<Options> {
        let mut v = vec![Options::default(), Options::human()];
        v.push(Options {
            linear: true,
            ..Options::human()
        });
        v.push(Options {
            exposure: Some(2.0),
            ..Options::default()
        });
        v.push(Options {
            constants: Constants::RADIANCE,
            centre_weighted: true,
            ..Options::human()
        });
        v
    }

    fn check_defined(img: &Image) {
        for opts in all_options() {
            let (out, _) = histogram_adjust(img, &opts, &Display::default()).unwrap();
            assert_eq!((out.width(), out.height()), (img.width(), img.height()));
            assert!(
                out.data()
                    .iter()
                    .all(|v| v.is_finite() && (0.0..=1.0).contains(v)),
                "{opts:?}"
            );
        }
    }

    #[test]
    fn hostile_pixels_give_a_defined_result() {
        let bad = picture(40, 30, |x, y| match (x + y) % 5 {
            0 => [f32::NAN, 1.0, 1.0],
            1 => [f32::INFINITY, 0.0, 0.0],
            2 => [-5.0, 2.0, 1.0],
            3 => [1e30, 1e30, 1e30],
            _ => [0.01 * x as f32, 0.5, 2.0],
        });
        check_defined(&bad);
    }

    #[test]
    fn degenerate_sizes_and_black_pictures() {
        check_defined(&picture(1, 1, |_, _| [1.0, 1.0, 1.0]));
        check_defined(&picture(1, 57, |_, y| [y as f32, 1.0, 0.1]));
        check_defined(&picture(61, 1, |x, _| [0.001 * x as f32; 3]));
        check_defined(&picture(16, 16, |_, _| [0.0; 3]));
        let grey =
            Image::from_data(3, 2, Channels::Y, vec![0.0, 1.0, 10.0, 100.0, 1e3, 1e4]).unwrap();
        check_defined(&grey);
    }

    #[test]
    fn unusable_scale_and_display_are_errors() {
        let mut img = picture(4, 4, |_, _| [1.0; 3]);
        img.exposure = 0.0;
        assert!(histogram_adjust(&img, &Options::default(), &Display::default()).is_err());
        let img = picture(4, 4, |_, _| [1.0; 3]);
        let mut d = Display::default();
        d.range.ld_dyn = 1.0;
        assert!(histogram_adjust(&img, &Options::default(), &d).is_err());
    }

    #[test]
    fn window_office_keeps_both_sides_visible() {
        // Interior 1-30 cd/m², window 3000-10000 cd/m²: histogram adjustment shows the
        // interior above black and the window below white (§3, Fig. 4), where a
        // linear map clips one of them.
        let img = picture(200, 150, |x, y| {
            let l = if x > 130 && y < 80 {
                3000.0 + 50.0 * (x - 130) as f32 + 20.0 * y as f32
            } else {
                1.0 + ((x * 7 + y * 13) % 30) as f32
            };
            [l / 179.0; 3]
        });
        let (out, report) =
            histogram_adjust(&img, &Options::default(), &Display::default()).unwrap();
        assert!(report.map.is_some());
        let interior = out.rgb(20, 120)[1];
        let window = out.rgb(190, 10)[1];
        assert!(interior > 0.01 && interior < 0.5, "{interior}");
        assert!(window > 0.5 && window < 1.0, "{window}");
        // The paper's veil share is used unless the Radiance constants are asked for.
        assert_eq!(Options::default().constants.veil_share, 0.087);
        assert_eq!(Constants::RADIANCE.veil_share, 0.08);
    }
}
