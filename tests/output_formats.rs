//! A run with every output format, read back: the `.pvd` series list every frame at the PLY
//! frames' times, VTK (read by the `vtk` package when `POLYWALL_PYTHON` is set) holds the PLY
//! frame's values turned Y-up, a moving wall's posed mesh is its t = 0 OBJ moved by the
//! walls.json transform, and `polywall surface` rebuilds a closed surface whose volume is the
//! resting lattice's.

mod common;

use std::path::{Path, PathBuf};
use std::process::Command;

use glam::{DQuat, DVec3};
use polywall::output::frames::read_frame;
use polywall::wall::TriMesh;
use serde_json::Value;

fn polywall(args: &[&str]) -> String {
    let out = Command::new(env!("CARGO_BIN_EXE_polywall"))
        .args(args)
        .output()
        .expect("polywall runs");
    assert!(
        out.status.success(),
        "polywall {args:?}: {}",
        String::from_utf8_lossy(&out.stderr)
    );
    String::from_utf8_lossy(&out.stdout).into_owned()
}

/// A resting block in a tank with a piston keyframed along x, 4 frames.
fn run_all_formats(dir: &Path) -> PathBuf {
    let piston = common::examples_dir().join("wave_tank/piston.obj");
    let scene = format!(
        r#"
        [simulation]
        particle_radius = 0.02
        duration = 0.06
        frame_rate = 50
        [[fluid_block]]
        min = [0.0, 0.0, 0.0]
        max = [0.4, 0.32, 0.24]
        [[wall]]
        box = {{ min = [0.0, 0.0, 0.0], max = [0.8, 0.32, 0.4] }}
        [[wall]]
        mesh = "{}"
        translate = [0.55, 0.04, 0.04]
        [wall.motion]
        keyframes = [{{ t = 0.0 }}, {{ t = 0.06, translate = [0.03, 0.0, 0.0] }}]
        [output]
        formats = ["ply", "vtk", "bgeo"]
        surface = true
        up = "y"
        "#,
        piston.display()
    );
    std::fs::write(dir.join("scene.toml"), scene).unwrap();
    let out = dir.join("out");
    let scene_path = dir.join("scene.toml");
    polywall(&[
        "run",
        scene_path.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
        "--quiet",
    ]);
    out
}

/// `(timestep, file)` of every data set of a `.pvd`, read as plain XML attributes.
fn pvd_entries(path: &Path) -> Vec<(f64, String)> {
    let text = std::fs::read_to_string(path).unwrap();
    text.lines()
        .filter(|l| l.contains("<DataSet"))
        .map(|l| {
            let attr = |name: &str| {
                let start = l.find(&format!("{name}=\"")).unwrap() + name.len() + 2;
                l[start..start + l[start..].find('"').unwrap()].to_string()
            };
            (attr("timestep").parse().unwrap(), attr("file"))
        })
        .collect()
}

fn f64s(v: &Value) -> Vec<f64> {
    v.as_array()
        .unwrap()
        .iter()
        .map(|x| x.as_f64().unwrap())
        .collect()
}

/// Y-up of a Z-up point: (x, z, -y).
fn y_up(p: [f64; 3]) -> [f64; 3] {
    [p[0], p[2], -p[1]]
}

