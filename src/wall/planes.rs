//! The approximating planes of faces, edges and vertices (SPEC sec. 5, the paper's eq. 19-31
//! as corrected there). All normals point to the fluid side; the wall is the side opposite
//! the mesh normals. `ka` is k times the voxel size a.
//!
//! For a two-sided shell the same formulas are used with the mesh as oriented: flipping the
//! normals turns phi into 2 pi - phi, Omega into 4 pi - Omega and H into -H, which is the same
//! geometric plane with the opposite orientation, so one plane serves both sides.

use std::f64::consts::{PI, TAU};

use glam::DVec3;

use super::mesh::TriMesh;
use super::topology::{corner_of, Topology};

/// Default k: the edge and vertex offsets are k a (SPEC sec. 5).
pub const DEFAULT_K: f64 = 0.5;

/// The plane `r . normal = offset`, `normal` a unit vector pointing to the fluid side.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Plane {
    pub normal: DVec3,
    pub offset: f64,
}

impl Plane {
    /// The plane with unit `normal` through `point`, moved by `shift` along the normal.
    fn through(point: DVec3, normal: DVec3, shift: f64) -> Plane {
        Plane {
            normal,
            offset: point.dot(normal) + shift,
        }
    }

    /// Signed distance of `r`, positive on the side the normal points to.
    pub fn signed_distance(&self, r: DVec3) -> f64 {
        r.dot(self.normal) - self.offset
    }
}

/// The plane of triangle `t`.
pub fn face_plane(mesh: &TriMesh, t: u32) -> Plane {
    Plane::through(mesh.corners(t)[0], mesh.triangle_normal(t), 0.0)
}

/// An interior edge seen from its faces A (`first`) and B (`second`): unit normals, and the
/// in-face unit directions perpendicular to the edge pointing from the edge into each face.
struct EdgeFaces {
    point: DVec3,
    n_a: DVec3,
    t_a: DVec3,
    n_b: DVec3,
    t_b: DVec3,
}

enum EdgeGeometry {
    Interior(EdgeFaces),
    /// The edge of an open mesh's only face there: a point of it and t_A.
    Border {
        point: DVec3,
        t_a: DVec3,
    },
}

/// Direction perpendicular to a face's side, pointing into the face, for a face with unit
/// normal `normal` that traverses the side along `along` (counter-clockwise: interior on the left).
fn into_face(normal: DVec3, along: DVec3) -> DVec3 {
    normal.cross(along).normalize_or_zero()
}

fn edge_geometry(mesh: &TriMesh, topology: &Topology, e: u32) -> EdgeGeometry {
    let edge = topology.edges()[e as usize];
    let [point, q] = edge.vertices.map(|v| mesh.vertices[v as usize]);
    let along = (q - point).normalize_or_zero();
    let n_a = mesh.triangle_normal(edge.first.triangle);
    let t_a = into_face(n_a, along);
    match edge.second {
        Some(second) => {
            let n_b = mesh.triangle_normal(second.triangle);
            EdgeGeometry::Interior(EdgeFaces {
                point,
                n_a,
                t_a,
                n_b,
                t_b: into_face(n_b, -along),
            })
        }
        None => EdgeGeometry::Border { point, t_a },
    }
}

impl EdgeFaces {
    /// Wall-side dihedral angle in [0, 2 pi): the angle from t_A, turning into the wall
    /// (towards -n_A), to t_B. Convex cube edge pi/2, flat pi, room-corner edge 3 pi/2.
    fn dihedral(&self) -> f64 {
        let phi = self.t_b.dot(-self.n_a).atan2(self.t_b.dot(self.t_a));
        if phi < 0.0 {
            phi + TAU
        } else {
            phi
        }
    }

    /// Plane C (eq. 19-20 as corrected): parallel to the edge, meeting both faces at in-face
    /// distance `ka` from it; it lies `ka cos(phi / 2)` from the edge towards the wall, which
    /// is h_C = p (h_A + h_B -+ k a sqrt(1 - q^2)), cutting convex and filling concave edges.
    fn plane(&self, ka: f64) -> Plane {
        let phi = self.dihedral();
        let normal_sum = self.n_a + self.n_b;
        let tangent_sum = self.t_a + self.t_b;
        // n_A + n_B = -2 sin(phi/2) w and t_A + t_B = 2 cos(phi/2) w, w the wall-side bisector:
        // use whichever is longer, so near-knife edges (n_A + n_B -> 0) stay well defined.
        let normal = if normal_sum.length_squared() >= tangent_sum.length_squared() {
            normal_sum.normalize()
        } else if phi < PI {
            -tangent_sum.normalize()
        } else {
            tangent_sum.normalize()
        };
        Plane::through(self.point, normal, -ka * (0.5 * phi).cos())
    }
}

/// Wall-side dihedral angle phi in [0, 2 pi) of an interior edge; `None` on a border edge.
pub fn edge_dihedral(mesh: &TriMesh, topology: &Topology, e: u32) -> Option<f64> {
    match edge_geometry(mesh, topology, e) {
        EdgeGeometry::Interior(faces) => Some(faces.dihedral()),
        EdgeGeometry::Border { .. } => None,
    }
}

