//! The cubic spline's share of the exact wall integral (docs/method.md (M19)), the kernel
//! DFSPH's densities use: its radial antiderivatives and their integrals along a face's edge,
//! in closed form, and its half-space weights. Lengths in units of h (the support).
//!
//! W(q) = K (1 - 6 q^2 + 6 q^3) for q <= 1/2 and 2 K (1 - q)^3 up to 1, K = 8 / pi. Unlike
//! poly6 it has odd powers of r, so the edge integrals gain arcsinh and square-root terms, and
//! its two pieces split each ray at r = 1/2.

use std::f64::consts::PI;

use super::solid_integral::{FaceTerms, DEGENERATE, P0};

const K: f64 = 8.0 / PI;

/// A radial function on one piece of the kernel: c[0] / t + c[1] + c[2] t^2 + c[3] t^3 +
/// c[4] t^4 + c[5] t^5.
type Radial = [f64; 6];

/// P(r) = int_0^r u^2 W(u) du on the inner piece.
const fn p_inner(r: f64) -> f64 {
    let r3 = r * r * r;
    K * r3 * (1.0 / 3.0 - 6.0 * r * r / 5.0 + r3)
}
/// U(u) = int u^2 (1 - u)^3 du: P on the outer piece is C0 + 2 K U(r).
const fn u_outer(u: f64) -> f64 {
    u * u * u * (1.0 / 3.0 - u * (3.0 / 4.0 - u * (3.0 / 5.0 - u / 6.0)))
}
const C0: f64 = p_inner(0.5) - 2.0 * K * u_outer(0.5);

const fn eval(c: &Radial, t: f64) -> f64 {
    let pole = if c[0] == 0.0 { 0.0 } else { c[0] / t }; // the inner pieces have none
    pole + c[1] + t * t * (c[2] + t * (c[3] + t * (c[4] + t * c[5])))
}

/// (M19) the density face term A(t) = Gamma(t) - P0 / t, Gamma(t) = -int_t^1 (P - P0) / u^2,
/// outer piece: -C0 / t + (C0 - P0 - Q(1)) + Q(t), Q(u) = 2 K (u^2/6 - u^3/4 + 3 u^4/20 - u^5/30).
const A_OUTER: Radial = {
    let q1 = 2.0 * K * (1.0 / 6.0 - 1.0 / 4.0 + 3.0 / 20.0 - 1.0 / 30.0);
    [
        -C0,
        C0 - P0 - q1,
        2.0 * K / 6.0,
        -2.0 * K / 4.0,
        2.0 * K * 3.0 / 20.0,
        -2.0 * K / 30.0,
    ]
};
/// Inner piece: A_out(1/2) - S(1/2) + S(t), S(u) = K (u^2/6 - 3 u^4/10 + u^5/5).
const A_INNER: Radial = {
    let s_half = K * (0.25 / 6.0 - 3.0 * 0.0625 / 10.0 + 0.03125 / 5.0);
    [
        0.0,
        eval(&A_OUTER, 0.5) - s_half,
        K / 6.0,
        0.0,
        -3.0 * K / 10.0,
        K / 5.0,
    ]
};
/// (M19) the gradient face term R(t) = -int_t^1 u W(u) du, outer piece Psi(t) - Psi(1) with
/// Psi(u) = 2 K (u^2/2 - u^3 + 3 u^4/4 - u^5/5).
const R_OUTER: Radial = {
    let psi1 = 2.0 * K * (0.5 - 1.0 + 0.75 - 0.2);
    [0.0, -psi1, K, -2.0 * K, 1.5 * K, -0.4 * K]
};
/// Inner piece: R_out(1/2) - Psi_in(1/2) + Psi_in(t), Psi_in(u) = K (u^2/2 - 3 u^4/2 + 6 u^5/5).
const R_INNER: Radial = {
    let psi_half = K * (0.125 - 1.5 * 0.0625 + 1.2 * 0.03125);
    [
        0.0,
        eval(&R_OUTER, 0.5) - psi_half,
        K / 2.0,
        0.0,
        -1.5 * K,
        1.2 * K,
    ]
};

