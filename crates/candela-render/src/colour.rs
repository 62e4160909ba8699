//! Colour handling of a render (seed App. C): the rendering space, the dominant
//! illuminant every spectrum is prefiltered for, and the matrix from rendered,
//! white-balanced values to the output picture's primaries (sRGB, D65) in absolute
//! colorimetry, so that the picture's Y is the scene's luminance / 179.

use crate::error::{RenderError, Result};
use candela_color::mgf_color::mgf_grid;
use candela_color::{illuminant, Mat3, Observer, Prefilter, RgbSpace, Spectrum};

/// Prefilter, output matrix and a description of the choice.
#[derive(Debug, Clone)]
pub struct ColourSetup {
    prefilter: Prefilter,
    /// What the dominant illuminant is, for reports and headers.
    pub illuminant: String,
    to_output: [[f32; 3]; 3],
    y_row: [f32; 3],
    /// Spectral band mode: the three channels are spectral values at these
    /// wavelengths (nm; 0 for an unused channel) instead of RGB.
    bands: Option<[f64; 3]>,
    /// Why the space was chosen, when it was chosen automatically.
    pub space_reason: Option<String>,
}

/// Spectral sampling of the band mode: 380 to 780 nm every 5 nm (twice the MGF grid,
/// so that products of spectra given every 10 nm are sampled finely enough).
const BAND_START_NM: f64 = 380.0;
/// Spacing of the band-mode wavelengths, nm.
const BAND_STEP_NM: f64 = 5.0;
/// Number of band-mode wavelengths (27 triples).
const BAND_COUNT: usize = 81;

/// The band-mode wavelengths, nm.
fn band_wavelengths() -> impl Iterator<Item = f64> {
    (0..BAND_COUNT).map(|k| BAND_START_NM + BAND_STEP_NM * k as f64)
}

/// The wavelength triples a spectral render is split into (81 wavelengths; a last
/// partial triple would be padded with 0).
pub fn band_triples() -> Vec<[f64; 3]> {
    let wl: Vec<f64> = band_wavelengths().collect();
    wl.chunks(3)
        .map(|c| [c[0], *c.get(1).unwrap_or(&0.0), *c.get(2).unwrap_or(&0.0)])
        .collect()
}

/// Integration weights of CIE 1931 x̄ȳz̄ for the band sample at `wavelength` (zero
/// for the padding wavelength 0): ∫ hat(λ) x̄ȳz̄(λ) dλ over 380–780 nm with the tent
/// function that is 1 at the sample and 0 at its neighbours, summed over the 1 nm CIE
/// table. A spectrum linear between the samples then integrates exactly as on the
/// 1 nm table, which is how the prefiltered mode and colour-science integrate the
/// linearly interpolated MGF data; point sampling the 10 nm grid instead is off by up
/// to 0.0012 in xy on the ColorChecker under A, D65 and F2.
pub fn cmf_at(wavelength: f64) -> [f64; 3] {
    if wavelength <= 0.0 {
        return [0.0; 3];
    }
    let c = Observer::Cie1931TwoDegree.cmfs();
    let g = c.grid();
    let lo = (wavelength - BAND_STEP_NM).max(BAND_START_NM);
    let hi =
        (wavelength + BAND_STEP_NM).min(BAND_START_NM + BAND_STEP_NM * (BAND_COUNT - 1) as f64);
    let mut w = [0.0; 3];
    for (i, row) in c.table().iter().enumerate() {
        let l = g.start() + g.step() * i as f64;
        if l < lo - 1e-9 || l > hi + 1e-9 {
            continue;
        }
        let t = 1.0 - (l - wavelength).abs() / BAND_STEP_NM;
        for (a, v) in w.iter_mut().zip(row) {
            *a += t * v * g.step();
        }
    }
    w
}

/// Σ s(λ) ȳ(λ) over the band wavelengths: the luminance a spectrum renders with in
/// band mode, per unit of its values.
fn band_luminance(s: &Spectrum) -> f64 {
    band_wavelengths()
        .map(|l| s.value_at(l, candela_color::Extrapolation::Zero) * cmf_at(l)[1])
        .sum()
}

/// Luminous value of a spectrum relative to the flat spectrum on its grid (Y under
/// equal energy of a reflectance).
pub fn y_equal_energy(s: &Spectrum) -> f64 {
    let cmfs = Observer::Cie1931TwoDegree.cmfs();
    let flat = Spectrum::new(s.wavelengths().to_vec(), vec![1.0; s.len()]).expect("same grid");
    match (cmfs.xyz_of(s), cmfs.xyz_of(&flat)) {
        (Ok(a), Ok(b)) if b[1] > 0.0 => a[1] / b[1],
        _ => 0.0,
    }
}

