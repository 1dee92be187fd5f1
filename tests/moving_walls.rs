//! Moving walls (SPEC sec. 7, 8) against facts that do not come from the solver: Galilean
//! invariance, the tilt of a free surface under acceleration (atan(a / g)), and no penetration
//! of a fast paddle judged after every step by the exact inside test of the original mesh at
//! its pose; each for both pressure solvers. Newton's bucket is in tests/newtons_bucket.rs.

mod common;

use common::{advance, examples_dir, fit_line, simulation_with, surface_points};
use glam::Vec3A;
use polywall::sph::params::SolverKind;
use polywall::world::Simulation;

const G: f32 = 9.81;

/// Root-mean-square and largest speed of the fluid relative to `frame_velocity`.
fn relative_speeds(sim: &Simulation, frame_velocity: Vec3A) -> (f32, f32) {
    let v = &sim.solver.particles.vel;
    let (sum2, max) = v.iter().fold((0.0f32, 0.0f32), |(s, m), &vi| {
        let u = (vi - frame_velocity).length();
        (s + u * u, m.max(u))
    });
    ((sum2 / v.len() as f32).sqrt(), max)
}

/// Particles inside any wall at the current time, by the winding number of each original mesh
/// moved to its pose (`mesh_at`, from the scene's motion in f64; not the discrete boundary):
/// a second judge, independent of `wall::inside`, for the one-particle slab test.
fn particles_inside_moved_walls(sim: &Simulation) -> usize {
    let t = sim.solver.time;
    let moved: Vec<_> = sim
        .solver
        .walls
        .iter()
        .map(|w| (w.kind, w.mesh_at(t)))
        .collect();
    sim.solver
        .particles
        .pos
        .iter()
        .filter(|p| {
            moved.iter().any(|(kind, mesh)| {
                let w = mesh.winding_number(p.as_dvec3());
                match kind {
                    polywall::wall::WallKind::Solid => w > 0.5,
                    polywall::wall::WallKind::Container => w < 0.5,
                    polywall::wall::WallKind::Shell => false,
                }
            })
        })
        .count()
}

const BOX_R: f32 = 0.004;
const BOX_DEPTH: f32 = 0.06;

/// A closed 0.1 x 0.1 x 0.12 m box, filled 6 cm deep, with a motion and an initial fluid
/// velocity. Sound speed fixed so that the static and moving runs are the same problem (for
/// DFSPH it sets only the artificial viscosity, the same in both runs).
fn box_scene(block_velocity: [f32; 3], boundary: &str, motion: &str) -> String {
    format!(
        r#"
        [simulation]
        particle_radius = {BOX_R}
        duration = 0.8
        [fluid]
        speed_of_sound = 15.0
        viscosity = 0.5
        artificial_viscosity = 0.1
        [[fluid_block]]
        min = [0.0, 0.0, 0.0]
        max = [0.1, 0.1, {BOX_DEPTH}]
        velocity = {block_velocity:?}
        [[wall]]
        box = {{ min = [0.0, 0.0, 0.0], max = [0.1, 0.1, 0.12] }}
        boundary = "{boundary}"
        {motion}
        "#
    )
}

/// Fluid at rest in a closed box that translates at constant velocity stays at rest relative to
/// the box: a wrong wall velocity in the viscosity term would drag it (no-slip walls), a guard
/// that judged absolute instead of relative motion would push it, and either shows up as
/// relative speeds of the order of the box speed (1 m/s here). The solver does not bring even a
/// box at rest fully to rest (tests/hydrostatic.rs, ignored test: rms 0.03-0.06 m/s remain), so
/// the same box at rest, same lattice and settings, is the reference for that residual motion.
fn translating_box_carries_its_fluid(solver: SolverKind, boundary: &str) {
    let box_velocity = Vec3A::new(0.8, -0.5, 0.3);
    let v = box_velocity.to_array();
    let motion = format!("[wall.motion]\nlinear_velocity = {v:?}");
    let here = std::path::Path::new(".");
    let mut moving = simulation_with(&box_scene(v, boundary, &motion), here, solver);
    let mut fixed = simulation_with(&box_scene([0.0; 3], boundary, ""), here, solver);
    let scale = (G * BOX_DEPTH).sqrt();
    let (mut rms_moving, mut rms_fixed, mut max_moving) = (0.0f32, 0.0f32, 0.0f32);
    let mut inside = 0;
    // 0.2 s of start-up (the lattice settles under gravity), then 6 samples 0.1 s apart
    advance(&mut moving, 0.2);
    advance(&mut fixed, 0.2);
    for k in 1..=6 {
        let t = 0.2 + 0.1 * k as f64;
        inside += advance(&mut moving, t);
        advance(&mut fixed, t);
        let m = relative_speeds(&moving, box_velocity);
        let f = relative_speeds(&fixed, Vec3A::ZERO);
        rms_moving += m.0 / 6.0;
        rms_fixed += f.0 / 6.0;
        max_moving = max_moving.max(m.1);
    }
    eprintln!(
        "{}, {boundary} walls: relative speed / sqrt(gH): moving box mean rms {:.4} (max {:.4}); box at rest mean rms {:.4}",
        solver.name(),
        rms_moving / scale,
        max_moving / scale,
        rms_fixed / scale
    );
    assert_eq!(inside, 0, "particles inside the moving box's walls");
    assert_eq!(moving.solver.particles.len(), fixed.solver.particles.len());
    // small against sqrt(g H) = 0.77 m/s, and as small as in the box at rest
    assert!(rms_moving < 0.1 * scale, "rms {rms_moving} m/s");
    assert!(
        rms_moving < 1.2 * rms_fixed,
        "moving {rms_moving} m/s vs at rest {rms_fixed} m/s"
    );
    // and the fluid went along with the box (mean position relative to it as at rest)
    let centre = |s: &Simulation, shift: Vec3A| {
        let p = &s.solver.particles.pos;
        p.iter().map(|&x| x - shift).sum::<Vec3A>() / p.len() as f32
    };
    let shift = box_velocity * moving.solver.time as f32;
    let drift = centre(&moving, shift) - centre(&fixed, Vec3A::ZERO);
    assert!(
        drift.length() < 0.25 * BOX_R,
        "fluid drifted {drift} relative to the box"
    );
}

