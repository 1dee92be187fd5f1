//! Fluid at rest in a box tank (SPEC sec. 10): after settling, density at faces, edges and
//! corners (binned apart) is rho0 like the bulk, the bulk's pressure gradient is -rho0 g and its
//! floor value rho0 g H, the walls' force carries the fluid's weight, and the fluid is at rest;
//! each with the tank's walls on voxel faces and shifted half a voxel, and each for both
//! pressure solvers (the same scene and bounds). Checks that fail today are ignored with the
//! measured figure in their reason.

mod common;

use common::{simulation, simulation_with};
use glam::Vec3A;
use polywall::sph::params::SolverKind;
use polywall::world::Simulation;

const R: f32 = 0.01;
const W: f32 = 0.32;

/// A 0.32 m square tank filled 0.2 m deep (2,560 particles), settled for 3 s. Artificial
/// viscosity 0.1 (the default is 0.02) damps the start-up sloshing within CI's time. (A tank
/// 8 particles wide, 0.16 m, is mostly wall: 75 % of it lies within h of a side wall.)
/// The tank's walls lie on voxel faces (the voxel grid starts at the origin); `offset` shifts
/// the whole scene along the diagonal. Returns the simulation and the free-surface height above
/// the floor (mean height of the top layer + r).
fn settled_tank(solver: SolverKind, offset: f32) -> (Simulation, f32) {
    settled_tank_with(solver, "poly6", offset)
}

