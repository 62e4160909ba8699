//! The last stage of histogram adjustment (seed App. F §6, after the histogram): every
//! picture row through acuity loss, the veil (Eq. 11), colour loss (Eq. 13), the
//! brightness mapping (Eq. 4) and the conversion to display RGB with its gamut clip.
//!
//! Rows are mapped one at a time, in place or into a caller's buffer, so that a writer
//! can take them straight to 8-bit codes, and an HDR picture needs no second picture in
//! memory. The arithmetic is in f32 over blocks of [`BLOCK`] pixels held as three
//! planes, which the compiler turns into vector loops (AVX2 where the CPU has it):
//! acuity loss (each block's pyramid levels), the veil (each run of columns between two
//! foveal samples), colour loss and the gamut clip compute every lane and select, so
//! that dim and saturated pixels cost what the others cost; only the calibration goes
//! through the f64 path.

use candela_color::Mat3;

use crate::acuity::{AcuityMap, Pyramid};
use crate::calibration::MacbethCalibration;
use crate::display::clip_planes;
use crate::foveal::FovealImage;
use crate::histogram::MultiplierTable;
use crate::mesopic::ColourLoss;
use crate::veil::{self, RowPositions};

/// Pixels per block of the vector loops.
const BLOCK: usize = 64;

/// How a pixel's world value becomes relative display luminance.
pub(crate) enum Scale {
    /// Histogram adjustment: the tabulated multiplier at the pixel's luminance.
    Table(MultiplierTable),
    /// One factor for every pixel (pcond `-l`, `-e`).
    Linear(f32),
}

/// How scaled values become display values.
pub(crate) enum Output<'a> {
    /// The white-balanced matrix to the display primaries, then the gamut clip toward
    /// the grey weighed by `grey_row`.
    Matrix {
        to_display: Mat3,
        grey_row: [f64; 3],
    },
    /// A `macbethcal` device correction (pcond `-f`); `luminance_row` weighs its clip.
    Calibrated {
        calibration: &'a MacbethCalibration,
        luminance_row: [f64; 3],
    },
}

/// The veil added to the picture (Eq. 11).
pub(crate) struct Veil {
    pub image: FovealImage,
    pub share: f64,
    pub positions: RowPositions,
}

/// The steps of the row pass, prepared once per picture; they hold no reference to the
/// picture, so that rows can be mapped in place.
pub(crate) struct PixelSteps<'a> {
    pub width: usize,
    pub height: usize,
    pub acuity: Option<(AcuityMap, Pyramid)>,
    pub veil: Option<Veil>,
    pub colour: Option<ColourLoss>,
    /// Picture values to the luminance the mapping is indexed by, cd/m².
    pub luminance: [f32; 3],
    pub scale: Scale,
    pub output: Output<'a>,
}

/// Everything the row pass needs, prepared once per picture: the steps and the picture's
/// (cleaned) RGB values they read.
pub struct RowMapper<'a> {
    pub(crate) steps: PixelSteps<'a>,
    pub(crate) rgb: std::borrow::Cow<'a, [f32]>,
}

impl RowMapper<'_> {
    /// Picture width in pixels.
    pub fn width(&self) -> usize {
        self.steps.width
    }

    /// Picture height in pixels.
    pub fn height(&self) -> usize {
        self.steps.height
    }

    /// Display values (1 = Ldmax, in the display's primaries and gamut) of picture row
    /// `y` into `row` (3 · width values); `scratch` is reused between calls.
    pub fn map_row(&self, y: usize, row: &mut [f32], scratch: &mut RowScratch) {
        let w3 = self.steps.width * 3;
        row.copy_from_slice(&self.rgb[y * w3..(y + 1) * w3]);
        self.steps.map_in_place(y, row, scratch);
    }
}

