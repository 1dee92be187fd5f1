//! The frames a run writes do not disturb it (docs/method.md (M21)): `polywall run` cuts the
//! step before each frame to land on it, and DFSPH's tank at rest, seen at its frames, is at
//! rest (the fluid's centre of mass does not move: its mean velocity is zero) and hydrostatic
//! (the bulk's pressure gradient is -rho0 g).

use std::path::{Path, PathBuf};
use std::process::Command;

use polywall::output::frames::read_frame;

mod common;

const W: f32 = 0.32;
const H: f32 = 0.04;

fn temp(name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("polywall-frames-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

/// The frames of `out` written at `t_from` s or later.
fn frames_from(out: &Path, t_from: f64) -> Vec<polywall::output::frames::Frame> {
    let mut paths: Vec<PathBuf> = std::fs::read_dir(out.join("frames"))
        .unwrap()
        .map(|e| e.unwrap().path())
        .filter(|p| p.extension().is_some_and(|e| e == "ply"))
        .collect();
    paths.sort();
    paths
        .iter()
        .map(|p| read_frame(p).unwrap())
        .filter(|f| f.time >= t_from - 1e-6)
        .collect()
}

/// The least-squares slope of p over height in the bulk (more than h from the walls and the
/// free surface).
fn bulk_pressure_gradient(frame: &polywall::output::frames::Frame) -> f64 {
    let zmax = frame
        .particles
        .iter()
        .map(|p| p.pos[2])
        .fold(f32::MIN, f32::max);
    let bulk: Vec<(f32, f32)> = frame
        .particles
        .iter()
        .filter(|p| {
            let [x, y, z] = p.pos;
            x.min(y).min(W - x).min(W - y) > H && z > H && z < zmax - H
        })
        .map(|p| (p.pos[2], p.p))
        .collect();
    common::fit_line(&bulk).1 as f64
}

/// The 0.32 m tank of tests/dfsph.rs (DFSPH, 2,560 particles) run by `polywall run` at
/// `frame_rate` frames a second, over 2-2.5 s: the fluid's mean vertical velocity, which is its
/// centre of mass's, averages below 2 mm/s over the frames and stays below 1 cm/s in each, and
/// the bulk's pressure gradient, averaged over the frames, is within 10 % of -rho0 g. The
/// density solve runs to 0.005 % (`max_density_error`): at the default 0.05 % the column
/// breathes within that tolerance, its centre of mass at up to 1 cm/s every 6-7 steps,
/// whatever the frames (docs/dfsph.md, "The column breathes within the solve's tolerance");
/// the landings these tests reject read the same at either tolerance.
fn tank_frames_are_at_rest_and_hydrostatic(frame_rate: f64) {
    let dir = temp(&format!("dfsph-tank-{frame_rate}"));
    let scene = dir.join("scene.toml");
    let text = common::dfsph_tank_scene(
        &format!("duration = 2.5\nframe_rate = {frame_rate}\nmax_density_error = 0.00005"),
        "",
    );
    std::fs::write(&scene, text).unwrap();
    let out = dir.join("out");
    let status = Command::new(env!("CARGO_BIN_EXE_polywall"))
        .args([
            "run",
            scene.to_str().unwrap(),
            "--out",
            out.to_str().unwrap(),
        ])
        .arg("--quiet")
        .status()
        .unwrap();
    assert!(status.success());
    let frames = frames_from(&out, 2.0);
    assert!(frames.len() as f64 >= frame_rate / 2.0);
    let (mut gradient, mut mean_vz) = (0.0, 0.0);
    for f in &frames {
        let n = f.particles.len() as f64;
        let vz = f.particles.iter().map(|p| p.vel[2] as f64).sum::<f64>() / n;
        let g = bulk_pressure_gradient(f);
        println!("t {:.3}: mean vz {vz:+.4} m/s, dp/dz {g:.0} Pa/m", f.time);
        assert!(vz.abs() < 0.01, "mean vz {vz} m/s at {} s", f.time);
        gradient += g / frames.len() as f64;
        mean_vz += vz / frames.len() as f64;
    }
    let rho0_g = 1000.0 * 9.81;
    println!(
        "over the frames: mean vz {mean_vz:+.5} m/s, dp/dz {gradient:.0} Pa/m = {:.3} of -rho0 g",
        -gradient / rho0_g
    );
    assert!(mean_vz.abs() < 0.002, "mean vz {mean_vz} m/s");
    assert!(
        (-gradient / rho0_g - 1.0).abs() < 0.1,
        "dp/dz {gradient} Pa/m"
    );
    let _ = std::fs::remove_dir_all(&dir);
}

/// 20 frames a second, ten steps of the 5 ms cap each: before (M21) every frame came after a
/// step of about 1e-9 s (the rounding of the ten steps) that gave the fluid a full step's
/// pressure impulse, and the frames read +0.031 m/s and 0.73 of -rho0 g (+0.030 and 0.70
/// with the solve to 0.005 %).
#[test]
fn dfsph_frames_landed_by_whole_steps_show_the_tank_at_rest() {
    tank_frames_are_at_rest_and_hydrostatic(20.0);
}

/// 30 frames a second: 6.7 rules to each frame, seven equal steps. Session 14's landing cut the
/// last step to two thirds instead.
#[test]
fn dfsph_frames_between_whole_steps_show_the_tank_at_rest() {
    tank_frames_are_at_rest_and_hydrostatic(30.0);
}

/// 19.9 frames a second: ten steps of the 5 ms cap would leave 0.25 ms, a twentieth of a step,
/// to the frame; eleven equal steps instead.
#[test]
fn dfsph_frames_a_sliver_past_whole_steps_show_the_tank_at_rest() {
    tank_frames_are_at_rest_and_hydrostatic(19.9);
}

/// 15, 24 and 19.8 frames a second: with session 14's landing (the last step cut, its density
/// solved at rule^2 / dt) the frames read a mean vertical velocity of +0.0034 and +0.0028 m/s
/// and a bulk gradient of 0.882 of -rho0 g (+0.0027, +0.0028 and 0.830 with the solve to
/// 0.005 %).
#[test]
fn dfsph_frames_at_other_rates_show_the_tank_at_rest() {
    for rate in [15.0, 24.0, 19.8] {
        tank_frames_are_at_rest_and_hydrostatic(rate);
    }
}
