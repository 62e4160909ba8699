//! Unwrapping photographs of a mirror ball into environment maps (Debevec 1998,
//! "Rendering synthetic objects into real scenes", §3; Miller & Hoffman 1984,
//! "Illumination and reflection maps").
//!
//! The ball is a perfect mirror sphere. A camera ray that meets it at normal n leaves in
//! the direction r = i − 2 (i·n) n, so each point of the ball's image sees one world
//! direction. In the camera's frame (x right, y up, z towards the camera):
//!
//! * orthographic camera: the point at (a, b) in ball radii from the ball's centre has
//!   n = (a, b, √(1 − a² − b²)) and sees r = (2 n_z a, 2 n_z b, 2 n_z² − 1); the direction
//!   at angle γ from the camera is imaged at radius ρ = sin(γ/2), which makes the ball an
//!   equal-area (Lambert azimuthal) picture of the whole sphere, the rim ρ = 1 being the
//!   single direction straight behind the ball;
//! * perspective camera at distance D (ball radii) from the ball's centre: the ray from
//!   the eye is intersected with the sphere exactly; directions within asin(1/D) of
//!   straight behind the ball are hidden by it. The inverse (direction → image point)
//!   lies in the plane of the camera axis and the direction, and is read from a table of
//!   the one-parameter family of hit points.
//!
//! Near the rim the ball squeezes a wide band of directions into a few pixels (radially
//! ∂ρ/∂γ = cos(γ/2)/2 → 0) while stretching them around it (1/(2 cos(γ/2)) → ∞): the
//! unwrap supersamples each output pixel over a grid sized from that Jacobian
//! ([`crate::resample`]). Two photographs from cameras turned about +z are merged with
//! weights that vanish near each camera's own reflection (the ball's centre, where the
//! photographer and camera appear) and towards each view's rim, so each fills the
//! other's blind spots.

use std::f64::consts::PI;
use std::str::FromStr;

use candela_image::view::View;
use candela_image::{Channels, Image};

use crate::error::{ProbeError, Result};
use crate::layout::Geometry;
use crate::resample::{output_image, render, Progress, ResampleOptions};
use crate::vector::{add, angle_between, cross, dot, normalize, rotate_z, scale, Vec3};

/// The ball's circle in the picture: centre and radius in pixels, measured from the
/// picture's top-left corner with y down (the centre of the top-left pixel is
/// (0.5, 0.5), so a ball just filling a 512 × 512 picture is 256, 256, 256).
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
pub struct Ball {
    /// Centre column.
    pub x: f64,
    /// Centre row (from the top).
    pub y: f64,
    /// Radius.
    pub radius: f64,
}

impl FromStr for Ball {
    type Err = ProbeError;

    /// Parse `x,y,r` (pixels, y from the top).
    fn from_str(s: &str) -> Result<Ball> {
        let bad = || {
            ProbeError::BadOption(format!(
                "ball '{s}': expected X,Y,R in pixels (centre from the top-left corner, radius)"
            ))
        };
        let v: Vec<f64> = s
            .split(',')
            .map(|w| w.trim().parse::<f64>())
            .collect::<std::result::Result<_, _>>()
            .map_err(|_| bad())?;
        let [x, y, radius] = v[..] else {
            return Err(bad());
        };
        if !(x.is_finite() && y.is_finite() && radius.is_finite()) {
            return Err(bad());
        }
        Ok(Ball { x, y, radius })
    }
}

impl Ball {
    /// Refuse a circle smaller than 2 pixels or reaching more than half a pixel beyond
    /// the picture's edges.
    pub fn check_inside(&self, width: u32, height: u32) -> Result<()> {
        let (w, h) = (width as f64, height as f64);
        let slack = 0.5;
        let over = [
            (self.radius - self.x, "left"),
            (self.x + self.radius - w, "right"),
            (self.radius - self.y, "top"),
            (self.y + self.radius - h, "bottom"),
        ];
        let problem = if !(self.x.is_finite() && self.y.is_finite() && self.radius.is_finite()) {
            Some("is not a circle (a value is not a finite number)".to_string())
        } else if self.radius < 2.0 {
            Some("is too small (under 2 pixels): not a ball".to_string())
        } else {
            over.iter()
                .filter(|(d, _)| *d > slack)
                .max_by(|a, b| a.0.total_cmp(&b.0))
                .map(|(d, side)| format!("reaches {d:.1} px beyond the {side} edge"))
        };
        match problem {
            None => Ok(()),
            Some(problem) => Err(ProbeError::BallOutside {
                x: self.x,
                y: self.y,
                radius: self.radius,
                problem,
                width,
                height,
            }),
        }
    }
}

