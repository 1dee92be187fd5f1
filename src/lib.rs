//! polywall: SPH fluid simulation with reconstructed polygon walls (see SPEC.md).
//!
//! Where things are: `kernels` (Müller 2003 kernels), `grid` (neighbour search), `solver`
//! (WCSPH step and no-penetration guard), `motion` (rigid wall motion: pose and wall velocity),
//! `particle_wall` (the boundary-particle baseline), `wall` (meshes, topology, voxelizer, plane
//! reconstruction, wall weights, query), `scene` (scene files), `setup` (scene -> solver),
//! `run` (time loop, frames, summary), `io` (PLY frames), `wall_export` (wall meshes and
//! per-frame wall transforms, `walls.json`), `render` (PNG pictures, plots), `experiment`
//! (the wall-model comparisons), `bench` (the dam-break benchmark).
pub mod bench;
pub mod experiment;
pub mod grid;
pub mod io;
pub mod kernels;
pub mod motion;
pub mod output;
pub mod particle_wall;
pub mod render;
pub mod run;
pub mod scene;
pub mod setup;
pub mod solver;
pub mod wall;
pub mod wall_export;
