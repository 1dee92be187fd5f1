//! Pressure solvers: one file per method behind [`PressureSolver`] (SPlisHSPlasH's `TimeStep`,
//! salva's `PressureSolver`). A solver computes the densities and the accelerations of the
//! fluid particles; the step around it (neighbour search, wall sampling, time step,
//! integration, guard) is the solver's (`src/solver.rs`). Walls enter only through
//! [`crate::boundary::BoundaryModel`].
//!
//! - [`wcsph::Wcsph`]: weakly compressible SPH with the Tait equation (SPEC sec. 2-3);
//! - [`dfsph::Dfsph`]: divergence-free SPH (Bender & Koschier 2015/2017), which drives the
//!   step's stages itself ([`PressureSolver::step`]).
//!
//! A solver that keeps the default [`PressureSolver::step`] runs the stages in the order of
//! `src/solver.rs`: neighbour search, wall query, densities, accelerations, time step,
//! integration and guard.

mod close_pairs;
pub mod dfsph;
mod non_pressure;
mod solve_settings;
mod wall_terms;
pub mod wcsph;

use std::time::Instant;

use glam::Vec3A;
use serde::{Deserialize, Serialize};

use crate::boundary::{Wall, WallContext};
use crate::motion::WallPose;
use crate::sph::kernels::Kernels;
use crate::sph::neighbours::NeighbourGrid;
use crate::sph::params::Params;
use crate::sph::particles::Particles;
use crate::sph::timings::PhaseTimes;

/// What an iterative solver did over a run (none for WCSPH).
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct SolveStats {
    /// Steps solved.
    pub steps: u64,
    /// Iterations of the constant-density solve, summed over the steps.
    pub density_iterations: u64,
    /// Iterations of the divergence-free solve, summed over the steps.
    pub divergence_iterations: u64,
    /// The mean predicted compression (rho*/rho0 - 1, where positive) each constant-density
    /// solve ended with, summed over the steps.
    pub sum_final_density_error: f64,
    /// The largest of those.
    pub max_final_density_error: f64,
    /// Close pairs separated ([`close_pairs`]), summed over the steps.
    #[serde(default)]
    pub close_pairs: u64,
    /// Passes that settled the start lattice before the first step (docs/method.md (M24)),
    /// and their wall-clock seconds (the phase timings are the steps' alone).
    #[serde(default)]
    pub settling_passes: u32,
    #[serde(default)]
    pub settling_seconds: f64,
}

/// What a solver carries from one step to the next besides the particles (DFSPH: its warm
/// starts and last step), so that a run resumed from a checkpoint goes on as if never stopped.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct CarriedState {
    pub previous_dt: f32,
    pub stats: SolveStats,
    /// Per-particle arrays in the particles' current order; a checkpoint writes them apart from
    /// its JSON header.
    #[serde(skip)]
    pub arrays: Vec<Vec<f32>>,
}

/// What a pressure solver reads besides the particles: the constants, the kernels, the
/// neighbour grid the particles were just sorted into, and the walls with their poses.
pub struct StepContext<'a> {
    pub params: &'a Params,
    pub kernels: &'a Kernels,
    pub grid: &'a NeighbourGrid,
    pub walls: &'a [Wall],
    /// Each wall's pose this step (`None`: static).
    pub poses: &'a [Option<WallPose>],
}

impl StepContext<'_> {
    /// What each wall's boundary model needs this step, in the walls' order.
    pub fn wall_contexts(&self) -> Vec<WallContext<'_>> {
        self.walls
            .iter()
            .zip(self.poses)
            .map(|(wall, pose)| WallContext {
                pose: pose.as_ref(),
                slip: wall.slip,
                params: self.params,
                kernels: self.kernels,
            })
            .collect()
    }
}