both_solvers!(
    |s| translating_box_carries_its_fluid(s, "reconstructed"),
    fluid_at_rest_in_a_translating_box_stays_at_rest_relative_to_it,
    fluid_at_rest_in_a_translating_box_stays_at_rest_relative_to_it_dfsph,
);

both_solvers!(
    |s| translating_box_carries_its_fluid(s, "particles"),
    /// The same with the particle-wall baseline: its boundary particles move with the box.
    particle_wall_box_translating_carries_its_fluid_too,
    particle_wall_box_translating_carries_its_fluid_too_dfsph,
);

/// A tank accelerating at a = g / 4 along x carries its water with it; in the tank's frame
/// gravity is g - a, so the settled free surface is a plane tilted by atan(a / g) = 14.04 deg,
/// rising at the back. Very viscous water (2 Pa s) damps the start-up sloshing (period 0.6 s)
/// within CI's time; viscosity does not change the state of rigid motion. At r = 3 mm (33
/// particles along the tank): at 4 mm the top particles' tilt missed by +0.61 deg (DFSPH,
/// poly6), -0.68 (DFSPH, cubic spline) and -0.20 (WCSPH); at 3 mm by +0.08 and -0.25 (WCSPH),
/// at 2 mm by -0.04 and -0.22 (docs/validation.md).
fn accelerating_tank_tilts(solver: SolverKind) {
    let (length, width, depth) = (0.2f32, 0.06f32, 0.06f32);
    let a = 0.25 * G;
    let toml = format!(
        r#"
        [simulation]
        particle_radius = 0.003
        duration = 1.2
        [fluid]
        viscosity = 2.0
        artificial_viscosity = 0.1
        speed_of_sound = 15.0
        [[fluid_block]]
        min = [0.0, 0.0, 0.0]
        max = [{length}, {width}, {depth}]
        [[wall]]
        box = {{ min = [0.0, 0.0, 0.0], max = [{length}, {width}, 0.15] }}
        [wall.motion]
        linear_acceleration = [{a}, 0.0, 0.0]
        "#
    );
    let mut sim = simulation_with(&toml, std::path::Path::new("."), solver);
    let expected = (a / G).atan().to_degrees();
    let mut inside = 0;
    // the viscous water settles by about 0.5 s; the tilt is averaged over 0.8-1.2 s
    let (mut tilt, mut worst_rms, mut samples) = (0.0f32, 0.0f32, 0);
    for k in 1..=24 {
        let t = 0.05 * k as f64;
        inside += advance(&mut sim, t);
        let origin = Vec3A::new(0.5 * a * (t * t) as f32, 0.0, 0.0);
        let h = sim.solver.params.h;
        let profile: Vec<(f32, f32)> = surface_points(&sim, origin, 0.012)
            .into_iter()
            .filter(|p| p.x > h && p.x < length - h)
            .map(|p| (p.x, p.z))
            .collect();
        let (_, slope, rms) = fit_line(&profile);
        if t > 0.8 - 1e-9 {
            tilt += (-slope).atan().to_degrees();
            worst_rms = worst_rms.max(rms);
            samples += 1;
        }
    }
    tilt /= samples as f32;
    eprintln!(
        "{}: tilt {tilt:.3} deg, atan(a/g) = {expected:.3} deg, error {:.3} deg; surface off its plane by {:.5} m rms (worst sample)",
        solver.name(),
        tilt - expected,
        worst_rms
    );
    assert_eq!(inside, 0, "particles inside the moving tank's walls");
    assert!(
        (tilt - expected).abs() < 0.5,
        "tilt {tilt} deg, expected {expected}"
    );
    // a plane, within a quarter of the particle spacing
    assert!(
        worst_rms < 0.25 * 0.006,
        "surface rms off a plane {worst_rms} m"
    );
}

both_solvers!(
    accelerating_tank_tilts,
    free_surface_of_an_accelerating_tank_tilts_to_atan_a_over_g,
    free_surface_of_an_accelerating_tank_tilts_to_atan_a_over_g_dfsph,
);