/// The camera that photographed the ball.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Camera {
    /// Parallel rays (a long lens far away; Radiance `-vtl`).
    Orthographic,
    /// A pinhole at `distance` ball radii from the ball's centre (Radiance `-vtv`).
    Perspective {
        /// Eye to ball centre, in ball radii (more than 1).
        distance: f64,
    },
}

impl Camera {
    /// The perspective camera whose picture, `picture_width` pixels across a horizontal
    /// field of view of `fov_deg`, shows a ball of `radius_px`: the ball subtends
    /// β = atan(r / f) with f = (W/2) / tan(fov/2), so the eye is at 1 / sin β radii.
    pub fn from_fov(fov_deg: f64, picture_width: u32, radius_px: f64) -> Result<Camera> {
        if !(fov_deg > 0.0 && fov_deg < 180.0) {
            return Err(ProbeError::BadOption(format!(
                "field of view {fov_deg}°: expected more than 0 and less than 180 degrees"
            )));
        }
        if radius_px.is_nan() || radius_px <= 0.0 {
            return Err(ProbeError::BadOption(format!(
                "ball radius {radius_px} px: must be positive"
            )));
        }
        let f = picture_width as f64 * 0.5 / (fov_deg.to_radians() * 0.5).tan();
        Ok(Camera::Perspective {
            distance: f.hypot(radius_px) / radius_px,
        })
    }
}

/// The camera's orientation in the world: unit view direction, right and up.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Frame {
    /// Where the camera looks (Radiance `-vd`), towards the ball.
    pub forward: Vec3,
    /// Picture right (`-vd × -vu`).
    pub right: Vec3,
    /// Picture up.
    pub up: Vec3,
}

impl Default for Frame {
    /// Looking north with +z up (Radiance's default view).
    fn default() -> Frame {
        Frame {
            forward: [0.0, 1.0, 0.0],
            right: [1.0, 0.0, 0.0],
            up: [0.0, 0.0, 1.0],
        }
    }
}

impl Frame {
    /// The orientation of a Radiance view: its `-vd` and `-vu` (the rest of the view,
    /// its type and size, does not matter here), made orthonormal as Radiance's
    /// `setview` does.
    pub fn from_view(view: &View) -> Result<Frame> {
        let forward = normalize(view.direction)
            .ok_or_else(|| ProbeError::BadOption("zero or invalid view direction (-vd)".into()))?;
        let up = normalize(view.up)
            .ok_or_else(|| ProbeError::BadOption("zero or invalid view up (-vu)".into()))?;
        let right = normalize(cross(forward, up)).ok_or_else(|| {
            ProbeError::BadOption("view up (-vu) parallel to the view direction (-vd)".into())
        })?;
        Ok(Frame {
            forward,
            right,
            up: cross(right, forward),
        })
    }

    /// This frame turned about +z by `deg`, counter-clockwise seen from above (a camera
    /// looking north turned by 90° looks west).
    pub fn rotated(&self, deg: f64) -> Frame {
        let (s, c) = deg.to_radians().sin_cos();
        Frame {
            forward: rotate_z(self.forward, c, s),
            right: rotate_z(self.right, c, s),
            up: rotate_z(self.up, c, s),
        }
    }

    /// World direction of camera-frame vector (x right, y up, z towards the camera).
    fn world_of(&self, v: Vec3) -> Vec3 {
        add(
            add(scale(self.right, v[0]), scale(self.up, v[1])),
            scale(self.forward, -v[2]),
        )
    }

    /// Camera-frame coordinates of a world vector.
    fn camera_of(&self, d: Vec3) -> Vec3 {
        [dot(d, self.right), dot(d, self.up), -dot(d, self.forward)]
    }
}

/// Entries of the perspective camera's hit-point table.
const TABLE: usize = 4096;

