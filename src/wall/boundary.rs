//! The discrete boundary of one wall (SPEC sec. 4): the mesh voxelized into a shell of voxels,
//! each with its plane, and the nearest-voxel query a particle asks (eq. 15).

use glam::{DVec3, IVec3, Vec3A};
use rustc_hash::FxHashMap;

use super::mesh::{MeshError, TriMesh};
use super::nearest::{CandidateLists, NearestVoxel};
use super::topology::Topology;
use super::voxelizer::{cell_key, voxelize, Grid, Voxel, Voxelization, CELL_LIMIT, FEATURE_LIMIT};
use super::{vec_bytes, WallKind, WallSample};

/// A wall mesh turned into voxels with planes, in the mesh's own (body) frame.
#[derive(Clone, Debug)]
pub struct DiscreteBoundary {
    pub(super) mesh: TriMesh,
    pub(super) topology: Topology,
    pub(super) kind: WallKind,
    pub(super) grid: Grid,
    pub(super) reach: f64,
    pub(super) voxelization: Voxelization,
    pub(super) candidates: CandidateLists,
    /// Closed bounds of all voxels: crossing segments are clipped to them.
    pub(super) voxel_bounds: (DVec3, DVec3),
}

impl DiscreteBoundary {
    /// Builds the discrete boundary of `mesh` on a grid of cell size `voxel_size` (a).
    ///
    /// `kind`: `Solid` uses the mesh as oriented (normals into the fluid), `Container` inverts
    /// it, `Shell` makes face and interior edge and vertex planes two-sided. Solids and
    /// containers need a closed mesh. `k` (in [0, 1)) scales the edge and vertex offsets;
    /// `reach` is the distance beyond which a particle feels no wall (the solver passes h + a).
    /// `label` names the mesh in errors.
    pub fn build(
        mesh: &TriMesh,
        kind: WallKind,
        voxel_size: f64,
        k: f64,
        reach: f64,
        label: &str,
    ) -> Result<DiscreteBoundary, MeshError> {
        check_parameters(voxel_size, k, reach, label)?;
        let mut mesh = mesh.clone();
        if kind == WallKind::Container {
            mesh.invert();
        }
        let topology = Topology::build(&mesh, label)?;
        check_feature_count(&mesh, &topology, label)?;
        if kind != WallKind::Shell {
            check_closed(&mesh, &topology, kind, label)?;
        }
        let (lo, hi) = mesh.bounds();
        let extent_cells = lo.abs().max(hi.abs()).max_element() / voxel_size + reach / voxel_size;
        if extent_cells + 4.0 >= CELL_LIMIT as f64 {
            return Err(MeshError::InvalidParameter {
                label: label.to_string(),
                message: format!(
                    "the mesh and its reach extend {extent_cells:.0} voxels of size {voxel_size} \
                     from the origin, more than the {CELL_LIMIT} supported"
                ),
            });
        }

        let grid = Grid {
            cell_size: voxel_size,
        };
        let voxelization = voxelize(
            &mesh,
            &topology,
            grid,
            k * voxel_size,
            kind == WallKind::Shell,
        );
        let voxels = &voxelization.voxels;
        let voxel_of_cell: FxHashMap<u64, u32> = voxels
            .iter()
            .enumerate()
            .filter_map(|(j, v)| cell_key(v.cell(voxel_size)).map(|key| (key, j as u32)))
            .collect();
        let candidates = CandidateLists::build(voxels, &voxel_of_cell, grid, reach);
        let (cell_lo, cell_hi) = voxels.iter().fold((IVec3::MAX, IVec3::MIN), |(lo, hi), v| {
            let cell = v.cell(voxel_size);
            (lo.min(cell), hi.max(cell))
        });
        let margin = 1e-9 * voxel_size;
        let voxel_bounds = (
            cell_lo.as_dvec3() * voxel_size - margin,
            (cell_hi + 1).as_dvec3() * voxel_size + margin,
        );
        Ok(DiscreteBoundary {
            mesh,
            topology,
            kind,
            grid,
            reach,
            voxelization,
            candidates,
            voxel_bounds,
        })
    }

    /// The wall seen from `p` (eq. 15): the voxel j whose centre is nearest to `p` (Euclidean,
    /// f32; equal distances go to the lowest voxel index) gives `d = (p - r_j) . n_j + d_j` and
    /// `n_j`. `None` when that centre is farther than the reach (`distance_squared > r * r`,
    /// `r = reach() as f32`). Exact: the same answer as scanning all voxels.
    pub fn query(&self, p: Vec3A) -> Option<WallSample> {
        let nearest = self.nearest_voxel(p)?;
        let voxel = &self.voxelization.voxels[nearest.voxel as usize];
        Some(WallSample {
            d: (p - voxel.centre()).dot(voxel.normal()) + voxel.d,
            normal: voxel.normal(),
            two_sided: voxel.two_sided(),
            fills: voxel.fills(),
        })
    }

