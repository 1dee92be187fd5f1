//! Exact voxelization of a mesh into the discrete boundary's voxels, each with one plane
//! (SPEC sec. 4.1-4.2 and 5).

use glam::{DVec3, IVec3, Vec3, Vec3A};
use rayon::prelude::*;

use super::geometry::{
    point_segment_distance_squared, point_triangle_distance_squared, segment_box_overlap,
    triangle_box_overlap,
};
use super::mesh::TriMesh;
use super::planes::{edge_plane, face_plane, vertex_plane, Plane};
use super::topology::Topology;

/// Cell coordinates must lie in [-CELL_LIMIT, CELL_LIMIT) to be packed into a key.
pub const CELL_LIMIT: i32 = 1 << 20;

/// Key of a cell: 21 bits per coordinate, z major, so keys sort like (z, y, x).
/// `None` outside the packable range.
pub fn cell_key(cell: IVec3) -> Option<u64> {
    let range = -CELL_LIMIT..CELL_LIMIT;
    if !(range.contains(&cell.x) && range.contains(&cell.y) && range.contains(&cell.z)) {
        return None;
    }
    let field = |c: i32| (c + CELL_LIMIT) as u64;
    Some(field(cell.z) << 42 | field(cell.y) << 21 | field(cell.x))
}

/// The cubic grid of cell size a whose cell i covers [i a, (i + 1) a) on each axis.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Grid {
    pub cell_size: f64,
}

impl Grid {
    /// The cell containing `p` (coordinates saturate far outside the i32 range).
    pub fn cell_of(&self, p: DVec3) -> IVec3 {
        (p / self.cell_size).floor().as_ivec3()
    }

    pub fn cell_centre(&self, cell: IVec3) -> DVec3 {
        (cell.as_dvec3() + 0.5) * self.cell_size
    }

    /// Closed bounds of `cell`, widened by `margin` on every side.
    fn cell_bounds(&self, cell: IVec3, margin: f64) -> (DVec3, DVec3) {
        let lo = cell.as_dvec3() * self.cell_size;
        (lo - margin, lo + self.cell_size + margin)
    }
}

/// Which mesh feature a voxel's plane comes from.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum Feature {
    Face(u32),
    Edge(u32),
    Vertex(u32),
}

/// One voxel of the discrete boundary: the triple <n_j, r_j, d_j> (eq. 14), its plane being
/// `(r - r_j) . n_j + d_j = 0`. 32 bytes: the cell is not stored but recomputed from the
/// centre ([`Voxel::cell`]), and the feature shares a word with the two flags.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Voxel {
    /// r_j, the cell centre.
    centre: Vec3,
    /// n_j, unit, pointing to the fluid side.
    normal: Vec3,
    /// d_j, the signed distance of r_j to the plane.
    pub d: f32,
    /// The feature's index in bits 0-27, its kind in bits 28-29 ([`FEATURE_KIND_SHIFT`]),
    /// `two_sided` in bit 30 and `fills` in bit 31.
    bits: u32,
}

/// Feature indices (vertex, edge or triangle) must be below this to be packed in a voxel.
pub const FEATURE_LIMIT: u32 = 1 << FEATURE_KIND_SHIFT;
const FEATURE_KIND_SHIFT: u32 = 28;
const TWO_SIDED_BIT: u32 = 1 << 30;
const FILLS_BIT: u32 = 1 << 31;

impl Voxel {
    /// `feature`'s index must be below [`FEATURE_LIMIT`].
    fn new(
        centre: Vec3,
        normal: Vec3,
        d: f32,
        feature: Feature,
        two_sided: bool,
        fills: bool,
    ) -> Voxel {
        let (kind, index) = match feature {
            Feature::Face(t) => (0, t),
            Feature::Edge(e) => (1, e),
            Feature::Vertex(v) => (2, v),
        };
        assert!(
            index < FEATURE_LIMIT,
            "feature index {index} too large to pack"
        );
        let flag = |set: bool, bit: u32| if set { bit } else { 0 };
        Voxel {
            centre,
            normal,
            d,
            bits: index
                | kind << FEATURE_KIND_SHIFT
                | flag(two_sided, TWO_SIDED_BIT)
                | flag(fills, FILLS_BIT),
        }
    }

