//! Dual-modulation HDR display: a low-resolution array of white LEDs behind a
//! high-resolution colour LCD (seed App. G, Seetzen, Whitehead and Ward 2003; Seetzen
//! et al. 2004, "High dynamic range display systems", §3.3 image processing; the
//! iterative compensation of the LED point-spread function after Trentacoste et al.
//! 2007, "Photometric image processing for high dynamic range displays").
//!
//! The model, in normalised units where 1 is the display's peak (`led_peak` cd/m²):
//!
//! 1. **Target.** The picture in absolute cd/m² (Rec. 709 primaries), times `exposure`.
//!    A pixel whose largest channel exceeds the peak is scaled down to it, all channels
//!    by the same factor (brightness clips, hue stays); nothing below the peak changes.
//!    `t = target / led_peak`.
//! 2. **Square-root split.** The wanted backlight is `sqrt(t_Y)`, so each modulator
//!    carries half of the log range.
//! 3. **Downsampling to the LEDs.** Each LED's wanted value `b` is the mean of
//!    `sqrt(t_Y)` over the pixels nearest to it, raised to at least the largest `t_Y`
//!    there, so the brightest pixel can be reached with the LCD fully open.
//! 4. **PSF compensation.** The drives `d` are found so that the backlight at the LED
//!    centres, `A d` with `A_ji = scale · psf(|c_j − c_i|)`, matches `b`: projected
//!    Gauss–Seidel sweeps of `d_j ← clamp((b_j − Σ_{i≠j} A_ji d_i) / A_jj, 0, 1)`
//!    (coordinate descent on ½ dᵀAd − bᵀd within the LED range [0, 1]).
//! 5. **Backlight.** `B(x) = Σ_i d_i · scale · psf(|x − c_i|)` at pixel centres, where
//!    `scale` makes the all-on backlight's maximum over the picture 1.
//! 6. **LCD.** Transmittance wanted `T_c = t_c / B(x)`, clamped to `[1/C, 1]`, coded in
//!    `bits` with the panel's response `τ(v) = 1/C + (1 − 1/C) (v / v_max)^γ`, γ = 2.2
//!    (`v = round(v_max ((T − 1/C) / (1 − 1/C))^(1/γ))`).
//! 7. **Displayed image.** `L_c(x) = led_peak · B(x) · τ(v_c(x))`: leakage 1/C is part of τ.

use std::path::{Path, PathBuf};

use candela_image::io::{self, WriteSpec};
use candela_image::{Channels, Colorimetry, Image};
use rayon::prelude::*;
use serde::Serialize;

use crate::fidelity::{self, FidelityReport, Target, REC709_Y};
use crate::sim_error::{SimError, SimResult};

/// Gamma of the LCD's code-to-transmittance response.
pub const LCD_GAMMA: f64 = 2.2;

/// A Gaussian PSF is cut at this many standard deviations.
pub const GAUSSIAN_CUTOFF_SIGMAS: f64 = 4.0;

/// Columns of the `hex` layout when only `hex` is given.
pub const HEX_DEFAULT_COLUMNS: u32 = 32;

/// The arrangement of the LEDs (seed App. G Fig. 1: a grid, or hexagonal for closer
/// packing).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "lowercase")]
pub enum LayoutKind {
    /// Rows and columns.
    Grid,
    /// Rows alternately shifted left and right by a quarter of the column pitch.
    Hex,
}

/// Where the LEDs sit over the picture, in pixel coordinates (x right, y down, the
/// top-left pixel's centre at (0.5, 0.5)).
#[derive(Debug, Clone, Serialize)]
pub struct LedLayout {
    /// Grid or hexagonal.
    pub kind: LayoutKind,
    /// LEDs per row.
    pub columns: u32,
    /// Rows of LEDs.
    pub rows: u32,
    /// Distance between neighbouring columns and rows, pixels.
    pub pitch_px: [f64; 2],
    /// LED centres, row by row from the top, each row left to right (the order of the
    /// values in the LED file).
    pub positions_px: Vec<[f64; 2]>,
}

impl LedLayout {
    /// Parse `COLSxROWS` (grid), `hex` (hexagonal, 32 columns, rows spaced √3/2 of the
    /// column pitch) or `hexCOLSxROWS` for a `width` × `height` picture.
    pub fn parse(spec: &str, width: usize, height: usize) -> SimResult<LedLayout> {
        let bad = || {
            SimError::option(
                "--leds",
                spec,
                "give COLSxROWS (e.g. 32x18), hex or hexCOLSxROWS",
            )
        };
        let s = spec.trim().to_ascii_lowercase();
        let (kind, rest) = match s.strip_prefix("hex") {
            Some(r) => (LayoutKind::Hex, r),
            None => (LayoutKind::Grid, s.as_str()),
        };
        let (cols, rows) = if rest.is_empty() {
            if kind == LayoutKind::Grid {
                return Err(bad());
            }
            let cols = HEX_DEFAULT_COLUMNS.min(width as u32).max(1);
            let pitch = width as f64 / cols as f64;
            let rows = (height as f64 / (pitch * 3f64.sqrt() / 2.0))
                .round()
                .max(1.0);
            (cols, (rows as u32).min(height as u32))
        } else {
            let (c, r) = rest.split_once('x').ok_or_else(bad)?;
            (
                c.parse::<u32>().map_err(|_| bad())?,
                r.parse::<u32>().map_err(|_| bad())?,
            )
        };
        LedLayout::new(kind, cols, rows, width, height)
    }

