//! The poly6 kernel integrated over a wall's true solid, exactly, from the faces near the
//! particle (docs/method.md (M15)-(M16)): the wall density at edges, vertices, wedges and thin
//! plates, where one plane's half-space is not the solid.
//!
//! The divergence theorem turns the volume integral into one over the faces within h, and each
//! face's into one along its edges in closed form, so no quadrature and no table is involved.
//! Lengths are in units of h inside this file.

use glam::DVec3;

use super::cubic_spline_faces;
use crate::sph::kernels::DensityKernel;

/// poly6's normalisation at h = 1: W(u) = K (1 - u^2)^3.
const K: f64 = 315.0 / (64.0 * std::f64::consts::PI);
/// The radial moment P(0) = int_0^1 u^2 W(u) du = 1 / (4 pi) (W integrates to 1).
pub(super) const P0: f64 = 1.0 / (4.0 * std::f64::consts::PI);

/// (M15) the density face term G(t) = -P0 / t + A(t^2), A's coefficients in t^2 (h = 1).
const A: [f64; 5] = [
    P0 + K * (1.0 / 6.0 - 3.0 / 20.0 + 1.0 / 14.0 - 1.0 / 72.0),
    -K / 6.0,
    3.0 * K / 20.0,
    -K / 14.0,
    K / 72.0,
];
/// (M16) the gradient face term H(t) = B(t^2) = -K (1 - t^2)^4 / 8 (h = 1).
const B: [f64; 5] = [-K / 8.0, K / 2.0, -3.0 * K / 4.0, K / 2.0, -K / 8.0];

/// Below this |l| or |s| (units of h) an edge or face adds nothing: the terms it would add
/// cancel in the limit (an edge seen edge-on from the particle's foot, a face in its plane).
pub(super) const DEGENERATE: f64 = 1e-12;

/// A face sum below -INSIDE means the particle is inside the solid; between it and 0 is
/// rounding of a sum that is 0 (no face within h), or a particle deeper than the guard lets one
/// get, where either answer has no gradient.
const INSIDE: f64 = 1e-9;

/// What a particle sees of a solid: the fraction of the kernel inside it and that fraction's
/// gradient with respect to the particle's position (1/m).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct SolidIntegral {
    /// int_V W(x - p) dx, in [0, 1].
    pub fraction: f64,
    /// grad_p of `fraction` = -sum_faces n int_face W dA (points into the solid).
    pub gradient: DVec3,
}

/// The integral of the density kernel `kernel` over the solid bounded by `triangles` near
/// `p` (the poly6 faces below, the cubic spline's in [`cubic_spline_faces`]): each triangle's
/// corners counter-clockwise seen from outside the solid (its normal points away from it).
/// Exact when `triangles` holds every face within `h` of `p` of a closed surface (faces
/// farther off add zero, so extra ones are harmless). `p` inside the solid is detected by the
/// sign of the face sum, which is the fraction minus 1 there ([`INSIDE`]).
pub fn solid_integral(
    p: DVec3,
    h: f64,
    kernel: DensityKernel,
    triangles: impl Iterator<Item = [DVec3; 3]>,
) -> SolidIntegral {
    let (mut sum, mut flux) = (0.0, DVec3::ZERO);
    for tri in triangles {
        let face = face_terms(tri.map(|v| (v - p) / h), kernel);
        sum += face.density;
        flux += face.normal * face.kernel_area;
    }
    SolidIntegral {
        fraction: if sum < -INSIDE {
            sum + 1.0
        } else {
            sum.max(0.0)
        },
        gradient: -flux / h,
    }
}

/// One face's share: `density` = s int_face P(r) / r^3 dA (M15) and `kernel_area` =
/// int_face W dA (M16), with `normal` the face's unit normal.
pub(super) struct FaceTerms {
    pub density: f64,
    pub kernel_area: f64,
    pub normal: DVec3,
}

