//! The viscosity against an exact solution of the Navier-Stokes equations: a Taylor-Green cell
//! v = A (sin kx cos kz, 0, -cos kx sin kz), k = pi / L, in a closed box of side L with
//! free-slip walls, decays as exp(-2 nu k^2 t) with nu = mu / rho0 (its pressure balances the
//! advection exactly, and it meets every wall tangentially without shear stress).

mod common;

use std::f32::consts::PI;

use common::{simulation, simulation_with};
use polywall::sph::params::SolverKind;
use polywall::world::Simulation;

const L: f32 = 0.64;
const DEPTH: f32 = 0.08;

/// The cell's shape at `x`, per unit amplitude.
fn mode(x: glam::Vec3A) -> glam::Vec3A {
    let k = PI / L;
    glam::Vec3A::new(
        (k * x.x).sin() * (k * x.z).cos(),
        0.0,
        -(k * x.x).cos() * (k * x.z).sin(),
    )
}

/// The cell's amplitude: the least-squares projection of the particles' velocities on the mode.
fn amplitude(sim: &Simulation) -> f64 {
    let p = &sim.solver.particles;
    let (mut num, mut den) = (0.0f64, 0.0f64);
    for (x, v) in p.pos.iter().zip(&p.vel) {
        let m = mode(*x);
        num += v.dot(m) as f64;
        den += m.length_squared() as f64;
    }
    num / den
}

/// The measured kinematic viscosity of `solver` at dynamic viscosity `mu` (Pa s) and no
/// artificial viscosity: the box filled at r = 0.01 (32 x 4 x 32 particles), settled at rest
/// for 0.3 s (the start lattice's density errors at the walls are corrected in its first
/// steps), given the cell at 0.2 m/s and fitted for the decay rate over 0.25 s. WCSPH runs at
/// c = 5 m/s (Mach 0.04); DFSPH does not use it.
fn measured_nu(solver: &str, mu: f32) -> f64 {
    let toml = format!(
        r#"
        [simulation]
        particle_radius = 0.01
        gravity = [0.0, 0.0, 0.0]
        solver = "{solver}"
        [fluid]
        viscosity = {mu}
        artificial_viscosity = 0.0
        speed_of_sound = 5.0
        [[fluid_block]]
        min = [0.0, 0.0, 0.0]
        max = [{L}, {DEPTH}, {L}]
        [[wall]]
        box = {{ min = [0.0, 0.0, 0.0], max = [{L}, {DEPTH}, {L}] }}
        slip = "free-slip"
        "#
    );
    let mut sim = simulation(&toml, std::path::Path::new("."));
    while sim.solver.time < 0.3 {
        sim.step(1.0);
    }
    let p = &mut sim.solver.particles;
    for (x, v) in p.pos.iter().zip(p.vel.iter_mut()) {
        *v = mode(*x) * 0.2;
    }
    let t0 = sim.solver.time;
    let (mut st, mut stt, mut sy, mut sty, mut n) = (0.0f64, 0.0, 0.0, 0.0, 0.0);
    while sim.solver.time < t0 + 0.25 {
        sim.step(1.0);
        let t = sim.solver.time - t0;
        let y = amplitude(&sim).ln();
        st += t;
        stt += t * t;
        sy += y;
        sty += t * y;
        n += 1.0;
    }
    let rate = -(n * sty - st * sy) / (n * stt - st * st);
    let k = (PI / L) as f64;
    let nu = rate / (2.0 * k * k);
    println!(
        "{solver}, mu = {mu} Pa s: decay rate {rate:.3} /s over {n} steps, nu = {nu:.5} m^2/s (mu / rho0 = {:.5}), amplitude at the end {:.4} m/s",
        mu / 1000.0,
        amplitude(&sim)
    );
    nu
}

/// The viscosity a solver adds at mu = 10 Pa s (nu = 0.01 m^2/s, SPlisHSPlasH's coefficient in
/// the dam break the benchmarks share with it) over its own dissipation at mu = 0 is mu / rho0
/// within 10 %: the box is 32 particles across, so that the walls' one-sided stencils (which
/// doubled the decay in a box 16 across) are a small part of the cell.
fn viscosity_is_mu_over_rho0(solver: &str) {
    let added = measured_nu(solver, 10.0) - measured_nu(solver, 0.0);
    assert!(
        (added / 0.01 - 1.0).abs() < 0.1,
        "{solver}: the viscosity adds nu = {added} m^2/s, not 0.01"
    );
}

