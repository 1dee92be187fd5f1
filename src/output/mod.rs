//! What a run writes: PLY frames ([`frames`]), the wall meshes and their per-frame poses
//! ([`walls`]) and `summary.json` ([`summary`]).

pub mod frames;
pub mod summary;
pub mod walls;
