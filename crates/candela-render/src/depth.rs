//! Depth buffers as Radiance's `rpict -z` writes them: for each pixel, top row first, the
//! distance from the view's ray origin to the first surface its centre ray meets (seed
//! course notes "What about animation?": depth lets pictures be reprojected to other
//! views). As in Radiance, a thin glass pane that passes more light straight through
//! than it reflects does not stop the ray: the distance is that of what is seen through
//! it (so a window shows the sky's [`NO_HIT_DISTANCE`]); mirrors and everything else
//! stop it. Rays that meet nothing, or fall outside a fisheye's circle, get
//! [`NO_HIT_DISTANCE`], as Radiance gives them.

use crate::math::{offset_origin, Ray, V3};
use crate::scene::Scene;
use candela_image::view::Projection;
use rayon::prelude::*;

/// The distance written where a pixel's ray meets nothing (Radiance's `FHUGE`).
pub const NO_HIT_DISTANCE: f32 = 1e10;

/// Most panes one ray passes through before its distance is taken where it is.
const MOST_PANES: usize = 16;

/// Distance along `ray` to the first surface that is not a see-through pane.
fn distance(scene: &Scene, mut ray: Ray) -> f32 {
    let mut travelled = 0.0;
    for _ in 0..=MOST_PANES {
        let Some(hit) = scene.intersect(&ray, f32::INFINITY) else {
            return NO_HIT_DISTANCE;
        };
        let m = &scene.materials[hit.material as usize];
        let cos = ray.d.dot(hit.ng).abs();
        match m.pane(cos) {
            Some((t, r)) if t.average() >= r.average() && t.average() > 0.0 => {
                travelled += hit.t;
                ray = Ray::new(offset_origin(hit.p, hit.ng, ray.d), ray.d);
            }
            _ => return travelled + hit.t,
        }
    }
    travelled
}

/// Distances along each pixel's centre ray, `width × height` values, top row first.
pub fn depth_buffer(scene: &Scene, proj: &Projection, width: u32, height: u32) -> Vec<f32> {
    let (w, h) = (width as usize, height as usize);
    let mut out = vec![NO_HIT_DISTANCE; w * h];
    out.par_chunks_mut(w.max(1))
        .enumerate()
        .for_each(|(y, row)| {
            for (x, z) in row.iter_mut().enumerate() {
                let px = (x as f64 + 0.5) / w as f64;
                let py = 1.0 - (y as f64 + 0.5) / h as f64;
                if let Some((o, d)) = proj.ray(px, py) {
                    let ray = Ray::new(V3::from_f64(o), V3::from_f64(d).normalized());
                    *z = distance(scene, ray);
                }
            }
        });
    out
}

/// The depth buffer as bytes: raw `f32` in the machine's byte order, no header (the
/// form `rpict -z` writes and `pinterp` reads).
pub fn depth_bytes(depth: &[f32]) -> Vec<u8> {
    depth.iter().flat_map(|v| v.to_ne_bytes()).collect()
}

/// Reads a depth file of `width × height` values; `None` when its length does not match.
pub fn parse_depth(bytes: &[u8], width: u32, height: u32) -> Option<Vec<f32>> {
    let n = width as usize * height as usize;
    if bytes.len() != n * 4 {
        return None;
    }
    Some(
        bytes
            .chunks_exact(4)
            .map(|c| f32::from_ne_bytes([c[0], c[1], c[2], c[3]]))
            .collect(),
    )
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn bytes_round_trip_and_lengths_are_checked() {
        let d = vec![1.5, NO_HIT_DISTANCE, 0.25, 3.0];
        let b = depth_bytes(&d);
        assert_eq!(parse_depth(&b, 2, 2).unwrap(), d);
        assert!(parse_depth(&b, 3, 2).is_none());
        assert!(parse_depth(&b[..15], 2, 2).is_none());
    }
}
