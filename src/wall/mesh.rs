//! Triangle meshes: loading (OBJ, STL, PLY), validation, rigid placement, and the generalized
//! winding number used as the independent inside/outside test (SPEC sec. 6, 8).

use std::f64::consts::PI;

use glam::{DMat3, DVec3};
use rustc_hash::FxHashMap;

/// A triangle mesh in its own frame. Each triangle is counter-clockwise seen from the side its
/// normal `(b - a) x (c - a)` points to; for a wall that side is the fluid.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct TriMesh {
    pub vertices: Vec<DVec3>,
    pub triangles: Vec<[u32; 3]>,
}

/// Why a mesh cannot be used as a wall. Every message is one line that starts with the file (or
/// a label such as "box wall") and names the first offending element. Indices are 0-based
/// positions in the loaded mesh (after OBJ/STL vertex welding), so coordinates are printed too;
/// a loader's own errors number elements as they stand in the file instead, and say so.
#[derive(Debug, thiserror::Error)]
pub enum MeshError {
    /// The OS error is part of the message and deliberately not a `source`: callers print the
    /// whole chain of causes, which would repeat it.
    #[error("{label}: cannot read: {error}")]
    Io {
        label: String,
        error: std::io::Error,
    },
    /// `message` names the format and the problem, e.g. "binary STL truncated: ...".
    #[error("{label}: {message}")]
    Parse { label: String, message: String },
    #[error("{label}: unsupported format ({reason})")]
    UnsupportedFormat { label: String, reason: String },
    #[error("{label}: mesh has no triangles")]
    Empty { label: String },
    /// `vertex` says which vertex, e.g. "vertex 3" or, from a loader, "OBJ vertex 4 (counting
    /// from 0 in file order; line 5, `f` index 5)".
    #[error("{label}: {vertex} is {what}: {}", fmt_point(*.at))]
    NonFiniteVertex {
        label: String,
        vertex: String,
        what: &'static str,
        at: DVec3,
    },
    #[error(
        "{label}: triangle {triangle} refers to vertex {index}, but the mesh has \
         {vertex_count} vertices (index out of range)"
    )]
    IndexOutOfRange {
        label: String,
        triangle: u32,
        index: u32,
        vertex_count: usize,
    },
    #[error("{label}: triangle {triangle} is degenerate ({reason})")]
    DegenerateTriangle {
        label: String,
        triangle: u32,
        reason: String,
    },
    #[error(
        "{label}: edge ({}, {}) at {} is shared by {count} triangles (non-manifold)",
        .edge[0], .edge[1], fmt_segment(.at)
    )]
    NonManifoldEdge {
        label: String,
        edge: [u32; 2],
        at: [DVec3; 2],
        count: usize,
    },
    #[error(
        "{label}: triangles {} and {} traverse edge ({}, {}) in the same direction \
         (inconsistent orientation)",
        .triangles[0], .triangles[1], .edge[0], .edge[1]
    )]
    InconsistentOrientation {
        label: String,
        triangles: [u32; 2],
        edge: [u32; 2],
    },
    #[error(
        "{label}: vertex {vertex} at {} is non-manifold (its triangles do not form one fan)",
        fmt_point(*.at)
    )]
    NonManifoldVertex {
        label: String,
        vertex: u32,
        at: DVec3,
    },
    #[error(
        "{label}: mesh is open (edge ({}, {}) at {} has only one triangle), but a {wall} wall \
         needs a closed mesh; use a shell wall for open meshes",
        .edge[0], .edge[1], fmt_segment(.at)
    )]
    OpenMesh {
        label: String,
        edge: [u32; 2],
        at: [DVec3; 2],
        wall: &'static str,
    },
    #[error("{label}: {message}")]
    InvalidParameter { label: String, message: String },
}

fn fmt_point(p: DVec3) -> String {
    format!("({}, {}, {})", p.x, p.y, p.z)
}

