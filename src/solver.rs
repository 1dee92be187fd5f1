//! One simulation step as named, timed stages (SPEC sec. 2, 3, 8; rapier's pipeline):
//!
//! 1. `neighbour_search`: sort the particles into the neighbour grid and reorder every
//!    per-particle array along its Z-curve;
//! 2. `wall_query`: each wall's boundary model samples what the particles see of it (a moving
//!    wall in its body frame at its pose at the start of the step, SPEC sec. 7);
//! 3. `density`: the pressure solver's densities (fluid + walls);
//! 4. `forces`: the pressure solver's accelerations (fluid + walls);
//! 5. `integration`: the time step (docs/method.md (M8)), symplectic Euler, then the
//!    no-penetration guard ([`crate::boundary::guard`]).
//!
//! That order is the default of [`PressureSolver::step`]; a solver that needs another one
//! (DFSPH: densities, divergence-free solve, non-pressure forces, CFL step, constant-density
//! solve, positions) calls the stage methods below in its own order. The stages time
//! themselves; the solver adds its own passes to `density` and `forces`.
//!
//! A solver that asks for it ([`PressureSolver::settles_start`]) first settles the start
//! lattice: docs/method.md (M24), [`Solver::settle_start`].

use std::time::Instant;

use glam::Vec3A;
use rayon::prelude::*;

use crate::boundary::guard::{guard, GuardHits};
use crate::boundary::{FluidParticle, Wall};
use crate::motion::WallPose;
use crate::pressure::{CarriedState, PressureSolver, SolveStats, StepContext, StepStages};
use crate::sph::kernels::Kernels;
use crate::sph::neighbours::{permute, permute_bits, NeighbourGrid};
use crate::sph::params::Params;
use crate::sph::particles::Particles;
use crate::sph::time_step::{cfl_time_step, stable_time_step};
use crate::sph::timings::PhaseTimes;

/// Most passes that settle the start lattice (docs/method.md (M24)).
const MAX_SETTLING_PASSES: u32 = 50;
/// A settling pass that moves no particle by more than this fraction of r ends the settling.
const SETTLED_DISPLACEMENT: f32 = 1e-3;

pub struct Solver {
    pub params: Params,
    kernels: Kernels,
    pub particles: Particles,
    pub walls: Vec<Wall>,
    /// Taken out while it runs its step (it drives the stages of `self`).
    pressure_solver: Option<Box<dyn PressureSolver>>,
    grid: NeighbourGrid,
    /// Each wall's pose at `time` (None: static), refreshed at the start of every step.
    poses: Vec<Option<WallPose>>,
    /// The neighbour grid's cell of each particle during its build, then the reorder scratch
    /// of the 4-byte arrays (one buffer for both: the cells are dead once the order is known).
    scratch_u: Vec<u32>,
    /// Particles the last integration moved: the first this many entries of `particles.acc`
    /// are their start positions.
    moved: usize,
    pub time: f64,
    pub steps: u64,
    pub timings: PhaseTimes,
    /// Particle corrections the guard made this run.
    pub guard_hits: GuardHits,
    /// While the start lattice settles: the walls stand still at their start poses.
    settling: bool,
}

impl Solver {
    pub fn new(
        params: Params,
        mut particles: Particles,
        walls: Vec<Wall>,
        pressure_solver: Box<dyn PressureSolver>,
    ) -> Self {
        // the fill pushed particle by particle: up to half of each array is growth slack
        particles.shrink_to_fit();
        let poses = walls.iter().map(|w| w.pose(0.0)).collect();
        Self {
            kernels: Kernels::new(params.h),
            grid: NeighbourGrid::new(params.h),
            params,
            particles,
            walls,
            pressure_solver: Some(pressure_solver),
            poses,
            scratch_u: Vec::new(),
            moved: 0,
            time: 0.0,
            steps: 0,
            timings: PhaseTimes::default(),
            guard_hits: GuardHits::default(),
            settling: false,
        }
    }

    /// Advances by one step of at most `max_dt` seconds; returns the step taken. The first
    /// step of a run settles the start lattice first, where the solver asks for it.
    pub fn step(&mut self, max_dt: f32) -> f32 {
        if self.steps == 0 && self.solver_ref().settles_start(&self.params) {
            self.settle_start();
        }
        self.advance(max_dt)
    }

