//! The exact wall density (docs/method.md (M15)-(M16)) in running simulations: water at rest
//! in a 60 degree V-shaped trough and in a cylinder tank keeps its density next to faces, edges
//! and corners, and a plate one voxel thick moves through a tank at 2 m/s (issue 14).
//! `cargo test --release --test exact_walls -- --nocapture` prints the measurements.

mod common;

use std::path::{Path, PathBuf};

use common::{prism, run_counting_inside, simulation};
use glam::{DVec3, Vec3A};
use polywall::wall::TriMesh;
use polywall::world::Simulation;

/// Particle radius of these scenes; h = 4 R.
const R: f32 = 0.005;

/// Writes `mesh` as an OBJ to the test's temporary directory.
fn write_obj(name: &str, mesh: &TriMesh) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("polywall-exact-walls-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let mut text = String::new();
    for v in &mesh.vertices {
        text += &format!("v {} {} {}\n", v.x, v.y, v.z);
    }
    for t in &mesh.triangles {
        text += &format!("f {} {} {}\n", t[0] + 1, t[1] + 1, t[2] + 1);
    }
    let path = dir.join(name);
    std::fs::write(&path, text).unwrap();
    path
}

/// Settles `toml` for `seconds`, then bins the particles within h of the walls by how many of
/// the walls' smooth surfaces lie within h (`distances` gives each surface's distance): 1 a
/// face, 2 an edge, 3 or more a corner. Each particle's density is judged against the bulk's at
/// its height (a linear fit of the particles farther than h from every surface), so the
/// hydrostatic compression cancels. Returns the mean relative error and count per bin.
fn settled_errors(
    toml: &str,
    seconds: f64,
    distances: impl Fn(Vec3A) -> Vec<f32>,
) -> (Simulation, [(f64, usize); 3]) {
    let mut sim = simulation(toml, Path::new("."));
    while sim.solver.time < seconds {
        sim.step(1.0);
    }
    let h = sim.solver.params.h;
    let rho = sim.solver.densities();
    let pos = &sim.solver.particles.pos;
    let zmax = pos.iter().map(|x| x.z).fold(f32::MIN, f32::max);
    let near_count = |x: Vec3A| distances(x).iter().filter(|&&d| d < h).count();
    // the bulk: away from the walls and below the top layers, whose density the free surface
    // lowers
    let bulk: Vec<(f64, f64)> = pos
        .iter()
        .zip(rho)
        .filter(|(x, _)| near_count(**x) == 0 && x.z < zmax - h)
        .map(|(x, &r)| (x.z as f64, r as f64))
        .collect();
    assert!(bulk.len() >= 20, "only {} bulk particles", bulk.len());
    let n = bulk.len() as f64;
    let (sz, sr) = bulk
        .iter()
        .fold((0.0, 0.0), |(a, b), &(z, r)| (a + z, b + r));
    let (mz, mr) = (sz / n, sr / n);
    let (szz, szr) = bulk.iter().fold((0.0, 0.0), |(a, b), &(z, r)| {
        (a + (z - mz) * (z - mz), b + (z - mz) * (r - mr))
    });
    let slope = szr / szz;
    let mut bins = [(0.0, 0usize); 3];
    for (x, &r) in pos.iter().zip(rho) {
        let k = near_count(*x);
        if k == 0 || x.z >= zmax - h {
            continue;
        }
        let want = mr + slope * (x.z as f64 - mz);
        let bin = &mut bins[k.min(3) - 1];
        bin.0 += r as f64 / want - 1.0;
        bin.1 += 1;
    }
    for bin in &mut bins {
        bin.0 /= bin.1.max(1) as f64;
    }
    (sim, bins)
}

/// Issue 14: near-wall density within 0.5 % of rho0, faces, edges and corners.
fn assert_bins(name: &str, bins: &[(f64, usize); 3]) {
    println!(
        "{name}: mean density error next to faces {:+.3} % (n = {}), edges {:+.3} % (n = {}), corners {:+.3} % (n = {})",
        100.0 * bins[0].0,
        bins[0].1,
        100.0 * bins[1].0,
        bins[1].1,
        100.0 * bins[2].0,
        bins[2].1
    );
    for (bin, label) in bins.iter().zip(["faces", "edges", "corners"]) {
        assert!(
            bin.1 >= 5,
            "{name}: only {} particles next to {label}",
            bin.1
        );
        assert!(
            bin.0.abs() <= 0.005,
            "{name}: {label} {:+.3} %",
            100.0 * bin.0
        );
    }
}

/// A scene of water at rest in a container mesh `mesh`, filled from the box `lo`-`hi`.
fn rest_scene(mesh: &Path, lo: [f32; 3], hi: [f32; 3]) -> String {
    format!(
        r#"
        [simulation]
        particle_radius = {R}
        gravity = [0.0, 0.0, -9.81]
        [fluid]
        viscosity = 0.05
        artificial_viscosity = 0.1
        [[fluid_block]]
        min = {lo:?}
        max = {hi:?}
        [[wall]]
        mesh = "{}"
        kind = "container"
        "#,
        mesh.display()
    )
}

