//! Input that used to give a silent wrong result: each test states the fact it checks, judged
//! by geometry written here, not by the solver's own tests.

mod common;

use glam::DVec3;
use polywall::output::walls::write_obj;
use polywall::wall::TriMesh;

/// A closed cube with every triangle reversed (a mirrored CAD / STL export) is a solid all the
/// same: the set-up flips it with a warning naming the file, keeps the whole falling block
/// (before: every lattice site outside the "inverted" solid was dropped) and no particle ever
/// enters the cube, judged by its coordinates.
#[test]
fn inside_out_cube_is_flipped_and_stays_dry() {
    let dir = std::env::temp_dir().join(format!("polywall-inside-out-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let (lo, hi) = (DVec3::splat(0.3), DVec3::splat(0.7));
    let mut cube = TriMesh::from_box(lo, hi);
    cube.invert();
    write_obj(&dir.join("reversed.obj"), &cube).unwrap();
    let toml = r#"
        [simulation]
        particle_radius = 0.02
        [[fluid_block]]
        min = [0.36, 0.36, 0.76]
        max = [0.64, 0.64, 0.92]
        [[wall]]
        box = { min = [0.0, 0.0, 0.0], max = [1.0, 1.0, 1.2] }
        [[wall]]
        mesh = "reversed.obj"
    "#;
    let mut sim = common::simulation(toml, &dir);
    assert_eq!(sim.warnings.len(), 1, "{:?}", sim.warnings);
    assert!(
        sim.warnings[0].contains("reversed.obj") && sim.warnings[0].contains("inside out"),
        "{}",
        sim.warnings[0]
    );
    // 7 x 7 x 4 lattice sites at spacing 0.04, all clear of both walls
    assert_eq!(sim.dropped_at_start, 0);
    assert_eq!(sim.solver.particles.len(), 7 * 7 * 4);
    let mut deepest = 0.0f64;
    common::run_until(&mut sim, 0.35, |sim, _| {
        for p in &sim.solver.particles.pos {
            let q = p.as_dvec3();
            let depth = (q - lo).min(hi - q).min_element();
            deepest = deepest.max(depth);
        }
    });
    std::fs::remove_dir_all(&dir).ok();
    assert!(
        deepest <= 0.0,
        "a particle reached {deepest} m inside the cube"
    );
}

/// Particle ids stay unique when particles leave the domain while a jet adds new ones (before:
/// a new particle took the count of particles as its id, which a live particle could hold).
#[test]
fn ids_stay_unique_when_particles_leave_and_a_jet_adds() {
    let toml = r#"
        [simulation]
        particle_radius = 0.01
        gravity = [0.0, 0.0, -9.81]
        domain = { min = [-0.2, -0.2, -0.05], max = [0.2, 0.2, 0.3] }
        [[emitter]]
        position = [0.0, 0.0, 0.25]
        direction = [0.0, 0.0, -1.0]
        radius = 0.03
        speed = 3.0
    "#;
    let mut sim = common::simulation(toml, &std::env::temp_dir());
    common::run_until(&mut sim, 0.25, |_, _| {});
    assert!(sim.removed_outside > 0, "the jet must leave the domain");
    let mut ids = sim.solver.particles.id.clone();
    let n = ids.len();
    ids.sort_unstable();
    ids.dedup();
    assert_eq!(ids.len(), n, "{} duplicate ids", n - ids.len());
}