/// The terms of triangle `v` (relative to the particle, units of h).
fn face_terms(v: [DVec3; 3], kernel: DensityKernel) -> FaceTerms {
    let normal = (v[1] - v[0]).cross(v[2] - v[0]).normalize_or_zero();
    // the particle's height above the face's plane (positive on the side the normal points to)
    let s = -normal.dot(v[0]);
    let mut terms = FaceTerms {
        density: 0.0,
        kernel_area: 0.0,
        normal,
    };
    if s.abs() >= 1.0 || normal == DVec3::ZERO {
        return terms;
    }
    if kernel == DensityKernel::CubicSpline {
        return cubic_spline_faces::face_terms(v, normal, s);
    }
    let s2 = s * s;
    let (a, b) = (shifted(&A, s2), shifted(&B, s2));
    let radius2 = 1.0 - s2; // the kernel's disc in the face's plane around the foot point
    for k in 0..3 {
        let edge = edge_terms(v[k], v[(k + 1) % 3], normal, s, radius2, &a, &b);
        terms.density += edge.0;
        terms.kernel_area += edge.1;
    }
    if s.abs() < DEGENERATE {
        terms.density = 0.0;
    }
    terms
}

/// An edge's (density, kernel area) terms: the face integral written as a fan of angles around
/// the foot point q, each ray's inner integral in closed form, and the angle integral
/// evaluated along the edge with tau the coordinate from the foot of q on the edge's line and
/// l the signed distance of q to that line (positive when q is on the face's side).
fn edge_terms(
    start: DVec3,
    end: DVec3,
    normal: DVec3,
    s: f64,
    radius2: f64,
    a: &[f64; 5],
    b: &[f64; 5],
) -> (f64, f64) {
    let Some(e) = (end - start).try_normalize() else {
        return (0.0, 0.0);
    };
    let l = -start.dot(normal.cross(e));
    if l.abs() < DEGENERATE {
        return (0.0, 0.0);
    }
    let (t0, t1) = (start.dot(e), end.dot(e));
    let l2 = l * l;
    let angle = |x: f64, y: f64| ((y - x) * l).atan2(l2 + x * y); // atan(y / l) - atan(x / l)
    let full = angle(t0, t1);
    // where the edge lies inside the kernel's disc, the ray ends on the edge; elsewhere at
    // the disc, where G and H vanish
    let inside = (radius2 > l2)
        .then(|| {
            let tc = (radius2 - l2).sqrt();
            (t0.max(-tc), t1.min(tc))
        })
        .filter(|(c0, c1)| c0 < c1);
    let (clipped, poly_a, poly_b, singular) = match inside {
        Some((c0, c1)) => {
            let j = |t: f64| powers_integral(l2, t);
            let (j0, j1) = (j(c0), j(c1));
            let poly =
                |c: &[f64; 5]| l * (1..5).map(|k| c[k] * (j1[k - 1] - j0[k - 1])).sum::<f64>();
            let sa = s.abs();
            let lt = |t: f64| l * (s * s + l2 + t * t).sqrt();
            let singular = (sa * c1 / lt(c1)).atan() - (sa * c0 / lt(c0)).atan();
            (angle(c0, c1), poly(a), poly(b), singular)
        }
        None => (0.0, 0.0, 0.0, 0.0),
    };
    let outside = full - clipped;
    let density = s * (poly_a - a[0] * outside) + P0 * s.signum() * (full - singular);
    let kernel_area = poly_b - b[0] * outside;
    (density, kernel_area)
}

