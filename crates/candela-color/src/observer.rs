//! CIE standard observers and tristimulus integration (seed App. C Eq. 1).

use std::sync::OnceLock;

use crate::data;
use crate::error::{ColorError, Result};
use crate::spectrum::{Extrapolation, Grid, Spectrum};
use crate::Xyz;

/// A CIE standard colorimetric observer.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Observer {
    /// CIE 1931 2-degree observer (the one MGF and App. C use).
    Cie1931TwoDegree,
    /// CIE 1964 10-degree supplementary observer.
    Cie1964TenDegree,
}

/// Colour-matching functions x̄, ȳ, z̄ on a uniform grid.
#[derive(Debug, Clone)]
pub struct Cmfs {
    grid: Grid,
    /// x̄, ȳ, z̄ interleaved per wavelength, for cache-friendly integration.
    xyz: Vec<[f64; 3]>,
}

impl Cmfs {
    fn from_table(t: &data::Table) -> Cmfs {
        let start = t.wavelengths[0];
        let step = t.wavelengths[1] - start;
        let grid = Grid::new(start, *t.wavelengths.last().unwrap(), step)
            .expect("CMF table grid is valid");
        let xyz = (0..t.wavelengths.len())
            .map(|i| [t.values[0][i], t.values[1][i], t.values[2][i]])
            .collect();
        Cmfs { grid, xyz }
    }

    /// The wavelength grid of the tables (360..830 nm, 1 nm).
    pub fn grid(&self) -> &Grid {
        &self.grid
    }

    /// x̄, ȳ, z̄ at each grid wavelength.
    pub fn table(&self) -> &[[f64; 3]] {
        &self.xyz
    }

    /// One function (0 = x̄, 1 = ȳ, 2 = z̄) as a spectrum.
    pub fn component(&self, k: usize) -> Spectrum {
        Spectrum::new(
            self.grid.wavelengths(),
            self.xyz.iter().map(|v| v[k]).collect(),
        )
        .expect("CMF grid is valid")
    }

    /// Σ v(λ) x̄(λ) Δλ etc. for values already sampled on [`Cmfs::grid`].
    ///
    /// This is the discrete form of Eq. 1 used by CIE 015 for 1 nm data. Panics only if
    /// `values` has the wrong length, which is a programming error.
    #[inline]
    pub fn integrate_sampled(&self, values: &[f64]) -> Xyz {
        assert_eq!(
            values.len(),
            self.xyz.len(),
            "values must be on the CMF grid"
        );
        let (mut x, mut y, mut z) = (0.0, 0.0, 0.0);
        for (v, c) in values.iter().zip(&self.xyz) {
            x += v * c[0];
            y += v * c[1];
            z += v * c[2];
        }
        let d = self.grid.step();
        [x * d, y * d, z * d]
    }

    /// Unnormalised tristimulus values of an emission spectrum (Eq. 1 with ρ = 1):
    /// the spectrum is resampled onto the CMF grid, zero outside its range.
    ///
    /// For a spectral radiance in W/(sr·m²·nm), `683 * Y` is luminance in cd/m².
    pub fn xyz_of(&self, s: &Spectrum) -> Result<Xyz> {
        self.check_overlap(s)?;
        Ok(self.integrate_sampled(&s.sample(&self.grid, Extrapolation::Zero)))
    }

    /// Tristimulus values of a reflectance (or transmittance) under an illuminant,
    /// normalised so the perfect reflector has Y = 1 (Eq. 1 divided by the white's Y).
    ///
    /// Both spectra are resampled onto the CMF grid with constant extrapolation past
    /// their measured ends, the CIE 015 practice for truncated tables.
    pub fn xyz_reflective(&self, reflectance: &Spectrum, illuminant: &Spectrum) -> Result<Xyz> {
        self.check_overlap(reflectance)?;
        self.check_overlap(illuminant)?;
        let r = reflectance.sample(&self.grid, Extrapolation::Constant);
        let i = illuminant.sample(&self.grid, Extrapolation::Constant);
        let ri: Vec<f64> = r.iter().zip(&i).map(|(a, b)| a * b).collect();
        let white = self.integrate_sampled(&i);
        if white[1] <= 0.0 {
            return Err(ColorError::OutOfRange {
                what: "illuminant luminance".into(),
                value: white[1],
                range: "> 0".into(),
            });
        }
        let xyz = self.integrate_sampled(&ri);
        Ok([xyz[0] / white[1], xyz[1] / white[1], xyz[2] / white[1]])
    }

