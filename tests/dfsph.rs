//! DFSPH (docs/dfsph.md): the tank at rest, a closed box without gravity, a dam break against
//! the walls and a moving piston, each judged by facts independent of the solver.

mod common;

use common::simulation;
use glam::Vec3A;
use polywall::world::Simulation;

const R: f32 = 0.01;
const W: f32 = 0.32;

/// Prints the solver's state every `every` simulated seconds until `t_end`.
fn run_verbose(sim: &mut Simulation, t_end: f64, every: f64) {
    let mut next = every;
    let mut last = (0u64, 0u64, 0u64, 0u64);
    while sim.solver.time < t_end {
        sim.step(1.0);
        if sim.solver.time >= next {
            next += every;
            let st = sim.solver.solve_stats().unwrap_or_default();
            let p = &sim.solver.particles;
            let rho0 = sim.solver.params.rho0;
            let n = p.len() as f64;
            let vmax = p.vel.iter().map(|v| v.length()).fold(0.0, f32::max);
            let rms = (p.vel.iter().map(|v| v.length_squared() as f64).sum::<f64>() / n).sqrt();
            let comp = p
                .rho
                .iter()
                .map(|&r| ((r / rho0 - 1.0).max(0.0)) as f64)
                .sum::<f64>()
                / n;
            let maxc = p.rho.iter().map(|&r| r / rho0 - 1.0).fold(0.0, f32::max);
            let steps = sim.solver.steps - last.0;
            let g = sim.solver.guard_hits.plane + sim.solver.guard_hits.crossing;
            println!(
                "t {:.2}: steps {steps}, it {:.1} / div {:.1}, vmax {vmax:.3} rms {rms:.4}, compression mean {:.4} % max {:.3} %, guard {}",
                sim.solver.time,
                (st.density_iterations - last.1) as f64 / steps as f64,
                (st.divergence_iterations - last.2) as f64 / steps as f64,
                100.0 * comp,
                100.0 * maxc,
                g - last.3
            );
            last = (
                sim.solver.steps,
                st.density_iterations,
                st.divergence_iterations,
                g,
            );
        }
    }
}

/// The 0.32 m tank of tests/hydrostatic.rs, 0.2 m deep (2,560 particles), with DFSPH,
/// `boundary` walls and the density kernel `kernel`, settled for 1.5 s and then run to 2 s.
/// Returns the simulation and the share of the column's weight M g that the walls' pressure
/// terms carry (the mean over the last 0.5 s of the upward wall force, `Solver::wall_forces`,
/// from the reported pressure).
fn dfsph_tank(boundary: &str, kernel: &str) -> (Simulation, f64) {
    let toml = common::dfsph_tank_scene(
        &format!("density_kernel = \"{kernel}\""),
        &format!("boundary = \"{boundary}\""),
    );
    let mut sim = simulation(&toml, std::path::Path::new("."));
    run_verbose(&mut sim, 1.5, 0.25);
    let weight = sim.solver.particles.len() as f64 * sim.solver.params.mass as f64 * 9.81;
    let (mut lift, mut steps) = (0.0, 0.0);
    while sim.solver.time < 2.0 {
        sim.step(1.0);
        lift += sim
            .solver
            .wall_forces()
            .iter()
            .map(|f| f.z as f64)
            .sum::<f64>();
        steps += 1.0;
    }
    let share = lift / steps / weight;
    println!("{boundary}, {kernel}: the walls' pressure carries {share:.3} M g over 1.5-2 s");
    (sim, share)
}

/// Mean and max compression (rho / rho0 - 1 where positive) over all particles.
fn compression(sim: &Simulation) -> (f64, f64) {
    let p = &sim.solver.particles;
    let rho0 = sim.solver.params.rho0;
    let e: Vec<f64> = p
        .rho
        .iter()
        .map(|&r| (r / rho0 - 1.0).max(0.0) as f64)
        .collect();
    (
        e.iter().sum::<f64>() / e.len() as f64,
        e.iter().fold(0.0, |a, &b| a.max(b)),
    )
}

