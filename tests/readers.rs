//! The output writers (`polywall::output`) read back by independent readers: VTK's own
//! XML reader (the Python `vtk` package) for `.vtu` and `.pvd`, a small Python bgeo reader
//! written from the format's layout (tests/python/bgeo_reader.py, no splashsurf code) for
//! `.bgeo`, and, for the reconstructed surface, a closedness and volume check computed here.
//!
//! The Python tests need `POLYWALL_PYTHON` (a Python with `vtk` installed; `.ci/run` makes one
//! and sets it). Without it they print that they were skipped and pass; with it set to a
//! Python that fails, they fail.

mod common;

use std::collections::HashMap;
use std::path::PathBuf;

use glam::Vec3A;
use polywall::output::bgeo::write_particles_bgeo;
use polywall::output::fields::{MeshRef, ParticleFields};
use polywall::output::pose::pose_vertices;
use polywall::output::pvd::PvdCollection;
use polywall::output::surface::{
    reconstruct, write_surface, SurfaceFormat, SurfaceMesh, SurfaceParams,
};
use polywall::output::up_axis::UpAxis;
use polywall::output::vtk::{write_mesh_vtu, write_particles_vtu};
use serde_json::Value;

fn temp_dir(name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("polywall_readers_{}_{name}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

/// Seven particles whose every field differs from every other field (positions, velocities
/// and the scalars use distinct, non-symmetric values), so a dropped, swapped or mis-mapped
/// field changes what is read back.
struct Synthetic {
    pos: Vec<Vec3A>,
    vel: Vec<Vec3A>,
    rho: Vec<f32>,
    p: Vec<f32>,
    id: Vec<u32>,
}

impl Synthetic {
    fn new() -> Self {
        let n = 7;
        let f = |i: usize, k: f32| (i as f32 + 1.0) * k;
        Synthetic {
            pos: (0..n)
                .map(|i| Vec3A::new(f(i, 0.125), -f(i, 0.5) + 0.3, f(i, 1.75) - 2.0))
                .collect(),
            vel: (0..n)
                .map(|i| Vec3A::new(-f(i, 0.25), f(i, 3.0) + 0.1, -f(i, 0.0625) - 7.0))
                .collect(),
            rho: (0..n).map(|i| 990.0 + f(i, 1.5)).collect(),
            p: (0..n).map(|i| -50.0 + f(i, 123.25)).collect(),
            id: (0..n as u32).map(|i| 1000 + 37 * i).rev().collect(),
        }
    }

    fn fields(&self) -> ParticleFields<'_> {
        ParticleFields {
            position: &self.pos,
            velocity: &self.vel,
            density: &self.rho,
            pressure: &self.p,
            id: &self.id,
        }
    }
}

fn f32s(v: &Value) -> Vec<f32> {
    v.as_array()
        .expect("array")
        .iter()
        .map(|x| x.as_f64().expect("number") as f32)
        .collect()
}

fn vec3s(v: &Value) -> Vec<[f32; 3]> {
    v.as_array()
        .expect("array")
        .iter()
        .map(|x| {
            let c = f32s(x);
            assert_eq!(c.len(), 3, "{x}");
            [c[0], c[1], c[2]]
        })
        .collect()
}

fn expect_array<'a>(arrays: &'a Value, name: &str, vtk_type: &str, components: u64) -> &'a Value {
    let a = arrays
        .get(name)
        .unwrap_or_else(|| panic!("point array {name} missing; present: {arrays}"));
    assert_eq!(a["type"], vtk_type, "type of {name}");
    assert_eq!(a["components"], components, "components of {name}");
    &a["values"]
}