    /// docs/method.md (M24): passes of the pressure solver at rest (no gravity, the walls
    /// still, each particle's velocity zeroed before each pass) that move the start lattice
    /// until it meets the density constraint, so that the first step does not turn the
    /// lattice's compression at the walls into velocity (of order the compression times
    /// 2r / dt: its energy would grow as 1 / dt^2). The passes leave the clock, the step
    /// count, the phase timings, the solver's warm starts and statistics as at the start and
    /// the velocities as given; the solver's statistics keep the passes and their seconds, the
    /// guard's counts any push the passes made.
    fn settle_start(&mut self) {
        let (timings, started) = (self.timings, Instant::now());
        let (gravity, fixed_dt) = (self.params.gravity, self.params.fixed_dt);
        let dt = self.params.dfsph.max_time_step;
        self.params.gravity = Vec3A::ZERO;
        self.params.fixed_dt = Some(dt);
        self.settling = true;
        // the passes reorder the particles: what is kept goes by particle id
        let ids = self.particles.next_id() as usize;
        let by_id = |p: &Particles, values: &[Vec3A]| {
            let mut kept = vec![Vec3A::ZERO; ids];
            for (&id, &x) in p.id.iter().zip(values) {
                kept[id as usize] = x;
            }
            kept
        };
        let start_vel = by_id(&self.particles, &self.particles.vel);
        let tolerance = SETTLED_DISPLACEMENT * self.params.radius;
        let mut passes = 0;
        while passes < MAX_SETTLING_PASSES {
            let before = by_id(&self.particles, &self.particles.pos);
            self.particles.vel.fill(Vec3A::ZERO);
            self.advance(dt);
            self.time = 0.0;
            passes += 1;
            let p = &mut self.particles;
            let moved = p
                .pos
                .par_iter()
                .zip(&p.id)
                .map(|(x, &id)| x.distance(before[id as usize]))
                .map(|d| if d.is_nan() { f32::INFINITY } else { d })
                .reduce(|| 0.0, f32::max);
            // a pass that moves nothing beyond the tolerance is taken back (a lattice that
            // meets the constraint starts exactly as laid), and so is one that moves a particle
            // by r or more (or to NaN): a settling pass moves the lattice by a fraction of
            // its compression times 2r, so the solve has diverged, and the run's own checks
            // judge its first steps
            if moved <= tolerance || moved >= self.params.radius {
                for (x, &id) in p.pos.iter_mut().zip(&p.id) {
                    *x = before[id as usize];
                }
                break;
            }
        }
        for (&id, v) in self.particles.id.iter().zip(&mut self.particles.vel) {
            *v = start_vel[id as usize];
        }
        (self.params.gravity, self.params.fixed_dt) = (gravity, fixed_dt);
        self.settling = false;
        self.steps = 0;
        self.timings = timings;
        self.pressure_solver
            .as_deref_mut()
            .expect("not inside a step")
            .end_settling(passes, started.elapsed().as_secs_f64());
    }

    fn advance(&mut self, max_dt: f32) -> f32 {
        let mut pressure_solver = self.pressure_solver.take().expect("not inside a step");
        let dt = pressure_solver.step(self, max_dt);
        self.pressure_solver = Some(pressure_solver);
        self.time += dt as f64;
        self.steps += 1;
        dt
    }

    /// An upper bound of every wall point's speed until now.
    fn wall_speed(&self) -> f32 {
        self.walls
            .iter()
            .map(|w| w.max_speed(self.time) as f32)
            .fold(0.0, f32::max)
    }

    /// Moves the particles by `step`, which must leave each particle's start position in its
    /// `acc` slot (the accelerations are dead once the velocities are updated: one buffer for
    /// both), then guards them; timed as the `integration` stage.
    fn move_and_guard(&mut self, dt: f32, step: impl FnOnce(&mut Particles)) {
        let t0 = Instant::now();
        step(&mut self.particles);
        self.moved = self.particles.len();
        self.guard_step(dt);
        self.timings.integration += t0.elapsed().as_secs_f64();
    }