/// A fast paddle (tip speed 2.7 m/s, three times sqrt(g H) and 2.8 times the water's rms speed
/// of 0.97 m/s) started impulsively in a tank: after every step, no particle is inside the paddle
/// or outside the tank, judged by the winding number of the original meshes moved to their
/// poses. The blade is
/// 1.2 cm thick; its voxels are 4 mm (3 per thickness: at the default 1 cm a voxel's nearest
/// plane can belong to the far face, and the water blows up).
fn fast_paddle(solver: SolverKind) {
    let omega = 45.0f32;
    let half_length = 0.06f32; // paddle.obj at scale 0.6
    let toml = format!(
        r#"
        [simulation]
        particle_radius = 0.005
        duration = 0.3
        [[fluid_block]]
        min = [-0.1, -0.1, 0.0]
        max = [0.1, 0.1, 0.08]
        [[wall]]
        box = {{ min = [-0.1, -0.1, 0.0], max = [0.1, 0.1, 0.15] }}
        [[wall]]
        mesh = "paddle/paddle.obj"
        scale = 0.6
        voxel_size = 0.004
        [wall.motion]
        angular_velocity_deg = [0.0, 0.0, {}]
        "#,
        omega.to_degrees()
    );
    let mut sim = simulation_with(&toml, &examples_dir(), solver);
    let start_count = sim.solver.particles.len();
    let (mut inside, mut rms_fluid, mut max_fluid) = (0, 0.0f32, 0.0f32);
    let checks = 30; // samples of the water's speed; the inside count runs every step
    for k in 1..=checks {
        inside += advance(&mut sim, 0.01 * k as f64);
        let (rms, max) = relative_speeds(&sim, Vec3A::ZERO);
        rms_fluid += rms / checks as f32;
        max_fluid = max_fluid.max(max);
    }
    let tip = omega * half_length;
    eprintln!(
        "paddle, {}: tip {tip:.2} m/s, water rms speed {rms_fluid:.3} m/s (mean over 0.3 s), fastest particle {max_fluid:.3} m/s; {} steps, {} guard crossings, {} plane pushes",
        solver.name(), sim.solver.steps, sim.solver.guard_hits.crossing, sim.solver.guard_hits.plane
    );
    assert_eq!(
        inside, 0,
        "particles inside a wall (summed over every step)"
    );
    // the protection was needed: the guard corrected particles (so the count above judged it)
    common::assert_guard_acted(&sim);
    assert_eq!(sim.solver.particles.len(), start_count, "particles lost");
    assert!(tip > 2.5 * rms_fluid, "water faster than the blade tip");
    // the paddle really stirred: the water moves, and would have been swept into the blade
    assert!(rms_fluid > 0.1, "water rms speed {rms_fluid} m/s");
}

both_solvers!(
    fast_paddle,
    fast_paddle_lets_no_particle_into_itself,
    fast_paddle_lets_no_particle_into_itself_dfsph,
);

/// The exact crossing guard judges motion relative to the wall: a slab moving 2.5 cm per step
/// (more than its 1 cm thickness and than h) overtakes a particle at rest in front of it. The
/// particle must never be inside the moved slab (winding number) nor behind it; it is carried
/// along in front. Judged in the world frame, the particle would not have moved and the slab
/// would have jumped over it. The fixed step is the test's point (2.5 cm per step), so DFSPH
/// runs at it too instead of its CFL step.
fn slab_carries_a_particle(solver: SolverKind) {
    let toml = r#"
        [simulation]
        particle_radius = 0.005
        gravity = [0.0, 0.0, 0.0]
        time_step = 0.001
        duration = 0.02
        [fluid]
        speed_of_sound = 10.0
        [[fluid_block]]
        min = [0.04, 0.0, 0.0]
        max = [0.05, 0.01, 0.01]
        [[wall]]
        box = { min = [0.0, -0.05, -0.05], max = [0.01, 0.05, 0.05] }
        kind = "solid"
        [wall.motion]
        linear_velocity = [25.0, 0.0, 0.0]
        "#;
    let mut sim = simulation_with(toml, std::path::Path::new("."), solver);
    assert_eq!(sim.solver.particles.len(), 1);
    for _ in 0..20 {
        sim.step(1.0);
        let front = 0.01 + 25.0 * sim.solver.time as f32;
        let x = sim.solver.particles.pos[0];
        assert_eq!(
            particles_inside_moved_walls(&sim),
            0,
            "inside the slab at {x}"
        );
        assert!(
            x.x > front,
            "particle at {x} behind the slab's front {front}"
        );
    }
    // carried along at the slab's speed, by the guard judging the relative motion (measured:
    // one push back from the plane the particle saw, after which it moves with the slab)
    assert!((sim.solver.particles.vel[0].x - 25.0).abs() < 1.0);
    common::assert_guard_acted(&sim);
}

both_solvers!(
    slab_carries_a_particle,
    slab_faster_than_its_thickness_per_step_carries_a_particle_along,
    slab_faster_than_its_thickness_per_step_carries_a_particle_along_dfsph,
);
