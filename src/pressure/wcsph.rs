//! Weakly compressible SPH (SPEC sec. 2-3): density by summation (fluid + walls), pressure from
//! the Tait equation, and one fused pass for the pair pressure, viscosity and artificial
//! viscosity terms, four neighbours at a time (SSE lanes), plus each wall's terms.
//!
//! With `pressure_terms = "consistent"` the pair term is docs/method.md (M2), divided by the
//! pair's gradient moment (M3); with `"spec"` it is SPEC's eq. 6.

use glam::{Vec3A, Vec4};
use rayon::prelude::*;

use super::{PressureSolver, StepContext};
use crate::boundary::FluidParticle;
use crate::sph::eos::{tait_pressure, tait_stiffness};
use crate::sph::kernels::Kernels;
use crate::sph::neighbours::Neighbourhood;
use crate::sph::params::{Params, PressureTerms};
use crate::sph::particles::Particles;

/// Smallest gradient moment the pair term divides by (M3): a free-surface particle's support
/// is cut, and dividing by its small moment would amplify the force where the kernel sum has
/// no support.
const MIN_GRADIENT_MOMENT: f32 = 0.85;

/// WCSPH's per-particle data.
#[derive(Default)]
pub struct Wcsph {
    /// Per particle: 1 / its gradient moment (M3), at least 1 / [`MIN_GRADIENT_MOMENT`].
    gradient_correction: Vec<f32>,
}

impl PressureSolver for Wcsph {
    fn name(&self) -> &'static str {
        "wcsph"
    }

    fn unstable_run_advice(&self) -> &'static str {
        "try a smaller cfl or time_step, or a larger speed_of_sound"
    }

    fn compute_densities(&mut self, particles: &mut Particles, ctx: &StepContext) {
        let (k, prm) = (ctx.kernels, ctx.params);
        let (mass, rho0) = (prm.mass, prm.rho0);
        let b = tait_stiffness(rho0, prm.sound_speed);
        // only the consistent pair term is corrected by the moment
        let corrected = prm.pressure_terms == PressureTerms::Consistent;
        let pos = &particles.pos;
        let walls = ctx.wall_contexts();
        self.gradient_correction.resize(pos.len(), 1.0);
        particles
            .rho
            .par_iter_mut()
            .zip(particles.pressure.par_iter_mut())
            .zip(self.gradient_correction.par_iter_mut())
            .enumerate()
            .with_min_len(256)
            .for_each_init(Neighbourhood::default, |nb, (i, ((rho, p), corr))| {
                let xi = pos[i];
                nb.gather(ctx.grid, pos, i);
                let mut r = mass * nb.sum(xi, |r2| k.poly6.w_r2(r2));
                // (M3) in a second pass: fused into the first, the loops no longer vectorize
                let fluid_moment = if corrected {
                    nb.sum(xi, |r2| k.spiky.moment_r2(r2))
                } else {
                    0.0
                };
                let mut wall_moment = 0.0;
                for (wall, wctx) in ctx.walls.iter().zip(&walls) {
                    wall.model
                        .add_density(i, xi, wctx, &mut r, &mut wall_moment);
                }
                let moment = mass / r * fluid_moment + wall_moment;
                *corr = 1.0 / moment.max(MIN_GRADIENT_MOMENT);
                *rho = r;
                *p = tait_pressure(r, rho0, b);
            });
    }

    fn compute_accelerations(&mut self, particles: &mut Particles, ctx: &StepContext) {
        let g = ctx.params.gravity;
        let corr = &self.gradient_correction;
        let Particles {
            pos,
            vel,
            rho,
            pressure,
            acc,
            ..
        } = particles;
        let fluid = FluidArrays {
            pos,
            vel,
            rho,
            pressure,
            corr,
        };
        let walls = ctx.wall_contexts();
        acc.par_iter_mut()
            .enumerate()
            .with_min_len(256)
            .for_each_init(Neighbourhood::default, |nb, (i, acc)| {
                // accumulated as accelerations
                let mut a = Vec3A::ZERO;
                a += pair_acceleration(nb, i, &fluid, ctx);
                let particle = FluidParticle {
                    x: fluid.pos[i],
                    v: fluid.vel[i],
                    p: fluid.pressure[i],
                    rho: fluid.rho[i],
                };
                for (wall, wctx) in ctx.walls.iter().zip(&walls) {
                    wall.model.add_acceleration(i, &particle, wctx, &mut a);
                }
                *acc = a + g;
            });
    }

    fn heap_bytes(&self) -> usize {
        self.gradient_correction.capacity() * std::mem::size_of::<f32>()
    }
}