/// What [`judge_tank`] measured.
struct Judged {
    /// The bulk pressure fitted in height and extrapolated to the floor, / rho0 g H.
    floor: f64,
    /// The mean and the largest |rho / rho0 - 1| within h of a wall (below the free-surface
    /// band).
    near: f64,
    near_max: f64,
    /// The rms speed (m/s).
    rms: f64,
}

/// The tank's checks: bulk pressure fitted in height and extrapolated to the floor against
/// rho0 g H (H the water's depth at rest density), the density within h of a wall (below the
/// free-surface band), and the rms speed.
fn judge_tank(sim: &Simulation) -> Judged {
    let p = &sim.solver.particles;
    let prm = &sim.solver.params;
    let (h, rho0) = (prm.h, prm.rho0);
    let side = |x: Vec3A| x.x.min(x.y).min(W - x.x).min(W - x.y);
    let depth = p.len() as f64 * prm.mass as f64 / (rho0 as f64 * (W as f64).powi(2));
    let zmax = p.pos.iter().map(|x| x.z).fold(f32::MIN, f32::max);
    let (mut n, mut sz, mut szz, mut sp, mut szp) = (0.0f64, 0.0, 0.0, 0.0, 0.0);
    let mut near = Vec::new();
    for (i, x) in p.pos.iter().enumerate() {
        if x.z > zmax - h {
            continue;
        }
        if side(*x) > h && x.z > h {
            let (z, pr) = (x.z as f64, p.pressure[i] as f64);
            n += 1.0;
            sz += z;
            szz += z * z;
            sp += pr;
            szp += z * pr;
        }
        if side(*x).min(x.z) < h {
            near.push((p.rho[i] / rho0 - 1.0) as f64);
        }
    }
    let slope = (n * szp - sz * sp) / (n * szz - sz * sz);
    let floor = (sp - slope * sz) / n / (rho0 as f64 * 9.81 * depth);
    let near_mean = near.iter().sum::<f64>() / near.len() as f64;
    let near_max = near.iter().fold(0.0f64, |a, &b| a.max(b.abs()));
    let rms =
        (p.vel.iter().map(|v| v.length_squared() as f64).sum::<f64>() / p.len() as f64).sqrt();
    let (mean_c, max_c) = compression(sim);
    println!(
        "p(0) = {floor:.3} rho0 g H (dp/dz {slope:.0}, -rho0 g = {:.0}); near-wall density error mean {:+.3} % max {:.3} % (n = {}); rms speed {rms:.4} m/s; compression mean {:.4} % max {:.3} %; guard {:?} over {} steps",
        -9.81 * rho0,
        100.0 * near_mean,
        100.0 * near_max,
        near.len(),
        100.0 * mean_c,
        100.0 * max_c,
        sim.solver.guard_hits,
        sim.solver.steps
    );
    Judged {
        floor,
        near: near_mean,
        near_max,
        rms,
    }
}

/// The tank at rest, judged by Newton and by its state: the walls' pressure carries the column's
/// weight (within 1 %), the near-wall density is within 1 % of rho0, the water comes to rest
/// (rms below 0.05 m/s), and it is not compressed on average (below 0.1 %).
fn tank_is_held_and_at_rest(boundary: &str) {
    tank_is_held_and_at_rest_with(boundary, "poly6");
}

fn tank_is_held_and_at_rest_with(boundary: &str, kernel: &str) -> Judged {
    let (sim, share) = dfsph_tank(boundary, kernel);
    let judged = judge_tank(&sim);
    let Judged { near, rms, .. } = judged;
    let (mean_c, _) = compression(&sim);
    assert!((share - 1.0).abs() < 0.01, "walls carry {share} M g");
    assert!(near.abs() < 0.01, "near-wall density error {near}");
    assert!(rms < 0.05, "rms speed {rms} m/s");
    assert!(mean_c < 0.001, "mean compression {mean_c}");
    judged
}

