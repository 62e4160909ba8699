//! Sensor grids on a work plane (seed App. A, illuminance studies): points on a regular
//! grid over the floor of a room, lifted to the working height and facing up, as a
//! lighting designer lays out a calculation grid.
//!
//! The floor is every upward-facing triangle (normal within 30° of +z, either side) of
//! the named material; grid points are the centres of `spacing` × `spacing` cells of its
//! bounding rectangle that fall inside a floor triangle seen from above, so that L-shaped
//! and holed floors get only the points that lie over floor. Instanced geometry is not
//! searched (a floor is rarely an instance).

use crate::math::V3;
use crate::scene::Scene;
use crate::sensor::Sensor;

/// Why a grid cannot be made.
#[derive(Debug, thiserror::Error, PartialEq)]
pub enum GridError {
    /// No material of that name.
    #[error("the scene has no material {0:?} (materials: {1})")]
    NoMaterial(String, String),
    /// The material has no upward-facing faces.
    #[error("material {0:?} has no upward-facing faces to lay a grid on")]
    NoFloor(String),
    /// A non-positive or non-finite spacing, or a non-finite height.
    #[error(
        "grid spacing must be a positive number of metres and the height finite (got {0}, {1})"
    )]
    BadSize(f64, f64),
    /// Too many points.
    #[error("a {0} m grid over this floor has {1} points, more than the {2} allowed")]
    TooMany(f64, usize, usize),
}

/// The most points a grid may have.
pub const MAX_POINTS: usize = 1_000_000;

/// A floor triangle seen from above.
type Outline = [(f64, f64); 3];

fn inside(p: (f64, f64), t: &Outline) -> bool {
    let side = |a: (f64, f64), b: (f64, f64)| (b.0 - a.0) * (p.1 - a.1) - (b.1 - a.1) * (p.0 - a.0);
    let (d0, d1, d2) = (side(t[0], t[1]), side(t[1], t[2]), side(t[2], t[0]));
    let neg = d0 < 0.0 || d1 < 0.0 || d2 < 0.0;
    let pos = d0 > 0.0 || d1 > 0.0 || d2 > 0.0;
    !(neg && pos)
}

/// Grid points `spacing` apart, `height` above the floor faces of `material`, facing up.
/// Rows run along +y, points within a row along +x.
pub fn workplane_grid(
    scene: &Scene,
    material: &str,
    spacing: f64,
    height: f64,
) -> Result<Vec<Sensor>, GridError> {
    if !(spacing > 0.0 && spacing.is_finite() && height.is_finite()) {
        return Err(GridError::BadSize(spacing, height));
    }
    let ids: Vec<u32> = scene
        .materials
        .iter()
        .enumerate()
        .filter(|(_, m)| m.name == material)
        .map(|(i, _)| i as u32)
        .collect();
    if ids.is_empty() {
        let mut names: Vec<&str> = scene.materials.iter().map(|m| m.name.as_str()).collect();
        names.sort_unstable();
        names.dedup();
        return Err(GridError::NoMaterial(
            material.to_string(),
            names.join(", "),
        ));
    }
    let mut floor: Vec<(Outline, [f64; 3])> = Vec::new();
    for t in scene.triangles.iter().filter(|t| ids.contains(&t.material)) {
        let p = t.p.map(|v| v.to_f64());
        let e1 = [p[1][0] - p[0][0], p[1][1] - p[0][1], p[1][2] - p[0][2]];
        let e2 = [p[2][0] - p[0][0], p[2][1] - p[0][1], p[2][2] - p[0][2]];
        let n = [
            e1[1] * e2[2] - e1[2] * e2[1],
            e1[2] * e2[0] - e1[0] * e2[2],
            e1[0] * e2[1] - e1[1] * e2[0],
        ];
        let len = (n[0] * n[0] + n[1] * n[1] + n[2] * n[2]).sqrt();
        if len == 0.0 || (n[2] / len).abs() < 30f64.to_radians().cos() {
            continue;
        }
        // The triangle seen from above, and its plane n·p = c as z = c/nz − (nx/nz) x −
        // (ny/nz) y, to lift each point from the floor's own height.
        let outline = [(p[0][0], p[0][1]), (p[1][0], p[1][1]), (p[2][0], p[2][1])];
        floor.push((outline, [n[0] / n[2], n[1] / n[2], dot3(n, p[0]) / n[2]]));
    }
    if floor.is_empty() {
        return Err(GridError::NoFloor(material.to_string()));
    }
    let (mut x0, mut y0, mut x1, mut y1) = (
        f64::INFINITY,
        f64::INFINITY,
        f64::NEG_INFINITY,
        f64::NEG_INFINITY,
    );
    for (t, _) in &floor {
        for &(x, y) in t {
            x0 = x0.min(x);
            y0 = y0.min(y);
            x1 = x1.max(x);
            y1 = y1.max(y);
        }
    }
    // Cell centres: as many whole cells as fit, the grid centred, so no point lies on the
    // floor's edge (in a wall).
    let nx = ((x1 - x0) / spacing).floor().max(1.0) as usize;
    let ny = ((y1 - y0) / spacing).floor().max(1.0) as usize;
    if nx.saturating_mul(ny) > MAX_POINTS {
        return Err(GridError::TooMany(
            spacing,
            nx.saturating_mul(ny),
            MAX_POINTS,
        ));
    }
    // Centre the grid on the floor's bounding rectangle.
    let ox = x0 + 0.5 * ((x1 - x0) - (nx as f64 - 1.0) * spacing);
    let oy = y0 + 0.5 * ((y1 - y0) - (ny as f64 - 1.0) * spacing);
    let mut out = Vec::new();
    for j in 0..ny {
        for i in 0..nx {
            let q = (ox + i as f64 * spacing, oy + j as f64 * spacing);
            if let Some((_, plane)) = floor.iter().find(|(t, _)| inside(q, t)) {
                let z = plane[2] - plane[0] * q.0 - plane[1] * q.1;
                out.push(Sensor {
                    p: V3::from_f64([q.0, q.1, z + height]),
                    d: V3::from_f64([0.0, 0.0, 1.0]),
                });
            }
        }
    }
    if out.is_empty() {
        return Err(GridError::NoFloor(material.to_string()));
    }
    Ok(out)
}