/// The dominant illuminant and its label (see [`ColourSetup::new`]): `name` is an
/// illuminant name or a two-column spectrum file.
fn dominant_illuminant(
    name: Option<&str>,
    daylight: bool,
    parts: &[(f64, Spectrum)],
) -> Result<(Spectrum, String)> {
    let cmfs = Observer::Cie1931TwoDegree.cmfs();
    Ok(match name {
        Some(n) if std::path::Path::new(n).is_file() => {
            let bad = |e: String| RenderError::Options(format!("--illuminant {n}: {e}"));
            let text = std::fs::read_to_string(n).map_err(|e| bad(e.to_string()))?;
            let s = candela_color::spectrum_csv::parse_spectrum_text(&text)
                .map_err(|e| bad(e.to_string()))?;
            (s, format!("{n} (spectrum file)"))
        }
        Some(n) => (
            illuminant::by_name(n).map_err(RenderError::Colour)?,
            n.to_string(),
        ),
        None if daylight => (
            illuminant::by_name("D65").map_err(RenderError::Colour)?,
            "D65 (daylight)".into(),
        ),
        None if !parts.is_empty() => {
            let grid = mgf_grid();
            let mut acc = vec![0.0; grid.len()];
            for (w, s) in parts {
                let y = cmfs.xyz_of(s).map_err(RenderError::Colour)?[1];
                if y <= 0.0 || !(w.is_finite() && *w > 0.0) {
                    continue;
                }
                let v = s.sample(&grid, candela_color::Extrapolation::Zero);
                for (a, b) in acc.iter_mut().zip(v) {
                    *a += w * b / y;
                }
            }
            if acc.iter().all(|&a| a <= 0.0) {
                (
                    illuminant::by_name("E").map_err(RenderError::Colour)?,
                    "E".into(),
                )
            } else {
                let s = Spectrum::new(grid.wavelengths(), acc).map_err(RenderError::Colour)?;
                let xyz = cmfs.xyz_of(&s).map_err(RenderError::Colour)?;
                let sum = xyz[0] + xyz[1] + xyz[2];
                let label = format!(
                    "emitters' mix (x {:.4}, y {:.4})",
                    xyz[0] / sum,
                    xyz[1] / sum
                );
                (s, label)
            }
        }
        None => (
            illuminant::by_name("E").map_err(RenderError::Colour)?,
            "E".into(),
        ),
    })
}

impl ColourSetup {
    /// Chooses the rendering space (`srgb`, `sharp`, `xyz`, `radiance` (Radiance's
    /// arithmetic, for comparisons with it), or `auto`: the one
    /// [`candela_color::working_space::rank_spaces`] predicts closest for the scene's
    /// `reflectances` under its emitters) and the dominant illuminant: `name` when
    /// given, D65 when the scene is daylit, else the mix of the emitter spectra weighted
    /// by their luminous flux (`parts`), else E.
    pub fn new(
        space: &str,
        name: Option<&str>,
        daylight: bool,
        parts: &[(f64, Spectrum)],
        reflectances: &[Spectrum],
    ) -> Result<ColourSetup> {
        let (spectrum, label) = dominant_illuminant(name, daylight, parts)?;
        let mut space_reason = None;
        let space = match space.to_ascii_lowercase().as_str() {
            "auto" => {
                // A sky's light is not among the emitters: add it with at least their
                // flux.
                let mut sources = parts.to_vec();
                if daylight {
                    let flux: f64 = parts.iter().map(|(w, _)| w.max(0.0)).sum();
                    sources.push((flux.max(1.0), spectrum.clone()));
                }
                let ranking =
                    candela_color::working_space::rank_spaces(&spectrum, &sources, reflectances)
                        .map_err(RenderError::Colour)?;
                space_reason = Some(ranking.reason());
                RgbSpace::by_name(ranking.chosen).map_err(RenderError::Colour)?
            }
            "srgb" => RgbSpace::srgb(),
            "sharp" => RgbSpace::sharp(),
            "radiance" => RgbSpace::radiance(),
            "xyz" => RgbSpace::xyz(),
            other => {
                return Err(RenderError::Options(format!(
                    "rendering space {other:?}: expected auto, sharp, srgb, xyz or radiance"
                )))
            }
        };
        let prefilter = Prefilter::new(space.clone(), &spectrum, Observer::Cie1931TwoDegree)
            .map_err(RenderError::Colour)?;
        let m: Mat3 = RgbSpace::srgb()
            .from_xyz_matrix()
            .mul(&prefilter.unbalance_matrix());
        let mut to_output = [[0f32; 3]; 3];
        for (r, row) in to_output.iter_mut().enumerate() {
            for (c, v) in row.iter_mut().enumerate() {
                *v = m.0[r][c] as f32;
            }
        }
        let to_xyz = prefilter.unbalance_matrix();
        let y_row = to_xyz.0[1].map(|v| v as f32);
        Ok(ColourSetup {
            prefilter,
            illuminant: label,
            to_output,
            y_row,
            bands: None,
            space_reason,
        })
    }

