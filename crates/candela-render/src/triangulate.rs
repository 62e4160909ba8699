//! Polygon triangulation for MGF faces: a fan for convex polygons, ear clipping in the
//! polygon's dominant projection plane otherwise (faces with holes arrive from the
//! parser as one contour with seams, which ear clipping handles).

/// Newell normal of a polygon (unnormalised; its length is twice the area).
fn newell(p: &[[f64; 3]]) -> [f64; 3] {
    let mut n = [0.0; 3];
    for i in 0..p.len() {
        let a = p[i];
        let b = p[(i + 1) % p.len()];
        n[0] += (a[1] - b[1]) * (a[2] + b[2]);
        n[1] += (a[2] - b[2]) * (a[0] + b[0]);
        n[2] += (a[0] - b[0]) * (a[1] + b[1]);
    }
    n
}

fn cross2(o: [f64; 2], a: [f64; 2], b: [f64; 2]) -> f64 {
    (a[0] - o[0]) * (b[1] - o[1]) - (a[1] - o[1]) * (b[0] - o[0])
}

/// Triangles (vertex index triples, same winding as the polygon) covering a planar
/// polygon; empty for degenerate input (fewer than 3 points, zero area).
pub fn triangulate(p: &[[f64; 3]]) -> Vec<[usize; 3]> {
    let n = p.len();
    if n < 3 {
        return Vec::new();
    }
    let nn = newell(p);
    let len = (nn[0] * nn[0] + nn[1] * nn[1] + nn[2] * nn[2]).sqrt();
    if len.is_nan() || len <= 0.0 || !len.is_finite() {
        return Vec::new();
    }
    if n == 3 {
        return vec![[0, 1, 2]];
    }
    // Project onto the plane of the two axes other than the normal's largest.
    let k = (0..3)
        .max_by(|&a, &b| nn[a].abs().total_cmp(&nn[b].abs()))
        .unwrap_or(2);
    let (u, v) = ((k + 1) % 3, (k + 2) % 3);
    let sign = if nn[k] >= 0.0 { 1.0 } else { -1.0 };
    let q: Vec<[f64; 2]> = p.iter().map(|a| [a[u], a[v] * sign]).collect();
    // Convex (all turns the same way): a fan.
    let convex = (0..n).all(|i| cross2(q[i], q[(i + 1) % n], q[(i + 2) % n]) >= -1e-12 * len);
    if convex {
        return (1..n - 1).map(|i| [0, i, i + 1]).collect();
    }
    let mut idx: Vec<usize> = (0..n).collect();
    let mut out = Vec::with_capacity(n - 2);
    let mut guard = 0;
    while idx.len() > 3 && guard < 4 * n * n {
        guard += 1;
        let m = idx.len();
        let mut clipped = false;
        for i in 0..m {
            let (a, b, c) = (idx[(i + m - 1) % m], idx[i], idx[(i + 1) % m]);
            if cross2(q[a], q[b], q[c]) <= 0.0 {
                continue;
            }
            let inside = idx.iter().any(|&j| {
                j != a
                    && j != b
                    && j != c
                    && q[j] != q[a]
                    && q[j] != q[b]
                    && q[j] != q[c]
                    && cross2(q[a], q[b], q[j]) >= 0.0
                    && cross2(q[b], q[c], q[j]) >= 0.0
                    && cross2(q[c], q[a], q[j]) >= 0.0
            });
            if inside {
                continue;
            }
            out.push([a, b, c]);
            idx.remove(i);
            clipped = true;
            break;
        }
        if !clipped {
            // Numerically stuck (self-touching contour): drop a collinear or reflex
            // vertex and go on, as any robust clipper must.
            let m = idx.len();
            let worst = (0..m)
                .min_by(|&i, &j| {
                    let ci = cross2(q[idx[(i + m - 1) % m]], q[idx[i]], q[idx[(i + 1) % m]]).abs();
                    let cj = cross2(q[idx[(j + m - 1) % m]], q[idx[j]], q[idx[(j + 1) % m]]).abs();
                    ci.total_cmp(&cj)
                })
                .unwrap_or(0);
            idx.remove(worst);
        }
    }
    if idx.len() == 3 && cross2(q[idx[0]], q[idx[1]], q[idx[2]]) > 0.0 {
        out.push([idx[0], idx[1], idx[2]]);
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    fn area(p: &[[f64; 3]], tris: &[[usize; 3]]) -> f64 {
        tris.iter()
            .map(|t| {
                let n = newell(&[p[t[0]], p[t[1]], p[t[2]]]);
                0.5 * (n[0] * n[0] + n[1] * n[1] + n[2] * n[2]).sqrt()
            })
            .sum()
    }

    #[test]
    fn concave_l_shape_keeps_its_area() {
        let p = [
            [0.0, 0.0, 0.0],
            [2.0, 0.0, 0.0],
            [2.0, 1.0, 0.0],
            [1.0, 1.0, 0.0],
            [1.0, 2.0, 0.0],
            [0.0, 2.0, 0.0],
        ];
        let t = triangulate(&p);
        assert_eq!(t.len(), 4);
        assert!((area(&p, &t) - 3.0).abs() < 1e-12);
    }

    #[test]
    fn square_with_a_hole_joined_by_a_seam() {
        // Outer 4x4 square, inner 2x2 hole traversed the other way, joined by a seam.
        let p = [
            [0.0, 0.0, 0.0],
            [4.0, 0.0, 0.0],
            [4.0, 4.0, 0.0],
            [0.0, 4.0, 0.0],
            [0.0, 0.0, 0.0],
            [1.0, 1.0, 0.0],
            [1.0, 3.0, 0.0],
            [3.0, 3.0, 0.0],
            [3.0, 1.0, 0.0],
            [1.0, 1.0, 0.0],
        ];
        let t = triangulate(&p);
        assert!((area(&p, &t) - 12.0).abs() < 1e-9, "area {}", area(&p, &t));
    }

    #[test]
    fn degenerate_faces_give_nothing() {
        assert!(triangulate(&[[0.0; 3], [1.0, 0.0, 0.0]]).is_empty());
        assert!(triangulate(&[[0.0; 3], [1.0, 0.0, 0.0], [2.0, 0.0, 0.0]]).is_empty());
    }
}