    /// `columns` × `rows` LEDs of the given kind spread evenly over the picture.
    pub fn new(
        kind: LayoutKind,
        columns: u32,
        rows: u32,
        width: usize,
        height: usize,
    ) -> SimResult<LedLayout> {
        if columns == 0 || rows == 0 || columns as usize > width || rows as usize > height {
            return Err(SimError::option(
                "--leds",
                format!("{columns}x{rows}"),
                format!(
                    "between 1x1 and the picture's {width}x{height} (one pixel per LED at least)"
                ),
            ));
        }
        let pitch = [width as f64 / columns as f64, height as f64 / rows as f64];
        let mut positions_px = Vec::with_capacity(columns as usize * rows as usize);
        for r in 0..rows {
            let off = Self::offset(kind, r);
            for c in 0..columns {
                positions_px.push([(c as f64 + off) * pitch[0], (r as f64 + 0.5) * pitch[1]]);
            }
        }
        Ok(LedLayout {
            kind,
            columns,
            rows,
            pitch_px: pitch,
            positions_px,
        })
    }

    /// Column offset of row `r`, in column pitches.
    fn offset(kind: LayoutKind, r: u32) -> f64 {
        match kind {
            LayoutKind::Grid => 0.5,
            LayoutKind::Hex if r.is_multiple_of(2) => 0.25,
            LayoutKind::Hex => 0.75,
        }
    }

    /// Number of LEDs.
    pub fn len(&self) -> usize {
        self.positions_px.len()
    }

    /// Whether there are no LEDs (never, for a layout made by [`LedLayout::new`]).
    pub fn is_empty(&self) -> bool {
        self.positions_px.is_empty()
    }

    /// Geometric mean of the two pitches, pixels: the unit of PSF widths.
    pub fn mean_pitch(&self) -> f64 {
        (self.pitch_px[0] * self.pitch_px[1]).sqrt()
    }

    /// Index of the LED nearest to the point (x, y).
    pub fn nearest(&self, x: f64, y: f64) -> usize {
        let (cols, rows) = (self.columns as i64, self.rows as i64);
        let r0 = (y / self.pitch_px[1] - 0.5).round() as i64;
        let mut best = (f64::INFINITY, 0usize);
        for r in (r0 - 1).max(0)..=(r0 + 1).min(rows - 1) {
            let off = Self::offset(self.kind, r as u32);
            let c0 = (x / self.pitch_px[0] - off).round() as i64;
            for c in (c0 - 1).max(0)..=(c0 + 1).min(cols - 1) {
                let i = (r * cols + c) as usize;
                let p = self.positions_px[i];
                let d = (p[0] - x).powi(2) + (p[1] - y).powi(2);
                if d < best.0 {
                    best = (d, i);
                }
            }
        }
        best.1
    }
}

/// The shape of one LED's light on the LCD, as a function of distance.
#[derive(Debug, Clone, Serialize)]
#[serde(tag = "kind", rename_all = "lowercase")]
pub enum PsfShape {
    /// `exp(−r² / 2σ²)`.
    Gaussian {
        /// Standard deviation, pixels.
        sigma_px: f64,
    },
    /// A measured radial profile, linear between the samples, the first value below the
    /// first radius.
    Table {
        /// Radii, pixels, increasing.
        r_px: Vec<f64>,
        /// Relative intensity at each radius.
        value: Vec<f64>,
    },
}

/// An LED's point-spread function on the LCD: `scale · shape(r)` for `r ≤ radius_px`,
/// 0 beyond (Seetzen et al. 2004 §3.1: smooth, overlapping so that the all-on backlight
/// is nearly uniform).
#[derive(Debug, Clone, Serialize)]
pub struct Psf {
    /// The profile.
    #[serde(flatten)]
    pub shape: PsfShape,
    /// Support radius, pixels.
    pub radius_px: f64,
    /// Factor making the all-on backlight's maximum over the picture 1.
    pub scale: f64,
}

impl Psf {
    /// A Gaussian of `sigma` LED pitches (`--psf-sigma`), cut at 4σ.
    pub fn gaussian(sigma_pitches: f64, layout: &LedLayout) -> SimResult<Psf> {
        if !(sigma_pitches.is_finite() && sigma_pitches > 0.0 && sigma_pitches <= 100.0) {
            return Err(SimError::option(
                "--psf-sigma",
                sigma_pitches,
                "a positive number of LED pitches, at most 100",
            ));
        }
        let sigma_px = sigma_pitches * layout.mean_pitch();
        Ok(Psf {
            shape: PsfShape::Gaussian { sigma_px },
            radius_px: GAUSSIAN_CUTOFF_SIGMAS * sigma_px,
            scale: 1.0,
        })
    }

    /// A radial profile from a text file (`--psf FILE`): one `r value` pair per line,
    /// `r` in LED pitches from 0, strictly increasing, values finite and not negative,
    /// the first one positive; `#` starts a comment, commas count as spaces.
    pub fn from_file(path: &Path, layout: &LedLayout) -> SimResult<Psf> {
        let text = std::fs::read_to_string(path).map_err(|e| SimError::Io {
            path: path.to_path_buf(),
            source: e,
        })?;
        Psf::parse_table(&text, path, layout)
    }

    /// The profile table of [`Psf::from_file`] from its text (`path` for messages).
    pub fn parse_table(text: &str, path: &Path, layout: &LedLayout) -> SimResult<Psf> {
        let err = |line: usize, why: String| SimError::PsfFile {
            path: path.to_path_buf(),
            line,
            why,
        };
        let mut r = Vec::new();
        let mut value = Vec::new();
        for (i, raw) in text.lines().enumerate() {
            let line = raw.split('#').next().unwrap_or("").replace(',', " ");
            let fields: Vec<&str> = line.split_whitespace().collect();
            if fields.is_empty() {
                continue;
            }
            if fields.len() != 2 {
                return Err(err(
                    i + 1,
                    format!("expected two numbers 'r value', found {}", fields.len()),
                ));
            }
            let num = |s: &str| {
                s.parse::<f64>()
                    .ok()
                    .filter(|v| v.is_finite())
                    .ok_or_else(|| err(i + 1, format!("'{s}' is not a finite number")))
            };
            let (ri, vi) = (num(fields[0])?, num(fields[1])?);
            if ri < 0.0 {
                return Err(err(i + 1, format!("radius {ri} is negative")));
            }
            if vi < 0.0 {
                return Err(err(i + 1, format!("value {vi} is negative")));
            }
            if let Some(&last) = r.last() {
                if ri <= last {
                    return Err(err(
                        i + 1,
                        format!("radius {ri} does not increase (previous {last})"),
                    ));
                }
            }
            if r.len() >= 100_000 {
                return Err(err(i + 1, "more than 100000 samples".into()));
            }
            r.push(ri);
            value.push(vi);
        }
        if r.len() < 2 {
            return Err(err(
                0,
                "a PSF profile needs at least two 'r value' lines".into(),
            ));
        }
        if value[0] <= 0.0 {
            return Err(err(
                0,
                "the profile must be positive at its first radius".into(),
            ));
        }
        let pitch = layout.mean_pitch();
        let last = *r.last().unwrap_or(&0.0);
        if last * pitch > 1e5 {
            return Err(err(0, format!("radius {last} pitches is absurdly large")));
        }
        let r_px: Vec<f64> = r.iter().map(|v| v * pitch).collect();
        Ok(Psf {
            radius_px: last * pitch,
            shape: PsfShape::Table { r_px, value },
            scale: 1.0,
        })
    }

