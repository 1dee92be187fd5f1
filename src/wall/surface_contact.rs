//! DFSPH's wall contact weight from the wall's surface near the particle (docs/method.md
//! (M18)): each plane's integral I_P = int w(|y - x|) dA over its faces within r, with
//! w(t) = (1 - t / r) / (pi r t), so that a plane at distance d gives (1 - d / r)^2, and the
//! planes combined as C = c0 sqrt(sum_PQ max(n_P . n_Q, 0) I_P I_Q). Unlike a function of the
//! distance to the nearest surface point, whose gradient turns by the edge's angle on a
//! concave edge's bisector, it is smooth off the surface; on a flat triangulation it is the
//! plane's, across a shallow crease nearly so.
//!
//! Each face is a fan of angles around the particle's foot point, every ray's integral in
//! closed form, and each edge's angle integral in closed form too. Lengths are in units of r
//! inside this file.

use glam::DVec3;

use super::solid_integral::DEGENERATE;

/// What a particle sees of the surface within r: the weight in units of c0 and its gradient
/// with respect to the particle's position (1/m).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct SurfaceContact {
    /// (1 - d / r)^2 for a plane at distance d.
    pub weight: f64,
    /// grad_p of `weight` (points away from the surface).
    pub gradient: DVec3,
}

/// One plane's integral of w over its triangles within reach, and the integral's gradient.
#[derive(Clone, Copy, Debug)]
struct PlaneContact {
    normal: DVec3,
    /// The particle's height above the plane (units of r).
    height: f64,
    integral: f64,
    gradient: DVec3,
}

/// Triangles count as one plane when their normals agree and the particle's heights above
/// them do to within this (units of r): a flat face's triangulation, to rounding.
const COPLANAR: f64 = 1e-9;

/// The contact weight of the faces `triangles` (either winding) seen from `p` with reach
/// `reach`: each plane's integral I_P of w over its triangles, the planes combined as
/// sqrt(sum_PQ max(n_P . n_Q, 0) I_P I_Q), so that coplanar and shallowly creased faces add
/// (a near-flat triangulation is nearly its plane) and perpendicular or opposite planes add in
/// quadrature (docs/method.md (M18)). Exact when `triangles` holds every face within `reach` of
/// `p` (farther faces add zero); faces count from both sides.
pub fn surface_contact(
    p: DVec3,
    reach: f64,
    triangles: impl Iterator<Item = [DVec3; 3]>,
) -> SurfaceContact {
    let planes = plane_contacts(p, reach, triangles);
    let (mut square, mut half_grad) = (0.0, DVec3::ZERO);
    for a in &planes {
        for b in &planes {
            let cos = a.normal.dot(b.normal).max(0.0);
            square += cos * a.integral * b.integral;
            half_grad += a.gradient * (cos * b.integral);
        }
    }
    let weight = square.sqrt();
    SurfaceContact {
        weight,
        gradient: if weight > 0.0 {
            half_grad / (weight * reach)
        } else {
            DVec3::ZERO
        },
    }
}

/// The planes of `triangles` within reach of `p`, each with its triangles' integral of w and
/// its gradient (units of r).
fn plane_contacts(
    p: DVec3,
    reach: f64,
    triangles: impl Iterator<Item = [DVec3; 3]>,
) -> Vec<PlaneContact> {
    let mut planes: Vec<PlaneContact> = Vec::new();
    for tri in triangles {
        let v = tri.map(|v| (v - p) / reach);
        let Some((normal, height, integral, gradient)) = face_contact(v) else {
            continue;
        };
        let same = planes.iter_mut().find(|q| {
            q.normal.dot(normal) > 1.0 - COPLANAR && (q.height - height).abs() < COPLANAR
        });
        match same {
            Some(q) => {
                q.integral += integral;
                q.gradient += gradient;
            }
            None => planes.push(PlaneContact {
                normal,
                height,
                integral,
                gradient,
            }),
        }
    }
    planes
}

/// One triangle's (normal, the particle's height above it, int_f w dA, its gradient), `v`
/// relative to the particle (units of r); `None` beyond reach.
fn face_contact(v: [DVec3; 3]) -> Option<(DVec3, f64, f64, DVec3)> {
    let normal = (v[1] - v[0]).cross(v[2] - v[0]).normalize_or_zero();
    // the particle's height above the face's plane
    let s = -normal.dot(v[0]);
    if s.abs() >= 1.0 || normal == DVec3::ZERO {
        return None;
    }
    let (mut weight, mut along_normal, mut in_plane) = (0.0, 0.0, DVec3::ZERO);
    for k in 0..3 {
        let edge = edge_contact(v[k], v[(k + 1) % 3], normal, s);
        weight += edge.weight;
        along_normal += edge.along_normal;
        in_plane += edge.in_plane;
    }
    let pi = std::f64::consts::PI;
    Some((
        normal,
        s,
        weight / pi,
        (normal * along_normal + in_plane) / pi,
    ))
}

/// An edge's terms of its face (times pi).
struct EdgeContact {
    weight: f64,
    along_normal: f64,
    in_plane: DVec3,
}