/// Plane of edge `e`. An interior edge gets plane C (eq. 19-20, corrected). A border edge of an
/// open mesh is the knife edge of a thin shell (the phi -> 0 limit): normal -t_A, pointing out
/// past the edge, and the plane `ka` inside the face (one-sided).
pub fn edge_plane(mesh: &TriMesh, topology: &Topology, e: u32, ka: f64) -> Plane {
    match edge_geometry(mesh, topology, e) {
        EdgeGeometry::Interior(faces) => faces.plane(ka),
        EdgeGeometry::Border { point, t_a } => knife_plane(point, -t_a, ka),
    }
}

/// One-sided knife plane of a shell's border: fluid side `normal`, `ka` inside the sheet.
fn knife_plane(point: DVec3, normal: DVec3, ka: f64) -> Plane {
    Plane::through(point, normal, -ka)
}

/// The corner of a triangle at one of its vertices.
struct Corner {
    /// Interior angle theta_i.
    angle: f64,
    /// Unit bisector of the corner, pointing into the triangle.
    bisector: DVec3,
    normal: DVec3,
    /// Unit direction of the side (v, x), shared with the previous triangle of the fan.
    trailing_side: DVec3,
    /// Edge id of the side (v, y), shared with the next triangle of the fan.
    leading_edge: u32,
}

fn corner(mesh: &TriMesh, topology: &Topology, t: u32, v: u32) -> Corner {
    let triangle = mesh.triangles[t as usize];
    let j = corner_of(triangle, v);
    let p = mesh.vertices[v as usize];
    let u1 = (mesh.vertices[triangle[(j + 1) % 3] as usize] - p).normalize_or_zero();
    let u2 = (mesh.vertices[triangle[(j + 2) % 3] as usize] - p).normalize_or_zero();
    Corner {
        angle: u1.cross(u2).length().atan2(u1.dot(u2)),
        bisector: (u1 + u2).normalize_or_zero(),
        normal: mesh.triangle_normal(t),
        trailing_side: u1,
        leading_edge: topology.triangle_edges(t)[(j + 2) % 3],
    }
}

fn corners(mesh: &TriMesh, topology: &Topology, v: u32) -> Vec<Corner> {
    topology
        .fan(v)
        .triangles
        .iter()
        .map(|&t| corner(mesh, topology, t, v))
        .collect()
}

/// Wall-side solid angle Omega at an interior vertex: the angle sum of the spherical polygon
/// cut out by the fan, sum_i phi_i - (N - 2) pi over its N edges (replacing the paper's
/// L'Huilier fan, eq. 25-27, which fails on flat and concave vertices). `None` on a border
/// vertex or a vertex of no triangle.
pub fn vertex_solid_angle(mesh: &TriMesh, topology: &Topology, v: u32) -> Option<f64> {
    let fan = topology.fan(v);
    if fan.is_border || fan.triangles.is_empty() {
        return None;
    }
    Some(solid_angle(mesh, topology, &corners(mesh, topology, v)))
}

/// Omega from a closed fan's corners, whose leading edges are then all interior.
fn solid_angle(mesh: &TriMesh, topology: &Topology, corners: &[Corner]) -> f64 {
    let angle_sum: f64 = corners
        .iter()
        .filter_map(|c| edge_dihedral(mesh, topology, c.leading_edge))
        .sum();
    angle_sum - (corners.len() as f64 - 2.0) * PI
}

/// Plane of vertex `v` (a vertex of at least one triangle).
///
/// Interior vertex (eq. 23-31, corrected): n = normalize(sum theta_i n_i), H = ka (1 - Omega /
/// (2 pi)), plane `r . n = P . n - H` with P the mesh's vertex. Convex tips (H > 0) are cut,
/// concave pits (H < 0) filled, flat vertices give the face plane.
///
/// Border vertex of an open mesh: a one-sided knife like a border edge, n = -normalize(sum
/// theta_i b_i) (b_i the corner bisectors, so n points out of the sheet), H = ka.
pub fn vertex_plane(mesh: &TriMesh, topology: &Topology, v: u32, ka: f64) -> Plane {
    let p = mesh.vertices[v as usize];
    let corners = corners(mesh, topology, v);
    // A vertex of no triangle is never a voxel's feature; it gets the plane through it.
    let Some(first) = corners.first() else {
        return Plane::through(p, DVec3::Z, 0.0);
    };
    if topology.fan(v).is_border {
        let bisector_sum: DVec3 = corners.iter().map(|c| c.angle * c.bisector).sum();
        // Where the bisectors cancel (a fan closing into a slit), the knife of the fan's
        // first border edge (v, x) stands in.
        let first_border_knife = -into_face(first.normal, first.trailing_side);
        knife_plane(p, (-bisector_sum).normalize_or(first_border_knife), ka)
    } else {
        let normal_sum: DVec3 = corners.iter().map(|c| c.angle * c.normal).sum();
        // Sums that cancel come only from degenerate folds; the first face stands in.
        let normal = normal_sum.normalize_or(first.normal);
        let omega = solid_angle(mesh, topology, &corners);
        Plane::through(p, normal, -ka * (1.0 - omega / TAU))
    }
}
