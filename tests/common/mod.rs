//! Helpers shared by the simulation tests: build a scene from TOML text, step it, and judge
//! particles against the original meshes with tests written here (independent of the solver).
#![allow(dead_code)] // each test binary uses a different subset

use std::path::{Path, PathBuf};
use std::process::Command;

use serde_json::Value;

use glam::{DVec3, Vec3A};
use polywall::scene::Scene;
use polywall::sph::params::SolverKind;
use polywall::world::Simulation;

/// Two `#[test]`s from one check that takes the pressure solver: the first name runs it with
/// WCSPH, the second with DFSPH, each with its own attributes (docs, an `#[ignore = "..."]`
/// that records the figure it fails by), so that both solvers meet the same assertions and
/// tolerances without a copied test body.
#[macro_export]
macro_rules! both_solvers {
    ($check:expr, $(#[$wa:meta])* $wcsph:ident, $(#[$da:meta])* $dfsph:ident $(,)?) => {
        #[test]
        $(#[$wa])*
        fn $wcsph() {
            $check(polywall::sph::params::SolverKind::Wcsph)
        }
        #[test]
        $(#[$da])*
        fn $dfsph() {
            $check(polywall::sph::params::SolverKind::Dfsph)
        }
    };
}

/// The 0.32 m DFSPH tank of tests/dfsph.rs (r = 0.01 m, 2,560 particles filling it 0.2 m deep
/// against its walls, viscosity 0.05 Pa s, artificial viscosity 0.1) as scene text, with
/// `simulation` and `wall` added to those tables (TOML lines).
pub fn dfsph_tank_scene(simulation: &str, wall: &str) -> String {
    format!(
        r#"
        [simulation]
        particle_radius = 0.01
        solver = "dfsph"
        {simulation}
        [fluid]
        viscosity = 0.05
        artificial_viscosity = 0.1
        [[fluid_block]]
        min = [0.0, 0.0, 0.0]
        max = [0.32, 0.32, 0.2]
        [[wall]]
        box = {{ min = [0.0, 0.0, 0.0], max = [0.32, 0.32, 0.3] }}
        {wall}
        "#
    )
}

fn scene(toml: &str, base: &Path) -> Scene {
    let mut scene = Scene::from_toml(toml).expect("scene parses");
    scene.validate().expect("scene is valid");
    scene.base_dir = base.to_path_buf();
    scene
}

/// A scene from TOML text whose relative paths resolve against `base`.
pub fn simulation(toml: &str, base: &Path) -> Simulation {
    Simulation::from_scene(&scene(toml, base)).expect("scene builds")
}

/// The same, run with `solver` whatever the text says (its other keys unchanged: DFSPH picks
/// its own CFL step where `cfl` is auto, and reads `speed_of_sound` only in the artificial
/// viscosity and a run's blow-up limit).
pub fn simulation_with(toml: &str, base: &Path, solver: SolverKind) -> Simulation {
    let mut scene = scene(toml, base);
    scene.simulation.solver = solver;
    Simulation::from_scene(&scene).expect("scene builds")
}

pub fn examples_dir() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("examples")
}

/// Steps until `t_end`, calling `check(sim, old_positions_by_id)` after every step.
pub fn run_until(sim: &mut Simulation, t_end: f64, mut check: impl FnMut(&Simulation, &[Vec3A])) {
    let mut old = positions_by_id(sim);
    while sim.solver.time < t_end {
        sim.step((t_end - sim.solver.time) as f32);
        check(sim, &old);
        old = positions_by_id(sim);
    }
}

/// Kinetic energy of the fluid, 1/2 m v^2 summed (J).
pub fn kinetic_energy(sim: &Simulation) -> f64 {
    let m = sim.solver.params.mass as f64;
    sim.solver
        .particles
        .vel
        .iter()
        .map(|v| 0.5 * m * v.length_squared() as f64)
        .sum()
}

/// Steps until `t_end` (steps of at most `max_dt`); returns the most particles inside any
/// wall's material after a step (the walls' independent inside test at that time) and the
/// fastest particle's speed seen.
pub fn run_counting_inside(sim: &mut Simulation, t_end: f64, max_dt: f64) -> (usize, f32) {
    let (mut inside_max, mut vmax) = (0, 0.0f32);
    while sim.solver.time < t_end {
        sim.step(max_dt.min(t_end - sim.solver.time) as f32);
        let t = sim.solver.time;
        let inside = sim.solver.walls.iter().map(|w| {
            let c = w.contains_at(t);
            sim.solver.particles.pos.iter().filter(|&&x| c(x)).count()
        });
        inside_max = inside_max.max(inside.sum::<usize>());
        let speeds = sim.solver.particles.vel.iter().map(|v| v.length());
        vmax = speeds.fold(vmax, f32::max);
    }
    (inside_max, vmax)
}

/// Asserts that the no-penetration guard corrected at least one particle so far (a plane push
/// or a motion stopped by the exact crossing test): a no-penetration check of a run in which
/// the guard never acted did not test the protection. Prints both counts.
pub fn assert_guard_acted(sim: &Simulation) {
    let hits = sim.solver.guard_hits;
    println!(
        "guard: {} plane pushes, {} crossings stopped, in {} steps",
        hits.plane, hits.crossing, sim.solver.steps
    );
    assert!(
        hits.plane + hits.crossing > 0,
        "the guard never acted ({hits:?}): the run did not test the protection"
    );
}

/// Positions indexed by particle id (the solver reorders particles every step).
pub fn positions_by_id(sim: &Simulation) -> Vec<Vec3A> {
    let p = &sim.solver.particles;
    let n = p.id.iter().copied().max().map_or(0, |m| m as usize + 1);
    let mut out = vec![Vec3A::splat(f32::NAN); n];
    for (i, &id) in p.id.iter().enumerate() {
        out[id as usize] = p.pos[i];
    }
    out
}

/// Independent segment-triangle test (plane crossing + barycentric inside test), used to check
/// that no particle passed through a shell during a step.
pub fn segment_crosses_triangle(a: DVec3, b: DVec3, tri: [DVec3; 3]) -> bool {
    let n = (tri[1] - tri[0]).cross(tri[2] - tri[0]);
    let (da, db) = ((a - tri[0]).dot(n), (b - tri[0]).dot(n));
    if da * db > 0.0 || da == db {
        return false; // both on one side
    }
    let x = a + (b - a) * (da / (da - db));
    // x inside the triangle: same orientation of the three sub-triangles
    (0..3).all(|k| {
        let (p, q) = (tri[k], tri[(k + 1) % 3]);
        (q - p).cross(x - p).dot(n) >= 0.0
    })
}

/// The Python with the `vtk` package that `.ci/run` makes (`POLYWALL_PYTHON`); `None`, with a
/// line saying the reader checks are skipped, on a machine without it.
pub fn python() -> Option<PathBuf> {
    match std::env::var_os("POLYWALL_PYTHON") {
        Some(p) if !p.is_empty() => Some(PathBuf::from(p)),
        _ => {
            println!("skipped: POLYWALL_PYTHON is not set (.ci/run sets it to a Python with vtk)");
            None
        }
    }
}

pub fn script(name: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("tests/python")
        .join(name)
}

/// Runs a Python reader and parses its JSON output; any failure fails the test.
pub fn run_reader(py: &Path, args: &[&str]) -> Value {
    let out = Command::new(py)
        .args(args)
        .output()
        .unwrap_or_else(|e| panic!("cannot run {}: {e}", py.display()));
    assert!(
        out.status.success(),
        "{} {args:?} failed:\n{}",
        py.display(),
        String::from_utf8_lossy(&out.stderr)
    );
    serde_json::from_slice(&out.stdout).expect("reader prints JSON")
}

/// A closed prism of the polygon `section` (x, z) from y = `y0` to `y1`; the caps are fans
/// from the first corner, so `section` must be convex. Orientation is left to the caller.
pub fn prism(section: &[(f64, f64)], y0: f64, y1: f64) -> polywall::wall::TriMesh {
    let n = section.len() as u32;
    let mut vertices = Vec::new();
    for y in [y0, y1] {
        vertices.extend(section.iter().map(|&(x, z)| DVec3::new(x, y, z)));
    }
    let mut triangles = Vec::new();
    for i in 0..n {
        let j = (i + 1) % n;
        triangles.push([i, j, n + j]);
        triangles.push([i, n + j, n + i]);
    }
    for i in 1..n - 1 {
        triangles.push([0, i + 1, i]);
        triangles.push([n, n + i, n + i + 1]);
    }
    polywall::wall::TriMesh {
        vertices,
        triangles,
    }
}

/// Advances to `t_end`, counting after every step the particles inside the walls at their
/// poses then; returns the sum of those counts.
pub fn advance(sim: &mut Simulation, t_end: f64) -> usize {
    let mut inside = 0;
    while sim.solver.time < t_end - 1e-9 {
        sim.step((t_end - sim.solver.time) as f32);
        inside += particles_inside_walls_now(sim);
    }
    inside
}

/// Particles inside any solid or container wall at the current time, by each wall's exact
/// inside test of its original mesh (ray-crossing parity, `wall::inside`), the particle mapped
/// into the wall's body frame by the scene's motion at that time: not the discrete boundary
/// the solver's walls and guard use. Cheap enough to run after every step.
pub fn particles_inside_walls_now(sim: &Simulation) -> usize {
    let t = sim.solver.time;
    let pos = &sim.solver.particles.pos;
    sim.solver
        .walls
        .iter()
        .map(|w| {
            let contains = w.contains_at(t);
            pos.iter().filter(|&&p| contains(p)).count()
        })
        .sum()
}

/// The free surface as points: the highest particle of every `cell` x `cell` column of the
/// horizontal plane, relative to `origin`. (The surface lies about r above these centres, the
/// same everywhere, so fits below absorb it into their constant.)
pub fn surface_points(sim: &Simulation, origin: Vec3A, cell: f32) -> Vec<Vec3A> {
    let mut top = std::collections::HashMap::<(i32, i32), Vec3A>::new();
    for &x in &sim.solver.particles.pos {
        let x = x - origin;
        let key = ((x.x / cell).floor() as i32, (x.y / cell).floor() as i32);
        let e = top.entry(key).or_insert(x);
        if x.z > e.z {
            *e = x;
        }
    }
    top.into_values().collect()
}

/// Least-squares line y = c0 + c1 x through `points`; returns (c0, c1, rms residual).
pub fn fit_line(points: &[(f32, f32)]) -> (f32, f32, f32) {
    let n = points.len() as f32;
    let (mx, my) = points
        .iter()
        .fold((0.0, 0.0), |(a, b), p| (a + p.0 / n, b + p.1 / n));
    let sxy: f32 = points.iter().map(|p| (p.0 - mx) * (p.1 - my)).sum();
    let sxx: f32 = points.iter().map(|p| (p.0 - mx) * (p.0 - mx)).sum();
    let c1 = sxy / sxx;
    let c0 = my - c1 * mx;
    let r2: f32 = points.iter().map(|p| (p.1 - c0 - c1 * p.0).powi(2)).sum();
    (c0, c1, (r2 / n).sqrt())
}

/// A run's summary.json without what depends on the clock, for comparing two runs' physics.
pub fn summary_physics(summary: &Value) -> Value {
    let mut s = summary.clone();
    for timing in [
        "wall_seconds",
        "particle_steps_per_second",
        "seconds_per_phase",
        "start_settling_seconds",
    ] {
        s.as_object_mut().unwrap().remove(timing);
    }
    s
}