/// The reflection geometry of one photographed ball: picture position ↔ world direction.
#[derive(Debug, Clone)]
pub struct BallMapping {
    ball: Ball,
    camera: Camera,
    /// The frame whose forward axis runs from the eye through the ball's centre.
    frame: Frame,
    /// Perspective: focal length in pixels.
    focal: f64,
    /// Perspective: reflection angle from the camera (rising) and image radius in
    /// pixels, for hit points spread evenly from the ball's centre to its silhouette.
    table: Vec<(f64, f64)>,
}

impl BallMapping {
    /// The mapping for `ball` in a `width` × `height` picture taken by `camera` with
    /// orientation `frame`. A perspective camera's axis is turned to pass through the
    /// ball's centre when the ball is off the picture's centre (the ball is then taken
    /// as seen square-on along that axis, which is close for balls near the middle).
    pub fn new(ball: Ball, camera: Camera, frame: Frame, width: u32, height: u32) -> Result<Self> {
        ball.check_inside(width, height)?;
        let mut mapping = BallMapping {
            ball,
            camera,
            frame,
            focal: 0.0,
            table: Vec::new(),
        };
        if let Camera::Perspective { distance } = camera {
            if !(distance.is_finite() && distance > 1.0 + 1e-6) {
                return Err(ProbeError::BadOption(format!(
                    "camera distance {distance} ball radii: the eye must be outside the ball (more than 1)"
                )));
            }
            let f = ball.radius * (distance * distance - 1.0).sqrt();
            mapping.focal = f;
            let dx = ball.x - width as f64 * 0.5;
            let dy = height as f64 * 0.5 - ball.y;
            let axis = normalize(add(
                scale(frame.forward, f),
                add(scale(frame.right, dx), scale(frame.up, dy)),
            ))
            .unwrap_or(frame.forward);
            let right = normalize(cross(axis, frame.up)).unwrap_or(frame.right);
            mapping.frame = Frame {
                forward: axis,
                right,
                up: cross(right, axis),
            };
            let psi_max = (1.0 / distance).acos();
            let mut last = 0.0f64;
            mapping.table = (0..TABLE)
                .map(|k| {
                    let psi = psi_max * k as f64 / (TABLE - 1) as f64;
                    let (sp, cp) = psi.sin_cos();
                    // Hit point (sin ψ, cos ψ) in the plane (radial, towards camera);
                    // the eye at (0, D).
                    let i = normalize([sp, cp - distance, 0.0]).unwrap_or([0.0, -1.0, 0.0]);
                    let n = [sp, cp, 0.0];
                    let r = add(i, scale(n, -2.0 * dot(i, n)));
                    let gamma = r[0].atan2(r[1]).max(last);
                    last = gamma;
                    (gamma, f * sp / (distance - cp))
                })
                .collect();
        }
        Ok(mapping)
    }

    /// The ball.
    pub fn ball(&self) -> Ball {
        self.ball
    }

    /// The camera frame used (for a perspective camera, its axis through the ball).
    pub fn frame(&self) -> Frame {
        self.frame
    }

    /// World direction reflected at picture position `(x, y)` (pixels, y down), or
    /// `None` off the ball.
    pub fn reflect(&self, x: f64, y: f64) -> Option<Vec3> {
        let (a, b) = (x - self.ball.x, self.ball.y - y);
        let r = match self.camera {
            Camera::Orthographic => {
                let (a, b) = (a / self.ball.radius, b / self.ball.radius);
                let rho2 = a * a + b * b;
                if rho2.is_nan() || rho2 > 1.0 {
                    return None;
                }
                let nz = (1.0 - rho2).sqrt();
                [2.0 * nz * a, 2.0 * nz * b, 2.0 * nz * nz - 1.0]
            }
            Camera::Perspective { distance } => {
                let dir = normalize([a, b, -self.focal])?;
                let od = distance * dir[2];
                let disc = od * od - (distance * distance - 1.0);
                if disc.is_nan() || disc < 0.0 {
                    return None;
                }
                let t = -od - disc.sqrt();
                let n = [t * dir[0], t * dir[1], distance + t * dir[2]];
                add(dir, scale(n, -2.0 * dot(dir, n)))
            }
        };
        normalize(self.frame.world_of(r))
    }

    /// Angle between world direction `d` and the direction from the ball to the camera
    /// (0: the camera's own reflection at the ball's centre; π: straight behind).
    pub fn camera_angle(&self, d: Vec3) -> f64 {
        angle_between(
            normalize(d).unwrap_or(self.frame.forward),
            scale(self.frame.forward, -1.0),
        )
    }

