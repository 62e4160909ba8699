//! Colour calibration of a camera from a photographed Macbeth ColorChecker (the classic
//! 24-patch chart, 6 × 4), after the seed's course notes "Measurement" (App. A) and
//! Radiance's `macbethcal`.
//!
//! The chart is located by its four outer corners in Radiance picture coordinates
//! (x to the right, y up from the bottom row, as `macbethcal -p` takes them). A
//! projective map of the unit square onto that quadrilateral (Heckbert 1989,
//! "Fundamentals of texture mapping", square-to-quad) places the 6 × 4 grid; the inner
//! half of each patch is averaged robustly ([`sample`]: clipped pixels dropped, then
//! pixels further than four robust standard deviations from the per-channel median).
//!
//! The correction ([`fit`]) has `macbethcal`'s form, so that its `.cal` file works with
//! `pcomb -f`: a piecewise-linear tone curve per channel through the six neutral
//! patches (extended linearly past both ends), then a 3 × 3 matrix. `macbethcal` maps
//! each channel's neutral patches onto their reference values and fits the matrix by
//! least squares; by default the curves here are tied to the matrix instead (outputs
//! M⁻¹ · reference grey, [`CurveModel::Consistent`]) so every neutral patch comes out
//! exact, and the least-squares matrix is refined by Levenberg–Marquardt on the
//! CIEDE2000 differences of all usable patches, so the error it minimises is the one
//! people see.
//!
//! References ([`references`]) are the N. Ohta spectral reflectances of
//! [`candela_color::colorchecker`] integrated with the CIE 1931 observer under a chosen
//! illuminant, adapted (Bradford) to the white of the working RGB space when the two
//! whites differ, or a measured table of 24 CIE xyY values ([`parse_xyy_table`]).

use candela_color::chromaticity::{xyy_to_xyz, xyz_to_lab};
use candela_color::delta_e::ciede2000;
use candela_color::{colorchecker, Cat, Mat3, Observer, RgbSpace, Spectrum};
use candela_image::{Channels, Colorimetry, Image};
use rayon::prelude::*;
use thiserror::Error;

/// Patches of the classic chart.
pub const PATCHES: usize = 24;
/// Patch columns.
pub const COLUMNS: usize = 6;
/// Patch rows.
pub const ROWS: usize = 4;
/// The neutral row from black to white (chart indices), the order of the curve points.
pub const NEUTRALS: [usize; 6] = [23, 22, 21, 20, 19, 18];
/// Fewest usable pixels a patch's inner region must hold.
pub const MIN_PIXELS: usize = 4;
/// Most colour (non-neutral) patches that may be clipped; they are left out of the fit.
pub const MAX_CLIPPED: usize = 3;
/// Share of the inner region sampled, per side (0.5: the central 50 % of each side).
pub const INNER: f64 = 0.5;

/// What went wrong while locating, sampling or fitting a chart.
#[derive(Debug, Error)]
pub enum ChartError {
    /// A corner lies outside the picture.
    #[error(
        "corner {name} ({x}, {y}) lies outside the {width} x {height} picture \
         (x from the left, y from the bottom, as macbethcal -p takes them)"
    )]
    CornerOutside {
        /// Which corner (upper-left, ...).
        name: &'static str,
        /// Its x.
        x: f64,
        /// Its y (from the bottom).
        y: f64,
        /// Picture width.
        width: u32,
        /// Picture height.
        height: u32,
    },
    /// The four corners do not make a convex quadrilateral in the chart's order.
    #[error(
        "the corners do not form a convex quadrilateral: give them as upper-left (dark skin), \
         upper-right (bluish green), lower-left (white), lower-right (black)"
    )]
    BadCorners,
    /// A patch's inner region holds too few pixels.
    #[error(
        "the chart is too small to sample: patch {patch} ({name}) has {pixels} pixels in its \
         inner half, at least {min} are needed (photograph the chart larger)"
    )]
    TooSmall {
        /// 1-based patch number.
        patch: usize,
        /// Patch name.
        name: String,
        /// Pixels found.
        pixels: usize,
        /// Pixels needed.
        min: usize,
    },
    /// Too many patches are clipped (or a neutral patch is).
    #[error(
        "too many clipped patches: {names} (a neutral patch or more than {max} colour patches \
         clipped; photograph the chart with less exposure, or raise --clip)"
    )]
    Clipped {
        /// The clipped patches, named.
        names: String,
        /// The most colour patches that may be clipped.
        max: usize,
    },
    /// The neutral row does not increase in a channel.
    #[error(
        "the neutral row does not get brighter from black to white in the {channel} channel \
         ({darker} = {a} is not below {lighter} = {b}): check the corner order"
    )]
    NotIncreasing {
        /// Channel name.
        channel: &'static str,
        /// Darker patch name.
        darker: String,
        /// Its value.
        a: f64,
        /// Lighter patch name.
        lighter: String,
        /// Its value.
        b: f64,
    },
    /// The colour matrix could not be fitted.
    #[error("cannot fit the colour matrix: {0}")]
    Singular(String),
    /// A reference table or calibration file is malformed.
    #[error("{0}")]
    Syntax(String),
    /// A colour-science failure (illuminant, adaptation).
    #[error(transparent)]
    Color(#[from] candela_color::ColorError),
}

/// Result alias of this module.
pub type Result<T> = std::result::Result<T, ChartError>;

/// Patch names in chart order (from [`candela_color::colorchecker::patches`]).
pub fn patch_names() -> Vec<String> {
    colorchecker::patches()
        .iter()
        .map(|(n, _)| n.clone())
        .collect()
}

