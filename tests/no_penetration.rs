//! No particle ever ends up inside a wall (SPEC sec. 8), judged by tests independent of the
//! solver: the winding number of the original mesh for solids and containers, and a segment test
//! of each step's motion against the original triangles for shells, after every step. Each test
//! also asserts that the guard acted: a run the soft wall forces alone keep dry does not test
//! the protection. Each test runs for both pressure solvers (the guard is the same fallback
//! after either).

mod common;

use common::simulation_with;
use common::{assert_guard_acted, examples_dir, run_until, segment_crosses_triangle};
use glam::DVec3;
use polywall::sph::params::SolverKind;
use polywall::wall::WallKind;
use polywall::world::Simulation;

/// Runs `sim` to `t_end`, checking after every step that no particle is inside a solid or
/// container and that no particle's motion crossed a shell triangle; then that the guard acted.
/// Returns (particle-steps inside, shell crossings).
fn check_no_penetration(sim: &mut Simulation, t_end: f64) -> (usize, usize) {
    let mut inside_max = 0;
    let mut crossings = 0;
    let mut checks = 0;
    run_until(sim, t_end, |sim, old| {
        let p = &sim.solver.particles;
        for (i, &x) in p.pos.iter().enumerate() {
            let prev = old.get(p.id[i] as usize).copied().unwrap_or(x);
            for w in &sim.solver.walls {
                match w.kind {
                    WallKind::Shell => {
                        if prev.is_nan() {
                            continue; // emitted this step
                        }
                        let (a, b) = (prev.as_dvec3(), x.as_dvec3());
                        let m = &w.mesh;
                        crossings += m
                            .triangles
                            .iter()
                            .filter(|t| {
                                let tri = t.map(|k| m.vertices[k as usize]);
                                segment_crosses_triangle(a, b, tri)
                            })
                            .count();
                    }
                    _ => {
                        if w.contains(x) {
                            inside_max += 1;
                        }
                    }
                }
            }
        }
        checks += 1;
    });
    println!(
        "{checks} steps checked, {inside_max} particle-steps inside, {crossings} shell crossings"
    );
    assert_guard_acted(sim);
    (inside_max, crossings)
}

fn dam_break(solver: SolverKind) {
    let mut sim = simulation_with(
        r#"
        [simulation]
        particle_radius = 0.01
        [[fluid_block]]
        min = [0.0, 0.0, 0.0]
        max = [0.16, 0.16, 0.32]
        [[wall]]
        box = { min = [0.0, 0.0, 0.0], max = [0.48, 0.16, 0.4] }
        "#,
        std::path::Path::new("."),
        solver,
    );
    assert_eq!(check_no_penetration(&mut sim, 0.6), (0, 0));
}

both_solvers!(
    dam_break,
    dam_break_stays_in_its_box,
    dam_break_stays_in_its_box_dfsph,
);

/// A closed cube mesh written here, so the test does not depend on a loader of ours beyond OBJ.
fn cube_obj(dir: &std::path::Path, lo: DVec3, hi: DVec3) -> std::path::PathBuf {
    let mut s = String::new();
    for k in 0..8 {
        let p = DVec3::new(
            if k & 1 == 0 { lo.x } else { hi.x },
            if k & 2 == 0 { lo.y } else { hi.y },
            if k & 4 == 0 { lo.z } else { hi.z },
        );
        s += &format!("v {} {} {}\n", p.x, p.y, p.z);
    }
    // outward, counter-clockwise seen from outside (vertices numbered 1..8)
    for f in [
        [1, 3, 4, 2],
        [5, 6, 8, 7],
        [1, 2, 6, 5],
        [3, 7, 8, 4],
        [1, 5, 7, 3],
        [2, 4, 8, 6],
    ] {
        s += &format!("f {} {} {} {}\n", f[0], f[1], f[2], f[3]);
    }
    let path = dir.join("cube.obj");
    std::fs::write(&path, s).unwrap();
    path
}

fn temp_dir(name: &str) -> std::path::PathBuf {
    let d = std::env::temp_dir().join(format!("polywall_{name}_{}", std::process::id()));
    std::fs::create_dir_all(&d).unwrap();
    d
}

fn jet_onto_a_cube(solver: SolverKind) {
    let dir = temp_dir(&format!("cube_{}", solver.name()));
    cube_obj(
        &dir,
        DVec3::new(-0.05, -0.05, 0.0),
        DVec3::new(0.05, 0.05, 0.1),
    );
    let mut sim = simulation_with(
        r#"
        [simulation]
        particle_radius = 0.005
        [[emitter]]
        position = [0.0, 0.0, 0.2]
        direction = [0.0, 0.0, -1.0]
        radius = 0.02
        speed = 3.0
        end = 0.15
        [[fluid_block]]
        min = [-0.02, -0.02, 0.25]
        max = [0.02, 0.02, 0.27]
        velocity = [0.0, 0.0, -3.0]
        [[wall]]
        mesh = "cube.obj"
        [[wall]]
        box = { min = [-0.2, -0.2, -0.05], max = [0.2, 0.2, 0.35] }
        "#,
        &dir,
        solver,
    );
    assert_eq!(sim.solver.walls[0].kind, WallKind::Solid);
    assert_eq!(check_no_penetration(&mut sim, 0.3), (0, 0));
}