#[test]
fn particles_vtu_read_by_vtk_has_every_field() {
    let Some(py) = common::python() else { return };
    let s = Synthetic::new();
    let dir = temp_dir("vtu");
    for up in [UpAxis::Z, UpAxis::Y] {
        let path = dir.join(format!("frame_{up:?}.vtu"));
        write_particles_vtu(&path, &s.fields(), up).unwrap();
        let d = common::run_reader(
            &py,
            &[
                common::script("vtk_dump.py").to_str().unwrap(),
                "vtu",
                path.to_str().unwrap(),
            ],
        );
        let n = s.pos.len();
        let map = |v: &[Vec3A]| v.iter().map(|p| up.map(p.to_array())).collect::<Vec<_>>();
        assert_eq!(d["points_type"], "float");
        assert_eq!(vec3s(&d["points"]), map(&s.pos), "points, up {up:?}");
        // one VTK_VERTEX (type 1) per point, point i in cell i
        assert_eq!(d["cell_types"], Value::from(vec![1; n]));
        let cells: Vec<Vec<u64>> = serde_json::from_value(d["cells"].clone()).unwrap();
        assert_eq!(cells, (0..n as u64).map(|i| vec![i]).collect::<Vec<_>>());
        let arrays = &d["arrays"];
        assert_eq!(
            arrays.as_object().unwrap().len(),
            4,
            "exactly four point arrays: {arrays}"
        );
        assert_eq!(
            vec3s(expect_array(arrays, "velocity", "float", 3)),
            map(&s.vel)
        );
        assert_eq!(f32s(expect_array(arrays, "density", "float", 1)), s.rho);
        assert_eq!(f32s(expect_array(arrays, "pressure", "float", 1)), s.p);
        let ids: Vec<u32> =
            serde_json::from_value(expect_array(arrays, "id", "unsigned int", 1).clone()).unwrap();
        assert_eq!(ids, s.id);
    }
    std::fs::remove_dir_all(&dir).ok();
}

/// A unit tetrahedron, outward triangles.
fn tetra() -> (Vec<[f64; 3]>, Vec<[u32; 3]>) {
    (
        vec![
            [0.0, 0.0, 0.0],
            [1.0, 0.0, 0.0],
            [0.0, 1.0, 0.0],
            [0.0, 0.0, 1.0],
        ],
        vec![[0, 2, 1], [0, 1, 3], [0, 3, 2], [1, 2, 3]],
    )
}

#[test]
fn posed_wall_series_read_by_vtk_with_its_collection() {
    let Some(py) = common::python() else { return };
    let dir = temp_dir("walls");
    std::fs::create_dir_all(dir.join("walls")).unwrap();
    let (verts, tris) = tetra();
    let mut pvd = PvdCollection::new(dir.join("walls.pvd"));
    let h = std::f64::consts::FRAC_1_SQRT_2;
    let poses = [
        (0.0, [0.0, 0.0, 0.0], [0.0, 0.0, 0.0, 1.0]),
        (0.5, [0.25, -1.0, 2.0], [0.0, 0.0, h, h]),
        (1.0 / 3.0, [1.0, 2.0, 3.0], [h, 0.0, 0.0, h]),
    ];
    let mut expected = Vec::new();
    for (k, &(time, t, q)) in poses.iter().enumerate() {
        let posed = pose_vertices(&verts, t, q);
        let file = format!("walls/wall_{k:05}.vtu");
        let mesh = MeshRef {
            vertices: &posed,
            triangles: &tris,
        };
        write_mesh_vtu(&dir.join(&file), &mesh, &[], UpAxis::Y).unwrap();
        pvd.push(time, &file).unwrap();
        expected.push((time, file, posed));
    }
    for (_, file, posed) in &expected {
        let path = dir.join(file);
        let d = common::run_reader(
            &py,
            &[
                common::script("vtk_dump.py").to_str().unwrap(),
                "vtu",
                path.to_str().unwrap(),
            ],
        );
        assert_eq!(d["points_type"], "double");
        let pts: Vec<[f64; 3]> = serde_json::from_value(d["points"].clone()).unwrap();
        let want: Vec<[f64; 3]> = posed.iter().map(|&v| UpAxis::Y.map(v)).collect();
        assert_eq!(pts, want);
        assert_eq!(
            d["cell_types"],
            Value::from(vec![5; 4]),
            "VTK_TRIANGLE cells"
        );
        let cells: Vec<[u32; 3]> = serde_json::from_value(d["cells"].clone()).unwrap();
        assert_eq!(cells, tris);
    }
    let d = common::run_reader(
        &py,
        &[
            common::script("vtk_dump.py").to_str().unwrap(),
            "pvd",
            dir.join("walls.pvd").to_str().unwrap(),
        ],
    );
    let datasets = d["datasets"].as_array().unwrap();
    assert_eq!(datasets.len(), expected.len());
    for (ds, (time, file, _)) in datasets.iter().zip(&expected) {
        assert_eq!(
            ds["timestep"].as_f64().unwrap(),
            *time,
            "times are written exactly"
        );
        assert_eq!(ds["file"], file.as_str());
    }
    // every file the collection lists opens in VTK with the tetrahedron's 4 points
    assert_eq!(d["vtk_points"], Value::from(vec![4; 3]));
    std::fs::remove_dir_all(&dir).ok();
}

