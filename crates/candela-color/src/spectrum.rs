//! Sampled spectral distributions on arbitrary wavelength grids.
//!
//! Seed App. C Eq. 1 integrates source and material spectra against the CIE observer;
//! App. B `cspec` gives spectra on evenly spaced grids of any range. A [`Spectrum`] keeps
//! the grid it was measured on and is resampled by linear interpolation (the CIE 015
//! recommendation for measured data) onto whatever grid a calculation needs.

use crate::error::{finite, ColorError, Result};

/// What a spectrum is taken to be outside the wavelengths it was measured on.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Extrapolation {
    /// Zero outside the measured range (MGF `cspec` semantics, App. B; emission spectra).
    Zero,
    /// The nearest measured value (CIE 015 / ASTM E308 practice for truncated
    /// reflectance and illuminant tables).
    Constant,
}

/// An evenly spaced wavelength grid: `count` samples from `start` nm every `step` nm.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Grid {
    start: f64,
    step: f64,
    count: usize,
}

impl Grid {
    /// The grid from `start` to `end` nm inclusive every `step` nm.
    pub fn new(start: f64, end: f64, step: f64) -> Result<Grid> {
        finite("grid start", start)?;
        finite("grid end", end)?;
        finite("grid step", step)?;
        if start <= 0.0 || end < start || step <= 0.0 {
            return Err(ColorError::InvalidGrid(format!(
                "start {start} nm, end {end} nm, step {step} nm: need 0 < start <= end and step > 0"
            )));
        }
        let count = ((end - start) / step + 1e-9).floor() + 1.0;
        if !count.is_finite() || count > 1e6 {
            return Err(ColorError::InvalidGrid(format!(
                "{start}..{end} nm every {step} nm is {count:e} samples, more than 1e6"
            )));
        }
        let n = count as usize;
        Ok(Grid {
            start,
            step,
            count: n,
        })
    }

    /// 360..830 nm every 1 nm: the range of the CIE colour-matching function tables.
    pub fn cie_1nm() -> Grid {
        Grid {
            start: 360.0,
            step: 1.0,
            count: 471,
        }
    }

    /// 380..780 nm every 5 nm.
    pub fn visible_5nm() -> Grid {
        Grid {
            start: 380.0,
            step: 5.0,
            count: 81,
        }
    }

    /// First wavelength in nm.
    pub fn start(&self) -> f64 {
        self.start
    }

    /// Spacing in nm.
    pub fn step(&self) -> f64 {
        self.step
    }

    /// Number of samples.
    pub fn len(&self) -> usize {
        self.count
    }

    /// True for a grid without samples (never produced by [`Grid::new`]).
    pub fn is_empty(&self) -> bool {
        self.count == 0
    }

    /// Last wavelength in nm.
    pub fn end(&self) -> f64 {
        self.wavelength(self.count - 1)
    }

    /// Wavelength of sample `i`.
    pub fn wavelength(&self, i: usize) -> f64 {
        self.start + self.step * i as f64
    }

    /// All wavelengths.
    pub fn wavelengths(&self) -> Vec<f64> {
        (0..self.count).map(|i| self.wavelength(i)).collect()
    }
}

/// A spectral distribution: values at strictly increasing, positive wavelengths in nm.
#[derive(Debug, Clone, PartialEq)]
pub struct Spectrum {
    wavelengths: Vec<f64>,
    values: Vec<f64>,
}

impl Spectrum {
    /// A spectrum from explicit wavelengths (nm, strictly increasing, positive) and values.
    pub fn new(wavelengths: Vec<f64>, values: Vec<f64>) -> Result<Spectrum> {
        if wavelengths.len() != values.len() {
            return Err(ColorError::LengthMismatch {
                wavelengths: wavelengths.len(),
                values: values.len(),
            });
        }
        if wavelengths.is_empty() {
            return Err(ColorError::InvalidGrid("no samples".into()));
        }
        for (i, &wl) in wavelengths.iter().enumerate() {
            finite("wavelength", wl)?;
            if wl <= 0.0 {
                return Err(ColorError::InvalidGrid(format!(
                    "wavelength {wl} nm at index {i} is not positive"
                )));
            }
            if i > 0 && wl <= wavelengths[i - 1] {
                return Err(ColorError::InvalidGrid(format!(
                    "wavelengths not increasing at index {i} ({} then {wl} nm)",
                    wavelengths[i - 1]
                )));
            }
        }
        for &v in &values {
            finite("spectral value", v)?;
        }
        Ok(Spectrum {
            wavelengths,
            values,
        })
    }

