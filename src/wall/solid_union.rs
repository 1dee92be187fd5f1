//! The union of overlapping solids for the exact wall density (docs/method.md (M17)): the
//! divergence theorem of (M15)-(M16) over the union's boundary, each face counted only over its
//! part outside the other solids, so that an overlap counts once.
//!
//! Only convex components (solids or containers, [`super::convex_part`], which cuts the faces)
//! are clipped; other components are summed as before.
//!
//! - Within one wall, every face keeps its part outside the wall's other convex components.
//! - Across walls, each wall owns its solid minus the solids of the walls before it (static
//!   walls first, in scene order; then moving ones): its faces outside those solids plus the
//!   faces of their union that lie inside it, turned over. Each wall's term is then the integral
//!   over a closed solid of its own (the inside test by the face sum's sign keeps working), and
//!   a static wall never changes when a moving one passes through it. Static walls are clipped
//!   here once; a moving wall is clipped against the static ones each step, in its body frame
//!   ([`MovingCut::patch`]). Moving walls are not clipped against each other.
//!
//! Coincident faces: a point y of a face with normal n is covered by a solid when y + eps n
//! lies in it (the union goes on beyond the face). Where a face lies in the plane of another
//! solid's face, that decides opposite-facing faces (touching solids: both go); same-facing
//! ones (flush solids) would both stay, so a solid that comes first covers every face lying on
//! its own faces, and exactly one of two coincident same-facing faces is kept.

use glam::{DAffine3, DVec3};

use super::convex_part::{
    bounds, fan, moved_bounds, normal, uncovered, ConvexPart, Polygon, ON_PLANE,
};
use super::mesh::TriMesh;

/// One wall as the union sees it: the faces of its discrete boundary's mesh (normals out of
/// the solid; a container's inverted) in its body frame, the world frame at t = 0.
#[derive(Clone, Copy)]
pub struct UnionWall<'a> {
    pub mesh: &'a TriMesh,
    pub moving: bool,
}

/// What one wall's exact density integrates, from the union of the walls' solids.
#[derive(Clone, Debug, Default)]
pub struct WallSolid {
    /// The faces of the solid the wall owns, where they differ from its mesh's.
    pub surface: Option<TriMesh>,
    /// For a moving wall with static solids to cut: what to clip each step.
    pub cut: Option<MovingCut>,
}

/// A wall's own union: its faces outside its other convex components, and its convex parts
/// when every component is convex (then it takes part in unions with other walls).
struct OwnUnion {
    faces: Vec<[DVec3; 3]>,
    changed: bool,
    parts: Option<Vec<ConvexPart>>,
}

impl OwnUnion {
    fn of(mesh: &TriMesh, alone: bool, h: f64) -> OwnUnion {
        let tol = ON_PLANE * h;
        let components = components(mesh);
        let faces: Vec<[DVec3; 3]> = (0..mesh.triangles.len() as u32)
            .map(|t| mesh.corners(t))
            .collect();
        if alone && components.len() == 1 {
            // nothing to unite with
            return OwnUnion {
                faces,
                changed: false,
                parts: None,
            };
        }
        let parts: Vec<Option<ConvexPart>> = components
            .iter()
            .map(|c| ConvexPart::of(&c.iter().map(|&t| faces[t]).collect::<Vec<_>>(), h))
            .collect();
        let mut own = OwnUnion {
            faces: Vec::new(),
            changed: false,
            parts: None,
        };
        for (i, component) in components.iter().enumerate() {
            for &t in component {
                let tri = faces[t];
                if parts[i].is_none() {
                    own.faces.push(tri);
                    continue;
                }
                let others = parts.iter().enumerate().filter(|&(j, _)| j != i);
                let kept = uncovered(
                    vec![tri.to_vec()],
                    normal(&tri),
                    others.filter_map(|(j, p)| p.as_ref().map(|p| (p, j < i))),
                    tol,
                    &mut Vec::new(),
                );
                own.add(tri, &kept, tol);
            }
        }
        own.parts = parts.into_iter().collect();
        own
    }

