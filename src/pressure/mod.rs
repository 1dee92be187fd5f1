//! Pressure solvers: one file per method behind [`PressureSolver`] (SPlisHSPlasH's `TimeStep`,
//! salva's `PressureSolver`). A solver computes the densities and the accelerations of the
//! fluid particles; the step around it (neighbour search, wall sampling, time step,
//! integration, guard) is the solver's (`src/solver.rs`). Walls enter only through
//! [`crate::boundary::BoundaryModel`].
//!
//! - [`wcsph::Wcsph`]: weakly compressible SPH with the Tait equation (SPEC sec. 2-3).

pub mod wcsph;

use crate::boundary::Wall;
use crate::motion::WallPose;
use crate::sph::kernels::Kernels;
use crate::sph::neighbours::NeighbourGrid;
use crate::sph::params::Params;
use crate::sph::particles::Particles;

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

pub trait PressureSolver: Send + Sync {
    /// The method's name as the scene file spells it.
    fn name(&self) -> &'static str;

    /// Densities and pressures (and the method's own per-particle factors) of `particles` in
    /// the grid's current order.
    fn compute_densities(&mut self, particles: &mut Particles, ctx: &StepContext);

    /// Accelerations from the pressure and non-pressure forces, gravity included.
    fn compute_accelerations(&mut self, particles: &mut Particles, ctx: &StepContext);

    /// Heap bytes of the solver's per-particle buffers.
    fn heap_bytes(&self) -> usize;
}