fn fmt_segment(s: &[DVec3; 2]) -> String {
    format!("{}-{}", fmt_point(s[0]), fmt_point(s[1]))
}

/// Triangles with less area than this fraction of the squared bounding-box diagonal are rejected.
const DEGENERATE_AREA_FRACTION: f64 = 1e-12;

impl TriMesh {
    /// The axis-aligned box `[min, max]`: 8 vertices, 12 triangles, normals pointing out.
    pub fn from_box(min: DVec3, max: DVec3) -> TriMesh {
        // Vertex i has x = max.x if bit 0 is set, y from bit 1, z from bit 2.
        let vertices = (0..8)
            .map(|i| {
                DVec3::new(
                    if i & 1 == 0 { min.x } else { max.x },
                    if i & 2 == 0 { min.y } else { max.y },
                    if i & 4 == 0 { min.z } else { max.z },
                )
            })
            .collect();
        // Faces -x, +x, -y, +y, -z, +z, each counter-clockwise seen from outside.
        let quads: [[u32; 4]; 6] = [
            [0, 4, 6, 2],
            [1, 3, 7, 5],
            [0, 1, 5, 4],
            [2, 6, 7, 3],
            [0, 2, 3, 1],
            [4, 5, 7, 6],
        ];
        let triangles = quads
            .iter()
            .flat_map(|&[a, b, c, d]| [[a, b, c], [a, c, d]])
            .collect();
        TriMesh {
            vertices,
            triangles,
        }
    }

    /// Places the mesh: scale, then rotate about x, then y, then z (degrees), then translate
    /// (SPEC sec. 11). A negative scale mirrors the mesh; triangles are then flipped so that
    /// the normals keep pointing out of the (mirrored) solid.
    pub fn transform(&mut self, scale: f64, rotate_deg: DVec3, translate: DVec3) {
        let rotation = DMat3::from_rotation_z(rotate_deg.z.to_radians())
            * DMat3::from_rotation_y(rotate_deg.y.to_radians())
            * DMat3::from_rotation_x(rotate_deg.x.to_radians());
        for v in &mut self.vertices {
            *v = rotation * (*v * scale) + translate;
        }
        if scale < 0.0 {
            self.invert();
        }
    }

    /// Flips every triangle's orientation (a solid becomes a container and vice versa).
    pub fn invert(&mut self) {
        for t in &mut self.triangles {
            t.swap(1, 2);
        }
    }

    /// Signed volume enclosed by the triangles: the sum of det(a, b, c) / 6 over all triangles
    /// (taken about the bounding-box centre, which does not change it for a closed mesh but
    /// keeps the products small). Positive for a closed mesh whose normals point out, negative
    /// for one turned inside out; meaningless for an open mesh.
    pub fn signed_volume(&self) -> f64 {
        let (lo, hi) = self.bounds();
        let o = 0.5 * (lo + hi);
        (0..self.triangles.len() as u32)
            .map(|t| {
                let [a, b, c] = self.corners(t).map(|v| v - o);
                a.dot(b.cross(c))
            })
            .sum::<f64>()
            / 6.0
    }

    /// True when every edge is used by exactly two triangles that traverse it in opposite
    /// directions (closed and consistently oriented; indices must be in range).
    pub fn is_closed_and_oriented(&self) -> bool {
        let mut directed: FxHashMap<[u32; 2], u32> = FxHashMap::default();
        for tri in &self.triangles {
            for j in 0..3 {
                *directed.entry([tri[j], tri[(j + 1) % 3]]).or_insert(0) += 1;
            }
        }
        directed
            .iter()
            .all(|(&[a, b], &n)| n == 1 && directed.get(&[b, a]) == Some(&1))
    }

