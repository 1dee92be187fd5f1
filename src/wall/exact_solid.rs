//! What the exact wall density ((M15)-(M16)) integrates for one closed wall: the faces of the
//! solid it owns in the union of the walls' solids ((M17), [`super::solid_union`]), listed per
//! cell ([`NearFaces`]), and for a moving wall this step's patch of faces clipped against the
//! static walls.

use glam::{DAffine3, DVec3, Vec3A};

use super::mesh::TriMesh;
use super::near_faces::{CellFaces, NearFaces};
use super::solid_integral::{solid_integral, SolidIntegral};
use super::solid_union::{MovingCut, UnionPatch, WallSolid};
use super::surface_contact::{surface_contact, SurfaceContact};
use crate::sph::kernels::DensityKernel;

/// One wall's faces for the exact density.
#[derive(Clone, Debug)]
pub struct ExactSolid {
    /// The owned solid's faces where they differ from the wall's mesh.
    surface: Option<TriMesh>,
    near: NearFaces,
    cut: Option<MovingCut>,
}

/// What a particle sees of the owned solid.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Seen {
    /// No face within h.
    Nothing,
    /// One plane (`d` along `normal`): its half-space is the solid within h.
    Plane { d: f64, normal: DVec3 },
    /// The kernel's integral over the solid.
    Solid(SolidIntegral),
}

impl ExactSolid {
    /// The faces of `solid` (from [`super::solid_union::unite`]) of the wall whose discrete
    /// boundary's mesh is `mesh`, listed for kernel support `h`.
    pub fn new(mesh: &TriMesh, solid: WallSolid, h: f64) -> ExactSolid {
        let near = NearFaces::build(solid.surface.as_ref().unwrap_or(mesh), h);
        ExactSolid {
            surface: solid.surface,
            near,
            cut: solid.cut,
        }
    }

    /// This step's patch for the wall at the pose `body_from_world` (empty if not cut).
    pub fn patch(&self, body_from_world: &DAffine3, patch: &mut UnionPatch) {
        if let Some(cut) = &self.cut {
            cut.patch(body_from_world, patch);
        }
    }

    /// The solid seen from `p` (body frame) with this step's `patch`; `mesh` is the wall's.
    pub fn seen(
        &self,
        mesh: &TriMesh,
        patch: &UnionPatch,
        p: Vec3A,
        h: f32,
        kernel: DensityKernel,
    ) -> Seen {
        let mesh = self.surface.as_ref().unwrap_or(mesh);
        let (q, h) = (p.as_dvec3(), h as f64);
        let mut patched = patch.near(q, h).peekable();
        match self.near.at(p) {
            CellFaces::None => Seen::Nothing,
            CellFaces::Plane(t) => {
                let normal = mesh.triangle_normal(t);
                let d = (q - mesh.corners(t)[0]).dot(normal);
                if patched.peek().is_none() {
                    return Seen::Plane { d, normal };
                }
                let plane = plane_square(q, d, normal, h);
                Seen::Solid(solid_integral(
                    q,
                    h,
                    kernel,
                    plane.into_iter().chain(patched),
                ))
            }
            CellFaces::Several(list) => {
                let faces = list.iter().map(|&t| mesh.corners(t));
                Seen::Solid(solid_integral(q, h, kernel, faces.chain(patched)))
            }
        }
    }

    /// DFSPH's contact weight ((M18), [`surface_contact`]) of the owned solid's faces within
    /// `reach` of `p` (body frame; `mesh` is the wall's). A moving wall's patch is left out:
    /// the faces it would drop lie inside a static solid, behind the surface the particle
    /// faces.
    pub fn contact(&self, mesh: &TriMesh, p: Vec3A, reach: f64) -> SurfaceContact {
        let mesh = self.surface.as_ref().unwrap_or(mesh);
        let q = p.as_dvec3();
        match self.near.at(p) {
            CellFaces::None => SurfaceContact::default(),
            CellFaces::Plane(t) => {
                let normal = mesh.triangle_normal(t);
                let d = (q - mesh.corners(t)[0]).dot(normal);
                let u = (1.0 - d.abs() / reach).max(0.0);
                SurfaceContact {
                    weight: u * u,
                    gradient: normal * (-2.0 * u / reach * d.signum()),
                }
            }
            CellFaces::Several(list) => {
                surface_contact(q, reach, list.iter().map(|&t| mesh.corners(t)))
            }
        }
    }

