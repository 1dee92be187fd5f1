//! Divergence-free SPH (Bender & Koschier 2015, 2017), with the walls inside both solves.
//!
//! A step (the order of SPlisHSPlasH's DFSPH, one neighbour search per step):
//!
//! 1. neighbour search and wall query;
//! 2. densities rho_i = sum_j m W + sum_walls F (fluid + the walls' density weights; W poly6
//!    or the cubic spline, (M19)), the step's pair list and the factor alpha_i (below);
//! 3. the divergence-free solve, warm-started: velocities are corrected until the mean
//!    Drho/Dt (where positive) is below `max_divergence_error` rho0 / dt;
//! 4. the non-pressure accelerations: SPEC eq. 7 viscosity and (M10) artificial viscosity as
//!    in WCSPH, the walls' friction (each boundary model's terms at zero pressure), gravity;
//! 5. the CFL step dt = cfl 2r / max |v + a dt_prev| ([`crate::sph::time_step::cfl_time_step`])
//!    within the viscosity's stable step (M22), the steps to the next frame made equal by
//!    docs/method.md (M21), v* = v + dt a;
//! 6. pairs that would end the step closer than 1.25 r are put back to that distance and
//!    lose their approach velocity ([`super::close_pairs`]: the density kernel's gradient in
//!    both solves fades as r -> 0 and holds no pair apart); the solve below sees the shift as
//!    a velocity;
//! 7. the constant-density solve, warm-started (or from zero), over the step: velocities are
//!    corrected until the mean predicted compression rho* + C - rho0 (where positive) is below
//!    `max_density_error` rho0 and no particle's is above `peak_density_error` rho0, C the
//!    reconstructed walls' contact weight (docs/method.md (M18)), which holds the wall layer
//!    and which the reported density leaves out;
//! 8. x += dt v (+ the pairs' shift) and the guard (a fallback: the solves keep particles off
//!    the walls).
//!
//! **Operators.** The constraint is the density sum itself, so both solves use its exact
//! gradient: the density kernel's between particles and the walls' grad F_i (the blended (M6)
//! or exact (M16) gradient of a reconstructed wall with its contact weight's, rho0 sum_b V_b
//! grad W of a particle wall). With
//! kappa_i = p_i / rho_i^2 the pressure acceleration is
//!
//! ```text
//! a_i = -sum_j m (kappa_i + kappa_j) grad W(r_ij) - kappa_i grad F_i,
//! ```
//!
//! the wall a rigid neighbour whose pressure mirrors the particle's (p_b = p_i: Akinci's and
//! Band's boundary; the wall term is (M1)), and the density's rate, with the wall's velocity,
//!
//! ```text
//! Drho_i/Dt = sum_j m (v_i - v_j) . grad W(r_ij) + grad F_i . (v_i - v_wall).
//! ```
//!
//! The force is the transpose of the rate, so each correction is a projection (it cannot add
//! kinetic energy). A Jacobi step that sets only kappa_i changes the rate by
//! -dt kappa_i / alpha_i with Bender & Koschier's factor
//!
//! ```text
//! 1 / alpha_i = |sum_j m grad W(r_ij) + grad F_i|^2 + sum_j |m grad W(r_ij)|^2
//! ```
//!
//! (the wall is rigid, so it enters the first sum only). Each iteration sets
//! beta_i = dt kappa_i = alpha_i s_i with s_i = Drho_i/Dt (divergence) or (rho*_i - rho0) / dt
//! (density), both clamped at 0, and updates v_i -= sum_j m (beta_i + beta_j) grad W +
//! beta_i grad F_i. The sums of beta (times dt for the density solve, which makes both
//! independent of dt) warm-start the next step, halved and only where the fluid is
//! compressing (SPlisHSPlasH's rule); `density_warm_start = false` starts the density solve
//! from zero (docs/method.md (M23)). The reported pressure is p_i = rho_i^2 (sum beta) / dt,
//! the sum over both solves' beta of the step. (A variant with the spiky gradient and the
//! (M2)-(M3) moment correction in both operators left a tank at rest with 3x the compression.)

use std::time::Instant;

use glam::{Vec3, Vec3A};
use rayon::prelude::*;

