//! The slosh of the peer's hydrostatic tank (`bench/peer_tank_dfsph.toml`, DFSPH with the
//! cubic spline and the reconstructed walls): the fluid starts 3r from the free-slip walls,
//! falls onto them and rings the tank's first symmetric standing wave, whose period and
//! viscous decay are facts of the fluid alone (Lamb, Hydrodynamics, sec. 228 and 348):
//! omega^2 = g k tanh(k d) with k = 2 pi / L, and the amplitude decays as exp(-2 nu k^2 t)
//! (no boundary layer at free-slip walls). The rms speed, whose kinetic energy peaks twice a
//! period, peaks every half period and its peaks decay at 2 nu k^2 (docs/dfsph.md, "The
//! peer's tank over its last half second").

mod common;

use common::simulation;

/// The peer's tank with the cubic spline, to `t_end`; the rms speed every 10 ms.
fn rms_speeds(t_end: f64) -> (Vec<(f64, f64)>, f64, f64) {
    let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("bench/peer_tank_dfsph.toml");
    let text = std::fs::read_to_string(path).unwrap().replace(
        "solver = \"dfsph\"",
        "solver = \"dfsph\"\ndensity_kernel = \"cubic_spline\"",
    );
    let mut sim = simulation(&text, std::path::Path::new("."));
    let prm = &sim.solver.params;
    let nu = (prm.mu / prm.rho0) as f64;
    // the water's depth at rest density over the 1 m^2 floor
    let depth = sim.solver.particles.len() as f64 * prm.mass as f64 / prm.rho0 as f64;
    let mut samples = Vec::new();
    let mut next = 0.01;
    while sim.solver.time < t_end {
        sim.step(1.0);
        if sim.solver.time >= next - 1e-9 {
            next += 0.01;
            let p = &sim.solver.particles;
            let ms = p.vel.iter().map(|v| v.length_squared() as f64).sum::<f64>() / p.len() as f64;
            samples.push((sim.solver.time, ms.sqrt()));
        }
    }
    (samples, nu, depth)
}

/// From 0.8 s to 2.4 s the rms speed's peaks (the largest sample within 0.1 s either side)
/// come every half period of the standing wave within 5 % (0.401 s) and fall at 2 nu k^2
/// within 10 % (0.790 / s). Measured from 20 frames a second: 0.39 s and 0.754 / s.
#[test]
fn the_peer_tank_sloshes_at_the_standing_wave_period_and_decays_at_its_viscous_rate() {
    let (samples, nu, depth) = rms_speeds(2.5);
    let (g, k) = (9.81f64, 2.0 * std::f64::consts::PI);
    let half_period = std::f64::consts::PI / (g * k * (k * depth).tanh()).sqrt();
    let decay = 2.0 * nu * k * k;
    let peaks: Vec<(f64, f64)> = (10..samples.len() - 10)
        .filter(|&i| (0.8..=2.4).contains(&samples[i].0))
        .filter(|&i| (i - 10..=i + 10).all(|j| samples[j].1 <= samples[i].1))
        .map(|i| samples[i])
        .collect();
    println!("peaks (t s, rms m/s): {peaks:.4?}");
    assert!(peaks.len() >= 3, "{peaks:?}");
    let spacing = (peaks[peaks.len() - 1].0 - peaks[0].0) / (peaks.len() - 1) as f64;
    let log_peaks: Vec<(f32, f32)> = peaks
        .iter()
        .map(|&(t, v)| (t as f32, v.ln() as f32))
        .collect();
    let measured = -common::fit_line(&log_peaks).1 as f64;
    println!("half period {spacing:.4} s (standing wave {half_period:.4} s)");
    println!("decay {measured:.4} / s (2 nu k^2 = {decay:.4} / s)");
    assert!((spacing / half_period - 1.0).abs() < 0.05, "{spacing} s");
    assert!((measured / decay - 1.0).abs() < 0.1, "{measured} / s");
}