    /// The unscaled profile at squared distance `r2` (pixels²).
    #[inline]
    pub fn profile_sq(&self, r2: f64) -> f64 {
        if r2 > self.radius_px * self.radius_px {
            return 0.0;
        }
        match &self.shape {
            PsfShape::Gaussian { sigma_px } => (-r2 / (2.0 * sigma_px * sigma_px)).exp(),
            PsfShape::Table { r_px, value } => {
                let r = r2.sqrt();
                if r <= r_px[0] {
                    return value[0];
                }
                let k = r_px.partition_point(|&x| x < r);
                if k >= r_px.len() {
                    return *value.last().unwrap_or(&0.0);
                }
                let (r0, r1) = (r_px[k - 1], r_px[k]);
                let f = (r - r0) / (r1 - r0);
                value[k - 1] + f * (value[k] - value[k - 1])
            }
        }
    }
}

/// Sum of `scale · psf` of the LEDs at each pixel centre, weighted by `drive` (one value
/// per LED in layout order): the backlight, 1 = the display's peak. Rows in parallel,
/// each LED adding its light over the span of the row within its support.
pub fn backlight(
    layout: &LedLayout,
    psf: &Psf,
    drive: &[f64],
    width: usize,
    height: usize,
) -> Vec<f32> {
    let mut out = vec![0f32; width * height];
    let rr = psf.radius_px;
    out.par_chunks_mut(width).enumerate().for_each(|(y, row)| {
        let yc = y as f64 + 0.5;
        for (i, p) in layout.positions_px.iter().enumerate() {
            let d = drive[i];
            let dy = yc - p[1];
            if d == 0.0 || dy.abs() > rr {
                continue;
            }
            let half = (rr * rr - dy * dy).max(0.0).sqrt();
            let x0 = (p[0] - half - 0.5).ceil().max(0.0) as usize;
            let x1 = (p[0] + half - 0.5).floor().min(width as f64 - 1.0);
            if x1 < 0.0 {
                continue;
            }
            let w = d * psf.scale;
            for (x, o) in row.iter_mut().enumerate().take(x1 as usize + 1).skip(x0) {
                let dx = x as f64 + 0.5 - p[0];
                *o += (w * psf.profile_sq(dx * dx + dy * dy)) as f32;
            }
        }
    });
    out
}

/// Set `psf.scale` so that all LEDs at full drive give a backlight whose maximum over
/// the picture's pixel centres is 1.
pub fn normalise_psf(layout: &LedLayout, psf: &mut Psf, width: usize, height: usize) {
    psf.scale = 1.0;
    let full = backlight(layout, psf, &vec![1.0; layout.len()], width, height);
    let max = full.iter().fold(0f32, |a, &b| a.max(b)) as f64;
    psf.scale = if max > 0.0 { 1.0 / max } else { 1.0 };
}

/// Wanted LED values from the normalised target luminance `t` (1 = peak): the mean of
/// `sqrt(t)` over the pixels nearest to each LED, at least the largest `t` there (steps
/// 2 and 3 of the module's model).
pub fn downsample(layout: &LedLayout, t: &[f32], width: usize) -> Vec<f64> {
    let n = layout.len();
    #[derive(Clone)]
    struct Acc {
        sum: Vec<f64>,
        count: Vec<u64>,
        max: Vec<f32>,
    }
    let new = || Acc {
        sum: vec![0.0; n],
        count: vec![0; n],
        max: vec![0.0; n],
    };
    let acc = t
        .par_chunks(width)
        .enumerate()
        .fold(new, |mut a, (y, row)| {
            let yc = y as f64 + 0.5;
            for (x, &v) in row.iter().enumerate() {
                let i = layout.nearest(x as f64 + 0.5, yc);
                a.sum[i] += (v as f64).sqrt();
                a.count[i] += 1;
                a.max[i] = a.max[i].max(v);
            }
            a
        })
        .reduce(new, |mut a, b| {
            for i in 0..n {
                a.sum[i] += b.sum[i];
                a.count[i] += b.count[i];
                a.max[i] = a.max[i].max(b.max[i]);
            }
            a
        });
    (0..n)
        .map(|i| {
            if acc.count[i] == 0 {
                // No pixel is nearest to it: take the pixel under its centre.
                let p = layout.positions_px[i];
                let x = (p[0] as usize).min(width - 1);
                let y = (p[1] as usize).min(t.len() / width - 1);
                let v = t[y * width + x] as f64;
                v.sqrt().max(v)
            } else {
                (acc.sum[i] / acc.count[i] as f64).max(acc.max[i] as f64)
            }
        })
        .collect()
}