use super::close_pairs::{separate_close_pairs, MIN_PAIR_DISTANCE};
use super::non_pressure::non_pressure_accelerations;
use super::solve_settings::{Solve, SolveSettings};
use super::wall_terms::{Terms, WallTerms};
use super::{CarriedState, PressureSolver, SolveStats, StepContext, StepStages};
use crate::boundary::polygon_wall::CONTACT_LIMIT;
use crate::sph::neighbours::permute;
use crate::sph::ordered_sum::ordered_sum;
use crate::sph::pairs::{auto_budget, PairGeometry, PairList, PairScratch, BLOCK};
use crate::sph::params::Params;
use crate::sph::particles::Particles;
use crate::sph::time_step::{is_rounding_remainder, landing_step};
use crate::sph::timings::DfsphStageTimes;

/// 1 / alpha below this (a particle without neighbours or walls): no correction.
const MIN_DENOMINATOR: f32 = 1e-9;

/// Fewer neighbours than this: no divergence correction (SPlisHSPlasH's rule, 20 in 3-D), since
/// the rate of a few pairs is no divergence and correcting it flings lone splash particles
/// (docs/dfsph.md). A wall counts as the lattice neighbours its density stands for,
/// [`LATTICE_NEIGHBOURS`] F_i / rho0, so that a wall layer, whose support the wall completes,
/// is corrected.
const MIN_DIVERGENCE_NEIGHBOURS: f32 = 20.0;
/// Neighbours within h = 4r of a site of the rest lattice (spacing 2r).
const LATTICE_NEIGHBOURS: f32 = 26.0;

/// DFSPH's per-particle data.
#[derive(Default)]
pub struct Dfsph {
    alpha: Vec<f32>,
    /// Per particle, whether it is short of neighbours ([`MIN_DIVERGENCE_NEIGHBOURS`]): no
    /// divergence correction this step.
    sparse: Vec<bool>,
    /// Sum over the walls of grad F_i (world frame) and of grad F_i . v_wall, for the
    /// particles that have any.
    wall: WallTerms,
    /// The clamped source s_i of the running solve; between solves the warm starts' reorder
    /// scratch.
    source: Vec<f32>,
    /// beta_i of the running iteration.
    beta: Vec<f32>,
    /// Each solve's sum of beta over the step (its warm start and, both together, the
    /// reported pressure), carried over steps in particle order: the density solve's dt sum
    /// beta, the divergence solve's sum beta.
    warm_density: Vec<f32>,
    warm_divergence: Vec<f32>,
    /// The step's neighbour pairs (cached within `pair_cache_mb`).
    pairs: PairList,
    /// The displacement that separates each particle's close pairs this step.
    shift: Vec<Vec3A>,
    /// The last step's rule value (before any cut to land on a frame).
    previous_dt: f32,
    /// This step's largest sum over a particle's pairs of SPEC eq. 7's coefficients
    /// mu m lap W / (rho_i rho_j), 1 / s, for the step's viscous bound
    /// ([`crate::sph::time_step::viscous_step_bound`]; (M22) says why not (M10)'s).
    viscous_rate: f32,
    stats: SolveStats,
    /// This step's stage and pass times, added to the run's when it ends.
    stage_times: DfsphStageTimes,
}

impl Dfsph {
    /// Keeps the solves' sums of beta with their particles across the sort (`order`: new[i] =
    /// old[order[i]]). Particles added since get none; after removals all start cold.
    fn carry_over(&mut self, order: &[u32], n: usize) {
        for warm in [&mut self.warm_density, &mut self.warm_divergence] {
            if warm.len() > n {
                warm.clear();
            }
            warm.resize(n, 0.0);
            permute(warm, &mut self.source, order);
        }
    }