/// The chart's four outer corners in Radiance picture coordinates (x right, y up from
/// the bottom), in `macbethcal -p` order: upper left (dark skin), upper right (bluish
/// green), lower left (white), lower right (black).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Corners {
    /// Upper left, at the dark-skin patch.
    pub ul: [f64; 2],
    /// Upper right, at the bluish-green patch.
    pub ur: [f64; 2],
    /// Lower left, at the white patch.
    pub ll: [f64; 2],
    /// Lower right, at the black patch.
    pub lr: [f64; 2],
}

impl Corners {
    /// From eight numbers `xul yul xur yur xll yll xlr ylr` (macbethcal's `-p`).
    pub fn from_slice(v: &[f64]) -> Result<Corners> {
        if v.len() != 8 || v.iter().any(|c| !c.is_finite()) {
            return Err(ChartError::Syntax(format!(
                "corners need eight numbers xul,yul,xur,yur,xll,yll,xlr,ylr, got {}",
                v.len()
            )));
        }
        Ok(Corners {
            ul: [v[0], v[1]],
            ur: [v[2], v[3]],
            ll: [v[4], v[5]],
            lr: [v[6], v[7]],
        })
    }

    /// The projective map (chart square → picture) as a matrix on `[s, t, 1]`, with
    /// s = column / 6 and t = row / 4 counted from the top (Heckbert's square-to-quad).
    fn square_to_quad(&self) -> Mat3 {
        let [x0, y0] = self.ul;
        let [x1, y1] = self.ur;
        let [x2, y2] = self.lr;
        let [x3, y3] = self.ll;
        let sx = x0 - x1 + x2 - x3;
        let sy = y0 - y1 + y2 - y3;
        let (dx1, dx2, dy1, dy2) = (x1 - x2, x3 - x2, y1 - y2, y3 - y2);
        let det = dx1 * dy2 - dx2 * dy1;
        let (g, h) = if (sx == 0.0 && sy == 0.0) || det == 0.0 {
            (0.0, 0.0)
        } else {
            ((sx * dy2 - dx2 * sy) / det, (dx1 * sy - sx * dy1) / det)
        };
        Mat3([
            [x1 - x0 + g * x1, x3 - x0 + h * x3, x0],
            [y1 - y0 + g * y1, y3 - y0 + h * y3, y0],
            [g, h, 1.0],
        ])
    }

    /// Check the corners against a picture and return the inverse map (picture →
    /// chart square).
    fn locate(&self, width: u32, height: u32) -> Result<Mat3> {
        let named = [
            ("upper-left", self.ul),
            ("upper-right", self.ur),
            ("lower-left", self.ll),
            ("lower-right", self.lr),
        ];
        for (name, [x, y]) in named {
            if x < 0.0 || y < 0.0 || x > (width - 1) as f64 || y > (height - 1) as f64 {
                return Err(ChartError::CornerOutside {
                    name,
                    x,
                    y,
                    width,
                    height,
                });
            }
        }
        // Convex, in one turning direction: ul -> ur -> lr -> ll.
        let ring = [self.ul, self.ur, self.lr, self.ll];
        let mut sign = 0.0;
        for k in 0..4 {
            let (a, b, c) = (ring[k], ring[(k + 1) % 4], ring[(k + 2) % 4]);
            let cross = (b[0] - a[0]) * (c[1] - b[1]) - (b[1] - a[1]) * (c[0] - b[0]);
            if cross.abs() < 1e-9 || (sign != 0.0 && cross.signum() != sign) {
                return Err(ChartError::BadCorners);
            }
            sign = cross.signum();
        }
        self.square_to_quad()
            .inverse()
            .map_err(|_| ChartError::BadCorners)
    }
}

/// One sampled patch.
#[derive(Debug, Clone, PartialEq)]
pub struct PatchSample {
    /// Robust mean of the kept pixels, per channel.
    pub mean: [f64; 3],
    /// Standard deviation of the kept pixels, per channel (the patch's noise).
    pub std_dev: [f64; 3],
    /// Pixels in the inner region.
    pub pixels: usize,
    /// Pixels kept (not clipped, not outliers).
    pub kept: usize,
    /// Pixels dropped as clipped.
    pub clipped: usize,
    /// True when too few pixels survive the clip (the patch is not used).
    pub is_clipped: bool,
}

impl PatchSample {
    /// Relative noise: standard deviation over mean, per channel.
    pub fn relative_noise(&self) -> [f64; 3] {
        let mut r = [0.0; 3];
        for c in 0..3 {
            r[c] = if self.mean[c] > 0.0 {
                self.std_dev[c] / self.mean[c]
            } else {
                0.0
            };
        }
        r
    }
}

/// The clip level for a picture decoded from an 8- or 16-bit file (PNG, JPEG), whose
/// linear values end at 1: pixels within 1 % of the top code count as clipped. An HDR
/// picture has no such level; give one explicitly when its sensor saturated.
pub const LDR_CLIP_LEVEL: f64 = 0.99;

/// Median by selection (linear time; the order of `v` is changed).
fn median(v: &mut [f64]) -> f64 {
    let n = v.len();
    let m = n / 2;
    let (lower, mid, _) = v.select_nth_unstable_by(m, |a, b| a.total_cmp(b));
    if n % 2 == 1 {
        *mid
    } else {
        let below = lower.iter().copied().fold(f64::NEG_INFINITY, f64::max);
        0.5 * (below + *mid)
    }
}