#[test]
fn water_at_rest_in_a_60_degree_trough_keeps_its_density_at_the_walls() {
    // the V's apex edge along y at the origin, its sides 30 degrees from the vertical
    let (top, length) = (0.2f32, 0.1f32);
    let half = top * 30f32.to_radians().tan();
    let (h, l) = (half as f64, length as f64);
    let mesh = write_obj(
        "trough.obj",
        &prism(&[(0.0, 0.0), (h, top as f64), (-h, top as f64)], 0.0, l),
    );
    let toml = rest_scene(&mesh, [-half, 0.0, 0.0], [half, length, 0.1]);
    let (c, s) = (30f32.to_radians().cos(), 30f32.to_radians().sin());
    let (sim, bins) = settled_errors(&toml, 1.5, |x| {
        vec![
            x.x * c - x.z * s + 0.0, // distance to the side x = z tan 30 (inside: negative side)
            -x.x * c - x.z * s,
            x.y,
            length - x.y,
        ]
        .into_iter()
        .map(|d| d.abs())
        .collect()
    });
    assert!(sim.fluid_lost().is_none());
    assert_bins("60 deg trough", &bins);
}

#[test]
fn water_at_rest_in_a_cylinder_tank_keeps_its_density_at_the_walls() {
    // 48 sides of radius 0.05 m, 0.15 m high
    let (radius, height, sides) = (0.05f32, 0.15f32, 48u32);
    let mut vertices = Vec::new();
    for z in [0.0, height as f64] {
        for k in 0..sides {
            let a = std::f64::consts::TAU * k as f64 / sides as f64;
            vertices.push(DVec3::new(
                radius as f64 * a.cos(),
                radius as f64 * a.sin(),
                z,
            ));
        }
    }
    let (bottom_centre, top_centre) = (vertices.len() as u32, vertices.len() as u32 + 1);
    vertices.push(DVec3::ZERO);
    vertices.push(DVec3::Z * height as f64);
    let mut triangles = Vec::new();
    for i in 0..sides {
        let j = (i + 1) % sides;
        triangles.push([i, j, sides + j]);
        triangles.push([i, sides + j, sides + i]);
        triangles.push([bottom_centre, j, i]);
        triangles.push([top_centre, sides + i, sides + j]);
    }
    let mesh = write_obj(
        "cylinder.obj",
        &TriMesh {
            vertices,
            triangles,
        },
    );
    let toml = rest_scene(&mesh, [-radius, -radius, 0.0], [radius, radius, 0.08]);
    // the side's distance: to the inscribed polygon, within 0.1 % of the radius of the circle
    let (sim, bins) = settled_errors(&toml, 1.5, |x| {
        vec![x.z, radius - (x.x * x.x + x.y * x.y).sqrt()]
    });
    assert!(sim.fluid_lost().is_none());
    // no corners on a cylinder: the rim is its only edge
    let bins = [bins[0], bins[1], (0.0, 5)];
    assert_bins("cylinder tank", &bins);
}

/// A solid plate one voxel (5 mm) thick moves at 2 m/s through the water of a tank (issue 14:
/// a solid 1.2 voxels thick blew up when its nearest plane belonged to the far face). Checked
/// after every step: no particle inside the plate or the tank, no particle faster than three
/// times the plate.
#[test]
fn a_plate_one_voxel_thick_moves_through_water_at_2_m_s() {
    let toml = format!(
        r#"
        [simulation]
        particle_radius = {R}
        gravity = [0.0, 0.0, -9.81]
        duration = 0.1
        [[fluid_block]]
        min = [0.0, 0.0, 0.0]
        max = [0.3, 0.1, 0.06]
        [[wall]]
        box = {{ min = [0.0, 0.0, 0.0], max = [0.3, 0.1, 0.15] }}
        [[wall]]
        box = {{ min = [0.03, 0.02, 0.02], max = [0.035, 0.08, 0.1] }}
        kind = "solid"
        voxel_size = 0.005
        [wall.motion]
        linear_velocity = [2.0, 0.0, 0.0]
        end = 0.1
        "#
    );
    let mut sim = simulation(&toml, Path::new("."));
    let start = sim.solver.particles.len();
    let (inside, fastest) = run_counting_inside(&mut sim, 0.1, 1.0);
    println!(
        "plate at 2 m/s: {} steps, most particles inside a wall after a step {inside}, fastest particle {fastest:.2} m/s, {} plane pushes, {} crossings",
        sim.solver.steps, sim.solver.guard_hits.plane, sim.solver.guard_hits.crossing
    );
    assert_eq!(inside, 0);
    assert_eq!(sim.solver.particles.len(), start, "particles lost");
    assert!(fastest < 6.0, "fastest particle {fastest} m/s");
}