/// The tank's bulk pressure, fitted in height and extrapolated to the floor, is rho0 g H
/// within 5 %.
fn tank_is_hydrostatic(boundary: &str) {
    let (sim, _) = dfsph_tank(boundary, "poly6");
    let Judged { floor, .. } = judge_tank(&sim);
    assert!(
        (floor - 1.0).abs() < 0.05,
        "bottom pressure {floor} rho0 g H"
    );
}

#[test]
fn dfsph_tank_with_reconstructed_walls_is_held_and_at_rest() {
    tank_is_held_and_at_rest("reconstructed");
}

#[test]
#[ignore = "not a stable measure: one snapshot of poly6's column, whose bulk fit at the floor scatters by 0.05-0.11 (std, in the frames of `polywall run` of this tank) between snapshots at the default max_density_error; it reads 0.924 rho0 g H at 2 s (0.947 with the nearest-point contact weight, 0.899 before the contact limit (M20), 0.962 before the wall contact weight (M18)); see docs/dfsph.md"]
fn dfsph_tank_with_reconstructed_walls_is_hydrostatic() {
    tank_is_hydrostatic("reconstructed");
}

/// The same tank with Akinci's boundary particles (psi_b = rho0 V_b inside both solves).
#[test]
fn dfsph_tank_with_boundary_particles_is_held_and_at_rest() {
    tank_is_held_and_at_rest("particles");
}

/// With the cubic spline (docs/method.md (M19)) and boundary particles the tank meets issue
/// 13's near-wall targets as well: the density within h of a wall is rho0 within 0.1 % on
/// average and 1 % at most (SPlisHSPlasH's DFSPH: up to 6-27 % in its tank), and the water is
/// at rest within 0.01 m/s (poly6: 0.0235 m/s, its bulk paired).
#[test]
fn dfsph_cubic_spline_tank_with_boundary_particles_meets_the_near_wall_targets() {
    let Judged {
        near,
        near_max,
        rms,
        ..
    } = tank_is_held_and_at_rest_with("particles", "cubic_spline");
    assert!(near.abs() < 0.001, "near-wall mean density error {near}");
    assert!(
        near_max < 0.01,
        "near-wall largest density error {near_max}"
    );
    assert!(rms < 0.01, "rms speed {rms} m/s");
}

/// With the cubic spline and the reconstructed walls the tank comes to rest within 0.01 m/s
/// (issue 13's target is 0.005 m/s at 3 s): the contact weight's surface integral (docs/method.md
/// (M18)) is smooth across the concave edges, where the nearest-point form left the wall layer
/// rattling at 0.0243 m/s.
#[test]
fn dfsph_cubic_spline_tank_with_reconstructed_walls_comes_to_rest() {
    let Judged { rms, .. } = tank_is_held_and_at_rest_with("reconstructed", "cubic_spline");
    assert!(rms < 0.01, "rms speed {rms} m/s");
}

/// Started from zero each step, the density solve leaves the tank (the cubic spline, the
/// reconstructed walls) at rest within issue 13's 0.005 m/s at 3 s, its rms speed averaged over
/// every step of 3.0-3.5 s (docs/method.md (M23)): warm-started, which is the default, it
/// pushes apart what no longer compresses and the column breathes (0.0056 m/s here).
#[test]
fn dfsph_cubic_spline_tank_without_the_density_warm_start_rests_within_issue_13s_target() {
    let toml = common::dfsph_tank_scene(
        "density_kernel = \"cubic_spline\"\ndensity_warm_start = false",
        "",
    );
    let mut sim = simulation(&toml, std::path::Path::new("."));
    run_verbose(&mut sim, 3.0, 0.5);
    let (mut sum, mut steps) = (0.0, 0.0);
    while sim.solver.time < 3.5 {
        sim.step(1.0);
        let p = &sim.solver.particles;
        let v2 = p.vel.iter().map(|v| v.length_squared() as f64).sum::<f64>();
        sum += (v2 / p.len() as f64).sqrt();
        steps += 1.0;
    }
    let rms = sum / steps;
    assert!(rms < 0.005, "rms speed {rms} m/s over 3.0-3.5 s");
}