/// Sample the 24 patches: the inner [`INNER`] of each patch side, pixels with a channel
/// at or above `clip` (and non-finite ones) dropped, then per channel pixels further
/// than 4 robust standard deviations (1.4826 × median absolute deviation) from the
/// median dropped, and the rest averaged (a robust mean, as in the "Measurement" notes'
/// advice to average the centre of each patch).
pub fn sample(img: &Image, corners: &Corners, clip: Option<f64>) -> Result<Vec<PatchSample>> {
    if img.channels() == Channels::Y {
        return Err(ChartError::Syntax(
            "the chart picture has one channel; a colour picture is needed".into(),
        ));
    }
    let (w, h) = (img.width(), img.height());
    let inv = corners.locate(w, h)?;
    let fwd = corners.square_to_quad();
    let names = patch_names();
    let lo = 0.5 - INNER / 2.0;
    let hi = 0.5 + INNER / 2.0;
    // Patches are independent: sampled in parallel, errors reported in chart order.
    let sample_patch = |p: usize| -> Result<PatchSample> {
        let (row, col) = (p / COLUMNS, p % COLUMNS);
        // Bounding box of the inner region in picture coordinates.
        let mut bx = [f64::INFINITY, f64::NEG_INFINITY];
        let mut by = [f64::INFINITY, f64::NEG_INFINITY];
        for (fu, fv) in [(lo, lo), (hi, lo), (lo, hi), (hi, hi)] {
            let s = (col as f64 + fu) / COLUMNS as f64;
            let t = (row as f64 + fv) / ROWS as f64;
            let q = fwd.apply([s, t, 1.0]);
            let (x, y) = (q[0] / q[2], q[1] / q[2]);
            bx = [bx[0].min(x), bx[1].max(x)];
            by = [by[0].min(y), by[1].max(y)];
        }
        let x0 = bx[0].floor().max(0.0) as u32;
        let x1 = (bx[1].ceil().max(0.0) as u32).min(w - 1);
        let y0 = by[0].floor().max(0.0) as u32;
        let y1 = (by[1].ceil().max(0.0) as u32).min(h - 1);
        let area = (x1.saturating_sub(x0) as usize + 1) * (y1.saturating_sub(y0) as usize + 1);
        let mut pix: Vec<[f64; 3]> = Vec::with_capacity(area);
        let mut clipped = 0;
        for y in y0..=y1 {
            for x in x0..=x1 {
                let c = inv.apply([x as f64, y as f64, 1.0]);
                let u = c[0] / c[2] * COLUMNS as f64 - col as f64;
                let v = c[1] / c[2] * ROWS as f64 - row as f64;
                if !(u >= lo && u < hi && v >= lo && v < hi) {
                    continue;
                }
                let rgb = img.rgb(x, h - 1 - y);
                let rgb = [rgb[0] as f64, rgb[1] as f64, rgb[2] as f64];
                let bad = rgb.iter().any(|v| !v.is_finite());
                if bad || clip.is_some_and(|cl| rgb.iter().any(|&v| v >= cl)) {
                    clipped += 1;
                } else {
                    pix.push(rgb);
                }
            }
        }
        let pixels = pix.len() + clipped;
        if pixels < MIN_PIXELS {
            return Err(ChartError::TooSmall {
                patch: p + 1,
                name: names[p].clone(),
                pixels,
                min: MIN_PIXELS,
            });
        }
        let is_clipped = pix.len() < MIN_PIXELS || pix.len() * 2 < pixels;
        let mut centre = [0.0; 3];
        let mut spread = [0.0; 3];
        if !pix.is_empty() {
            let mut v: Vec<f64> = Vec::with_capacity(pix.len());
            for c in 0..3 {
                v.clear();
                v.extend(pix.iter().map(|p| p[c]));
                centre[c] = median(&mut v);
                for x in v.iter_mut() {
                    *x = (*x - centre[c]).abs();
                }
                spread[c] = 1.4826 * median(&mut v);
            }
        }
        let inlier = |p: &[f64; 3]| {
            (0..3).all(|c| {
                (p[c] - centre[c]).abs() <= 4.0 * spread[c] + 1e-6 * centre[c].abs() + 1e-30
            })
        };
        let mut kept = pix.iter().filter(|p| inlier(p)).count();
        let all = kept == 0;
        if all {
            kept = pix.len();
        }
        let keep = || pix.iter().filter(move |p| all || inlier(p));
        let mut mean = [0.0; 3];
        let mut sd = [0.0; 3];
        if kept > 0 {
            let k = kept as f64;
            for c in 0..3 {
                mean[c] = keep().map(|p| p[c]).sum::<f64>() / k;
                let var =
                    keep().map(|p| (p[c] - mean[c]).powi(2)).sum::<f64>() / (k - 1.0).max(1.0);
                sd[c] = var.sqrt();
            }
        }
        Ok(PatchSample {
            mean,
            std_dev: sd,
            pixels,
            kept,
            clipped,
            is_clipped,
        })
    };
    let out: Vec<PatchSample> = (0..PATCHES)
        .into_par_iter()
        .map(sample_patch)
        .collect::<Vec<_>>()
        .into_iter()
        .collect::<Result<_>>()?;
    let neutral_clipped = NEUTRALS.iter().any(|&i| out[i].is_clipped);
    let colour_clipped = out.iter().filter(|s| s.is_clipped).count();
    if neutral_clipped || colour_clipped > MAX_CLIPPED {
        let list: Vec<String> = out
            .iter()
            .enumerate()
            .filter(|(_, s)| s.is_clipped)
            .map(|(i, _)| format!("{} ({})", i + 1, names[i]))
            .collect();
        return Err(ChartError::Clipped {
            names: list.join(", "),
            max: MAX_CLIPPED,
        });
    }
    Ok(out)
}