    /// White point of an illuminant, normalised to Y = 1.
    pub fn white_of(&self, illuminant: &Spectrum) -> Result<Xyz> {
        self.check_overlap(illuminant)?;
        let w = self.integrate_sampled(&illuminant.sample(&self.grid, Extrapolation::Constant));
        if w[1] <= 0.0 {
            return Err(ColorError::OutOfRange {
                what: "illuminant luminance".into(),
                value: w[1],
                range: "> 0".into(),
            });
        }
        Ok([w[0] / w[1], 1.0, w[2] / w[1]])
    }

    fn check_overlap(&self, s: &Spectrum) -> Result<()> {
        let (lo, hi) = s.range();
        if hi < self.grid.start() || lo > self.grid.end() {
            return Err(ColorError::NoOverlap {
                lo,
                hi,
                cmf_lo: self.grid.start(),
                cmf_hi: self.grid.end(),
            });
        }
        Ok(())
    }
}

/// Precomputed Eq. 1 weights S(λ) x̄(λ) Δλ / Σ S ȳ Δλ for one illuminant on the CMF grid:
/// the reflective tristimulus integral of a spectrum sampled on that grid becomes three
/// dot products. This is the fast path for converting many spectra at once.
#[derive(Debug, Clone)]
pub struct TristimulusWeights {
    x: Vec<f64>,
    y: Vec<f64>,
    z: Vec<f64>,
}

/// x̄, ȳ, z̄ sums of one row in a single pass with eight partial sums per component, so
/// the compiler keeps whole vector registers busy. `fused` selects `mul_add`, which is
/// only fast where the CPU has FMA (see [`TristimulusWeights::apply_many`]).
#[inline(always)]
fn xyz_row<const FUSED: bool>(v: &[f64], wx: &[f64], wy: &[f64], wz: &[f64]) -> Xyz {
    const L: usize = 8;
    let n = v.len().min(wx.len()).min(wy.len()).min(wz.len());
    let (mut ax, mut ay, mut az) = ([0.0f64; L], [0.0f64; L], [0.0f64; L]);
    let chunks = n / L;
    let (v8, wx8, wy8, wz8) = (
        v[..chunks * L].chunks_exact(L),
        wx[..chunks * L].chunks_exact(L),
        wy[..chunks * L].chunks_exact(L),
        wz[..chunks * L].chunks_exact(L),
    );
    for (((vc, xc), yc), zc) in v8.zip(wx8).zip(wy8).zip(wz8) {
        for k in 0..L {
            let vi = vc[k];
            if FUSED {
                ax[k] = vi.mul_add(xc[k], ax[k]);
                ay[k] = vi.mul_add(yc[k], ay[k]);
                az[k] = vi.mul_add(zc[k], az[k]);
            } else {
                ax[k] += vi * xc[k];
                ay[k] += vi * yc[k];
                az[k] += vi * zc[k];
            }
        }
    }
    let (mut tx, mut ty, mut tz) = (0.0, 0.0, 0.0);
    for i in chunks * L..n {
        tx += v[i] * wx[i];
        ty += v[i] * wy[i];
        tz += v[i] * wz[i];
    }
    let sum = |a: [f64; L]| ((a[0] + a[1]) + (a[2] + a[3])) + ((a[4] + a[5]) + (a[6] + a[7]));
    [sum(ax) + tx, sum(ay) + ty, sum(az) + tz]
}

/// The row loop compiled for AVX2 and FMA; only called after runtime detection.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2,fma")]
unsafe fn rows_avx2_fma(rows: &[f64], n: usize, w: &TristimulusWeights, out: &mut [Xyz]) {
    for (row, o) in rows.chunks_exact(n).zip(out.iter_mut()) {
        *o = xyz_row::<true>(row, &w.x, &w.y, &w.z);
    }
}

fn rows_portable(rows: &[f64], n: usize, w: &TristimulusWeights, out: &mut [Xyz]) {
    for (row, o) in rows.chunks_exact(n).zip(out.iter_mut()) {
        *o = xyz_row::<false>(row, &w.x, &w.y, &w.z);
    }
}

impl TristimulusWeights {
    /// Number of samples each input spectrum must have (the CMF grid length).
    pub fn len(&self) -> usize {
        self.x.len()
    }

    /// Never true: the CMF grid has samples.
    pub fn is_empty(&self) -> bool {
        self.x.is_empty()
    }

