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

use std::time::Instant;

use glam::Vec3A;
use rayon::prelude::*;

use crate::boundary::guard::{guard, GuardHits};
use crate::boundary::Wall;
use crate::motion::WallPose;
use crate::pressure::{PressureSolver, StepContext};
use crate::sph::kernels::Kernels;
use crate::sph::neighbours::{permute, NeighbourGrid};
use crate::sph::params::Params;
use crate::sph::particles::Particles;
use crate::sph::time_step::stable_time_step;
use crate::sph::timings::PhaseTimes;

pub struct Solver {
    pub params: Params,
    kernels: Kernels,
    pub particles: Particles,
    pub walls: Vec<Wall>,
    pressure_solver: Box<dyn PressureSolver>,
    grid: NeighbourGrid,
    /// Each wall's pose at `time` (None: static), refreshed at the start of every step.
    poses: Vec<Option<WallPose>>,
    scratch_v3: Vec<Vec3A>,
    scratch_f: Vec<f32>,
    scratch_u: Vec<u32>,
    /// Positions at the start of the step, for the exact crossing guard.
    old_pos: Vec<Vec3A>,
    pub time: f64,
    pub steps: u64,
    pub timings: PhaseTimes,
    /// Particle corrections the guard made this run.
    pub guard_hits: GuardHits,
}

impl Solver {
    pub fn new(
        params: Params,
        particles: Particles,
        walls: Vec<Wall>,
        pressure_solver: Box<dyn PressureSolver>,
    ) -> Self {
        let poses = walls.iter().map(|w| w.pose(0.0)).collect();
        Self {
            kernels: Kernels::new(params.h),
            grid: NeighbourGrid::new(params.h),
            params,
            particles,
            walls,
            pressure_solver,
            poses,
            scratch_v3: Vec::new(),
            scratch_f: Vec::new(),
            scratch_u: Vec::new(),
            old_pos: Vec::new(),
            time: 0.0,
            steps: 0,
            timings: PhaseTimes::default(),
            guard_hits: GuardHits::default(),
        }
    }

    /// Advances by one step of at most `max_dt` seconds; returns the step taken.
    pub fn step(&mut self, max_dt: f32) -> f32 {
        let t0 = Instant::now();
        self.sort_particles();
        let t1 = Instant::now();
        self.query_walls();
        let t2 = Instant::now();
        let ctx = StepContext {
            params: &self.params,
            kernels: &self.kernels,
            grid: &self.grid,
            walls: &self.walls,
            poses: &self.poses,
        };
        self.pressure_solver
            .compute_densities(&mut self.particles, &ctx);
        let t3 = Instant::now();
        self.pressure_solver
            .compute_accelerations(&mut self.particles, &ctx);
        let t4 = Instant::now();
        let dt = self.time_step().min(max_dt);
        self.integrate(dt);
        let t5 = Instant::now();
        self.timings.neighbour_search += (t1 - t0).as_secs_f64();
        self.timings.wall_query += (t2 - t1).as_secs_f64();
        self.timings.density += (t3 - t2).as_secs_f64();
        self.timings.forces += (t4 - t3).as_secs_f64();
        self.timings.integration += (t5 - t4).as_secs_f64();
        self.time += dt as f64;
        self.steps += 1;
        dt
    }

    fn sort_particles(&mut self) {
        self.grid.build(&self.particles.pos);
        let order = self.grid.order();
        let p = &mut self.particles;
        permute(&mut p.pos, &mut self.scratch_v3, order);
        permute(&mut p.vel, &mut self.scratch_v3, order);
        permute(&mut p.rho, &mut self.scratch_f, order);
        permute(&mut p.pressure, &mut self.scratch_f, order);
        permute(&mut p.id, &mut self.scratch_u, order);
        // acc is recomputed every step and needs no reorder, only the right length.
        p.acc.resize(p.pos.len(), Vec3A::ZERO);
    }

    /// Each wall's pose at the start of the step, then what the particles see of it.
    fn query_walls(&mut self) {
        let time = self.time;
        for (pose, wall) in self.poses.iter_mut().zip(&mut self.walls) {
            *pose = wall.pose(time);
            let Wall {
                model, boundary, ..
            } = wall;
            model.sample(boundary, &self.particles.pos, pose.as_ref(), &self.params);
        }
    }

    /// The stable step of docs/method.md (M8) (or the fixed one), moving walls included.
    pub fn time_step(&self) -> f32 {
        let wall_speed = self
            .walls
            .iter()
            .map(|w| w.max_speed(self.time) as f32)
            .fold(0.0, f32::max);
        stable_time_step(&self.params, &self.particles, wall_speed)
    }

    /// Symplectic Euler, then the no-penetration guard of SPEC sec. 8.
    fn integrate(&mut self, dt: f32) {
        let part = &mut self.particles;
        self.old_pos.clear();
        self.old_pos.extend_from_slice(&part.pos);
        part.vel
            .par_iter_mut()
            .zip(part.pos.par_iter_mut())
            .zip(part.acc.par_iter())
            .with_min_len(1024)
            .for_each(|((v, x), a)| {
                *v += *a * dt;
                *x += *v * dt;
            });
        let new_poses: Vec<Option<WallPose>> = self
            .walls
            .iter()
            .map(|w| w.pose(self.time + dt as f64))
            .collect();
        let hits = guard(
            &mut self.particles,
            &self.old_pos,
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
        self.pressure_solver.name()
    }

    /// Heap bytes of the pressure solver's and the boundary models' per-particle buffers.
    pub fn buffer_bytes(&self) -> usize {
        self.pressure_solver.heap_bytes()
            + self
                .walls
                .iter()
                .map(|w| w.model.heap_bytes())
                .sum::<usize>()
    }
}
