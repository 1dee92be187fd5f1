//! Set-up checks of `Simulation::from_scene` (issue 16, items 5-7): sizes estimated and refused
//! before anything big is allocated, emitters checked against walls and the domain, a jet that
//! emits only when its last layer has moved, and empty runs refused.

use std::time::{Duration, Instant};

use polywall::scene::Scene;
use polywall::world::Simulation;

fn scene(toml: &str) -> Scene {
    let s = Scene::from_toml(toml).expect("scene parses");
    s.validate().expect("scene is valid");
    s
}

/// The set-up error of `toml`, which must come within `limit`, as one line.
fn refused_within(toml: &str, limit: Duration) -> String {
    let s = scene(toml);
    let t0 = Instant::now();
    let e = match Simulation::from_scene(&s) {
        Ok(_) => panic!("scene was accepted:\n{toml}"),
        Err(e) => format!("{e:#}"),
    };
    let took = t0.elapsed();
    assert!(took < limit, "refused only after {took:?}: {e}");
    assert!(!e.contains('\n'), "not one line: {e}");
    e
}

fn refused(toml: &str) -> String {
    refused_within(toml, Duration::from_secs(5))
}

const BOX_1M: &str = r#"
[[wall]]
box = { min = [0, 0, 0], max = [1, 1, 1] }
"#;

#[test]
fn a_tiny_particle_radius_is_refused_fast_naming_the_count_and_key() {
    let e = refused_within(
        &format!(
            "[simulation]\nparticle_radius = 1e-5\n[[fluid_block]]\nmin = [0, 0, 0]\nmax = [1, 1, 0.5]\n{BOX_1M}"
        ),
        Duration::from_secs(1),
    );
    assert!(
        e.contains("particle_radius") && e.contains("particles"),
        "{e}"
    );
    assert!(e.contains("fluid_block[0]"), "{e}");
}

#[test]
fn a_tiny_voxel_size_is_refused_fast_naming_the_wall_and_key() {
    let e = refused_within(
        // 0.4 m: small enough to pass the voxel grid's coordinate limit (2^20 cells)
        "[simulation]\nparticle_radius = 0.05\n[[fluid_block]]\nmin = [0, 0, 0]\nmax = [0.4, 0.4, 0.2]\n\
         [[wall]]\nbox = { min = [0, 0, 0], max = [0.4, 0.4, 0.4] }\nvoxel_size = 1e-6\n",
        Duration::from_secs(1),
    );
    assert!(
        e.contains("wall[0].voxel_size") && e.contains("voxels"),
        "{e}"
    );
}

#[test]
fn a_huge_frame_rate_is_refused_naming_frames_and_keys() {
    let e = refused_within(
        &format!(
            "[simulation]\nparticle_radius = 0.05\nduration = 0.05\nframe_rate = 1e9\n[[fluid_block]]\nmin = [0, 0, 0]\nmax = [1, 1, 0.5]\n{BOX_1M}"
        ),
        Duration::from_secs(1),
    );
    assert!(e.contains("frame_rate") && e.contains("duration"), "{e}");
    assert!(e.contains("frames") && e.contains("100000"), "{e}");
}

#[test]
fn ordinary_scenes_pass_the_size_checks() {
    let s = scene(&format!(
        "[simulation]\nparticle_radius = 0.05\nduration = 10\nframe_rate = 1000\n[[fluid_block]]\nmin = [0, 0, 0]\nmax = [1, 1, 0.5]\n{BOX_1M}"
    ));
    Simulation::from_scene(&s).expect("10,001 frames of 500 particles are fine");
}

const TANK: &str = r#"
[simulation]
particle_radius = 0.01
[[wall]]
box = { min = [0, 0, 0], max = [0.4, 0.4, 0.4] }
"#;

#[test]
fn an_emitter_inside_a_solid_is_refused_naming_it_and_the_wall() {
    let e = refused(&format!(
        "{TANK}[[wall]]\nbox = {{ min = [0.1, 0.1, 0.0], max = [0.3, 0.3, 0.2] }}\nkind = \"solid\"\n\
         [[emitter]]\nposition = [0.2, 0.2, 0.15]\ndirection = [0, 0, -1]\nradius = 0.03\nspeed = 1\n"
    ));
    assert!(e.contains("emitter[0]") && e.contains("wall[1] box"), "{e}");
}