/// The coefficients of c(s2 + z) as a polynomial in z (c's in x = t^2; degree 4).
fn shifted(c: &[f64; 5], s2: f64) -> [f64; 5] {
    const BINOMIAL: [[f64; 5]; 5] = [
        [1.0, 0.0, 0.0, 0.0, 0.0],
        [1.0, 1.0, 0.0, 0.0, 0.0],
        [1.0, 2.0, 1.0, 0.0, 0.0],
        [1.0, 3.0, 3.0, 1.0, 0.0],
        [1.0, 4.0, 6.0, 4.0, 1.0],
    ];
    let mut out = [0.0; 5];
    for (j, &cj) in c.iter().enumerate() {
        let mut power = 1.0; // s2^(j - k), k from j down
        for k in (0..=j).rev() {
            out[k] += cj * BINOMIAL[j][k] * power;
            power *= s2;
        }
    }
    out
}

/// J_m(t) = int_0^t (l2 + u^2)^m du for m = 0..3.
fn powers_integral(l2: f64, t: f64) -> [f64; 4] {
    let t2 = t * t;
    [
        t,
        t * (l2 + t2 / 3.0),
        t * (l2 * l2 + t2 * (2.0 / 3.0 * l2 + t2 / 5.0)),
        t * (l2 * l2 * l2 + t2 * (l2 * l2 + t2 * (0.6 * l2 + t2 / 7.0))),
    ]
}

#[cfg(test)]
pub(crate) mod tests {
    use super::*;
    use crate::sph::kernels::Kernels;
    use crate::wall::{cubic_spline_faces, weights, TriMesh};

    const KERNELS: [DensityKernel; 2] = [DensityKernel::Poly6, DensityKernel::CubicSpline];

    /// The half-space weight of `kernel` at `alpha` and its slope in alpha.
    fn half_space(kernel: DensityKernel, alpha: f64) -> (f64, f64) {
        match kernel {
            DensityKernel::Poly6 => (
                weights::density(alpha as f32, 1.0) as f64,
                weights::density_slope(alpha as f32, 1.0) as f64,
            ),
            DensityKernel::CubicSpline => cubic_spline_faces::half_space(alpha),
        }
    }

    /// A big square (two triangles) at z = 0 with the solid below.
    pub(crate) fn floor(size: f64) -> Vec<[DVec3; 3]> {
        let c = |x: f64, y: f64| DVec3::new(x * size, y * size, 0.0);
        vec![
            [c(-1.0, -1.0), c(1.0, -1.0), c(1.0, 1.0)],
            [c(-1.0, -1.0), c(1.0, 1.0), c(-1.0, 1.0)],
        ]
    }

    #[test]
    fn a_face_gives_the_half_space_weights() {
        let h = 0.08;
        for kernel in KERNELS {
            for alpha in [0.01, 0.1, 0.3, 0.5, 0.8, 0.99, 1.2] {
                // off the diagonal and off centre, so that edges seen edge-on are not involved
                let p = DVec3::new(0.013, -0.021, alpha * h);
                let got = solid_integral(p, h, kernel, floor(1.0).into_iter());
                let (want, slope) = half_space(kernel, alpha.min(1.0));
                assert!(
                    (got.fraction - want).abs() < 1e-6,
                    "{kernel:?}, alpha {alpha}: {got:?} vs {want}"
                );
                let slope = slope / h;
                assert!(
                    (got.gradient.z - slope).abs() < 1e-5 * (1.0 / h),
                    "{kernel:?}: {got:?} vs {slope}"
                );
                assert!(got.gradient.truncate().length() < 1e-9 / h);
            }
        }
    }

    #[test]
    fn the_particle_above_the_diagonal_or_a_vertex_sees_the_same_face() {
        let h = 0.08;
        for kernel in KERNELS {
            for p in [
                DVec3::new(0.0, 0.0, 0.3 * h),
                DVec3::new(0.02, 0.02, 0.3 * h),
            ] {
                let got = solid_integral(p, h, kernel, floor(1.0).into_iter());
                let want = half_space(kernel, 0.3).0;
                assert!((got.fraction - want).abs() < 1e-6, "{p}: {got:?} vs {want}");
            }
        }
    }

