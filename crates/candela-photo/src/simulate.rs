//! A simulated camera for ground-truth tests: a procedural HDR scene (sky, sun, dark
//! interior, coloured patches, texture; about six orders of magnitude) photographed
//! through a known response with photon and read noise, quantisation, random
//! translations, an optional moving object (ghosts) and an optional glare PSF (flare).
//! The test suites report response error, log-luminance RMS error and alignment error
//! against it.

use rayon::prelude::*;

use crate::frame::Frame;
use crate::response::Response;

/// A small deterministic random generator (SplitMix64) with normal deviates.
#[derive(Debug, Clone)]
pub struct Rng(u64);

impl Rng {
    /// Seeded generator.
    pub fn new(seed: u64) -> Rng {
        Rng(seed ^ 0x9e37_79b9_7f4a_7c15)
    }

    /// Next 64 random bits.
    pub fn next_u64(&mut self) -> u64 {
        self.0 = self.0.wrapping_add(0x9e37_79b9_7f4a_7c15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
        z ^ (z >> 31)
    }

    /// Uniform in [0, 1).
    pub fn uniform(&mut self) -> f64 {
        (self.next_u64() >> 11) as f64 / (1u64 << 53) as f64
    }

    /// Standard normal (Box–Muller).
    pub fn normal(&mut self) -> f64 {
        let u = self.uniform().max(1e-300);
        let v = self.uniform();
        (-2.0 * u.ln()).sqrt() * (std::f64::consts::TAU * v).cos()
    }
}

/// A camera's encoding of linear signal `s ∈ [0, 1]` to a normalised code.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum CameraCurve {
    /// `s^(1/γ)`.
    Gamma(f64),
    /// The sRGB curve.
    Srgb,
    /// A film-like S-curve of contrast `c` on top of gamma 2.2.
    SCurve(f64),
}

impl CameraCurve {
    /// Linear signal to normalised code.
    pub fn encode(self, s: f64) -> f64 {
        let s = s.clamp(0.0, 1.0);
        match self {
            CameraCurve::Gamma(g) => s.powf(1.0 / g),
            CameraCurve::Srgb => candela_color::Transfer::Srgb.encode(s),
            CameraCurve::SCurve(c) => {
                let m = s.powf(1.0 / 2.2);
                let t = |v: f64| (c * (v - 0.5)).tanh();
                (t(m) - t(0.0)) / (t(1.0) - t(0.0))
            }
        }
    }

    /// The true response `f(M)`: the inverse of [`CameraCurve::encode`] (bisection).
    pub fn response(self, m: f64) -> f64 {
        let (mut lo, mut hi) = (0.0f64, 1.0f64);
        for _ in 0..60 {
            let mid = 0.5 * (lo + hi);
            if self.encode(mid) < m {
                lo = mid;
            } else {
                hi = mid;
            }
        }
        0.5 * (lo + hi)
    }
}

/// The simulated camera.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Camera {
    /// Encoding per channel R, G, B.
    pub curves: [CameraCurve; 3],
    /// Electrons at the clipping level (photon noise).
    pub full_well: f64,
    /// Read noise, electrons RMS.
    pub read_noise: f64,
    /// Bits per code (8 or 16).
    pub bits: u32,
}

impl Camera {
    /// An 8-bit camera with one curve in all channels.
    pub fn uniform(curve: CameraCurve) -> Camera {
        Camera {
            curves: [curve; 3],
            full_well: 20000.0,
            read_noise: 4.0,
            bits: 8,
        }
    }
}

/// What to simulate.
#[derive(Debug, Clone)]
pub struct SimOptions {
    /// Width of the frames.
    pub width: u32,
    /// Height.
    pub height: u32,
    /// Exposure times, seconds (sorted ascending).
    pub times: Vec<f64>,
    /// The camera.
    pub camera: Camera,
    /// Largest random translation, pixels (the middle frame is not moved).
    pub max_shift: i32,
    /// A dark object moving across the frames.
    pub moving_object: bool,
    /// Glare PSF scale k (0 for none): `k Φ / r²` from the sun of flux Φ.
    pub glare: f64,
    /// Random seed.
    pub seed: u64,
}

impl SimOptions {
    /// Seven frames two stops apart from 1/4000 s to 4 s.
    pub fn standard(width: u32, height: u32, camera: Camera, seed: u64) -> SimOptions {
        SimOptions {
            width,
            height,
            times: vec![
                1.0 / 4000.0,
                1.0 / 1000.0,
                1.0 / 250.0,
                1.0 / 60.0,
                1.0 / 15.0,
                0.25,
                1.0,
                4.0,
            ]
            .into_iter()
            .step_by(1)
            .collect(),
            camera,
            max_shift: 0,
            moving_object: false,
            glare: 0.0,
            seed,
        }
    }
}

