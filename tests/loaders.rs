//! Mesh loaders against hostile input: random bytes, truncated and mutated valid files, and
//! meshes that parse but are wrong (degenerate, reversed, non-manifold, huge, NaN). Whatever
//! `TriMesh::load` gets, it must not panic, and every error must be one line that names the
//! file; what loads must survive `validate`, `Topology::build` and the inside tests the same way.

use std::path::PathBuf;
use std::sync::atomic::{AtomicUsize, Ordering};

use glam::DVec3;
use polywall::wall::inside::InsideTest;
use polywall::wall::topology::Topology;
use polywall::wall::TriMesh;
use proptest::prelude::*;

const EXTENSIONS: [&str; 3] = ["obj", "stl", "ply"];

/// The unit cube as 8 vertices and 6 counter-clockwise (from outside) quads.
fn cube() -> (Vec<[f64; 3]>, Vec<[u32; 4]>) {
    let v = (0..8)
        .map(|i| [i & 1, (i >> 1) & 1, (i >> 2) & 1].map(|b| b as f64))
        .collect();
    let quads = vec![
        [0, 4, 6, 2],
        [1, 3, 7, 5],
        [0, 1, 5, 4],
        [2, 6, 7, 3],
        [0, 2, 3, 1],
        [4, 5, 7, 6],
    ];
    (v, quads)
}

fn obj(vertices: &[[f64; 3]], faces: &[Vec<u32>]) -> Vec<u8> {
    let mut s = String::from("# cube\no cube\n");
    for v in vertices {
        s += &format!("v {} {} {}\n", v[0], v[1], v[2]);
    }
    for f in faces {
        s += "f";
        for i in f {
            s += &format!(" {}", i + 1);
        }
        s += "\n";
    }
    s.into_bytes()
}

fn ascii_stl(vertices: &[[f64; 3]], tris: &[[u32; 3]]) -> Vec<u8> {
    let mut s = String::from("solid cube\n");
    for t in tris {
        s += "facet normal 0 0 0\nouter loop\n";
        for &i in t {
            let v = vertices[i as usize];
            s += &format!("vertex {} {} {}\n", v[0], v[1], v[2]);
        }
        s += "endloop\nendfacet\n";
    }
    s += "endsolid cube\n";
    s.into_bytes()
}

fn binary_stl(vertices: &[[f64; 3]], tris: &[[u32; 3]]) -> Vec<u8> {
    let mut b = b"solid binary".to_vec();
    b.resize(80, b' ');
    b.extend((tris.len() as u32).to_le_bytes());
    for t in tris {
        b.extend([0f32; 3].iter().flat_map(|f| f.to_le_bytes()));
        for &i in t {
            let v = vertices[i as usize];
            b.extend(v.iter().flat_map(|&f| (f as f32).to_le_bytes()));
        }
        b.extend([0u8; 2]);
    }
    b
}

fn ply(vertices: &[[f64; 3]], faces: &[Vec<u32>], binary: bool) -> Vec<u8> {
    let format = if binary {
        "binary_little_endian"
    } else {
        "ascii"
    };
    let mut b = format!(
        "ply\nformat {format} 1.0\nelement vertex {}\nproperty float x\nproperty float y\n\
         property float z\nelement face {}\nproperty list uchar int vertex_indices\nend_header\n",
        vertices.len(),
        faces.len()
    )
    .into_bytes();
    for v in vertices {
        if binary {
            b.extend(v.iter().flat_map(|&f| (f as f32).to_le_bytes()));
        } else {
            b.extend(format!("{} {} {}\n", v[0], v[1], v[2]).bytes());
        }
    }
    for f in faces {
        if binary {
            b.push(f.len() as u8);
            b.extend(f.iter().flat_map(|&i| (i as i32).to_le_bytes()));
        } else {
            let list: Vec<String> = f.iter().map(u32::to_string).collect();
            b.extend(format!("{} {}\n", f.len(), list.join(" ")).bytes());
        }
    }
    b
}

/// A valid file of each kind (index 0..5) holding `vertices` and `faces`, with its extension.
fn encode(kind: usize, vertices: &[[f64; 3]], faces: &[Vec<u32>]) -> (Vec<u8>, &'static str) {
    // STL stores corner positions, so it cannot refer to a missing vertex: such triangles are
    // left out of it.
    let tris: Vec<[u32; 3]> = faces
        .iter()
        .flat_map(|f| (1..f.len().saturating_sub(1)).map(move |i| [f[0], f[i], f[i + 1]]))
        .filter(|t| t.iter().all(|&i| (i as usize) < vertices.len()))
        .collect();
    match kind {
        0 => (obj(vertices, faces), "obj"),
        1 => (ascii_stl(vertices, &tris), "stl"),
        2 => (binary_stl(vertices, &tris), "stl"),
        3 => (ply(vertices, faces, false), "ply"),
        _ => (ply(vertices, faces, true), "ply"),
    }
}

fn cube_file(kind: usize) -> (Vec<u8>, &'static str) {
    let (v, quads) = cube();
    let faces: Vec<Vec<u32>> = quads.iter().map(|q| q.to_vec()).collect();
    encode(kind, &v, &faces)
}

static COUNTER: AtomicUsize = AtomicUsize::new(0);