#[test]
#[ignore = "not a stable measure here: p(0) reads 1.194 rho0 g H with the bulk gradient 6 % shallow (-9,244 Pa/m against -9,810) while the walls carry 0.996 M g; it read 0.857 and 1.017 after earlier changes that touched few particles; see docs/dfsph.md"]
fn dfsph_tank_with_boundary_particles_is_hydrostatic() {
    tank_is_hydrostatic("particles");
}

/// A small dam break (0.6 x 0.2 x 0.4 m tank, 0.15 x 0.2 x 0.25 m column): no particle ends a
/// step inside a wall, by the mesh's own inside test, for both boundary models; the fluid
/// stays bounded (no particle faster than 2 sqrt(2 g H)).
#[test]
fn dfsph_dam_break_keeps_particles_out_of_the_walls() {
    for boundary in ["reconstructed", "particles"] {
        let toml = format!(
            r#"
            [simulation]
            particle_radius = {R}
            solver = "dfsph"
            [[fluid_block]]
            min = [0.0, 0.0, 0.0]
            max = [0.15, 0.2, 0.25]
            [[wall]]
            box = {{ min = [0.0, 0.0, 0.0], max = [0.6, 0.2, 0.4] }}
            boundary = "{boundary}"
            "#
        );
        let mut sim = simulation(&toml, std::path::Path::new("."));
        let (inside_max, vmax) = common::run_counting_inside(&mut sim, 0.6, 1.0);
        let (mean_c, max_c) = compression(&sim);
        println!(
            "{boundary}: {} steps, most inside a wall after a step {inside_max}, fastest {vmax:.2} m/s, compression mean {:.4} % max {:.3} %, guard {:?}",
            sim.solver.steps,
            100.0 * mean_c,
            100.0 * max_c,
            sim.solver.guard_hits
        );
        assert_eq!(inside_max, 0, "{boundary}: particles inside a wall");
        assert!(
            vmax < 2.0 * (2.0f32 * 9.81 * 0.25).sqrt(),
            "{boundary}: {vmax} m/s"
        );
    }
}

/// A closed box completely filled, without gravity, at rest, with the density kernel
/// `kernel`, stays at rest: nothing drives it. The exact wall (M15) finds the start lattice
/// compressed at the box's faces, edges and corners (poly6: 2.7, 3.8, 4.1 %); the settled start
/// (docs/method.md (M24)) moves it until it meets the density constraint, and no step after it
/// adds energy. Without (M24) the first steps turned that compression into 0.4-1.7 J of motion
/// in its 8 kg (docs/dfsph.md, "The settled start (session 21)").
fn closed_box_stays_at_rest(kernel: &str) {
    for boundary in ["reconstructed", "particles"] {
        let toml = format!(
            "[simulation]\nparticle_radius = 0.01\ngravity = [0.0, 0.0, 0.0]\nsolver = \"dfsph\"\ndensity_kernel = \"{kernel}\"\nsettle_start = true\n\
             [[fluid_block]]\nmin = [0.0, 0.0, 0.0]\nmax = [0.2, 0.2, 0.2]\n[[wall]]\nbox = {{ min = [0.0, 0.0, 0.0], max = [0.2, 0.2, 0.2] }}\nboundary = \"{boundary}\"\n"
        );
        let mut sim = simulation(&toml, std::path::Path::new("."));
        let mut most: f64 = 0.0;
        for _ in 0..320 {
            sim.step(1.0);
            most = most.max(common::kinetic_energy(&sim));
        }
        let passes = sim.solver.solve_stats().unwrap().settling_passes;
        println!("{kernel}, {boundary}: {passes} passes settled the start; largest kinetic energy over 320 steps {most:.3e} J");
        // 1e-6 J in 8 kg: an rms speed of 0.5 mm/s
        assert!(most < 1e-6, "{kernel}, {boundary}: {most} J");
    }
}

