//! The particle resolution of a scene, computed once: radius r, lattice spacing 2r, kernel
//! support h = 4r (SPEC sec. 2) and the particle mass of docs/method.md (M9).

use glam::DVec3;

use super::kernels::{DensityKernel, Kernels};

/// Sizes that follow from the particle radius, in f64 for the set-up and f32 for the step.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Resolution {
    /// Particle radius r.
    pub radius: f64,
    /// Lattice spacing 2r.
    pub spacing: f64,
    /// Kernel support h = 4r.
    pub h: f64,
}

impl Resolution {
    pub fn new(radius: f64) -> Resolution {
        Resolution {
            radius,
            spacing: 2.0 * radius,
            h: 4.0 * radius,
        }
    }

    /// Particle mass rho0 (2r)^3 / S, S the lattice density sum of the solver's density
    /// kernel (M9), so that the start lattice sums to rho0.
    pub fn particle_mass(&self, rho0: f64, kernel: DensityKernel) -> f64 {
        rho0 * self.spacing.powi(3) / lattice_density_sum(self.spacing, self.h, kernel)
    }
}

/// Sum over a cubic lattice of spacing `s` of W(r_ij) s^3 for the density kernel `kernel`: the
/// density of a lattice particle per unit of rho0 if each particle had mass rho0 s^3 (M9:
/// 1.0098 for poly6 at h = 2s, 0.99997 for the cubic spline).
pub fn lattice_density_sum(s: f64, h: f64, kernel: DensityKernel) -> f64 {
    let kernels = Kernels::new(h as f32);
    let w = |x: DVec3| kernels.density_w_r2(kernel, x.length_squared() as f32) as f64;
    sum_over_lattice(s, h, w) * s.powi(3)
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