#[test]
fn an_emitter_whose_disk_reaches_into_a_solid_is_refused() {
    // the centre is clear of the solid, the disk's edge is not
    let e = refused(&format!(
        "{TANK}[[wall]]\nbox = {{ min = [0.1, 0.1, 0.0], max = [0.3, 0.3, 0.2] }}\nkind = \"solid\"\n\
         [[emitter]]\nposition = [0.2, 0.33, 0.1]\ndirection = [0, 0, -1]\nradius = 0.06\nspeed = 1\n"
    ));
    assert!(e.contains("emitter[0]") && e.contains("wall[1] box"), "{e}");
}

#[test]
fn an_emitter_outside_its_container_is_refused() {
    let e = refused(&format!(
        "{TANK}[[emitter]]\nposition = [0.2, 0.2, 0.6]\ndirection = [0, 0, -1]\nradius = 0.03\nspeed = 1\n"
    ));
    assert!(e.contains("emitter[0]") && e.contains("wall[0] box"), "{e}");
}

#[test]
fn an_emitter_outside_the_domain_is_refused() {
    let e = refused(
        "[simulation]\nparticle_radius = 0.01\ndomain = { min = [0, 0, 0], max = [1, 1, 1] }\n\
         [[emitter]]\nposition = [0.5, 0.5, 1.5]\ndirection = [0, 0, -1]\nradius = 0.03\nspeed = 1\n",
    );
    assert!(e.contains("emitter[0]") && e.contains("domain"), "{e}");
}

/// Largest particle speed over a run of `t_end`, and the particle count at the end.
fn max_speed_and_count(sim: &mut Simulation, t_end: f64) -> (f32, usize) {
    let mut vmax = 0f32;
    while sim.solver.time < t_end - 1e-9 {
        sim.step((t_end - sim.solver.time) as f32);
        let v = sim
            .solver
            .particles
            .vel
            .iter()
            .map(|v| v.length())
            .fold(0.0, f32::max);
        vmax = vmax.max(v);
    }
    (vmax, sim.solver.particles.len())
}

#[test]
fn a_jet_onto_a_close_plate_does_not_pile_up_and_shoot_particles_off() {
    // 5 m/s straight down onto a solid plate 3 particle spacings below the nozzle; today's
    // emitter kept adding layers onto the stalled ones and threw particles at 3-4x jet speed.
    let s = scene(
        r#"
        [simulation]
        particle_radius = 0.005
        duration = 0.1
        [[wall]]
        box = { min = [-0.15, -0.15, -0.05], max = [0.15, 0.15, 0.15] }
        [[wall]]
        box = { min = [-0.1, -0.1, -0.02], max = [0.1, 0.1, 0.0] }
        kind = "solid"
        [[emitter]]
        position = [0.0, 0.0, 0.03]
        direction = [0.0, 0.0, -1.0]
        radius = 0.02
        speed = 5.0
        "#,
    );
    let mut sim = Simulation::from_scene(&s).unwrap();
    let (vmax, n) = max_speed_and_count(&mut sim, 0.1);
    assert!(
        vmax < 1.5 * 5.0,
        "max speed {vmax} m/s from a 5 m/s jet ({n} particles)"
    );
}

#[test]
fn a_free_jet_still_emits_at_speed_over_spacing() {
    // no gravity, no walls: the layers keep the jet's speed, so the jet emits speed / 2r
    // layers per second as before
    let s = scene(
        r#"
        [simulation]
        particle_radius = 0.005
        gravity = [0, 0, 0]
        domain = { min = [-1, -1, -1], max = [1, 1, 1] }
        [[emitter]]
        position = [0.0, 0.0, 0.0]
        direction = [1.0, 0.0, 0.0]
        radius = 0.02
        speed = 2.0
        "#,
    );
    let mut sim = Simulation::from_scene(&s).unwrap();
    let disk = 13; // lattice points of spacing 0.01 within radius 0.02
    let t_end = 0.1;
    let (_, n) = max_speed_and_count(&mut sim, t_end);
    let layers = n as f64 / disk as f64;
    let expected = t_end * 2.0 / 0.01; // 20
    assert_eq!(n % disk, 0, "{n} particles is not whole layers of {disk}");
    assert!(
        (layers - expected).abs() <= 1.0,
        "{layers} layers in {t_end} s, expected {expected}"
    );
}