/// P(a) (the kernel's radial moment) and R(a), for the half-space weights.
fn moment_and_r(a: f64) -> (f64, f64) {
    if a >= 1.0 {
        (P0, 0.0)
    } else if a <= 0.5 {
        (p_inner(a), eval(&R_INNER, a))
    } else {
        (C0 + 2.0 * K * u_outer(a), eval(&R_OUTER, a))
    }
}

/// The cubic spline integrated over the half-space behind a plane at distance `alpha` h, as a
/// fraction, and its derivative in alpha: F = 2 pi (P0 - P(a) + a R(a)), F' = 2 pi R(a).
pub fn half_space(alpha: f64) -> (f64, f64) {
    if alpha < 0.0 {
        let (f, slope) = half_space(-alpha);
        return (1.0 - f, slope); // the region behind is everything minus the mirrored front
    }
    let (p, r) = moment_and_r(alpha);
    (2.0 * PI * (P0 - p + alpha * r), 2.0 * PI * r)
}

/// The piece's radial functions for the value at distance t.
fn pieces(t: f64) -> (&'static Radial, &'static Radial) {
    if t <= 0.5 {
        (&A_INNER, &R_INNER)
    } else {
        (&A_OUTER, &R_OUTER)
    }
}

/// One triangle's (density, kernel area) terms for the cubic spline, the edge loop of
/// [`super::solid_integral`]'s face terms with this kernel's radial functions.
pub(super) fn face_terms(v: [glam::DVec3; 3], normal: glam::DVec3, s: f64) -> FaceTerms {
    let mut terms = FaceTerms {
        density: 0.0,
        kernel_area: 0.0,
        normal,
    };
    let (a_foot, r_foot) = pieces(s.abs());
    let (a_at_foot, r_at_foot) = (eval(a_foot, s.abs()), eval(r_foot, s.abs()));
    for k in 0..3 {
        let Some(edge) = Edge::new(v[k], v[(k + 1) % 3], normal, s) else {
            continue;
        };
        let (mut singular, mut a_sum, mut r_sum, mut outer_singular) = (0.0, 0.0, 0.0, 0.0);
        for (lo, hi, inner) in edge.pieces() {
            let (a, r) = if inner {
                (&A_INNER, &R_INNER)
            } else {
                (&A_OUTER, &R_OUTER)
            };
            let i = edge.integrals(lo, hi);
            singular += i[0];
            if !inner {
                outer_singular += i[0];
            }
            a_sum += (1..6).map(|k| a[k] * i[k]).sum::<f64>();
            r_sum += (1..6).map(|k| r[k] * i[k]).sum::<f64>();
        }
        let full = edge.angle(edge.t0, edge.t1);
        terms.density += P0 * s.signum() * (full - singular)
            - s * (a_sum - a_at_foot * full)
            - s.signum() * A_OUTER[0] * outer_singular;
        terms.kernel_area += r_sum - r_at_foot * full;
    }
    if s.abs() < DEGENERATE {
        terms.density = 0.0;
    }
    terms
}

/// An edge seen from the particle: tau runs along it from the foot of the particle's
/// projection q, l is q's signed distance to the edge's line, a^2 = s^2 + l^2 the squared
/// distance from the particle to that line, so a ray to tau ends at r = sqrt(a^2 + tau^2).
struct Edge {
    t0: f64,
    t1: f64,
    l: f64,
    s: f64,
    a2: f64,
}

impl Edge {
    fn new(start: glam::DVec3, end: glam::DVec3, normal: glam::DVec3, s: f64) -> Option<Edge> {
        let e = (end - start).try_normalize()?;
        let l = -start.dot(normal.cross(e));
        (l.abs() >= DEGENERATE).then(|| Edge {
            t0: start.dot(e),
            t1: end.dot(e),
            l,
            s,
            a2: s * s + l * l,
        })
    }

    /// atan(y / l) - atan(x / l): the angle the stretch [x, y] subtends at q.
    fn angle(&self, x: f64, y: f64) -> f64 {
        ((y - x) * self.l).atan2(self.l * self.l + x * y)
    }

