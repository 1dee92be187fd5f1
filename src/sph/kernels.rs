//! SPH kernels of Müller, Charypar & Gross (2003), support radius `h` (SPEC sec. 2).
//!
//! Each kernel is a small `Copy` struct holding its precomputed normalisation so the hot loops do
//! one multiply per term. All vanish for r >= h.

use std::f32::consts::PI;

use glam::Vec4;
use serde::{Deserialize, Serialize};

/// poly6, used for density: W(r) = 315 / (64 pi h^9) (h^2 - r^2)^3.
#[derive(Clone, Copy, Debug)]
pub struct Poly6 {
    h2: f32,
    norm: f32,
}

impl Poly6 {
    pub fn new(h: f32) -> Self {
        Self {
            h2: h * h,
            norm: 315.0 / (64.0 * PI * h.powi(9)),
        }
    }

    /// W as a function of the squared distance (no square root needed).
    #[inline(always)]
    pub fn w_r2(&self, r2: f32) -> f32 {
        if r2 >= self.h2 {
            return 0.0;
        }
        let x = self.h2 - r2;
        self.norm * x * x * x
    }
}

impl Poly6 {
    /// |grad W| / r as a function of r^2: grad W(r_vec) = -grad_over_r(r^2) r_vec. Used by the
    /// particle-wall baseline's energy-consistent boundary force, which differentiates the
    /// density the boundary particles add.
    #[inline(always)]
    pub fn grad_over_r(&self, r2: f32) -> f32 {
        if r2 >= self.h2 {
            return 0.0;
        }
        let x = self.h2 - r2;
        6.0 * self.norm * x * x
    }
}

/// Gradient of the spiky kernel, used for pressure: grad W = -45 / (pi h^6) (h - r)^2 r_hat.
#[derive(Clone, Copy, Debug)]
pub struct SpikyGrad {
    h: f32,
    norm: f32,
}

impl SpikyGrad {
    pub fn new(h: f32) -> Self {
        Self {
            h,
            norm: 45.0 / (PI * h.powi(6)),
        }
    }

    /// |grad W|(r): the gradient is `-magnitude(r) * r_hat`.
    #[inline(always)]
    pub fn magnitude(&self, r: f32) -> f32 {
        if r >= self.h {
            return 0.0;
        }
        let x = self.h - r;
        self.norm * x * x
    }

    /// |grad W|(r) r / 3 as a function of r^2, 0 from h on: one neighbour's share of the
    /// isotropic gradient moment (see the solver's density pass). Branch-free, so that sums
    /// over neighbours vectorize.
    #[inline(always)]
    pub fn moment_r2(&self, r2: f32) -> f32 {
        let r = r2.sqrt();
        let x = (self.h - r).max(0.0);
        self.norm / 3.0 * x * x * r
    }

    /// [`Self::magnitude`] of four distances at once.
    #[inline(always)]
    pub fn magnitude_x4(&self, r: Vec4) -> Vec4 {
        let x = Vec4::splat(self.h) - r;
        let m = Vec4::splat(self.norm) * x * x;
        Vec4::select(r.cmpge(Vec4::splat(self.h)), Vec4::ZERO, m)
    }
}

/// Laplacian of the viscosity kernel: lap W = 45 / (pi h^6) (h - r).
#[derive(Clone, Copy, Debug)]
pub struct ViscosityLaplacian {
    h: f32,
    norm: f32,
}

impl ViscosityLaplacian {
    pub fn new(h: f32) -> Self {
        Self {
            h,
            norm: 45.0 / (PI * h.powi(6)),
        }
    }

    #[inline(always)]
    pub fn lap(&self, r: f32) -> f32 {
        if r >= self.h {
            return 0.0;
        }
        self.norm * (self.h - r)
    }

    /// [`Self::lap`] of four distances at once.
    #[inline(always)]
    pub fn lap_x4(&self, r: Vec4) -> Vec4 {
        let l = Vec4::splat(self.norm) * (Vec4::splat(self.h) - r);
        Vec4::select(r.cmpge(Vec4::splat(self.h)), Vec4::ZERO, l)
    }
}

/// The cubic spline (Monaghan's M4, support h), DFSPH's density kernel (docs/method.md (M19)):
/// W(q) = 8 / (pi h^3) (1 - 6 q^2 + 6 q^3) for q = r / h <= 1/2, 16 / (pi h^3) (1 - q)^3 to 1.
/// Unlike poly6, a DFSPH constraint on its density sum does not pair the particles.
#[derive(Clone, Copy, Debug)]
pub struct CubicSpline {
    h: f32,
    h2: f32,
    norm: f32,
}