    /// Adds what is kept of triangle `tri`.
    fn add(&mut self, tri: [DVec3; 3], kept: &[Polygon], tol: f64) {
        if kept.len() == 1 && kept[0] == tri {
            self.faces.push(tri);
        } else {
            self.changed = true;
            fan(kept, false, tol, &mut self.faces);
        }
    }

    fn parts(&self) -> &[ConvexPart] {
        self.parts.as_deref().unwrap_or(&[])
    }
}

/// The closed components of `mesh` (triangles joined through shared vertices), as triangle
/// indices.
fn components(mesh: &TriMesh) -> Vec<Vec<usize>> {
    let mut root: Vec<u32> = (0..mesh.vertices.len() as u32).collect();
    fn find(root: &mut [u32], mut v: u32) -> u32 {
        while root[v as usize] != v {
            root[v as usize] = root[root[v as usize] as usize];
            v = root[v as usize];
        }
        v
    }
    for t in &mesh.triangles {
        for k in 1..3 {
            let (a, b) = (find(&mut root, t[0]), find(&mut root, t[k]));
            root[a.max(b) as usize] = a.min(b);
        }
    }
    let mut index: Vec<Option<usize>> = vec![None; mesh.vertices.len()];
    let mut out: Vec<Vec<usize>> = Vec::new();
    for (i, t) in mesh.triangles.iter().enumerate() {
        let r = find(&mut root, t[0]) as usize;
        let c = *index[r].get_or_insert_with(|| {
            out.push(Vec::new());
            out.len() - 1
        });
        out[c].push(i);
    }
    out
}

/// The faces of the union of `walls` (each wall's own union, clipped by the others' solids;
/// an earlier wall's face wins where two coincide).
fn union_faces(walls: &[&OwnUnion], tol: f64) -> Vec<[DVec3; 3]> {
    let mut out = Vec::new();
    for (k, wall) in walls.iter().enumerate() {
        for tri in &wall.faces {
            let others = walls.iter().enumerate().filter(|&(j, _)| j != k);
            let kept = uncovered(
                vec![tri.to_vec()],
                normal(tri),
                others.flat_map(|(j, w)| w.parts().iter().map(move |p| (p, j < k))),
                tol,
                &mut Vec::new(),
            );
            fan(&kept, false, tol, &mut out);
        }
    }
    out
}

/// The parts of `faces` inside `parts`' solids (which come after the faces' own), turned over.
fn inside_turned(faces: &[[DVec3; 3]], parts: &[ConvexPart], tol: f64, out: &mut Vec<[DVec3; 3]>) {
    for tri in faces {
        let mut inside = Vec::new();
        uncovered(
            vec![tri.to_vec()],
            normal(tri),
            parts.iter().map(|p| (p, false)),
            tol,
            &mut inside,
        );
        fan(&inside, true, tol, out);
    }
}

/// The solid each of `walls` owns in the union of their solids (`None`: the wall takes no part,
/// a shell or a wall whose density is not exact), for kernel support `h`.
pub fn unite(walls: &[Option<UnionWall>], h: f64) -> Vec<WallSolid> {
    let tol = ON_PLANE * h;
    let alone = walls.iter().flatten().count() < 2;
    let own: Vec<Option<OwnUnion>> = walls
        .iter()
        .map(|w| w.map(|w| OwnUnion::of(w.mesh, alone, h)))
        .collect();
    let joins = |i: usize| own[i].as_ref().filter(|u| u.parts.is_some());
    let statics: Vec<usize> = (0..walls.len())
        .filter(|&i| joins(i).is_some() && walls[i].is_some_and(|w| !w.moving))
        .collect();
    let static_walls: Vec<&OwnUnion> = statics.iter().filter_map(|&i| joins(i)).collect();
    (0..walls.len())
        .map(|i| {
            let Some(u) = &own[i] else {
                return WallSolid::default();
            };
            let mut faces = u.faces.clone();
            let mut changed = u.changed;
            let mut cut = None;
            if joins(i).is_some() {
                match statics.iter().position(|&s| s == i) {
                    // a static wall owns its solid minus the static solids before it
                    Some(k) if k > 0 => {
                        let earlier = &static_walls[..k];
                        faces.clear();
                        let solids = earlier.iter().flat_map(|w| w.parts()).map(|p| (p, true));
                        for tri in &u.faces {
                            let kept = uncovered(
                                vec![tri.to_vec()],
                                normal(tri),
                                solids.clone(),
                                tol,
                                &mut Vec::new(),
                            );
                            if !(kept.len() == 1 && kept[0] == tri) {
                                changed = true;
                            }
                            fan(&kept, false, tol, &mut faces);
                        }
                        let before = faces.len();
                        inside_turned(&union_faces(earlier, tol), u.parts(), tol, &mut faces);
                        changed |= faces.len() > before;
                    }
                    Some(_) => {}
                    None if !static_walls.is_empty() => {
                        cut = Some(MovingCut::new(u, &static_walls, tol));
                    }
                    None => {}
                }
            }
            WallSolid {
                surface: changed.then(|| soup(&faces)),
                cut,
            }
        })
        .collect()
}