/// Reference colours of the 24 patches in `space`: Ohta's reflectances under
/// `illuminant` with the CIE 1931 2° observer (normalised so the perfect reflector has
/// Y = 1), adapted by Bradford from the illuminant's white to the space's white when
/// they differ by more than 1e-4 in x or y (App. C's colorimetry).
pub fn references(illuminant: &Spectrum, space: &RgbSpace) -> Result<[[f64; 3]; PATCHES]> {
    let cmfs = Observer::Cie1931TwoDegree.cmfs();
    let white = cmfs.white_of(illuminant)?;
    let target = space.white_xyz();
    let wxy = [
        white[0] / (white[0] + white[1] + white[2]),
        white[1] / (white[0] + white[1] + white[2]),
    ];
    let txy = space.white();
    let adapt = if (wxy[0] - txy[0]).abs() > 1e-4 || (wxy[1] - txy[1]).abs() > 1e-4 {
        Some(Cat::Bradford.adaptation_matrix(white, target)?)
    } else {
        None
    };
    let mut out = [[0.0; 3]; PATCHES];
    for (i, (_, refl)) in colorchecker::patches().iter().enumerate() {
        let mut xyz = cmfs.xyz_reflective(refl, illuminant)?;
        if let Some(m) = &adapt {
            xyz = m.apply(xyz);
        }
        out[i] = space.from_xyz(xyz);
    }
    Ok(out)
}

/// Reference colours from a measured table: 24 lines of CIE `x y Y` (Y relative to the
/// white, 0..1) in chart order, `#` comments and blank lines ignored; converted to
/// `space` colorimetrically (the measurement is taken to be under the space's white).
pub fn parse_xyy_table(text: &str, space: &RgbSpace) -> Result<[[f64; 3]; PATCHES]> {
    let mut rows = Vec::new();
    for (n, line) in text.lines().enumerate() {
        let line = line.split('#').next().unwrap_or("").trim();
        if line.is_empty() {
            continue;
        }
        let v: Vec<f64> = line
            .split(|c: char| c.is_whitespace() || c == ',')
            .filter(|t| !t.is_empty())
            .map(|t| t.parse::<f64>())
            .collect::<std::result::Result<_, _>>()
            .map_err(|_| ChartError::Syntax(format!("line {}: cannot read '{line}'", n + 1)))?;
        if v.len() != 3 || v[1] <= 0.0 || v[0] < 0.0 || v[0] + v[1] > 1.0 || v[2] < 0.0 {
            return Err(ChartError::Syntax(format!(
                "line {}: expected 'x y Y' with 0 <= x, 0 < y, x + y <= 1, Y >= 0, got '{line}'",
                n + 1
            )));
        }
        rows.push(space.from_xyz(xyy_to_xyz([v[0], v[1], v[2]])));
    }
    if rows.len() != PATCHES {
        return Err(ChartError::Syntax(format!(
            "a reference table needs {PATCHES} rows of x y Y, got {}",
            rows.len()
        )));
    }
    let mut out = [[0.0; 3]; PATCHES];
    out.copy_from_slice(&rows);
    Ok(out)
}

/// A camera correction in `macbethcal`'s form: per channel a piecewise-linear curve
/// through six points (extended linearly past both ends, as the `.cal` file's
/// `rfi`/`rndx` selection does), then a 3 × 3 matrix (`ro = m00*rn + m01*gn + m02*bn`).
#[derive(Debug, Clone, PartialEq)]
pub struct Correction {
    /// Curve inputs per channel (measured neutral patches, black to white), increasing.
    pub xa: [[f64; 6]; 3],
    /// Curve outputs per channel (reference neutral values).
    pub ya: [[f64; 6]; 3],
    /// Matrix applied to the curve outputs.
    pub matrix: Mat3,
}

impl Correction {
    /// The tone curves alone (the linearised camera value).
    pub fn curves(&self, c: [f64; 3]) -> [f64; 3] {
        let mut out = [0.0; 3];
        for ch in 0..3 {
            let (x, y) = (&self.xa[ch], &self.ya[ch]);
            let d = c[ch];
            // Segment as the .cal file's rfi(1): the first j in 0..4 with x[j+1] > d,
            // else the last one.
            let mut j = 0;
            while j < 4 && x[j + 1] <= d {
                j += 1;
            }
            out[ch] = ((x[j + 1] - d) * y[j] + (d - x[j]) * y[j + 1]) / (x[j + 1] - x[j]);
        }
        out
    }

    /// Correct one camera colour: curves, then matrix.
    pub fn apply(&self, c: [f64; 3]) -> [f64; 3] {
        self.matrix.apply(self.curves(c))
    }

    /// Correct every pixel of a picture in place (alpha untouched); a one-channel
    /// picture cannot be corrected.
    pub fn apply_image(&self, img: &mut Image) -> Result<()> {
        let n = match img.channels() {
            Channels::Y => {
                return Err(ChartError::Syntax(
                    "a grey picture has no colour channels to correct".into(),
                ))
            }
            c => c.count(),
        };
        for p in img.data_mut().chunks_exact_mut(n) {
            let v = self.apply([p[0] as f64, p[1] as f64, p[2] as f64]);
            p[0] = v[0] as f32;
            p[1] = v[1] as f32;
            p[2] = v[2] as f32;
        }
        Ok(())
    }

    /// The same correction with its output multiplied by `k` (the matrix scaled): an
    /// absolute scale, see [`luminance_scale`].
    pub fn scaled(&self, k: f64) -> Correction {
        let mut c = self.clone();
        for row in c.matrix.0.iter_mut() {
            for v in row.iter_mut() {
                *v *= k;
            }
        }
        c
    }

