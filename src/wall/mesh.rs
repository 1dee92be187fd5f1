//! Triangle meshes: loading (OBJ, STL, PLY), validation, rigid placement, and the generalized
//! winding number used as the independent inside/outside test (SPEC sec. 6, 8).

use std::f64::consts::PI;
use std::fs::File;
use std::io::BufReader;
use std::path::Path;

use glam::{DMat3, DVec3};
use rustc_hash::FxHashMap;

/// A triangle mesh in its own frame. Each triangle is counter-clockwise seen from the side its
/// normal `(b - a) x (c - a)` points to; for a wall that side is the fluid.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct TriMesh {
    pub vertices: Vec<DVec3>,
    pub triangles: Vec<[u32; 3]>,
}

/// Why a mesh cannot be used as a wall. Every message starts with the file (or a label such as
/// "box wall") and names the first offending element. Indices are 0-based positions in the
/// loaded mesh (after OBJ/STL vertex welding), so coordinates are printed too.
#[derive(Debug, thiserror::Error)]
pub enum MeshError {
    #[error("{label}: cannot read: {source}")]
    Io {
        label: String,
        #[source]
        source: std::io::Error,
    },
    #[error("{label}: cannot parse: {message}")]
    Parse { label: String, message: String },
    #[error("{label}: unsupported format ({reason})")]
    UnsupportedFormat { label: String, reason: String },
    #[error("{label}: mesh has no triangles")]
    Empty { label: String },
    #[error("{label}: vertex {vertex} has a {what} coordinate")]
    NonFiniteVertex {
        label: String,
        vertex: u32,
        what: &'static str,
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
    /// Loads a mesh by extension (case-insensitive): `.obj`, `.stl` (ASCII or binary) or `.ply`
    /// (ASCII or binary). Polygons are fan-triangulated; OBJ and STL vertices with exactly equal
    /// positions are welded (STL stores none shared; OBJ exporters split them at UV seams and
    /// between objects). The result is validated (see [`TriMesh::validate`]).
    pub fn load(path: &Path) -> Result<TriMesh, MeshError> {
        let label = path.display().to_string();
        let extension = path
            .extension()
            .and_then(|e| e.to_str())
            .map(str::to_ascii_lowercase);
        let mesh = match extension.as_deref() {
            Some("obj") => load_obj(path, &label)?,
            Some("stl") => load_stl(path, &label)?,
            Some("ply") => load_ply(path, &label)?,
            _ => {
                return Err(MeshError::UnsupportedFormat {
                    label,
                    reason: "expected a .obj, .stl or .ply file".into(),
                })
            }
        };
        mesh.validate(&label)?;
        Ok(mesh)
    }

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
            return Err(MeshError::NonFiniteVertex {
                label: label(),
                vertex: i as u32,
                what: if v.is_nan() { "NaN" } else { "infinite" },
            });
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

/// Builds a mesh from triangle corner positions, sharing vertices whose positions are exactly
/// equal (`-0.0` and `0.0` count as equal).
fn welded(corner_triangles: impl Iterator<Item = [DVec3; 3]>) -> TriMesh {
    let mut mesh = TriMesh::default();
    let mut index_of: FxHashMap<[u64; 3], u32> = FxHashMap::default();
    for corners in corner_triangles {
        let triangle = corners.map(|p| {
            // Adding 0.0 turns -0.0 into 0.0, so both weld.
            let key = (p + DVec3::ZERO).to_array().map(f64::to_bits);
            *index_of.entry(key).or_insert_with(|| {
                mesh.vertices.push(p);
                mesh.vertices.len() as u32 - 1
            })
        });
        mesh.triangles.push(triangle);
    }
    mesh
}

fn open(path: &Path, label: &str) -> Result<BufReader<File>, MeshError> {
    File::open(path)
        .map(BufReader::new)
        .map_err(|source| MeshError::Io {
            label: label.to_string(),
            source,
        })
}

fn parse_error(label: &str, message: impl std::fmt::Display) -> MeshError {
    MeshError::Parse {
        label: label.to_string(),
        message: message.to_string(),
    }
}

fn load_obj(path: &Path, label: &str) -> Result<TriMesh, MeshError> {
    let mut reader = open(path, label)?;
    // Positions only: `single_index: false` keeps one vertex per position even where the file
    // gives it several normals or texture coordinates.
    let options = tobj::LoadOptions {
        triangulate: true,
        single_index: false,
        ignore_points: true,
        ignore_lines: true,
    };
    // Materials are irrelevant to a wall; a missing .mtl must not fail the load.
    let (models, _materials) = tobj::load_obj_buf(&mut reader, &options, |_| {
        Err(tobj::LoadError::OpenFileFailed)
    })
    .map_err(|e| parse_error(label, e))?;
    let corners = models.iter().flat_map(|model| {
        let mesh = &model.mesh;
        let position = |i: u32| {
            let i = i as usize * 3;
            DVec3::new(
                mesh.positions[i] as f64,
                mesh.positions[i + 1] as f64,
                mesh.positions[i + 2] as f64,
            )
        };
        mesh.indices
            .chunks_exact(3)
            .map(move |t| [position(t[0]), position(t[1]), position(t[2])])
    });
    Ok(welded(corners))
}

fn load_stl(path: &Path, label: &str) -> Result<TriMesh, MeshError> {
    let mut reader = open(path, label)?;
    let triangles = stl_io::create_stl_reader(&mut reader)
        .and_then(|stl| stl.collect::<Result<Vec<_>, _>>())
        .map_err(|e| parse_error(label, e))?;
    let to_dvec3 = |v: stl_io::Vertex| DVec3::new(v[0] as f64, v[1] as f64, v[2] as f64);
    Ok(welded(
        triangles.into_iter().map(|t| t.vertices.map(to_dvec3)),
    ))
}

fn load_ply(path: &Path, label: &str) -> Result<TriMesh, MeshError> {
    use ply_rs_bw::parser::Parser;
    use ply_rs_bw::ply::{DefaultElement, Property};

    let mut reader = open(path, label)?;
    let ply = Parser::<DefaultElement>::new()
        .read_ply(&mut reader)
        .map_err(|e| parse_error(label, e))?;
    let unsupported = |reason: String| MeshError::UnsupportedFormat {
        label: label.to_string(),
        reason,
    };
    let scalar = |element: &DefaultElement, key: &str| match element.get(key) {
        Some(Property::Double(v)) => Some(*v),
        Some(p) => p.to_f32_lossy().map(f64::from),
        None => None,
    };
    let vertex_elements = ply
        .payload
        .get("vertex")
        .ok_or_else(|| unsupported("no \"vertex\" element".into()))?;
    let vertices = vertex_elements
        .iter()
        .enumerate()
        .map(
            |(i, v)| match (scalar(v, "x"), scalar(v, "y"), scalar(v, "z")) {
                (Some(x), Some(y), Some(z)) => Ok(DVec3::new(x, y, z)),
                _ => Err(unsupported(format!(
                    "vertex {i} lacks scalar x, y and z properties"
                ))),
            },
        )
        .collect::<Result<Vec<_>, _>>()?;
    let faces = ply
        .payload
        .get("face")
        .ok_or_else(|| unsupported("no \"face\" element".into()))?;
    let mut triangles = Vec::with_capacity(faces.len());
    for (f, face) in faces.iter().enumerate() {
        let indices = face
            .get("vertex_indices")
            .or_else(|| face.get("vertex_index"))
            .and_then(Property::to_u32_list)
            .ok_or_else(|| {
                unsupported(format!(
                    "face {f} lacks a non-negative integer vertex_indices list"
                ))
            })?;
        if indices.len() < 3 {
            return Err(parse_error(
                label,
                format!("face {f} has {} vertices, fewer than 3", indices.len()),
            ));
        }
        triangles.extend((1..indices.len() - 1).map(|i| [indices[0], indices[i], indices[i + 1]]));
    }
    Ok(TriMesh {
        vertices,
        triangles,
    })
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
}