    /// The no-penetration guard over the step from the start positions (in `acc`) to the
    /// current positions.
    fn guard_step(&mut self, dt: f32) {
        // while settling the walls stay at their start poses
        let end = if self.settling { 0.0 } else { dt as f64 };
        let new_poses: Vec<Option<WallPose>> = self
            .walls
            .iter()
            .map(|w| pose(w, self.time + end, self.settling))
            .collect();
        let p = &mut self.particles;
        let hits = guard(
            (&mut p.pos, &mut p.vel),
            &p.acc,
            &self.walls,
            (&self.poses, &new_poses),
            self.params.wall_gap,
            self.params.h,
        );
        self.guard_hits = self.guard_hits + hits;
    }

    /// Density of every particle from the last step (for statistics).
    pub fn densities(&self) -> &[f32] {
        &self.particles.rho
    }

    /// Adds particles (emitters); they take part from the next step on.
    pub fn add_particle(&mut self, pos: Vec3A, vel: Vec3A) {
        let rho0 = self.params.rho0;
        self.particles.push(pos, vel, rho0);
    }

    /// The pressure solver's name.
    pub fn pressure_solver_name(&self) -> &'static str {
        self.solver_ref().name()
    }

    /// What to change when a run of the pressure solver blows up.
    pub fn unstable_run_advice(&self) -> &'static str {
        self.solver_ref().unstable_run_advice()
    }

    /// Iterations and final errors of an iterative pressure solver (`None` for WCSPH).
    pub fn solve_stats(&self) -> Option<SolveStats> {
        self.solver_ref().solve_stats()
    }

    /// What the pressure solver carries between steps, for a checkpoint.
    pub fn carried_state(&self) -> Option<CarriedState> {
        self.solver_ref().carried_state()
    }

    /// Restores what [`Self::carried_state`] gave, with the particles it was taken with.
    pub fn restore_carried_state(&mut self, state: CarriedState) {
        self.pressure_solver
            .as_deref_mut()
            .expect("not inside a step")
            .restore_carried_state(state);
    }

    fn solver_ref(&self) -> &dyn PressureSolver {
        self.pressure_solver.as_deref().expect("not inside a step")
    }

    /// Heap bytes of the neighbour grid.
    pub fn grid_bytes(&self) -> usize {
        self.grid.heap_bytes()
    }

    /// Heap bytes of the per-particle step buffers: the grid's cells and reorder scratch, the
    /// pressure solver's and the boundary models' arrays (the guard's start positions share
    /// the particles' accelerations).
    pub fn buffer_bytes(&self) -> usize {
        self.scratch_u.capacity() * std::mem::size_of::<u32>()
            + self.solver_ref().heap_bytes()
            + self
                .walls
                .iter()
                .map(|w| w.model.heap_bytes())
                .sum::<usize>()
    }

    /// Of [`Self::buffer_bytes`], those of the pressure solver's cache of neighbour pairs.
    pub fn pair_cache_bytes(&self) -> usize {
        self.solver_ref().pair_cache_bytes()
    }

    /// The total force each wall exerted on the fluid in the last step, in the walls' order:
    /// the sum over particles of m times that wall's acceleration (its pressure and friction
    /// terms), from the step's wall samples, densities and pressures at the positions the step
    /// started from (the velocities are the current ones). For the explicit solver's wall
    /// terms (WCSPH); zero before the first step, and particles emitted since are left out.
    pub fn wall_forces(&self) -> Vec<Vec3A> {
        let ctx = StepContext {
            params: &self.params,
            kernels: &self.kernels,
            grid: &self.grid,
            walls: &self.walls,
            poses: &self.poses,
        };
        let p = &self.particles;
        let n = if self.steps == 0 { 0 } else { self.moved };
        let m = self.params.mass;
        self.walls
            .iter()
            .zip(ctx.wall_contexts())
            .map(|(wall, wctx)| {
                (0..n)
                    .map(|i| {
                        let particle = FluidParticle {
                            x: p.acc[i], // the start position
                            v: p.vel[i],
                            p: p.pressure[i],
                            rho: p.rho[i],
                        };
                        let mut a = Vec3A::ZERO;
                        wall.model.add_acceleration(i, &particle, &wctx, &mut a);
                        a * m
                    })
                    .sum()
            })
            .collect()
    }
}

/// `wall`'s pose at `time` (None: static), standing still while the start settles.
fn pose(wall: &Wall, time: f64, settling: bool) -> Option<WallPose> {
    wall.pose(time)
        .map(|p| if settling { p.at_rest() } else { p })
}

