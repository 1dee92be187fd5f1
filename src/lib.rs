//! polywall: SPH fluid simulation with reconstructed polygon walls (docs/method.md).
//!
//! Where things are:
//! - `sph`: the SPH core (kernels, neighbour search, particles, resolution, parameters,
//!   equation of state, time-step limits, phase timings);
//! - `pressure`: the pressure solvers behind one trait (`wcsph`, `dfsph`);
//! - `boundary`: the walls as the solver sees them: the `Wall` type, the boundary-model trait
//!   with the reconstructed polygon wall and the particle wall (Akinci 2012), the guard;
//! - `wall`: wall geometry (meshes, topology, voxelizer, planes, discrete boundary, weights);
//! - `solver`: one step as named, timed stages; `motion`: rigid wall motion;
//! - `scene` (scene files) and `world` (scene -> simulation, emitters);
//! - `run` (time loop and progress), `output` (frames, walls, summary);
//! - `render` (PNG pictures, plots), `experiment` (wall-model comparisons), `bench` (speed and
//!   memory per step) and `time_to_solution` (wall time to a second of the dam break).
//!
//! A step's loops run on rayon's global pool, and `Simulation::step` runs on one of its
//! threads wherever it is called from (from outside, each loop would wake a worker and wait,
//! a fifth of a one-thread step: docs/performance.md).
pub mod bench;
pub mod boundary;
pub mod experiment;
pub mod motion;
pub mod output;
pub mod pressure;
pub mod render;
pub mod run;
pub mod scene;
pub mod solver;
pub mod sph;
pub mod time_to_solution;
pub mod wall;
pub mod world;