    /// The same setup switched to spectral band mode at `wavelengths`: reflectances and
    /// emissions become their spectral values there (emissions per unit luminance in
    /// the band sum), and the output matrix is left to the caller, which adds the
    /// bands up with the colour-matching functions.
    pub fn with_bands(mut self, wavelengths: [f64; 3]) -> ColourSetup {
        self.bands = Some(wavelengths);
        self.illuminant = format!(
            "spectral bands at {} nm",
            wavelengths
                .iter()
                .filter(|w| **w > 0.0)
                .map(|w| format!("{w:.0}"))
                .collect::<Vec<_>>()
                .join(", ")
        );
        let y = wavelengths.map(|w| cmf_at(w)[1] as f32);
        self.y_row = y;
        self.to_output = [[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]];
        self
    }

    /// The band wavelengths in band mode.
    pub fn bands(&self) -> Option<[f64; 3]> {
        self.bands
    }

    /// Name of the rendering space.
    pub fn space_name(&self) -> &str {
        self.prefilter.space().name()
    }

    /// Prefiltered, balanced reflectance (its spectral values in band mode).
    pub fn reflectance_rgb(&self, s: &Spectrum) -> [f64; 3] {
        if let Some(b) = self.bands {
            return b.map(|w| {
                if w > 0.0 {
                    s.value_at(w, candela_color::Extrapolation::Constant)
                } else {
                    0.0
                }
            });
        }
        self.prefilter.reflectance_rgb(s).unwrap_or([0.0; 3])
    }

    /// Balanced rendering-space colour of an emission spectrum scaled to Y = 1.
    pub fn unit_luminance_rgb(&self, s: &Spectrum) -> [f64; 3] {
        if let Some(b) = self.bands {
            let y = band_luminance(s);
            return b.map(|w| {
                if w > 0.0 && y > 0.0 {
                    s.value_at(w, candela_color::Extrapolation::Zero) / y
                } else {
                    0.0
                }
            });
        }
        self.prefilter.unit_source_rgb(s).unwrap_or([1.0; 3])
    }

    /// Rendered, balanced value → linear sRGB (D65) of the output picture.
    #[inline]
    pub fn to_output(&self, c: [f32; 3]) -> [f32; 3] {
        let m = &self.to_output;
        [
            m[0][0] * c[0] + m[0][1] * c[1] + m[0][2] * c[2],
            m[1][0] * c[0] + m[1][1] * c[1] + m[1][2] * c[2],
            m[2][0] * c[0] + m[2][1] * c[1] + m[2][2] * c[2],
        ]
    }

    /// The inverse of the output matrix: linear sRGB (D65) to the rendering space.
    pub fn output_to_render(&self) -> [[f32; 3]; 3] {
        let m = self.to_output.map(|r| r.map(|v| v as f64));
        let det = m[0][0] * (m[1][1] * m[2][2] - m[1][2] * m[2][1])
            - m[0][1] * (m[1][0] * m[2][2] - m[1][2] * m[2][0])
            + m[0][2] * (m[1][0] * m[2][1] - m[1][1] * m[2][0]);
        let inv = |r: usize, c: usize| {
            let (r1, r2) = ((c + 1) % 3, (c + 2) % 3);
            let (c1, c2) = ((r + 1) % 3, (r + 2) % 3);
            (m[r1][c1] * m[r2][c2] - m[r1][c2] * m[r2][c1]) / det
        };
        let mut out = [[0f32; 3]; 3];
        for (r, row) in out.iter_mut().enumerate() {
            for (c, v) in row.iter_mut().enumerate() {
                *v = inv(r, c) as f32;
            }
        }
        out
    }

    /// Luminance (CIE Y, in units of 179 cd/m^2) of a rendered value.
    #[inline]
    pub fn luminance(&self, c: [f32; 3]) -> f32 {
        self.y_row[0] * c[0] + self.y_row[1] * c[1] + self.y_row[2] * c[2]
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn band_weights_integrate_piecewise_linear_spectra_exactly() {
        // A flat spectrum and a ramp are linear between the samples: the weights must
        // give the 1 nm table's sums over 380..780 nm.
        let c = Observer::Cie1931TwoDegree.cmfs();
        let g = c.grid();
        for slope in [0.0, 0.01] {
            let f = |l: f64| 1.0 + slope * (l - 380.0);
            let mut want = [0.0; 3];
            for (i, row) in c.table().iter().enumerate() {
                let l = g.start() + g.step() * i as f64;
                if (380.0..=780.0).contains(&l) {
                    for k in 0..3 {
                        want[k] += f(l) * row[k] * g.step();
                    }
                }
            }
            let mut got = [0.0; 3];
            for l in band_wavelengths() {
                let w = cmf_at(l);
                for k in 0..3 {
                    got[k] += f(l) * w[k];
                }
            }
            for k in 0..3 {
                assert!(
                    (got[k] - want[k]).abs() < 1e-9 * want[k],
                    "{got:?} {want:?}"
                );
            }
        }
        assert_eq!(band_triples().len(), 27);
        assert_eq!(cmf_at(0.0), [0.0; 3]);
    }
}