    pub fn heap_bytes(&self) -> usize {
        let surface = self.surface.as_ref().map_or(0, |m| {
            m.vertices.capacity() * std::mem::size_of::<DVec3>()
                + m.triangles.capacity() * std::mem::size_of::<[u32; 3]>()
        });
        self.near.heap_bytes() + surface
    }
}

/// Two triangles of the plane at height `d` below `p` (normal `normal`) covering the kernel's
/// disc around the foot point, off centre so that no diagonal passes through it: the plane's
/// face terms, for adding a patch to a cell whose faces are one plane.
fn plane_square(p: DVec3, d: f64, normal: DVec3, h: f64) -> [[DVec3; 3]; 2] {
    let u = normal.any_orthonormal_vector();
    let v = normal.cross(u);
    let centre = p - normal * d + (u * 0.37 + v * 0.21) * h;
    let c = |i: f64, j: f64| centre + (u * i + v * j) * (2.0 * h);
    [
        [c(-1.0, -1.0), c(1.0, -1.0), c(1.0, 1.0)],
        [c(-1.0, -1.0), c(1.0, 1.0), c(-1.0, 1.0)],
    ]
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::wall::solid_union::{unite, UnionWall};

    fn faces(mesh: &TriMesh) -> Vec<[DVec3; 3]> {
        (0..mesh.triangles.len() as u32)
            .map(|t| mesh.corners(t))
            .collect()
    }

    /// A moving slab whose top is one plane over most of it, reaching out of a static room
    /// through its x = -0.5 wall: the cells along the top see one plane, and next to the wall
    /// the patch cuts it.
    #[test]
    fn a_patch_cuts_a_cell_of_one_plane_as_the_clipped_solid_would() {
        let h = 0.1;
        let slab = TriMesh::from_box(DVec3::new(-1.0, -1.0, -1.0), DVec3::new(1.0, 1.0, 0.0));
        let mut room = TriMesh::from_box(DVec3::new(-0.5, -2.0, -2.0), DVec3::splat(2.0));
        room.invert();
        let walls = [
            Some(UnionWall {
                mesh: &room,
                moving: false,
            }),
            Some(UnionWall {
                mesh: &slab,
                moving: true,
            }),
        ];
        let solid = unite(&walls, h).swap_remove(1);
        let exact = ExactSolid::new(&slab, solid, h);
        let mut patch = UnionPatch::default();
        exact.patch(&DAffine3::IDENTITY, &mut patch);
        // what the slab owns: its part inside the room
        let owned = faces(&TriMesh::from_box(
            DVec3::new(-0.5, -1.0, -1.0),
            DVec3::new(1.0, 1.0, 0.0),
        ));
        for x in [-0.47, -0.43, -0.35, 0.0] {
            let p = Vec3A::new(x, 0.013, 0.04);
            assert!(matches!(exact.near.at(p), CellFaces::Plane(_)));
            let kernel = DensityKernel::Poly6;
            let want = solid_integral(p.as_dvec3(), h, kernel, owned.iter().copied());
            let got = match exact.seen(&slab, &patch, p, h as f32, kernel) {
                Seen::Solid(s) => s,
                Seen::Plane { d, normal } => {
                    let plane = plane_square(p.as_dvec3(), d, normal, h);
                    solid_integral(p.as_dvec3(), h, kernel, plane.into_iter())
                }
                Seen::Nothing => panic!("{x}: nothing seen"),
            };
            assert!(
                (got.fraction - want.fraction).abs() < 1e-8,
                "{x}: {got:?} vs {want:?}"
            );
            assert!(
                (got.gradient - want.gradient).length() < 1e-6,
                "{x}: {got:?} vs {want:?}"
            );
        }
    }
}
