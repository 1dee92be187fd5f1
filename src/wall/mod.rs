//! Walls: triangle meshes turned into a *discrete boundary* — a thin shell of voxels, each carrying
//! the local approximating plane <n, r, d> — plus the analytic wall weights (SPEC sec. 3-6).
//!
//! Layout: `mesh` (loading, transforms, winding number), `inside` (fast exact inside test),
//! `topology` (edge adjacency, one-rings, validation), `geometry` (triangle / box, segment and
//! closest-point primitives), `planes` (face / edge / vertex planes, sec. 5), `voxelizer`
//! (exact triangle-box voxelization, per-voxel feature choice), `boundary` (the discrete
//! boundary and its eq. 15 query), `nearest` (the nearest-voxel search; `cell_index` maps its query cells to their lists), `weights` (F_rho, F_v,
//! F_p of sec. 3), `blend` (the weights a particle takes, blended over the voxel grid),
//! `crossing` (exact mesh queries of the guard), `reach` (which particles may see a voxel),
//! `solid_integral` (the exact wall density; `cubic_spline_faces` its faces for DFSPH's kernel), `near_faces` (the faces it sums per cell),
//! `solid_union` (the union of overlapping solids it integrates over; `convex_part` clips
//! faces against a convex component), `exact_solid` (one
//! wall's faces for it), `surface_contact` (DFSPH's contact weight, an integral over the
//! faces near a particle).

pub mod blend;
pub mod boundary;
pub mod cell_index;
pub mod convex_part;
pub mod crossing;
pub mod cubic_spline_faces;
pub mod exact_solid;
pub mod geometry;
pub mod inside;
pub mod mesh;
pub mod mesh_files;
pub mod near_faces;
pub mod nearest;
pub mod planes;
pub mod reach;
pub mod solid_integral;
pub mod solid_union;
pub mod surface_contact;
pub mod topology;
pub mod voxelizer;
pub mod weights;

pub use blend::WallWeights;
pub use boundary::DiscreteBoundary;
pub use mesh::{MeshError, TriMesh};
pub use nearest::NearestVoxel;
pub use planes::DEFAULT_K;
pub use voxelizer::{Feature, Voxel};

use std::mem::size_of;

use glam::Vec3A;
use rustc_hash::FxHashMap;

/// Which side of a mesh the fluid lives on.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum WallKind {
    /// Closed mesh, wall inside, fluid outside (normals point into the fluid).
    Solid,
    /// Closed mesh, fluid inside (the mesh is used inverted).
    Container,
    /// Zero-thickness two-sided shell: a particle uses the side it is on.
    Shell,
}

/// What a particle learns from the discrete boundary (eq. 15).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct WallSample {
    /// Signed distance to the nearest voxel's plane, positive on the side `normal` points to.
    pub d: f32,
    /// Unit plane normal (body frame).
    pub normal: Vec3A,
    /// True for planes of a shell that have fluid on both sides (face, interior edge and
    /// interior vertex planes of a shell); the caller flips `d` and `normal` when `d < 0`.
    /// False for one-sided planes (solid, container, and a shell's knife-edge border planes).
    pub two_sided: bool,
    /// The plane is a concave feature's plane in front of the faces (see [`Voxel::fills`]).
    pub fills: bool,
}

/// First intersection of a motion segment with the original mesh.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Crossing {
    /// Segment parameter in [0, 1] of the hit.
    pub t: f32,
    /// Unit normal of the triangle hit, oriented towards the segment's start point.
    pub normal: Vec3A,
}

/// Heap bytes of a vector (its capacity).
fn vec_bytes<T>(v: &Vec<T>) -> usize {
    v.capacity() * size_of::<T>()
}

/// Buckets plus one control byte each (hashbrown's layout).
fn map_bytes<K, V>(m: &FxHashMap<K, V>) -> usize {
    m.capacity() * (size_of::<(K, V)>() + 1)
}
