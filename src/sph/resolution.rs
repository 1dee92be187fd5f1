//! The particle resolution of a scene, computed once: radius r, lattice spacing 2r, kernel
//! support h = 4r (SPEC sec. 2) and the particle mass of docs/method.md (M9).

use glam::DVec3;

use super::kernels::Poly6;

/// Sizes that follow from the particle radius, in f64 for the set-up and f32 for the step.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Resolution {
    /// Particle radius r.
    pub radius: f64,
    /// Lattice spacing 2r.
    pub spacing: f64,
    /// Kernel support h = 4r.
    pub h: f64,
    /// Particle mass rho0 (2r)^3 / S, S the lattice density sum (M9).
    pub mass: f64,
}

impl Resolution {
    pub fn new(radius: f64, rho0: f64) -> Resolution {
        let spacing = 2.0 * radius;
        let h = 4.0 * radius;
        Resolution {
            radius,
            spacing,
            h,
            mass: rho0 * spacing.powi(3) / lattice_density_sum(spacing, h),
        }
    }
}

/// Sum over a cubic lattice of spacing `s` of poly6 W(r_ij) s^3: the density of a lattice
/// particle per unit of rho0 if each particle had mass rho0 s^3 (M9: 1.0098 at h = 2s).
pub fn lattice_density_sum(s: f64, h: f64) -> f64 {
    let kernel = Poly6::new(h as f32);
    sum_over_lattice(s, h, |x| kernel.w_r2(x.length_squared() as f32) as f64) * s.powi(3)
}

/// Sum of `term` over the points of a cubic lattice of spacing `s` (one of them at the origin)
/// out to h on each axis: every point a kernel of support h can reach.
fn sum_over_lattice(s: f64, h: f64, term: impl Fn(DVec3) -> f64) -> f64 {
    let n = (h / s).ceil() as i32;
    let mut sum = 0.0;
    for i in -n..=n {
        for j in -n..=n {
            for k in -n..=n {
                sum += term(DVec3::new(i as f64, j as f64, k as f64) * s);
            }
        }
    }
    sum
}
