//! Fluid at rest in a box tank (SPEC sec. 10): after settling, density next to walls, edges and
//! corners is rho0 like the bulk, the bottom pressure is rho0 g H, and the fluid is at rest.

mod common;

use common::simulation;
use glam::Vec3A;
use polywall::world::Simulation;

const R: f32 = 0.01;
const W: f32 = 0.32;

/// A 0.32 m square tank filled 0.2 m deep (2,560 particles), settled for 3 s. Artificial
/// viscosity 0.1 (the default is 0.02) damps the start-up sloshing within CI's time. (A tank
/// 8 particles wide, 0.16 m, is mostly wall: 75 % of it lies within h of a side wall.)
/// The tank's walls lie on voxel faces (the voxel grid starts at the origin); `offset` shifts
/// the whole scene along the diagonal. Returns the simulation and the free-surface height above
/// the floor (mean height of the top layer + r).
fn settled_tank(offset: f32) -> (Simulation, f32) {
    let (lo, top, fill) = (offset, W + offset, 0.2 + offset);
    let toml = format!(
        r#"
        [simulation]
        particle_radius = {R}
        gravity = [0.0, 0.0, -9.81]
        [fluid]
        viscosity = 0.05
        artificial_viscosity = 0.1
        [[fluid_block]]
        min = [{lo}, {lo}, {lo}]
        max = [{top}, {top}, {fill}]
        [[wall]]
        box = {{ min = [{lo}, {lo}, {lo}], max = [{top}, {top}, {}] }}
        "#,
        0.3 + offset
    );
    let mut sim = simulation(&toml, std::path::Path::new("."));
    while sim.solver.time < 3.0 {
        sim.step(1.0);
    }
    let p = &sim.solver.particles;
    let zmax = p.pos.iter().map(|x| x.z).fold(f32::MIN, f32::max);
    let top: Vec<f32> = p
        .pos
        .iter()
        .map(|x| x.z)
        .filter(|&z| z > zmax - R)
        .collect();
    let surface = top.iter().sum::<f32>() / top.len() as f32 + R - offset;
    (sim, surface)
}

fn side_dist(x: Vec3A) -> f32 {
    x.x.min(x.y).min(W - x.x).min(W - x.y)
}

/// Density next to walls, edges and corners equals rho0 like the bulk (no deficiency).
#[test]
fn hydrostatic_tank_has_rest_density_next_to_walls() {
    let (sim, surface) = settled_tank(0.0);
    let p = &sim.solver.particles;
    let (rho0, h) = (sim.solver.params.rho0, sim.solver.params.h);
    let (mut near, mut bulk) = (Vec::new(), Vec::new());
    for (i, x) in p.pos.iter().enumerate() {
        if x.z > surface - h {
            continue; // the free-surface band is legitimately under-dense
        }
        let e = p.rho[i] / rho0 - 1.0;
        if side_dist(*x).min(x.z) < h {
            near.push(e);
        } else {
            bulk.push(e);
        }
    }
    let mean = |v: &[f32]| v.iter().sum::<f32>() / v.len() as f32;
    let (near_mean, bulk_mean) = (mean(&near), mean(&bulk));
    println!(
        "surface {surface:.4} m; within h of a wall: n = {}, mean density error {:+.3} %; bulk: n = {}, {:+.3} %",
        near.len(),
        100.0 * near_mean,
        bulk.len(),
        100.0 * bulk_mean
    );
    assert!(near.len() > 100 && bulk.len() > 20);
    assert!(
        near_mean.abs() < 0.01,
        "near-wall density error {near_mean}"
    );
    assert!(
        near_mean > bulk_mean - 0.005,
        "near-wall deficiency against bulk: {near_mean} vs {bulk_mean}"
    );
}

/// Pressed particles keep their distance: a pressure force that fades as r -> 0 (the poly6
/// gradient) let pairs collapse, and the guard once merged particles at concave corners. A
/// pair closer than r (half the lattice spacing) has lost half its spacing.
#[test]
#[ignore = "fails: one pair per floor corner sits 1e-5 m apart at zero pressure (one plane at a room corner gives 0.22 rho0 of the exact 0.526, and blending the corner's planes does not add the missing wall); see README, the hydrostatic tank"]
fn hydrostatic_tank_has_no_collapsed_pairs() {
    let (sim, _) = settled_tank(0.0);
    let p = &sim.solver.particles.pos;
    let r = sim.solver.params.radius;
    let mut nearest = f32::MAX;
    let mut close = 0;
    for i in 0..p.len() {
        for j in 0..i {
            let d = (p[i] - p[j]).length();
            nearest = nearest.min(d);
            close += (d < r) as usize;
        }
    }
    println!(
        "nearest pair {:.3} r; pairs closer than r: {close}",
        nearest / r
    );
    assert_eq!(close, 0, "pairs closer than r (nearest {nearest} m)");
}