/// LED drives whose backlight at the LED centres matches `wanted` (step 4): `iterations`
/// projected Gauss–Seidel sweeps from `clamp(wanted, 0, 1)`, stopping early when no
/// drive moves by more than 1e-7. 0 iterations: the clamped wanted values themselves.
pub fn compensate(layout: &LedLayout, psf: &Psf, wanted: &[f64], iterations: usize) -> Vec<f64> {
    let n = layout.len();
    let mut d: Vec<f64> = wanted.iter().map(|&b| b.clamp(0.0, 1.0)).collect();
    if iterations == 0 {
        return d;
    }
    // Neighbours within the PSF's support, with their coupling A_ji.
    let rr = psf.radius_px;
    let neighbours: Vec<Vec<(usize, f64)>> = (0..n)
        .into_par_iter()
        .map(|j| {
            let pj = layout.positions_px[j];
            layout
                .positions_px
                .iter()
                .enumerate()
                .filter_map(|(i, pi)| {
                    let (dx, dy) = (pi[0] - pj[0], pi[1] - pj[1]);
                    if dx.abs() > rr || dy.abs() > rr {
                        return None;
                    }
                    let a = psf.scale * psf.profile_sq(dx * dx + dy * dy);
                    (a > 0.0).then_some((i, a))
                })
                .collect()
        })
        .collect();
    let diag: Vec<f64> = (0..n)
        .map(|j| {
            neighbours[j]
                .iter()
                .find(|(i, _)| *i == j)
                .map_or(0.0, |&(_, a)| a)
        })
        .collect();
    for _ in 0..iterations {
        let mut moved = 0f64;
        for j in 0..n {
            if diag[j] <= 0.0 {
                continue;
            }
            let others: f64 = neighbours[j]
                .iter()
                .filter(|(i, _)| *i != j)
                .map(|&(i, a)| a * d[i])
                .sum();
            let new = ((wanted[j] - others) / diag[j]).clamp(0.0, 1.0);
            moved = moved.max((new - d[j]).abs());
            d[j] = new;
        }
        if moved < 1e-7 {
            break;
        }
    }
    d
}

/// The LCD panel: code depth, contrast and response (step 6).
#[derive(Debug, Clone, Copy, Serialize)]
pub struct Lcd {
    /// Bits per code (8 or 10).
    pub bits: u32,
    /// Full-open over closed transmittance.
    pub contrast: f64,
    /// Exponent of the code-to-transmittance response.
    pub gamma: f64,
}

impl Lcd {
    /// A panel of `bits` (8 or 10) and `contrast` (above 1, at most 10^7).
    pub fn new(bits: u32, contrast: f64) -> SimResult<Lcd> {
        if bits != 8 && bits != 10 {
            return Err(SimError::option("--lcd-bits", bits, "8 or 10"));
        }
        if !(contrast.is_finite() && contrast > 1.0 && contrast <= 1e7) {
            return Err(SimError::option(
                "--lcd-contrast",
                contrast,
                "a number above 1 (full-open over closed), at most 1e7",
            ));
        }
        Ok(Lcd {
            bits,
            contrast,
            gamma: LCD_GAMMA,
        })
    }

    /// Largest code.
    pub fn max_code(&self) -> u16 {
        ((1u32 << self.bits) - 1) as u16
    }

    /// The code whose transmittance is nearest (in the coded domain) to `t`, clamped
    /// to the panel's range `[1/C, 1]`.
    #[inline]
    pub fn code(&self, t: f64) -> u16 {
        let leak = 1.0 / self.contrast;
        let t = if t.is_nan() { leak } else { t.clamp(leak, 1.0) };
        let f = ((t - leak) / (1.0 - leak)).powf(1.0 / self.gamma);
        (f * self.max_code() as f64).round() as u16
    }

    /// Transmittance of a code, leakage included: `1/C + (1 − 1/C) (v / v_max)^γ`.
    #[inline]
    pub fn transmittance(&self, v: u16) -> f64 {
        let leak = 1.0 / self.contrast;
        leak + (1.0 - leak) * (v as f64 / self.max_code() as f64).powf(self.gamma)
    }
}

/// What the LCD divides the target by.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "lowercase")]
pub enum LcdCompensation {
    /// The simulated backlight, the LEDs' PSFs summed (the seed's blur correction).
    Psf,
    /// The drive of the nearest LED, as if each LED lit only its own cell (no blur
    /// correction; for comparison).
    None,
}

/// All settings of a dual-modulation display.
#[derive(Debug, Clone)]
pub struct DualParams {
    /// LED layout specification ([`LedLayout::parse`]).
    pub leds: String,
    /// Gaussian PSF width in LED pitches, used when `psf_file` is absent.
    pub psf_sigma: f64,
    /// Measured PSF profile ([`Psf::from_file`]).
    pub psf_file: Option<PathBuf>,
    /// Peak luminance: all LEDs full, LCD open, cd/m².
    pub led_peak: f64,
    /// LCD contrast.
    pub lcd_contrast: f64,
    /// LCD bits.
    pub lcd_bits: u32,
    /// Factor applied to the picture's cd/m² before it is clipped to the peak.
    pub exposure: f64,
    /// Gauss–Seidel sweeps of the LED compensation.
    pub led_iterations: usize,
    /// What the LCD divides by.
    pub lcd_compensation: LcdCompensation,
}

impl Default for DualParams {
    fn default() -> Self {
        DualParams {
            leds: "32x18".into(),
            psf_sigma: 0.6,
            psf_file: None,
            led_peak: 4000.0,
            lcd_contrast: 1000.0,
            lcd_bits: 8,
            exposure: 1.0,
            led_iterations: 20,
            lcd_compensation: LcdCompensation::Psf,
        }
    }
}

