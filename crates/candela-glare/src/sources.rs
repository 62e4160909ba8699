//! Glare source detection in the manner of evalglare (Wienold & Christoffersen 2006):
//! every pixel brighter than the threshold is a source pixel; source pixels closer than
//! half the search angle to one another belong to one source (evalglare's `-r` is the
//! opening angle of its search cone); within any source, pixels above the peak limit
//! (evalglare's `-y`, 50,000 cd/m²) are taken out and grouped by the same rule into
//! sources of their own, so that the sun's disc is not averaged into the window around it.
//!
//! Evalglare grows sources pixel by pixel and merges neighbouring sources into the one
//! with the larger solid angle until nothing changes; the result is the set of connected
//! components of the "closer than half the search angle" relation, which is what is
//! computed here, directly: 8-neighbours are joined first, then the outline pixels of
//! different groups are compared through a grid of cells one search distance wide.

use crate::geometry::{dot, PixelGeometry};
use rayon::prelude::*;

/// One glare source.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct GlareSource {
    /// Number of pixels.
    pub pixels: usize,
    /// Solid angle, steradians.
    pub solid_angle: f64,
    /// Solid-angle-weighted mean luminance, cd/m².
    pub luminance: f64,
    /// Least and greatest pixel luminance, cd/m².
    pub min_luminance: f64,
    /// Greatest pixel luminance, cd/m².
    pub max_luminance: f64,
    /// Centroid weighted by luminance times solid angle (evalglare since 2.12), in pixel
    /// coordinates: x from the left, y from the top, pixel centres at `n + 0.5`.
    pub centroid: [f64; 2],
    /// Direction of the source for its position index: the centre of the pixel
    /// evalglare takes for the centroid (its coordinates truncated, rows counted from
    /// the bottom).
    pub direction: [f64; 3],
    /// Illuminance this source gives on a plane facing the view direction, lux.
    pub illuminance: f64,
    /// Whether it came from peak extraction.
    pub peak: bool,
}

/// How source pixels are found and grouped.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct DetectionOptions {
    /// Pixels brighter than this are source pixels, cd/m².
    pub threshold: f64,
    /// Opening angle of the search cone, radians (evalglare `-r`, default 0.2): pixels
    /// within half of it are neighbours.
    pub search_angle: f64,
    /// Peak extraction limit in cd/m² (evalglare `-Y`, default 50,000); `None` disables
    /// it (evalglare `-x`).
    pub peak_limit: Option<f64>,
}

/// Disjoint sets over pixel indices (union by size, path halving).
struct Groups {
    parent: Vec<u32>,
    size: Vec<u32>,
}

impl Groups {
    fn new(n: usize) -> Groups {
        Groups {
            parent: (0..n as u32).collect(),
            size: vec![1; n],
        }
    }

    fn find(&mut self, mut i: u32) -> u32 {
        while self.parent[i as usize] != i {
            let p = self.parent[i as usize];
            self.parent[i as usize] = self.parent[p as usize];
            i = self.parent[i as usize];
        }
        i
    }

    fn join(&mut self, a: u32, b: u32) {
        let (ra, rb) = (self.find(a), self.find(b));
        if ra == rb {
            return;
        }
        let (big, small) = if self.size[ra as usize] >= self.size[rb as usize] {
            (ra, rb)
        } else {
            (rb, ra)
        };
        self.parent[small as usize] = big;
        self.size[big as usize] += self.size[small as usize];
    }
}