    /// r_j, the cell centre.
    #[inline(always)]
    pub fn centre(&self) -> Vec3A {
        self.centre.into()
    }

    /// n_j, unit, pointing to the fluid side.
    #[inline(always)]
    pub fn normal(&self) -> Vec3A {
        self.normal.into()
    }

    /// The plane has fluid on both sides (a shell's face, interior edge or interior vertex).
    #[inline(always)]
    pub fn two_sided(&self) -> bool {
        self.bits & TWO_SIDED_BIT != 0
    }

    /// The plane lies in front of its feature, into the fluid: a concave edge's or vertex's
    /// plane that fills the valley or pit (SPEC sec. 5). Such a plane is nearer the fluid than
    /// the faces it stands for, so the guard keeps particles off the faces themselves instead.
    #[inline(always)]
    pub fn fills(&self) -> bool {
        self.bits & FILLS_BIT != 0
    }

    /// The mesh feature the plane comes from.
    pub fn feature(&self) -> Feature {
        let index = self.bits & (FEATURE_LIMIT - 1);
        match (self.bits >> FEATURE_KIND_SHIFT) & 3 {
            0 => Feature::Face(index),
            1 => Feature::Edge(index),
            _ => Feature::Vertex(index),
        }
    }

    /// The voxel's cell on the grid of cell size `cell_size`: the f32 centre lies within
    /// 2^-24 of its coordinate's magnitude from the true centre, far inside the cell for every
    /// packable cell (|i| < [`CELL_LIMIT`] = 2^20), so the floor recovers the cell exactly.
    pub fn cell(&self, cell_size: f64) -> IVec3 {
        Grid { cell_size }.cell_of(self.centre.as_dvec3())
    }
}

/// Voxels sorted by cell key, with the triangles overlapping each.
#[derive(Clone, Debug, Default)]
pub struct Voxelization {
    pub voxels: Vec<Voxel>,
    /// Triangles overlapping voxel j: `triangles[triangle_offsets[j]..triangle_offsets[j + 1]]`.
    pub triangle_offsets: Vec<u32>,
    pub triangles: Vec<u32>,
}

/// The voxelizer widens every cell by this fraction of a on each side, so that a triangle,
/// edge or vertex lying on a cell face belongs to every cell it touches despite rounding
/// (a face at z = 0.16 must not miss both cells of size 0.02 around it).
pub const CELL_WIDENING: f64 = 1e-9;

/// Voxelizes `mesh` on the grid of cell size `grid.cell_size`: a voxel is a cell that some
/// triangle really overlaps (closed cell widened by [`CELL_WIDENING`], exact separating-axis
/// test). Every cell coordinate
/// must be packable (see [`cell_key`]); the caller checks the mesh extent.
///
/// Each voxel gets one plane, chosen by what the (closed) cell contains:
/// 1. mesh corners: the vertex plane of the corner nearest the cell centre;
/// 2. else mesh creases passing through it: the edge plane of the crease nearest the centre
///    (point-segment distance);
/// 3. else the face plane of the overlapping triangle nearest the centre.
///
/// Only real features count: a crease is a border edge or one whose faces are not coplanar (a
/// flat triangulation diagonal is not), a corner is a border vertex or one whose faces have
/// three or more distinct normals (a vertex inside a flat face or on a straight crease is not).
/// Otherwise a diagonal or a mid-crease vertex nearer the centre would hide a real crease.
///
/// Equal distances go to the lowest vertex, edge or triangle index. With `shell`, face and
/// interior edge and vertex planes are two-sided; border (knife) planes never are.
pub fn voxelize(
    mesh: &TriMesh,
    topology: &Topology,
    grid: Grid,
    ka: f64,
    shell: bool,
) -> Voxelization {
    let mut overlaps: Vec<(u64, u32)> = (0..mesh.triangles.len() as u32)
        .into_par_iter()
        .flat_map_iter(|t| {
            overlapped_cells(&mesh.corners(t), grid)
                .into_iter()
                .filter_map(move |cell| cell_key(cell).map(|key| (key, t)))
        })
        .collect();
    overlaps.par_sort_unstable();

    let mut group_starts: Vec<usize> = (0..overlaps.len())
        .filter(|&i| i == 0 || overlaps[i].0 != overlaps[i - 1].0)
        .collect();
    group_starts.push(overlaps.len());
    let triangles: Vec<u32> = overlaps.iter().map(|&(_, t)| t).collect();
    let voxels = group_starts
        .par_windows(2)
        .map(|w| {
            let (key, _) = overlaps[w[0]];
            let cell = cell_of_key(key);
            let feature = nearest_feature(mesh, topology, grid, cell, &triangles[w[0]..w[1]]);
            let plane = feature_plane(mesh, topology, feature, ka);
            let centre = grid.cell_centre(cell);
            let two_sided = shell && !is_border(topology, feature);
            let fills = !two_sided
                && feature_point(mesh, topology, feature)
                    .is_some_and(|f| plane.signed_distance(f) < 0.0);
            Voxel::new(
                centre.as_vec3(),
                plane.normal.as_vec3(),
                plane.signed_distance(centre) as f32,
                feature,
                two_sided,
                fills,
            )
        })
        .collect();
    Voxelization {
        voxels,
        triangle_offsets: group_starts.iter().map(|&s| s as u32).collect(),
        triangles,
    }
}

