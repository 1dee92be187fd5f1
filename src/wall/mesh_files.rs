//! Reading mesh files: OBJ (tobj), ASCII and binary STL (stl_io) and PLY (ply-rs-bw), each
//! error one line naming the file, the format and the problem.

use std::path::Path;

use glam::DVec3;
use rustc_hash::FxHashMap;

use super::mesh::{non_finite, MeshError, TriMesh};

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
        let loader = match extension.as_deref() {
            Some("obj") => load_obj,
            Some("stl") => load_stl,
            Some("ply") => load_ply,
            _ => {
                return Err(MeshError::UnsupportedFormat {
                    label,
                    reason: "expected a .obj, .stl or .ply file".into(),
                })
            }
        };
        let bytes = std::fs::read(path).map_err(|error| MeshError::Io {
            label: label.clone(),
            error,
        })?;
        let mesh = loader(&bytes, &label)?;
        mesh.validate(&label)?;
        Ok(mesh)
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

fn parse_error(label: &str, message: impl std::fmt::Display) -> MeshError {
    MeshError::Parse {
        label: label.to_string(),
        message: message.to_string(),
    }
}

/// A line of a text file for an error message: lossy UTF-8, at most 60 characters, quoted with
/// escapes so that it stays on one line.
fn quote_line(line: &[u8]) -> String {
    let text = String::from_utf8_lossy(line);
    let text = text.trim();
    let mut short: String = text.chars().take(60).collect();
    if short.len() < text.len() {
        short.push_str("...");
    }
    format!("{short:?}")
}

/// The file's lines as byte slices without their line ends.
fn lines(bytes: &[u8]) -> impl Iterator<Item = &[u8]> {
    bytes
        .split(|&b| b == b'\n')
        .map(|l| l.strip_suffix(b"\r").unwrap_or(l))
}

const OBJ_OPTIONS: tobj::LoadOptions = tobj::LoadOptions {
    // Positions only: `single_index: false` keeps one vertex per position even where the file
    // gives it several normals or texture coordinates.
    triangulate: true,
    single_index: false,
    ignore_points: true,
    ignore_lines: true,
};

fn parse_obj(bytes: &[u8]) -> tobj::LoadResult {
    // Materials are irrelevant to a wall; a missing .mtl must not fail the load.
    tobj::load_obj_buf(&mut std::io::Cursor::new(bytes), &OBJ_OPTIONS, |_| {
        Err(tobj::LoadError::OpenFileFailed)
    })
}

/// tobj's error, with the line it stopped at. tobj reads line by line and gives up at the first
/// bad one, but does not say which: the shortest prefix of whole lines that fails is found by
/// bisection (only when the whole file failed, so a good file is parsed once).
fn obj_error(bytes: &[u8], label: &str, error: tobj::LoadError) -> MeshError {
    let what = match error {
        // Reading from memory, the only read error is a line that is not UTF-8.
        tobj::LoadError::ReadError => None,
        e => Some(e.to_string()),
    };
    let ends: Vec<usize> = bytes
        .iter()
        .enumerate()
        .filter(|(_, &b)| b == b'\n')
        .map(|(i, _)| i + 1)
        .chain((bytes.last() != Some(&b'\n')).then_some(bytes.len()))
        .collect();
    // Invariant: the first `lo` lines parse, the first `hi` lines do not.
    let (mut lo, mut hi) = (0, ends.len());
    if hi == 0 || parse_obj(bytes).is_ok() {
        let what = what.unwrap_or_else(|| "not UTF-8 text".into());
        return parse_error(label, format!("OBJ parse error: {what}"));
    }
    while hi - lo > 1 {
        let mid = (lo + hi) / 2;
        if parse_obj(&bytes[..ends[mid - 1]]).is_ok() {
            lo = mid;
        } else {
            hi = mid;
        }
    }
    let start = if hi == 1 { 0 } else { ends[hi - 2] };
    let problem = match what {
        Some(what) => format!("{what}: {}", quote_line(&bytes[start..ends[hi - 1]])),
        None => "not UTF-8 text".into(),
    };
    parse_error(label, format!("OBJ parse error at line {hi}: {problem}"))
}

