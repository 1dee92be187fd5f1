//! Analytic wall weights: the SPH sums of eq. 5-7 integrated over the half-space behind the local
//! wall plane, the wall being a continuum of density rho0 (SPEC sec. 3, seed eq. 8-13).
//!
//! `alpha = d / h`, d the particle's signed distance to the plane (positive on the fluid side).
//! All weights vanish for alpha >= 1. Behind the plane (alpha < 0) each weight is continued by the
//! same integral: the region behind is then "everything minus the mirrored front half-space".

/// Wall density F_rho(alpha) (eq. 10), poly6 integrated over the half-space, times rho0.
/// F_rho(0) = rho0 / 2; F_rho(alpha <= -1) = rho0.
#[inline]
pub fn density(alpha: f32, rho0: f32) -> f32 {
    if alpha < 0.0 {
        return rho0 - density(-alpha, rho0);
    }
    if alpha >= 1.0 {
        return 0.0;
    }
    let a = alpha;
    let om = 1.0 - a;
    let poly = (((35.0 * a + 175.0) * a + 345.0) * a + 325.0) * a + 128.0;
    rho0 / 256.0 * om.powi(5) * poly
}

/// dF_rho / d alpha: how the wall density changes as the particle moves along the normal.
/// -dF_rho/dd = -(1/h) dF_rho/d alpha is rho0 times the poly6 integral over the plane itself,
/// which the energy-consistent wall pressure force uses (see `solver`).
#[inline]
pub fn density_slope(alpha: f32, rho0: f32) -> f32 {
    if alpha < 0.0 {
        return density_slope(-alpha, rho0); // F(a) = rho0 - F(-a)
    }
    if alpha >= 1.0 {
        return 0.0;
    }
    let a = alpha;
    let om = 1.0 - a;
    let poly = (((35.0 * a + 175.0) * a + 345.0) * a + 325.0) * a + 128.0;
    let dpoly = ((140.0 * a + 525.0) * a + 690.0) * a + 325.0;
    rho0 / 256.0 * om.powi(4) * (om * dpoly - 5.0 * poly)
}

/// Wall viscosity factor F_v(alpha) (eq. 13): the wall's viscous force density on the particle is
/// (v_wall - v_i) F_v. F_v(0) = 15 mu / (2 h^2), half the full-space integral of mu lap W.
#[inline]
pub fn viscosity(alpha: f32, mu: f32, h: f32) -> f32 {
    if alpha < 0.0 {
        return 15.0 * mu / (h * h) - viscosity(-alpha, mu, h);
    }
    if alpha >= 1.0 {
        return 0.0;
    }
    let om = 1.0 - alpha;
    15.0 * mu / (2.0 * h * h) * (1.0 + alpha) * om * om * om
}

/// Depth below the particle, in units of h, of the centroid of the wall half-space weighted by
/// the viscosity Laplacian: z_c / h = 2 (1 - 5 s / 4 + 2 s^2 / 5) / (1 + alpha), s = 1 - alpha
/// (slabs at depth z weigh (pi / 3) (h - z)^2 (h + 2 z)). A rigidly moving wall's velocity is
/// linear in position, so its F_v-weighted mean over the half-space is the velocity at this
/// point: (v_wall(x_i - z_c n) - v_i) F_v is the exact eq. 11 integral for a rotating wall too,
/// where the foot point (depth d) under-counts the wall's rotation by O(h / R) and lets a
/// spun bucket's water lag. Behind the plane (alpha < 0, a fault) the value at 0 is used.
#[inline]
pub fn viscosity_centroid_depth(alpha: f32) -> f32 {
    let a = alpha.clamp(0.0, 1.0);
    let s = 1.0 - a;
    2.0 * (1.0 - 1.25 * s + 0.4 * s * s) / (1.0 + a)
}

/// Wall gradient moment M_w(alpha): the isotropic part (a third of the trace) of the spiky
/// gradient's moment, the integral of |grad W|(s) s / 3 over the half-space behind the plane,
/// M_w = (1 - alpha)^4 (2 alpha^2 + 2 alpha + 1) / 2. The full-space integral is 1: it is the
/// factor by which SPH's pressure gradient of a linear field falls short, so the wall's share
/// completes a particle's moment next to a wall (see `solver`). M_w(0) = 1/2.
#[inline]
pub fn gradient_moment(alpha: f32) -> f32 {
    if alpha < 0.0 {
        return 1.0 - gradient_moment(-alpha);
    }
    if alpha >= 1.0 {
        return 0.0;
    }
    let om = 1.0 - alpha;
    0.5 * om * om * om * om * ((2.0 * alpha + 2.0) * alpha + 1.0)
}