    /// Densities, the pair list and alpha, in one pass over the neighbourhoods.
    fn densities_and_factors(&mut self, particles: &mut Particles, ctx: &StepContext) {
        let n = particles.len();
        let walls = ctx.wall_contexts();
        let (k, kind, mass, rho0) = (
            ctx.kernels,
            ctx.params.density_kernel,
            ctx.params.mass,
            ctx.params.rho0,
        );
        let Particles { pos, rho, .. } = particles;
        let pos = &*pos;
        self.alpha.resize(n, 0.0);
        self.sparse.resize(n, false);
        let budget = ctx
            .params
            .dfsph
            .pair_cache_bytes
            .unwrap_or_else(|| auto_budget(n));
        self.pairs
            .find(n, pair_geometry(pos, ctx), budget)
            .zip(self.alpha.par_chunks_mut(BLOCK))
            .zip(rho.par_chunks_mut(BLOCK))
            .zip(self.sparse.par_chunks_mut(BLOCK))
            .zip(self.wall.blocks_mut(n))
            .enumerate()
            .for_each_init(
                PairScratch::default,
                |scratch, (b, ((((mut block, alpha), rho), sparse), mut wall))| {
                    let particles = alpha.iter_mut().zip(rho).zip(sparse);
                    for (kk, ((alpha, rho), sparse)) in particles.enumerate() {
                        let i = b * BLOCK + kk;
                        let xi = pos[i];
                        let (mut g_force, mut cross, mut neighbours) = (Vec3::ZERO, 0.0, 0.0);
                        for p in block.of(i, scratch) {
                            g_force -= p.ws * p.r;
                            cross += p.ws * p.ws * p.r.length_squared();
                            neighbours += 1.0;
                        }
                        // SPEC eq. 5 with the walls' weights, the fluid's from the pairs `of` found
                        let fluid =
                            mass * block.candidate_sum(i, scratch, |r2| k.density_w_r2(kind, r2));
                        let mut r = fluid;
                        // (M3) is WCSPH's; DFSPH's operators are exact gradients
                        let mut moment = 0.0;
                        let (mut grad, mut flux, mut contact) = (Vec3A::ZERO, 0.0, 0.0);
                        let (mut contact_grad, mut contact_flux) = (Vec3A::ZERO, 0.0);
                        for (wall, wctx) in ctx.walls.iter().zip(&walls) {
                            wall.model.add_density(i, xi, wctx, &mut r, &mut moment);
                            let (g, f) = wall.model.density_gradient(i, xi, wctx);
                            grad += g;
                            flux += f;
                            let (c, cg, cf) = wall.model.contact(i);
                            contact += c;
                            contact_grad += cg;
                            contact_flux += cf;
                        }
                        *rho = r;
                        let walls = LATTICE_NEIGHBOURS * (r - fluid) / rho0;
                        *sparse = neighbours + walls < MIN_DIVERGENCE_NEIGHBOURS;
                        let grad3 = Vec3::from(grad);
                        let denominator = (g_force + grad3).length_squared() + cross;
                        *alpha = if denominator > MIN_DENOMINATOR {
                            1.0 / denominator
                        } else {
                            0.0
                        };
                        wall.set(
                            kk,
                            Terms {
                                grad: grad3,
                                flux,
                                contact,
                                contact_grad: contact_grad.into(),
                                contact_flux,
                            },
                        );
                    }
                },
            );
    }

    /// The clamped source of `solve` at the current velocities into `self.source`; returns
    /// its mean.
    fn update_source(&mut self, particles: &Particles, ctx: &StepContext, solve: Solve, dt: f32) {
        let started = Instant::now();
        let (vel, rho) = (&particles.vel, &particles.rho);
        let rho0 = ctx.params.rho0;
        let contact_limit = CONTACT_LIMIT * rho0;
        let (wall, sparse) = (&self.wall, &self.sparse);
        self.source.resize(vel.len(), 0.0);
        self.pairs
            .blocks(pair_geometry(&particles.pos, ctx))
            .zip(self.source.par_chunks_mut(BLOCK))
            .enumerate()
            .for_each_init(PairScratch::default, |scratch, (b, (block, source))| {
                for (kk, s) in source.iter_mut().enumerate() {
                    let i = b * BLOCK + kk;
                    let vi = Vec3::from(vel[i]);
                    let mut rate = 0.0;
                    for p in block.of(i, scratch) {
                        rate -= p.ws * (vi - Vec3::from(vel[p.j as usize])).dot(p.r);
                    }
                    let terms = wall.get(i);
                    rate += Vec3A::from(terms.grad).dot(vel[i]) - terms.flux;
                    *s = match solve {
                        Solve::Divergence if sparse[i] => 0.0,
                        Solve::Divergence => rate.max(0.0),
                        Solve::Density => {
                            // (M20): C_i predicted alone, for a particle the density
                            // constraint leaves
                            let approach =
                                Vec3A::from(terms.contact_grad).dot(vel[i]) - terms.contact_flux;
                            let contact = terms.contact + dt * approach;
                            // (M18): the constraint's density is the reported one plus C_i
                            (rho[i] + terms.contact + dt * rate - rho0)
                                .max(contact - contact_limit)
                                .max(0.0)
                        }
                    };
                }
            });
        self.stage_times.source_passes += 1.0;
        self.stage_times.source_pass_seconds += started.elapsed().as_secs_f64();
    }