    /// Turns a closed, consistently oriented mesh whose signed volume is negative (inside out:
    /// every normal points into the solid) the right way out by flipping every triangle, so the
    /// normals point out of the enclosed volume as the rest of the crate assumes. Returns
    /// whether it flipped. Open or inconsistent meshes are left alone (their side is not
    /// defined by a volume). The sign is the whole mesh's: a solid with a cavity keeps its
    /// inward-facing cavity, but of two disjoint solids only the larger decides.
    pub fn orient_outward(&mut self) -> bool {
        let flip = self.is_closed_and_oriented() && self.signed_volume() < 0.0;
        if flip {
            self.invert();
        }
        flip
    }

    /// Axis-aligned bounds of all vertices; `(+inf, -inf)` for a mesh without vertices.
    pub fn bounds(&self) -> (DVec3, DVec3) {
        self.vertices
            .iter()
            .fold((DVec3::INFINITY, DVec3::NEG_INFINITY), |(lo, hi), &v| {
                (lo.min(v), hi.max(v))
            })
    }

    /// The three corner positions of triangle `t`.
    pub fn corners(&self, t: u32) -> [DVec3; 3] {
        self.triangles[t as usize].map(|i| self.vertices[i as usize])
    }

    /// Unit normal of triangle `t`, `(b - a) x (c - a)` normalized.
    pub fn triangle_normal(&self, t: u32) -> DVec3 {
        let [a, b, c] = self.corners(t);
        (b - a).cross(c - a).normalize_or_zero()
    }

    /// Generalized winding number of `p`: the triangles' signed solid angles seen from `p`,
    /// summed and divided by 4 pi (Van Oosterom & Strackee 1983). 1 inside a closed,
    /// outward-oriented mesh, 0 outside, fractional near an open mesh.
    pub fn winding_number(&self, p: DVec3) -> f64 {
        let total: f64 = (0..self.triangles.len() as u32)
            .map(|t| {
                let [a, b, c] = self.corners(t).map(|v| v - p);
                let (la, lb, lc) = (a.length(), b.length(), c.length());
                let numerator = a.dot(b.cross(c));
                let denominator = la * lb * lc + a.dot(b) * lc + a.dot(c) * lb + b.dot(c) * la;
                2.0 * numerator.atan2(denominator)
            })
            .sum();
        total / (4.0 * PI)
    }

    /// Rejects empty meshes, non-finite coordinates, out-of-range indices and degenerate
    /// triangles (a repeated index, or area below 1e-12 x the squared bounding-box diagonal).
    /// Topology (manifoldness, orientation) is checked by [`crate::wall::topology::Topology`].
    pub fn validate(&self, label: &str) -> Result<(), MeshError> {
        let label = || label.to_string();
        if self.triangles.is_empty() {
            return Err(MeshError::Empty { label: label() });
        }
        if let Some((i, v)) = self
            .vertices
            .iter()
            .enumerate()
            .find(|(_, v)| !v.is_finite())
        {
            return Err(non_finite(label(), format!("vertex {i}"), *v));
        }
        for (t, tri) in self.triangles.iter().enumerate() {
            if let Some(&index) = tri.iter().find(|&&i| i as usize >= self.vertices.len()) {
                return Err(MeshError::IndexOutOfRange {
                    label: label(),
                    triangle: t as u32,
                    index,
                    vertex_count: self.vertices.len(),
                });
            }
        }
        let (lo, hi) = self.bounds();
        let min_area = DEGENERATE_AREA_FRACTION * (hi - lo).length_squared();
        for (t, &[a, b, c]) in self.triangles.iter().enumerate() {
            let reason = if a == b || a == c {
                format!("vertex {a} is repeated")
            } else if b == c {
                format!("vertex {b} is repeated")
            } else if self.triangle_area(t as u32) <= min_area {
                "zero area".to_string()
            } else {
                continue;
            };
            return Err(MeshError::DegenerateTriangle {
                label: label(),
                triangle: t as u32,
                reason,
            });
        }
        Ok(())
    }