    /// Largest reflection angle the camera sees (π for orthographic; π − asin(1/D) for a
    /// perspective camera, the rest being hidden behind the ball).
    pub fn max_angle(&self) -> f64 {
        match self.camera {
            Camera::Orthographic => PI,
            Camera::Perspective { .. } => self.table.last().map_or(PI, |t| t.0),
        }
    }

    /// Image radius (pixels) of the reflection at angle `gamma` from the camera.
    fn radius_at(&self, gamma: f64) -> Option<f64> {
        match self.camera {
            Camera::Orthographic => Some(self.ball.radius * (0.5 * gamma).sin()),
            Camera::Perspective { .. } => {
                let t = &self.table;
                let last = t.last()?;
                if gamma > last.0 {
                    return None;
                }
                let k = t.partition_point(|e| e.0 < gamma).clamp(1, t.len() - 1);
                let (g0, r0) = t[k - 1];
                let (g1, r1) = t[k];
                let f = if g1 > g0 {
                    (gamma - g0) / (g1 - g0)
                } else {
                    0.0
                };
                Some(r0 + f.clamp(0.0, 1.0) * (r1 - r0))
            }
        }
    }

    /// Picture position (pixels, y down) where world direction `d` is reflected, or
    /// `None` where the ball hides it (or `d` is not a direction).
    pub fn locate(&self, d: Vec3) -> Option<[f64; 2]> {
        let c = self.frame.camera_of(normalize(d)?);
        if let Camera::Orthographic = self.camera {
            // ρ = R sin(γ/2) along (c0, c1)/sin γ, i.e. R (c0, c1) / sqrt(2 (1 + cos γ)):
            // the same point without trigonometry (this is the hot loop of an unwrap).
            let k = 2.0 * (1.0 + c[2]);
            if k <= 1e-30 {
                return Some([self.ball.x + self.ball.radius, self.ball.y]);
            }
            let f = self.ball.radius / k.sqrt();
            return Some([self.ball.x + f * c[0], self.ball.y - f * c[1]]);
        }
        let s = (c[0] * c[0] + c[1] * c[1]).sqrt();
        let gamma = s.atan2(c[2]);
        let rho = self.radius_at(gamma)?;
        let (ex, ey) = if s > 1e-15 {
            (c[0] / s, c[1] / s)
        } else {
            (1.0, 0.0)
        };
        Some([self.ball.x + rho * ex, self.ball.y - rho * ey])
    }

    /// Greatest number of picture pixels per radian of direction around `d`: around the
    /// ball ρ / sin γ, which grows without bound towards the rim (capped at 10⁹).
    pub fn density(&self, d: Vec3) -> f64 {
        let gamma = self.camera_angle(d);
        let around = match self.radius_at(gamma) {
            Some(rho) if gamma > 1e-6 => rho / gamma.sin().max(1e-9),
            _ => self.ball.radius,
        };
        let radial = match self.camera {
            Camera::Orthographic => self.ball.radius * 0.5 * (0.5 * gamma).cos(),
            Camera::Perspective { .. } => {
                let h = 1e-3;
                match (
                    self.radius_at(gamma + h),
                    self.radius_at((gamma - h).max(0.0)),
                ) {
                    (Some(a), Some(b)) => (a - b).abs() / (gamma + h - (gamma - h).max(0.0)),
                    _ => self.ball.radius,
                }
            }
        };
        around.max(radial).min(1e9)
    }
}

/// One photograph of the ball, ready to unwrap.
#[derive(Debug, Clone)]
pub struct BallPhoto<'a> {
    /// The picture (checked: no NaN/Inf, see [`crate::map::sanitize`]).
    pub image: &'a Image,
    /// Its reflection geometry.
    pub mapping: BallMapping,
    /// The mirror's reflectance per channel (R, G, B), divided out.
    pub reflectance: [f64; 3],
}

/// Weights of a two-view merge, as angles (degrees) from each camera's own reflection.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct BlendOptions {
    /// Within this angle of its camera a view has no weight (the camera and the
    /// photographer).
    pub camera_inner_deg: f64,
    /// From this angle out a view has full weight (smoothstep in between).
    pub camera_outer_deg: f64,
    /// From this angle the weight falls towards the rim...
    pub rim_start_deg: f64,
    /// ... reaching zero here (or at the edge of what a perspective camera sees).
    pub rim_end_deg: f64,
}

