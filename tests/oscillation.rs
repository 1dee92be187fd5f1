//! An oscillating piston (`oscillation = { ... }`) moves as the sine it is given, judged from
//! walls.json's transforms, and no particle enters it in any step (the guard judges the motion
//! relative to the moving wall), judged by the box's own coordinates; the guard must have acted.

mod common;

use glam::{DQuat, DVec3};

#[test]
fn an_oscillating_piston_follows_its_sine_and_stays_dry() {
    let (amplitude, frequency) = (0.04, 2.0);
    let toml = format!(
        r#"
        [simulation]
        particle_radius = 0.01
        [[fluid_block]]
        min = [0.0, 0.0, 0.0]
        max = [0.3, 0.2, 0.12]
        [[wall]]
        box = {{ min = [0.0, 0.0, 0.0], max = [0.6, 0.2, 0.3] }}
        [[wall]]
        box = {{ min = [0.36, 0.02, 0.02], max = [0.4, 0.18, 0.25] }}
        kind = "solid"
        [wall.motion]
        oscillation = {{ axis = [-1.0, 0.0, 0.0], amplitude = {amplitude}, frequency = {frequency} }}
        "#
    );
    let mut sim = common::simulation(&toml, &std::env::temp_dir());
    let (lo, hi) = (DVec3::new(0.36, 0.02, 0.02), DVec3::new(0.4, 0.18, 0.25));
    let mut deepest = 0.0f64;
    common::run_until(&mut sim, 0.3, |sim, _| {
        let t = sim.solver.time;
        let shift = -amplitude * (2.0 * std::f64::consts::PI * frequency * t).sin();
        // the pose the solver uses is the sine (pivot at the origin, no rotation)
        let s = sim.solver.walls[1].motion.state(t);
        assert!((s.translation() - DVec3::new(shift, 0.0, 0.0)).length() < 1e-12);
        assert_eq!(s.rotation, DQuat::IDENTITY);
        let offset = DVec3::new(shift, 0.0, 0.0);
        for p in &sim.solver.particles.pos {
            let q = p.as_dvec3();
            let depth = (q - (lo + offset)).min((hi + offset) - q).min_element();
            deepest = deepest.max(depth);
        }
    });
    assert!(
        deepest <= 1e-6,
        "a particle reached {deepest} m inside the piston"
    );
    // the piston pressed into the water: the guard had particles to correct
    common::assert_guard_acted(&sim);
}
