//! What a run writes: PLY frames ([`frames`]), the wall meshes and their per-frame poses
//! ([`walls`]), `run.json` ([`run_record`]), files written whole ([`atomic`]), VTK XML for ParaView ([`vtk`], with `.pvd`
//! collections from [`pvd`]), Houdini's classic binary geometry ([`bgeo`]), surface
//! reconstruction of the fluid with splashsurf ([`surface`]), rigid posing of wall meshes per
//! frame ([`pose`]) and the Z-up / Y-up choice every new writer takes ([`up_axis`]); [`series`]
//! writes a run's frames in the formats `[output]` asks for.
//!
//! The format writers take plain slices ([`fields`]), not the solver's types, so the run loop,
//! `render` and the tests can all feed them.

pub mod atomic;
pub mod bgeo;
pub mod fields;
pub mod frames;
pub mod pose;
pub mod pvd;
pub mod run_record;
pub mod run_surfaces;
pub mod series;
pub mod surface;
pub mod up_axis;
pub mod vtk;
pub mod walls;