impl PixelSteps<'_> {
    /// Picture row `y`, held in `row` (cleaned RGB), replaced by its display values.
    pub fn map_in_place(&self, y: usize, row: &mut [f32], scratch: &mut RowScratch) {
        map_in_place(self, y, row, scratch)
    }

    /// Steps after acuity for up to [`BLOCK`] interleaved pixels: the veil (Eq. 11,
    /// `(1 − share) L + Lv` with `Lv` from `veil`, three planes of the block's length),
    /// colour loss, the mapping, the display matrix and the gamut clip.
    #[inline(always)]
    fn map_block(&self, block: &mut [f32], veil: Option<(f32, [&[f32]; 3])>) {
        let n = block.len() / 3;
        let mut planes = [[0f32; BLOCK]; 3];
        for (i, p) in block.chunks_exact(3).enumerate() {
            for c in 0..3 {
                planes[c][i] = p[c];
            }
        }
        if let Some((k, lv)) = veil {
            for (plane, lv) in planes.iter_mut().zip(lv) {
                for (v, &l) in plane.iter_mut().zip(lv) {
                    *v = k * *v + l;
                }
            }
        }
        if let Some(colour) = &self.colour {
            colour.apply_planes(&mut planes, n);
        }
        let mut mult = [0f32; BLOCK];
        match &self.scale {
            Scale::Table(t) => t.fill(&dot_planes(self.luminance, &planes), &mut mult),
            Scale::Linear(s) => mult.fill(*s),
        }
        for plane in planes.iter_mut() {
            for (v, m) in plane.iter_mut().zip(&mult) {
                *v *= m;
            }
        }
        match &self.output {
            Output::Matrix {
                to_display,
                grey_row,
            } => {
                let mut out = to_display_planes(to_display, &planes);
                // The gamut test for the whole block (NaN fails it), then the clip when
                // a pixel is outside.
                let ok = |v: f32| (0.0..=1.0).contains(&v);
                let inside = (0..n).fold(true, |a, i| {
                    a & ok(out[0][i]) & ok(out[1][i]) & ok(out[2][i])
                });
                if !inside {
                    clip_planes(&mut out, grey_row.map(|v| v as f32));
                }
                for (i, p) in block.chunks_exact_mut(3).enumerate() {
                    p[0] = out[0][i];
                    p[1] = out[1][i];
                    p[2] = out[2][i];
                }
            }
            Output::Calibrated {
                calibration,
                luminance_row,
            } => {
                for (i, p) in block.chunks_exact_mut(3).enumerate() {
                    let c = [planes[0][i], planes[1][i], planes[2][i]].map(|v| v as f64);
                    let v = calibration.apply(c, *luminance_row);
                    for k in 0..3 {
                        p[k] = v[k] as f32;
                    }
                }
            }
        }
    }
}

candela_image::cpu_dispatch! {
    /// [`PixelSteps::map_in_place`], compiled twice (portable and AVX2).
    fn map_in_place(steps: &PixelSteps<'_>, y: usize, row: &mut [f32], scratch: &mut RowScratch) {
        if let Some((amap, pyr)) = &steps.acuity {
            amap.row_rates(y, &mut scratch.rate_line, &mut scratch.rates);
            pyr.blur_row(y, row, &scratch.rates, &mut scratch.levels);
        }
        // No closures here: they would be compiled apart, without the kernel's target
        // features.
        let mut veil_share = None;
        if let Some(v) = &steps.veil {
            veil::row_planes(
                y,
                steps.height,
                &v.image,
                &v.positions,
                &mut scratch.veil_line,
                &mut scratch.veil,
            );
            veil_share = Some((1.0 - v.share) as f32);
        }
        for (b, block) in row.chunks_mut(3 * BLOCK).enumerate() {
            let (start, end) = (b * BLOCK, b * BLOCK + block.len() / 3);
            let lv = match veil_share {
                Some(k) => {
                    let [r, g, b] = &scratch.veil;
                    Some((k, [&r[start..end], &g[start..end], &b[start..end]]))
                }
                None => None,
            };
            steps.map_block(block, lv);
        }
    }
}

/// Per-thread scratch space for [`RowMapper::map_row`].
#[derive(Debug, Default)]
pub struct RowScratch {
    veil_line: Vec<[f32; 3]>,
    veil: [Vec<f32>; 3],
    rate_line: Vec<f32>,
    rates: Vec<f32>,
    levels: Vec<Vec<f32>>,
}

/// `row · (r, g, b)` for every pixel of a block.
#[inline]
fn dot_planes(row: [f32; 3], planes: &[[f32; BLOCK]; 3]) -> [f32; BLOCK] {
    std::array::from_fn(|i| row[0] * planes[0][i] + row[1] * planes[1][i] + row[2] * planes[2][i])
}

/// A 3 × 3 matrix applied to every pixel of a block, in f32.
#[inline]
fn to_display_planes(m: &Mat3, planes: &[[f32; BLOCK]; 3]) -> [[f32; BLOCK]; 3] {
    let m = m.0.map(|r| r.map(|v| v as f32));
    std::array::from_fn(|c| dot_planes(m[c], planes))
}