    /// p_i = rho_i^2 kappa_i with kappa_i dt the sum of both solves' beta_i this step: each
    /// solve's correction is the same pressure operator, so together they are the step's
    /// pressure impulse (docs/dfsph.md). Needs both solves' sums of beta as they are stored
    /// after a step.
    fn set_pressure(&self, particles: &mut Particles, dt: f32) {
        let Particles { pressure, rho, .. } = particles;
        pressure
            .par_iter_mut()
            .zip(rho.par_iter())
            .zip(self.warm_density.par_iter().zip(&self.warm_divergence))
            .with_min_len(1024)
            .for_each(|((p, &rho), (&density, &divergence))| {
                *p = rho * rho * (density / dt + divergence) / dt;
            });
    }

    /// The largest source: the most compressed particle's predicted compression (density).
    fn peak_source(&self) -> f32 {
        self.source.par_iter().copied().reduce(|| 0.0, f32::max)
    }

    /// The mean source over every particle, summed in a fixed order.
    fn mean_source(&self) -> f64 {
        let n = self.source.len().max(1);
        ordered_sum(&self.source, |&s| s as f64) / n as f64
    }

    /// v_i -= sum_j m c_ij (beta_i + beta_j) grad W_spiky + beta_i grad F_i, with `self.beta`.
    fn apply_beta(&mut self, particles: &mut Particles, ctx: &StepContext) {
        let started = Instant::now();
        let (beta, wall) = (&self.beta, &self.wall);
        self.pairs
            .blocks(pair_geometry(&particles.pos, ctx))
            .zip(particles.vel.par_chunks_mut(BLOCK))
            .enumerate()
            .for_each_init(PairScratch::default, |scratch, (b, (block, vel))| {
                for (kk, v) in vel.iter_mut().enumerate() {
                    let i = b * BLOCK + kk;
                    let bi = beta[i];
                    let mut dv = Vec3::ZERO;
                    for p in block.of(i, scratch) {
                        dv += (p.ws * (bi + beta[p.j as usize])) * p.r;
                    }
                    *v += Vec3A::from(dv) - Vec3A::from(wall.get(i).grad) * bi;
                }
            });
        self.stage_times.correction_passes += 1.0;
        self.stage_times.correction_pass_seconds += started.elapsed().as_secs_f64();
    }

    /// One of the two solves, warm-started unless its settings say not; returns its
    /// iterations and final mean source.
    fn solve(
        &mut self,
        particles: &mut Particles,
        ctx: &StepContext,
        solve: Solve,
        dt: f32,
    ) -> (u32, f64) {
        let prm = ctx.params;
        let rho0 = prm.rho0;
        let SolveSettings {
            scale,
            warm_limit,
            tolerance,
            peak_tolerance,
            min_iterations,
            stored_scale,
        } = SolveSettings::of(solve, prm, dt);
        let mut warm = std::mem::take(match solve {
            Solve::Divergence => &mut self.warm_divergence,
            Solve::Density => &mut self.warm_density,
        });
        warm.resize(particles.len(), 0.0);
        self.update_source(particles, ctx, solve, dt);
        self.beta.resize(particles.len(), 0.0);
        if let Some(limit) = warm_limit {
            self.beta
                .par_iter_mut()
                .zip(warm.par_iter_mut())
                .zip(self.source.par_iter())
                .with_min_len(1024)
                .for_each(|((beta, w), &s)| {
                    *beta = if s > 0.0 {
                        0.5 * w.min(limit) / stored_scale
                    } else {
                        0.0
                    };
                    *w = *beta; // the sum of this step's beta, from the warm start on
                });
            self.apply_beta(particles, ctx);
            self.update_source(particles, ctx, solve, dt);
        } else {
            warm.fill(0.0); // the sum of this step's beta, from zero
        }
        let mut error = self.mean_source();
        let mut iterations = 0;
        while (iterations < min_iterations
            || error > tolerance
            || peak_tolerance.is_some_and(|peak| self.peak_source() > peak))
            && iterations < prm.dfsph.max_iterations
        {
            self.beta
                .par_iter_mut()
                .zip(warm.par_iter_mut())
                .zip(self.alpha.par_iter().zip(self.source.par_iter()))
                .with_min_len(1024)
                .for_each(|((beta, w), (&a, &s))| {
                    *beta = scale * a * s;
                    *w += *beta;
                });
            self.apply_beta(particles, ctx);
            self.update_source(particles, ctx, solve, dt);
            error = self.mean_source();
            iterations += 1;
        }
        warm.iter_mut().for_each(|w| *w *= stored_scale);
        match solve {
            Solve::Divergence => self.warm_divergence = warm,
            Solve::Density => self.warm_density = warm,
        }
        (iterations, error / rho0 as f64)
    }