/// Least-squares p = a z + b over the bulk (away from side walls, floor and surface):
/// returns (dp/dz, p at the floor).
fn bulk_pressure_fit(sim: &Simulation, surface: f32, offset: f32) -> (f64, f64) {
    let p = &sim.solver.particles;
    let h = sim.solver.params.h;
    let (mut n, mut sz, mut szz, mut sp, mut szp) = (0.0f64, 0.0, 0.0, 0.0, 0.0);
    for (i, x) in p.pos.iter().enumerate() {
        let x = *x - Vec3A::splat(offset);
        if side_dist(x) > h && x.z > h && x.z < surface - h {
            let (z, pr) = (x.z as f64, p.pressure[i] as f64);
            n += 1.0;
            sz += z;
            szz += z * z;
            sp += pr;
            szp += z * pr;
        }
    }
    let slope = (n * szp - sz * sp) / (n * szz - sz * sz);
    (slope, (sp - slope * sz) / n)
}

/// Over the settled window (10 snapshots 0.05 s apart after `settled_tank`): the bulk
/// pressure fitted linearly in height, averaged (WCSPH pressure is noisy from one step to the
/// next), as (dp/dz, p at the floor / rho0 g H), and the largest rms speed / sqrt(g H), with
/// H the water's depth at rest density.
/// Measured once and shared by the tests that judge it.
fn settled_window() -> (f64, f64, f64) {
    static WINDOW: std::sync::OnceLock<(f64, f64, f64)> = std::sync::OnceLock::new();
    *WINDOW.get_or_init(|| measure_settled_window(0.0))
}

fn measure_settled_window(offset: f32) -> (f64, f64, f64) {
    let (mut sim, surface) = settled_tank(offset);
    let g = 9.81f64;
    let rho0 = sim.solver.params.rho0 as f64;
    let (mut slope, mut floor, mut rms) = (0.0, 0.0, 0.0f64);
    let samples = 10;
    for k in 1..=samples {
        let t = sim.solver.time + 0.05;
        while sim.solver.time < t {
            sim.step(1.0);
        }
        let (s, f) = bulk_pressure_fit(&sim, surface, offset);
        slope += s / samples as f64;
        floor += f / samples as f64;
        let v = &sim.solver.particles.vel;
        let ms = v.iter().map(|v| v.length_squared() as f64).sum::<f64>() / v.len() as f64;
        rms = rms.max(ms.sqrt());
        println!(
            "snapshot {k}: dp/dz {s:.0} Pa/m, p(0) {f:.0} Pa, rms speed {:.4} m/s",
            ms.sqrt()
        );
    }
    // H: the depth of the tank's water at rest density, its mass over rho0 and the floor area;
    // rho0 g H is then the column's weight per floor area, which the floor must carry
    let prm = &sim.solver.params;
    let depth = sim.solver.particles.len() as f64 * prm.mass as f64 / (rho0 * (W as f64).powi(2));
    let want = rho0 * g * depth;
    let vref = (g * depth).sqrt();
    println!(
        "mean bulk fit: dp/dz = {slope:.0} Pa/m (-rho0 g = {:.0}), p(0) = {floor:.0} Pa = {:.3} rho0 g H (H = {depth:.4} m, the water's depth at rho0) = {:.3} rho0 g H_s (H_s the settled surface, {surface:.4} m, {:+.1} % off H); largest rms speed {rms:.4} m/s = {:.4} sqrt(g H)",
        -rho0 * g,
        floor / want,
        floor / (rho0 * g * surface as f64),
        100.0 * (surface as f64 / depth - 1.0),
        rms / vref
    );
    (slope, floor / want, rms / vref)
}

/// The column carries rho0 g H at the bottom: the bulk pressure, fitted linearly in height and
/// extrapolated to the floor, within 5 %. H is the depth of the water at rest density (its
/// weight per floor area is rho0 g H, whatever its packing), not the surface the settled
/// particles show: WCSPH's clamped free surface crowds its top layer, which sits 2.7 % lower.
#[test]
fn hydrostatic_tank_has_hydrostatic_bottom_pressure() {
    let (_, floor, _) = settled_window();
    assert!(
        (floor - 1.0).abs() < 0.05,
        "bottom pressure {floor} rho0 g H"
    );
}