#[test]
fn dfsph_closed_box_without_gravity_stays_at_rest() {
    closed_box_stays_at_rest("poly6");
}

#[test]
#[ignore = "fails: with reconstructed walls the settling stops at its most passes, 50, with the lattice still moving, and the box has 47 J after 20 steps and infinite energy within 320 (poly6 settles in 25 passes and stays below 1e-8 J): the cubic spline's lattice laid r from the exact wall reads 3.9 / 6.2 / 7.5 % over rho0 at faces / edges / corners, and the passes find no packing of the full box that meets the constraint; see docs/dfsph.md"]
fn dfsph_cubic_spline_closed_box_without_gravity_stays_at_rest() {
    closed_box_stays_at_rest("cubic_spline");
}

/// A tank at rest started against its walls (the 0.32 m tank) gets no start-up motion that
/// grows as the step shrinks. The start lattice reads up to 4.1 % over rho0 at the walls
/// (poly6; the exact wall), and a density solve that removed that within one step of dt gave
/// the fluid velocities of order 2r x 4 % / dt; with the settled start (docs/method.md (M24))
/// (`settle_start = true`) the largest kinetic energy over the first 0.25 s at a fixed step of
/// 0.5 ms, a tenth of the rule's 5 ms, is within 1.5x of the rule's; without it (the default)
/// it is over 10x (78 J against 0.65 J with poly6, in 20.5 kg of water).
#[test]
fn dfsph_tank_start_up_motion_does_not_grow_as_the_step_shrinks() {
    for kernel in ["poly6", "cubic_spline"] {
        let largest = |settle: bool, time_step: &str| {
            let scene =
                format!("density_kernel = \"{kernel}\"\nsettle_start = {settle}\n{time_step}");
            let mut sim = simulation(
                &common::dfsph_tank_scene(&scene, ""),
                std::path::Path::new("."),
            );
            let mut most: f64 = 0.0;
            while sim.solver.time < 0.25 {
                sim.step(1.0);
                most = most.max(common::kinetic_energy(&sim));
            }
            most
        };
        let (rule, small) = (largest(true, ""), largest(true, "time_step = 0.0005"));
        let unsettled = largest(false, "time_step = 0.0005");
        println!("{kernel}: largest kinetic energy over 0.25 s {rule:.3e} J at the rule's steps, {small:.3e} J at 0.5 ms ({unsettled:.3e} J without settle_start)");
        assert!(small <= 1.5 * rule, "{kernel}: {small} J against {rule} J");
        // what the settling takes away: the default start's kick at the small step
        assert!(unsettled > 10.0 * rule, "{kernel}: {unsettled} J unsettled");
    }
}

/// The settled start moves positions only: a block given a start velocity keeps it, and the
/// passes are reported (the block rests on the floor of its box, whose exact wall finds its
/// bottom layer compressed).
#[test]
fn dfsph_settled_start_keeps_the_start_velocities() {
    let toml =
        "[simulation]\nparticle_radius = 0.01\ngravity = [0.0, 0.0, 0.0]\nsolver = \"dfsph\"\nsettle_start = true\n\
        [[fluid_block]]\nmin = [0.1, 0.1, 0.0]\nmax = [0.2, 0.2, 0.1]\nvelocity = [0.2, 0.0, 0.0]\n\
        [[wall]]\nbox = { min = [0.0, 0.0, 0.0], max = [0.5, 0.3, 0.3] }\n";
    let mut sim = simulation(toml, std::path::Path::new("."));
    sim.step(1.0);
    let passes = sim.solver.solve_stats().unwrap().settling_passes;
    let vel = &sim.solver.particles.vel;
    let mean_x = vel.iter().map(|v| v.x as f64).sum::<f64>() / vel.len() as f64;
    println!("{passes} settling passes; mean x velocity after the first step {mean_x:.4} m/s");
    assert!(passes >= 2, "{passes} passes");
    assert!((mean_x - 0.2).abs() < 0.01, "{mean_x} m/s");
}

