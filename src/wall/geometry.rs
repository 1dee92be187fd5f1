//! Geometry primitives the walls are built and queried with, one query each: triangle / box
//! overlap, segment / box clipping, the closest point on a triangle and a segment entering a
//! triangle.

use glam::DVec3;

/// Exact triangle / closed axis-aligned box overlap by the separating-axis theorem
/// (Akenine-Moller 2001): the 3 box axes, the triangle normal and the 9 cross products of box
/// axes and triangle edges. Touching counts as overlapping.
pub fn triangle_box_overlap(tri: &[DVec3; 3], center: DVec3, half: DVec3) -> bool {
    let v = tri.map(|p| p - center);
    let separated = |axis: DVec3| {
        let p = v.map(|x| axis.dot(x));
        let r = half.dot(axis.abs());
        p[0].min(p[1]).min(p[2]) > r || p[0].max(p[1]).max(p[2]) < -r
    };
    if [DVec3::X, DVec3::Y, DVec3::Z].into_iter().any(separated) {
        return false;
    }
    let edges = [v[1] - v[0], v[2] - v[1], v[0] - v[2]];
    if separated(edges[0].cross(edges[1])) {
        return false;
    }
    !edges.iter().any(|&e| {
        [DVec3::X, DVec3::Y, DVec3::Z]
            .into_iter()
            .any(|b| separated(b.cross(e)))
    })
}

/// Whether the segment p-q meets the closed box [lo, hi].
pub fn segment_box_overlap(p: DVec3, q: DVec3, lo: DVec3, hi: DVec3) -> bool {
    clip_segment(p, q - p, lo, hi).is_some()
}

/// The parameter range [t0, t1] within [0, 1] where `origin + t direction` lies in the closed
/// box [lo, hi] (slab clipping); `None` if it misses the box.
pub fn clip_segment(origin: DVec3, direction: DVec3, lo: DVec3, hi: DVec3) -> Option<(f64, f64)> {
    let (mut t0, mut t1) = (0.0f64, 1.0f64);
    for i in 0..3 {
        if direction[i] == 0.0 {
            if origin[i] < lo[i] || origin[i] > hi[i] {
                return None;
            }
        } else {
            let a = (lo[i] - origin[i]) / direction[i];
            let b = (hi[i] - origin[i]) / direction[i];
            t0 = t0.max(a.min(b));
            t1 = t1.min(a.max(b));
            if t0 > t1 {
                return None;
            }
        }
    }
    Some((t0, t1))
}

pub fn point_segment_distance_squared(x: DVec3, p: DVec3, q: DVec3) -> f64 {
    let d = q - p;
    let t = ((x - p).dot(d) / d.length_squared()).clamp(0.0, 1.0);
    x.distance_squared(p + t * d)
}

/// Closest point of the triangle to `x` (Ericson, Real-Time Collision Detection, 5.1.5:
/// Voronoi regions of the vertices, edges and face).
pub fn closest_point_on_triangle(x: DVec3, tri: &[DVec3; 3]) -> DVec3 {
    let [a, b, c] = *tri;
    let (ab, ac, ap) = (b - a, c - a, x - a);
    let (d1, d2) = (ab.dot(ap), ac.dot(ap));
    if d1 <= 0.0 && d2 <= 0.0 {
        return a;
    }
    let bp = x - b;
    let (d3, d4) = (ab.dot(bp), ac.dot(bp));
    if d3 >= 0.0 && d4 <= d3 {
        return b;
    }
    let vc = d1 * d4 - d3 * d2;
    if vc <= 0.0 && d1 >= 0.0 && d3 <= 0.0 {
        return a + d1 / (d1 - d3) * ab;
    }
    let cp = x - c;
    let (d5, d6) = (ab.dot(cp), ac.dot(cp));
    if d6 >= 0.0 && d5 <= d6 {
        return c;
    }
    let vb = d5 * d2 - d1 * d6;
    if vb <= 0.0 && d2 >= 0.0 && d6 <= 0.0 {
        return a + d2 / (d2 - d6) * ac;
    }
    let va = d3 * d6 - d5 * d4;
    if va <= 0.0 && d4 - d3 >= 0.0 && d5 - d6 >= 0.0 {
        return b + (d4 - d3) / ((d4 - d3) + (d5 - d6)) * (c - b);
    }
    let denominator = 1.0 / (va + vb + vc);
    a + ab * (vb * denominator) + ac * (vc * denominator)
}

pub fn point_triangle_distance_squared(x: DVec3, tri: &[DVec3; 3]) -> f64 {
    x.distance_squared(closest_point_on_triangle(x, tri))
}

/// Parameter t in [0, 1] where `origin + t direction` enters the wall through the closed
/// triangle (see `DiscreteBoundary::first_crossing` for which side changes count).
pub fn segment_enters_triangle(
    origin: DVec3,
    direction: DVec3,
    tri: &[DVec3; 3],
    two_sided: bool,
) -> Option<f64> {
    let n = (tri[1] - tri[0]).cross(tri[2] - tri[0]);
    let da = (origin - tri[0]).dot(n);
    let db = (origin + direction - tri[0]).dot(n);
    let enters = if two_sided {
        (da > 0.0 && db <= 0.0) || (da < 0.0 && db >= 0.0)
    } else {
        da >= 0.0 && db < 0.0
    };
    if !enters {
        return None;
    }
    let t = da / (da - db);
    let x = origin + direction * t;
    // Inside the closed triangle: the point is on the inner side of all three edges, up to a
    // tolerance relative to the triangle's size (|n|^2 = (2 area)^2).
    let tolerance = -1e-9 * n.length_squared();
    let inside = (0..3).all(|k| {
        let (p, q) = (tri[k], tri[(k + 1) % 3]);
        (q - p).cross(x - p).dot(n) >= tolerance
    });
    inside.then_some(t)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn point_triangle_distance_matches_dense_sampling() {
        let tri = [
            DVec3::new(0.1, 0.2, 0.0),
            DVec3::new(1.3, -0.1, 0.4),
            DVec3::new(0.5, 0.9, -0.3),
        ];
        for x in [
            DVec3::new(0.5, 0.3, 1.0),
            DVec3::new(-1.0, 0.0, 0.0),
            DVec3::new(2.0, -1.0, 0.5),
            DVec3::new(0.7, 2.0, 0.0),
            DVec3::new(1.0, 0.5, -0.2),
        ] {
            let n = 400;
            let mut best = f64::INFINITY;
            for i in 0..=n {
                for j in 0..=n - i {
                    let (s, t) = (i as f64 / n as f64, j as f64 / n as f64);
                    let p = tri[0] + s * (tri[1] - tri[0]) + t * (tri[2] - tri[0]);
                    best = best.min(x.distance_squared(p));
                }
            }
            let exact = point_triangle_distance_squared(x, &tri);
            assert!(exact <= best + 1e-12 && best.sqrt() - exact.sqrt() < 5e-3);
        }
    }
}