impl StepStages for Solver {
    /// The particles (mutable) and what a pressure solver reads besides them.
    fn split(&mut self) -> (&mut Particles, StepContext<'_>) {
        let ctx = StepContext {
            params: &self.params,
            kernels: &self.kernels,
            grid: &self.grid,
            walls: &self.walls,
            poses: &self.poses,
        };
        (&mut self.particles, ctx)
    }
    /// Stage `neighbour_search`: sorts the particles into the grid and reorders every
    /// per-particle array along its Z-curve.
    fn sort_particles(&mut self) {
        let t0 = Instant::now();
        self.grid
            .build_with_cells(&self.particles.pos, &mut self.scratch_u);
        let order = self.grid.order();
        let p = &mut self.particles;
        // acc is recomputed every step (until the integration it holds the last step's start
        // positions), so it needs no reorder, only the right length, and is the vectors'
        // reorder scratch
        permute(&mut p.pos, &mut p.acc, order);
        permute(&mut p.vel, &mut p.acc, order);
        permute_bits(&mut p.rho, &mut self.scratch_u, order);
        permute_bits(&mut p.pressure, &mut self.scratch_u, order);
        permute(&mut p.id, &mut self.scratch_u, order);
        p.acc.resize(p.pos.len(), Vec3A::ZERO);
        self.timings.neighbour_search += t0.elapsed().as_secs_f64();
    }
    /// The order the last [`Self::sort_particles`] applied (`new[i] = old[order[i]]`), for a
    /// solver's own per-particle arrays that carry over between steps.
    fn sort_order(&self) -> &[u32] {
        self.grid.order()
    }
    /// Each wall's pose at the start of the step, then what the particles see of it.
    /// Stage `wall_query`.
    fn query_walls(&mut self) {
        let t0 = Instant::now();
        let time = self.time;
        let settling = self.settling;
        for (pose, wall) in self.poses.iter_mut().zip(&mut self.walls) {
            *pose = self::pose(wall, time, settling);
            let Wall {
                model, boundary, ..
            } = wall;
            model.sample(boundary, &self.particles.pos, pose.as_ref(), &self.params);
        }
        self.timings.wall_query += t0.elapsed().as_secs_f64();
    }
    /// The stable step of docs/method.md (M8) (or the fixed one), moving walls included.
    fn time_step(&self) -> f32 {
        stable_time_step(&self.params, &self.particles, self.wall_speed())
    }
    /// DFSPH's step rule: cfl 2r / max |v + a dt_prev| (moving walls' speeds included),
    /// at most `max_time_step` and the viscous bound (M22) (or the fixed step).
    fn cfl_time_step(&self, previous_dt: f32, viscous_rate: f32) -> f32 {
        cfl_time_step(
            &self.params,
            &self.particles,
            self.wall_speed(),
            previous_dt,
            viscous_rate,
        )
    }
    /// Stage `integration`: symplectic Euler, then the no-penetration guard of SPEC sec. 8.
    fn integrate(&mut self, dt: f32) {
        self.move_and_guard(dt, |part| {
            part.vel
                .par_iter_mut()
                .zip(part.pos.par_iter_mut())
                .zip(part.acc.par_iter_mut())
                .with_min_len(1024)
                .for_each(|((v, x), a)| {
                    *v += *a * dt;
                    *a = *x; // the start position, for the guard
                    *x += *v * dt;
                });
        });
    }
    /// Stage `integration` for a solver that updated the velocities itself: x += v dt + shift,
    /// then the guard.
    fn advance_positions(&mut self, dt: f32, shift: &[Vec3A]) {
        self.move_and_guard(dt, |part| {
            part.pos
                .par_iter_mut()
                .zip(part.vel.par_iter())
                .zip(part.acc.par_iter_mut().zip(shift))
                .with_min_len(1024)
                .for_each(|((x, v), (a, s))| {
                    *a = *x; // the start position, for the guard
                    *x += *v * dt + *s;
                });
        });
    }

    fn particles_mut(&mut self) -> &mut Particles {
        &mut self.particles
    }

    fn timings(&mut self) -> &mut PhaseTimes {
        &mut self.timings
    }
}
