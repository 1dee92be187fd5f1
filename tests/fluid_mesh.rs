//! `[[fluid_mesh]]`: a closed mesh filled with the fluid lattice. Judged against facts computed
//! here, not by the code under test: the mesh's volume by the divergence theorem, inside-ness
//! by a ray-parity test along a skew direction (Moller-Trumbore), the lattice a
//! `[[fluid_block]]` over the mesh's bounds gets; and every bad input named by its file.

use std::f64::consts::PI;
use std::path::{Path, PathBuf};

use glam::{DMat3, DVec3};
use polywall::scene::Scene;
use polywall::wall::TriMesh;
use polywall::world::Simulation;

fn temp_dir(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("polywall_fluid_mesh_{name}_{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

type Mesh = (Vec<DVec3>, Vec<[usize; 3]>);

fn write_obj(path: &Path, (vertices, triangles): &Mesh) {
    let mut text = String::new();
    for v in vertices {
        text += &format!("v {} {} {}\n", v.x, v.y, v.z);
    }
    for t in triangles {
        text += &format!("f {} {} {}\n", t[0] + 1, t[1] + 1, t[2] + 1);
    }
    std::fs::write(path, text).unwrap();
}

/// A torus about the z axis (major radius `big`, minor `small`), normals out: not convex, so
/// a ray through its hole crosses it four times.
fn torus(big: f64, small: f64, around: usize, across: usize) -> Mesh {
    let mut vertices = Vec::new();
    for i in 0..around {
        let u = 2.0 * PI * i as f64 / around as f64;
        for j in 0..across {
            let v = 2.0 * PI * j as f64 / across as f64;
            let rho = big + small * v.cos();
            vertices.push(DVec3::new(rho * u.cos(), rho * u.sin(), small * v.sin()));
        }
    }
    let at = |i: usize, j: usize| (i % around) * across + j % across;
    let mut triangles = Vec::new();
    for i in 0..around {
        for j in 0..across {
            let (a, b, c, d) = (at(i, j), at(i + 1, j), at(i + 1, j + 1), at(i, j + 1));
            triangles.push([a, b, c]);
            triangles.push([a, c, d]);
        }
    }
    (vertices, triangles)
}

/// The scene's placement of a mesh, applied here: scale, rotate about x, y, z, translate.
fn placed((vertices, triangles): &Mesh, scale: f64, deg: [f64; 3], shift: DVec3) -> Mesh {
    let r = DMat3::from_rotation_z(deg[2].to_radians())
        * DMat3::from_rotation_y(deg[1].to_radians())
        * DMat3::from_rotation_x(deg[0].to_radians());
    let vertices = vertices.iter().map(|&v| r * (v * scale) + shift).collect();
    (vertices, triangles.clone())
}

/// Enclosed volume by the divergence theorem: the signed tetrahedra (0, a, b, c), summed.
fn volume((vertices, triangles): &Mesh) -> f64 {
    let v = |i: usize| vertices[i];
    triangles
        .iter()
        .map(|t| v(t[0]).dot(v(t[1]).cross(v(t[2]))) / 6.0)
        .sum::<f64>()
        .abs()
}

/// Inside by the parity of a ray's crossings along a skew direction (no triangle edge or
/// lattice row is parallel to it), each crossing found by Moller-Trumbore.
fn inside((vertices, triangles): &Mesh, p: DVec3) -> bool {
    let d = DVec3::new(0.8017, 0.4183, 0.2911).normalize();
    let mut hits = 0;
    for t in triangles {
        let [a, b, c] = t.map(|i| vertices[i]);
        let (e1, e2) = (b - a, c - a);
        let q = d.cross(e2);
        let det = e1.dot(q);
        if det.abs() < 1e-15 {
            continue;
        }
        let s = p - a;
        let u = s.dot(q) / det;
        let w = s.cross(e1);
        let v = d.dot(w) / det;
        if u >= 0.0 && v >= 0.0 && u + v <= 1.0 && e2.dot(w) / det > 0.0 {
            hits += 1;
        }
    }
    hits % 2 == 1
}

fn bounds((vertices, _): &Mesh) -> (DVec3, DVec3) {
    vertices
        .iter()
        .fold((DVec3::INFINITY, DVec3::NEG_INFINITY), |(lo, hi), &v| {
            (lo.min(v), hi.max(v))
        })
}

fn load_scene(dir: &Path, toml: &str) -> Scene {
    let path = dir.join("scene.toml");
    std::fs::write(&path, toml).unwrap();
    Scene::load(&path).unwrap_or_else(|e| panic!("{e}"))
}

/// The simulation of the scene `toml` written into `dir`.
fn built(dir: &Path, toml: &str) -> Simulation {
    Simulation::from_scene(&load_scene(dir, toml)).unwrap_or_else(|e| panic!("{e:#}"))
}

/// The set-up error of the scene `toml` in `dir`, one line.
fn refused(dir: &Path, toml: &str) -> String {
    match Simulation::from_scene(&load_scene(dir, toml)) {
        Ok(_) => panic!("accepted:\n{toml}"),
        Err(e) => {
            let e = format!("{e:#}");
            assert!(!e.contains('\n'), "not one line: {e}");
            e
        }
    }
}

const R: f64 = 0.004;

/// The torus placed turned and shifted, filled; every fact checked against this file's own
/// geometry.
#[test]
fn a_turned_torus_is_filled_with_its_volume_of_lattice_sites_all_inside_it() {
    let dir = temp_dir("torus");
    let mesh = torus(1.0, 0.4, 64, 32);
    write_obj(&dir.join("torus.obj"), &mesh);
    let (scale, deg, shift) = (0.1, [30.0, 20.0, 10.0], DVec3::new(0.5, 0.4, 0.3));
    let sim = built(
        &dir,
        &format!(
            "[simulation]\nparticle_radius = {R}\ngravity = [0, 0, 0]\n\
             [[fluid_mesh]]\nmesh = \"torus.obj\"\nscale = {scale}\nrotate_deg = {deg:?}\n\
             translate = [0.5, 0.4, 0.3]\nvelocity = [0.5, -0.25, 1.0]\n"
        ),
    );
    let world = placed(&mesh, scale, deg, shift);
    let particles = &sim.solver.particles;
    let n = particles.len();
    let spacing = 2.0 * R;
    let v = volume(&world);
    let ratio = n as f64 * spacing.powi(3) / v;
    println!("torus: {n} particles x (2r)^3 / volume {v:.4e} m^3 = {ratio:.4}");
    assert!((ratio - 1.0).abs() < 0.02, "{ratio}");
    let outside = particles
        .pos
        .iter()
        .filter(|p| !inside(&world, p.as_dvec3()))
        .count();
    assert_eq!(outside, 0, "{outside} of {n} particles outside the torus");
    assert!(particles
        .vel
        .iter()
        .all(|v| v.to_array() == [0.5, -0.25, 1.0]));
    // the same sites as the lattice min + r + 2r i over the placed bounds, cut by this test
    let (lo, hi) = bounds(&world);
    let cells = ((hi - lo) / spacing).ceil().as_uvec3();
    let mut expected = 0;
    for k in 0..cells.z {
        for j in 0..cells.y {
            for i in 0..cells.x {
                let p = lo + DVec3::splat(R) + DVec3::new(i as f64, j as f64, k as f64) * spacing;
                expected += inside(&world, p) as usize;
            }
        }
    }
    assert_eq!(
        n, expected,
        "particles vs lattice sites inside by ray parity"
    );
    for p in &particles.pos {
        let steps = (p.as_dvec3() - lo - DVec3::splat(R)) / spacing;
        assert!(
            (steps - steps.round()).abs().max_element() < 1e-3,
            "{p} off the lattice"
        );
    }
}

/// The shipped example's icosphere as the scene places it, against the analytic and the
/// divergence-theorem volume.
#[test]
fn the_shipped_sphere_holds_its_volume_and_drops_into_the_pool() {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("examples/fluid_mesh/scene.toml");
    let scene = Scene::load(&path).unwrap();
    let sim = Simulation::from_scene(&scene).unwrap();
    let text = std::fs::read_to_string(path.with_file_name("sphere.obj")).unwrap();
    let mut mesh: Mesh = (Vec::new(), Vec::new());
    for line in text.lines() {
        let w: Vec<&str> = line.split_whitespace().collect();
        match w.first() {
            Some(&"v") => mesh.0.push(DVec3::new(
                w[1].parse().unwrap(),
                w[2].parse().unwrap(),
                w[3].parse().unwrap(),
            )),
            Some(&"f") => mesh
                .1
                .push([1, 2, 3].map(|k| w[k].parse::<usize>().unwrap() - 1)),
            _ => {}
        }
    }
    let world = placed(&mesh, 0.1, [0.0; 3], DVec3::new(0.2, 0.2, 0.3));
    let spacing = 2.0 * scene.simulation.particle_radius;
    let falling: Vec<_> = (0..sim.solver.particles.len())
        .filter(|&i| sim.solver.particles.vel[i].z == -1.0)
        .collect();
    let v = volume(&world);
    let ratio = falling.len() as f64 * spacing.powi(3) / v;
    println!(
        "sphere: {} particles x (2r)^3 / volume {v:.4e} m^3 (analytic 4/3 pi 0.1^3 = {:.4e}) = {ratio:.4}",
        falling.len(),
        4.0 / 3.0 * PI * 1e-3
    );
    assert!((ratio - 1.0).abs() < 0.03, "{ratio}");
    assert!(falling
        .iter()
        .all(|&i| inside(&world, sim.solver.particles.pos[i].as_dvec3())));
    assert_eq!(sim.dropped_at_start, 0);
}

/// A box-shaped mesh gets exactly the lattice of the `[[fluid_block]]` with its bounds.
#[test]
fn a_box_mesh_is_filled_exactly_like_the_fluid_block_of_its_bounds() {
    let dir = temp_dir("box");
    let cuboid = TriMesh::from_box(DVec3::ZERO, DVec3::new(0.1, 0.06, 0.08));
    let triangles = cuboid.triangles.iter().map(|t| t.map(|v| v as usize));
    write_obj(
        &dir.join("box.obj"),
        &(cuboid.vertices, triangles.collect()),
    );
    let head = "[simulation]\nparticle_radius = 0.005\n";
    let shift = "translate = [0.2, 0.1, 0.05]";
    let from_mesh = built(
        &dir,
        &format!("{head}[[fluid_mesh]]\nmesh = \"box.obj\"\n{shift}\n"),
    );
    let from_block = built(
        &dir,
        &format!("{head}[[fluid_block]]\nmin = [0.2, 0.1, 0.05]\nmax = [0.3, 0.16, 0.13]\n"),
    );
    let (a, b) = (&from_mesh.solver.particles, &from_block.solver.particles);
    assert_eq!(a.len(), 10 * 6 * 8);
    assert_eq!(a.len(), b.len());
    let sorted = |p: &[glam::Vec3A]| {
        let mut v: Vec<[f32; 3]> = p.iter().map(|x| x.to_array()).collect();
        v.sort_by(|x, y| x.partial_cmp(y).unwrap());
        v
    };
    let (pa, pb) = (sorted(&a.pos), sorted(&b.pos));
    let worst = pa
        .iter()
        .zip(&pb)
        .map(|(x, y)| (0..3).map(|k| (x[k] - y[k]).abs()).fold(0.0, f32::max))
        .fold(0.0, f32::max);
    assert!(worst < 1e-6, "mesh and block lattices differ by {worst} m");
}

const TANK: &str = "[[wall]]\nbox = { min = [0, 0, 0], max = [0.4, 0.4, 0.4] }\n";

#[test]
fn bad_fluid_meshes_are_one_line_errors_naming_the_file() {
    let dir = temp_dir("bad");
    write_obj(&dir.join("torus.obj"), &torus(1.0, 0.4, 24, 12));
    let (vertices, mut triangles) = torus(1.0, 0.4, 24, 12);
    triangles.pop();
    write_obj(&dir.join("open.obj"), &(vertices, triangles));
    std::fs::write(dir.join("garbage.obj"), "v 0 0 0\nf 1 2 x\n").unwrap();
    let scene = |mesh: &str, more: &str| {
        format!("[simulation]\nparticle_radius = 0.005\n{TANK}[[fluid_mesh]]\nmesh = \"{mesh}\"\n{more}\n")
    };
    let file = |name: &str| dir.join(name).display().to_string();
    for (mesh, more, problem) in [
        ("missing.obj", "", "cannot read"),
        ("garbage.obj", "", "OBJ parse error"),
        (
            "open.obj",
            "scale = 0.1\ntranslate = [0.2, 0.2, 0.2]",
            "is open",
        ),
        // 0.1 mm across: smaller than one lattice cell
        (
            "torus.obj",
            "scale = 1e-4\ntranslate = [0.2, 0.2, 0.2]",
            "holds no particle",
        ),
        // entirely below the tank's floor
        (
            "torus.obj",
            "scale = 0.1\ntranslate = [0.2, 0.2, -0.3]",
            "none is left",
        ),
    ] {
        let e = refused(&dir, &scene(mesh, more));
        println!("{e}");
        assert!(
            e.starts_with(&file(mesh)),
            "does not start with the file: {e}"
        );
        assert!(e.contains(problem), "{problem:?} missing: {e}");
    }
    let e = refused(
        &dir,
        &scene("torus.obj", "scale = 0.1\ntranslate = [0.2, 0.2, -0.3]"),
    );
    assert!(e.contains("wall[0] box"), "{e}");
    // a bad placement is named by its key before any file is read
    let path = dir.join("scene.toml");
    std::fs::write(&path, scene("torus.obj", "scale = -1")).unwrap();
    let e = Scene::load(&path).unwrap_err().to_string();
    assert!(e.contains("fluid_mesh[0].scale"), "{e}");
}

/// Half the torus sunk into a solid block: the sites in the block are dropped (as a block's
/// are), the rest kept, and a warning names the file and the wall.
#[test]
fn a_mesh_overlapping_a_wall_loses_the_sites_inside_it_with_a_warning() {
    let dir = temp_dir("overlap");
    let mesh = torus(1.0, 0.4, 48, 24);
    write_obj(&dir.join("torus.obj"), &mesh);
    let solid = "[[wall]]\nbox = { min = [0, 0, 0], max = [0.4, 0.4, 0.2] }\nkind = \"solid\"\n";
    let head = format!("[simulation]\nparticle_radius = {R}\n{solid}[[fluid_mesh]]\nmesh = \"torus.obj\"\nscale = 0.1\n");
    let free = built(&dir, &format!("{head}translate = [0.2, 0.2, 0.4]\n"));
    let cut = built(&dir, &format!("{head}translate = [0.2, 0.2, 0.2]\n"));
    assert!(free.warnings.is_empty(), "{:?}", free.warnings);
    let (n_free, n_cut) = (free.solver.particles.len(), cut.solver.particles.len());
    println!(
        "overlap: {n_free} sites free, {n_cut} kept half sunk, {} dropped; {:?}",
        cut.dropped_at_start, cut.warnings
    );
    assert_eq!(n_cut + cut.dropped_at_start, n_free);
    // kept: the free torus's sites, moved down by 0.2, that lie above the block's top z = 0.2
    // by more than the start gap (half of wall_gap = r)
    let above = free
        .solver
        .particles
        .pos
        .iter()
        .filter(|p| p.z as f64 - 0.2 > 0.2 + 0.5 * R)
        .count();
    assert_eq!(n_cut, above);
    assert!(cut.solver.particles.pos.iter().all(|p| p.z > 0.2));
    let warning = cut.warnings.join(" | ");
    assert!(
        warning.contains(&dir.join("torus.obj").display().to_string())
            && warning.contains("wall[0] box"),
        "{warning}"
    );
}

/// The size estimate counts a mesh's fill by its volume before any site is tested: a huge
/// mesh at a fine radius is refused at once, naming it.
#[test]
fn a_mesh_too_large_to_fill_is_refused_before_filling_naming_it() {
    let dir = temp_dir("huge");
    write_obj(&dir.join("torus.obj"), &torus(1.0, 0.4, 24, 12));
    let t0 = std::time::Instant::now();
    let e = refused(
        &dir,
        "[simulation]\nparticle_radius = 1e-4\n[[fluid_mesh]]\nmesh = \"torus.obj\"\nscale = 10\n",
    );
    println!("{e} ({:?})", t0.elapsed());
    assert!(t0.elapsed().as_secs_f64() < 5.0);
    assert!(
        e.contains("fluid_mesh[0]") && e.contains("particle_radius"),
        "{e}"
    );
}
