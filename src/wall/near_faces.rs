//! The faces of a wall's mesh within the kernel support of each cell of a grid of size h: what
//! the exact solid integral ([`super::solid_integral`], (M15)-(M16)) sums for a particle in
//! that cell. Cells whose faces all lie in one plane keep only that plane, whose half-space is
//! then the solid there (SPEC sec. 3's weights are exact); identical lists are stored once.

use glam::{DVec3, IVec3, Vec3A};
use rustc_hash::FxHashMap;

use super::geometry::point_triangle_distance_squared;
use super::mesh::TriMesh;
use super::voxelizer::cell_key;
use super::{map_bytes, vec_bytes};

/// Marks a cell entry that is one plane (its triangle's index in the low bits).
const PLANE: u32 = 1 << 31;
/// Faces count as coplanar when their normals agree and their corners lie in one plane to
/// within this (units of h): rounding of a mesh's coordinates, far below any feature.
const COPLANAR: f64 = 1e-9;

/// What a particle in one cell sees of the mesh.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum CellFaces<'a> {
    /// No face within h of any point of the cell.
    None,
    /// All faces within reach lie in the plane of this triangle.
    Plane(u32),
    /// The triangles within reach (not coplanar).
    Several(&'a [u32]),
}

/// Per cell of size h, the triangles within h of it.
#[derive(Clone, Debug)]
pub struct NearFaces {
    cell_size: f64,
    cells: FxHashMap<u64, u32>,
    offsets: Vec<u32>,
    triangles: Vec<u32>,
}

impl NearFaces {
    /// The lists of `mesh` (body frame) for support `h`.
    pub fn build(mesh: &TriMesh, h: f64) -> NearFaces {
        let cell_size = h;
        // every point of a cell is within half its diagonal of the centre
        let range = h + 0.5 * 3f64.sqrt() * cell_size;
        let mut pairs: Vec<(u64, u32)> = Vec::new();
        for t in 0..mesh.triangles.len() as u32 {
            let tri = mesh.corners(t);
            let normal = mesh.triangle_normal(t);
            let lo = tri.iter().fold(DVec3::MAX, |a, &b| a.min(b)) - range;
            let hi = tri.iter().fold(DVec3::MIN, |a, &b| a.max(b)) + range;
            let (lo, hi) = (cell_of(lo, cell_size), cell_of(hi, cell_size));
            for z in lo.z..=hi.z {
                for y in lo.y..=hi.y {
                    for x in lo.x..=hi.x {
                        let cell = IVec3::new(x, y, z);
                        let centre = (cell.as_dvec3() + 0.5) * cell_size;
                        // the plane's distance first: a tilted triangle's box is mostly far
                        let near_plane = (centre - tri[0]).dot(normal).abs() <= range;
                        if near_plane
                            && point_triangle_distance_squared(centre, &tri) <= range * range
                        {
                            pairs.extend(cell_key(cell).map(|key| (key, t)));
                        }
                    }
                }
            }
        }
        pairs.sort_unstable();
        let mut faces = NearFaces {
            cell_size,
            cells: FxHashMap::default(),
            offsets: vec![0],
            triangles: Vec::new(),
        };
        let mut list_of: FxHashMap<Vec<u32>, u32> = FxHashMap::default();
        for group in pairs.chunk_by(|a, b| a.0 == b.0) {
            let list: Vec<u32> = group.iter().map(|&(_, t)| t).collect();
            let entry = if coplanar(mesh, &list, h) {
                PLANE | list[0]
            } else {
                *list_of.entry(list).or_insert_with_key(|list| {
                    faces.triangles.extend_from_slice(list);
                    faces.offsets.push(faces.triangles.len() as u32);
                    (faces.offsets.len() - 2) as u32
                })
            };
            faces.cells.insert(group[0].0, entry);
        }
        faces
    }

    /// The faces a particle at `p` (body frame) may see.
    pub fn at(&self, p: Vec3A) -> CellFaces<'_> {
        let Some(&entry) =
            cell_key(cell_of(p.as_dvec3(), self.cell_size)).and_then(|key| self.cells.get(&key))
        else {
            return CellFaces::None;
        };
        if entry & PLANE != 0 {
            return CellFaces::Plane(entry & !PLANE);
        }
        let (from, to) = (
            self.offsets[entry as usize],
            self.offsets[entry as usize + 1],
        );
        CellFaces::Several(&self.triangles[from as usize..to as usize])
    }

    /// Cells with faces, and of them those whose faces are not coplanar.
    pub fn cell_counts(&self) -> (usize, usize) {
        let several = self.cells.values().filter(|&&e| e & PLANE == 0).count();
        (self.cells.len(), several)
    }

    pub fn heap_bytes(&self) -> usize {
        map_bytes(&self.cells) + vec_bytes(&self.offsets) + vec_bytes(&self.triangles)
    }
}

fn cell_of(p: DVec3, cell_size: f64) -> IVec3 {
    (p / cell_size).floor().as_ivec3()
}

/// Whether the triangles `list` lie in one plane with the same orientation.
fn coplanar(mesh: &TriMesh, list: &[u32], h: f64) -> bool {
    let n = mesh.triangle_normal(list[0]);
    let origin = mesh.corners(list[0])[0];
    list.iter().all(|&t| {
        mesh.triangle_normal(t).dot(n) > 1.0 - COPLANAR
            && mesh
                .corners(t)
                .iter()
                .all(|&v| (v - origin).dot(n).abs() <= COPLANAR * h)
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_box_has_planes_on_its_faces_and_lists_at_its_edges() {
        let h = 0.1;
        let mesh = TriMesh::from_box(DVec3::ZERO, DVec3::ONE);
        let faces = NearFaces::build(&mesh, h);
        // the middle of the floor: one plane (both floor triangles, the diagonal inside)
        let floor = faces.at(Vec3A::new(0.5, 0.5, 0.05));
        let CellFaces::Plane(t) = floor else {
            panic!("{floor:?}")
        };
        assert!(mesh.triangle_normal(t).z.abs() > 0.999);
        // next to the x = 0 wall at the floor: both faces' triangles
        match faces.at(Vec3A::new(0.05, 0.5, 0.05)) {
            CellFaces::Several(list) => {
                let normals: Vec<DVec3> = list.iter().map(|&t| mesh.triangle_normal(t)).collect();
                assert!(normals.iter().any(|n| n.z.abs() > 0.999));
                assert!(normals.iter().any(|n| n.x.abs() > 0.999));
            }
            other => panic!("{other:?}"),
        }
        // far from the box
        assert_eq!(faces.at(Vec3A::splat(0.5)), CellFaces::None);
        // every point within h of a face gets that face
        for p in [Vec3A::new(0.13, 0.91, 0.02), Vec3A::new(0.99, 0.01, 0.5)] {
            let near: Vec<u32> = (0..12)
                .filter(|&t| {
                    point_triangle_distance_squared(p.as_dvec3(), &mesh.corners(t)) < h * h
                })
                .collect();
            match faces.at(p) {
                CellFaces::Several(list) => assert!(near.iter().all(|t| list.contains(t))),
                other => panic!("{p}: {other:?}"),
            }
        }
    }
}