/// The step's shared stages a pressure solver drives in its own order (the solver,
/// `src/solver.rs`, implements them): the pressure solver never sees the solver's type, so
/// the two files do not import each other.
pub trait StepStages {
    /// Sorts the particles into the neighbour grid (every per-particle array reordered).
    fn sort_particles(&mut self);
    /// The permutation the last sort applied (`new[i] = old[order[i]]`).
    fn sort_order(&self) -> &[u32];
    /// Each wall's pose at the start of the step, then what the particles see of it.
    fn query_walls(&mut self);
    /// The particles and, borrowed beside them, what a pressure solver reads.
    fn split(&mut self) -> (&mut Particles, StepContext<'_>);
    fn particles_mut(&mut self) -> &mut Particles;
    /// The explicit stable step of docs/method.md (M8) (or the fixed one).
    fn time_step(&self) -> f32;
    /// The CFL rule of an implicit solver: cfl 2r / v_max, v_max from v + a `previous_dt`,
    /// within the viscous bound of `viscous_rate` (docs/method.md (M22); 0: none).
    fn cfl_time_step(&self, previous_dt: f32, viscous_rate: f32) -> f32;
    /// Symplectic Euler, then the guard.
    fn integrate(&mut self, dt: f32);
    /// Positions from the (already corrected) velocities, each moved by its `shift` besides,
    /// then the guard.
    fn advance_positions(&mut self, dt: f32, shift: &[Vec3A]);
    fn timings(&mut self) -> &mut PhaseTimes;
}

pub trait PressureSolver: Send + Sync {
    /// The method's name as the scene file spells it.
    fn name(&self) -> &'static str;

    /// What a user may change when a run of this method blows up: the scene keys its step
    /// and stiffness depend on.
    fn unstable_run_advice(&self) -> &'static str;

    /// Densities and pressures (and the method's own per-particle factors) of `particles` in
    /// the grid's current order.
    fn compute_densities(&mut self, particles: &mut Particles, ctx: &StepContext);

    /// Accelerations from the pressure and non-pressure forces, gravity included.
    fn compute_accelerations(&mut self, particles: &mut Particles, ctx: &StepContext);

    /// Heap bytes of the solver's per-particle buffers.
    fn heap_bytes(&self) -> usize;

    /// Of [`Self::heap_bytes`], those of a cache of neighbour pairs ([`crate::sph::pairs`]).
    fn pair_cache_bytes(&self) -> usize {
        0
    }

    /// What the solver carries between steps (`None`: nothing, as WCSPH).
    fn carried_state(&self) -> Option<CarriedState> {
        None
    }

    /// Takes back what [`Self::carried_state`] gave, for the particles as they were then.
    fn restore_carried_state(&mut self, _state: CarriedState) {}

    /// One step of at most `max_dt` seconds through the solver's stages (the
    /// [`StepStages`]); returns the step taken. The default is the explicit
    /// step: neighbour search, wall query, [`Self::compute_densities`],
    /// [`Self::compute_accelerations`], the (M8) step, symplectic Euler and the guard.
    fn step(&mut self, s: &mut dyn StepStages, max_dt: f32) -> f32 {
        s.sort_particles();
        s.query_walls();
        let t2 = Instant::now();
        let (particles, ctx) = s.split();
        self.compute_densities(particles, &ctx);
        let t3 = Instant::now();
        self.compute_accelerations(particles, &ctx);
        let t4 = Instant::now();
        s.timings().density += (t3 - t2).as_secs_f64();
        s.timings().forces += (t4 - t3).as_secs_f64();
        let dt = s.time_step().min(max_dt);
        s.integrate(dt);
        dt
    }

    /// Whether a run starts by settling its start lattice (docs/method.md (M24)).
    fn settles_start(&self, _params: &Params) -> bool {
        false
    }

    /// Forgets what the settling passes left (warm starts, last step, statistics) and keeps
    /// their count and seconds.
    fn end_settling(&mut self, _passes: u32, _seconds: f64) {}

    /// Iterations and final errors of an iterative solver; `None` for an explicit one.
    fn solve_stats(&self) -> Option<SolveStats> {
        None
    }
}
