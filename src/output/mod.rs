//! Output formats beside the PLY frames of `io`: VTK XML for ParaView (`vtk`, with `.pvd`
//! collections from `pvd`), Houdini's classic binary geometry (`bgeo`), surface reconstruction
//! of the fluid with splashsurf (`surface`), rigid posing of wall meshes per frame (`pose`) and
//! the Z-up / Y-up choice every writer takes (`up_axis`).
//!
//! Nothing here knows the solver's types: every writer takes plain slices (`fields`), so the
//! run loop, `render` and the tests can all feed them.
pub mod bgeo;
pub mod fields;
pub mod pose;
pub mod pvd;
pub mod surface;
pub mod up_axis;
pub mod vtk;