    /// The `.cal` file text in `macbethcal`'s form (scanned-input variant), for
    /// `pcomb -f FILE uncorrected.hdr > corrected.hdr`; `comment` lines go into the
    /// leading `{ }` comment.
    pub fn to_cal(&self, comment: &[String]) -> String {
        let mut s = String::from("{\n");
        for c in comment {
            s.push_str(&format!("\t{}\n", c.replace(['{', '}'], "")));
        }
        s.push_str("}\n");
        for (j, ch) in ['r', 'g', 'b'].iter().enumerate() {
            let list = |v: &[f64; 6]| {
                v.iter()
                    .map(|x| format!("{x}"))
                    .collect::<Vec<_>>()
                    .join(",")
            };
            s.push_str(&format!("{ch}xa(i) : select(i,{});\n", list(&self.xa[j])));
            s.push_str(&format!("{ch}ya(i) : select(i,{});\n", list(&self.ya[j])));
            s.push_str(&format!(
                "{ch}fi(n) = if(n-4.5, 5, if({ch}xa(n+1)-{ch}, n, {ch}fi(n+1)));\n"
            ));
            s.push_str(&format!("{ch}ndx = {ch}fi(1);\n"));
            s.push_str(&format!(
                "{ch}n = (({ch}xa({ch}ndx+1)-{ch})*{ch}ya({ch}ndx) + ({ch}-{ch}xa({ch}ndx))*{ch}ya({ch}ndx+1)) /\n\t\t({ch}xa({ch}ndx+1) - {ch}xa({ch}ndx)) ;\n"
            ));
        }
        s.push_str("r = ri(1); g = gi(1); b = bi(1);\n");
        let m = &self.matrix.0;
        for (i, ch) in ['r', 'g', 'b'].iter().enumerate() {
            s.push_str(&format!(
                "{ch}o = {}*rn + {}*gn + {}*bn ;\n",
                m[i][0], m[i][1], m[i][2]
            ));
        }
        s
    }
}

/// The factor that turns corrected values (relative: the perfect reflector has Y = 1)
/// into Radiance radiance units (W/sr/m², 179 lm/W, the Radiance convention of the
/// "Measurement" notes) given the measured luminance of the chart's white patch in
/// cd/m²: `L / (179 · Y_white)`, with `Y_white` the white patch reference's luminance.
/// It holds for pictures taken with the same camera settings as the chart.
pub fn luminance_scale(
    refs: &[[f64; 3]; PATCHES],
    space: &RgbSpace,
    white_luminance: f64,
) -> Result<f64> {
    let y = space.to_xyz(refs[WHITE])[1];
    if !(white_luminance.is_finite() && white_luminance > 0.0 && y > 0.0) {
        return Err(ChartError::Syntax(format!(
            "the white patch luminance must be a positive number of cd/m², got {white_luminance}"
        )));
    }
    Ok(white_luminance / (candela_color::photometry::RADIANCE_WHITE_EFFICACY_LM_PER_W * y))
}

/// One patch of a fit report.
#[derive(Debug, Clone, PartialEq)]
pub struct PatchReport {
    /// Patch name.
    pub name: String,
    /// Measured camera value (robust mean).
    pub measured: [f64; 3],
    /// Reference value in the working space.
    pub reference: [f64; 3],
    /// Corrected value.
    pub corrected: [f64; 3],
    /// CIEDE2000 of the exposure-normalised camera value against the reference.
    pub delta_e_before: f64,
    /// CIEDE2000 of the corrected value against the reference.
    pub delta_e_after: f64,
    /// CIEDE2000 after the linear least-squares matrix alone (before the CIELAB
    /// refinement), for comparison with `macbethcal`'s fit.
    pub delta_e_linear: f64,
    /// Left out of the fit (clipped).
    pub excluded: bool,
}

/// A fitted correction and how well it does.
#[derive(Debug, Clone, PartialEq)]
pub struct Fit {
    /// The correction.
    pub correction: Correction,
    /// The least-squares correction before the CIEDE2000 refinement.
    pub linear: Correction,
    /// Per patch, in chart order.
    pub patches: Vec<PatchReport>,
    /// The exposure factor that normalises the raw camera values for the "before"
    /// differences (least squares on the neutral row).
    pub raw_scale: f64,
}

impl Fit {
    /// Mean CIEDE2000 over the used patches: (before, after).
    pub fn mean_delta_e(&self) -> (f64, f64) {
        let used: Vec<&PatchReport> = self.patches.iter().filter(|p| !p.excluded).collect();
        let n = used.len().max(1) as f64;
        (
            used.iter().map(|p| p.delta_e_before).sum::<f64>() / n,
            used.iter().map(|p| p.delta_e_after).sum::<f64>() / n,
        )
    }

    /// The used patch with the largest CIEDE2000 after correction (index, ΔE).
    pub fn worst(&self) -> (usize, f64) {
        self.patches
            .iter()
            .enumerate()
            .filter(|(_, p)| !p.excluded)
            .map(|(i, p)| (i, p.delta_e_after))
            .fold((0, -1.0), |a, b| if b.1 > a.1 { b } else { a })
    }
}

fn lab_of(space: &RgbSpace, rgb: [f64; 3]) -> [f64; 3] {
    xyz_to_lab(space.to_xyz(rgb), space.white_xyz())
}

fn solve3(a: [[f64; 3]; 3], b: [f64; 3]) -> Option<[f64; 3]> {
    let m = Mat3(a);
    if m.determinant().abs() < 1e-300 {
        return None;
    }
    m.inverse().ok().map(|inv| inv.apply(b))
}

/// The white patch's index in chart order.
pub const WHITE: usize = 18;