    /// XYZ (white Y = 1) of one reflectance sampled on the CMF grid.
    #[inline]
    pub fn apply(&self, values: &[f64]) -> Xyz {
        assert_eq!(values.len(), self.x.len(), "values must be on the CMF grid");
        xyz_row::<false>(values, &self.x, &self.y, &self.z)
    }

    /// XYZ of many reflectances stored row after row in `values`, in parallel blocks,
    /// with an AVX2/FMA inner loop where the CPU has it (detected at run time).
    pub fn apply_many(&self, values: &[f64]) -> Vec<Xyz> {
        use rayon::prelude::*;
        let n = self.x.len();
        assert_eq!(
            values.len() % n,
            0,
            "values must be whole rows on the CMF grid"
        );
        let rows = values.len() / n;
        let mut out = vec![[0.0; 3]; rows];
        const BLOCK: usize = 256;
        out.par_chunks_mut(BLOCK)
            .zip(values.par_chunks(BLOCK * n))
            .for_each(|(o, v)| self.rows(v, n, o));
        out
    }

    fn rows(&self, rows: &[f64], n: usize, out: &mut [Xyz]) {
        #[cfg(target_arch = "x86_64")]
        {
            if std::arch::is_x86_feature_detected!("avx2")
                && std::arch::is_x86_feature_detected!("fma")
            {
                // SAFETY: the CPU supports the features the function is compiled for.
                unsafe { rows_avx2_fma(rows, n, self, out) };
                return;
            }
        }
        rows_portable(rows, n, self, out)
    }
}

impl Cmfs {
    /// Eq. 1 weights for reflectances under `illuminant` (resampled onto the CMF grid,
    /// constant past its ends), normalised so the perfect reflector has Y = 1.
    pub fn weights(&self, illuminant: &Spectrum) -> Result<TristimulusWeights> {
        self.check_overlap(illuminant)?;
        let s = illuminant.sample(&self.grid, Extrapolation::Constant);
        let white_y = self.integrate_sampled(&s)[1];
        if white_y <= 0.0 {
            return Err(ColorError::OutOfRange {
                what: "illuminant luminance".into(),
                value: white_y,
                range: "> 0".into(),
            });
        }
        let k = self.grid.step() / white_y;
        let comp = |c: usize| {
            s.iter()
                .zip(&self.xyz)
                .map(|(si, cm)| si * cm[c] * k)
                .collect()
        };
        Ok(TristimulusWeights {
            x: comp(0),
            y: comp(1),
            z: comp(2),
        })
    }
}

impl Cmfs {
    /// Eq. 1 weights folded onto the wavelengths a reflectance was measured at (e.g. a
    /// 5 nm or 10 nm table): applying them to the raw samples gives exactly what
    /// [`Cmfs::xyz_reflective`] gives after linear resampling to 1 nm (constant past the
    /// ends), since resampling is linear. Far fewer multiplications per spectrum.
    pub fn weights_for_samples(
        &self,
        illuminant: &Spectrum,
        wavelengths: &[f64],
    ) -> Result<TristimulusWeights> {
        // Validate the grid the same way a spectrum does.
        let probe = Spectrum::new(wavelengths.to_vec(), vec![0.0; wavelengths.len()])?;
        self.check_overlap(&probe)?;
        let fine = self.weights(illuminant)?;
        let m = wavelengths.len();
        let (mut x, mut y, mut z) = (vec![0.0; m], vec![0.0; m], vec![0.0; m]);
        let mut add = |j: usize, f: f64, i: usize| {
            x[j] += f * fine.x[i];
            y[j] += f * fine.y[i];
            z[j] += f * fine.z[i];
        };
        let mut j = 0;
        for i in 0..self.grid.len() {
            let w = self.grid.wavelength(i);
            if w <= wavelengths[0] {
                add(0, 1.0, i);
            } else if w >= wavelengths[m - 1] {
                add(m - 1, 1.0, i);
            } else {
                while wavelengths[j + 1] < w {
                    j += 1;
                }
                let t = (w - wavelengths[j]) / (wavelengths[j + 1] - wavelengths[j]);
                add(j, 1.0 - t, i);
                add(j + 1, t, i);
            }
        }
        Ok(TristimulusWeights { x, y, z })
    }
}