    /// Values evenly spaced from `start` to `end` nm inclusive (MGF `cspec l_min l_max v1..vN`).
    pub fn evenly_spaced(start: f64, end: f64, values: Vec<f64>) -> Result<Spectrum> {
        finite("start wavelength", start)?;
        finite("end wavelength", end)?;
        let n = values.len();
        if n < 2 {
            return Err(ColorError::InvalidGrid(format!(
                "need at least 2 values between {start} and {end} nm, got {n}"
            )));
        }
        let step = (end - start) / (n - 1) as f64;
        let wl = (0..n).map(|i| start + step * i as f64).collect();
        Spectrum::new(wl, values)
    }

    /// A spectrum on `grid` with values from `f(wavelength)`.
    pub fn from_fn(grid: &Grid, f: impl Fn(f64) -> f64) -> Spectrum {
        let wavelengths = grid.wavelengths();
        let values = wavelengths.iter().map(|&w| f(w)).collect();
        Spectrum {
            wavelengths,
            values,
        }
    }

    /// A constant spectrum on `grid`.
    pub fn constant(grid: &Grid, value: f64) -> Spectrum {
        Spectrum::from_fn(grid, |_| value)
    }

    /// The wavelengths in nm.
    pub fn wavelengths(&self) -> &[f64] {
        &self.wavelengths
    }

    /// The values.
    pub fn values(&self) -> &[f64] {
        &self.values
    }

    /// Number of samples.
    pub fn len(&self) -> usize {
        self.values.len()
    }

    /// Always false: a spectrum has at least one sample.
    pub fn is_empty(&self) -> bool {
        self.values.is_empty()
    }

    /// Shortest and longest wavelength.
    pub fn range(&self) -> (f64, f64) {
        (self.wavelengths[0], *self.wavelengths.last().unwrap())
    }

    /// The value at `wavelength` by linear interpolation between neighbouring samples.
    pub fn value_at(&self, wavelength: f64, outside: Extrapolation) -> f64 {
        let wl = &self.wavelengths;
        let (lo, hi) = self.range();
        if wavelength < lo || wavelength > hi {
            return match outside {
                Extrapolation::Zero => 0.0,
                Extrapolation::Constant if wavelength < lo => self.values[0],
                Extrapolation::Constant => *self.values.last().unwrap(),
            };
        }
        // First index with wl[i] >= wavelength.
        let i = wl.partition_point(|&w| w < wavelength);
        if wl[i] == wavelength {
            return self.values[i];
        }
        let t = (wavelength - wl[i - 1]) / (wl[i] - wl[i - 1]);
        self.values[i - 1] + t * (self.values[i] - self.values[i - 1])
    }

    /// Sample this spectrum at every wavelength of `grid` (linear interpolation).
    pub fn sample(&self, grid: &Grid, outside: Extrapolation) -> Vec<f64> {
        let mut out = Vec::with_capacity(grid.len());
        let wl = &self.wavelengths;
        let mut j = 0; // wl[j] <= target < wl[j+1] as targets increase
        for i in 0..grid.len() {
            let target = grid.wavelength(i);
            if target < wl[0] || target > *wl.last().unwrap() {
                out.push(self.value_at(target, outside));
                continue;
            }
            while j + 1 < wl.len() && wl[j + 1] <= target {
                j += 1;
            }
            if wl[j] == target || j + 1 == wl.len() {
                out.push(self.values[j]);
            } else {
                let t = (target - wl[j]) / (wl[j + 1] - wl[j]);
                out.push(self.values[j] + t * (self.values[j + 1] - self.values[j]));
            }
        }
        out
    }

    /// This spectrum resampled onto `grid` by linear interpolation.
    pub fn resample(&self, grid: &Grid, outside: Extrapolation) -> Spectrum {
        Spectrum {
            wavelengths: grid.wavelengths(),
            values: self.sample(grid, outside),
        }
    }

    /// A new spectrum on this grid with `f` applied to every value.
    pub fn map(&self, f: impl Fn(f64) -> f64) -> Spectrum {
        Spectrum {
            wavelengths: self.wavelengths.clone(),
            values: self.values.iter().map(|&v| f(v)).collect(),
        }
    }

    /// Every value multiplied by `k`.
    pub fn scaled(&self, k: f64) -> Spectrum {
        self.map(|v| v * k)
    }

