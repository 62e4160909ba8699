//! Photometry of a light probe: the illuminance it gives on a horizontal plane facing up
//! and on vertical planes facing north, east, south and west, its brightest region (the
//! sun, usually), its dynamic range, and whether the sun looks clipped.
//!
//! Illuminance is the cosine-weighted integral of luminance over the hemisphere a plane
//! faces, E = ∫ L max(0, d·n) dω (lux, with L in cd/m²), summed over pixels with their
//! exact solid angles ([`crate::layout::Geometry::pixel_solid_angle`]); luminance is the
//! image's own Y (its primaries) times its photometric scale over exposure
//! (`Image::luminance_values` × `Image::cd_per_unit`: 179 lm/W × Y for Radiance files).

use std::f64::consts::PI;

use rayon::prelude::*;
use serde::Serialize;

use crate::error::{ProbeError, Result};
use crate::layout::Layout;
use crate::map::EnvMap;
use crate::vector::{normalize, Vec3};

/// Illuminance (lux) on planes facing up and towards the four compass points.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Illuminance {
    /// Horizontal plane facing up (normal +z).
    pub up: f64,
    /// Vertical plane facing north (normal +y).
    pub north: f64,
    /// Vertical plane facing east (normal +x).
    pub east: f64,
    /// Vertical plane facing south (normal -y).
    pub south: f64,
    /// Vertical plane facing west (normal -x).
    pub west: f64,
}

/// The connected region around the brightest pixel where luminance stays above the
/// threshold (a flood fill across the layout's seams).
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct BrightRegion {
    /// Luminance-weighted mean direction (unit vector, x east, y north, z up).
    pub direction: Vec3,
    /// Its azimuth, degrees from north towards east.
    pub azimuth_deg: f64,
    /// Its elevation above the horizon, degrees.
    pub elevation_deg: f64,
    /// Pixels in the region.
    pub pixels: usize,
    /// Solid angle, sr.
    pub solid_angle_sr: f64,
    /// Diameter of a disc of that solid angle, degrees.
    pub equivalent_diameter_deg: f64,
    /// Brightest pixel's luminance, cd/m².
    pub peak_luminance: f64,
    /// Mean luminance over the region, cd/m².
    pub mean_luminance: f64,
    /// Illuminance the region gives a plane facing it (∫ L dω over the region), lux:
    /// the direct-normal illuminance when the region is the sun.
    pub normal_illuminance_lux: f64,
    /// Share of the horizontal (upward) illuminance that comes from the region, 0..1.
    pub share_of_horizontal: f64,
}

/// Everything `candela probe info` reports.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct ProbeInfo {
    /// The layout.
    pub layout: Layout,
    /// Picture width.
    pub width: u32,
    /// Picture height.
    pub height: u32,
    /// Illuminance on the five planes.
    pub illuminance: Illuminance,
    /// Mean luminance over the sphere, cd/m².
    pub mean_luminance: f64,
    /// Largest luminance, cd/m².
    pub max_luminance: f64,
    /// Smallest positive luminance, cd/m² (none when nothing is lit).
    pub min_positive_luminance: Option<f64>,
    /// log2(max / min positive) luminance.
    pub dynamic_range_stops: Option<f64>,
    /// The brightest region (none for a black map).
    pub brightest: Option<BrightRegion>,
    /// Fraction of the peak luminance that bounds the brightest region.
    pub threshold: f64,
    /// Negative values that were set to zero when the map was read.
    pub clamped_negatives: usize,
    /// Warnings for people (a clipped sun, ...).
    pub warnings: Vec<String>,
}

/// Options of [`analyze`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct InfoOptions {
    /// The brightest region holds the pixels connected to the peak whose luminance is at
    /// least this fraction of the peak (0 < threshold ≤ 1; default 0.1).
    pub threshold: f64,
}

impl Default for InfoOptions {
    fn default() -> InfoOptions {
        InfoOptions { threshold: 0.1 }
    }
}