impl Default for BlendOptions {
    fn default() -> BlendOptions {
        BlendOptions {
            camera_inner_deg: 12.0,
            camera_outer_deg: 30.0,
            rim_start_deg: 120.0,
            rim_end_deg: 160.0,
        }
    }
}

fn smoothstep(e0: f64, e1: f64, x: f64) -> f64 {
    if e1 <= e0 {
        return if x >= e1 { 1.0 } else { 0.0 };
    }
    let t = ((x - e0) / (e1 - e0)).clamp(0.0, 1.0);
    t * t * (3.0 - 2.0 * t)
}

impl BlendOptions {
    /// Weight of a view for a direction `gamma` radians from its camera, given the
    /// largest angle it sees.
    pub fn weight(&self, gamma: f64, max_angle: f64) -> f64 {
        let g = gamma.to_degrees();
        let end = self.rim_end_deg.min(max_angle.to_degrees() - 1.0);
        let start = self.rim_start_deg.min(end - 1.0);
        smoothstep(self.camera_inner_deg, self.camera_outer_deg, g)
            * (1.0 - smoothstep(start, end, g))
    }

    fn check(&self) -> Result<()> {
        let a = [
            self.camera_inner_deg,
            self.camera_outer_deg,
            self.rim_start_deg,
            self.rim_end_deg,
        ];
        if a.iter().any(|v| !(0.0..=180.0).contains(v))
            || !(a[0] <= a[1] && a[1] < a[2] && a[2] <= a[3])
        {
            return Err(ProbeError::BadOption(format!(
                "blend angles {a:?}: need 0 <= camera inner <= outer < rim start <= rim end <= 180 degrees"
            )));
        }
        Ok(())
    }
}

/// Bilinear value of `img` at picture position `(x, y)` (pixels, y down; pixel centres
/// at half-integers), the taps clamped to the picture.
fn picture_sample(img: &Image, x: f64, y: f64, out: &mut [f64; 4]) {
    let (w, h) = (img.width() as i64, img.height() as i64);
    let c = img.channels().count();
    let data = img.data();
    let (x, y) = (x - 0.5, y - 0.5);
    let (i0, j0) = (x.floor(), y.floor());
    let (fx, fy) = (x - i0, y - j0);
    let (i0, j0) = (i0 as i64, j0 as i64);
    *out = [0.0; 4];
    for (di, dj, wt) in [
        (0, 0, (1.0 - fx) * (1.0 - fy)),
        (1, 0, fx * (1.0 - fy)),
        (0, 1, (1.0 - fx) * fy),
        (1, 1, fx * fy),
    ] {
        let i = (i0 + di).clamp(0, w - 1);
        let j = (j0 + dj).clamp(0, h - 1);
        let k = (j * w + i) as usize * c;
        for (o, v) in out.iter_mut().zip(&data[k..k + c]) {
            *o += wt * *v as f64;
        }
    }
}

/// The value of one photo at direction `d` in the first photo's units (reflectance
/// divided out, exposures matched), or `false` where its ball hides `d`.
fn photo_value(p: &BallPhoto<'_>, exposure_ratio: f64, d: Vec3, out: &mut [f64; 4]) -> bool {
    let Some([x, y]) = p.mapping.locate(d) else {
        return false;
    };
    // Keep the taps on the ball: pull positions in the last half pixel inwards.
    let b = p.mapping.ball();
    let (dx, dy) = (x - b.x, y - b.y);
    let rho = (dx * dx + dy * dy).sqrt();
    let lim = (b.radius - 0.5).max(0.0);
    let (x, y) = if rho > lim && rho > 0.0 {
        (b.x + dx * lim / rho, b.y + dy * lim / rho)
    } else {
        (x, y)
    };
    picture_sample(p.image, x, y, out);
    let r = &p.reflectance;
    match p.image.channels() {
        Channels::Y => out[0] /= (r[0] + r[1] + r[2]) / 3.0,
        _ => {
            for k in 0..3 {
                out[k] /= r[k];
            }
        }
    }
    let colour = match p.image.channels() {
        Channels::Rgba => 3,
        other => other.count(),
    };
    for o in out.iter_mut().take(colour) {
        *o *= exposure_ratio;
    }
    true
}