/// The result of [`simulate`]: drives, LCD codes, displayed image and report.
#[derive(Debug, Clone)]
pub struct DualResult {
    /// Width and height of the picture.
    pub width: usize,
    /// Height of the picture.
    pub height: usize,
    /// LED positions.
    pub layout: LedLayout,
    /// The PSF, normalised.
    pub psf: Psf,
    /// The panel.
    pub lcd: Lcd,
    /// Peak luminance, cd/m².
    pub led_peak: f64,
    /// Exposure applied to the picture.
    pub exposure: f64,
    /// Sweeps of the LED compensation.
    pub led_iterations: usize,
    /// What the LCD divided by.
    pub lcd_compensation: LcdCompensation,
    /// LED drives, 0..1, layout order.
    pub drive: Vec<f64>,
    /// Backlight per pixel, 1 = peak.
    pub backlight: Vec<f32>,
    /// LCD codes, R, G, B per pixel.
    pub lcd_codes: Vec<u16>,
    /// Displayed R, G, B, cd/m².
    pub sim: Vec<f32>,
    /// Share of pixels whose target was over the peak and clipped to it.
    pub peak_clipped_share: f64,
    /// Simulated against target (after exposure and the peak clip).
    pub report: FidelityReport,
}

/// Simulate the display showing `img` (steps 1–7 of the module's model).
pub fn simulate(img: &Image, params: &DualParams) -> SimResult<DualResult> {
    if !(params.led_peak.is_finite() && params.led_peak > 0.0 && params.led_peak <= 1e9) {
        return Err(SimError::option(
            "--led-peak",
            params.led_peak,
            "a positive luminance in cd/m², at most 1e9",
        ));
    }
    if !(params.exposure.is_finite() && params.exposure > 0.0) {
        return Err(SimError::option(
            "--exposure",
            params.exposure,
            "a positive factor",
        ));
    }
    if params.led_iterations > 10_000 {
        return Err(SimError::option(
            "--led-iterations",
            params.led_iterations,
            "0 to 10000",
        ));
    }
    let lcd = Lcd::new(params.lcd_bits, params.lcd_contrast)?;
    let target = Target::from_image(img)?;
    let (w, h) = (target.width, target.height);
    let layout = LedLayout::parse(&params.leds, w, h)?;
    let mut psf = match &params.psf_file {
        Some(p) => Psf::from_file(p, &layout)?,
        None => Psf::gaussian(params.psf_sigma, &layout)?,
    };
    normalise_psf(&layout, &mut psf, w, h);
    let peak = params.led_peak;

    // Step 1: exposure and the peak clip, normalised to the peak.
    let k = params.exposure;
    let mut t = target.rgb;
    let peak_clipped: usize = t
        .par_chunks_mut(3)
        .map(|p| {
            let m = p.iter().fold(0f32, |a, &b| a.max(b)) as f64 * k;
            let f = if m > peak { peak / m } else { 1.0 } * k / peak;
            p.iter_mut().for_each(|v| *v = (*v as f64 * f) as f32);
            usize::from(m > peak)
        })
        .sum();
    let ty = fidelity::luminance(&t);

    // Steps 2–5.
    let wanted = downsample(&layout, &ty, w);
    let drive = compensate(&layout, &psf, &wanted, params.led_iterations);
    let back = backlight(&layout, &psf, &drive, w, h);

    // Steps 6–7.
    let mut codes = vec![0u16; w * h * 3];
    let mut sim = vec![0f32; w * h * 3];
    let leak = 1.0 / lcd.contrast;
    let (clipped, raised) = codes
        .par_chunks_mut(w * 3)
        .zip(sim.par_chunks_mut(w * 3))
        .enumerate()
        .map(|(y, (crow, srow))| {
            let (mut clipped, mut raised) = (0usize, 0usize);
            for x in 0..w {
                let i = y * w + x;
                let divisor = match params.lcd_compensation {
                    LcdCompensation::Psf => back[i] as f64,
                    LcdCompensation::None => drive[layout.nearest(x as f64 + 0.5, y as f64 + 0.5)],
                };
                let wanted_y = ty[i] as f64;
                let need = if divisor > 0.0 {
                    wanted_y / divisor
                } else if wanted_y > 0.0 {
                    f64::INFINITY
                } else {
                    0.0
                };
                clipped += usize::from(need > 1.0 + 1e-6);
                raised += usize::from(need < leak);
                for c in 0..3 {
                    let tc = t[i * 3 + c] as f64;
                    let want = if divisor > 0.0 {
                        tc / divisor
                    } else if tc > 0.0 {
                        1.0
                    } else {
                        0.0
                    };
                    let v = lcd.code(want);
                    crow[x * 3 + c] = v;
                    srow[x * 3 + c] = (peak * back[i] as f64 * lcd.transmittance(v)) as f32;
                }
            }
            (clipped, raised)
        })
        .reduce(|| (0, 0), |a, b| (a.0 + b.0, a.1 + b.1));

    let target_cd: Vec<f32> = ty.par_iter().map(|&v| (v as f64 * peak) as f32).collect();
    let sim_y = fidelity::luminance(&sim);
    let halo = psf.radius_px.ceil().max(1.0) as usize;
    let report = fidelity::report(&target_cd, &sim_y, w, h, halo, clipped, raised);
    Ok(DualResult {
        width: w,
        height: h,
        layout,
        psf,
        lcd,
        led_peak: peak,
        exposure: k,
        led_iterations: params.led_iterations,
        lcd_compensation: params.lcd_compensation,
        drive,
        backlight: back,
        lcd_codes: codes,
        sim,
        peak_clipped_share: peak_clipped as f64 / (w * h) as f64,
        report,
    })
}

/// The files [`DualResult::write`] writes for `PREFIX`.
#[derive(Debug, Clone)]
pub struct DualFiles {
    /// `PREFIX_led.pfm`: one grey value per LED, `rows` × `columns`.
    pub led: PathBuf,
    /// `PREFIX_lcd.png`: the LCD codes, RGB, 8-bit, or 16-bit holding 10-bit codes × 64.
    pub lcd: PathBuf,
    /// `PREFIX_sim.hdr`: the displayed image (Rec. 709, Radiance units: cd/m² / 179).
    pub sim: PathBuf,
    /// `PREFIX.json`: the display model and the error report.
    pub json: PathBuf,
}

#[derive(Serialize)]
struct DualJson<'a> {
    model: &'static str,
    input: String,
    width: usize,
    height: usize,
    target: TargetJson,
    leds: LedsJson<'a>,
    psf: &'a Psf,
    backlight: &'static str,
    lcd: LcdJson,
    sim: SimJson,
    report: &'a FidelityReport,
    peak_clipped_share: f64,
}