/// Group the pixels where `member` holds into components: two pixels are linked when
/// the angle between their directions is at most `link_angle`. Returns a component
/// number per pixel (`u32::MAX` for non-members), numbered in scan order of each
/// component's first pixel.
pub(crate) fn components(geometry: &PixelGeometry, member: &[bool], link_angle: f64) -> Vec<u32> {
    let (w, h) = (geometry.width(), geometry.height());
    let cos_link = link_angle.cos();
    let linked = |a: usize, b: usize| dot(geometry.direction(a), geometry.direction(b)) >= cos_link;
    // Dense index over members only, so the disjoint sets stay small.
    let mut dense = vec![u32::MAX; w * h];
    let mut members = Vec::new();
    for (k, &m) in member.iter().enumerate() {
        if m {
            dense[k] = members.len() as u32;
            members.push(k);
        }
    }
    let mut groups = Groups::new(members.len());
    let mut outline = Vec::new();
    for &k in &members {
        let (x, y) = (k % w, k / w);
        let mut inner = true;
        for (dx, dy) in [
            (-1i64, -1i64),
            (0, -1),
            (1, -1),
            (-1, 0),
            (1, 0),
            (-1, 1),
            (0, 1),
            (1, 1),
        ] {
            let (nx, ny) = (x as i64 + dx, y as i64 + dy);
            if nx < 0 || ny < 0 || nx >= w as i64 || ny >= h as i64 {
                inner = false;
                continue;
            }
            let n = ny as usize * w + nx as usize;
            if !member[n] {
                inner = false;
            } else if n < k && linked(k, n) {
                groups.join(dense[k], dense[n]);
            }
        }
        if !inner {
            outline.push(k);
        }
    }
    // Outline pixels of different groups within the link angle. Cells are as wide as the
    // largest number of pixels the link angle can span.
    let reach = if geometry.min_pixel_angle.is_finite() && geometry.min_pixel_angle > 0.0 {
        // A quarter more than the smallest pixel spacing implies: the spacing along a
        // diagonal can be a little smaller than along either axis.
        ((1.25 * link_angle / geometry.min_pixel_angle).ceil() as usize).max(1)
    } else {
        1
    };
    if reach > 1 || !outline.is_empty() {
        let cells_x = w.div_ceil(reach);
        let cells_y = h.div_ceil(reach);
        let mut cell_start = vec![0usize; cells_x * cells_y + 1];
        let cell_of = |k: usize| (k / w / reach) * cells_x + (k % w) / reach;
        for &k in &outline {
            cell_start[cell_of(k) + 1] += 1;
        }
        for c in 0..cells_x * cells_y {
            cell_start[c + 1] += cell_start[c];
        }
        let mut fill = cell_start.clone();
        let mut in_cells = vec![0usize; outline.len()];
        for &k in &outline {
            let c = cell_of(k);
            in_cells[fill[c]] = k;
            fill[c] += 1;
        }
        // Candidate links, found in parallel against the 8-neighbour groups, then joined.
        let roots: Vec<u32> = {
            let mut r = vec![0u32; w * h];
            for &k in &outline {
                r[k] = groups.find(dense[k]);
            }
            r
        };
        let pairs: Vec<(u32, u32)> = outline
            .par_iter()
            .flat_map_iter(|&k| {
                let (cx, cy) = ((k % w) / reach, (k / w) / reach);
                let mut found = Vec::new();
                let mut seen_roots: Vec<u32> = Vec::new();
                for ny in cy.saturating_sub(1)..(cy + 2).min(cells_y) {
                    for nx in cx.saturating_sub(1)..(cx + 2).min(cells_x) {
                        let c = ny * cells_x + nx;
                        for &n in &in_cells[cell_start[c]..cell_start[c + 1]] {
                            if n <= k || roots[n] == roots[k] || seen_roots.contains(&roots[n]) {
                                continue;
                            }
                            if linked(k, n) {
                                seen_roots.push(roots[n]);
                                found.push((dense[k], dense[n]));
                            }
                        }
                    }
                }
                found
            })
            .collect();
        for (a, b) in pairs {
            groups.join(a, b);
        }
    }
    let mut label_of_root = vec![u32::MAX; members.len()];
    let mut labels = vec![u32::MAX; w * h];
    let mut next = 0u32;
    for (i, &k) in members.iter().enumerate() {
        let r = groups.find(i as u32) as usize;
        if label_of_root[r] == u32::MAX {
            label_of_root[r] = next;
            next += 1;
        }
        labels[k] = label_of_root[r];
    }
    labels
}