    /// Ends the step's `forces` phase, begun at `start`: the density solve is what the other
    /// stages leave of it; adds this step's stage times to the run's.
    fn end_stage_times(&mut self, s: &mut dyn StepStages, start: Instant) {
        let forces = start.elapsed().as_secs_f64();
        let st = &mut self.stage_times;
        st.density_solve = forces - st.divergence_solve - st.non_pressure - st.close_pairs;
        let timings = s.timings();
        timings.forces += forces;
        timings
            .dfsph
            .get_or_insert_with(DfsphStageTimes::default)
            .add(st);
        *st = DfsphStageTimes::default();
    }
}

impl PressureSolver for Dfsph {
    fn name(&self) -> &'static str {
        "dfsph"
    }

    // the pressure is implicit: speed_of_sound sets only the artificial viscosity and the
    // speed limit of the check, so raising it hides a blow-up instead of curing it
    fn unstable_run_advice(&self) -> &'static str {
        "try a smaller cfl, max_time_step or time_step (DFSPH's pressure does not depend on speed_of_sound)"
    }

    /// Densities (fluid + walls), gradient moments, the pair list and alpha.
    fn compute_densities(&mut self, particles: &mut Particles, ctx: &StepContext) {
        self.densities_and_factors(particles, ctx);
    }

    /// The non-pressure accelerations ([`non_pressure_accelerations`]). Needs
    /// [`Self::compute_densities`] of this step.
    fn compute_accelerations(&mut self, particles: &mut Particles, ctx: &StepContext) {
        self.viscous_rate = non_pressure_accelerations(&self.pairs, particles, ctx);
    }

    fn heap_bytes(&self) -> usize {
        let f = std::mem::size_of::<f32>();
        let floats = self.alpha.capacity()
            + self.source.capacity()
            + self.beta.capacity()
            + self.warm_density.capacity()
            + self.warm_divergence.capacity();
        floats * f
            + self.shift.capacity() * std::mem::size_of::<Vec3A>()
            + self.sparse.capacity()
            + self.wall.heap_bytes()
            + self.pairs.heap_bytes()
    }

    fn pair_cache_bytes(&self) -> usize {
        self.pairs.heap_bytes()
    }

    fn step(&mut self, s: &mut dyn StepStages, max_dt: f32) -> f32 {
        s.sort_particles();
        let n = s.particles_mut().len();
        self.carry_over(s.sort_order(), n);
        s.query_walls();
        let t0 = Instant::now();
        {
            let (particles, ctx) = s.split();
            self.densities_and_factors(particles, &ctx);
        }
        let t1 = Instant::now();
        s.timings().density += (t1 - t0).as_secs_f64();
        // the divergence solve runs at the last step's rule (the first step: the velocities')
        let dt_before = if self.previous_dt > 0.0 {
            self.previous_dt
        } else {
            s.particles_mut()
                .acc
                .iter_mut()
                .for_each(|a| *a = Vec3A::ZERO);
            s.cfl_time_step(0.0, 0.0)
        };
        let (div_iterations, _) = {
            let (particles, ctx) = s.split();
            self.solve(particles, &ctx, Solve::Divergence, dt_before)
        };
        let t2 = Instant::now();
        self.stage_times.divergence_solve += (t2 - t1).as_secs_f64();
        {
            let (particles, ctx) = s.split();
            self.compute_accelerations(particles, &ctx);
        }
        let t3 = Instant::now();
        self.stage_times.non_pressure += (t3 - t2).as_secs_f64();
        let rule = s.cfl_time_step(dt_before, self.viscous_rate);
        let dt = landing_step(rule, max_dt);
        if is_rounding_remainder(rule, dt) {
            // (M21): a solve over a rounding sliver would correct a full step's error at 1 / dt
            self.end_stage_times(s, t1);
            s.advance_positions(dt, &vec![Vec3A::ZERO; n]);
            return dt;
        }
        let (density_iterations, error) = {
            let (particles, ctx) = s.split();
            particles
                .vel
                .par_iter_mut()
                .zip(particles.acc.par_iter())
                .with_min_len(1024)
                .for_each(|(v, a)| *v += *a * dt);
            // the accelerations are spent: `acc` takes the close pairs' velocity change; the
            // density solve sees their shift as a velocity, so it corrects the compression the
            // shift makes within the step, and the shift leaves no velocity behind
            self.shift.resize(n, Vec3A::ZERO);
            let t4 = Instant::now();
            let Particles { pos, vel, acc, .. } = &mut *particles;
            self.stats.close_pairs += separate_close_pairs(
                &self.pairs,
                pair_geometry(pos, &ctx),
                vel,
                dt,
                MIN_PAIR_DISTANCE * ctx.params.radius,
                (&mut self.shift, acc),
            );
            self.stage_times.close_pairs += t4.elapsed().as_secs_f64();
            vel.par_iter_mut()
                .zip(acc.par_iter().zip(&self.shift))
                .with_min_len(1024)
                .for_each(|(v, (dv, s))| {
                    *v += *dv;
                    *v += *s * (1.0 / dt);
                });
            let solved = self.solve(particles, &ctx, Solve::Density, dt);
            self.set_pressure(particles, dt);
            particles
                .vel
                .par_iter_mut()
                .zip(self.shift.par_iter())
                .with_min_len(1024)
                .for_each(|(v, s)| *v += *s * (-1.0 / dt));
            solved
        };
        self.end_stage_times(s, t1);
        s.advance_positions(dt, &self.shift);
        self.previous_dt = rule;
        let st = &mut self.stats;
        st.steps += 1;
        st.density_iterations += density_iterations as u64;
        st.divergence_iterations += div_iterations as u64;
        st.sum_final_density_error += error;
        st.max_final_density_error = st.max_final_density_error.max(error);
        dt
    }

    fn solve_stats(&self) -> Option<SolveStats> {
        Some(self.stats)
    }

    fn settles_start(&self, params: &Params) -> bool {
        params.dfsph.settle_start
    }

    fn end_settling(&mut self, passes: u32, seconds: f64) {
        self.warm_density.fill(0.0);
        self.warm_divergence.fill(0.0);
        self.previous_dt = 0.0;
        self.stats = SolveStats {
            settling_passes: passes,
            settling_seconds: seconds,
            ..SolveStats::default()
        };
    }

    fn carried_state(&self) -> Option<CarriedState> {
        Some(CarriedState {
            previous_dt: self.previous_dt,
            stats: self.stats,
            arrays: vec![self.warm_density.clone(), self.warm_divergence.clone()],
        })
    }

    fn restore_carried_state(&mut self, state: CarriedState) {
        self.previous_dt = state.previous_dt;
        self.stats = state.stats;
        if let Ok([density, divergence]) = <[Vec<f32>; 2]>::try_from(state.arrays) {
            (self.warm_density, self.warm_divergence) = (density, divergence);
        }
    }
}

/// What the step's pairs are found and computed from.
pub(super) fn pair_geometry<'a>(pos: &'a [Vec3A], ctx: &StepContext<'a>) -> PairGeometry<'a> {
    PairGeometry {
        pos,
        grid: ctx.grid,
        h: ctx.params.h,
        kernels: *ctx.kernels,
        kernel: ctx.params.density_kernel,
        mass: ctx.params.mass,
    }
}