/// How the tone curves' outputs are chosen.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum CurveModel {
    /// Each channel's curve maps the measured neutral patches onto their reference
    /// values in that channel; the matrix is fitted after (`macbethcal`'s method). The
    /// references' slight tints then pass through the matrix as well, which
    /// over-corrects them when the camera's channels mix strongly.
    Reference,
    /// The curves map the neutral patches onto the camera-linear values that the matrix
    /// takes to their references (curve outputs = M⁻¹ · reference grey): every neutral
    /// patch is reproduced exactly, and the matrix, refined with the curves tied to it
    /// this way, fits the colour patches.
    Consistent,
}

/// Choices of [`fit`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FitOptions {
    /// Levenberg–Marquardt iterations of the CIEDE2000 refinement (0: the linear
    /// least-squares matrix alone).
    pub iterations: usize,
    /// How the curves are set.
    pub curves: CurveModel,
}

impl Default for FitOptions {
    fn default() -> FitOptions {
        FitOptions {
            iterations: 30,
            curves: CurveModel::Consistent,
        }
    }
}

fn rising(v: &[f64; 6]) -> bool {
    v.windows(2).all(|w| w[1] > w[0])
}

/// Least-squares matrix: each output row m_r minimises Σ (m_r · lin_i − ref_i\[r\])².
fn least_squares(lin: &[[f64; 3]], refs: &[[f64; 3]; PATCHES], used: &[usize]) -> Result<Mat3> {
    let mut ata = [[0.0; 3]; 3];
    let mut atb = [[0.0; 3]; 3];
    for &i in used {
        for a in 0..3 {
            for b in 0..3 {
                ata[a][b] += lin[i][a] * lin[i][b];
            }
            for r in 0..3 {
                atb[r][a] += lin[i][a] * refs[i][r];
            }
        }
    }
    let mut m = [[0.0; 3]; 3];
    for r in 0..3 {
        m[r] = solve3(ata, atb[r])
            .ok_or_else(|| ChartError::Singular("the patch colours are degenerate".into()))?;
    }
    Ok(Mat3(m))
}