impl Observer {
    /// The observer's colour-matching functions at 1 nm, 360..830 nm.
    pub fn cmfs(self) -> &'static Cmfs {
        static TWO: OnceLock<Cmfs> = OnceLock::new();
        static TEN: OnceLock<Cmfs> = OnceLock::new();
        match self {
            Observer::Cie1931TwoDegree => {
                TWO.get_or_init(|| Cmfs::from_table(data::cie1931_2deg()))
            }
            Observer::Cie1964TenDegree => {
                TEN.get_or_init(|| Cmfs::from_table(data::cie1964_10deg()))
            }
        }
    }

    /// Parse `2`, `1931`, `10`, `1964`.
    pub fn from_name(name: &str) -> Result<Observer> {
        match name.trim().to_ascii_lowercase().as_str() {
            "2" | "1931" | "cie1931" | "2deg" => Ok(Observer::Cie1931TwoDegree),
            "10" | "1964" | "cie1964" | "10deg" => Ok(Observer::Cie1964TenDegree),
            _ => Err(ColorError::UnknownName {
                kind: "observer",
                name: name.into(),
                known: "2 (CIE 1931), 10 (CIE 1964)".into(),
            }),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn cmf_peaks_are_the_cie_values() {
        let c = Observer::Cie1931TwoDegree.cmfs();
        // ȳ(555 nm) = 1.0 exactly in the CIE 1931 table; x̄(600 nm) = 1.0622.
        assert_eq!(c.table()[555 - 360][1], 1.0);
        assert!((c.table()[600 - 360][0] - 1.0622).abs() < 1e-4);
        assert_eq!(c.grid().len(), 471);
    }

    #[test]
    fn equal_energy_white_is_at_one_third() {
        for obs in [Observer::Cie1931TwoDegree, Observer::Cie1964TenDegree] {
            let c = obs.cmfs();
            let e = Spectrum::constant(c.grid(), 1.0);
            let xyz = c.xyz_of(&e).unwrap();
            let s = xyz[0] + xyz[1] + xyz[2];
            assert!((xyz[0] / s - 1.0 / 3.0).abs() < 2e-4, "{obs:?}");
            assert!((xyz[1] / s - 1.0 / 3.0).abs() < 2e-4, "{obs:?}");
            // Integral of ȳ over the 1931 table is 106.857 (CIE 015).
            if obs == Observer::Cie1931TwoDegree {
                assert!((xyz[1] - 106.857).abs() < 0.01);
            }
        }
    }

    #[test]
    fn weights_agree_with_direct_integration() {
        let c = Observer::Cie1931TwoDegree.cmfs();
        let ill = Spectrum::from_fn(c.grid(), |w| 50.0 + (w - 360.0) * 0.2);
        let refl = Spectrum::from_fn(c.grid(), |w| 0.5 + 0.4 * (w / 40.0).sin());
        let direct = c.xyz_reflective(&refl, &ill).unwrap();
        let w = c.weights(&ill).unwrap();
        let fast = w.apply(refl.values());
        let many = w.apply_many(&[refl.values(), refl.values()].concat());
        for k in 0..3 {
            assert!((fast[k] - direct[k]).abs() < 1e-12);
            assert!((many[1][k] - direct[k]).abs() < 1e-12);
        }
    }

    #[test]
    fn folded_weights_equal_resample_then_integrate() {
        let c = Observer::Cie1931TwoDegree.cmfs();
        let ill = crate::illuminant::by_name("F2").unwrap();
        let grid = Grid::new(380.0, 780.0, 5.0).unwrap();
        let refl = Spectrum::from_fn(&grid, |w| 0.5 + 0.4 * (w / 30.0).sin());
        let direct = c.xyz_reflective(&refl, &ill).unwrap();
        let w = c.weights_for_samples(&ill, refl.wavelengths()).unwrap();
        assert_eq!(w.len(), 81);
        let fast = w.apply(refl.values());
        let many = w.apply_many(refl.values());
        for k in 0..3 {
            assert!((fast[k] - direct[k]).abs() < 1e-12, "{fast:?} {direct:?}");
            assert!((many[0][k] - direct[k]).abs() < 1e-12);
        }
        assert!(c.weights_for_samples(&ill, &[500.0, 400.0]).is_err());
    }

    #[test]
    fn disjoint_spectrum_is_an_error() {
        let s = Spectrum::new(vec![900.0, 1000.0], vec![1.0, 1.0]).unwrap();
        assert!(matches!(
            Observer::Cie1931TwoDegree.cmfs().xyz_of(&s),
            Err(ColorError::NoOverlap { .. })
        ));
    }
}