    /// The stretches of the edge inside the kernel's disc (r < 1), each with whether it lies
    /// inside the inner piece (r <= 1/2).
    fn pieces(&self) -> impl Iterator<Item = (f64, f64, bool)> {
        let half = |r2: f64| (r2 > self.a2).then(|| (r2 - self.a2).sqrt());
        let (mut out, mut n) = ([(0.0, 0.0, false); 3], 0);
        if let Some(tc) = half(1.0) {
            let (c0, c1) = (self.t0.max(-tc), self.t1.min(tc));
            if c0 < c1 {
                match half(0.25) {
                    Some(th) => {
                        for (lo, hi, inner) in [
                            (c0, c1.min(-th), false),
                            (c0.max(-th), c1.min(th), true),
                            (c0.max(th), c1, false),
                        ] {
                            if lo < hi {
                                out[n] = (lo, hi, inner);
                                n += 1;
                            }
                        }
                    }
                    None => {
                        out[0] = (c0, c1, false);
                        n = 1;
                    }
                }
            }
        }
        out.into_iter().take(n)
    }

    /// I_p = int_lo^hi l r^p / (l^2 + tau^2) dtau for POWERS p (|s| I_p for p = -1: the
    /// singular term), each in closed form.
    fn integrals(&self, lo: f64, hi: f64) -> [f64; 6] {
        let (l, s, a2) = (self.l, self.s, self.a2);
        let (s2, sa, a) = (s * s, s.abs(), a2.sqrt());
        let r = |t: f64| (a2 + t * t).sqrt();
        let diff = |f: &dyn Fn(f64) -> f64| f(hi) - f(lo);
        let angle = self.angle(lo, hi);
        let singular = diff(&|t| (sa * t / (l * r(t))).atan());
        let asinh = diff(&|t| (t / a).asinh());
        // K0 = int sqrt(a^2 + t^2), K1 = int t^2 sqrt(a^2 + t^2)
        let k0 = diff(&|t| 0.5 * (t * r(t) + a2 * (t / a).asinh()));
        let k1 = diff(&|t| t * (2.0 * t * t + a2) * r(t) / 8.0 - a2 * a2 * (t / a).asinh() / 8.0);
        let j1 = diff(&|t| t * (l * l + t * t / 3.0));
        let length = hi - lo;
        // l L = int l sqrt(a^2 + t^2) / (l^2 + t^2) = l asinh(t / a) + |s| atan(..)
        let l_l = l * asinh + sa * singular;
        [
            singular,
            angle,
            l * length + s2 * angle,
            l * k0 + s2 * l_l,
            l * (2.0 * s2 * length + j1) + s2 * s2 * angle,
            l * (2.0 * s2 * k0 + l * l * k0 + k1) + s2 * s2 * l_l,
        ]
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Midpoint quadrature of the cubic spline over the half-space z > alpha (h = 1).
    fn half_space_quadrature(alpha: f64) -> (f64, f64) {
        let w = |q: f64| {
            if q <= 0.5 {
                K * (1.0 - 6.0 * q * q + 6.0 * q * q * q)
            } else if q < 1.0 {
                2.0 * K * (1.0 - q).powi(3)
            } else {
                0.0
            }
        };
        // F = 2 pi int_a^1 q (q - a) W dq, F' = -2 pi int_a^1 q W dq (the plane's integral)
        let n = 200_000;
        let (mut f, mut g) = (0.0, 0.0);
        for k in 0..n {
            let dq = (1.0 - alpha) / n as f64;
            let q = alpha + (k as f64 + 0.5) * dq;
            f += 2.0 * PI * q * (q - alpha) * w(q) * dq;
            g -= 2.0 * PI * q * w(q) * dq;
        }
        (f, g)
    }

    #[test]
    fn half_space_weights_are_the_kernels_integral() {
        assert!((half_space(0.0).0 - 0.5).abs() < 1e-12);
        for alpha in [0.05, 0.25, 0.5, 0.7, 0.95] {
            let (f, g) = half_space(alpha);
            let (qf, qg) = half_space_quadrature(alpha);
            assert!((f - qf).abs() < 1e-9, "alpha {alpha}: {f} vs {qf}");
            assert!((g - qg).abs() < 1e-8, "alpha {alpha}: {g} vs {qg}");
            assert!((half_space(-alpha).0 - (1.0 - f)).abs() < 1e-15);
        }
        assert_eq!(half_space(1.0), (0.0, 0.0));
    }
}
