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
}

/// Spectral sampling of the band mode: 380 to 780 nm every 10 nm (the MGF grid).
pub const BAND_WAVELENGTHS: std::ops::RangeInclusive<u32> = 38..=78;

/// The wavelength triples a spectral render is split into (41 wavelengths, the last
/// triple padded with 0).
pub fn band_triples() -> Vec<[f64; 3]> {
    let wl: Vec<f64> = BAND_WAVELENGTHS.map(|k| k as f64 * 10.0).collect();
    wl.chunks(3)
        .map(|c| [c[0], *c.get(1).unwrap_or(&0.0), *c.get(2).unwrap_or(&0.0)])
        .collect()
}

/// CIE 1931 x̄ȳz̄ at a wavelength (zero for the padding wavelength 0).
pub fn cmf_at(wavelength: f64) -> [f64; 3] {
    if wavelength <= 0.0 {
        return [0.0; 3];
    }
    let c = Observer::Cie1931TwoDegree.cmfs();
    let g = c.grid();
    let i = ((wavelength - g.start()) / g.step()).round();
    if i < 0.0 || i as usize >= g.len() {
        return [0.0; 3];
    }
    c.table()[i as usize]
}

/// Σ s(λ) ȳ(λ) over the band wavelengths: the luminance a spectrum renders with in
/// band mode, per unit of its values.
fn band_luminance(s: &Spectrum) -> f64 {
    BAND_WAVELENGTHS
        .map(|k| {
            let l = k as f64 * 10.0;
            s.value_at(l, candela_color::Extrapolation::Zero) * cmf_at(l)[1]
        })
        .sum()
}

impl ColourSetup {
    /// Chooses the rendering space (`srgb`, `sharp`, `xyz`) and the dominant
    /// illuminant: `name` when given, D65 when the scene is daylit, else the mix of
    /// the emitter spectra weighted by their luminous flux (`parts`), else E.
    pub fn new(
        space: &str,
        name: Option<&str>,
        daylight: bool,
        parts: &[(f64, Spectrum)],
    ) -> Result<ColourSetup> {
        let space = match space.to_ascii_lowercase().as_str() {
            "srgb" => RgbSpace::srgb(),
            "sharp" => RgbSpace::sharp(),
            "xyz" => RgbSpace::xyz(),
            other => {
                return Err(RenderError::Options(format!(
                    "rendering space {other:?}: expected srgb, sharp or xyz"
                )))
            }
        };
        let cmfs = Observer::Cie1931TwoDegree.cmfs();
        let (spectrum, label) = match name {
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
        };
        let prefilter = Prefilter::new(space.clone(), &spectrum, Observer::Cie1931TwoDegree)
            .map_err(RenderError::Colour)?;
        let m: Mat3 = RgbSpace::srgb()
            .from_xyz_matrix()
            .mul(&space.to_xyz_matrix())
            .mul(&Mat3::diag(prefilter.white_rgb()));
        let mut to_output = [[0f32; 3]; 3];
        for (r, row) in to_output.iter_mut().enumerate() {
            for (c, v) in row.iter_mut().enumerate() {
                *v = m.0[r][c] as f32;
            }
        }
        let to_xyz = space
            .to_xyz_matrix()
            .mul(&Mat3::diag(prefilter.white_rgb()));
        let y_row = to_xyz.0[1].map(|v| v as f32);
        Ok(ColourSetup {
            prefilter,
            illuminant: label,
            to_output,
            y_row,
            bands: None,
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

    /// Luminous value of a spectrum relative to the flat spectrum on its grid
    /// (Y under equal energy of a reflectance).
    pub fn y_equal_energy(&self, s: &Spectrum) -> f64 {
        let cmfs = Observer::Cie1931TwoDegree.cmfs();
        let flat = Spectrum::new(s.wavelengths().to_vec(), vec![1.0; s.len()]).expect("same grid");
        match (cmfs.xyz_of(s), cmfs.xyz_of(&flat)) {
            (Ok(a), Ok(b)) if b[1] > 0.0 => a[1] / b[1],
            _ => 0.0,
        }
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
        let cmfs = Observer::Cie1931TwoDegree.cmfs();
        let Ok(xyz) = cmfs.xyz_of(s) else {
            return [1.0; 3];
        };
        if xyz[1] <= 0.0 {
            return [0.0; 3];
        }
        let rgb = self.prefilter.space().from_xyz(xyz.map(|c| c / xyz[1]));
        let w = self.prefilter.white_rgb();
        [rgb[0] / w[0], rgb[1] / w[1], rgb[2] / w[2]]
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

    /// Luminance (CIE Y, in units of 179 cd/m^2) of a rendered value.
    #[inline]
    pub fn luminance(&self, c: [f32; 3]) -> f32 {
        self.y_row[0] * c[0] + self.y_row[1] * c[1] + self.y_row[2] * c[2]
    }
}