/// The pixel whose direction evalglare uses for a source: it keeps the centroid in
/// pixel indices with rows counted from the bottom and truncates them. A centroid a
/// rounding error short of a whole index (a source one pixel wide) counts as that index.
fn evalglare_pixel(centroid: [f64; 2], height: usize) -> (f64, f64) {
    const ROUNDING: f64 = 1e-9;
    let column = (centroid[0] - 0.5 + ROUNDING).floor();
    let from_bottom = (height as f64 - 0.5 - centroid[1] + ROUNDING).floor();
    (column, height as f64 - 1.0 - from_bottom)
}

/// Find the glare sources of a picture of luminances (cd/m², row-major, top row first).
/// Returns the sources and, per pixel, the index of its source (`u32::MAX` for none).
pub fn detect(
    geometry: &PixelGeometry,
    luminance: &[f64],
    opts: &DetectionOptions,
) -> (Vec<GlareSource>, Vec<u32>) {
    let n = geometry.width() * geometry.height();
    let link = opts.search_angle / 2.0;
    let member: Vec<bool> = (0..n)
        .into_par_iter()
        .map(|k| geometry.is_valid(k) && luminance[k] > opts.threshold)
        .collect();
    let mut labels = components(geometry, &member, link);
    let mut count = labels
        .iter()
        .filter(|&&l| l != u32::MAX)
        .map(|&l| l + 1)
        .max()
        .unwrap_or(0);
    let mut peak_labels = Vec::new();
    if let Some(limit) = opts.peak_limit {
        let brightest = (0..n)
            .filter(|&k| member[k])
            .map(|k| luminance[k])
            .fold(0.0f64, f64::max);
        if brightest > limit {
            // Peaks of different sources never join: components of the peak pixels, then
            // split wherever the original sources differ.
            let peak_member: Vec<bool> =
                (0..n).map(|k| member[k] && luminance[k] >= limit).collect();
            let peaks = components(geometry, &peak_member, link);
            let mut renumber = std::collections::HashMap::new();
            for k in 0..n {
                if peaks[k] == u32::MAX {
                    continue;
                }
                let key = (labels[k], peaks[k]);
                let label = *renumber.entry(key).or_insert_with(|| {
                    let l = count;
                    count += 1;
                    peak_labels.push(l);
                    l
                });
                labels[k] = label;
            }
        }
    }
    let mut sources: Vec<GlareSource> = (0..count)
        .map(|l| GlareSource {
            pixels: 0,
            solid_angle: 0.0,
            luminance: 0.0,
            min_luminance: f64::INFINITY,
            max_luminance: 0.0,
            centroid: [0.0; 2],
            direction: [0.0; 3],
            illuminance: 0.0,
            peak: peak_labels.contains(&l),
        })
        .collect();
    let w = geometry.width();
    for k in 0..n {
        let l = labels[k];
        if l == u32::MAX {
            continue;
        }
        let s = &mut sources[l as usize];
        let omega = geometry.solid_angle(k);
        let lum = luminance[k];
        s.pixels += 1;
        s.solid_angle += omega;
        s.luminance += lum * omega;
        s.min_luminance = s.min_luminance.min(lum);
        s.max_luminance = s.max_luminance.max(lum);
        s.centroid[0] += ((k % w) as f64 + 0.5) * omega * lum;
        s.centroid[1] += ((k / w) as f64 + 0.5) * omega * lum;
        s.illuminance += dot(geometry.direction(k), geometry.view_direction) * omega * lum;
    }
    // Drop groups that lost every pixel to peaks, keeping the labels consistent.
    let mut new_index = vec![u32::MAX; sources.len()];
    let mut kept = Vec::new();
    for (i, mut s) in sources.into_iter().enumerate() {
        if s.pixels == 0 {
            continue;
        }
        let weight = s.luminance;
        s.luminance /= s.solid_angle;
        s.centroid = [s.centroid[0] / weight, s.centroid[1] / weight];
        let (column, row) = evalglare_pixel(s.centroid, geometry.height());
        s.direction = geometry
            .direction_at(column + 0.5, row + 0.5)
            .unwrap_or(geometry.view_direction);
        new_index[i] = kept.len() as u32;
        kept.push(s);
    }
    for l in labels.iter_mut() {
        if *l != u32::MAX {
            *l = new_index[*l as usize];
        }
    }
    (kept, labels)
}