/// The same with the density kernel `kernel` (`[simulation] density_kernel`).
fn settled_tank_with(solver: SolverKind, kernel: &str, offset: f32) -> (Simulation, f32) {
    let (lo, top, fill) = (offset, W + offset, 0.2 + offset);
    let solver_key = solver.name();
    let toml = format!(
        r#"
        [simulation]
        particle_radius = {R}
        gravity = [0.0, 0.0, -9.81]
        solver = "{solver_key}"
        density_kernel = "{kernel}"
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
    let mut sim = simulation_with(&toml, std::path::Path::new("."), solver);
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

/// Density next to walls, edges and corners equals rho0 like the bulk (no deficiency), as one
/// mean over every particle within h of a wall (the features apart: the tests below).
fn assert_rest_density_next_to_walls(solver: SolverKind) {
    let w = settled_window(solver);
    let near = w.near_wall();
    let bulk = w.feature(Feature::Bulk);
    println!(
        "within h of a wall: {} samples, mean density error {:+.3} %; bulk: {} samples, {:+.3} %",
        near.1,
        100.0 * near.0,
        bulk.1,
        100.0 * bulk.0
    );
    assert!(near.1 > 1000 && bulk.1 > 200);
    assert!(near.0.abs() < 0.01, "near-wall density error {}", near.0);
    assert!(
        near.0 > bulk.0 - 0.005,
        "near-wall deficiency against bulk: {} vs {}",
        near.0,
        bulk.0
    );
}

both_solvers!(
    assert_rest_density_next_to_walls,
    hydrostatic_tank_has_rest_density_next_to_walls,
    hydrostatic_tank_has_rest_density_next_to_walls_dfsph,
);

/// Where a particle of the tank is, by how many of its walls (4 sides and the floor) lie
/// within the kernel support h of it: none (bulk), one (a face), two (an edge), three (a corner).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Feature {
    Bulk = 0,
    Face = 1,
    Edge = 2,
    Corner = 3,
}

fn feature(x: Vec3A, h: f32) -> Feature {
    let d = [x.x, x.y, W - x.x, W - x.y, x.z];
    match d.iter().filter(|&&d| d < h).count() {
        0 => Feature::Bulk,
        1 => Feature::Face,
        2 => Feature::Edge,
        _ => Feature::Corner,
    }
}

/// The bound on a feature's mean density error: issue 14's 0.5 % of rho0, the accuracy a
/// reconstructed wall claims at faces, edges and corners alike; the bulk of this tank is
/// compressed +0.25 %, so a bin may exceed the bulk by about as much again. Free particles
/// settle where their density matches the pressure, so faces and edges fail on excess
/// compression; a corner fails where its pinned particles cannot make up a missing wall.
const FEATURE_BOUND: f64 = 0.005;

fn assert_feature_density(solver: SolverKind, which: Feature) {
    let w = settled_window(solver);
    let (e, n) = w.feature(which);
    let bulk = w.feature(Feature::Bulk);
    println!(
        "{which:?}: mean density error {:+.3} % of rho0 over {n} samples (bulk {:+.3} %)",
        100.0 * e,
        100.0 * bulk.0
    );
    assert!(n >= 100, "only {n} samples");
    assert!(
        e.abs() < FEATURE_BOUND,
        "{which:?}: mean density error {:+.3} % of rho0",
        100.0 * e
    );
}

both_solvers!(
    |s| assert_feature_density(s, Feature::Face),
    /// Particles within h of exactly one wall (a side or the floor) have rest density on average.
    hydrostatic_tank_has_rest_density_at_faces,
    hydrostatic_tank_has_rest_density_at_faces_dfsph,
);

both_solvers!(
    |s| assert_feature_density(s, Feature::Edge),
    /// Particles within h of two walls (a vertical edge, or where a side meets the floor).
    hydrostatic_tank_has_rest_density_at_edges,
    #[ignore = "fails with DFSPH: -0.726 % of rho0 over 3.0-3.5 s (-0.694 % with the nearest-point contact weight, -0.725 % before the contact limit (M20), +0.958 % before the wall contact weight (M18)): the density solve holds the wall layer where the constraint's contact weight, which the reported density leaves out, meets the load; see docs/dfsph.md"]
    hydrostatic_tank_has_rest_density_at_edges_dfsph,
);

both_solvers!(
    |s| assert_feature_density(s, Feature::Corner),
    /// Particles within h of two sides and the floor (the four floor corners).
    #[ignore = "measured +0.510 % of rho0 (320 samples over 3.0-3.5 s; +0.481 % off the voxel grid), bulk +0.254 %: the exact wall (M15) lifted it from -1.448 %; the floor corners lie deeper than the mean particle, and the wall layer is held by the guard (the weight test)"]
    hydrostatic_tank_has_rest_density_at_corners,
    #[ignore = "fails with DFSPH: -0.735 % of rho0 over 3.0-3.5 s (-0.822 % with the nearest-point contact weight, -0.836 % before the contact limit (M20), +1.802 % before the wall contact weight (M18)): as at the edges; see docs/dfsph.md"]
    hydrostatic_tank_has_rest_density_at_corners_dfsph,
);

/// Pressed particles keep their distance: a pressure force that fades as r -> 0 (the poly6
/// gradient) let pairs collapse, and the guard once merged particles at concave corners. A
/// pair closer than r (half the lattice spacing) has lost half its spacing.
fn assert_no_collapsed_pairs(solver: SolverKind) {
    let (sim, _) = settled_tank(solver, 0.0);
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

both_solvers!(
    assert_no_collapsed_pairs,
    hydrostatic_tank_has_no_collapsed_pairs,
    hydrostatic_tank_has_no_collapsed_pairs_dfsph,
);

/// The settled bulk is a liquid, not a fluid of pairs: a particle's nearest neighbour sits near
/// the mean spacing (2r at the start; 0.94 x 2r in SPlisHSPlasH's DFSPH tank, docs/dfsph.md
/// "The paired bulk"), while a paired bulk has each particle's partner at the separation's
/// 1.25 r = 0.63 x 2r. The bound lies between the two.
fn assert_bulk_is_not_paired(solver: SolverKind) {
    assert_not_paired(settled_tank(solver, 0.0));
}

fn assert_not_paired((sim, surface): (Simulation, f32)) {
    let p = &sim.solver.particles.pos;
    let (h, spacing) = (sim.solver.params.h, 2.0 * sim.solver.params.radius);
    let bulk: Vec<usize> = (0..p.len())
        .filter(|&i| side_dist(p[i]) > h && p[i].z > h && p[i].z < surface - h)
        .collect();
    let distances = |i: usize| {
        (0..p.len())
            .filter(move |&j| j != i)
            .map(move |j| (p[i] - p[j]).length())
    };
    let nearest = |i: usize| distances(i).fold(f32::MAX, f32::min);
    let per_particle = |total: f32| total / bulk.len() as f32;
    let mean = per_particle(bulk.iter().map(|&i| nearest(i)).sum()) / spacing;
    let within_h = per_particle(
        bulk.iter()
            .map(|&i| distances(i).filter(|&d| d < h).count() as f32)
            .sum(),
    );
    println!(
        "bulk ({} particles): mean nearest-neighbour distance {mean:.3} x 2r, {within_h:.1} neighbours within h",
        bulk.len()
    );
    assert!(mean >= 0.85, "mean nearest neighbour {mean:.3} x 2r");
}

both_solvers!(
    assert_bulk_is_not_paired,
    hydrostatic_tank_bulk_is_not_paired,
    #[ignore = "fails with DFSPH: mean nearest neighbour 0.613 x 2r, every bulk particle paired at the separation's 1.25 r (poly6 pairs, the cubic spline does not: the next test); see docs/dfsph.md"]
    hydrostatic_tank_bulk_is_not_paired_dfsph,
);

/// DFSPH on the cubic spline (docs/method.md (M19)) does not pair its bulk.
#[test]
fn hydrostatic_tank_bulk_is_not_paired_dfsph_cubic_spline() {
    assert_not_paired(settled_tank_with(SolverKind::Dfsph, "cubic_spline", 0.0));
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

/// What the settled window (10 snapshots 0.05 s apart after `settled_tank`) measured. WCSPH
/// pressure is noisy from one step to the next, so the fits are averaged over the snapshots.
struct Window {
    /// The bulk pressure fitted linearly in height: dp/dz (Pa/m) and p at the floor / rho0 g H,
    /// with H the water's depth at rest density.
    slope: f64,
    floor: f64,
    /// -rho0 g (Pa/m).
    gradient: f64,
    /// The largest rms speed / sqrt(g H).
    rms: f64,
    /// The tank's vertical wall force on the fluid over the fluid's weight M g: averaged over
    /// every step of the window (the impulse the wall gave over the window's duration), and
    /// the smallest and largest single-step values.
    force: f64,
    force_range: (f64, f64),
    /// The guard's share of the support, from the fluid's momentum balance over the window:
    /// (change of vertical momentum - impulse of wall force and gravity) / (M g T), and its
    /// plane pushes per step.
    guard_share: f64,
    guard_pushes_per_step: f64,
    /// Per [`Feature`]: the sum of rho/rho0 - 1 and the samples, over the snapshots, without
    /// the free-surface band (within h of the surface, legitimately under-dense).
    features: [(f64, usize); 4],
}

impl Window {
    /// The mean density error of a feature and its sample count.
    fn feature(&self, f: Feature) -> (f64, usize) {
        let (s, n) = self.features[f as usize];
        (s / n.max(1) as f64, n)
    }

    /// Faces, edges and corners together.
    fn near_wall(&self) -> (f64, usize) {
        let (s, n) = self.features[1..]
            .iter()
            .fold((0.0, 0), |(s, n), b| (s + b.0, n + b.1));
        (s / n.max(1) as f64, n)
    }
}

/// The windows of the tank, per solver and position, each measured once and shared by the
/// tests that judge it.
static WINDOWS: [[std::sync::OnceLock<Window>; 2]; 2] =
    [const { [const { std::sync::OnceLock::new() }; 2] }; 2];

/// The window of the tank on the voxel grid.
fn settled_window(solver: SolverKind) -> &'static Window {
    WINDOWS[solver as usize][0].get_or_init(|| measure_settled_window(solver, 0.0))
}

/// The window of the tank shifted half a voxel (its walls through voxel centres).
fn off_grid_window(solver: SolverKind) -> &'static Window {
    WINDOWS[solver as usize][1].get_or_init(|| measure_settled_window(solver, 0.5 * 2.0 * R))
}

fn measure_settled_window(solver: SolverKind, offset: f32) -> Window {
    let (mut sim, surface) = settled_tank(solver, offset);
    let g = 9.81f64;
    let rho0 = sim.solver.params.rho0 as f64;
    let h = sim.solver.params.h;
    // H: the depth of the tank's water at rest density, its mass over rho0 and the floor area;
    // rho0 g H is then the column's weight per floor area, which the floor must carry
    let mass = sim.solver.particles.len() as f64 * sim.solver.params.mass as f64;
    let depth = mass / (rho0 * (W as f64).powi(2));
    let weight = mass * g;
    let mut w = Window {
        slope: 0.0,
        floor: 0.0,
        gradient: -rho0 * g,
        rms: 0.0,
        force: 0.0,
        force_range: (f64::MAX, f64::MIN),
        guard_share: 0.0,
        guard_pushes_per_step: 0.0,
        features: [(0.0, 0); 4],
    };
    let momentum = |sim: &Simulation| {
        let m = sim.solver.params.mass as f64;
        sim.solver
            .particles
            .vel
            .iter()
            .map(|v| m * v.z as f64)
            .sum::<f64>()
    };
    let (mut impulse, t0, p0) = (0.0f64, sim.solver.time, momentum(&sim));
    let (steps0, pushes0) = (sim.solver.steps, sim.solver.guard_hits.plane);
    let samples = 10;
    for k in 1..=samples {
        let t = sim.solver.time + 0.05;
        while sim.solver.time < t {
            let dt = sim.step(1.0) as f64;
            let fz = sim.solver.wall_forces()[0].z as f64 / weight;
            impulse += fz * dt;
            w.force_range = (w.force_range.0.min(fz), w.force_range.1.max(fz));
        }
        let (s, f) = bulk_pressure_fit(&sim, surface, offset);
        w.slope += s / samples as f64;
        w.floor += f / samples as f64;
        let p = &sim.solver.particles;
        let ms = p.vel.iter().map(|v| v.length_squared() as f64).sum::<f64>() / p.len() as f64;
        w.rms = w.rms.max(ms.sqrt());
        for (i, x) in p.pos.iter().enumerate() {
            let x = *x - Vec3A::splat(offset);
            if x.z < surface - h {
                let bin = &mut w.features[feature(x, h) as usize];
                bin.0 += (p.rho[i] as f64) / rho0 - 1.0;
                bin.1 += 1;
            }
        }
        println!(
            "{} offset {offset} m, snapshot {k}: dp/dz {s:.0} Pa/m, p(0) {f:.0} Pa, rms speed {:.4} m/s",
            solver.name(),
            ms.sqrt()
        );
    }
    let span = sim.solver.time - t0;
    w.force = impulse / span;
    w.guard_share = (momentum(&sim) - p0) / (weight * span) + 1.0 - w.force;
    w.guard_pushes_per_step =
        (sim.solver.guard_hits.plane - pushes0) as f64 / (sim.solver.steps - steps0) as f64;
    w.floor /= rho0 * g * depth;
    w.rms /= (g * depth).sqrt();
    let fe = |f| {
        let (e, n) = w.feature(f);
        format!("{f:?} {:+.3} % (n {n})", 100.0 * e)
    };
    println!(
        "{}, offset {offset} m: mean bulk fit dp/dz = {:.0} Pa/m = {:.4} of -rho0 g ({:.0}); p(0) = {:.4} rho0 g H (H = {depth:.4} m, the water's depth at rho0; settled surface {surface:.4} m, {:+.1} % off H); largest rms speed {:.4} sqrt(g H); wall force {:.4} M g (time mean; single steps {:.4}-{:.4}), guard {:.4} M g ({:.1} plane pushes per step); density {}, {}, {}, {}",
        solver.name(),
        w.slope,
        w.slope / w.gradient,
        w.gradient,
        w.floor,
        100.0 * (surface as f64 / depth - 1.0),
        w.rms,
        w.force,
        w.force_range.0,
        w.force_range.1,
        w.guard_share,
        w.guard_pushes_per_step,
        fe(Feature::Bulk),
        fe(Feature::Face),
        fe(Feature::Edge),
        fe(Feature::Corner),
    );
    w
}

/// The column carries rho0 g H at the bottom: the bulk pressure, fitted linearly in height and
/// extrapolated to the floor, within 5 %. H is the depth of the water at rest density (its
/// weight per floor area is rho0 g H, whatever its packing), not the surface the settled
/// particles show: WCSPH's clamped free surface crowds its top layer, which sits 2.7 % lower.
fn assert_bottom_pressure(w: &Window) {
    let floor = w.floor;
    assert!(
        (floor - 1.0).abs() < 0.05,
        "bottom pressure {floor} rho0 g H"
    );
}

both_solvers!(
    |s| assert_bottom_pressure(settled_window(s)),
    #[ignore = "measured 1.061 rho0 g H over 3.0-3.5 s (1.041 with the blended wall, which passed): the bulk fit extrapolates an 8.3 % too steep gradient (the ignored gradient test) through a wall layer the guard holds up (the ignored weight test: the walls carry 0.53 M g)"]
    hydrostatic_tank_has_hydrostatic_bottom_pressure,
    #[ignore = "fails with DFSPH: 0.939 rho0 g H over 3.0-3.5 s (0.977 with the nearest-point contact weight; 0.960 off the voxel grid, which passes): poly6's paired bulk settles 5.5 % below H and its fit reads near the surface's depth, 0.941-0.946 in 0.5 s windows over 1-2.5 s with converged solves (max_density_error 5e-5); at the default 0.05 % the solve's breathing scatters it (0.930-0.977 on main with the tank shifted 0-10 mm or frames at 20 a second); see docs/dfsph.md"]
    hydrostatic_tank_has_hydrostatic_bottom_pressure_dfsph,
);

both_solvers!(
    |s| assert_bottom_pressure(off_grid_window(s)),
    /// The same with the tank's walls through voxel centres.
    #[ignore = "measured 1.061 rho0 g H over 3.0-3.5 s (1.049 with the blended wall, which passed): as on the voxel grid"]
    hydrostatic_tank_off_the_voxel_grid_has_hydrostatic_bottom_pressure,
    hydrostatic_tank_off_the_voxel_grid_has_hydrostatic_bottom_pressure_dfsph,
);

/// The bulk's pressure gradient is -rho0 g within 5 %: the bottom-pressure check alone lets a
/// wrong gradient pass when the surface is off the other way.
fn assert_gradient(w: &Window) {
    let ratio = w.slope / w.gradient;
    assert!(
        (ratio - 1.0).abs() < 0.05,
        "dp/dz {:.0} Pa/m = {ratio:.4} of -rho0 g",
        w.slope
    );
}

both_solvers!(
    |s| assert_gradient(settled_window(s)),
    #[ignore = "measured dp/dz = 1.083 of -rho0 g (-10,625 Pa/m against -9,810) over 3.0-3.5 s: the settled WCSPH column is 8.3 % too steep in its bulk (1.065 with the blended wall)"]
    hydrostatic_tank_has_pressure_gradient_rho0_g,
    hydrostatic_tank_has_pressure_gradient_rho0_g_dfsph,
);

both_solvers!(
    |s| assert_gradient(off_grid_window(s)),
    /// The same with the tank's walls through voxel centres.
    #[ignore = "measured dp/dz = 1.088 of -rho0 g (-10,676 Pa/m against -9,810) over 3.0-3.5 s: the settled WCSPH column is 8.8 % too steep in its bulk (1.091 with the blended wall)"]
    hydrostatic_tank_off_the_voxel_grid_has_pressure_gradient_rho0_g,
    hydrostatic_tank_off_the_voxel_grid_has_pressure_gradient_rho0_g_dfsph,
);

/// The floor carries the fluid's weight: the tank's vertical wall force on the fluid, averaged
/// over the window, is M g within 1 %. Pair forces cancel in pairs, so at rest this is what
/// must hold the water up; a wall too weak lets the guard carry the water instead (its pushes
/// are not wall force), and a fluid still settling shows as a mean acceleration.
fn assert_floor_carries_weight(w: &Window) {
    assert!(
        (w.force - 1.0).abs() < 0.01,
        "the tank's vertical wall force is {:.4} of the fluid's weight",
        w.force
    );
}

both_solvers!(
    |s| assert_floor_carries_weight(settled_window(s)),
    #[ignore = "measured 0.532 M g over 3.0-3.5 s, the guard 0.468 M g (752 plane pushes per step; 0.451 with the blended wall): the energy-consistent wall term does not balance a uniform pressure, so the guard holds the wall layer at the gap (docs/validation.md)"]
    hydrostatic_tank_floor_carries_the_weight,
    hydrostatic_tank_floor_carries_the_weight_dfsph,
);

both_solvers!(
    |s| assert_floor_carries_weight(off_grid_window(s)),
    /// The same with the tank's walls through voxel centres.
    #[ignore = "measured 0.533 M g over 3.0-3.5 s, the guard 0.467 M g (750 plane pushes per step; 0.522 with the blended wall): as on the voxel grid, the guard holds the wall layer at the gap"]
    hydrostatic_tank_off_the_voxel_grid_floor_carries_the_weight,
    hydrostatic_tank_off_the_voxel_grid_floor_carries_the_weight_dfsph,
);

/// The settled column is at rest: rms speed below 1 % of sqrt(g H) in every snapshot.
fn assert_at_rest(w: &Window) {
    let rms = w.rms;
    assert!(rms < 0.01, "residual rms speed {rms} sqrt(g H)");
}

both_solvers!(
    |s| assert_at_rest(settled_window(s)),
    hydrostatic_tank_comes_to_rest,
    #[ignore = "fails with DFSPH: largest rms speed 0.0211 sqrt(g H) over 3.0-3.5 s (bound 0.01; 0.0277 with the nearest-point contact weight, whose gradient kinks at the edges; 0.0267 before the contact limit (M20), 0.0213 before the wall contact weight (M18)): poly6's paired bulk rattles (the cubic spline's tank rests, tests/dfsph.rs); see docs/validation.md"]
    hydrostatic_tank_comes_to_rest_dfsph,
);

both_solvers!(
    |s| assert_at_rest(off_grid_window(s)),
    /// The same tank shifted by half a voxel, so that its walls pass through voxel centres: no
    /// alignment of mesh and voxel grid is special for a user's scene.
    hydrostatic_tank_off_the_voxel_grid_comes_to_rest,
    #[ignore = "fails with DFSPH: largest rms speed 0.0215 sqrt(g H) over 3.0-3.5 s (bound 0.01; 0.0283 with the nearest-point contact weight, 0.0276 before the contact limit (M20), 0.0216 before the wall contact weight (M18)); see docs/validation.md"]
    hydrostatic_tank_off_the_voxel_grid_comes_to_rest_dfsph,
);

/// The shipped tank (examples/hydrostatic) at its own settings, the default artificial
/// viscosity included, comes to rest as the tests' more viscous tank does: after 3 s, rms speed
/// below 1 % of sqrt(g H) in 10 snapshots 0.05 s apart.
fn shipped_tank_comes_to_rest(solver: SolverKind) {
    let dir = common::examples_dir().join("hydrostatic");
    let text = std::fs::read_to_string(dir.join("scene.toml")).unwrap();
    let mut sim = simulation_with(&text, &dir, solver);
    let prm = &sim.solver.params;
    let area = 0.2f64 * 0.2; // the shipped box's floor
    let depth = sim.solver.particles.len() as f64 * prm.mass as f64 / (prm.rho0 as f64 * area);
    let vref = (9.81 * depth).sqrt();
    while sim.solver.time < 3.0 {
        sim.step(1.0);
    }
    let mut rms = 0.0f64;
    for _ in 0..10 {
        let t = sim.solver.time + 0.05;
        while sim.solver.time < t {
            sim.step(1.0);
        }
        let v = &sim.solver.particles.vel;
        let ms = v.iter().map(|v| v.length_squared() as f64).sum::<f64>() / v.len() as f64;
        rms = rms.max(ms.sqrt() / vref);
    }
    println!(
        "shipped tank, {} (artificial viscosity {}): largest rms speed {rms:.4} sqrt(g H) (H = {depth:.4} m)",
        solver.name(),
        sim.solver.params.artificial_viscosity
    );
    assert!(rms < 0.01, "residual rms speed {rms} sqrt(g H)");
}

both_solvers!(
    shipped_tank_comes_to_rest,
    #[ignore = "measured 0.0955 sqrt(g H) largest rms speed over 3.0-3.5 s (0.1045 with the blended wall): at the default artificial viscosity 0.02 the shipped tank still sloshes, 10x the bound"]
    shipped_hydrostatic_tank_comes_to_rest_at_default_settings,
    #[ignore = "fails with DFSPH: largest rms speed 0.1082 sqrt(g H) over 3.0-3.5 s (bound 0.01; 0.1115 at an earlier revision, the same with the nearest-point contact weight, 0.1149 before the contact limit (M20), 0.0931 before the wall contact weight (M18), 0.0492 before the close pairs were separated); see docs/validation.md"]
    shipped_hydrostatic_tank_comes_to_rest_at_default_settings_dfsph,
);

/// Interior particles of a fluid block start exactly at rest density (the mass is calibrated
/// to the lattice), so a block at rest has no start-up pressure in its bulk; each solver
/// computes the densities in its own pass.
fn interior_lattice_starts_at_rest_density(solver: SolverKind) {
    let mut sim = simulation_with(
        "[simulation]\nparticle_radius = 0.01\ngravity = [0.0, 0.0, 0.0]\n[[fluid_block]]\nmin = [0.0, 0.0, 0.0]\nmax = [0.2, 0.2, 0.2]\n",
        std::path::Path::new("."),
        solver,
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

both_solvers!(
    interior_lattice_starts_at_rest_density,
    interior_lattice_particles_start_at_rest_density,
    interior_lattice_particles_start_at_rest_density_dfsph,
);

/// A closed box completely filled with fluid, without gravity: nothing drives it, so its
/// kinetic energy can never exceed the elastic energy the start-up lattice stores (the Tait
/// internal energy m int p / rho^2 d rho of each particle after the first step). SPEC's
/// pressure terms break this; the energy-consistent terms keep it. The guard's gap is r/2
/// here: the default gap r holds the wall layer so firmly that it hides the pump. WCSPH only:
/// its budget is the Tait energy and it compares WCSPH's two pressure terms; DFSPH's own
/// closed box is in tests/dfsph.rs.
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