/// Inverse of [`cell_key`].
pub fn cell_of_key(key: u64) -> IVec3 {
    let field = |shift: u32| ((key >> shift) & ((1 << 21) - 1)) as i32 - CELL_LIMIT;
    IVec3::new(field(0), field(21), field(42))
}

fn feature_plane(mesh: &TriMesh, topology: &Topology, feature: Feature, ka: f64) -> Plane {
    match feature {
        Feature::Face(t) => face_plane(mesh, t),
        Feature::Edge(e) => edge_plane(mesh, topology, e, ka),
        Feature::Vertex(v) => vertex_plane(mesh, topology, v, ka),
    }
}

/// The point an edge or vertex plane is offset from (the edge's midpoint, the vertex); a face's
/// plane passes through its face and is never offset.
fn feature_point(mesh: &TriMesh, topology: &Topology, feature: Feature) -> Option<DVec3> {
    match feature {
        Feature::Face(_) => None,
        Feature::Edge(e) => {
            let [p, q] = topology.edges()[e as usize].vertices;
            Some((mesh.vertices[p as usize] + mesh.vertices[q as usize]) * 0.5)
        }
        Feature::Vertex(v) => Some(mesh.vertices[v as usize]),
    }
}

fn is_border(topology: &Topology, feature: Feature) -> bool {
    match feature {
        Feature::Face(_) => false,
        Feature::Edge(e) => topology.edges()[e as usize].is_border(),
        Feature::Vertex(v) => topology.fan(v).is_border,
    }
}

/// The feature whose plane the voxel at `cell` carries (rule in [`voxelize`]).
fn nearest_feature(
    mesh: &TriMesh,
    topology: &Topology,
    grid: Grid,
    cell: IVec3,
    triangles: &[u32],
) -> Feature {
    let centre = grid.cell_centre(cell);
    let (lo, hi) = grid.cell_bounds(cell, CELL_WIDENING * grid.cell_size);
    let inside = |p: DVec3| p.cmpge(lo).all() && p.cmple(hi).all();
    let vertices = triangles
        .iter()
        .flat_map(|&t| mesh.triangles[t as usize])
        .map(|v| (mesh.vertices[v as usize], v))
        .filter(|&(p, _)| inside(p))
        .map(|(p, v)| (p.distance_squared(centre), v))
        .filter(|&(_, v)| is_corner(mesh, topology, v));
    if let Some(v) = nearest_index(vertices) {
        return Feature::Vertex(v);
    }
    let edges = triangles
        .iter()
        .flat_map(|&t| topology.triangle_edges(t))
        .filter(|&e| topology.is_crease(mesh, e))
        .filter_map(|e| {
            let [p, q] = topology.edges()[e as usize]
                .vertices
                .map(|v| mesh.vertices[v as usize]);
            segment_box_overlap(p, q, lo, hi)
                .then(|| (point_segment_distance_squared(centre, p, q), e))
        });
    if let Some(e) = nearest_index(edges) {
        return Feature::Edge(e);
    }
    let faces = triangles
        .iter()
        .map(|&t| (point_triangle_distance_squared(centre, &mesh.corners(t)), t));
    Feature::Face(nearest_index(faces).expect("a voxel overlaps at least one triangle"))
}