/// Regions under this solid angle, above the horizon and standing out from the sky,
/// are taken for the sun by the clipping check (6.5° across).
const SUN_LIKE_SR: f64 = 0.01;
/// ... and whose mean luminance is at least this many times the sky's median.
const STANDS_OUT: f64 = 5.0;
/// A plateau of at least this many pixels at exactly the peak luminance reads as clipped.
const PLATEAU_PIXELS: usize = 5;

/// Photometry of a map (module notes).
pub fn analyze(map: &EnvMap, opts: &InfoOptions) -> Result<ProbeInfo> {
    if !(opts.threshold > 0.0 && opts.threshold <= 1.0) {
        return Err(ProbeError::BadOption(format!(
            "threshold {}: expected a fraction of the peak luminance, more than 0 and at most 1",
            opts.threshold
        )));
    }
    let img = map.image();
    let g = *map.geometry();
    let (w, h) = (g.width(), g.height());
    let k = img.cd_per_unit();
    let lum: Vec<f64> = img
        .luminance_values()?
        .into_iter()
        .map(|y| (y * k).max(0.0))
        .collect();
    // Per row: the five plane sums, the sphere sum, max, min positive.
    let rows: Vec<([f64; 6], f64, f64)> = (0..h)
        .into_par_iter()
        .map(|j| {
            let mut s = [0.0f64; 6];
            let (mut mx, mut mn) = (0.0f64, f64::INFINITY);
            for i in 0..w {
                if !g.is_valid(i, j) {
                    continue;
                }
                let l = lum[(j * w + i) as usize];
                mx = mx.max(l);
                if l > 0.0 {
                    mn = mn.min(l);
                } else {
                    continue;
                }
                let Some(d) = g.pixel_to_direction(i as f64 + 0.5, j as f64 + 0.5) else {
                    continue;
                };
                let lw = l * g.pixel_solid_angle(i, j);
                s[0] += lw * d[2].max(0.0);
                s[1] += lw * d[1].max(0.0);
                s[2] += lw * d[0].max(0.0);
                s[3] += lw * (-d[1]).max(0.0);
                s[4] += lw * (-d[0]).max(0.0);
                s[5] += lw;
            }
            (s, mx, mn)
        })
        .collect();
    let mut sums = [0.0f64; 6];
    let (mut max_l, mut min_l) = (0.0f64, f64::INFINITY);
    for (s, mx, mn) in &rows {
        for (a, b) in sums.iter_mut().zip(s) {
            *a += b;
        }
        max_l = max_l.max(*mx);
        min_l = min_l.min(*mn);
    }
    let illuminance = Illuminance {
        up: sums[0],
        north: sums[1],
        east: sums[2],
        south: sums[3],
        west: sums[4],
    };
    let min_positive = min_l.is_finite().then_some(min_l);
    let mut info = ProbeInfo {
        layout: g.layout(),
        width: w,
        height: h,
        illuminance,
        mean_luminance: sums[5] / (4.0 * PI),
        max_luminance: max_l,
        min_positive_luminance: min_positive,
        dynamic_range_stops: min_positive.map(|m| (max_l / m).log2()),
        brightest: None,
        threshold: opts.threshold,
        clamped_negatives: map.clamped_negatives(),
        warnings: Vec::new(),
    };
    if map.clamped_negatives() > 0 {
        info.warnings.push(format!(
            "{} negative value(s) were set to zero",
            map.clamped_negatives()
        ));
    }
    if max_l <= 0.0 {
        info.warnings.push("the map is black".into());
        return Ok(info);
    }
    let region = brightest_region(map, &lum, max_l, opts.threshold, illuminance.up);
    clipping_warnings(map, &lum, max_l, &region, &mut info);
    info.brightest = Some(region);
    Ok(info)
}