/// Wall pressure factor F_p(alpha): with the mirror assumption (wall pressure p_i, density rho0)
/// eq. 6 integrates to the force density p_i F_p n along the wall normal. F_p(0) = 3 / (2h).
/// The gradient integrates to zero over all space, so behind the plane F_p(-alpha) = F_p(alpha).
#[inline]
pub fn pressure(alpha: f32, h: f32) -> f32 {
    let a = alpha.abs();
    if a >= 1.0 {
        return 0.0;
    }
    let om = 1.0 - a;
    1.5 / h * om * om * om * om * (1.0 + 4.0 * a)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::sph::kernels::Kernels;
    /// Relative tolerance of the closed forms against the quadratures: the largest error
    /// measured over `ALPHAS` is 9e-6 (pressure at -0.7; the others 2e-6 or less).
    const REL: f64 = 1e-4;

    /// Integral of f(|x_i - y|, z-component weight) over the wall region z < 0 for a particle at
    /// height d, done as a plain 2D quadrature over (z, rho) in cylindrical coordinates
    /// (midpoint rule), independent of the closed forms above.
    fn half_space_integral(h: f64, d: f64, f: impl Fn(f64, f64) -> f64) -> f64 {
        let nz = 1200;
        let nr = 1200;
        let z_lo = d - h; // the kernel support ends at distance h
        let z_hi = (d + h).min(0.0);
        if z_hi <= z_lo {
            return 0.0;
        }
        let dz = (z_hi - z_lo) / nz as f64;
        let mut sum = 0.0;
        for iz in 0..nz {
            let z = z_lo + (iz as f64 + 0.5) * dz;
            let dzp = d - z; // height of the particle above this slab
            let rho_max = (h * h - dzp * dzp).max(0.0).sqrt();
            let dr = rho_max / nr as f64;
            for ir in 0..nr {
                let rho = (ir as f64 + 0.5) * dr;
                let r = (rho * rho + dzp * dzp).sqrt();
                sum += 2.0 * std::f64::consts::PI * rho * f(r, dzp) * dr * dz;
            }
        }
        sum
    }

    const ALPHAS: [f64; 9] = [-0.7, -0.3, -0.05, 0.0, 0.1, 0.3, 0.5, 0.8, 0.97];

    /// `ours` agrees with the quadrature `num` to the relative tolerance `rel`, plus an absolute
    /// `floor` (in units of the weight's scale) for rounding only: the weights fall to zero
    /// like (1 - alpha)^4 or ^5, so a tolerance relative to the scale could not fail near
    /// alpha = 1 (at 0.97 the density weight is 1e-7 rho0).
    fn agrees(num: f64, ours: f64, rel: f64, floor: f64) -> bool {
        (num - ours).abs() <= rel * num.abs() + floor
    }

    #[test]
    fn density_weight_is_poly6_half_space_integral() {
        let (h, rho0) = (0.08f64, 1000.0);
        let k = Kernels::new(h as f32);
        for alpha in ALPHAS {
            let num = rho0
                * half_space_integral(h, alpha * h, |r, _| k.poly6.w_r2((r * r) as f32) as f64);
            let ours = density(alpha as f32, rho0 as f32) as f64;
            assert!(
                agrees(num, ours, REL, 1e-9 * rho0),
                "alpha {alpha}: {num} vs {ours}"
            );
        }
        assert!((density(0.0, 1000.0) - 500.0).abs() < 1e-3);
        assert_eq!(density(1.0, 1000.0), 0.0);
    }

    #[test]
    fn viscosity_centroid_is_the_laplacian_weighted_mean_depth() {
        let h = 0.08f64;
        let k = Kernels::new(h as f32);
        for alpha in ALPHAS.into_iter().filter(|&a| a >= 0.0) {
            let lap = |r: f64| k.visc.lap(r as f32) as f64;
            let m0 = half_space_integral(h, alpha * h, |r, _| lap(r));
            let m1 = half_space_integral(h, alpha * h, |r, depth| depth * lap(r));
            let ours = viscosity_centroid_depth(alpha as f32) as f64;
            assert!(
                agrees(m1 / m0 / h, ours, REL, 1e-9),
                "alpha {alpha}: {} vs {ours}",
                m1 / m0 / h
            );
        }
        assert!((viscosity_centroid_depth(0.0) - 0.3).abs() < 1e-6);
    }

    #[test]
    fn viscosity_weight_is_laplacian_half_space_integral() {
        let (h, mu) = (0.08f64, 0.01);
        let k = Kernels::new(h as f32);
        let scale = 15.0 * mu / (h * h);
        for alpha in ALPHAS {
            let num = mu * half_space_integral(h, alpha * h, |r, _| k.visc.lap(r as f32) as f64);
            let ours = viscosity(alpha as f32, mu as f32, h as f32) as f64;
            assert!(
                agrees(num, ours, REL, 1e-9 * scale),
                "alpha {alpha}: {num} vs {ours}"
            );
        }
    }

    #[test]
    fn pressure_weight_is_spiky_gradient_half_space_integral() {
        let h = 0.08f64;
        let k = Kernels::new(h as f32);
        let scale = 1.5 / h;
        for alpha in ALPHAS {
            // normal component of -grad_i W(x_i - y): |grad W| (d - z) / r
            let num = half_space_integral(h, alpha * h, |r, dz| {
                if r == 0.0 {
                    0.0
                } else {
                    k.spiky.magnitude(r as f32) as f64 * dz / r
                }
            });
            let ours = pressure(alpha as f32, h as f32) as f64;
            assert!(
                agrees(num, ours, REL, 1e-9 * scale),
                "alpha {alpha}: {num} vs {ours}"
            );
        }
    }

    #[test]
    fn gradient_moment_is_the_spiky_moment_half_space_integral() {
        let h = 0.08f64;
        let k = Kernels::new(h as f32);
        for alpha in ALPHAS {
            let num = half_space_integral(h, alpha * h, |r, _| {
                k.spiky.magnitude(r as f32) as f64 * r / 3.0
            });
            let ours = gradient_moment(alpha as f32) as f64;
            assert!(
                agrees(num, ours, REL, 1e-9),
                "alpha {alpha}: {num} vs {ours}"
            );
        }
    }

    /// The slope of the half-space integral is the integral over the bounding plane: check
    /// -dF_rho/dd against a direct quadrature of rho0 W over the plane at distance d.
    #[test]
    fn density_slope_is_the_plane_integral_of_poly6() {
        let (h, rho0) = (0.08f64, 1000.0);
        let k = Kernels::new(h as f32);
        for alpha in ALPHAS {
            let d = alpha * h;
            let n = 20_000;
            let rho_max = (h * h - d * d).max(0.0).sqrt();
            let dr = rho_max / n as f64;
            let plane: f64 = (0..n)
                .map(|i| {
                    let s = (i as f64 + 0.5) * dr;
                    2.0 * std::f64::consts::PI
                        * s
                        * k.poly6.w_r2((s * s + d * d) as f32) as f64
                        * dr
                })
                .sum();
            let ours = -(density_slope(alpha as f32, rho0 as f32) as f64) / h;
            let want = rho0 * plane;
            assert!(
                agrees(want, ours, REL, 1e-9 * rho0 / h),
                "alpha {alpha}: {ours} vs {want}"
            );
        }
    }

    #[test]
    fn weights_are_continuous_at_the_plane_and_vanish_at_h() {
        let (rho0, mu, h) = (1000.0f32, 0.01f32, 0.08f32);
        let e = 1e-5;
        assert!((density(e, rho0) - density(-e, rho0)).abs() < 0.1);
        assert!((viscosity(e, mu, h) - viscosity(-e, mu, h)).abs() < 1e-3 * viscosity(0.0, mu, h));
        assert!(density(0.9999, rho0) < 1e-6 * rho0);
        assert_eq!(pressure(1.0, h), 0.0);
        assert_eq!(density(-1.5, rho0), rho0);
        assert!((gradient_moment(e) - gradient_moment(-e)).abs() < 1e-4);
        assert_eq!(gradient_moment(1.0), 0.0);
        assert_eq!(gradient_moment(-1.5), 1.0);
    }
}