/// Fit the correction (see the module notes and [`CurveModel`]): curves through the
/// neutral row, a least-squares matrix over the usable patches, then
/// `options.iterations` Levenberg–Marquardt steps on the CIEDE2000 differences in
/// `space`'s CIELAB (white = the space's white).
pub fn fit(
    samples: &[PatchSample],
    refs: &[[f64; 3]; PATCHES],
    space: &RgbSpace,
    options: &FitOptions,
) -> Result<Fit> {
    if samples.len() != PATCHES {
        return Err(ChartError::Syntax(format!(
            "{PATCHES} patch samples needed, got {}",
            samples.len()
        )));
    }
    let names = patch_names();
    let channel = ["red", "green", "blue"];
    let mut xa = [[0.0; 6]; 3];
    let mut ya = [[0.0; 6]; 3];
    for c in 0..3 {
        for (k, &i) in NEUTRALS.iter().enumerate() {
            xa[c][k] = samples[i].mean[c];
            ya[c][k] = match options.curves {
                CurveModel::Reference => refs[i][c],
                CurveModel::Consistent => space.to_xyz(refs[i])[1],
            };
        }
        for k in 0..5 {
            let up = xa[c][k + 1] > xa[c][k] + 1e-7 * xa[c][5].abs().max(1e-30);
            if !up {
                return Err(ChartError::NotIncreasing {
                    channel: channel[c],
                    darker: names[NEUTRALS[k]].clone(),
                    a: xa[c][k],
                    lighter: names[NEUTRALS[k + 1]].clone(),
                    b: xa[c][k + 1],
                });
            }
        }
        if !rising(&ya[c]) {
            return Err(ChartError::Syntax(format!(
                "the reference neutral row is not increasing in {}",
                channel[c]
            )));
        }
    }
    let used: Vec<usize> = (0..PATCHES).filter(|&i| !samples[i].is_clipped).collect();
    let ref_lab: Vec<[f64; 3]> = refs.iter().map(|r| lab_of(space, *r)).collect();
    // The correction a matrix stands for: with consistent curves, the curve outputs
    // follow the matrix (M⁻¹ · reference grey); None when they would not increase.
    let build = |m: &Mat3| -> Option<Correction> {
        let mut ya = ya;
        if options.curves == CurveModel::Consistent {
            let inv = m.inverse().ok()?;
            for (k, &i) in NEUTRALS.iter().enumerate() {
                let v = inv.apply(refs[i]);
                for c in 0..3 {
                    ya[c][k] = v[c];
                }
            }
            if !ya.iter().all(rising) || ya.iter().flatten().any(|v| !v.is_finite()) {
                return None;
            }
        }
        Some(Correction { xa, ya, matrix: *m })
    };
    let start = Correction {
        xa,
        ya,
        matrix: Mat3::IDENTITY,
    };
    let lin: Vec<[f64; 3]> = samples.iter().map(|s| start.curves(s.mean)).collect();
    let mut linear = least_squares(&lin, refs, &used)?;
    let mut linear_corr = build(&linear).unwrap_or(Correction {
        matrix: linear,
        ..start.clone()
    });
    if options.curves == CurveModel::Consistent {
        // Alternate: curves from the matrix, then the matrix from the curves.
        for _ in 0..20 {
            let lin: Vec<[f64; 3]> = samples.iter().map(|s| linear_corr.curves(s.mean)).collect();
            let Ok(m) = least_squares(&lin, refs, &used) else {
                break;
            };
            let Some(c) = build(&m) else {
                break;
            };
            let change = (0..9)
                .map(|k| (m.0[k / 3][k % 3] - linear.0[k / 3][k % 3]).abs())
                .fold(0.0, f64::max);
            linear = m;
            linear_corr = c;
            if change < 1e-10 {
                break;
            }
        }
    }
    let residuals = |corr: &Correction| -> Vec<f64> {
        used.iter()
            .map(|&i| ciede2000(ref_lab[i], lab_of(space, corr.apply(samples[i].mean))))
            .collect()
    };
    let cost = |r: &[f64]| r.iter().map(|v| v * v).sum::<f64>();
    let mut best = linear_corr.clone();
    let mut res = residuals(&best);
    let mut c0 = cost(&res);
    let mut lambda = 1e-3;
    for _ in 0..options.iterations {
        // Numerical Jacobian by central differences in the nine matrix entries.
        let n = res.len();
        let mut jac = vec![[0.0; 9]; n];
        let mut ok = true;
        for k in 0..9 {
            let h = 1e-6 * best.matrix.0[k / 3][k % 3].abs().max(1e-3);
            let mut plus = best.matrix;
            plus.0[k / 3][k % 3] += h;
            let mut minus = best.matrix;
            minus.0[k / 3][k % 3] -= h;
            let (Some(cp), Some(cm)) = (build(&plus), build(&minus)) else {
                ok = false;
                break;
            };
            let (rp, rm) = (residuals(&cp), residuals(&cm));
            for i in 0..n {
                jac[i][k] = (rp[i] - rm[i]) / (2.0 * h);
            }
        }
        if !ok {
            break;
        }
        let mut jtj = [[0.0; 9]; 9];
        let mut jtr = [0.0; 9];
        for i in 0..n {
            for a in 0..9 {
                jtr[a] += jac[i][a] * res[i];
                for b in 0..9 {
                    jtj[a][b] += jac[i][a] * jac[i][b];
                }
            }
        }
        let mut improved = false;
        for _ in 0..8 {
            let mut a = vec![0.0; 81];
            for r in 0..9 {
                for c in 0..9 {
                    a[r * 9 + c] = jtj[r][c];
                }
                a[r * 9 + r] += lambda * jtj[r][r].max(1e-12);
            }
            let Some(step) = crate::linalg::solve_spd(&a, &jtr, 9) else {
                lambda *= 10.0;
                continue;
            };
            let mut m = best.matrix;
            for k in 0..9 {
                m.0[k / 3][k % 3] -= step[k];
            }
            let Some(trial) = build(&m) else {
                lambda *= 10.0;
                continue;
            };
            let rt = residuals(&trial);
            let ct = cost(&rt);
            if ct.is_finite() && ct < c0 {
                best = trial;
                res = rt;
                improved = c0 - ct > 1e-12 * c0;
                c0 = ct;
                lambda = (lambda * 0.3).max(1e-9);
                break;
            }
            lambda *= 10.0;
        }
        if !improved {
            break;
        }
    }
    // Exposure normalisation of the raw values for the "before" differences.
    let (mut num, mut den) = (0.0, 0.0);
    for &i in &NEUTRALS {
        for c in 0..3 {
            num += samples[i].mean[c] * refs[i][c];
            den += samples[i].mean[c] * samples[i].mean[c];
        }
    }
    let raw_scale = if den > 0.0 { num / den } else { 1.0 };
    let patches = (0..PATCHES)
        .map(|i| {
            let raw = samples[i].mean.map(|v| v * raw_scale);
            let corrected = best.apply(samples[i].mean);
            PatchReport {
                name: names[i].clone(),
                measured: samples[i].mean,
                reference: refs[i],
                corrected,
                delta_e_before: ciede2000(ref_lab[i], lab_of(space, raw)),
                delta_e_after: ciede2000(ref_lab[i], lab_of(space, corrected)),
                delta_e_linear: ciede2000(
                    ref_lab[i],
                    lab_of(space, linear_corr.apply(samples[i].mean)),
                ),
                excluded: samples[i].is_clipped,
            }
        })
        .collect();
    Ok(Fit {
        correction: best,
        linear: linear_corr,
        patches,
        raw_scale,
    })
}

/// A check picture: one cell per patch in chart layout, each split in three vertical
/// bands — the photographed patch (exposure-normalised, uncorrected), the corrected
/// patch, the reference — `cell` pixels square, in `space`'s primaries.
pub fn check_image(fit: &Fit, space: &RgbSpace, cell: u32) -> Result<Image> {
    let cell = cell.max(6);
    let (w, h) = (cell * COLUMNS as u32, cell * ROWS as u32);
    let mut data = vec![0.0f32; (w * h * 3) as usize];
    for (i, p) in fit.patches.iter().enumerate() {
        let (row, col) = ((i / COLUMNS) as u32, (i % COLUMNS) as u32);
        let bands = [
            p.measured.map(|v| v * fit.raw_scale),
            p.corrected,
            p.reference,
        ];
        let border = (cell / 12).max(1);
        for y in border..cell - border {
            for x in border..cell - border {
                let band = ((x - border) * 3 / (cell - 2 * border)).min(2) as usize;
                let px = ((row * cell + y) * w + col * cell + x) as usize * 3;
                for c in 0..3 {
                    data[px + c] = bands[band][c].max(0.0) as f32;
                }
            }
        }
    }
    let mut img = Image::from_data(w, h, Channels::Rgb, data)
        .map_err(|e| ChartError::Syntax(e.to_string()))?;
    img.colorimetry = Colorimetry::from_space(space);
    Ok(img)
}

#[cfg(test)]
mod tests {
    use super::*;
    use candela_color::illuminant;

    fn radiance_refs() -> [[f64; 3]; PATCHES] {
        let e = illuminant::cie_e(&candela_color::Grid::visible_5nm());
        references(&e, &RgbSpace::radiance()).unwrap()
    }