/// Triangles as a mesh (three vertices each).
fn soup(faces: &[[DVec3; 3]]) -> TriMesh {
    TriMesh {
        vertices: faces.iter().flatten().copied().collect(),
        triangles: (0..faces.len() as u32)
            .map(|t| [3 * t, 3 * t + 1, 3 * t + 2])
            .collect(),
    }
}

/// What a moving wall clips each step: its own union's faces and convex parts (body frame),
/// and the static walls' convex parts and the faces of their union (world frame).
#[derive(Clone, Debug)]
pub struct MovingCut {
    faces: Vec<[DVec3; 3]>,
    parts: Vec<ConvexPart>,
    static_parts: Vec<ConvexPart>,
    /// The static union's faces with their bounds.
    static_faces: Vec<([DVec3; 3], DVec3, DVec3)>,
    tol: f64,
}

impl MovingCut {
    fn new(own: &OwnUnion, statics: &[&OwnUnion], tol: f64) -> MovingCut {
        MovingCut {
            faces: own.faces.clone(),
            parts: own.parts().to_vec(),
            static_parts: statics.iter().flat_map(|w| w.parts()).cloned().collect(),
            static_faces: union_faces(statics, tol)
                .into_iter()
                .map(|t| {
                    let (lo, hi) = bounds(&t);
                    (t, lo, hi)
                })
                .collect(),
            tol,
        }
    }

    /// This step's patch for the wall at the pose `body_from_world`: its faces' parts inside
    /// the static solids and the static union's faces inside its solid, both turned over (in
    /// the body frame). Added to the wall's faces, they bound the part of its solid outside
    /// the static ones.
    pub fn patch(&self, body_from_world: &DAffine3, patch: &mut UnionPatch) {
        patch.clear();
        let tol = self.tol;
        let statics: Vec<ConvexPart> = self
            .static_parts
            .iter()
            .map(|p| p.moved(body_from_world))
            .collect();
        let mut removed = Vec::new();
        for tri in &self.faces {
            removed.clear();
            let solids = statics.iter().map(|p| (p, true));
            uncovered(vec![tri.to_vec()], normal(tri), solids, tol, &mut removed);
            fan(&removed, true, tol, &mut patch.triangles);
        }
        // the wall's solid in the world, where it is bounded (a container's is not)
        let world_from_body = body_from_world.inverse();
        let reach = self
            .parts
            .iter()
            .map(|p| (!p.container).then(|| moved_bounds(p.lo, p.hi, &world_from_body)))
            .collect::<Option<Vec<_>>>();
        let mut turned = Vec::new();
        for (tri, lo, hi) in &self.static_faces {
            let near =
                |&(a, b): &(DVec3, DVec3)| hi.cmpge(a - tol).all() && lo.cmple(b + tol).all();
            if reach.as_ref().is_some_and(|r| !r.iter().any(near)) {
                continue;
            }
            turned.clear();
            let tri = tri.map(|v| body_from_world.transform_point3(v));
            inside_turned(&[tri], &self.parts, tol, &mut turned);
            patch.triangles.extend_from_slice(&turned);
        }
        patch
            .bounds
            .extend(patch.triangles.iter().map(|t| bounds(t)));
    }
}

/// A moving wall's faces this step besides its own (body frame): added to them, they bound
/// the part of its solid outside the static walls' ([`MovingCut::patch`]).
#[derive(Clone, Debug, Default)]
pub struct UnionPatch {
    triangles: Vec<[DVec3; 3]>,
    bounds: Vec<(DVec3, DVec3)>,
}