    fn triangle_area(&self, t: u32) -> f64 {
        let [a, b, c] = self.corners(t);
        0.5 * (b - a).cross(c - a).length()
    }
}

pub(super) fn non_finite(label: String, vertex: String, at: DVec3) -> MeshError {
    let what = if at.is_nan() { "NaN" } else { "infinite" };
    MeshError::NonFiniteVertex {
        label,
        vertex,
        what,
        at,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn box_normals_point_out_and_winding_number_separates_inside() {
        let mesh = TriMesh::from_box(DVec3::ZERO, DVec3::new(2.0, 3.0, 4.0));
        let centre = DVec3::new(1.0, 1.5, 2.0);
        for t in 0..12 {
            let [a, b, c] = mesh.corners(t);
            let face_centre = (a + b + c) / 3.0;
            assert!(mesh.triangle_normal(t).dot(face_centre - centre) > 0.0);
        }
        assert!((mesh.winding_number(centre) - 1.0).abs() < 1e-12);
        assert!(mesh.winding_number(DVec3::new(2.5, 1.0, 1.0)).abs() < 1e-12);
    }

    #[test]
    fn transform_scales_then_rotates_x_y_z_then_translates() {
        let mut mesh = TriMesh {
            vertices: vec![DVec3::X],
            triangles: vec![],
        };
        // x -> 2x; about x: unchanged; about y by 90: (0, 0, -2); about z: unchanged; + (1, 0, 0).
        mesh.transform(2.0, DVec3::new(30.0, 90.0, 0.0), DVec3::X);
        assert!((mesh.vertices[0] - DVec3::new(1.0, 0.0, -2.0)).length() < 1e-12);
        let mut mesh = TriMesh {
            vertices: vec![DVec3::Y],
            triangles: vec![],
        };
        // y about x by 90 -> z; about y by 90 -> x; about z by 90 -> y.
        mesh.transform(1.0, DVec3::splat(90.0), DVec3::ZERO);
        assert!((mesh.vertices[0] - DVec3::Y).length() < 1e-12);
    }

    #[test]
    fn mirroring_keeps_normals_outward() {
        let mut mesh = TriMesh::from_box(DVec3::ZERO, DVec3::ONE);
        mesh.transform(-1.0, DVec3::ZERO, DVec3::ZERO);
        assert!((mesh.winding_number(DVec3::splat(-0.5)) - 1.0).abs() < 1e-12);
    }

    #[test]
    fn an_inside_out_closed_mesh_is_detected_and_flipped() {
        let cube = TriMesh::from_box(DVec3::ZERO, DVec3::new(2.0, 3.0, 4.0));
        assert!((cube.signed_volume() - 24.0).abs() < 1e-9);
        assert!(cube.is_closed_and_oriented());
        let mut reversed = cube.clone();
        reversed.invert();
        assert!((reversed.signed_volume() + 24.0).abs() < 1e-9);
        // The topology check cannot see it: the reversed cube is consistently oriented.
        crate::wall::topology::Topology::build(&reversed, "reversed").unwrap();
        let centre = DVec3::new(1.0, 1.5, 2.0);
        assert!((reversed.winding_number(centre) + 1.0).abs() < 1e-12);
        assert!(reversed.orient_outward());
        assert_eq!(reversed, cube);
        assert!((reversed.winding_number(centre) - 1.0).abs() < 1e-12);
        // Right way out already: nothing to do.
        assert!(!reversed.orient_outward());
        assert_eq!(reversed, cube);
        // Far from the origin the volume is as exact (it is taken about the box centre).
        let mut far = TriMesh::from_box(DVec3::splat(1e6), DVec3::splat(1e6 + 1.0));
        far.invert();
        assert!((far.signed_volume() + 1.0).abs() < 1e-6);
        assert!(far.orient_outward());
    }

    #[test]
    fn open_or_inconsistent_meshes_are_not_flipped() {
        // The cube without its last triangle: open, its "volume" is meaningless.
        let mut open = TriMesh::from_box(DVec3::ZERO, DVec3::ONE);
        open.invert();
        open.triangles.pop();
        assert!(!open.is_closed_and_oriented());
        let before = open.clone();
        assert!(!open.orient_outward());
        assert_eq!(open, before);
        // One triangle reversed: closed but inconsistent.
        let mut mixed = TriMesh::from_box(DVec3::ZERO, DVec3::ONE);
        mixed.invert();
        mixed.triangles[0].swap(1, 2);
        assert!(!mixed.is_closed_and_oriented());
        assert!(!mixed.orient_outward());
    }

    /// Writes `bytes` to a file named `name` in a fresh directory and loads it.
    fn load_bytes(name: &str, bytes: &[u8]) -> Result<TriMesh, MeshError> {
        let dir = std::env::temp_dir().join(format!("polywall_mesh_{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let path = dir.join(name);
        std::fs::write(&path, bytes).unwrap();
        TriMesh::load(&path)
    }

    fn message(name: &str, bytes: &[u8]) -> String {
        let message = load_bytes(name, bytes).unwrap_err().to_string();
        assert_eq!(message.lines().count(), 1, "{message}");
        assert!(message.contains(name), "{message}");
        message
    }

    fn binary_stl(count: u32, triangles: &[[[f32; 3]; 3]]) -> Vec<u8> {
        let mut b = vec![0u8; 80];
        b.extend(count.to_le_bytes());
        for t in triangles {
            b.extend([0f32, 0.0, 1.0].iter().flat_map(|f| f.to_le_bytes()));
            b.extend(t.iter().flatten().flat_map(|f| f.to_le_bytes()));
            b.extend([0u8, 0]);
        }
        b
    }

    const TRIANGLE: [[f32; 3]; 3] = [[0.0, 0.0, 0.0], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0]];

    #[test]
    fn loader_errors_are_one_line_with_the_file_format_and_problem() {
        let m = message("trunc.stl", &binary_stl(12, &[TRIANGLE; 3]));
        assert!(
            m.ends_with("trunc.stl: binary STL truncated: header says 12 triangles, file holds 3"),
            "{m}"
        );
        let m = message("tiny.stl", &[7u8; 37]);
        assert!(m.contains("binary STL truncated: 37 bytes"), "{m}");
        let mut long = binary_stl(1, &[TRIANGLE; 2]);
        long.truncate(long.len() - 10);
        let m = message("long.stl", &long);
        assert!(
            m.contains("binary STL has 40 bytes after its 1 triangles"),
            "{m}"
        );
        let mut nan = TRIANGLE;
        nan[2][1] = f32::NAN;
        let m = message("nan.stl", &binary_stl(2, &[TRIANGLE, nan]));
        assert!(
            m.ends_with(
                "STL triangle 1 (counting from 0 in file order) corner 2 is NaN: (0, NaN, 0)"
            ),
            "{m}"
        );
        let m = message(
            "ascii.stl",
            b"solid\nfacet normal 0 0 1\nouter loop\nvertex 0 0 0\nvertex 1 0 0\nvertex 0 1 zero\n",
        );
        assert!(
            m.contains("ASCII STL parse error in facet 0 (counting from 0): invalid float"),
            "{m}"
        );
        let mut solid_binary =
            binary_stl(1, &[[[0.0, 0.0, 1e-3], [1.0, 0.5, 0.0], [0.2, 1.0, 0.0]]]);
        solid_binary[..6].copy_from_slice(b"solid ");
        solid_binary[12] = 0xff;
        let m = message("solid.stl", &solid_binary[..solid_binary.len() - 1]);
        assert!(
            m.contains(
                "ASCII STL parse error at line 1: not UTF-8 text; if it is a binary STL, \
                 it is 133 bytes where its header's triangle count needs 134"
            ),
            "{m}"
        );

        let m = message("garbage.obj", &[0xff, 0xfe, 0x00, 0x81, b'\n', 0x90]);
        assert!(
            m.ends_with("garbage.obj: OBJ parse error at line 1: not UTF-8 text"),
            "{m}"
        );
        let m = message(
            "wall.obj",
            b"v 0 0 0\nv 1 0 0\n# c\nv 0 1 0\n\nv 1 x 0\nf 1 2 3\n",
        );
        assert!(
            m.ends_with("wall.obj: OBJ parse error at line 6: position parse error: \"v 1 x 0\""),
            "{m}"
        );
        let m = message("face.obj", b"v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\nf 1 2 9\n");
        assert!(
            m.contains("OBJ parse error at line 5: face vertex index out of bounds"),
            "{m}"
        );
        // Vertex 1 duplicates vertex 0, so welding would have numbered the NaN 3.
        let m = message(
            "mesh.obj",
            b"v 0 0 0\nv 0 0 0\nv 1 0 0\nv 0 1 0\nv nan 0 1\nf 1 3 4\nf 3 4 5\n",
        );
        assert!(
            m.ends_with(
                "mesh.obj: OBJ vertex 4 (counting from 0 in file order; line 5, `f` index 5) \
                 is NaN: (NaN, 0, 1)"
            ),
            "{m}"
        );
        let m = message("huge.obj", b"v 0 0 0\nv 1e39 0 0\nv 0 1 0\nf 1 2 3\n");
        assert!(
            m.contains("OBJ vertex 1") && m.contains("is infinite: (inf, 0, 0)"),
            "{m}"
        );

        let header = "ply\nformat binary_little_endian 1.0\nelement vertex 3\nproperty float x\n\
                      property float y\nproperty float z\nelement face 1\n\
                      property list uchar int vertex_indices\nend_header\n";
        let m = message("short.ply", &[header.as_bytes(), &[0u8; 20]].concat());
        assert!(
            m.contains("short.ply: PLY parse error: ") && m.contains("end of file"),
            "{m}"
        );
        let m = message("random.ply", &[0x93u8; 64]);
        assert!(
            m.contains("PLY parse error: the file does not start with \"ply\""),
            "{m}"
        );
        let mut nan_ply = header.as_bytes().to_vec();
        for f in [0.0f32, 0.0, 0.0, 1.0, 0.0, 0.0, f32::NAN, 1.0, 0.0] {
            nan_ply.extend(f.to_le_bytes());
        }
        nan_ply.push(3);
        for i in 0i32..3 {
            nan_ply.extend(i.to_le_bytes());
        }
        let m = message("nan.ply", &nan_ply);
        assert!(
            m.ends_with("PLY vertex 2 (counting from 0 in file order) is NaN: (NaN, 1, 0)"),
            "{m}"
        );

        // The OS error once, not twice (callers print the chain of causes).
        let missing = std::env::temp_dir().join("polywall_no_such_mesh.obj");
        let error = TriMesh::load(&missing).unwrap_err();
        assert!(std::error::Error::source(&error).is_none());
        let m = error.to_string();
        assert_eq!(m.matches("os error").count(), 1, "{m}");
        assert!(
            m.contains("polywall_no_such_mesh.obj: cannot read: "),
            "{m}"
        );
    }

    #[test]
    fn a_binary_stl_whose_header_starts_with_solid_loads() {
        let quad = [
            [[0.0, 0.0, 0.0], [1.0, 0.0, 0.0], [1.0, 1.0, 0.0]],
            [[0.0, 0.0, 0.0], [1.0, 1.0, 0.0], [0.0, 1.0, 0.0]],
        ];
        let mut stl = binary_stl(2, &quad);
        stl[..11].copy_from_slice(b"solid quad ");
        let mesh = load_bytes("quad.stl", &stl).unwrap();
        assert_eq!((mesh.vertices.len(), mesh.triangles.len()), (4, 2));
    }
}