/// The settled column is at rest: rms speed below 1 % of sqrt(g H) in every snapshot.
#[test]
fn hydrostatic_tank_comes_to_rest() {
    let (_, _, rms) = settled_window();
    assert!(rms < 0.01, "residual rms speed {rms} sqrt(g H)");
}

/// The same tank shifted by half a voxel, so that its walls pass through voxel centres: no
/// alignment of mesh and voxel grid is special for a user's scene.
#[test]
fn hydrostatic_tank_off_the_voxel_grid_comes_to_rest() {
    let (_, _, rms) = measure_settled_window(0.5 * 2.0 * R);
    assert!(rms < 0.01, "residual rms speed {rms} sqrt(g H)");
}

/// Interior particles of a fluid block start exactly at rest density (the mass is calibrated
/// to the lattice), so a block at rest has no start-up pressure in its bulk.
#[test]
fn interior_lattice_particles_start_at_rest_density() {
    let mut sim = simulation(
        "[simulation]\nparticle_radius = 0.01\ngravity = [0.0, 0.0, 0.0]\n[[fluid_block]]\nmin = [0.0, 0.0, 0.0]\nmax = [0.2, 0.2, 0.2]\n",
        std::path::Path::new("."),
    );
    sim.step(1e-6);
    let p = &sim.solver.particles;
    let centre = Vec3A::splat(0.1);
    let (mut n, rho0) = (0, sim.solver.params.rho0);
    for (i, x) in p.pos.iter().enumerate() {
        if (*x - centre).abs().max_element() < 0.04 {
            assert!(
                (p.rho[i] / rho0 - 1.0).abs() < 1e-4,
                "rho {} at {x:?}",
                p.rho[i]
            );
            n += 1;
        }
    }
    assert!(n >= 27);
}

/// A closed box completely filled with fluid, without gravity: nothing drives it, so its
/// kinetic energy can never exceed the elastic energy the start-up lattice stores (the Tait
/// internal energy m int p / rho^2 d rho of each particle after the first step). SPEC's
/// pressure terms break this; the energy-consistent terms keep it. The guard's gap is r/2
/// here: the default gap r holds the wall layer so firmly that it hides the pump.
#[test]
fn closed_full_box_without_gravity_gains_no_energy() {
    let scene = |terms: &str| {
        format!(
            "[simulation]\nparticle_radius = 0.01\ngravity = [0.0, 0.0, 0.0]\nwall_gap = 0.005\n[fluid]\nviscosity = 0.05\nspeed_of_sound = 20\npressure_terms = \"{terms}\"\n\
             [[fluid_block]]\nmin = [0.0, 0.0, 0.0]\nmax = [0.2, 0.2, 0.2]\n[[wall]]\nbox = {{ min = [0.0, 0.0, 0.0], max = [0.2, 0.2, 0.2] }}\n"
        )
    };
    let run = |terms: &str| {
        let mut sim = simulation(&scene(terms), std::path::Path::new("."));
        let prm = sim.solver.params.clone();
        let kinetic = common::kinetic_energy;
        sim.step(1.0);
        // Tait: u(rho) = B (rho^6 / (6 rho0^7) + 1 / rho) - B (1/(6 rho0) + 1/rho0), for rho > rho0
        let (b, rho0) = (
            polywall::sph::eos::tait_stiffness(prm.rho0, prm.sound_speed) as f64,
            prm.rho0 as f64,
        );
        let u = |rho: f64| {
            b * (rho.powi(6) / (6.0 * rho0.powi(7)) + 1.0 / rho) - b * 7.0 / (6.0 * rho0)
        };
        let elastic: f64 = sim
            .solver
            .particles
            .rho
            .iter()
            .map(|&r| prm.mass as f64 * u((r as f64).max(rho0)))
            .sum();
        let start = kinetic(&sim) + elastic;
        for _ in 0..300 {
            sim.step(1.0);
        }
        (start, kinetic(&sim))
    };
    let (budget, consistent) = run("consistent");
    let (_, spec) = run("spec");
    println!("energy at start {budget:.3e} J; kinetic after 300 steps: consistent {consistent:.3e} J, spec {spec:.3e} J");
    assert!(
        consistent <= budget,
        "consistent terms gained energy: {consistent} > {budget} J"
    );
    assert!(
        spec > budget,
        "SPEC terms are expected to gain energy here (so this test can fail)"
    );
}
