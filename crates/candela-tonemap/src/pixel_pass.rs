//! The last stage of histogram adjustment (seed App. F §6, after the histogram): every
//! picture row through acuity loss, the veil (Eq. 11), colour loss (Eq. 13), the
//! brightness mapping (Eq. 4) and the conversion to display RGB with its gamut clip.
//!
//! Rows are mapped one at a time into a caller's buffer, so that a writer can take
//! them straight to 8-bit codes without a second picture in memory. The arithmetic is in
//! f32 over blocks of [`BLOCK`] pixels held as three planes, which the compiler turns
//! into vector loops (AVX2 where the CPU has it); pixels that leave the display gamut
//! and the rare colour-loss and calibration steps go through the exact f64 paths.

use candela_color::Mat3;

use crate::acuity::{AcuityMap, Pyramid};
use crate::calibration::MacbethCalibration;
use crate::display::clip_to_gamut;
use crate::foveal::FovealImage;
use crate::histogram::MultiplierTable;
use crate::mesopic::ColourLoss;
use crate::veil;
use crate::vision;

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
    pub columns: Vec<(usize, f32)>,
}

/// Everything the row pass needs, prepared once per picture.
pub struct RowMapper<'a> {
    pub(crate) rgb: std::borrow::Cow<'a, [f32]>,
    pub(crate) width: usize,
    pub(crate) height: usize,
    pub(crate) acuity: Option<(AcuityMap, Pyramid)>,
    pub(crate) veil: Option<Veil>,
    pub(crate) colour: Option<ColourLoss>,
    /// Picture values to cd/m² of Y, for the colour-loss pre-test.
    pub(crate) colour_y: [f32; 3],
    /// Picture values to the luminance the mapping is indexed by, cd/m².
    pub(crate) luminance: [f32; 3],
    pub(crate) scale: Scale,
    pub(crate) output: Output<'a>,
}

impl RowMapper<'_> {
    /// Picture width in pixels.
    pub fn width(&self) -> usize {
        self.width
    }

    /// Picture height in pixels.
    pub fn height(&self) -> usize {
        self.height
    }

    /// Display values (1 = Ldmax, in the display's primaries and gamut) of picture row
    /// `y` into `row` (3 · width values); `scratch` is reused between calls.
    pub fn map_row(&self, y: usize, row: &mut [f32], scratch: &mut RowScratch) {
        map_row(self, y, row, scratch)
    }

    /// Steps after the veil for up to [`BLOCK`] interleaved pixels.
    #[inline(always)]
    fn map_block(&self, block: &mut [f32]) {
        let n = block.len() / 3;
        let mut planes = [[0f32; BLOCK]; 3];
        for (i, p) in block.chunks_exact(3).enumerate() {
            for c in 0..3 {
                planes[c][i] = p[c];
            }
        }
        if let Some(colour) = &self.colour {
            // Only pixels below the mesopic top change; the test has a margin for
            // rounding, and the exact step decides.
            let top = (vision::TOP_MESOPIC * 1.001) as f32;
            let ys = dot_planes(self.colour_y, &planes);
            for i in (0..n).filter(|&i| ys[i] < top) {
                let mut p = [planes[0][i], planes[1][i], planes[2][i]];
                colour.apply(&mut p);
                for c in 0..3 {
                    planes[c][i] = p[c];
                }
            }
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
                let out = to_display_planes(to_display, &planes);
                for (i, p) in block.chunks_exact_mut(3).enumerate() {
                    let d = [out[0][i], out[1][i], out[2][i]];
                    if d.iter().all(|v| (0.0..=1.0).contains(v)) {
                        p.copy_from_slice(&d);
                    } else {
                        let c = clip_to_gamut(d.map(|v| v as f64), *grey_row);
                        for k in 0..3 {
                            p[k] = c[k] as f32;
                        }
                    }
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
    /// [`RowMapper::map_row`], compiled twice (portable and AVX2).
    fn map_row(mapper: &RowMapper<'_>, y: usize, row: &mut [f32], scratch: &mut RowScratch) {
        let w = mapper.width;
        match &mapper.acuity {
            Some((amap, pyr)) => {
                for (x, p) in row.chunks_exact_mut(3).enumerate() {
                    p.copy_from_slice(&pyr.sample(x, y, amap.rate_at(x, y, w, mapper.height)));
                }
            }
            None => row.copy_from_slice(&mapper.rgb[y * w * 3..(y + 1) * w * 3]),
        }
        if let Some(v) = &mapper.veil {
            veil::add_to_row(
                row,
                y,
                mapper.height,
                &v.image,
                v.share,
                &v.columns,
                &mut scratch.veil_line,
            );
        }
        for block in row.chunks_mut(3 * BLOCK) {
            mapper.map_block(block);
        }
    }
}

/// Per-thread scratch space for [`RowMapper::map_row`].
#[derive(Debug, Default)]
pub struct RowScratch {
    veil_line: Vec<[f32; 3]>,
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