fn is_corner(mesh: &TriMesh, topology: &Topology, v: u32) -> bool {
    let fan = topology.fan(v);
    if fan.is_border {
        return true;
    }
    let mut distinct: Vec<DVec3> = Vec::with_capacity(3);
    for &t in fan.triangles {
        let n = mesh.triangle_normal(t);
        if distinct
            .iter()
            .all(|m| m.dot(n) < super::topology::COPLANAR_DOT)
        {
            distinct.push(n);
            if distinct.len() == 3 {
                return true;
            }
        }
    }
    false
}

/// Index of the smallest (distance, index) pair: equal distances go to the lowest index.
fn nearest_index(candidates: impl Iterator<Item = (f64, u32)>) -> Option<u32> {
    candidates
        .min_by(|a, b| a.0.total_cmp(&b.0).then(a.1.cmp(&b.1)))
        .map(|(_, i)| i)
}

/// Cells whose closed box, widened by [`CELL_WIDENING`], `triangle` overlaps. Walks columns
/// along the axis the triangle's normal is most aligned with, so the work is proportional to
/// the cells touched rather than to the bounding box volume.
pub fn overlapped_cells(triangle: &[DVec3; 3], grid: Grid) -> Vec<IVec3> {
    let a = grid.cell_size;
    // Candidate ranges are a little wider than the widened cells; the exact test decides.
    let slack = 4.0 * CELL_WIDENING;
    let lo_p = triangle[0].min(triangle[1]).min(triangle[2]);
    let hi_p = triangle[0].max(triangle[1]).max(triangle[2]);
    let lo = (lo_p / a - slack).floor().as_ivec3();
    let hi = (hi_p / a + slack).floor().as_ivec3();
    let normal = (triangle[1] - triangle[0]).cross(triangle[2] - triangle[0]);
    let w = normal.abs().max_position();
    let (u, v) = ((w + 1) % 3, (w + 2) % 3);
    let plane_offset = normal.dot(triangle[0]);
    let half = DVec3::splat((0.5 + CELL_WIDENING) * a);
    let mut cells = Vec::new();
    for i in lo[u]..=hi[u] {
        for j in lo[v]..=hi[v] {
            // Range of the triangle's plane along w over the column (extremes at its corners).
            let (mut w_lo, mut w_hi) = (f64::INFINITY, f64::NEG_INFINITY);
            for (du, dv) in [(0, 0), (1, 0), (0, 1), (1, 1)] {
                let pu = (i + du) as f64 * a;
                let pv = (j + dv) as f64 * a;
                let pw = (plane_offset - normal[u] * pu - normal[v] * pv) / normal[w];
                w_lo = w_lo.min(pw);
                w_hi = w_hi.max(pw);
            }
            // A zero normal only comes from a degenerate triangle: test the whole column.
            let (k_lo, k_hi) = if normal[w] == 0.0 {
                (lo[w], hi[w])
            } else {
                (
                    ((w_lo / a - slack).floor() as i32).max(lo[w]),
                    ((w_hi / a + slack).floor() as i32).min(hi[w]),
                )
            };
            for k in k_lo..=k_hi {
                let mut cell = IVec3::ZERO;
                cell[u] = i;
                cell[v] = j;
                cell[w] = k;
                if triangle_box_overlap(triangle, grid.cell_centre(cell), half) {
                    cells.push(cell);
                }
            }
        }
    }
    cells
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn cell_keys_round_trip_and_sort_z_major() {
        for cell in [
            IVec3::ZERO,
            IVec3::new(-5, 7, -1),
            IVec3::splat(CELL_LIMIT - 1),
            IVec3::splat(-CELL_LIMIT),
        ] {
            assert_eq!(cell_of_key(cell_key(cell).unwrap()), cell);
        }
        assert!(cell_key(IVec3::new(CELL_LIMIT, 0, 0)).is_none());
        assert!(cell_key(IVec3::new(9, 9, 0)) < cell_key(IVec3::new(0, 0, 1)));
    }
}