impl CubicSpline {
    pub fn new(h: f32) -> Self {
        Self {
            h,
            h2: h * h,
            norm: 8.0 / (PI * h * h * h),
        }
    }

    /// `inner(q)` for q = r / h <= 1/2, `outer(1 - q, q)` up to 1, 0 beyond: the two pieces.
    #[inline(always)]
    fn pieces(&self, r2: f32, inner: impl Fn(f32) -> f32, outer: impl Fn(f32, f32) -> f32) -> f32 {
        if r2 >= self.h2 {
            return 0.0;
        }
        let q = r2.sqrt() / self.h;
        if q <= 0.5 {
            inner(q)
        } else {
            outer(1.0 - q, q)
        }
    }

    /// W as a function of the squared distance.
    #[inline(always)]
    pub fn w_r2(&self, r2: f32) -> f32 {
        self.pieces(
            r2,
            |q| self.norm * (1.0 + 6.0 * q * q * (q - 1.0)),
            |x, _| 2.0 * self.norm * x * x * x,
        )
    }

    /// |grad W| / r as a function of r^2: grad W(r_vec) = -grad_over_r(r^2) r_vec, finite at 0.
    #[inline(always)]
    pub fn grad_over_r(&self, r2: f32) -> f32 {
        self.pieces(
            r2,
            |q| self.norm * (12.0 - 18.0 * q) / self.h2,
            |x, q| 6.0 * self.norm * x * x / (self.h2 * q),
        )
    }
}

/// Which kernel the density sums use, and so the walls' density weights with it
/// (`[simulation] density_kernel`).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Deserialize, Serialize, clap::ValueEnum)]
#[serde(rename_all = "snake_case")]
pub enum DensityKernel {
    /// poly6: WCSPH's, and DFSPH's default.
    #[default]
    #[value(help = "poly6 (the default)")]
    Poly6,
    /// The cubic spline, for DFSPH only: its constraint on a poly6 sum pairs the particles,
    /// on the cubic spline's it does not (docs/method.md (M19)).
    #[value(
        name = "cubic_spline",
        help = "the cubic spline (DFSPH only; docs/method.md (M19))"
    )]
    CubicSpline,
}

impl DensityKernel {
    /// The scene-file name of the kernel.
    pub fn name(self) -> &'static str {
        match self {
            DensityKernel::Poly6 => "poly6",
            DensityKernel::CubicSpline => "cubic_spline",
        }
    }
}

/// The kernels for one support radius.
#[derive(Clone, Copy, Debug)]
pub struct Kernels {
    pub h: f32,
    pub poly6: Poly6,
    pub cubic: CubicSpline,
    pub spiky: SpikyGrad,
    pub visc: ViscosityLaplacian,
}

impl Kernels {
    pub fn new(h: f32) -> Self {
        Self {
            h,
            poly6: Poly6::new(h),
            cubic: CubicSpline::new(h),
            spiky: SpikyGrad::new(h),
            visc: ViscosityLaplacian::new(h),
        }
    }

    /// W of the density kernel `kind` at squared distance r2.
    #[inline(always)]
    pub fn density_w_r2(&self, kind: DensityKernel, r2: f32) -> f32 {
        match kind {
            DensityKernel::Poly6 => self.poly6.w_r2(r2),
            DensityKernel::CubicSpline => self.cubic.w_r2(r2),
        }
    }