fn brightest_region(
    map: &EnvMap,
    lum: &[f64],
    peak: f64,
    threshold: f64,
    e_up: f64,
) -> BrightRegion {
    let g = map.geometry();
    let w = g.width();
    let start = (0..lum.len())
        .filter(|&p| g.is_valid(p as u32 % w, p as u32 / w))
        .max_by(|&a, &b| lum[a].total_cmp(&lum[b]))
        .unwrap_or(0);
    let limit = peak * threshold;
    let mut seen = vec![false; lum.len()];
    let mut stack = vec![start];
    seen[start] = true;
    let (mut n, mut omega, mut flux, mut up) = (0usize, 0.0, 0.0, 0.0);
    let mut dir = [0.0f64; 3];
    while let Some(p) = stack.pop() {
        let (i, j) = (p as u32 % w, p as u32 / w);
        if let Some(d) = g.pixel_to_direction(i as f64 + 0.5, j as f64 + 0.5) {
            let o = g.pixel_solid_angle(i, j);
            let lw = lum[p] * o;
            n += 1;
            omega += o;
            flux += lw;
            up += lw * d[2].max(0.0);
            for (a, b) in dir.iter_mut().zip(d) {
                *a += lw * b;
            }
        }
        for (di, dj) in [(1, 0), (-1, 0), (0, 1), (0, -1)] {
            if let Some((a, b)) = g.neighbour(i, j, di, dj) {
                let q = (b * w + a) as usize;
                if !seen[q] && g.is_valid(a, b) && lum[q] >= limit {
                    seen[q] = true;
                    stack.push(q);
                }
            }
        }
    }
    let d = normalize(dir).unwrap_or([0.0, 0.0, 1.0]);
    let mut az = d[0].atan2(d[1]).to_degrees();
    if az < 0.0 {
        az += 360.0;
    }
    BrightRegion {
        direction: d,
        azimuth_deg: az,
        elevation_deg: d[2].clamp(-1.0, 1.0).asin().to_degrees(),
        pixels: n,
        solid_angle_sr: omega,
        equivalent_diameter_deg: 2.0
            * (1.0 - omega / (2.0 * PI))
                .clamp(-1.0, 1.0)
                .acos()
                .to_degrees(),
        peak_luminance: peak,
        mean_luminance: if omega > 0.0 { flux / omega } else { 0.0 },
        normal_illuminance_lux: flux,
        share_of_horizontal: if e_up > 0.0 { up / e_up } else { 0.0 },
    }
}

