//! Per-pixel directions and solid angles of a picture under its view: what glare
//! evaluation needs to turn a fisheye picture into luminances over the visual field.
//!
//! A pixel's solid angle is the area of the spherical quadrilateral whose corners are the
//! rays through the pixel's four corners (evalglare's `pict_get_sangle` measures the same
//! figure from the great-circle normals; here it is two spherical triangles, Van
//! Oosterom & Strackee 1983). A pixel is part of the picture when all four corner rays
//! exist (inside a fisheye's circle) and, for angular fisheyes, when its centre ray is
//! not behind the viewer — evalglare's `pict_is_validpixel` rule.

use candela_image::{Projection, ViewType};
use rayon::prelude::*;

/// Directions and solid angles of every pixel, top row first.
#[derive(Debug, Clone)]
pub struct PixelGeometry {
    width: usize,
    height: usize,
    /// Unit direction of each pixel's centre ray (zero for pixels outside the view).
    directions: Vec<[f64; 3]>,
    /// Solid angle of each pixel in steradians (zero outside the view).
    solid_angles: Vec<f64>,
    /// The view's unit direction.
    pub view_direction: [f64; 3],
    /// The view's unit up vector.
    pub view_up: [f64; 3],
    /// Smallest angle between horizontally or vertically adjacent pixel centres
    /// (radians), which bounds how many pixels a given angle can span.
    pub min_pixel_angle: f64,
    projection: Projection,
}

pub(crate) fn dot(a: [f64; 3], b: [f64; 3]) -> f64 {
    a[0] * b[0] + a[1] * b[1] + a[2] * b[2]
}

fn cross(a: [f64; 3], b: [f64; 3]) -> [f64; 3] {
    [
        a[1] * b[2] - a[2] * b[1],
        a[2] * b[0] - a[0] * b[2],
        a[0] * b[1] - a[1] * b[0],
    ]
}

/// Area of the spherical triangle with unit-vector corners `a`, `b`, `c`.
fn triangle_area(a: [f64; 3], b: [f64; 3], c: [f64; 3]) -> f64 {
    let triple = dot(a, cross(b, c)).abs();
    let denominator = 1.0 + dot(a, b) + dot(b, c) + dot(c, a);
    2.0 * triple.atan2(denominator)
}

impl PixelGeometry {
    /// Compute the geometry of a `width` × `height` picture under `projection`.
    pub fn new(projection: &Projection, width: usize, height: usize) -> PixelGeometry {
        let (w, h) = (width as f64, height as f64);
        // Corner rays on a (width+1) x (height+1) lattice, top row first.
        let corners: Vec<Option<[f64; 3]>> = (0..=height)
            .into_par_iter()
            .flat_map_iter(|j| {
                let y = 1.0 - j as f64 / h;
                (0..=width).map(move |i| projection.ray(i as f64 / w, y).map(|(_, d)| d))
            })
            .collect();
        let angular = projection.view.kind == ViewType::Angular;
        let vdir = projection.view.direction;
        let per_pixel: Vec<([f64; 3], f64)> = (0..height)
            .into_par_iter()
            .flat_map_iter(|j| {
                let corners = &corners;
                (0..width).map(move |i| {
                    let at = |di: usize, dj: usize| corners[(j + dj) * (width + 1) + i + di];
                    let quad = (at(0, 0), at(1, 0), at(1, 1), at(0, 1));
                    let (Some(a), Some(b), Some(c), Some(d)) = quad else {
                        return ([0.0; 3], 0.0);
                    };
                    let centre = projection.ray((i as f64 + 0.5) / w, 1.0 - (j as f64 + 0.5) / h);
                    let Some((_, dir)) = centre else {
                        return ([0.0; 3], 0.0);
                    };
                    if angular && dot(dir, vdir) < 0.0 {
                        return ([0.0; 3], 0.0);
                    }
                    let omega = triangle_area(a, b, c) + triangle_area(a, c, d);
                    if omega > 0.0 && omega.is_finite() {
                        (dir, omega)
                    } else {
                        ([0.0; 3], 0.0)
                    }
                })
            })
            .collect();
        let (directions, solid_angles): (Vec<_>, Vec<_>) = per_pixel.into_iter().unzip();
        let min_pixel_angle = (0..height)
            .into_par_iter()
            .map(|j| {
                let mut least = f64::INFINITY;
                for i in 0..width {
                    let k = j * width + i;
                    if solid_angles[k] <= 0.0 {
                        continue;
                    }
                    let mut consider = |n: usize| {
                        if solid_angles[n] > 0.0 {
                            let c = dot(directions[k], directions[n]).clamp(-1.0, 1.0);
                            least = least.min(c.acos());
                        }
                    };
                    if i + 1 < width {
                        consider(k + 1);
                    }
                    if j + 1 < height {
                        consider(k + width);
                    }
                }
                least
            })
            .reduce(|| f64::INFINITY, f64::min);
        PixelGeometry {
            width,
            height,
            directions,
            solid_angles,
            view_direction: vdir,
            view_up: projection.view.up,
            min_pixel_angle,
            projection: *projection,
        }
    }