    /// A chart picture: a camera with gamma-like curves and a crosstalk matrix.
    fn render(w: u32, h: u32, refs: &[[f64; 3]; PATCHES], noise: f64) -> (Image, Corners) {
        let cam = Mat3([[0.8, 0.15, 0.05], [0.1, 0.8, 0.1], [0.05, 0.2, 0.75]]);
        let mut data = vec![0.05f32; (w * h * 3) as usize];
        let mut seed = 12345u64;
        let mut rnd = || {
            seed = seed
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            ((seed >> 11) as f64 / (1u64 << 53) as f64) - 0.5
        };
        let (cw, ch) = (w as f64 / 6.0, h as f64 / 4.0);
        for y in 0..h {
            for x in 0..w {
                let (u, v) = (x as f64 / cw, y as f64 / ch);
                let (col, row) = (u as usize, v as usize);
                let (fu, fv) = (u - col as f64, v - row as f64);
                if !(0.08..0.92).contains(&fu) || !(0.08..0.92).contains(&fv) {
                    continue;
                }
                let p = row * 6 + col;
                let c = cam.apply(refs[p]);
                let px = ((y * w + x) * 3) as usize;
                for k in 0..3 {
                    let g = [1.1, 1.0, 0.9][k];
                    data[px + k] = (0.7 * c[k].max(0.0).powf(g) * (1.0 + noise * rnd())) as f32;
                }
            }
        }
        let img = Image::from_data(w, h, Channels::Rgb, data).unwrap();
        let top = (h - 1) as f64;
        let corners = Corners {
            ul: [0.0, top],
            ur: [w as f64 - 1.0, top],
            ll: [0.0, 0.0],
            lr: [w as f64 - 1.0, 0.0],
        };
        (img, corners)
    }

    #[test]
    fn recovers_a_synthetic_camera() {
        let refs = radiance_refs();
        let (img, corners) = render(240, 160, &refs, 0.02);
        let s = sample(&img, &corners, None).unwrap();
        assert!(s.iter().all(|p| p.kept >= 20 && !p.is_clipped));
        let f = fit(&s, &refs, &RgbSpace::radiance(), &FitOptions::default()).unwrap();
        for i in NEUTRALS {
            assert!(f.patches[i].delta_e_after < 1e-6, "{:?}", f.patches[i]);
        }
        let (before, after) = f.mean_delta_e();
        assert!(after < 1.0 && before > after, "{before} {after}");
        // macbethcal's curves hit the references exactly at the curve points.
        let options = FitOptions {
            iterations: 0,
            curves: CurveModel::Reference,
        };
        let m = fit(&s, &refs, &RgbSpace::radiance(), &options).unwrap();
        let white = m.correction.curves(s[WHITE].mean);
        assert!((white[1] - refs[WHITE][1]).abs() < 1e-12);
        assert!(m.mean_delta_e().1 >= after - 1e-9);
        // The .cal text carries the numbers.
        let cal = f.correction.to_cal(&["test".into()]);
        assert!(cal.contains("ro = ") && cal.contains("rxa(i) : select(i,"));
    }

    #[test]
    fn errors_name_the_problem() {
        let refs = radiance_refs();
        let (img, mut corners) = render(240, 160, &refs, 0.0);
        corners.ur[0] = 400.0;
        let e = sample(&img, &corners, None).unwrap_err();
        assert!(e.to_string().contains("upper-right"), "{e}");
        let (small, c) = render(12, 8, &refs, 0.0);
        let e = sample(&small, &c, None).unwrap_err();
        assert!(matches!(e, ChartError::TooSmall { .. }), "{e}");
        let e = sample(&img, &render(240, 160, &refs, 0.0).1, Some(0.2)).unwrap_err();
        assert!(matches!(e, ChartError::Clipped { .. }), "{e}");
        // Corners swapped top to bottom: the neutral row runs the wrong way.
        let (img, c) = render(240, 160, &refs, 0.0);
        let flipped = Corners {
            ul: c.ll,
            ur: c.lr,
            ll: c.ul,
            lr: c.ur,
        };
        let s = sample(&img, &flipped, None).unwrap();
        let e = fit(&s, &refs, &RgbSpace::radiance(), &FitOptions::default()).unwrap_err();
        assert!(matches!(e, ChartError::NotIncreasing { .. }), "{e}");
        let bowtie = Corners {
            ul: c.ul,
            ur: c.ur,
            ll: c.lr,
            lr: c.ll,
        };
        assert!(matches!(
            sample(&img, &bowtie, None),
            Err(ChartError::BadCorners)
        ));
    }

    #[test]
    fn xyy_tables_are_read_and_checked() {
        let row = "0.3127 0.3290 0.5\n";
        let t = row.repeat(24);
        let r = parse_xyy_table(&t, &RgbSpace::srgb()).unwrap();
        assert!((r[0][0] - 0.5).abs() < 1e-3 && (r[0][2] - 0.5).abs() < 1e-3);
        assert!(parse_xyy_table(&row.repeat(3), &RgbSpace::srgb()).is_err());
        assert!(parse_xyy_table("0.8 0.5 1\n", &RgbSpace::srgb()).is_err());
        // 179 cd/m² on a perfect white reflector is one Radiance unit of Y.
        let space = RgbSpace::radiance();
        let refs = radiance_refs();
        let y = space.to_xyz(refs[WHITE])[1];
        let k = luminance_scale(&refs, &space, 179.0 * y).unwrap();
        assert!((k - 1.0).abs() < 1e-12, "{k}");
        assert!(luminance_scale(&refs, &space, -1.0).is_err());
    }
}