#[derive(Serialize)]
struct TargetJson {
    exposure: f64,
    peak_cd_m2: f64,
    primaries: &'static str,
    luminance_weights: [f64; 3],
    rule: &'static str,
}

#[derive(Serialize)]
struct LedsJson<'a> {
    #[serde(flatten)]
    layout: &'a LedLayout,
    count: usize,
    drive_range: [f64; 2],
    file: String,
    file_rows: &'static str,
    wanted: &'static str,
    compensation_iterations: usize,
}

#[derive(Serialize)]
struct LcdJson {
    #[serde(flatten)]
    lcd: Lcd,
    leakage: f64,
    file: String,
    png_bits: u32,
    png_code_shift: u32,
    transmittance: &'static str,
    divides_by: LcdCompensation,
}

#[derive(Serialize)]
struct SimJson {
    file: String,
    formula: &'static str,
    values: &'static str,
}

impl DualResult {
    /// Displayed luminance per pixel, cd/m².
    pub fn sim_luminance(&self) -> Vec<f32> {
        fidelity::luminance(&self.sim)
    }

    /// Write `PREFIX_led.pfm`, `PREFIX_lcd.png`, `PREFIX_sim.hdr` and `PREFIX.json`
    /// (each atomically); `input` names the picture in the JSON, `header` lines go into
    /// the Radiance picture.
    pub fn write(&self, prefix: &Path, input: &str, header: &[String]) -> SimResult<DualFiles> {
        let files = DualFiles {
            led: fidelity::prefixed(prefix, "_led.pfm"),
            lcd: fidelity::prefixed(prefix, "_lcd.png"),
            sim: fidelity::prefixed(prefix, "_sim.hdr"),
            json: fidelity::prefixed(prefix, ".json"),
        };
        let mut led = Image::from_data(
            self.layout.columns,
            self.layout.rows,
            Channels::Y,
            self.drive.iter().map(|&d| d as f32).collect(),
        )?;
        led.photometric_scale = 1.0;
        io::write(
            &files.led,
            &led,
            &WriteSpec::for_path(&files.led, None, None)?,
        )?;

        let (bits16, shift, sbit) = if self.lcd.bits > 8 {
            (true, 16 - self.lcd.bits, Some(self.lcd.bits as u8))
        } else {
            (false, 0, None)
        };
        let png_codes: Vec<u16> = self.lcd_codes.par_iter().map(|&c| c << shift).collect();
        fidelity::write_png_codes(
            &files.lcd,
            self.width,
            self.height,
            3,
            &png_codes,
            bits16,
            sbit,
        )?;

        let scale = candela_image::image::RADIANCE_SCALE;
        let mut sim = Image::from_data(
            self.width as u32,
            self.height as u32,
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
        let json = DualJson {
            model: "dual-modulation LED/LCD display (seed App. G; Seetzen et al. 2004)",
            input: input.to_string(),
            width: self.width,
            height: self.height,
            target: TargetJson {
                exposure: self.exposure,
                peak_cd_m2: self.led_peak,
                primaries: "Rec. 709 / sRGB, D65 (input converted with Bradford adaptation)",
                luminance_weights: REC709_Y,
                rule: "cd/m² x exposure; a pixel whose largest channel exceeds peak_cd_m2 is scaled down to it, all channels by one factor",
            },
            leds: LedsJson {
                layout: &self.layout,
                count: self.layout.len(),
                drive_range: [0.0, 1.0],
                file: name(&files.led),
                file_rows: "PFM grey, columns x rows; PFM stores the bottom row first, so the file's last row is the top LED row (positions_px order: top row first)",
                wanted: "mean of sqrt(t_Y) over the pixels nearest each LED, at least max t_Y there (t = target / peak)",
                compensation_iterations: self.led_iterations,
            },
            psf: &self.psf,
            backlight: "B(x) = sum_i drive_i * scale * psf(|x - c_i|), psf 0 beyond radius_px; x at pixel centres (col + 0.5, row + 0.5); 1 = peak_cd_m2",
            lcd: LcdJson {
                lcd: self.lcd,
                leakage: 1.0 / self.lcd.contrast,
                file: name(&files.lcd),
                png_bits: if bits16 { 16 } else { 8 },
                png_code_shift: shift,
                transmittance: "tau(v) = 1/contrast + (1 - 1/contrast) * (v / (2^bits - 1))^gamma, v = png_value >> png_code_shift",
                divides_by: self.lcd_compensation,
            },
            sim: SimJson {
                file: name(&files.sim),
                formula: "L_c(x) = peak_cd_m2 * B(x) * tau(v_c(x))",
                values: "Radiance RGBE, Rec. 709 primaries, pixel value = cd/m² / 179",
            },
            report: &self.report,
            peak_clipped_share: self.peak_clipped_share,
        };
        fidelity::write_json(&files.json, &json)?;
        Ok(files)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn image_from_luminance(w: usize, h: usize, f: impl Fn(usize, usize) -> f32) -> Image {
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
    fn layouts_place_leds_and_find_the_nearest() {
        let g = LedLayout::parse("4x2", 40, 20).unwrap();
        assert_eq!(g.len(), 8);
        assert_eq!(g.positions_px[0], [5.0, 5.0]);
        assert_eq!(g.positions_px[7], [35.0, 15.0]);
        assert_eq!(g.nearest(0.5, 0.5), 0);
        assert_eq!(g.nearest(39.5, 19.5), 7);
        assert_eq!(g.nearest(14.9, 9.9), 1);
        let hx = LedLayout::parse("hex", 320, 180).unwrap();
        assert_eq!(hx.kind, LayoutKind::Hex);
        assert_eq!(hx.columns, 32);
        assert_eq!(hx.rows, 21); // 180 / (10 · √3 / 2) = 20.8
        assert_eq!(hx.positions_px[0][0], 2.5);
        assert_eq!(hx.positions_px[32][0], 7.5);
        // Brute-force nearest over the whole hex layout.
        for &(x, y) in &[(0.5, 0.5), (100.3, 77.7), (319.5, 179.5), (6.0, 9.0)] {
            let want = (0..hx.len())
                .min_by(|&a, &b| {
                    let da =
                        (hx.positions_px[a][0] - x).powi(2) + (hx.positions_px[a][1] - y).powi(2);
                    let db =
                        (hx.positions_px[b][0] - x).powi(2) + (hx.positions_px[b][1] - y).powi(2);
                    da.total_cmp(&db)
                })
                .unwrap();
            assert_eq!(hx.nearest(x, y), want, "{x},{y}");
        }
        for bad in ["", "32", "0x4", "axb", "hex0x3", "100x2"] {
            assert!(LedLayout::parse(bad, 40, 20).is_err(), "{bad}");
        }
    }

    #[test]
    fn psf_table_parses_and_interpolates() {
        let l = LedLayout::parse("4x4", 40, 40).unwrap();
        let p =
            Psf::parse_table("# r v\n0 1\n1, 0.5\n2 0 # end\n", Path::new("p.txt"), &l).unwrap();
        assert_eq!(p.radius_px, 20.0);
        assert!((p.profile_sq(5.0 * 5.0) - 0.75).abs() < 1e-12);
        assert!((p.profile_sq(15.0 * 15.0) - 0.25).abs() < 1e-12);
        assert_eq!(p.profile_sq(21.0 * 21.0), 0.0);
        for (text, line) in [
            ("0 1\n1\n", 2),
            ("0 1\n1 x\n", 2),
            ("0 1\n0 0.5\n", 2),
            ("0 1\n-1 0.5\n", 2),
            ("0 1\n1 -0.5\n", 2),
            ("0 1\n", 0),
            ("0 0\n1 1\n", 0),
            ("0 1\n1 nan\n", 2),
        ] {
            match Psf::parse_table(text, Path::new("p.txt"), &l) {
                Err(SimError::PsfFile {
                    line: got,
                    ref path,
                    ..
                }) => {
                    assert_eq!(got, line, "{text:?}");
                    assert_eq!(path, Path::new("p.txt"));
                }
                other => panic!("{text:?}: {other:?}"),
            }
        }
        assert!(Psf::gaussian(0.0, &l).is_err());
        assert!(Psf::gaussian(f64::NAN, &l).is_err());
        assert!(Psf::gaussian(-1.0, &l).is_err());
    }

    #[test]
    fn backlight_sums_psfs_and_normalises_to_one() {
        let (w, h) = (64, 32);
        let l = LedLayout::parse("8x4", w, h).unwrap();
        let mut p = Psf::gaussian(0.6, &l).unwrap();
        normalise_psf(&l, &mut p, w, h);
        let full = backlight(&l, &p, &vec![1.0; l.len()], w, h);
        let max = full.iter().fold(0f32, |a, &b| a.max(b));
        assert!((max - 1.0).abs() < 1e-6);
        // Nearly uniform in the interior (ripple of overlapping Gaussians).
        let mid = full[16 * w + 32];
        assert!(mid > 0.97, "{mid}");
        // One LED: the brute-force sum at a few pixels.
        let mut d = vec![0.0; l.len()];
        d[9] = 0.5;
        let b = backlight(&l, &p, &d, w, h);
        let c = l.positions_px[9];
        let sigma = 0.6 * 8.0;
        for &(x, y) in &[(12usize, 12usize), (20, 3), (0, 31), (40, 20)] {
            let r2 = (x as f64 + 0.5 - c[0]).powi(2) + (y as f64 + 0.5 - c[1]).powi(2);
            let want = if r2 <= (4.0 * sigma) * (4.0 * sigma) {
                0.5 * p.scale * (-r2 / (2.0 * sigma * sigma)).exp()
            } else {
                0.0
            };
            assert!((b[y * w + x] as f64 - want).abs() < 1e-6, "{x},{y}");
        }
    }

    #[test]
    fn downsample_takes_the_sqrt_mean_and_guards_highlights() {
        let (w, h) = (8, 4);
        let l = LedLayout::parse("2x1", w, h).unwrap();
        let mut t = vec![0.04f32; w * h];
        t[0] = 0.64; // left cell: one bright pixel
        let b = downsample(&l, &t, w);
        let mean_left = (15.0 * 0.2 + 0.8) / 16.0;
        assert!((b[0] - 0.64f64.max(mean_left)).abs() < 1e-6, "{}", b[0]);
        assert!((b[1] - 0.2).abs() < 1e-6, "{}", b[1]);
    }

    #[test]
    fn compensation_reaches_the_wanted_backlight_at_the_leds() {
        let (w, h) = (96, 64);
        let l = LedLayout::parse("6x4", w, h).unwrap();
        let mut p = Psf::gaussian(0.5, &l).unwrap();
        normalise_psf(&l, &mut p, w, h);
        let wanted: Vec<f64> = (0..l.len())
            .map(|i| if i % 6 < 3 { 0.5 } else { 0.3 })
            .collect();
        let raw = compensate(&l, &p, &wanted, 0);
        let comp = compensate(&l, &p, &wanted, 200);
        let at_leds = |d: &[f64]| {
            let b = backlight(&l, &p, d, w, h);
            l.positions_px
                .iter()
                .map(|c| b[(c[1] as usize) * w + c[0] as usize] as f64)
                .collect::<Vec<_>>()
        };
        let err = |d: &[f64]| {
            at_leds(d)
                .iter()
                .zip(&wanted)
                .map(|(a, b)| (a - b).abs())
                .fold(0.0, f64::max)
        };
        let (e_raw, e_comp) = (err(&raw), err(&comp));
        assert!(e_comp < 0.02, "compensated error {e_comp}");
        assert!(e_raw > 3.0 * e_comp, "raw {e_raw} compensated {e_comp}");
        assert!(comp.iter().all(|&d| (0.0..=1.0).contains(&d)));
        // Unreachable wishes clamp to the LED range.
        let hot = compensate(&l, &p, &vec![5.0; l.len()], 50);
        assert!(hot.iter().all(|&d| d == 1.0));
    }

    #[test]
    fn lcd_codes_round_trip_and_clamp() {
        let lcd = Lcd::new(8, 1000.0).unwrap();
        assert_eq!(lcd.code(1.0), 255);
        assert_eq!(lcd.code(2.0), 255);
        assert_eq!(lcd.code(0.0), 0);
        assert_eq!(lcd.code(f64::NAN), 0);
        assert!((lcd.transmittance(0) - 0.001).abs() < 1e-15);
        assert_eq!(lcd.transmittance(255), 1.0);
        for v in [1u16, 17, 128, 254] {
            assert_eq!(lcd.code(lcd.transmittance(v)), v);
        }
        let ten = Lcd::new(10, 500.0).unwrap();
        assert_eq!(ten.max_code(), 1023);
        assert!(Lcd::new(12, 1000.0).is_err());
        assert!(Lcd::new(8, 1.0).is_err());
        assert!(Lcd::new(8, f64::NAN).is_err());
        assert!(Lcd::new(8, -5.0).is_err());
    }

    #[test]
    fn simulation_matches_its_target_away_from_edges_and_compensation_matters() {
        // A bright square on a dim background, 10^3 : 1.
        let (w, h) = (128, 72);
        let img = image_from_luminance(w, h, |x, y| {
            if (40..72).contains(&x) && (20..44).contains(&y) {
                2000.0
            } else {
                2.0
            }
        });
        let p = DualParams {
            leds: "16x9".into(),
            ..Default::default()
        };
        let r = simulate(&img, &p).unwrap();
        assert_eq!(r.peak_clipped_share, 0.0);
        // Flat regions come back within the LCD's 8-bit step.
        let sim_y = r.sim_luminance();
        for &(x, y) in &[(5usize, 5usize), (120, 65), (56, 32)] {
            let t = if (40..72).contains(&x) && (20..44).contains(&y) {
                2000.0
            } else {
                2.0
            };
            let s = sim_y[y * w + x] as f64;
            assert!((s / t - 1.0).abs() < 0.03, "{x},{y}: {s} vs {t}");
        }
        // The displayed image is peak × B × τ(code).
        let i = 30 * w + 50;
        let want = 4000.0 * r.backlight[i] as f64 * r.lcd.transmittance(r.lcd_codes[i * 3]);
        assert!((r.sim[i * 3] as f64 - want).abs() < 1e-3 * want);
        let none = simulate(
            &img,
            &DualParams {
                lcd_compensation: LcdCompensation::None,
                ..p.clone()
            },
        )
        .unwrap();
        assert!(
            none.report.log_rms > 3.0 * r.report.log_rms,
            "without {} with {}",
            none.report.log_rms,
            r.report.log_rms
        );
        assert!(none.report.jnd_share > 2.0 * r.report.jnd_share);
    }

    #[test]
    fn highlights_over_the_peak_clip_and_bad_options_are_refused() {
        let img = image_from_luminance(64, 36, |x, _| if x < 8 { 1e5 } else { 100.0 });
        let r = simulate(&img, &DualParams::default()).unwrap();
        assert!((r.peak_clipped_share - 0.125).abs() < 1e-12);
        assert!(r.report.target_max_cd_m2 <= 4000.0 * (1.0 + 1e-6));
        for p in [
            DualParams {
                led_peak: 0.0,
                ..Default::default()
            },
            DualParams {
                led_peak: f64::NAN,
                ..Default::default()
            },
            DualParams {
                lcd_contrast: 0.5,
                ..Default::default()
            },
            DualParams {
                lcd_bits: 9,
                ..Default::default()
            },
            DualParams {
                psf_sigma: -1.0,
                ..Default::default()
            },
            DualParams {
                exposure: 0.0,
                ..Default::default()
            },
            DualParams {
                leds: "1000x2".into(),
                ..Default::default()
            },
            DualParams {
                psf_file: Some("/nonexistent/psf.txt".into()),
                ..Default::default()
            },
        ] {
            assert!(simulate(&img, &p).is_err(), "{p:?}");
        }
    }

    #[test]
    fn written_files_describe_the_simulation() {
        let dir = std::env::temp_dir().join(format!("candela-dual-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let img = image_from_luminance(48, 27, |x, y| 1.0 + (x * y) as f32 * 3.0);
        for bits in [8, 10] {
            let r = simulate(
                &img,
                &DualParams {
                    leds: "hex8x5".into(),
                    lcd_bits: bits,
                    ..Default::default()
                },
            )
            .unwrap();
            let files = r.write(&dir.join(format!("t{bits}")), "test", &[]).unwrap();
            let led = io::read(&files.led).unwrap().image;
            assert_eq!((led.width(), led.height()), (8, 5));
            assert_eq!(led.data()[9] as f64, r.drive[9] as f32 as f64);
            let sim = io::read(&files.sim).unwrap().image;
            let lum = sim.luminance_values().unwrap();
            let k = sim.cd_per_unit();
            let want = r.sim_luminance();
            for i in [0usize, 500, 48 * 27 - 1] {
                assert!((lum[i] * k / want[i] as f64 - 1.0).abs() < 0.01, "{i}");
            }
            let json: serde_json::Value =
                serde_json::from_slice(&std::fs::read(&files.json).unwrap()).unwrap();
            assert_eq!(json["leds"]["count"], 40);
            assert_eq!(json["lcd"]["bits"], bits);
            assert_eq!(json["lcd"]["png_code_shift"], if bits == 8 { 0 } else { 6 });
            assert_eq!(json["psf"]["kind"], "gaussian");
            assert!(json["report"]["log_rms"].as_f64().unwrap() >= 0.0);
        }
        std::fs::remove_dir_all(&dir).ok();
    }
}