    /// |grad W| / r of the density kernel `kind` at squared distance r2.
    #[inline(always)]
    pub fn density_grad_over_r(&self, kind: DensityKernel, r2: f32) -> f32 {
        match kind {
            DensityKernel::Poly6 => self.poly6.grad_over_r(r2),
            DensityKernel::CubicSpline => self.cubic.grad_over_r(r2),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Radial quadrature of 4 pi r^2 f(r) over [0, h] (composite Simpson, f64 accumulation).
    fn radial_integral(h: f32, f: impl Fn(f32) -> f32) -> f64 {
        let n = 20_000;
        let dr = h as f64 / n as f64;
        let mut sum = 0.0;
        for i in 0..=n {
            let r = i as f64 * dr;
            let wgt = if i == 0 || i == n {
                1.0
            } else if i % 2 == 1 {
                4.0
            } else {
                2.0
            };
            sum += wgt * 4.0 * std::f64::consts::PI * r * r * f(r as f32) as f64;
        }
        sum * dr / 3.0
    }

    #[test]
    fn poly6_integrates_to_one() {
        for h in [0.008f32, 0.08, 1.0] {
            let k = Poly6::new(h);
            let i = radial_integral(h, |r| k.w_r2(r * r));
            assert!((i - 1.0).abs() < 1e-4, "h = {h}: integral {i}");
        }
    }

    /// The spiky kernel W = 15 / (pi h^6) (h - r)^3 integrates to one; its gradient magnitude
    /// must be -dW/dr. Check both: the integral of W recovered from the gradient, and -dW/dr.
    #[test]
    fn spiky_gradient_is_derivative_of_unit_kernel() {
        let h = 0.08f32;
        let k = SpikyGrad::new(h);
        // W(r) = integral_r^h |grad W|(s) ds, done numerically from the gradient itself.
        let w = |r: f32| -> f32 {
            let n = 400;
            let ds = (h - r) / n as f32;
            (0..n)
                .map(|i| k.magnitude(r + (i as f32 + 0.5) * ds) * ds)
                .sum()
        };
        let i = radial_integral(h, w);
        assert!((i - 1.0).abs() < 2e-3, "integral {i}");
    }

    /// The viscosity kernel W = 15/(2 pi h^3)(-r^3/(2h^3) + r^2/h^2 + h/(2r) - 1) integrates to one
    /// and its Laplacian is 45/(pi h^6)(h - r): check the Laplacian numerically from W.
    #[test]
    fn viscosity_laplacian_matches_unit_kernel() {
        let h = 0.08f64;
        let w = |r: f64| {
            15.0 / (2.0 * std::f64::consts::PI * h.powi(3))
                * (-r.powi(3) / (2.0 * h.powi(3)) + r * r / (h * h) + h / (2.0 * r) - 1.0)
        };
        let i = radial_integral(h as f32, |r| w(r.max(1e-7) as f64) as f32);
        assert!((i - 1.0).abs() < 2e-3, "integral {i}");
        let k = ViscosityLaplacian::new(h as f32);
        for r in [0.1 * h, 0.4 * h, 0.8 * h] {
            let e = 1e-4 * h;
            // Laplacian of a radial function: f'' + 2 f' / r.
            let d2 = (w(r + e) - 2.0 * w(r) + w(r - e)) / (e * e);
            let d1 = (w(r + e) - w(r - e)) / (2.0 * e);
            let lap = d2 + 2.0 * d1 / r;
            let ours = k.lap(r as f32) as f64;
            assert!((lap - ours).abs() < 1e-3 * ours, "r = {r}: {lap} vs {ours}");
        }
    }

    #[test]
    fn poly6_gradient_is_the_derivative_of_poly6() {
        let k = Poly6::new(0.08);
        for r in [0.005f32, 0.02, 0.05, 0.075] {
            let e = 1e-4;
            let dw = (k.w_r2((r + e) * (r + e)) - k.w_r2((r - e) * (r - e))) / (2.0 * e);
            let ours = -k.grad_over_r(r * r) * r;
            assert!(
                (dw - ours).abs() < 2e-3 * ours.abs(),
                "r = {r}: {dw} vs {ours}"
            );
        }
    }

    /// The four-lane forms used by the force loop evaluate the same formulas.
    #[test]
    fn four_lane_kernels_match_scalar_ones() {
        let k = Kernels::new(0.08);
        let r = Vec4::new(0.0, 0.031, 0.0799, 0.08);
        for l in 0..4 {
            let s = r[l];
            assert_eq!(k.spiky.magnitude_x4(r)[l], k.spiky.magnitude(s));
            assert_eq!(k.visc.lap_x4(r)[l], k.visc.lap(s));
        }
        assert_eq!(k.visc.lap_x4(Vec4::splat(0.2)), Vec4::ZERO);
    }

    #[test]
    fn kernels_vanish_outside_support() {
        let k = Kernels::new(0.1);
        assert_eq!(k.poly6.w_r2(0.0101), 0.0);
        assert_eq!(k.spiky.magnitude(0.1), 0.0);
        assert_eq!(k.visc.lap(0.2), 0.0);
    }
}
