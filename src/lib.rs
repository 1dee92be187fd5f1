//! polywall: SPH fluid simulation with reconstructed polygon walls (see SPEC.md).
//!
//! Where things are: `kernels` (Müller 2003 kernels), `motion` (rigid wall
//! motion: pose and wall velocity), `grid` (neighbour search), `solver`
//! (WCSPH step and no-penetration guard), `wall` (meshes, topology, voxelizer, plane
//! reconstruction, wall weights, query), `scene` (scene files), `setup` (scene -> solver),
//! `run` (time loop, frames, summary), `io` (PLY frames), `wall_export`
//! (wall meshes and per-frame wall transforms, `walls.json`).
pub mod grid;
pub mod io;
pub mod kernels;
pub mod motion;
pub mod run;
pub mod scene;
pub mod setup;
pub mod solver;
pub mod wall;
pub mod wall_export;