    fn combine(
        &self,
        other: &Spectrum,
        outside: Extrapolation,
        f: impl Fn(f64, f64) -> f64,
    ) -> Spectrum {
        let values = self
            .wavelengths
            .iter()
            .zip(&self.values)
            .map(|(&w, &a)| f(a, other.value_at(w, outside)))
            .collect();
        Spectrum {
            wavelengths: self.wavelengths.clone(),
            values,
        }
    }

    /// Sum on this spectrum's grid; `other` is interpolated there, `outside` its range.
    pub fn add(&self, other: &Spectrum, outside: Extrapolation) -> Spectrum {
        self.combine(other, outside, |a, b| a + b)
    }

    /// Product on this spectrum's grid (e.g. illuminant times reflectance).
    pub fn mul(&self, other: &Spectrum, outside: Extrapolation) -> Spectrum {
        self.combine(other, outside, |a, b| a * b)
    }

    /// Integral over the measured range by the trapezoid rule.
    pub fn integral(&self) -> f64 {
        self.wavelengths
            .windows(2)
            .zip(self.values.windows(2))
            .map(|(w, v)| 0.5 * (w[1] - w[0]) * (v[0] + v[1]))
            .sum()
    }

    /// Largest value.
    pub fn max_value(&self) -> f64 {
        self.values
            .iter()
            .cloned()
            .fold(f64::NEG_INFINITY, f64::max)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    #[test]
    fn rejects_bad_grids() {
        assert!(Spectrum::new(vec![400.0, 400.0], vec![1.0, 2.0]).is_err());
        assert!(Spectrum::new(vec![-5.0, 400.0], vec![1.0, 2.0]).is_err());
        assert!(Spectrum::new(vec![400.0, 500.0], vec![1.0]).is_err());
        assert!(Spectrum::new(vec![400.0, 500.0], vec![1.0, f64::NAN]).is_err());
        assert!(Spectrum::new(vec![], vec![]).is_err());
        assert!(Grid::new(500.0, 400.0, 1.0).is_err());
        assert!(Grid::new(400.0, 500.0, 0.0).is_err());
        assert!(Grid::new(1.0, 1e300, 1e-300).is_err());
        assert!(Grid::new(1.0, 2e6, 1.0).is_err());
        assert!(Spectrum::evenly_spaced(400.0, 700.0, vec![1.0]).is_err());
    }

    #[test]
    fn linear_interpolation_and_extrapolation() {
        let s = Spectrum::new(vec![400.0, 500.0, 600.0], vec![1.0, 3.0, 2.0]).unwrap();
        assert_eq!(s.value_at(450.0, Extrapolation::Zero), 2.0);
        assert_eq!(s.value_at(550.0, Extrapolation::Zero), 2.5);
        assert_eq!(s.value_at(350.0, Extrapolation::Zero), 0.0);
        assert_eq!(s.value_at(350.0, Extrapolation::Constant), 1.0);
        assert_eq!(s.value_at(700.0, Extrapolation::Constant), 2.0);
        let g = Grid::new(380.0, 620.0, 5.0).unwrap();
        let r = s.sample(&g, Extrapolation::Constant);
        for (i, v) in r.iter().enumerate() {
            assert!((v - s.value_at(g.wavelength(i), Extrapolation::Constant)).abs() < 1e-12);
        }
    }

    #[test]
    fn evenly_spaced_matches_cspec_rule() {
        let s = Spectrum::evenly_spaced(400.0, 700.0, vec![0.0; 31]).unwrap();
        assert_eq!(s.wavelengths()[1], 410.0);
        assert_eq!(s.range(), (400.0, 700.0));
    }

    #[test]
    fn trapezoid_integral_of_a_line() {
        let s = Spectrum::evenly_spaced(400.0, 500.0, vec![0.0, 1.0]).unwrap();
        assert!((s.integral() - 50.0).abs() < 1e-12);
    }

    proptest! {
        #[test]
        fn resampling_agrees_with_pointwise(values in prop::collection::vec(0.0f64..10.0, 2..60),
                                             start in 300.0f64..500.0, span in 10.0f64..400.0,
                                             step in 0.5f64..20.0) {
            let s = Spectrum::evenly_spaced(start, start + span, values).unwrap();
            let g = Grid::new(280.0, 900.0, step).unwrap();
            let fast = s.sample(&g, Extrapolation::Zero);
            for (i, v) in fast.iter().enumerate() {
                let slow = s.value_at(g.wavelength(i), Extrapolation::Zero);
                prop_assert!((v - slow).abs() <= 1e-9 * (1.0 + slow.abs()));
            }
        }
    }
}