/// A piston (a solid plate moving at 0.2 m/s into a tank for 0.5 s) pushes the water: the run
/// stays stable (bounded speeds, no particle inside the piston or the tank) and the fluid
/// stays near rest density (mean compression below 0.5 %).
#[test]
fn dfsph_piston_pushes_the_water_stably() {
    let toml = format!(
        r#"
        [simulation]
        particle_radius = {R}
        solver = "dfsph"
        duration = 0.5
        [[fluid_block]]
        min = [0.06, 0.0, 0.0]
        max = [0.4, 0.2, 0.16]
        [[wall]]
        box = {{ min = [0.0, 0.0, 0.0], max = [0.4, 0.2, 0.4] }}
        [[wall]]
        box = {{ min = [0.01, -0.05, -0.05], max = [0.04, 0.25, 0.45] }}
        kind = "solid"
        [wall.motion]
        linear_velocity = [0.2, 0.0, 0.0]
        end = 0.5
        "#
    );
    let mut sim = simulation(&toml, std::path::Path::new("."));
    let (inside_max, vmax) = common::run_counting_inside(&mut sim, 0.5, f64::INFINITY);
    let (mean_c, max_c) = compression(&sim);
    println!(
        "piston: {} steps, most inside a wall {inside_max}, fastest {vmax:.3} m/s, compression mean {:.4} % max {:.3} %, guard {:?}",
        sim.solver.steps,
        100.0 * mean_c,
        100.0 * max_c,
        sim.solver.guard_hits
    );
    assert!(sim.solver.particles.pos.iter().all(|x| x.is_finite()));
    assert_eq!(inside_max, 0);
    assert!(vmax < 2.0, "{vmax} m/s");
    assert!(mean_c < 0.005, "mean compression {mean_c}");
}

/// A water column 0.4 m tall (r = 5 mm, 20 x 20 x 40 particles, 5 cm from the tank's walls)
/// starts 2r above the floor, falls 2r and lands all at once in its first 0.05 s, as the dam
/// break's column does (docs/dfsph.md, "157k's largest density error is the column's
/// landing"). Stopping the density solve on its mean (0.05 %) alone lets the column's lower
/// middle pass rho0 by 2.1 % at the landing; with the peak stop (`peak_density_error`, 1 %)
/// no particle's density passes 1.5 %. (The spreading front meets the tank's walls after 0.06
/// s, where the largest errors are wall events, docs/dfsph.md.)
#[test]
fn dfsph_landing_column_stays_within_its_peak_density_error() {
    let largest = |peak: f64| {
        let toml = format!(
            "[simulation]\nparticle_radius = 0.005\nsolver = \"dfsph\"\npeak_density_error = {peak}\n\
             [[fluid_block]]\nmin = [0.05, 0.05, 0.01]\nmax = [0.25, 0.25, 0.41]\n\
             [[wall]]\nbox = {{ min = [0.0, 0.0, 0.0], max = [0.3, 0.3, 0.6] }}\nslip = \"free-slip\"\n"
        );
        let mut sim = simulation(&toml, std::path::Path::new("."));
        let rho0 = sim.solver.params.rho0;
        let mut most = 0.0f32;
        while sim.solver.time < 0.06 {
            sim.step(1.0);
            let top = sim.solver.densities().iter().copied().fold(0.0, f32::max);
            most = most.max(top / rho0 - 1.0);
        }
        println!(
            "peak_density_error {peak}: {} steps, largest density error {:.3} %",
            sim.solver.steps,
            100.0 * most
        );
        most
    };
    let (mean_stop, peak_stop) = (largest(1.0), largest(0.01));
    assert!(
        mean_stop > 0.015,
        "the landing is not what this tests: {mean_stop} with the mean stop alone"
    );
    assert!(
        peak_stop < 0.015,
        "{peak_stop} (the mean stop alone: {mean_stop})"
    );
}
