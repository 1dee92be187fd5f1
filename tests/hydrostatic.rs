//! Fluid at rest in a box tank (SPEC sec. 10): after settling, density next to walls, edges and
//! corners is rho0 like the bulk, the bottom pressure is rho0 g H, and the fluid is at rest.

mod common;

use common::simulation;

#[test]
fn hydrostatic_tank_settles_to_rest_density_and_pressure() {
    let r = 0.01f32;
    let (w, depth, height) = (0.16f32, 0.2f32, 0.3f32);
    let toml = format!(
        r#"
        [simulation]
        particle_radius = {r}
        gravity = [0.0, 0.0, -9.81]
        [fluid]
        viscosity = 0.05
        [[fluid_block]]
        min = [0.0, 0.0, 0.0]
        max = [{w}, {w}, {depth}]
        [[wall]]
        box = {{ min = [0.0, 0.0, 0.0], max = [{w}, {w}, {height}] }}
        "#
    );
    let mut sim = simulation(&toml, std::path::Path::new("."));
    let settle = 1.5;
    while sim.solver.time < settle {
        sim.step(1.0);
    }
    let p = &sim.solver.particles;
    let rho0 = sim.solver.params.rho0;
    let h = sim.solver.params.h;
    let g = 9.81f32;
    // free surface: mean height of the top layer + r
    let zmax = p.pos.iter().map(|x| x.z).fold(f32::MIN, f32::max);
    let top: Vec<f32> = p
        .pos
        .iter()
        .map(|x| x.z)
        .filter(|&z| z > zmax - r)
        .collect();
    let surface = top.iter().sum::<f32>() / top.len() as f32 + r;
    let wall_dist = |x: glam::Vec3A| x.x.min(x.y).min(w - x.x).min(w - x.y).min(x.z);
    let (mut near, mut bulk) = (Vec::new(), Vec::new());
    for (i, x) in p.pos.iter().enumerate() {
        if x.z > surface - h {
            continue; // the free-surface band is legitimately under-dense
        }
        // compare with the EOS's own hydrostatic compression at this depth
        let e = p.rho[i] / rho0 - 1.0;
        if wall_dist(*x) < h {
            near.push(e);
        } else {
            bulk.push(e);
        }
    }
    let mean = |v: &[f32]| v.iter().sum::<f32>() / v.len() as f32;
    let (near_mean, bulk_mean) = (mean(&near), mean(&bulk));
    println!(
        "surface {surface:.4} m, near-wall n = {} mean error {:+.3} %, bulk n = {} mean error {:+.3} %",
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

    // bottom pressure: lowest layer, away from the side walls
    let zmin = p.pos.iter().map(|x| x.z).fold(f32::MAX, f32::min);
    let (mut sum_p, mut sum_ref, mut n) = (0.0, 0.0, 0);
    for (i, x) in p.pos.iter().enumerate() {
        let side = x.x.min(x.y).min(w - x.x).min(w - x.y);
        if x.z < zmin + r && side > h {
            sum_p += p.pressure[i];
            sum_ref += rho0 * g * (surface - x.z);
            n += 1;
        }
    }
    let ratio = sum_p / sum_ref;
    let bottom = rho0 * g * surface;
    println!(
        "bottom layer ({n} particles): p / (rho0 g depth) = {ratio:.4}; rho0 g H = {bottom:.0} Pa"
    );
    assert!(
        n > 4 && (ratio - 1.0).abs() < 0.05,
        "bottom pressure ratio {ratio}"
    );

    let vmax = p.vel.iter().map(|v| v.length()).fold(0.0, f32::max);
    let vref = (g * surface).sqrt();
    println!("max speed {vmax:.4} m/s = {:.3} sqrt(g H)", vmax / vref);
    assert!(vmax < 0.05 * vref, "residual max speed {vmax} m/s");
}
