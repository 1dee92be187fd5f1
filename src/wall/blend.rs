//! Wall weights a particle's density pass and pressure force take from a reconstructed wall:
//! one plane's analytic weights (SPEC sec. 3), or those of the planes around the particle
//! blended over the voxel grid so that they stay continuous where the nearest plane switches
//! (docs/method.md, eq. M5-M6).

use glam::Vec3A;

use super::boundary::DiscreteBoundary;
use super::{cubic_spline_faces, weights};
use crate::sph::kernels::DensityKernel;

/// The wall weights a particle's density pass and pressure force need: one plane's
/// ([`WallWeights::of_plane`]) or a blend of several ([`DiscreteBoundary::smooth_weights`]).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct WallWeights {
    /// Wall density weight F_rho (kg/m^3).
    pub density: f32,
    /// Its gradient with respect to the particle's position.
    pub density_grad: Vec3A,
    /// The wall's share of the isotropic gradient moment.
    pub moment: f32,
    /// DFSPH's contact weight (docs/method.md (M18)): its density constraint adds it, the
    /// reported density leaves it out; its gradient is part of `density_grad`.
    pub contact: f32,
    /// The contact weight's own gradient, for the contact limit (M20).
    pub contact_grad: Vec3A,
}

impl WallWeights {
    /// One plane's weights at signed distance `d` along its normal `n`: SPEC's sec. 3 values,
    /// the density weight of `kernel` ((M19) for the cubic spline).
    pub fn of_plane(d: f32, n: Vec3A, h: f32, rho0: f32, kernel: DensityKernel) -> WallWeights {
        let alpha = d / h;
        let (density, slope) = match kernel {
            DensityKernel::Poly6 => (
                weights::density(alpha, rho0),
                weights::density_slope(alpha, rho0),
            ),
            DensityKernel::CubicSpline => {
                let (f, slope) = cubic_spline_faces::half_space(alpha as f64);
                (rho0 * f as f32, rho0 * slope as f32)
            }
        };
        WallWeights {
            density,
            density_grad: n * (slope / h),
            moment: weights::gradient_moment(alpha),
            contact: 0.0,
            contact_grad: Vec3A::ZERO,
        }
    }
}

impl DiscreteBoundary {
    /// The wall weights at `p` that the density pass needs, continuous across the voxels'
    /// plane switches: for each of the 8 voxel-grid cell centres around `p`, the plane of its
    /// nearest voxel (a voxel's own centre: that voxel) gives the density
    /// weight F_rho (eq. 10) and the gradient moment at `p`; these are blended trilinearly.
    /// Where the planes agree (along a face) this is SPEC's one-plane value; where they differ
    /// (at edges and vertices) the nearest-voxel rule jumps, by 0.087 rho0 at a 90 degree
    /// valley, while this ramps over one voxel. `None` when no centre around `p` has a voxel
    /// within reach.
    pub fn smooth_weights(
        &self,
        p: Vec3A,
        h: f32,
        rho0: f32,
        kernel: DensityKernel,
    ) -> Option<WallWeights> {
        let a = self.grid.cell_size as f32;
        let u = p / a - 0.5;
        let base = u.floor();
        let t = u - base;
        // voxel j's plane seen from p: signed distance and normal, a shell's turned to p's side
        let seen = |j: u32| {
            let v = &self.voxelization.voxels[j as usize];
            let d = (p - v.centre()).dot(v.normal()) + v.d;
            if v.two_sided() && d < 0.0 {
                (-d, -v.normal())
            } else {
                (d, v.normal())
            }
        };
        if let Some(j) = self.candidates.uniform_plane(base.as_ivec3()) {
            let (d, n) = seen(j);
            return Some(WallWeights::of_plane(d, n, h, rho0, kernel));
        }
        // distinct planes seen from p (d, n) with their summed trilinear weight and its
        // gradient (several centres often share a plane: evaluated once)
        let mut planes = [(0.0, Vec3A::ZERO, 0.0, Vec3A::ZERO); 8];
        let mut count = 0;
        for corner in 0..8 {
            let bit = Vec3A::new(
                (corner & 1) as f32,
                ((corner >> 1) & 1) as f32,
                ((corner >> 2) & 1) as f32,
            );
            let Some(j) = self.candidates.nearest_to_centre((base + bit).as_ivec3()) else {
                continue;
            };
            let (d, n) = seen(j);
            // trilinear weight (t or 1 - t per axis) and its gradient
            let sign = 2.0 * bit - Vec3A::ONE;
            let w = Vec3A::ONE - bit + t * sign;
            let dw = sign / a;
            let weight = w.x * w.y * w.z;
            let dweight = Vec3A::new(dw.x * w.y * w.z, w.x * dw.y * w.z, w.x * w.y * dw.z);
            let same = |q: &&mut (f32, Vec3A, f32, Vec3A)| {
                (q.0 - d).abs() <= 1e-6 * h && q.1.dot(n) > 1.0 - 1e-6
            };
            match planes[..count].iter_mut().find(same) {
                Some(q) => (q.2, q.3) = (q.2 + weight, q.3 + dweight),
                None => {
                    planes[count] = (d, n, weight, dweight);
                    count += 1;
                }
            }
        }
        (count > 0).then(|| {
            let mut blend = WallWeights::default();
            for &(d, n, weight, dweight) in &planes[..count] {
                let one = WallWeights::of_plane(d, n, h, rho0, kernel);
                blend.density += weight * one.density;
                blend.density_grad += one.density_grad * weight + dweight * one.density;
                blend.moment += weight * one.moment;
            }
            blend
        })
    }
}