/// A non-finite `v` line, numbered as in the file (tobj renumbers vertices by first use and
/// drops unused ones, so its numbering cannot be shown to the user).
fn check_obj_vertices(bytes: &[u8], label: &str) -> Result<(), MeshError> {
    let mut vertex = 0usize;
    for (l, line) in lines(bytes).enumerate() {
        let text = String::from_utf8_lossy(line);
        let mut words = text.split_whitespace();
        if words.next() != Some("v") {
            continue;
        }
        // tobj reads coordinates as f32: 1e39 is infinite there, as it is here.
        let xyz: Vec<f32> = words.take(3).filter_map(|w| w.parse().ok()).collect();
        if let [x, y, z] = xyz[..] {
            let p = DVec3::new(x as f64, y as f64, z as f64);
            if !p.is_finite() {
                return Err(non_finite(
                    label.to_string(),
                    format!(
                        "OBJ vertex {vertex} (counting from 0 in file order; line {}, `f` index {})",
                        l + 1,
                        vertex + 1
                    ),
                    p,
                ));
            }
        }
        vertex += 1;
    }
    Ok(())
}

fn load_obj(bytes: &[u8], label: &str) -> Result<TriMesh, MeshError> {
    let (models, _materials) = parse_obj(bytes).map_err(|e| obj_error(bytes, label, e))?;
    check_obj_vertices(bytes, label)?;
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

/// Binary STL: an 80-byte header, a u32 triangle count, 50 bytes per triangle.
const STL_HEADER: usize = 84;
const STL_TRIANGLE: usize = 50;

/// ASCII or binary. A file is binary when its size is exactly what its count field announces
/// (many binary exporters start the header with "solid" too), else ASCII when it starts with
/// "solid", else binary; the size of a binary file is checked before it is parsed.
fn load_stl(bytes: &[u8], label: &str) -> Result<TriMesh, MeshError> {
    let count = bytes
        .get(80..STL_HEADER)
        .map(|c| u32::from_le_bytes(c.try_into().unwrap()) as usize);
    let binary_size = count.map(|n| STL_HEADER as u64 + STL_TRIANGLE as u64 * n as u64);
    let exact_binary = binary_size == Some(bytes.len() as u64);
    let triangles = if !exact_binary && bytes.starts_with(b"solid") {
        read_ascii_stl(bytes, label, binary_size)?
    } else {
        let Some(count) = count else {
            return Err(parse_error(
                label,
                format!(
                    "binary STL truncated: {} bytes, shorter than the {STL_HEADER}-byte header",
                    bytes.len()
                ),
            ));
        };
        let holds = (bytes.len() - STL_HEADER) / STL_TRIANGLE;
        if holds < count {
            return Err(parse_error(
                label,
                format!("binary STL truncated: header says {count} triangles, file holds {holds}"),
            ));
        }
        if !exact_binary {
            return Err(parse_error(
                label,
                format!(
                    "binary STL has {} bytes after its {count} triangles (header says \
                     {count}; a binary STL of {count} triangles has {} bytes)",
                    bytes.len() - STL_HEADER - STL_TRIANGLE * count,
                    binary_size.unwrap_or(0)
                ),
            ));
        }
        // stl_io takes a file whose first line starts with "solid " for ASCII: blank the
        // header (it carries no geometry) so a binary file whose header says "solid" is read
        // as binary.
        let mut data = std::io::Cursor::new(
            [&[0u8; 80][..], &bytes[80..]].concat(), // a copy, like stl_io's own reading
        );
        stl_io::create_stl_reader(&mut data)
            .and_then(|stl| stl.collect::<Result<Vec<_>, _>>())
            .map_err(|e| parse_error(label, format!("binary STL parse error: {e}")))?
    };
    let to_dvec3 = |v: stl_io::Vertex| DVec3::new(v[0] as f64, v[1] as f64, v[2] as f64);
    for (t, triangle) in triangles.iter().enumerate() {
        for (k, &v) in triangle.vertices.iter().enumerate() {
            let p = to_dvec3(v);
            if !p.is_finite() {
                return Err(non_finite(
                    label.to_string(),
                    format!("STL triangle {t} (counting from 0 in file order) corner {k}"),
                    p,
                ));
            }
        }
    }
    Ok(welded(
        triangles.into_iter().map(|t| t.vertices.map(to_dvec3)),
    ))
}

/// ASCII STL through stl_io, which names the problem but not where: the facet it failed in is
/// counted here.
fn read_ascii_stl(
    bytes: &[u8],
    label: &str,
    binary_size: Option<u64>,
) -> Result<Vec<stl_io::Triangle>, MeshError> {
    let fail = |what: String| parse_error(label, format!("ASCII STL parse error {what}"));
    if let Err(e) = std::str::from_utf8(bytes) {
        let line = bytes[..e.valid_up_to()]
            .iter()
            .filter(|&&b| b == b'\n')
            .count()
            + 1;
        // Most likely a binary STL whose header starts with "solid" and whose size is wrong.
        let binary = binary_size.map_or(String::new(), |size| {
            format!(
                "; if it is a binary STL, it is {} bytes where its header's triangle count \
                 needs {size}",
                bytes.len()
            )
        });
        return Err(fail(format!("at line {line}: not UTF-8 text{binary}")));
    }
    // stl_io wants "solid NAME"; a bare "solid" line is common and harmless.
    let first_line_end = bytes
        .iter()
        .position(|&b| b == b'\n')
        .unwrap_or(bytes.len());
    let patched;
    let bytes = if bytes[..first_line_end].trim_ascii() == b"solid" {
        patched = [b"solid x", &bytes[first_line_end..]].concat();
        &patched[..]
    } else {
        bytes
    };
    let mut data = std::io::Cursor::new(bytes);
    let mut reader =
        stl_io::create_stl_reader(&mut data).map_err(|e| fail(format!("at the start: {e}")))?;
    let mut triangles = Vec::new();
    for next in &mut reader {
        match next {
            Ok(t) => triangles.push(t),
            Err(e) => {
                return Err(fail(format!(
                    "in facet {} (counting from 0): {}",
                    triangles.len(),
                    one_line(&e.to_string())
                )))
            }
        }
    }
    Ok(triangles)
}

/// Joins a multi-line message into one line.
fn one_line(message: &str) -> String {
    message
        .lines()
        .map(|l| {
            let l = l.trim();
            let l = l.strip_prefix("Error: ").unwrap_or(l);
            l.strip_suffix('.').unwrap_or(l)
        })
        .filter(|l| !l.is_empty())
        .collect::<Vec<_>>()
        .join("; ")
}

fn load_ply(bytes: &[u8], label: &str) -> Result<TriMesh, MeshError> {
    use ply_rs_bw::parser::Parser;
    use ply_rs_bw::ply::{DefaultElement, Property};

    if !bytes.starts_with(b"ply") {
        return Err(parse_error(
            label,
            "PLY parse error: the file does not start with \"ply\" (not a PLY file)",
        ));
    }
    let ply = Parser::<DefaultElement>::new()
        .read_ply(&mut std::io::Cursor::new(bytes))
        .map_err(|e| {
            parse_error(
                label,
                format!("PLY parse error: {}", one_line(&e.to_string())),
            )
        })?;
    let unsupported = |reason: String| MeshError::UnsupportedFormat {
        label: label.to_string(),
        reason: format!("PLY {reason}"),
    };
    let scalar = |element: &DefaultElement, key: &str| match element.get(key) {
        Some(Property::Double(v)) => Some(*v),
        Some(p) => p.to_f32_lossy().map(f64::from),
        None => None,
    };
    let vertex_elements = ply
        .payload
        .get("vertex")
        .ok_or_else(|| unsupported("has no \"vertex\" element".into()))?;
    let vertices = vertex_elements
        .iter()
        .enumerate()
        .map(
            |(i, v)| match (scalar(v, "x"), scalar(v, "y"), scalar(v, "z")) {
                (Some(x), Some(y), Some(z)) if DVec3::new(x, y, z).is_finite() => {
                    Ok(DVec3::new(x, y, z))
                }
                (Some(x), Some(y), Some(z)) => Err(non_finite(
                    label.to_string(),
                    format!("PLY vertex {i} (counting from 0 in file order)"),
                    DVec3::new(x, y, z),
                )),
                _ => Err(unsupported(format!(
                    "vertex {i} lacks scalar x, y and z properties"
                ))),
            },
        )
        .collect::<Result<Vec<_>, _>>()?;
    let faces = ply
        .payload
        .get("face")
        .ok_or_else(|| unsupported("has no \"face\" element".into()))?;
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
                format!("PLY face {f} has {} vertices, fewer than 3", indices.len()),
            ));
        }
        triangles.extend((1..indices.len() - 1).map(|i| [indices[0], indices[i], indices[i + 1]]));
    }
    Ok(TriMesh {
        vertices,
        triangles,
    })
}