#[test]
fn a_block_outside_its_tank_is_an_error_naming_the_wall() {
    let e = refused(&format!(
        "{TANK}[[fluid_block]]\nmin = [0.5, 0.0, 0.0]\nmax = [0.7, 0.2, 0.2]\n"
    ));
    assert!(
        e.contains("1000 lattice sites") && e.contains("wall[0] box"),
        "{e}"
    );
}

#[test]
fn a_block_inside_a_solid_is_an_error_naming_the_wall() {
    let e = refused(&format!(
        "{TANK}[[wall]]\nbox = {{ min = [0.1, 0.1, 0.0], max = [0.3, 0.3, 0.2] }}\nkind = \"solid\"\n\
         [[fluid_block]]\nmin = [0.12, 0.12, 0.02]\nmax = [0.28, 0.28, 0.18]\n"
    ));
    assert!(
        e.contains("512 lattice sites") && e.contains("wall[1] box"),
        "{e}"
    );
}

#[test]
fn a_huge_wall_gap_is_refused_naming_the_key() {
    let s = Scene::from_toml(
        "[simulation]\nparticle_radius = 0.01\nwall_gap = 10\n\
         [[wall]]\nbox = { min = [0, 0, 0], max = [0.4, 0.4, 0.4] }\n\
         [[fluid_block]]\nmin = [0.0, 0.0, 0.0]\nmax = [0.4, 0.4, 0.04]\n",
    )
    .unwrap();
    let e = s.validate().unwrap_err();
    assert!(
        e.contains("simulation.wall_gap") && e.contains("0.04"),
        "{e}"
    );
}

#[test]
fn a_wall_gap_that_drops_every_site_is_an_error_naming_the_key() {
    // sites 0.01 m above the floor, closer than half the gap (0.0175 m)
    let e = refused(
        "[simulation]\nparticle_radius = 0.01\nwall_gap = 0.035\n\
         [[wall]]\nbox = { min = [0, 0, 0], max = [0.4, 0.4, 0.4] }\n\
         [[fluid_block]]\nmin = [0.0, 0.0, 0.0]\nmax = [0.4, 0.4, 0.02]\n",
    );
    assert!(
        e.contains("400 lattice sites") && e.contains("wall_gap = 0.035"),
        "{e}"
    );
}

#[test]
fn a_domain_that_excludes_the_fluid_is_an_error() {
    let e = refused(
        "[simulation]\nparticle_radius = 0.01\ndomain = { min = [0, 0, 1], max = [1, 1, 2] }\n\
         [[fluid_block]]\nmin = [0.0, 0.0, 0.0]\nmax = [0.2, 0.2, 0.2]\n",
    );
    assert!(
        e.contains("1000 lattice sites") && e.contains("simulation.domain"),
        "{e}"
    );
}

#[test]
fn fluid_lost_reports_a_run_whose_particles_all_left_the_domain() {
    let s = scene(
        "[simulation]\nparticle_radius = 0.01\ngravity = [0, 0, 0]\n\
         domain = { min = [-0.1, -0.1, -0.1], max = [0.3, 0.3, 0.3] }\n\
         [[fluid_block]]\nmin = [0, 0, 0]\nmax = [0.1, 0.1, 0.1]\nvelocity = [50, 0, 0]\n",
    );
    let mut sim = Simulation::from_scene(&s).unwrap();
    assert_eq!(sim.fluid_lost(), None, "fluid at the start");
    while sim.solver.time < 0.05 && sim.fluid_lost().is_none() {
        sim.step(0.05);
    }
    let why = sim
        .fluid_lost()
        .expect("all 125 particles left a 0.4 m domain at 50 m/s");
    assert!(
        why.contains("125 particles left simulation.domain"),
        "{why}"
    );
}