impl UnionPatch {
    fn clear(&mut self) {
        self.triangles.clear();
        self.bounds.clear();
    }

    /// The patch's triangles whose bounds come within `h` of `p`.
    pub fn near(&self, p: DVec3, h: f64) -> impl Iterator<Item = [DVec3; 3]> + '_ {
        self.triangles
            .iter()
            .zip(&self.bounds)
            .filter(move |(_, (lo, hi))| p.cmpge(*lo - h).all() && p.cmple(*hi + h).all())
            .map(|(t, _)| *t)
    }

    pub fn len(&self) -> usize {
        self.triangles.len()
    }

    pub fn is_empty(&self) -> bool {
        self.triangles.is_empty()
    }

    pub fn heap_bytes(&self) -> usize {
        self.triangles.capacity() * std::mem::size_of::<[DVec3; 3]>()
            + self.bounds.capacity() * std::mem::size_of::<(DVec3, DVec3)>()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const H: f64 = 0.1;

    /// The volume a closed set of triangles bounds (the divergence theorem, like (M15)).
    fn volume(faces: &[[DVec3; 3]]) -> f64 {
        faces
            .iter()
            .map(|[a, b, c]| a.dot(b.cross(*c)))
            .sum::<f64>()
            / 6.0
    }

    fn area(faces: &[[DVec3; 3]]) -> f64 {
        faces
            .iter()
            .map(|t| 0.5 * (t[1] - t[0]).cross(t[2] - t[0]).length())
            .sum()
    }

    fn cube(lo: [f64; 3], hi: [f64; 3]) -> TriMesh {
        TriMesh::from_box(DVec3::from_array(lo), DVec3::from_array(hi))
    }

    fn join(meshes: &[TriMesh]) -> TriMesh {
        let mut all = TriMesh::default();
        for m in meshes {
            let base = all.vertices.len() as u32;
            all.vertices.extend(&m.vertices);
            all.triangles
                .extend(m.triangles.iter().map(|t| t.map(|v| v + base)));
        }
        all
    }

    fn faces_of(mesh: &TriMesh) -> Vec<[DVec3; 3]> {
        (0..mesh.triangles.len() as u32)
            .map(|t| mesh.corners(t))
            .collect()
    }

    #[test]
    fn boxes_are_convex_solids_or_containers_and_an_l_is_neither() {
        let solid = cube([0.0; 3], [1.0; 3]);
        let part = ConvexPart::of(&faces_of(&solid), H).unwrap();
        assert!(!part.container && part.planes.len() == 6);
        let mut room = solid.clone();
        room.invert();
        assert!(ConvexPart::of(&faces_of(&room), H).unwrap().container);
        // an L: two boxes sharing a face, as one closed surface
        let l = TriMesh {
            vertices: [
                [0.0, 0.0],
                [2.0, 0.0],
                [2.0, 1.0],
                [1.0, 1.0],
                [1.0, 2.0],
                [0.0, 2.0],
            ]
            .iter()
            .flat_map(|&[x, z]| [DVec3::new(x, 0.0, z), DVec3::new(x, 1.0, z)])
            .collect(),
            triangles: Vec::new(),
        };
        let mut l = l;
        for i in 0..6u32 {
            let j = (i + 1) % 6;
            l.triangles.push([2 * i, 2 * j, 2 * j + 1]);
            l.triangles.push([2 * i, 2 * j + 1, 2 * i + 1]);
        }
        for [a, b, c] in [[0, 1, 2], [0, 2, 3], [0, 3, 5], [3, 4, 5]] {
            l.triangles.push([2 * a, 2 * c, 2 * b]);
            l.triangles.push([2 * a + 1, 2 * b + 1, 2 * c + 1]);
        }
        l.orient_outward();
        assert!(l.is_closed_and_oriented());
        assert!(ConvexPart::of(&faces_of(&l), H).is_none());
    }

    #[test]
    fn two_overlapping_boxes_bound_their_union() {
        let mesh = join(&[cube([0.0; 3], [2.0; 3]), cube([1.0; 3], [3.0; 3])]);
        let own = OwnUnion::of(&mesh, true, H);
        assert!(own.changed);
        assert!(
            (volume(&own.faces) - 15.0).abs() < 1e-12,
            "{}",
            volume(&own.faces)
        );
        // 2 x 24 minus the 3 unit squares each box hides of the other
        assert!((area(&own.faces) - 42.0).abs() < 1e-12);
    }

    #[test]
    fn touching_and_flush_boxes_keep_one_face_of_each_pair() {
        // touching at x = 1 (opposite-facing); overlapping in x in [0.5, 1]; in both, the
        // other faces flush (same-facing): the union is a 2 x 1 x 1 box
        for x0 in [1.0, 0.5] {
            let mesh = join(&[
                cube([0.0; 3], [1.0; 3]),
                cube([x0, 0.0, 0.0], [2.0, 1.0, 1.0]),
            ]);
            let own = OwnUnion::of(&mesh, true, H);
            let (v, a) = (volume(&own.faces), area(&own.faces));
            assert!(
                (v - 2.0).abs() < 1e-12 && (a - 10.0).abs() < 1e-12,
                "{x0}: {v}, {a}"
            );
        }
    }

    /// A static 4 x 4 x 2 room (a container) and `post`, united.
    fn room_and(post: &TriMesh, moving: bool) -> Vec<WallSolid> {
        let mut room = cube([0.0; 3], [4.0, 4.0, 2.0]);
        room.invert();
        let walls = [
            Some(UnionWall {
                mesh: &room,
                moving: false,
            }),
            Some(UnionWall { mesh: post, moving }),
        ];
        unite(&walls, H)
    }

    #[test]
    fn a_wall_owns_its_solid_outside_the_earlier_walls() {
        // a box poking through the room's floor, touching its ceiling
        let post = cube([1.0, 1.0, -1.0], [2.0, 3.0, 2.0]);
        for moving in [false, true] {
            let solids = room_and(&post, moving);
            assert!(solids[0].surface.is_none() && solids[0].cut.is_none());
            let faces = if moving {
                let mut patch = UnionPatch::default();
                let cut = solids[1].cut.as_ref().unwrap();
                cut.patch(&DAffine3::IDENTITY, &mut patch);
                let mut all = faces_of(&post);
                all.extend(&patch.triangles);
                all
            } else {
                faces_of(solids[1].surface.as_ref().unwrap())
            };
            // the post inside the room: 1 x 2 x 2
            assert!((volume(&faces) - 4.0).abs() < 1e-12, "{}", volume(&faces));
            if !moving {
                assert!((area(&faces) - 16.0).abs() < 1e-12, "{}", area(&faces));
            }
        }
    }

    #[test]
    fn a_moving_wall_is_clipped_in_its_body_frame() {
        let post = cube([-0.5, -1.0, -0.5], [0.5, 1.0, 0.5]);
        let solids = room_and(&post, true);
        assert!(solids[1].surface.is_none());
        let cut = solids[1].cut.as_ref().unwrap();
        let mut patch = UnionPatch::default();
        let mut volume_at = |world_from_body: DAffine3| {
            cut.patch(&world_from_body.inverse(), &mut patch);
            let mut all = faces_of(&post);
            all.extend(&patch.triangles);
            (volume(&all), patch.len())
        };
        // turned 0.5 rad about z, its centre on the floor: half of it is in the room
        let turned = DAffine3::from_rotation_translation(
            glam::DQuat::from_rotation_z(0.5),
            DVec3::new(2.0, 2.0, 0.0),
        );
        let (v, _) = volume_at(turned);
        assert!((v - 1.0).abs() < 1e-9, "{v}");
        // standing on the floor (coincident faces): all of it, and a patch that swaps its
        // bottom for the floor's piece
        let (v, n) = volume_at(DAffine3::from_translation(DVec3::new(2.0, 2.0, 0.5)));
        assert!((v - 2.0).abs() < 1e-12 && n > 0, "{v}, {n}");
        // clear of the room's faces: no patch
        let (v, n) = volume_at(DAffine3::from_translation(DVec3::new(2.0, 2.0, 1.0)));
        assert!((v - 2.0).abs() < 1e-12 && n == 0, "{v}, {n}");
    }
}