#[cfg(test)]
mod tests {
    use super::*;
    use candela_image::View;

    fn geometry(size: usize) -> PixelGeometry {
        let view = View::from_words("-vta -vd 0 1 0 -vu 0 0 1 -vh 180 -vv 180", None).unwrap();
        PixelGeometry::new(&view.projection().unwrap(), size, size)
    }

    /// A picture with discs of `lum` cd/m² of angular radius `r` around directions.
    fn picture(g: &PixelGeometry, discs: &[([f64; 3], f64, f64)], background: f64) -> Vec<f64> {
        (0..g.width() * g.height())
            .map(|k| {
                let d = g.direction(k);
                discs
                    .iter()
                    .find(|(c, r, _)| dot(*c, d) >= r.cos())
                    .map(|&(_, _, l)| l)
                    .unwrap_or(background)
            })
            .collect()
    }

    fn towards(az: f64, el: f64) -> [f64; 3] {
        let (a, e) = (az.to_radians(), el.to_radians());
        [a.sin() * e.cos(), a.cos() * e.cos(), e.sin()]
    }

    const OPTS: DetectionOptions = DetectionOptions {
        threshold: 2000.0,
        search_angle: 0.2,
        peak_limit: Some(50_000.0),
    };

    #[test]
    fn one_disc_is_one_source_with_its_solid_angle() {
        let g = geometry(400);
        let r = 5f64.to_radians();
        let lum = picture(&g, &[(towards(10.0, 5.0), r, 10_000.0)], 100.0);
        let (s, labels) = detect(&g, &lum, &OPTS);
        assert_eq!(s.len(), 1);
        let cap = 2.0 * std::f64::consts::PI * (1.0 - r.cos());
        assert!(
            (s[0].solid_angle / cap - 1.0).abs() < 0.03,
            "{} vs {cap}",
            s[0].solid_angle
        );
        assert!((s[0].luminance - 10_000.0).abs() < 1e-6);
        assert_eq!(labels.iter().filter(|&&l| l == 0).count(), s[0].pixels);
        assert!(dot(s[0].direction, towards(10.0, 5.0)) > 0.9995);
    }

    #[test]
    fn discs_closer_than_half_the_search_angle_merge() {
        let g = geometry(400);
        let r = 2f64.to_radians();
        // Gap between the rims: 8° − 4° = 4° = 0.07 rad < 0.1 rad: one source.
        let near = picture(
            &g,
            &[
                (towards(0.0, 0.0), r, 5000.0),
                (towards(8.0, 0.0), r, 5000.0),
            ],
            10.0,
        );
        assert_eq!(detect(&g, &near, &OPTS).0.len(), 1);
        // Gap 12° − 4° = 8° = 0.14 rad > 0.1 rad: two sources.
        let far = picture(
            &g,
            &[
                (towards(0.0, 0.0), r, 5000.0),
                (towards(12.0, 0.0), r, 5000.0),
            ],
            10.0,
        );
        assert_eq!(detect(&g, &far, &OPTS).0.len(), 2);
    }

    #[test]
    fn a_sun_inside_a_window_is_extracted() {
        let g = geometry(400);
        let lum = picture(
            &g,
            &[
                (towards(20.0, 10.0), 0.5f64.to_radians(), 1e8),
                (towards(20.0, 10.0), 15f64.to_radians(), 5000.0),
            ],
            50.0,
        );
        let (s, _) = detect(&g, &lum, &OPTS);
        assert_eq!(s.len(), 2, "{s:?}");
        let sun = s.iter().find(|s| s.peak).unwrap();
        assert!(sun.min_luminance >= 50_000.0);
        let window = s.iter().find(|s| !s.peak).unwrap();
        assert!(window.max_luminance < 50_000.0);
        let (s, _) = detect(
            &g,
            &lum,
            &DetectionOptions {
                peak_limit: None,
                ..OPTS
            },
        );
        assert_eq!(s.len(), 1);
    }
}