    /// Picture width in pixels.
    pub fn width(&self) -> usize {
        self.width
    }

    /// Picture height in pixels.
    pub fn height(&self) -> usize {
        self.height
    }

    /// Unit direction of pixel `index` (row-major, top row first).
    pub fn direction(&self, index: usize) -> [f64; 3] {
        self.directions[index]
    }

    /// Solid angle of pixel `index` in steradians; zero outside the view.
    pub fn solid_angle(&self, index: usize) -> f64 {
        self.solid_angles[index]
    }

    /// Whether pixel `index` belongs to the evaluated field of view.
    pub fn is_valid(&self, index: usize) -> bool {
        self.solid_angles[index] > 0.0
    }

    /// Unit direction through a point of the picture given in pixel coordinates
    /// (`x` from the left edge, `y` from the top edge, pixel centres at `n + 0.5`).
    pub fn direction_at(&self, x: f64, y: f64) -> Option<[f64; 3]> {
        self.projection
            .ray(x / self.width as f64, 1.0 - y / self.height as f64)
            .map(|(_, d)| d)
    }

    /// Sum of all pixel solid angles (2π for a complete 180° fisheye).
    pub fn total_solid_angle(&self) -> f64 {
        self.solid_angles.par_iter().sum()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use candela_image::View;

    fn fisheye(kind: char, size: usize) -> PixelGeometry {
        let words = format!("-vt{kind} -vp 0 0 0 -vd 0 1 0 -vu 0 0 1 -vh 180 -vv 180");
        let view = View::from_words(&words, None).unwrap();
        PixelGeometry::new(&view.projection().unwrap(), size, size)
    }

    #[test]
    fn angular_fisheye_covers_the_hemisphere() {
        // Pixels straddling the circle count whole (their centre is in front), so the sum
        // exceeds 2π by about the rim's half pixels, less as pixels shrink.
        let two_pi = 2.0 * std::f64::consts::PI;
        let coarse = fisheye('a', 100).total_solid_angle() - two_pi;
        let fine = fisheye('a', 400).total_solid_angle() - two_pi;
        assert!(fine.abs() < coarse.abs(), "{fine} vs {coarse}");
        assert!(fine.abs() < 0.01 * two_pi, "{fine}");
    }

    #[test]
    fn cosine_weighted_sum_is_pi() {
        // ∫ cos θ dω over the hemisphere is π: the illuminance of a uniform 1 cd/m² field.
        // A hemispherical fisheye leaves out the pixels its circle cuts; they lie within
        // two pixels of the rim, where cos θ dω sums to at most π(1 − (1 − 2/R)²).
        for (kind, size) in [('h', 300), ('a', 300)] {
            let g = fisheye(kind, size);
            let e: f64 = (0..size * size)
                .map(|k| dot(g.direction(k), g.view_direction) * g.solid_angle(k))
                .sum();
            let r = size as f64 / 2.0;
            let rim = std::f64::consts::PI * (1.0 - (1.0 - 2.0 / r).powi(2));
            assert!((e - std::f64::consts::PI).abs() < rim, "{kind}: {e}");
        }
    }

    #[test]
    fn corners_of_an_angular_fisheye_are_outside() {
        let g = fisheye('a', 64);
        assert!(!g.is_valid(0));
        assert!(g.is_valid(32 * 64 + 32));
        let centre = g.direction(32 * 64 + 32);
        assert!(dot(centre, [0.0, 1.0, 0.0]) > 0.999);
        assert!(g.min_pixel_angle > 0.0 && g.min_pixel_angle < std::f64::consts::PI / 64.0);
    }
}