#[test]
fn every_format_holds_the_frames_of_the_run() {
    let dir = std::env::temp_dir().join(format!("polywall-formats-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let out = run_all_formats(&dir);
    let frames: Vec<_> = (0..4)
        .map(|n| read_frame(&out.join(format!("frames/frame_{n:05}.ply"))).unwrap())
        .collect();
    let particles = pvd_entries(&out.join("particles.pvd"));
    assert_eq!(particles.len(), 4);
    for (n, (t, file)) in particles.iter().enumerate() {
        assert_eq!(file, &format!("frames/frame_{n:05}.vtu"));
        assert!((t - frames[n].time).abs() < 1e-12, "frame {n}: {t}");
        assert!(out.join(format!("frames/frame_{n:05}.bgeo.gz")).is_file());
        for ext in ["vtu", "obj", "ply"] {
            assert!(out.join(format!("surface/surface_{n:05}.{ext}")).is_file());
        }
    }
    // the tank is static: one posed mesh; the piston moves: one per frame
    assert_eq!(pvd_entries(&out.join("walls_0_wall_0__box.pvd")).len(), 1);
    let piston_series = pvd_entries(&out.join("walls_1_piston.pvd"));
    assert_eq!(piston_series.len(), 4);
    check_with_vtk(&out, &frames[3], &piston_series[3].1);
    check_surface_volume(&out, &frames[0]);
    std::fs::remove_dir_all(&dir).ok();
}

/// The VTK reader sees frame 3's particles and the piston posed at frame 3, both Y-up.
fn check_with_vtk(out: &Path, frame: &polywall::output::frames::Frame, piston_file: &str) {
    let Some(py) = common::python() else {
        return;
    };
    let dump = common::script("vtk_dump.py");
    let vtu = out.join("frames/frame_00003.vtu");
    let got = common::run_reader(&py, &[dump.to_str().unwrap(), "vtu", vtu.to_str().unwrap()]);
    let points = got["points"].as_array().unwrap();
    let arrays = &got["arrays"];
    assert_eq!(points.len(), frame.particles.len());
    // float32 values, exact once back in f32 (serde_json's parse may miss the last f64 bit)
    let f32s = |v: &Value| -> Vec<f32> { f64s(v).iter().map(|&x| x as f32).collect() };
    let y_up32 = |p: [f32; 3]| [p[0], p[2], -p[1]].to_vec();
    for (i, p) in frame.particles.iter().enumerate() {
        assert_eq!(f32s(&points[i]), y_up32(p.pos), "particle {i} position");
        let v = &arrays["velocity"]["values"][i];
        assert_eq!(f32s(v), y_up32(p.vel), "particle {i} velocity");
        let scalar = |name: &str| arrays[name]["values"][i].as_f64().unwrap() as f32;
        assert_eq!(scalar("density"), p.rho);
        assert_eq!(scalar("pressure"), p.p);
        assert_eq!(arrays["id"]["values"][i].as_u64().unwrap(), p.id as u64);
    }
    // walls.json's transform of frame 3 applied to the t = 0 OBJ, turned Y-up
    let walls: Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("walls.json")).unwrap()).unwrap();
    let tr = &walls["frames"][3]["transforms"][1];
    let t = DVec3::from_slice(&f64s(&tr["translation"]));
    let q = DQuat::from_slice(&f64s(&tr["rotation"]));
    let mesh_path = out.join(walls["walls"][1]["mesh"].as_str().unwrap());
    let mesh = TriMesh::load(&mesh_path).unwrap();
    let file = out.join(piston_file);
    let posed = common::run_reader(
        &py,
        &[dump.to_str().unwrap(), "vtu", file.to_str().unwrap()],
    );
    let posed_points = posed["points"].as_array().unwrap();
    assert_eq!(posed_points.len(), mesh.vertices.len());
    for (v, got) in mesh.vertices.iter().zip(posed_points) {
        let want = y_up((q * *v + t).to_array());
        let got = f64s(got);
        for k in 0..3 {
            // the t = 0 OBJ holds about 8 digits
            assert!((got[k] - want[k]).abs() < 1e-7, "{got:?} vs {want:?}");
        }
    }
}

/// `polywall surface --frame 0` rebuilds the resting lattice's surface: closed (every edge in
/// two triangles, once each way) and enclosing the particles' volume (count x (2r)^3) within
/// 5 %, by the divergence theorem over the OBJ's triangles.
fn check_surface_volume(out: &Path, frame0: &polywall::output::frames::Frame) {
    let dest = out.join("rebuilt");
    let printed = polywall(&[
        "surface",
        out.to_str().unwrap(),
        "--frame",
        "0",
        "--out",
        dest.to_str().unwrap(),
    ]);
    assert!(printed.contains("frame 0"), "{printed}");
    let mesh = TriMesh::load(&dest.join("surface_00000.obj")).unwrap();
    let mut directed = std::collections::HashMap::new();
    for t in &mesh.triangles {
        for k in 0..3 {
            *directed.entry((t[k], t[(k + 1) % 3])).or_insert(0) += 1;
        }
    }
    for (&(a, b), &n) in &directed {
        assert_eq!(n, 1, "edge {a}-{b} used {n} times one way");
        assert_eq!(directed.get(&(b, a)), Some(&1), "edge {a}-{b} is a border");
    }
    let volume: f64 = mesh
        .triangles
        .iter()
        .map(|t| {
            let [a, b, c] = t.map(|v| mesh.vertices[v as usize]);
            a.dot(b.cross(c)) / 6.0
        })
        .sum();
    let lattice = frame0.particles.len() as f64 * 0.04f64.powi(3);
    let ratio = volume / lattice;
    println!("surface volume / lattice volume = {ratio:.4}");
    assert!((ratio - 1.0).abs() < 0.05, "{ratio}");
}