#[test]
fn bgeo_read_by_an_independent_reader_has_every_attribute() {
    let Some(py) = common::python() else { return };
    let s = Synthetic::new();
    let dir = temp_dir("bgeo");
    for (name, up) in [("plain.bgeo", UpAxis::Z), ("zipped.bgeo.gz", UpAxis::Y)] {
        let path = dir.join(name);
        write_particles_bgeo(&path, &s.fields(), up).unwrap();
        let d = common::run_reader(
            &py,
            &[
                common::script("bgeo_reader.py").to_str().unwrap(),
                path.to_str().unwrap(),
            ],
        );
        let map = |v: &[Vec3A]| v.iter().map(|p| up.map(p.to_array())).collect::<Vec<_>>();
        assert_eq!(d["points"], s.pos.len());
        let p: Vec<[f32; 4]> = serde_json::from_value(d["P"].clone()).unwrap();
        let xyz: Vec<[f32; 3]> = p.iter().map(|q| [q[0], q[1], q[2]]).collect();
        assert_eq!(xyz, map(&s.pos), "{name}: P");
        assert!(p.iter().all(|q| q[3] == 1.0), "{name}: homogeneous w = 1");
        let attrs = d["attributes"].as_object().unwrap();
        let names: Vec<&str> = attrs.keys().map(|k| k.as_str()).collect();
        assert_eq!(attrs.len(), 4, "{name}: attributes {names:?}");
        let get = |a: &str, typ: &str, size: u64| {
            let at = attrs
                .get(a)
                .unwrap_or_else(|| panic!("{name}: no attribute {a}"));
            assert_eq!(at["type"], typ, "{name}: type of {a}");
            assert_eq!(at["size"], size, "{name}: size of {a}");
            at["values"].clone()
        };
        assert_eq!(vec3s(&get("v", "vector", 3)), map(&s.vel), "{name}: v");
        assert_eq!(f32s(&get("density", "float", 1)), s.rho, "{name}: density");
        assert_eq!(f32s(&get("pressure", "float", 1)), s.p, "{name}: pressure");
        let ids: Vec<u32> = serde_json::from_value(get("id", "int", 1)).unwrap();
        assert_eq!(ids, s.id, "{name}: id");
    }
    std::fs::remove_dir_all(&dir).ok();
}

/// Every undirected edge in exactly two triangles, traversed once in each direction (closed,
/// edge-manifold, consistently oriented); returns the number of edges.
fn check_closed_manifold(m: &SurfaceMesh) -> usize {
    let mut directed: HashMap<(u32, u32), usize> = HashMap::new();
    for t in &m.triangles {
        assert!(
            t[0] != t[1] && t[1] != t[2] && t[0] != t[2],
            "degenerate triangle {t:?}"
        );
        for k in 0..3 {
            *directed.entry((t[k], t[(k + 1) % 3])).or_default() += 1;
        }
    }
    for (&(a, b), &n) in &directed {
        assert_eq!(n, 1, "directed edge ({a}, {b}) used {n} times");
        assert_eq!(
            directed.get(&(b, a)),
            Some(&1),
            "edge ({a}, {b}) has no opposite: a hole"
        );
    }
    directed.len() / 2
}

/// The enclosed volume by the divergence theorem: sum of det[a, b, c] / 6 (positive when the
/// triangles face outwards).
fn signed_volume(m: &SurfaceMesh) -> f64 {
    m.triangles
        .iter()
        .map(|t| {
            let [a, b, c] = t.map(|v| glam::DVec3::from_array(m.vertices[v as usize]));
            a.dot(b.cross(c)) / 6.0
        })
        .sum()
}