/// The ray from the foot point q at angle theta ends on the edge at distance t_e from the
/// particle (or at the disc t = 1, beyond which w vanishes); its integral is
/// g(t_e) - g(|s|), g(t) = t - t^2 / 2, since t dt = rho d rho along it. The edge's angle
/// integral uses tau, the coordinate along the edge from the foot of q, and l, q's signed
/// distance to the edge's line: d theta = l d tau / (l^2 + tau^2), t_e^2 = s^2 + l^2 + tau^2.
/// The gradient's normal part integrates w'(t) s / t the same way (g becomes 1 / t - 1); its
/// in-plane part is, by the divergence theorem in the face's plane, minus the edge's outward
/// normal times the integral of pi r w = 1 / t - 1 along the edge.
fn edge_contact(start: DVec3, end: DVec3, normal: DVec3, s: f64) -> EdgeContact {
    let none = EdgeContact {
        weight: 0.0,
        along_normal: 0.0,
        in_plane: DVec3::ZERO,
    };
    let Some(e) = (end - start).try_normalize() else {
        return none;
    };
    let inward = normal.cross(e);
    let l = -start.dot(inward);
    let (t0, t1) = (start.dot(e), end.dot(e));
    let (sa, l2) = (s.abs(), l * l);
    let a2 = s * s + l2;
    let g_s = sa - 0.5 * sa * sa;
    // where the edge lies inside the disc t < 1 of the plane (radius^2 1 - s^2 around q)
    let inside = (1.0 - s * s > l2)
        .then(|| {
            let tc = (1.0 - a2).sqrt();
            (t0.max(-tc), t1.min(tc))
        })
        .filter(|(c0, c1)| c0 < c1);
    let mut edge = none;
    if let Some((c0, c1)) = inside.filter(|_| a2 > DEGENERATE * DEGENERATE) {
        let a = a2.sqrt();
        let line = |t: f64| (t / a).asinh() - t; // int (1 / t_e - 1) d tau
        edge.in_plane = inward * (line(c1) - line(c0));
    }
    if l.abs() < DEGENERATE {
        // seen edge-on from the foot point: the edge subtends no angle
        return edge;
    }
    let angle = |x: f64, y: f64| ((y - x) * l).atan2(l2 + x * y); // atan(y / l) - atan(x / l)
    let full = angle(t0, t1);
    let (clipped, ray_end, solid_angle) = match inside {
        Some((c0, c1)) => {
            let a = a2.sqrt();
            let solid = |t: f64| (sa * t / (l * (a2 + t * t).sqrt())).atan();
            let clipped = angle(c0, c1);
            // int t_e d theta and int t_e^2 d theta over the clipped part
            let first = l * ((c1 / a).asinh() - (c0 / a).asinh()) + sa * (solid(c1) - solid(c0));
            let second = s * s * clipped + l * (c1 - c0);
            (clipped, first - 0.5 * second, solid(c1) - solid(c0))
        }
        None => (0.0, 0.0, 0.0),
    };
    let outside = full - clipped;
    edge.weight = ray_end - g_s * clipped + (0.5 - g_s) * outside;
    let sign = if sa < DEGENERATE { 0.0 } else { s.signum() };
    edge.along_normal = sign * (solid_angle - clipped - outside) + s * outside;
    edge
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::wall::solid_integral::tests::{floor, triangles};
    use crate::wall::TriMesh;

    #[test]
    fn a_plane_gives_the_distance_law() {
        let r = 0.01;
        for d in [0.001, 0.1, 0.3, 0.6, 0.83, 0.99, 1.2] {
            for p in [
                DVec3::new(0.0013, -0.0021, d * r),
                DVec3::new(0.0, 0.0, d * r),
                DVec3::new(0.3, 0.2, -d * r),
            ] {
                let got = surface_contact(p, r, floor(1.0).into_iter());
                let u = (1.0 - d).max(0.0);
                assert!(
                    (got.weight - u * u).abs() < 1e-9,
                    "{p}: {got:?} vs {}",
                    u * u
                );
                let slope = -2.0 * u / r * p.z.signum();
                assert!(
                    (got.gradient.z - slope).abs() < 1e-7 / r,
                    "{p}: {got:?} vs {slope}"
                );
                assert!(got.gradient.truncate().length() < 1e-7 / r, "{p}: {got:?}");
            }
        }
    }

    /// Midpoint-rule quadrature of w over the triangles, on a fine subdivision: independent of
    /// the fan.
    fn brute_force(p: DVec3, r: f64, tris: &[[DVec3; 3]]) -> f64 {
        let n = 400;
        let mut sum = 0.0;
        for tri in tris {
            let (e1, e2) = (tri[1] - tri[0], tri[2] - tri[0]);
            let area = 0.5 * e1.cross(e2).length() / (n * n) as f64;
            for i in 0..n {
                for j in 0..n - i {
                    // the upward and (but on the diagonal) the downward small triangle
                    let mut cells = vec![(i as f64 + 1.0 / 3.0, j as f64 + 1.0 / 3.0)];
                    if i + j + 1 < n {
                        cells.push((i as f64 + 2.0 / 3.0, j as f64 + 2.0 / 3.0));
                    }
                    for (a, b) in cells {
                        let y = tri[0] + e1 * (a / n as f64) + e2 * (b / n as f64);
                        let t = (y - p).length() / r;
                        if t < 1.0 {
                            sum += (1.0 - t) / (std::f64::consts::PI * t) * area / (r * r);
                        }
                    }
                }
            }
        }
        sum
    }

    /// Near a room's corner at the origin (concave) and a cube's (convex): quadrature for the
    /// weight, central differences for the gradient.
    #[test]
    fn edges_and_corners_match_quadrature_and_differences() {
        let r = 0.1;
        let mut room = TriMesh::from_box(DVec3::ZERO, DVec3::splat(0.3));
        room.invert();
        let cube = TriMesh::from_box(-DVec3::splat(0.3), DVec3::ZERO);
        let near = [
            [0.02, 0.003, 0.02],
            [0.05, 0.011, 0.01],
            [0.07, 0.031, 0.06],
            [0.013, 0.027, 0.041],
        ];
        // the room's points inside it, the cube's outside beyond its x = 0 and z = 0 faces;
        // each at the corner and, shifted along y, at the edge alone
        for (mesh, flip) in [(&room, 1.0), (&cube, -1.0)] {
            let tris = triangles(mesh);
            // the triangles by plane (normal and offset), for the quadrature
            let mut faces: Vec<Vec<[DVec3; 3]>> = Vec::new();
            for (t, tri) in tris.iter().enumerate() {
                let n = mesh.triangle_normal(t as u32);
                let same = faces.iter_mut().find(|f| {
                    let m = (f[0][1] - f[0][0]).cross(f[0][2] - f[0][0]).normalize();
                    m.dot(n) > 0.999 && (tri[0] - f[0][0]).dot(n).abs() < 1e-12
                });
                match same {
                    Some(f) => f.push(*tri),
                    None => faces.push(vec![*tri]),
                }
            }
            assert_eq!(faces.len(), 6);
            for q in near {
                for shift in [0.0, 0.15] {
                    let p = DVec3::new(q[0], flip * (q[1] + shift), q[2]);
                    let got = surface_contact(p, r, tris.iter().copied());
                    // the box's six planes meet at right angles or face each other: they
                    // combine in quadrature
                    let want = faces
                        .iter()
                        .map(|f| brute_force(p, r, f).powi(2))
                        .sum::<f64>()
                        .sqrt();
                    assert!(
                        (got.weight - want).abs() < 2e-3 * want.max(0.1),
                        "{p}: {} vs {want}",
                        got.weight
                    );
                    let e = 1e-7;
                    let diff = DVec3::from_array([DVec3::X, DVec3::Y, DVec3::Z].map(|axis| {
                        let at = |x: DVec3| surface_contact(x, r, tris.iter().copied()).weight;
                        (at(p + axis * e) - at(p - axis * e)) / (2.0 * e)
                    }));
                    assert!(
                        (got.gradient - diff).length() < 1e-5 * diff.length().max(1.0 / r),
                        "{p}: {} vs {diff}",
                        got.gradient
                    );
                }
            }
        }
    }

    /// Across a shallow crease (two planes 1 deg apart) the weight is nearly the plane's: the
    /// faces' integrals add (in quadrature they would dip to 0.71 of it over the crease).
    #[test]
    fn a_shallow_crease_is_nearly_its_plane() {
        let r = 0.01;
        let tilt = 1f64.to_radians();
        // z = 0 for x < 0, rising at 1 deg for x > 0 (a concave crease along y)
        let up = |x: f64| DVec3::new(x * tilt.cos(), 0.0, x * tilt.sin());
        let y = DVec3::Y;
        let (a, b) = (up(0.0), up(1.0));
        let (c, d) = (DVec3::new(-1.0, 0.0, 0.0), DVec3::ZERO);
        let tris = [
            [c - y, d - y, d + y],
            [c - y, d + y, c + y],
            [a - y, b - y, b + y],
            [a - y, b + y, a + y],
        ];
        for x in [-0.004, -0.001, 0.0, 0.001, 0.004] {
            let got = surface_contact(DVec3::new(x, 0.0013, 0.5 * r), r, tris.into_iter());
            assert!((got.weight - 0.25).abs() < 0.01, "{x}: {got:?}");
        }
    }

    /// On a concave edge's bisector the gradient is continuous: the two sides' gradients
    /// mirror each other and meet (the nearest point's would turn by 90 deg there).
    #[test]
    fn the_gradient_is_smooth_across_a_concave_edges_bisector() {
        let r = 0.1;
        let mut room = TriMesh::from_box(DVec3::ZERO, DVec3::ONE);
        room.invert();
        let tris = triangles(&room);
        let at = |x: f64, z: f64| surface_contact(DVec3::new(x, 0.5, z), r, tris.iter().copied());
        let (below, above) = (at(0.0401, 0.04), at(0.04, 0.0401));
        assert!((below.gradient - above.gradient).length() < 1e-2 * below.gradient.length());
        assert!((below.gradient.x - below.gradient.z).abs() < 1e-2 * below.gradient.length());
    }
}