/// Unwrap one photo, or merge several, into a map of geometry `dst`. One photo gives
/// every direction its ball sees, unweighted; with two or more, each direction is the
/// mean of the photos weighted by [`BlendOptions::weight`] (falling back to the plain
/// mean where every weight vanishes). The output keeps the first picture's
/// colorimetry, scale, exposure and header.
pub fn unwrap(
    photos: &[BallPhoto<'_>],
    dst: &Geometry,
    blend: &BlendOptions,
    opts: &ResampleOptions,
    progress: Progress<'_>,
) -> Result<Image> {
    let Some(first) = photos.first() else {
        return Err(ProbeError::BadOption("no ball photograph to unwrap".into()));
    };
    blend.check()?;
    for (k, p) in photos.iter().enumerate() {
        if !p.reflectance.iter().all(|r| r.is_finite() && *r > 0.0) {
            return Err(ProbeError::BadOption(format!(
                "reflectance {:?}: each value must be positive",
                p.reflectance
            )));
        }
        if k > 0
            && (p.image.channels() != first.image.channels()
                || !p.image.colorimetry.approx_eq(&first.image.colorimetry))
        {
            return Err(ProbeError::BadOption(format!(
                "photograph {} has other channels or primaries than the first ({:?} vs {:?}); convert it first",
                k + 1,
                p.image.channels(),
                first.image.channels()
            )));
        }
    }
    let ratios: Vec<f64> = photos
        .iter()
        .map(|p| first.image.exposure / p.image.exposure)
        .collect();
    let channels = first.image.channels().count();
    let several = photos.len() > 1;
    let data = render(
        dst,
        channels,
        opts,
        |d| {
            photos
                .iter()
                .map(|p| p.mapping.density(d))
                .fold(0.0, f64::max)
        },
        |d, out| {
            if !several {
                return if photo_value(first, 1.0, d, out) {
                    1.0
                } else {
                    0.0
                };
            }
            let mut val = [0.0; 4];
            let (mut acc, mut plain) = ([0.0; 4], [0.0; 4]);
            let (mut wsum, mut seen) = (0.0, 0usize);
            for (p, ratio) in photos.iter().zip(&ratios) {
                if !photo_value(p, *ratio, d, &mut val) {
                    continue;
                }
                let w = blend.weight(p.mapping.camera_angle(d), p.mapping.max_angle());
                for k in 0..channels {
                    acc[k] += w * val[k];
                    plain[k] += val[k];
                }
                wsum += w;
                seen += 1;
            }
            if seen == 0 {
                return 0.0;
            }
            for k in 0..channels {
                out[k] = if wsum > 1e-6 {
                    acc[k] / wsum
                } else {
                    plain[k] / seen as f64
                };
            }
            1.0
        },
        progress,
    )?;
    output_image(dst, first.image, data)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::layout::Layout;
    use crate::map::EnvMap;

    /// A smooth analytic environment with a warm spot high in the south-east.
    fn sky(d: Vec3) -> [f64; 3] {
        let spot = normalize([0.6, -0.5, 0.6]).unwrap();
        let s = (-(angle_between(d, spot).powi(2)) / 0.3).exp();
        let base = 0.5 + 0.4 * d[2] + 0.1 * d[0];
        [base + 2.0 * s, base + 1.2 * s, base + 0.3 * d[1].abs()]
    }

    /// An orthographic picture of the ball in `sky`, made analytically and
    /// independently of the mapping: reflect each pixel's ray off the sphere.
    fn render_ball(size: u32, ball: Ball, frame: Frame, reflectance: f64) -> Image {
        let mut data = vec![0f32; (size * size * 3) as usize];
        let ss = 4;
        for j in 0..size {
            for i in 0..size {
                let mut acc = [0.0; 3];
                let mut n = 0;
                for a in 0..ss {
                    for b in 0..ss {
                        let x = i as f64 + (a as f64 + 0.5) / ss as f64;
                        let y = j as f64 + (b as f64 + 0.5) / ss as f64;
                        let (u, v) = ((x - ball.x) / ball.radius, (ball.y - y) / ball.radius);
                        if u * u + v * v > 1.0 {
                            continue;
                        }
                        let normal = add(
                            add(scale(frame.right, u), scale(frame.up, v)),
                            scale(frame.forward, -(1.0 - u * u - v * v).sqrt()),
                        );
                        let i_dir = frame.forward;
                        let r = add(i_dir, scale(normal, -2.0 * dot(i_dir, normal)));
                        let c = sky(r);
                        for k in 0..3 {
                            acc[k] += c[k] * reflectance;
                        }
                        n += 1;
                    }
                }
                if n > 0 {
                    let k = ((j * size + i) * 3) as usize;
                    for c in 0..3 {
                        data[k + c] = (acc[c] / n as f64) as f32;
                    }
                }
            }
        }
        Image::from_data(size, size, Channels::Rgb, data).unwrap()
    }

    fn none(_: u32, _: u32) {}

    #[test]
    fn ball_parsing_and_bounds() {
        let b: Ball = "100.5, 80,40".parse().unwrap();
        assert_eq!((b.x, b.y, b.radius), (100.5, 80.0, 40.0));
        assert!("1,2".parse::<Ball>().is_err());
        assert!("1,2,x".parse::<Ball>().is_err());
        assert!(b.check_inside(200, 200).is_ok());
        let e = b.check_inside(130, 200).unwrap_err().to_string();
        assert!(e.contains("right edge"), "{e}");
        assert!(Ball {
            x: 5.0,
            y: 5.0,
            radius: 1.0
        }
        .check_inside(10, 10)
        .is_err());
    }

    #[test]
    fn orthographic_geometry_is_the_mirror_law() {
        let ball = Ball {
            x: 50.0,
            y: 50.0,
            radius: 40.0,
        };
        let m = BallMapping::new(ball, Camera::Orthographic, Frame::default(), 100, 100).unwrap();
        // The centre reflects the camera (south), the rim what is behind (north).
        let c = m.reflect(50.0, 50.0).unwrap();
        assert!(angle_between(c, [0.0, -1.0, 0.0]) < 1e-12);
        // Halfway up (ρ = sin 45°) the ball shows straight up.
        let up = m.reflect(50.0, 50.0 - 40.0 * (0.5f64).sqrt()).unwrap();
        assert!(angle_between(up, [0.0, 0.0, 1.0]) < 1e-12, "{up:?}");
        for (x, y) in [(60.0, 30.0), (20.0, 70.0), (89.0, 50.0)] {
            let d = m.reflect(x, y).unwrap();
            let [x2, y2] = m.locate(d).unwrap();
            assert!((x - x2).abs() < 1e-9 && (y - y2).abs() < 1e-9);
        }
    }

    #[test]
    fn perspective_geometry_round_trips_and_tends_to_orthographic() {
        let ball = Ball {
            x: 60.0,
            y: 60.0,
            radius: 50.0,
        };
        let m = BallMapping::new(
            ball,
            Camera::Perspective { distance: 3.0 },
            Frame::default(),
            120,
            120,
        )
        .unwrap();
        for (x, y) in [(60.0, 60.0), (80.0, 30.0), (20.0, 75.0), (105.0, 60.0)] {
            let d = m.reflect(x, y).unwrap();
            let [x2, y2] = m.locate(d).unwrap();
            assert!(
                (x - x2).abs() < 1e-3 && (y - y2).abs() < 1e-3,
                "{x},{y} -> {x2},{y2}"
            );
        }
        // The blind cone behind the ball: asin(1/3).
        assert!((m.max_angle() - (PI - (1.0f64 / 3.0).asin())).abs() < 1e-6);
        assert!(m.locate([0.0, 1.0, 0.0]).is_none());
        // Far away the perspective camera agrees with the orthographic one.
        let far = BallMapping::new(
            ball,
            Camera::Perspective { distance: 1e4 },
            Frame::default(),
            120,
            120,
        )
        .unwrap();
        let ortho =
            BallMapping::new(ball, Camera::Orthographic, Frame::default(), 120, 120).unwrap();
        for (x, y) in [(80.0, 30.0), (20.0, 75.0)] {
            let a = far.reflect(x, y).unwrap();
            let b = ortho.reflect(x, y).unwrap();
            assert!(angle_between(a, b) < 1e-3);
        }
        let cam = Camera::from_fov(
            2.0 * (0.25f64).atan().to_degrees(),
            100,
            200.0 / 8f64.sqrt(),
        )
        .unwrap();
        if let Camera::Perspective { distance } = cam {
            assert!((distance - 3.0).abs() < 1e-9, "{distance}");
        }
    }

    #[test]
    fn unwrapping_an_analytic_ball_recovers_the_environment() {
        let size = 400;
        let ball = Ball {
            x: 200.0,
            y: 200.0,
            radius: 190.0,
        };
        let frame = Frame::default().rotated(30.0);
        let img = render_ball(size, ball, frame, 0.8);
        let mapping = BallMapping::new(ball, Camera::Orthographic, frame, size, size).unwrap();
        let photo = BallPhoto {
            image: &img,
            mapping: mapping.clone(),
            reflectance: [0.8; 3],
        };
        let g = Geometry::with_width(Layout::LatLong, 256).unwrap();
        let out = unwrap(
            &[photo],
            &g,
            &BlendOptions::default(),
            &ResampleOptions::default(),
            &none,
        )
        .unwrap();
        let map = EnvMap::new(out, Layout::LatLong).unwrap();
        let mut errs = Vec::new();
        for j in 0..g.height() {
            for i in 0..g.width() {
                let d = g
                    .pixel_to_direction(i as f64 + 0.5, j as f64 + 0.5)
                    .unwrap();
                if mapping.camera_angle(d).to_degrees() > 150.0 {
                    continue;
                }
                let k = ((j * g.width() + i) * 3) as usize;
                let got = &map.image().data()[k..k + 3];
                for (g, w) in got.iter().zip(sky(d)) {
                    errs.push((*g as f64 / w - 1.0).abs());
                }
            }
        }
        errs.sort_by(f64::total_cmp);
        let median = errs[errs.len() / 2];
        let p99 = errs[errs.len() * 99 / 100];
        assert!(median < 2e-3 && p99 < 2e-2, "median {median}, p99 {p99}");
    }

    #[test]
    fn two_views_fill_each_others_blind_spots() {
        let size = 300;
        let ball = Ball {
            x: 150.0,
            y: 150.0,
            radius: 140.0,
        };
        let f1 = Frame::default();
        let f2 = f1.rotated(90.0);
        let mut a = render_ball(size, ball, f1, 1.0);
        let b = render_ball(size, ball, f2, 1.0);
        // The photographer: a black blot over the middle of the first ball.
        for j in 140..160u32 {
            for i in 140..160u32 {
                let k = ((j * size + i) * 3) as usize;
                a.data_mut()[k..k + 3].fill(0.0);
            }
        }
        let m1 = BallMapping::new(ball, Camera::Orthographic, f1, size, size).unwrap();
        let m2 = BallMapping::new(ball, Camera::Orthographic, f2, size, size).unwrap();
        let photos = [
            BallPhoto {
                image: &a,
                mapping: m1.clone(),
                reflectance: [1.0; 3],
            },
            BallPhoto {
                image: &b,
                mapping: m2,
                reflectance: [1.0; 3],
            },
        ];
        let g = Geometry::with_width(Layout::LatLong, 128).unwrap();
        let o = ResampleOptions::default();
        let merged = unwrap(&photos, &g, &BlendOptions::default(), &o, &none).unwrap();
        let single = unwrap(&photos[..1], &g, &BlendOptions::default(), &o, &none).unwrap();
        let (mut worst_merged, mut worst_single) = (0.0f64, 0.0f64);
        for j in 0..g.height() {
            for i in 0..g.width() {
                let d = g
                    .pixel_to_direction(i as f64 + 0.5, j as f64 + 0.5)
                    .unwrap();
                let k = ((j * g.width() + i) * 3) as usize;
                let want = sky(d)[0];
                let e_m = (merged.data()[k] as f64 / want - 1.0).abs();
                let e_s = (single.data()[k] as f64 / want - 1.0).abs();
                if m1.camera_angle(d).to_degrees() < 5.0 {
                    worst_single = worst_single.max(e_s);
                }
                worst_merged = worst_merged.max(e_m);
            }
        }
        assert!(
            worst_single > 0.9,
            "the blot shows in one view: {worst_single}"
        );
        assert!(worst_merged < 0.05, "merged: {worst_merged}");
    }
}