both_solvers!(
    jet_onto_a_cube,
    fast_jet_onto_a_solid_cube_does_not_enter_it,
    fast_jet_onto_a_solid_cube_does_not_enter_it_dfsph,
);

fn jet_onto_a_shell(solver: SolverKind) {
    let dir = temp_dir(&format!("shell_{}", solver.name()));
    // a square plate of 8 triangles around a centre vertex, tilted, open (so a shell)
    let obj = "v -0.1 -0.1 0.0\nv 0.0 -0.1 0.01\nv 0.1 -0.1 0.0\nv -0.1 0.0 0.01\nv 0.0 0.0 0.03\n\
               v 0.1 0.0 0.01\nv -0.1 0.1 0.0\nv 0.0 0.1 0.01\nv 0.1 0.1 0.0\n\
               f 1 2 5\nf 1 5 4\nf 2 3 6\nf 2 6 5\nf 4 5 8\nf 4 8 7\nf 5 6 9\nf 5 9 8\n";
    std::fs::write(dir.join("plate.obj"), obj).unwrap();
    let mut sim = simulation_with(
        r#"
        [simulation]
        particle_radius = 0.004
        [[emitter]]
        position = [0.01, 0.0, 0.12]
        direction = [0.0, 0.0, -1.0]
        radius = 0.015
        speed = 3.0
        end = 0.12
        [[wall]]
        mesh = "plate.obj"
        [[wall]]
        box = { min = [-0.2, -0.2, -0.1], max = [0.2, 0.2, 0.2] }
        "#,
        &dir,
        solver,
    );
    assert_eq!(sim.solver.walls[0].kind, WallKind::Shell);
    assert_eq!(check_no_penetration(&mut sim, 0.25), (0, 0));
}

both_solvers!(
    jet_onto_a_shell,
    fast_jet_onto_a_thin_shell_does_not_pass_through,
    fast_jet_onto_a_thin_shell_does_not_pass_through_dfsph,
);

/// The shipped mountain, 0.4 s, for both solvers alike. DFSPH takes 4,073 steps here against
/// WCSPH's 2,736 (its CFL step follows the fastest particle, and in the reduced mountain lone
/// particles reach 14-49 m/s: docs/validation.md, both solvers), yet it keeps the full run:
/// the water leaving the roof and reaching the tank is the part that tests the guard, and the
/// suite affords the time (this file: 47 s).
fn mountain_example(solver: SolverKind) {
    let dir = examples_dir().join("mountain");
    let text = std::fs::read_to_string(dir.join("scene.toml")).unwrap();
    let mut sim = simulation_with(&text, &dir, solver);
    assert_eq!(check_no_penetration(&mut sim, 0.4), (0, 0));
}

both_solvers!(
    mountain_example,
    mountain_example_keeps_water_on_its_side,
    mountain_example_keeps_water_on_its_side_dfsph,
);

/// One particle thrown at the floor faster than a wall's reach per step (12 cm in one fixed
/// 1 ms step, from 10.5 cm above the floor; h = 2 cm): at the start of the step no voxel was
/// within reach, so no plane pushes it, and only the exact segment test against the mesh can
/// stop it. The other tests here are kept dry by the plane pushes alone (0 crossings). The
/// fixed step is the test's point, so DFSPH runs at it too instead of its CFL step.
fn particle_jumping_past_the_reach(solver: SolverKind) {
    let mut sim = simulation_with(
        r#"
        [simulation]
        particle_radius = 0.005
        gravity = [0.0, 0.0, 0.0]
        time_step = 0.001
        [fluid]
        speed_of_sound = 10.0
        [[fluid_block]]
        min = [0.1, 0.1, 0.1]
        max = [0.11, 0.11, 0.11]
        velocity = [0.0, 0.0, -120.0]
        [[wall]]
        box = { min = [0.0, 0.0, 0.0], max = [0.2, 0.2, 0.2] }
        "#,
        std::path::Path::new("."),
        solver,
    );
    assert_eq!(sim.solver.particles.len(), 1);
    assert_eq!(check_no_penetration(&mut sim, 0.005), (0, 0));
    let x = sim.solver.particles.pos[0];
    assert!(
        sim.solver.guard_hits.crossing > 0,
        "the crossing test never acted: {:?}",
        sim.solver.guard_hits
    );
    assert!(x.z >= 0.0 && x.z < 0.01, "stopped at {x}, not on the floor");
}

both_solvers!(
    particle_jumping_past_the_reach,
    particle_jumping_past_the_walls_reach_is_stopped_by_the_crossing_test,
    particle_jumping_past_the_walls_reach_is_stopped_by_the_crossing_test_dfsph,
);
