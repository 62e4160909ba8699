//! The in-memory HDR image: f32 pixels with the colorimetry, photometric scale, exposure,
//! view and provenance that make the numbers mean something physical.

pub use crate::colorimetry::{Adaptation, Colorimetry};

use rayon::prelude::*;

use crate::error::{ErrorKind, ImageError, Position, Result};

/// Largest number of pixels any reader accepts (refused before allocating), 2^30.
pub const MAX_PIXELS: u64 = 1 << 30;

/// A zeroed buffer of `len` pixel values for a decoder to fill.
///
/// Large pictures are hundreds of megabytes of fresh pages; on Linux the buffer asks for
/// transparent huge pages (`madvise(MADV_HUGEPAGE)`, which systems with THP in "madvise"
/// mode only grant on request), so filling it costs a few hundred page faults instead
/// of tens of thousands. The advice is only a hint: where it is refused nothing changes.
pub fn pixel_buffer(len: usize) -> Vec<f32> {
    let data = vec![0f32; len];
    advise_huge_pages(data.as_ptr() as usize, len * std::mem::size_of::<f32>());
    data
}

/// An empty byte buffer with room for `capacity` bytes of encoded file, with the same
/// huge-page advice as [`pixel_buffer`].
pub fn file_buffer(capacity: usize) -> Vec<u8> {
    let data = Vec::with_capacity(capacity);
    advise_huge_pages(data.as_ptr() as usize, capacity);
    data
}

/// Ask for huge pages over the 2 MiB-aligned interior of `bytes` bytes at `start`
/// (Linux only; small buffers are left alone).
fn advise_huge_pages(start: usize, bytes: usize) {
    #[cfg(target_os = "linux")]
    {
        const HUGE: usize = 2 << 20;
        if bytes >= 4 * HUGE {
            let begin = start.next_multiple_of(HUGE);
            let end = (start + bytes) / HUGE * HUGE;
            if end > begin {
                // SAFETY: the range lies inside an allocation the caller owns;
                // MADV_HUGEPAGE changes how its pages are backed, not their contents.
                unsafe {
                    libc::madvise(begin as *mut libc::c_void, end - begin, libc::MADV_HUGEPAGE);
                }
            }
        }
    }
    #[cfg(not(target_os = "linux"))]
    let _ = (start, bytes);
}

/// Largest width or height any reader accepts.
pub const MAX_DIMENSION: u32 = 1 << 20;

/// Pixel layout.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Channels {
    /// Three colour channels.
    Rgb,
    /// Three colour channels and linear alpha (coverage, not premultiplied).
    Rgba,
    /// One channel: luminance Y (in the same units as the colour channels' Y).
    Y,
}

impl Channels {
    /// Values per pixel.
    pub fn count(self) -> usize {
        match self {
            Channels::Rgb => 3,
            Channels::Rgba => 4,
            Channels::Y => 1,
        }
    }
}

/// An HDR image. Pixels are stored top-to-bottom, left-to-right, channels interleaved.
///
/// Pixel values are as the file holds them: to get radiance, divide by `exposure`
/// (Radiance's cumulative EXPOSURE); to get luminance in cd/m², multiply Y by
/// `photometric_scale` (cd/m² per unit Y, 179 for Radiance files) and divide by
/// `exposure`.
#[derive(Debug, Clone, PartialEq)]
pub struct Image {
    width: u32,
    height: u32,
    channels: Channels,
    data: Vec<f32>,
    /// Meaning of the colour channels.
    pub colorimetry: Colorimetry,
    /// cd/m² per unit of Y (the TIFF STONITS idea; Radiance 179).
    pub photometric_scale: f64,
    /// Product of all exposure adjustments applied to the pixel values.
    pub exposure: f64,
    /// Radiance VIEW string (`-vtv -vp ...`), when the image is a rendering.
    pub view: Option<String>,
    /// Pixel height over width (Radiance PIXASPECT; 1 for square pixels).
    pub pixel_aspect: f64,
    /// Provenance and other header lines, in order (command lines, SOFTWARE=, ...).
    pub header: Vec<String>,
}