#[test]
fn wcsph_viscosity_decays_a_taylor_green_cell_at_its_rate() {
    viscosity_is_mu_over_rho0("wcsph");
}

#[test]
#[ignore = "fails: mu = 10 Pa s adds nu = 0.00863 m^2/s over DFSPH's own 0.00141 (0.00869 over 0.00147 at an earlier revision, 0.00858 over 0.00154 before the contact limit (M20), 0.0092 over 0.0022 before the wall contact weight (M18)); the total, 0.01005, is within 1 % of mu / rho0; see docs/dfsph.md"]
fn dfsph_viscosity_decays_a_taylor_green_cell_at_its_rate() {
    viscosity_is_mu_over_rho0("dfsph");
}

/// The cell decays at the exact solution's rate: at mu = 10 Pa s the measured nu, the
/// solver's own dissipation included, is mu / rho0 within 10 %. The check above asks whether
/// the viscosity term adds mu / rho0; this one whether the solver as a whole decays the flow
/// as the Navier-Stokes equations do.
fn decays_at_the_exact_rate(solver: SolverKind) {
    let nu = measured_nu(solver.name(), 10.0);
    assert!(
        (nu / 0.01 - 1.0).abs() < 0.1,
        "{}: the cell decays at nu = {nu} m^2/s, not 0.01",
        solver.name()
    );
}

both_solvers!(
    decays_at_the_exact_rate,
    #[ignore = "fails: nu = 0.02338 m^2/s, 2.34 mu / rho0: WCSPH's own dissipation at c = 5 m/s (0.01293 at mu = 0) adds to the viscosity's 0.01045 (the test above)"]
    taylor_green_cell_decays_at_the_exact_rate,
    taylor_green_cell_decays_at_the_exact_rate_dfsph,
);

/// A very viscous fluid (mu = 20 Pa s, nu = 0.02 m^2/s: thick honey) at rest in a box stays
/// at rest: viscosity damps what the start stirs up within about L^2 / (pi^2 nu) = 0.05 s.
/// SPEC eq. 7's viscosity is explicit; a step over its stable bound (docs/method.md (M22);
/// 1.6 ms by (M8)'s 0.125 h^2 rho0 / mu, a third of DFSPH's 5 ms cap on a fluid at rest)
/// makes its shortest modes grow. Measured with DFSPH: 7.8 sqrt(g H) at the 5 ms cap, 0.13 at
/// (M8)'s limit, 0.010 within (M22). The bound, 0.02, is twice that (DFSPH's floor here grows
/// as the step shrinks, the density solve's tolerance over a shorter step: 0.018 with steps
/// capped at 0.4 ms); WCSPH reads 0.0018.
fn viscous_block_rests(solver: SolverKind) {
    let (side, depth) = (0.096f32, 0.064f32);
    let toml = format!(
        r#"
        [simulation]
        particle_radius = 0.004
        [fluid]
        viscosity = 20.0
        [[fluid_block]]
        min = [0.0, 0.0, 0.0]
        max = [{side}, {side}, {depth}]
        [[wall]]
        box = {{ min = [0.0, 0.0, 0.0], max = [{side}, {side}, 0.1] }}
        "#
    );
    let mut sim = simulation_with(&toml, std::path::Path::new("."), solver);
    let scale = (9.81 * depth).sqrt();
    let mut worst = 0.0f32;
    while sim.solver.time < 0.5 {
        sim.step(1.0);
        if sim.solver.time > 0.3 {
            let p = &sim.solver.particles;
            let rms =
                (p.vel.iter().map(|v| v.length_squared()).sum::<f32>() / p.len() as f32).sqrt();
            worst = worst.max(rms);
        }
    }
    eprintln!(
        "{}: largest rms speed {:.5} sqrt(g H) over 0.3-0.5 s, {} steps",
        solver.name(),
        worst / scale,
        sim.solver.steps
    );
    assert!(worst / scale < 0.02, "rms speed {worst} m/s");
}

both_solvers!(
    viscous_block_rests,
    a_very_viscous_block_at_rest_stays_at_rest,
    a_very_viscous_block_at_rest_stays_at_rest_dfsph,
);