    /// Midpoint-rule quadrature of W over a solid, on a grid anchored at the origin so that
    /// the coordinate planes (the test's faces) lie on cell boundaries: independent of the
    /// face formulas.
    fn brute_force(p: DVec3, h: f64, kernel: DensityKernel, inside: impl Fn(DVec3) -> bool) -> f64 {
        let dx = h / 80.0;
        let kernels = Kernels::new(h as f32);
        let lo = ((p - DVec3::splat(h)) / dx).floor().as_ivec3();
        let hi = ((p + DVec3::splat(h)) / dx).ceil().as_ivec3();
        let mut sum = 0.0;
        for i in lo.x..hi.x {
            for j in lo.y..hi.y {
                for k in lo.z..hi.z {
                    let x = (DVec3::new(i as f64, j as f64, k as f64) + 0.5) * dx;
                    if inside(x) {
                        sum += kernels.density_w_r2(kernel, (x - p).length_squared() as f32) as f64;
                    }
                }
            }
        }
        sum * dx * dx * dx
    }

    pub(crate) fn triangles(mesh: &TriMesh) -> Vec<[DVec3; 3]> {
        (0..mesh.triangles.len() as u32)
            .map(|t| mesh.corners(t))
            .collect()
    }

    /// The fraction against quadrature and its gradient against central differences at
    /// points near a feature at the origin.
    fn check_feature(tris: &[[DVec3; 3]], inside: impl Fn(DVec3) -> bool, points: &[DVec3]) {
        let h = 0.08;
        for kernel in KERNELS {
            for &p in points {
                let got = solid_integral(p, h, kernel, tris.iter().copied());
                let want = brute_force(p, h, kernel, &inside);
                assert!(
                    (got.fraction - want).abs() < 5e-4,
                    "{kernel:?} {p}: {} vs {want}",
                    got.fraction
                );
                let e = 1e-6;
                let diff = DVec3::from_array([DVec3::X, DVec3::Y, DVec3::Z].map(|axis| {
                    let at = |q: DVec3| solid_integral(q, h, kernel, tris.iter().copied());
                    (at(p + axis * e).fraction - at(p - axis * e).fraction) / (2.0 * e)
                }));
                assert!(
                    (got.gradient - diff).length() < 1e-5 * diff.length().max(1.0 / h),
                    "{kernel:?} {p}: {} vs {diff}",
                    got.gradient
                );
            }
        }
    }

    /// Points within h of the origin, off the coordinate planes and diagonals.
    const NEAR: [[f64; 3]; 4] = [
        [0.02, 0.003, 0.02],
        [0.05, 0.011, 0.01],
        [0.07, 0.031, 0.06],
        [0.013, 0.027, 0.041],
    ];

    #[test]
    fn a_concave_edge_and_room_corner_match_quadrature() {
        let mut room = TriMesh::from_box(DVec3::ZERO, DVec3::ONE);
        room.invert();
        let points = NEAR.map(DVec3::from_array);
        check_feature(&triangles(&room), |x| x.min_element() < 0.0, &points);
        // away from the y = 0 wall: the floor-wall edge alone
        let edge = points.map(|p| p + DVec3::Y * 0.5);
        check_feature(&triangles(&room), |x| x.x < 0.0 || x.z < 0.0, &edge);
    }

    #[test]
    fn a_convex_edge_and_cube_corner_match_quadrature() {
        let cube = TriMesh::from_box(-DVec3::ONE, DVec3::ZERO);
        let mirror = |p: [f64; 3]| DVec3::new(p[0], -p[1], p[2]);
        let points = NEAR.map(DVec3::from_array);
        check_feature(&triangles(&cube), |x| x.max_element() < 0.0, &points);
        let edge = NEAR.map(|p| mirror(p) - DVec3::Y * 0.5);
        check_feature(
            &triangles(&cube),
            |x| x.x < 0.0 && x.z < 0.0 && x.y < 0.0,
            &edge,
        );
    }
}