/// Radiance's luminous efficacy of equal-energy white, the default photometric scale.
pub const RADIANCE_SCALE: f64 = candela_color::photometry::RADIANCE_WHITE_EFFICACY_LM_PER_W;

/// Check dimensions against the limits before anything is allocated.
pub fn check_dimensions(width: u64, height: u64, position: Position) -> Result<()> {
    if width == 0 || height == 0 {
        return Err(ImageError::new(
            ErrorKind::BadDimensions,
            format!("image size {width} x {height} has no pixels"),
            position,
        ));
    }
    if width > MAX_DIMENSION as u64
        || height > MAX_DIMENSION as u64
        || width.saturating_mul(height) > MAX_PIXELS
    {
        return Err(ImageError::new(
            ErrorKind::BadDimensions,
            format!("image size {width} x {height} exceeds the limit of {MAX_PIXELS} pixels / {MAX_DIMENSION} per side"),
            position,
        ));
    }
    Ok(())
}

impl Image {
    /// A black image with Radiance defaults (standard primaries, scale 179, exposure 1).
    pub fn new(width: u32, height: u32, channels: Channels) -> Result<Image> {
        check_dimensions(width as u64, height as u64, Position::None)?;
        let n = width as usize * height as usize * channels.count();
        Ok(Image {
            width,
            height,
            channels,
            data: vec![0.0; n],
            colorimetry: Colorimetry::radiance(),
            photometric_scale: RADIANCE_SCALE,
            exposure: 1.0,
            view: None,
            pixel_aspect: 1.0,
            header: Vec::new(),
        })
    }

    /// An image around existing interleaved data.
    pub fn from_data(width: u32, height: u32, channels: Channels, data: Vec<f32>) -> Result<Image> {
        let mut img = Image::new(1, 1, channels)?;
        check_dimensions(width as u64, height as u64, Position::None)?;
        let want = width as usize * height as usize * channels.count();
        if data.len() != want {
            return Err(ImageError::new(
                ErrorKind::Malformed,
                format!(
                    "{} values for a {width} x {height} {:?} image (need {want})",
                    data.len(),
                    channels
                ),
                Position::None,
            ));
        }
        img.width = width;
        img.height = height;
        img.data = data;
        Ok(img)
    }

    /// Width in pixels.
    pub fn width(&self) -> u32 {
        self.width
    }

    /// Height in pixels.
    pub fn height(&self) -> u32 {
        self.height
    }

    /// Pixel layout.
    pub fn channels(&self) -> Channels {
        self.channels
    }

    /// All values, interleaved, top row first.
    pub fn data(&self) -> &[f32] {
        &self.data
    }

    /// All values, mutable.
    pub fn data_mut(&mut self) -> &mut [f32] {
        &mut self.data
    }

    /// Consume into the value vector.
    pub fn into_data(self) -> Vec<f32> {
        self.data
    }

    /// One row's values.
    pub fn row(&self, y: u32) -> &[f32] {
        let n = self.width as usize * self.channels.count();
        &self.data[y as usize * n..(y as usize + 1) * n]
    }

    /// One row's values, mutable.
    pub fn row_mut(&mut self, y: u32) -> &mut [f32] {
        let n = self.width as usize * self.channels.count();
        &mut self.data[y as usize * n..(y as usize + 1) * n]
    }

    /// The colour (or grey repeated) of pixel (x, y), without alpha.
    pub fn rgb(&self, x: u32, y: u32) -> [f32; 3] {
        let c = self.channels.count();
        let i = (y as usize * self.width as usize + x as usize) * c;
        match self.channels {
            Channels::Y => [self.data[i]; 3],
            _ => [self.data[i], self.data[i + 1], self.data[i + 2]],
        }
    }

    /// Luminance Y per pixel in the file's units (before scale and exposure).
    pub fn luminance_values(&self) -> Result<Vec<f64>> {
        if self.channels == Channels::Y {
            return Ok(self.data.iter().map(|&v| v as f64).collect());
        }
        let k = self.colorimetry.luminance_coefficients()?;
        let c = self.channels.count();
        Ok(self
            .data
            .chunks_exact(c)
            .map(|p| k[0] * p[0] as f64 + k[1] * p[1] as f64 + k[2] * p[2] as f64)
            .collect())
    }