#[test]
fn surface_of_a_particle_block_is_closed_and_holds_its_volume() {
    let r = 0.01f32;
    let (nx, ny, nz) = (20, 20, 10);
    let mut pos = Vec::new();
    for i in 0..nx {
        for j in 0..ny {
            for k in 0..nz {
                let c = |n: i32| (2 * n + 1) as f32 * r;
                pos.push(Vec3A::new(0.3 + c(i), -0.2 + c(j), c(k)));
            }
        }
    }
    // a uniform, non-symmetric velocity: a Shepard-normalised interpolation returns it exactly
    let u = Vec3A::new(0.75, -1.5, 0.125);
    let vel = vec![u; pos.len()];
    let params = SurfaceParams::for_particles(r, 1000.0);
    let start = std::time::Instant::now();
    let m = reconstruct(&pos, &vel, &params).unwrap();
    println!(
        "surface of {} particles: {} vertices, {} triangles in {:.2} s",
        pos.len(),
        m.vertex_count(),
        m.triangle_count(),
        start.elapsed().as_secs_f64()
    );
    assert!(
        m.triangle_count() > 1000,
        "{} triangles",
        m.triangle_count()
    );
    assert_eq!(m.vertex_count(), m.vertices.len());
    let edges = check_closed_manifold(&m);
    // a closed surface of genus 0 (one block): V - E + F = 2
    let euler = m.vertex_count() as i64 - edges as i64 + m.triangle_count() as i64;
    assert_eq!(euler, 2, "Euler characteristic");
    let volume = signed_volume(&m);
    let particles_volume = pos.len() as f64 * (2.0 * r as f64).powi(3);
    let rel = volume / particles_volume - 1.0;
    println!(
        "volume {volume:.6e} m^3 vs particles {particles_volume:.6e} m^3 ({:+.2} %)",
        100.0 * rel
    );
    assert!(rel.abs() < 0.05, "volume off by {:.2} %", 100.0 * rel);
    // the surface hugs the block: every vertex within 2r of the particles' nominal box
    let lo = [0.3, -0.2, 0.0];
    let hi = [
        0.3 + 2.0 * r * nx as f32,
        -0.2 + 2.0 * r * ny as f32,
        2.0 * r * nz as f32,
    ];
    for v in &m.vertices {
        for k in 0..3 {
            let x = v[k] as f32;
            assert!(
                x > lo[k] - 2.0 * r && x < hi[k] + 2.0 * r,
                "vertex {v:?} far from the block"
            );
        }
    }
    assert_eq!(m.velocity.len(), m.vertex_count());
    for w in &m.velocity {
        assert!(
            (Vec3A::from_array(*w) - u).length() < 1e-4 * u.length(),
            "vertex velocity {w:?}"
        );
    }

    // the files: OBJ and PLY counted here, the .vtu read by VTK when a Python is at hand
    let dir = temp_dir("surface");
    let written = write_surface(
        &dir.join("surface_00000"),
        &m,
        &[SurfaceFormat::Vtu, SurfaceFormat::Obj, SurfaceFormat::Ply],
        UpAxis::Y,
    )
    .unwrap();
    assert_eq!(written.len(), 3);
    let obj = std::fs::read_to_string(dir.join("surface_00000.obj")).unwrap();
    assert_eq!(
        obj.lines().filter(|l| l.starts_with("v ")).count(),
        m.vertex_count()
    );
    assert_eq!(
        obj.lines().filter(|l| l.starts_with("f ")).count(),
        m.triangle_count()
    );
    let ply = std::fs::read(dir.join("surface_00000.ply")).unwrap();
    let header_end = ply.windows(10).position(|w| w == b"end_header").unwrap();
    let header = String::from_utf8_lossy(&ply[..header_end]);
    assert!(
        header.contains(&format!("element vertex {}", m.vertex_count())),
        "{header}"
    );
    assert!(
        header.contains(&format!("element face {}", m.triangle_count())),
        "{header}"
    );
    assert!(header.contains("property float velocity_x"), "{header}");
    if let Some(py) = common::python() {
        let path = dir.join("surface_00000.vtu");
        let d = common::run_reader(
            &py,
            &[
                common::script("vtk_dump.py").to_str().unwrap(),
                "vtu",
                path.to_str().unwrap(),
            ],
        );
        assert_eq!(
            d["cell_types"].as_array().unwrap().len(),
            m.triangle_count()
        );
        assert!(d["cell_types"].as_array().unwrap().iter().all(|t| t == 5));
        assert_eq!(d["points"].as_array().unwrap().len(), m.vertex_count());
        let v = vec3s(expect_array(&d["arrays"], "velocity", "float", 3));
        let want = m
            .velocity
            .iter()
            .map(|&w| UpAxis::Y.map(w))
            .collect::<Vec<_>>();
        assert_eq!(v, want);
    }
    std::fs::remove_dir_all(&dir).ok();
}