/// The arrays the pair pass reads.
struct FluidArrays<'a> {
    pos: &'a [Vec3A],
    vel: &'a [Vec3A],
    rho: &'a [f32],
    pressure: &'a [f32],
    corr: &'a [f32],
}

/// The pair terms of particle `i`: pressure ((M2) or SPEC eq. 6), viscosity (SPEC eq. 7) and
/// Monaghan's artificial viscosity (M10), over its neighbours four at a time.
#[inline(always)]
fn pair_acceleration(
    nb: &mut Neighbourhood,
    i: usize,
    f: &FluidArrays,
    ctx: &StepContext,
) -> Vec3A {
    let (k, prm): (&Kernels, &Params) = (ctx.kernels, ctx.params);
    let (mass, mu, h) = (prm.mass, prm.mu, prm.h);
    let (consistent, av, c) = (
        prm.pressure_terms == PressureTerms::Consistent,
        prm.artificial_viscosity,
        prm.sound_speed,
    );
    let h2 = h * h;
    let (xi, vi, pi, rho_i) = (f.pos[i], f.vel[i], f.pressure[i], f.rho[i]);
    let half_corr_i = 0.5 * f.corr[i];
    let pi_over_rho2 = pi / (rho_i * rho_i);
    nb.gather(ctx.grid, f.pos, i);
    nb.within(xi, h2, i);
    // padding entries contribute zero
    let (vix, viy, viz) = (Vec4::splat(vi.x), Vec4::splat(vi.y), Vec4::splat(vi.z));
    let (mut ax, mut ay, mut az) = (Vec4::ZERO, Vec4::ZERO, Vec4::ZERO);
    for q in nb.hits().chunks_exact(4) {
        let slot = [0, 1, 2, 3].map(|l| q[l] as usize);
        let j = slot.map(|s| nb.index()[s] as usize);
        let vj = j.map(|j| f.vel[j]);
        let rho_j = Vec4::from_array(j.map(|j| f.rho[j]));
        let p_j = Vec4::from_array(j.map(|j| f.pressure[j]));
        let corr_j = Vec4::from_array(j.map(|j| f.corr[j]));
        let dx = Vec4::splat(xi.x) - Vec4::from_array(slot.map(|s| nb.x()[s]));
        let dy = Vec4::splat(xi.y) - Vec4::from_array(slot.map(|s| nb.y()[s]));
        let dz = Vec4::splat(xi.z) - Vec4::from_array(slot.map(|s| nb.z()[s]));
        let r2 = dx * dx + dy * dy + dz * dz;
        let r = r2.sqrt().max(Vec4::splat(1e-9));
        let vx = vix - Vec4::from_array(vj.map(|v| v.x));
        let vy = viy - Vec4::from_array(vj.map(|v| v.y));
        let vz = viz - Vec4::from_array(vj.map(|v| v.z));
        // one division per term family (divisions dominate the lane arithmetic)
        let inv_rho_j = Vec4::ONE / rho_j;
        let pressure = if consistent {
            // (M2): symmetric, corrected by the pair's mean inverse moment
            let pj = p_j * inv_rho_j * inv_rho_j;
            let c_ij = half_corr_i + 0.5 * corr_j;
            mass * c_ij * (pi_over_rho2 + pj) * k.spiky.magnitude_x4(r) / r
        } else {
            // SPEC eq. 6: -sum m (p_i + p_j) / (2 rho_j) grad W_spiky, divided by rho_i
            let w = (0.5 * mass / rho_i) * (pi + p_j) * inv_rho_j;
            w * k.spiky.magnitude_x4(r) / r
        };
        // SPEC eq. 7: mu sum m (v_j - v_i) / rho_j lap W, divided by rho_i
        let visc = (mu * mass / rho_i) * inv_rho_j * k.visc.lap_x4(r);
        let mut along = pressure;
        if av > 0.0 {
            // (M10) on approaching pairs only
            let approach = vx * dx + vy * dy + vz * dz;
            let num = (-mass * av * c * h) * approach * k.spiky.magnitude_x4(r);
            let den = (r2 + 0.01 * h2) * (0.5 * (rho_i + rho_j)) * r;
            let art = num / den;
            along += Vec4::select(approach.cmplt(Vec4::ZERO), art, Vec4::ZERO);
        }
        ax += dx * along - vx * visc;
        ay += dy * along - vy * visc;
        az += dz * along - vz * visc;
    }
    Vec3A::new(ax.element_sum(), ay.element_sum(), az.element_sum())
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::sph::neighbours::{permute, NeighbourGrid};
    use crate::sph::params::test_params;

    /// Pressure acceleration of the centre particle of a cubic lattice of spacing `s` (7^3
    /// particles, mass rho0 (2r)^3 / `lattice_density_sum`) carrying a linear pressure field,
    /// and that particle's density.
    fn centre_acceleration(s: f32, grad_p: Vec3A) -> (Vec3A, f32) {
        let h = 0.04;
        let mut prm = test_params(h);
        let s0 = 0.5 * h;
        prm.mass = (1000.0 * (s0 as f64).powi(3)
            / crate::sph::resolution::lattice_density_sum(
                s0 as f64,
                h as f64,
                crate::sph::kernels::DensityKernel::Poly6,
            )) as f32;
        (prm.mu, prm.artificial_viscosity) = (0.0, 0.0);
        let mut particles = Particles::default();
        for i in -3..=3 {
            for j in -3..=3 {
                for k in -3..=3 {
                    let x = Vec3A::new(i as f32, j as f32, k as f32) * s;
                    particles.push(x, Vec3A::ZERO, 1000.0);
                }
            }
        }
        let mut grid = NeighbourGrid::new(h);
        grid.build(&particles.pos);
        permute(&mut particles.pos, &mut Vec::new(), grid.order());
        particles.acc.resize(particles.pos.len(), Vec3A::ZERO);
        let kernels = Kernels::new(h);
        let ctx = StepContext {
            params: &prm,
            kernels: &kernels,
            grid: &grid,
            walls: &[],
            poses: &[],
        };
        let mut solver = Wcsph::default();
        solver.compute_densities(&mut particles, &ctx);
        for (pr, x) in particles.pressure.iter_mut().zip(&particles.pos) {
            *pr = 5000.0 + grad_p.dot(*x);
        }
        solver.compute_accelerations(&mut particles, &ctx);
        let centre = particles
            .pos
            .iter()
            .position(|x| x.length() < 1e-6)
            .unwrap();
        (particles.acc[centre], particles.rho[centre])
    }

    /// The symmetric pair term, divided by the particle's gradient moment, turns a linear
    /// pressure field into exactly -grad p / rho on the rest lattice (where SPEC's spiky
    /// gradient alone falls 5.3 % short) and on a lattice compressed or stretched by 3 %.
    #[test]
    fn pair_term_gives_the_exact_gradient_of_a_linear_pressure() {
        let grad_p = Vec3A::new(300.0, -2000.0, -9810.0);
        for s in [0.02, 0.0194, 0.0206] {
            let (acc, rho) = centre_acceleration(s, grad_p);
            let want = -grad_p / rho;
            assert!(
                (acc - want).length() < 1e-4 * want.length(),
                "spacing {s}: {acc} vs {want}"
            );
        }
    }
}