/// A simulated bracket with its truth.
#[derive(Debug, Clone)]
pub struct SimSet {
    /// The exposures, darkest first, with their exposure times set.
    pub frames: Vec<Frame>,
    /// True scene irradiance (RGB per pixel, reference frame coordinates, no glare).
    pub truth: Vec<f32>,
    /// True translations in [`crate::align`]'s convention.
    pub shifts: Vec<(i32, i32)>,
    /// Object centre per frame (for ghost metrics), if any.
    pub object: Vec<(f64, f64)>,
    /// Radius of the moving object.
    pub object_radius: f64,
}

/// Sun centre and radius, in units of the image width.
const SUN: (f64, f64, f64) = (0.78, 0.16, 0.025);

/// Smooth non-periodic noise in [0, 1] (bilinear interpolation of hashed lattice values).
fn value_noise(u: f64, v: f64) -> f64 {
    let hash = |i: i64, j: i64| -> f64 {
        let mut z = (i as u64).wrapping_mul(0x9e37_79b9_7f4a_7c15)
            ^ (j as u64).wrapping_mul(0xc2b2_ae3d_27d4_eb4f);
        z = (z ^ (z >> 29)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
        (z >> 40) as f64 / (1u64 << 24) as f64
    };
    let (i, j) = (u.floor(), v.floor());
    let (fu, fv) = (u - i, v - j);
    let (i, j) = (i as i64, j as i64);
    let a = hash(i, j) * (1.0 - fu) + hash(i + 1, j) * fu;
    let b = hash(i, j + 1) * (1.0 - fu) + hash(i + 1, j + 1) * fu;
    a * (1.0 - fv) + b * fv
}

/// Scene irradiance at (u, v) in pixel units of a `w` × `h` frame.
pub fn scene(u: f64, v: f64, w: f64, h: f64) -> [f64; 3] {
    let (x, y) = (u / w, v / h.max(1.0));
    let r_sun = ((x - SUN.0).powi(2) + ((y - SUN.1) * h / w).powi(2)).sqrt();
    if r_sun < SUN.2 {
        return [3000.0, 2800.0, 2400.0];
    }
    if y < 0.4 {
        // Sky, brighter towards the horizon, with soft clouds.
        let cloud = 0.5 + 0.5 * ((x * 13.0).sin() * (y * 21.0 + x * 3.0).cos());
        let k = 20.0 + 60.0 * y + 30.0 * cloud;
        return [0.55 * k, 0.75 * k, 1.0 * k];
    }
    // Ground: a lit wall with coloured patches and a dark doorway.
    if (0.16..0.22).contains(&x) && y > 0.75 {
        // A black cavity in the shadow (the darkest pixels: flare dominates there).
        return [0.0004, 0.0004, 0.0004];
    }
    if (0.12..0.32).contains(&x) && y > 0.55 {
        // Interior, very dark with a faint gradient and texture.
        let t = 0.6 + 0.8 * value_noise(u / 6.0, v / 6.0);
        return [0.012 * t, 0.010 * t, 0.008 * t];
    }
    // Patches of irregular colour (hashed, so the wall does not repeat).
    let px = (value_noise((x * 8.0).floor() * 1.37, (y * 6.0).floor() * 2.11) * 6.0) as i64;
    let albedo = match px {
        0 => [0.6, 0.2, 0.15],
        1 => [0.2, 0.5, 0.2],
        2 => [0.15, 0.2, 0.6],
        3 => [0.7, 0.7, 0.65],
        4 => [0.05, 0.05, 0.05],
        _ => [0.4, 0.3, 0.2],
    };
    let shade = 0.6 + 2.0 * (1.0 - y) + 0.3 * ((u * 0.21).sin() * (v * 0.17).cos());
    let light = 12.0 * shade * (1.0 + 0.3 * ((x * 40.0).sin() * (y * 33.0).sin()));
    albedo.map(|a| a * light)
}

/// Photograph the scene (see the module notes).
pub fn simulate(opts: &SimOptions) -> SimSet {
    let (w, h) = (opts.width as usize, opts.height as usize);
    let (wf, hf) = (w as f64, h as f64);
    let n = opts.times.len();
    let mut rng = Rng::new(opts.seed);
    let reference = n / 2;
    let shifts: Vec<(i32, i32)> = (0..n)
        .map(|q| {
            if q == reference || opts.max_shift == 0 {
                (0, 0)
            } else {
                let s = opts.max_shift as f64;
                (
                    ((rng.uniform() * 2.0 - 1.0) * s).round() as i32,
                    ((rng.uniform() * 2.0 - 1.0) * s).round() as i32,
                )
            }
        })
        .collect();
    let object_radius = hf * 0.08;
    let object: Vec<(f64, f64)> = if opts.moving_object {
        (0..n)
            .map(|q| (wf * (0.45 + 0.06 * q as f64), hf * 0.72))
            .collect()
    } else {
        Vec::new()
    };
    let sun = (SUN.0 * wf, SUN.1 * hf, SUN.2 * wf);
    let sun_flux = 3000.0 * std::f64::consts::PI * sun.2 * sun.2;
    let truth: Vec<f32> = (0..w * h)
        .into_par_iter()
        .flat_map_iter(|i| {
            let (x, y) = ((i % w) as f64 + 0.5, (i / w) as f64 + 0.5);
            scene(x, y, wf, hf).map(|v| v as f32)
        })
        .collect();
    let levels = 1u32 << opts.camera.bits;
    let maxc = (levels - 1) as f64;
    let cam = opts.camera;
    let frames = (0..n)
        .map(|q| {
            let t = opts.times[q];
            let (dx, dy) = shifts[q];
            let seed = rng.next_u64();
            let codes: Vec<u16> = (0..h)
                .into_par_iter()
                .flat_map_iter(|y| {
                    let mut r = Rng::new(seed ^ (y as u64).wrapping_mul(0x2545_f491_4f6c_dd1d));
                    let mut row = Vec::with_capacity(w * 3);
                    for x in 0..w {
                        // Frame pixel (x, y) shows reference point (x + dx, y + dy).
                        let (u, v) = (x as f64 + 0.5 + dx as f64, y as f64 + 0.5 + dy as f64);
                        let mut e = scene(u, v, wf, hf);
                        if let Some(&(ox, oy)) = object.get(q) {
                            if (u - ox).hypot(v - oy) < object_radius {
                                e = [0.8, 0.6, 0.5];
                            }
                        }
                        if opts.glare > 0.0 {
                            let rr = (u - sun.0).hypot(v - sun.1).max(sun.2);
                            let g = opts.glare * sun_flux / (rr * rr);
                            e = e.map(|c| c + g);
                        }
                        for c in 0..3 {
                            let s = e[c] * t;
                            let electrons = s.min(4.0) * cam.full_well;
                            let noisy = electrons
                                + electrons.max(0.0).sqrt() * r.normal()
                                + cam.read_noise * r.normal();
                            let s = (noisy / cam.full_well).clamp(0.0, 1.0);
                            let m = cam.curves[c].encode(s);
                            row.push((m * maxc).round() as u16);
                        }
                    }
                    row
                })
                .collect();
            Frame::from_codes(format!("sim{q}"), opts.width, opts.height, levels, codes, t)
                .expect("consistent simulated frame")
        })
        .collect();
    SimSet {
        frames,
        truth,
        shifts,
        object,
        object_radius,
    }
}

/// Luminance of linear sRGB.
fn lum(p: &[f32]) -> f64 {
    0.2126 * p[0] as f64 + 0.7152 * p[1] as f64 + 0.0722 * p[2] as f64
}

/// Scale-invariant log-luminance RMS error of `merged` against `truth` (RGB), over the
/// pixels where `keep(i)` holds: the RMS of `ln Y − ln Y_true` after removing its mean
/// (the absolute scale of a self-calibrated merge is arbitrary).
pub fn log_rms(merged: &[f32], truth: &[f32], keep: impl Fn(usize) -> bool) -> f64 {
    let d: Vec<f64> = merged
        .chunks_exact(3)
        .zip(truth.chunks_exact(3))
        .enumerate()
        .filter(|(i, _)| keep(*i))
        .map(|(_, (m, t))| (lum(m).max(1e-12) / lum(t).max(1e-12)).ln())
        .collect();
    let mean = d.iter().sum::<f64>() / d.len().max(1) as f64;
    (d.iter().map(|v| (v - mean).powi(2)).sum::<f64>() / d.len().max(1) as f64).sqrt()
}

/// RMS relative error of a recovered response against the camera's, per channel, over
/// codes 10 % .. 95 % of the range (where merge weights are large).
pub fn response_error(r: &Response, cam: &Camera) -> [f64; 3] {
    [0, 1, 2].map(|c| {
        let mut se = 0.0;
        let mut n = 0;
        for i in 26..=242 {
            let m = i as f64 / 255.0;
            let t = cam.curves[c].response(m);
            let e = r.curves[c].eval(m);
            se += ((e - t) / t).powi(2);
            n += 1;
        }
        (se / n as f64).sqrt()
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn curves_invert_and_frames_brighten() {
        for c in [
            CameraCurve::Gamma(2.2),
            CameraCurve::Srgb,
            CameraCurve::SCurve(3.0),
        ] {
            for i in 1..10 {
                let s = i as f64 / 10.0;
                assert!((c.response(c.encode(s)) - s).abs() < 1e-9);
            }
        }
        let set = simulate(&SimOptions::standard(
            64,
            48,
            Camera::uniform(CameraCurve::Srgb),
            1,
        ));
        let means: Vec<f64> = set.frames.iter().map(|f| f.mean_level()).collect();
        assert!(means.windows(2).all(|m| m[1] > m[0]), "{means:?}");
    }
}