/// Loads `bytes` as a file named `mesh_<n>.<extension>`, then, if it loads, validates it, builds
/// its topology, orients it and asks the inside tests about a few points. Checks that every
/// error is one line naming the file. Panics propagate (proptest reports them).
fn check(bytes: &[u8], extension: &str) -> Result<(), TestCaseError> {
    let dir = std::env::temp_dir().join(format!("polywall_loaders_{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let name = format!(
        "mesh_{}.{extension}",
        COUNTER.fetch_add(1, Ordering::Relaxed)
    );
    let path: PathBuf = dir.join(&name);
    std::fs::write(&path, bytes).unwrap();
    let label = path.display().to_string();
    let result = TriMesh::load(&path);
    std::fs::remove_file(&path).ok();
    let one_line_naming_the_file = |message: String| -> Result<(), TestCaseError> {
        prop_assert_eq!(message.lines().count(), 1, "{}", message);
        prop_assert!(message.contains(&name), "{}", message);
        Ok(())
    };
    match result {
        Err(e) => one_line_naming_the_file(e.to_string())?,
        Ok(mut mesh) => {
            if let Err(e) = mesh.validate(&label) {
                one_line_naming_the_file(e.to_string())?;
            }
            mesh.orient_outward();
            let _ = mesh.signed_volume();
            match Topology::build(&mesh, &label) {
                Err(e) => one_line_naming_the_file(e.to_string())?,
                Ok(topology) => {
                    let _ = topology.is_closed();
                }
            }
            let test = InsideTest::new(&mesh);
            let (lo, hi) = mesh.bounds();
            for p in [lo, hi, 0.5 * (lo + hi), DVec3::new(0.3, 0.6, 0.2)] {
                let _ = test.winding_number(p);
                let _ = test.inside_by_parity(p);
            }
        }
    }
    Ok(())
}

/// Coordinates that break meshes in different ways.
fn nasty_coordinate() -> impl Strategy<Value = f64> {
    prop_oneof![
        Just(f64::NAN),
        Just(f64::INFINITY),
        Just(-1e39),
        Just(3.0e38),
        Just(1e-30),
        Just(0.0),
        Just(0.5),
        -1e6..1e6f64,
    ]
}

proptest! {
    #![proptest_config(ProptestConfig {
        cases: 128,
        failure_persistence: None,
        ..ProptestConfig::default()
    })]

    #[test]
    fn random_bytes(bytes in prop::collection::vec(any::<u8>(), 0..400), ext in 0..3usize) {
        check(&bytes, EXTENSIONS[ext])?;
    }

    #[test]
    fn random_bytes_behind_a_valid_start(
        kind in 0..5usize,
        keep in 0..120usize,
        tail in prop::collection::vec(any::<u8>(), 0..200),
    ) {
        let (mut bytes, ext) = cube_file(kind);
        bytes.truncate(keep);
        bytes.extend(tail);
        check(&bytes, ext)?;
    }

    #[test]
    fn truncated_valid_files(kind in 0..5usize, fraction in 0.0..1.0f64) {
        let (mut bytes, ext) = cube_file(kind);
        bytes.truncate((bytes.len() as f64 * fraction) as usize);
        check(&bytes, ext)?;
    }

    #[test]
    fn mutated_valid_files(
        kind in 0..5usize,
        edits in prop::collection::vec((0.0..1.0f64, any::<u8>()), 1..6),
    ) {
        let (mut bytes, ext) = cube_file(kind);
        for (at, byte) in edits {
            let i = ((bytes.len() as f64 * at) as usize).min(bytes.len() - 1);
            bytes[i] = byte;
        }
        check(&bytes, ext)?;
    }

    /// Files that parse but hold a bad mesh: moved or non-finite coordinates (degenerate and
    /// huge triangles), reversed faces, extra faces on an edge (non-manifold), repeated and
    /// out-of-range indices.
    #[test]
    fn wrong_meshes_in_valid_files(
        kind in 0..5usize,
        moves in prop::collection::vec((0..8usize, 0..3usize, nasty_coordinate()), 0..3),
        reversed in prop::collection::vec(any::<bool>(), 6),
        extra in prop::collection::vec(prop::collection::vec(0..10u32, 3), 0..3),
    ) {
        let (mut v, quads) = cube();
        for (vertex, axis, x) in moves {
            v[vertex][axis] = x;
        }
        let mut faces: Vec<Vec<u32>> = quads
            .iter()
            .zip(&reversed)
            .map(|(q, &r)| if r { q.iter().rev().copied().collect() } else { q.to_vec() })
            .collect();
        faces.extend(extra);
        let (bytes, ext) = encode(kind, &v, &faces);
        check(&bytes, ext)?;
    }

    /// The whole cube reversed or mirrored still loads (orientation is fixed later, not here).
    #[test]
    fn reversed_cube_loads_and_is_flipped(kind in 0..5usize) {
        let (v, quads) = cube();
        let faces: Vec<Vec<u32>> = quads.iter().map(|q| q.iter().rev().copied().collect()).collect();
        let (bytes, ext) = encode(kind, &v, &faces);
        check(&bytes, ext)?;
        let dir = std::env::temp_dir();
        let path = dir.join(format!("polywall_reversed_{}_{kind}.{ext}", std::process::id()));
        std::fs::write(&path, &bytes).unwrap();
        let mut mesh = TriMesh::load(&path).unwrap();
        std::fs::remove_file(&path).ok();
        prop_assert!(mesh.signed_volume() < 0.0);
        prop_assert!(mesh.orient_outward());
        prop_assert!((mesh.signed_volume() - 1.0).abs() < 1e-9);
    }
}