/// Two signs of a clipped sun: a plateau of pixels at exactly the peak value, or a
/// compact, sun-like region whose direct-normal illuminance is less than half the
/// diffuse horizontal illuminance of the rest of the sky (clear-sky direct-normal
/// illuminance is several times the diffuse horizontal; it drops below that only when
/// haze also spreads the sun into a wide, low-contrast glow).
fn clipping_warnings(map: &EnvMap, lum: &[f64], peak: f64, r: &BrightRegion, info: &mut ProbeInfo) {
    let g = map.geometry();
    let w = g.width();
    let valid = |p: usize| g.is_valid(p as u32 % w, p as u32 / w);
    let plateau = (0..lum.len())
        .filter(|&p| valid(p) && lum[p] >= peak * (1.0 - 1e-6))
        .count();
    if plateau >= PLATEAU_PIXELS {
        info.warnings.push(format!(
            "{plateau} pixels share the peak luminance {peak:.4e} cd/m² exactly: the brightest source looks clipped, and the illuminance from it is underestimated"
        ));
    }
    // Median luminance of the sky (valid pixels above the horizon).
    let mut sky: Vec<f64> = (0..lum.len())
        .filter(|&p| valid(p))
        .filter(|&p| {
            g.pixel_to_direction((p as u32 % w) as f64 + 0.5, (p as u32 / w) as f64 + 0.5)
                .is_some_and(|d| d[2] > 0.0)
        })
        .map(|p| lum[p])
        .collect();
    if sky.is_empty() {
        return;
    }
    let mid = sky.len() / 2;
    let (_, median, _) = sky.select_nth_unstable_by(mid, f64::total_cmp);
    let median = *median;
    let diffuse_up = info.illuminance.up * (1.0 - r.share_of_horizontal);
    let sun_like = r.solid_angle_sr < SUN_LIKE_SR
        && r.elevation_deg > 0.0
        && r.mean_luminance > STANDS_OUT * median;
    if sun_like && r.normal_illuminance_lux < 0.5 * diffuse_up {
        info.warnings.push(format!(
            "the brightest region ({:.2e} sr, {:.1}° across, at elevation {:.1}°) gives only {:.4} lx at normal incidence, under half the {:.4} lx of diffuse horizontal illuminance from the rest of the map: implausibly little for a sun this compact, so it is probably clipped",
            r.solid_angle_sr,
            r.equivalent_diameter_deg,
            r.elevation_deg,
            r.normal_illuminance_lux,
            diffuse_up
        ));
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::layout::Geometry;
    use candela_image::{Channels, Image};

    fn uniform(layout: Layout, width: u32, v: f32) -> EnvMap {
        let g = Geometry::with_width(layout, width).unwrap();
        let mut data = vec![0f32; (g.width() * g.height() * 3) as usize];
        for j in 0..g.height() {
            for i in 0..g.width() {
                if g.is_valid(i, j) {
                    let k = ((j * g.width() + i) * 3) as usize;
                    data[k..k + 3].fill(v);
                }
            }
        }
        let img = Image::from_data(g.width(), g.height(), Channels::Rgb, data).unwrap();
        EnvMap::new(img, layout).unwrap()
    }

    #[test]
    fn a_uniform_sky_gives_pi_times_its_luminance_on_every_plane() {
        for (layout, w) in [
            (Layout::LatLong, 256),
            (Layout::Angular, 256),
            (Layout::Cube, 64),
            (Layout::Octahedral, 200),
        ] {
            let info = analyze(&uniform(layout, w, 1.0), &InfoOptions::default()).unwrap();
            let want = PI * 179.0;
            let e = info.illuminance;
            for v in [e.up, e.north, e.east, e.south, e.west] {
                assert!((v / want - 1.0).abs() < 2e-3, "{layout:?}: {v} vs {want}");
            }
            assert_eq!(info.dynamic_range_stops, Some(0.0));
            assert!((info.mean_luminance / 179.0 - 1.0).abs() < 2e-3);
        }
    }

    fn with_sun(clip: Option<f32>) -> EnvMap {
        let g = Geometry::with_width(Layout::LatLong, 512).unwrap();
        let sun = normalize([0.3, -0.8, 0.5]).unwrap();
        let mut data = Vec::new();
        for j in 0..g.height() {
            for i in 0..g.width() {
                let d = g
                    .pixel_to_direction(i as f64 + 0.5, j as f64 + 0.5)
                    .unwrap();
                let a = crate::vector::angle_between(d, sun).to_degrees();
                let sky = if d[2] > 0.0 { 1.0 + d[2] } else { 0.3 };
                let mut v = sky
                    + if a < 0.6 {
                        2e5 * (1.0 - a / 0.6) + 1e4
                    } else {
                        0.0
                    };
                if let Some(c) = clip {
                    v = v.min(c as f64);
                }
                data.extend_from_slice(&[v as f32; 3]);
            }
        }
        let img = Image::from_data(g.width(), g.height(), Channels::Rgb, data).unwrap();
        EnvMap::new(img, Layout::LatLong).unwrap()
    }

    #[test]
    fn the_sun_is_found_and_a_clipped_one_is_flagged() {
        let info = analyze(&with_sun(None), &InfoOptions::default()).unwrap();
        let r = info.brightest.unwrap();
        let sun = normalize([0.3, -0.8, 0.5]).unwrap();
        assert!((r.azimuth_deg - sun[0].atan2(sun[1]).to_degrees().rem_euclid(360.0)).abs() < 1.0);
        assert!(
            (r.elevation_deg - sun[2].asin().to_degrees()).abs() < 1.0,
            "{r:?}"
        );
        assert!(r.share_of_horizontal > 0.5, "{r:?}");
        assert!(info.warnings.is_empty(), "{:?}", info.warnings);
        let clipped = analyze(&with_sun(Some(20.0)), &InfoOptions::default()).unwrap();
        assert!(
            clipped.warnings.iter().any(|w| w.contains("clipped")),
            "{:?}",
            clipped.warnings
        );
    }

    #[test]
    fn bad_threshold_is_refused() {
        let m = uniform(Layout::LatLong, 16, 1.0);
        assert!(analyze(&m, &InfoOptions { threshold: 0.0 }).is_err());
        assert!(analyze(
            &m,
            &InfoOptions {
                threshold: f64::NAN
            }
        )
        .is_err());
    }
}