fn dot3(a: [f64; 3], b: [f64; 3]) -> f64 {
    a[0] * b[0] + a[1] * b[1] + a[2] * b[2]
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::loader::{load_str, ColourChoice, LoadOptions};

    const ROOM: &str = "m floor =\n c\n rd .2\nm wall =\n c\n rd .5\n\
        v a =\n p 0 0 0\nv b =\n p 3 0 0\nv c =\n p 3 4 0\nv d =\n p 0 4 0\n\
        v e =\n p 0 0 2\nv f =\n p 3 0 2\n\
        m floor\nf a b c d\nm wall\nf a b f e\n";

    fn room() -> Scene {
        load_str(
            "room.mgf",
            ROOM,
            &ColourChoice::default(),
            &LoadOptions::default(),
        )
        .unwrap()
    }

    #[test]
    fn grid_covers_the_floor_at_the_working_height() {
        let g = workplane_grid(&room(), "floor", 0.5, 0.75).unwrap();
        // 3 m x 4 m at 0.5 m: 6 x 8 cell centres, from 0.25 m to 2.75 m and 3.75 m.
        assert_eq!(g.len(), 48);
        assert!(g
            .iter()
            .all(|s| s.p.x >= 0.249 && s.p.x <= 2.751 && s.p.y >= 0.249 && s.p.y <= 3.751));
        assert!(g
            .iter()
            .all(|s| (s.p.z - 0.75).abs() < 1e-6 && s.d.z == 1.0));
        let xs: Vec<f32> = g.iter().map(|s| s.p.x).collect();
        assert!(xs.iter().cloned().fold(f32::INFINITY, f32::min) >= 0.0);
        assert!(xs.iter().cloned().fold(0.0, f32::max) <= 3.0);
    }

    #[test]
    fn errors_name_the_problem() {
        let e = workplane_grid(&room(), "carpet", 0.5, 0.75).unwrap_err();
        assert!(
            e.to_string().contains("carpet") && e.to_string().contains("floor"),
            "{e}"
        );
        let e = workplane_grid(&room(), "wall", 0.5, 0.75).unwrap_err();
        assert_eq!(e, GridError::NoFloor("wall".into()));
        assert!(matches!(
            workplane_grid(&room(), "floor", 0.0, 0.75),
            Err(GridError::BadSize(..))
        ));
        assert!(matches!(
            workplane_grid(&room(), "floor", 1e-4, 0.75),
            Err(GridError::TooMany(..))
        ));
    }
}
