//! DFSPH's non-pressure accelerations, over the step's pairs: SPEC eq. 7 viscosity and
//! docs/method.md (M10) artificial viscosity as in WCSPH, each wall's terms at zero pressure
//! (its friction), gravity.

use glam::{Vec3, Vec3A, Vec4};
use rayon::prelude::*;

use super::dfsph::pair_geometry;
use super::StepContext;
use crate::boundary::FluidParticle;
use crate::sph::pairs::{Pair, PairList, PairScratch, BLOCK};
use crate::sph::particles::Particles;

/// Each particle's non-pressure acceleration into `particles.acc`; needs this step's
/// densities and `pairs`. Returns the step's largest sum over a particle's pairs of SPEC eq.
/// 7's coefficients mu m lap W / (rho_i rho_j), 1 / s, for the viscous step bound
/// ([`crate::sph::time_step::viscous_step_bound`], docs/method.md (M22)).
pub(super) fn non_pressure_accelerations(
    pairs: &PairList,
    particles: &mut Particles,
    ctx: &StepContext,
) -> f32 {
    let (k, prm) = (ctx.kernels, ctx.params);
    let (mass, mu, g, h) = (prm.mass, prm.mu, prm.gravity, prm.h);
    let av = prm.artificial_viscosity * prm.sound_speed * h;
    // a lane past a particle's last pair: itself at distance h, where the kernels vanish
    let pad = |i: usize| Pair {
        j: i as u32,
        r: Vec3::new(h, 0.0, 0.0),
        ws: 0.0,
    };
    let Particles {
        pos, vel, rho, acc, ..
    } = particles;
    let walls = ctx.wall_contexts();
    pairs
        .blocks(pair_geometry(pos, ctx))
        .zip(acc.par_chunks_mut(BLOCK))
        .enumerate()
        .map_init(PairScratch::default, |scratch, (b, (block, acc))| {
            let mut block_rate = 0.0f32;
            for (kk, a) in acc.iter_mut().enumerate() {
                let i = b * BLOCK + kk;
                let (vi, rho_i) = (vel[i], rho[i]);
                let (mut visc, mut art) = (Vec3A::ZERO, Vec3A::ZERO);
                // SPEC eq. 7's coupling coefficients' sum, for the step's bound
                let mut visc_sum = Vec4::ZERO;
                // the kernels, divisions and roots four pairs at a time (correctly rounded
                // in every lane), the sums pair by pair in order: bit for bit the scalar loop
                let mut add = |p: &[Pair; 4], count: usize| {
                    let vj = p.map(|p| vel[p.j as usize]);
                    let rho_j = Vec4::from_array(p.map(|p| rho[p.j as usize]));
                    let [rx, ry, rz] = [0, 1, 2].map(|c| Vec4::from_array(p.map(|p| p.r[c])));
                    let len = (rx * rx + ry * ry + rz * rz).sqrt().max(Vec4::splat(1e-9));
                    let visc_w = k.visc.lap_x4(len) / rho_j;
                    visc_sum += visc_w;
                    let visc_w = visc_w.to_array();
                    let art_w = if av > 0.0 {
                        let [dx, dy, dz] =
                            [0, 1, 2].map(|c| Vec4::from_array(vj.map(|v| vi[c] - v[c])));
                        let approach = dx * rx + dy * ry + dz * rz;
                        let mu_ij = approach / (len * len + Vec4::splat(0.01 * h * h));
                        let pi_ij = Vec4::splat(-av) * mu_ij
                            / (Vec4::splat(0.5) * (Vec4::splat(rho_i) + rho_j));
                        let w = pi_ij * k.spiky.magnitude_x4(len) / len;
                        // (M10) as in WCSPH, on approaching pairs; a zero term adds nothing
                        Vec4::select(approach.cmplt(Vec4::ZERO), w, Vec4::ZERO)
                    } else {
                        Vec4::ZERO
                    }
                    .to_array();
                    for l in 0..count {
                        visc += (vj[l] - vi) * visc_w[l];
                        art += Vec3A::from(p[l].r) * art_w[l];
                    }
                };
                let pairs = block.pairs_of(i, scratch);
                let quads = pairs.chunks_exact(4);
                let rest = quads.remainder();
                for quad in quads {
                    add(quad.try_into().expect("four pairs"), 4);
                }
                if !rest.is_empty() {
                    add(
                        &[0, 1, 2, 3].map(|l| rest.get(l).copied().unwrap_or(pad(i))),
                        rest.len(),
                    );
                }
                let mut ai = visc * (mu * mass / rho_i) + art * mass;
                block_rate = block_rate.max(visc_sum.element_sum() * (mu * mass / rho_i));
                let particle = FluidParticle {
                    x: pos[i],
                    v: vi,
                    p: 0.0,
                    rho: rho_i,
                };
                for (wall, wctx) in ctx.walls.iter().zip(&walls) {
                    wall.model.add_acceleration(i, &particle, wctx, &mut ai);
                }
                *a = ai + g;
            }
            block_rate
        })
        .reduce(|| 0.0, f32::max)
}