    /// cd/m² per unit of file value Y: photometric scale over exposure.
    pub fn cd_per_unit(&self) -> f64 {
        self.photometric_scale / self.exposure
    }

    /// Multiply every colour value by `k` and record it in `exposure` (alpha untouched).
    pub fn apply_exposure(&mut self, k: f64) {
        let c = self.channels.count();
        let colour = if self.channels == Channels::Rgba {
            3
        } else {
            c
        };
        let kf = k as f32;
        for p in self.data.chunks_exact_mut(c) {
            for v in &mut p[..colour] {
                *v *= kf;
            }
        }
        self.exposure *= k;
    }

    /// Convert the colour channels to `target`, keeping neutrals neutral between RGB
    /// spaces with different whites (Bradford adaptation; see
    /// [`crate::colorimetry`]). Grey images only take the new label.
    pub fn convert_colorimetry(&mut self, target: Colorimetry) -> Result<()> {
        self.convert_colorimetry_with(target, Adaptation::default())
    }

    /// Convert the colour channels to `target` with the given white handling
    /// ([`Adaptation::Absolute`] for the colorimetric, unadapted conversion).
    pub fn convert_colorimetry_with(
        &mut self,
        target: Colorimetry,
        adaptation: Adaptation,
    ) -> Result<()> {
        if self.channels == Channels::Y {
            self.colorimetry = target;
            return Ok(());
        }
        let Some(m) = self.colorimetry.conversion_to(&target, adaptation)? else {
            self.colorimetry = target;
            return Ok(());
        };
        let c = self.channels.count();
        // Rows of many pixels per task: the matrix is cheap, the memory traffic is not.
        self.data.par_chunks_mut(c * 4096).for_each(|block| {
            for p in block.chunks_exact_mut(c) {
                let v = m.apply([p[0] as f64, p[1] as f64, p[2] as f64]);
                p[0] = v[0] as f32;
                p[1] = v[1] as f32;
                p[2] = v[2] as f32;
            }
        });
        self.colorimetry = target;
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn limits_are_checked_before_allocation() {
        assert!(Image::new(0, 10, Channels::Rgb).is_err());
        assert!(Image::new(MAX_DIMENSION + 1, 1, Channels::Rgb).is_err());
        assert!(Image::new(1 << 16, 1 << 16, Channels::Rgb).is_err());
        assert!(Image::from_data(2, 2, Channels::Rgb, vec![0.0; 11]).is_err());
    }

    #[test]
    fn luminance_uses_the_primaries() {
        let img = Image::from_data(1, 1, Channels::Rgb, vec![1.0, 1.0, 1.0]).unwrap();
        let y = img.luminance_values().unwrap()[0];
        assert!((y - 1.0).abs() < 1e-6);
        assert!((img.cd_per_unit() - 179.0).abs() < 1e-12);
    }

    #[test]
    fn colorimetry_round_trip_preserves_xyz() {
        let mut img = Image::from_data(1, 1, Channels::Rgb, vec![0.2, 0.5, 0.9]).unwrap();
        let before = img.clone();
        img.convert_colorimetry(Colorimetry::Xyz).unwrap();
        img.convert_colorimetry(Colorimetry::radiance()).unwrap();
        for (a, b) in img.data().iter().zip(before.data()) {
            assert!((a - b).abs() < 1e-6);
        }
    }

    #[test]
    fn exposure_is_recorded() {
        let mut img = Image::from_data(1, 1, Channels::Rgba, vec![1.0, 2.0, 3.0, 0.5]).unwrap();
        img.apply_exposure(2.0);
        assert_eq!(img.data(), &[2.0, 4.0, 6.0, 0.5]);
        assert_eq!(img.exposure, 2.0);
        assert!((img.cd_per_unit() - 89.5).abs() < 1e-12);
    }
}