    /// The voxel [`DiscreteBoundary::query`] uses for `p`, if within reach.
    pub fn nearest_voxel(&self, p: Vec3A) -> Option<NearestVoxel> {
        self.candidates.nearest(&self.voxelization.voxels, p)
    }

    pub fn voxel_count(&self) -> usize {
        self.voxelization.voxels.len()
    }

    /// All voxels, sorted by cell (z, then y, then x).
    pub fn voxels(&self) -> &[Voxel] {
        &self.voxelization.voxels
    }

    /// The voxel whose cell is `cell`, if any.
    pub(super) fn voxel_in_cell(&self, cell: IVec3) -> Option<u32> {
        self.candidates
            .voxel_in_cell(&self.voxelization.voxels, cell, self.grid.cell_size)
    }

    /// Triangles overlapping voxel `j`.
    pub fn voxel_triangles(&self, j: u32) -> &[u32] {
        let offsets = &self.voxelization.triangle_offsets;
        let range = offsets[j as usize] as usize..offsets[j as usize + 1] as usize;
        &self.voxelization.triangles[range]
    }

    pub fn reach(&self) -> f64 {
        self.reach
    }

    pub fn voxel_size(&self) -> f64 {
        self.grid.cell_size
    }

    pub fn kind(&self) -> WallKind {
        self.kind
    }

    /// The mesh the boundary was built from, inverted for a container.
    pub fn mesh(&self) -> &TriMesh {
        &self.mesh
    }

    pub fn topology(&self) -> &Topology {
        &self.topology
    }

    pub fn is_closed(&self) -> bool {
        self.topology.is_closed()
    }

    /// Number of query cells with a candidate list.
    pub fn query_cell_count(&self) -> usize {
        self.candidates.list_count()
    }

    /// Total entries of all candidate lists.
    pub fn candidate_entries(&self) -> usize {
        self.candidates.entry_count()
    }

    /// Number of distinct patterns the candidate lists share.
    pub fn candidate_patterns(&self) -> usize {
        self.candidates.pattern_count()
    }

    /// Heap bytes of the voxels, their triangle lists, the cell maps and the candidate lists
    /// (the mesh copy and topology not included).
    pub fn heap_bytes(&self) -> usize {
        let v = &self.voxelization;
        vec_bytes(&v.voxels)
            + vec_bytes(&v.triangle_offsets)
            + vec_bytes(&v.triangles)
            + self.candidates.heap_bytes()
    }
}

/// Largest voxel size and reach (m): far inside single precision.
const MAX_VOXEL_SIZE: f64 = 1e12;

/// Voxel size, k and reach must be usable numbers.
fn check_parameters(voxel_size: f64, k: f64, reach: f64, label: &str) -> Result<(), MeshError> {
    let invalid = |message: String| {
        Err(MeshError::InvalidParameter {
            label: label.to_string(),
            message,
        })
    };
    if !(voxel_size.is_finite() && voxel_size > 0.0) {
        return invalid(format!("voxel size {voxel_size} must be positive"));
    }
    // voxel centres are single precision, and the search radius grows with their cells'
    if voxel_size > MAX_VOXEL_SIZE || reach > MAX_VOXEL_SIZE {
        return invalid(format!(
            "voxel size {voxel_size} and reach {reach} must be at most {MAX_VOXEL_SIZE:e} m"
        ));
    }
    if !(k.is_finite() && (0.0..1.0).contains(&k)) {
        return invalid(format!("k = {k} must lie in [0, 1)"));
    }
    if !(reach.is_finite() && reach > 0.0) {
        return invalid(format!("reach {reach} must be positive"));
    }
    Ok(())
}

/// A voxel packs its feature's index in 28 bits ([`FEATURE_LIMIT`]).
fn check_feature_count(mesh: &TriMesh, topology: &Topology, label: &str) -> Result<(), MeshError> {
    let most = mesh
        .vertices
        .len()
        .max(mesh.triangles.len())
        .max(topology.edges().len());
    if most >= FEATURE_LIMIT as usize {
        return Err(MeshError::InvalidParameter {
            label: label.to_string(),
            message: format!(
                "the mesh has {most} vertices, edges or triangles, more than the {FEATURE_LIMIT} supported"
            ),
        });
    }
    Ok(())
}

/// Solids and containers need a closed mesh: names the first border edge otherwise.
fn check_closed(
    mesh: &TriMesh,
    topology: &Topology,
    kind: WallKind,
    label: &str,
) -> Result<(), MeshError> {
    let Some(e) = topology.border_edges().next() else {
        return Ok(());
    };
    let vertices = topology.edges()[e as usize].vertices;
    Err(MeshError::OpenMesh {
        label: label.to_string(),
        edge: [vertices[0].min(vertices[1]), vertices[0].max(vertices[1])],
        at: vertices.map(|v| mesh.vertices[v as usize]),
        wall: if kind == WallKind::Solid {
            "solid"
        } else {
            "container"
        },
    })
}
