//! Runs a simulation to its end: steps to each frame time, writes frames and `summary.json`
//! (SPEC sec. 11), and shows progress.

use std::io::IsTerminal;
use std::path::{Path, PathBuf};
use std::time::Instant;

use anyhow::{Context, Result};
use indicatif::{ProgressBar, ProgressStyle};
use rayon::prelude::*;
use serde::Serialize;

use crate::io::write_frame;
use crate::setup::Simulation;
use crate::solver::PhaseTimes;
use crate::wall_export::WallsJson;

pub struct RunOptions {
    pub out_dir: PathBuf,
    pub duration: f64,
    pub frame_rate: f64,
    /// Show progress on stderr (a bar on a terminal, plain lines otherwise).
    pub progress: bool,
}

#[derive(Clone, Debug, Serialize)]
pub struct PhaseSeconds {
    pub neighbour_search: f64,
    pub wall_query: f64,
    pub density: f64,
    pub forces: f64,
    pub integration: f64,
}

impl From<PhaseTimes> for PhaseSeconds {
    fn from(t: PhaseTimes) -> Self {
        Self {
            neighbour_search: t.neighbour_search,
            wall_query: t.wall_query,
            density: t.density,
            forces: t.forces,
            integration: t.integration,
        }
    }
}

#[derive(Clone, Debug, Serialize)]
pub struct WallSummary {
    pub label: String,
    pub kind: String,
    pub voxels: usize,
}

/// `summary.json`. Density errors are compression errors, (rho / rho0 - 1) where positive, over
/// the particles of every written frame: free-surface particles legitimately have rho < rho0
/// in weakly compressible SPH, so only compression measures the pressure solver's error.
#[derive(Clone, Debug, Serialize)]
pub struct Summary {
    pub particles: usize,
    pub steps: u64,
    pub simulated_time: f64,
    pub wall_seconds: f64,
    pub particle_steps_per_second: f64,
    pub max_density_error: f64,
    pub mean_density_error: f64,
    /// Largest number of particles found inside a solid or container wall in any frame, by the
    /// winding number of the original mesh (along a ray, `wall::inside`).
    pub particles_inside_walls: usize,
    pub frames: usize,
    pub particles_dropped_at_start: usize,
    pub particles_removed_outside_domain: usize,
    /// Pushes back to `wall_gap` (from the local plane or from the mesh itself).
    pub guard_plane_corrections: u64,
    /// Motions stopped by the exact segment test against the mesh.
    pub guard_crossing_corrections: u64,
    pub speed_of_sound: f64,
    pub seconds_per_phase: PhaseSeconds,
    pub walls: Vec<WallSummary>,
}

/// Statistics gathered at each frame.
#[derive(Default)]
struct FrameStats {
    frames: usize,
    sum_mean_error: f64,
    max_error: f64,
    max_inside: usize,
}

impl FrameStats {
    fn record(&mut self, sim: &Simulation) {
        let rho0 = sim.solver.params.rho0 as f64;
        let rho = sim.solver.densities();
        if !rho.is_empty() {
            let (sum, max) = rho
                .par_iter()
                .map(|&r| (r as f64 / rho0 - 1.0).max(0.0))
                .fold(|| (0.0, 0.0f64), |a, e| (a.0 + e, a.1.max(e)))
                .reduce(|| (0.0, 0.0), |a, b| (a.0 + b.0, a.1.max(b.1)));
            self.sum_mean_error += sum / rho.len() as f64;
            self.max_error = self.max_error.max(max);
        }
        self.max_inside = self.max_inside.max(count_inside_walls(sim));
        self.frames += 1;
    }
}

/// Particles inside any solid or container wall, by the independent inside test of the
/// original mesh (`wall::inside`).
pub fn count_inside_walls(sim: &Simulation) -> usize {
    let inside: Vec<_> = sim
        .walls
        .iter()
        .map(|w| w.contains_at(sim.solver.time))
        .collect();
    sim.solver
        .particles
        .pos
        .par_iter()
        .filter(|&&p| inside.iter().any(|contains| contains(p)))
        .count()
}

fn frame_path(dir: &Path, frame: usize) -> PathBuf {
    dir.join(format!("frame_{frame:05}.ply"))
}

pub fn run(sim: &mut Simulation, opts: &RunOptions) -> Result<Summary> {
    let frames_dir = opts.out_dir.join("frames");
    std::fs::create_dir_all(&frames_dir)
        .with_context(|| format!("cannot create {}", frames_dir.display()))?;
    let start = Instant::now();
    let mut stats = FrameStats::default();
    let mut particle_steps = 0u64;
    let mut frame = 0;
    let mut walls_json = WallsJson::export_meshes(&opts.out_dir, &sim.walls)?;
    write_frame(&frame_path(&frames_dir, frame), &sim.solver.particles, 0.0)?;
    walls_json.record(frame, 0.0, &sim.walls);
    stats.record(sim);

    let progress = Progress::new(opts.progress, opts.duration);
    let frame_dt = 1.0 / opts.frame_rate;
    let n_frames = (opts.duration * opts.frame_rate - 1e-9).ceil().max(0.0) as usize;
    for next in 1..=n_frames {
        let t_frame = (next as f64 * frame_dt).min(opts.duration);
        while sim.solver.time < t_frame - 1e-9 {
            let n = sim.solver.particles.len() as u64;
            let max_dt = (t_frame - sim.solver.time) as f32;
            sim.step(max_dt.max(1e-9));
            particle_steps += n;
            if let Err(e) = check_finite(sim) {
                // the frames written so far stay placeable
                walls_json.write(&opts.out_dir)?;
                return Err(e);
            }
        }
        frame = next;
        write_frame(
            &frame_path(&frames_dir, frame),
            &sim.solver.particles,
            sim.solver.time,
        )?;
        walls_json.record(frame, sim.solver.time, &sim.walls);
        stats.record(sim);
        progress.update(
            sim.solver.time,
            sim.solver.steps,
            start.elapsed().as_secs_f64(),
        );
    }
    progress.finish();
    walls_json.write(&opts.out_dir)?;

    let wall_seconds = start.elapsed().as_secs_f64();
    let solver = &sim.solver;
    let summary = Summary {
        particles: solver.particles.len(),
        steps: solver.steps,
        simulated_time: solver.time,
        wall_seconds,
        particle_steps_per_second: particle_steps as f64 / wall_seconds.max(1e-9),
        max_density_error: stats.max_error,
        mean_density_error: stats.sum_mean_error / stats.frames.max(1) as f64,
        particles_inside_walls: stats.max_inside,
        frames: stats.frames,
        particles_dropped_at_start: sim.dropped_at_start,
        particles_removed_outside_domain: sim.removed_outside,
        guard_plane_corrections: solver.guard_plane_hits,
        guard_crossing_corrections: solver.guard_crossing_hits,
        speed_of_sound: solver.params.sound_speed as f64,
        seconds_per_phase: solver.timings.into(),
        walls: sim
            .walls
            .iter()
            .zip(&solver.walls)
            .map(|(info, w)| WallSummary {
                label: info.label.clone(),
                kind: format!("{:?}", info.kind).to_lowercase(),
                voxels: w.boundary.voxel_count(),
            })
            .collect(),
    };
    let path = opts.out_dir.join("summary.json");
    std::fs::write(&path, serde_json::to_string_pretty(&summary)? + "\n")
        .with_context(|| format!("cannot write {}", path.display()))?;
    Ok(summary)
}

/// A blown-up simulation must stop with a clear message, not write garbage frames.
fn check_finite(sim: &Simulation) -> Result<()> {
    let p = &sim.solver.particles;
    if p.pos.par_iter().any(|x| !x.is_finite()) || p.vel.par_iter().any(|v| !v.is_finite()) {
        anyhow::bail!(
            "the simulation became unstable at t = {:.5} s (step {}): a particle position or velocity is not finite; try a smaller cfl or time_step, or a larger speed_of_sound",
            sim.solver.time,
            sim.solver.steps
        );
    }
    Ok(())
}

/// Progress on stderr: an indicatif bar on a terminal, otherwise a plain line every 10 %.
enum Progress {
    Off,
    Bar(ProgressBar),
    Lines {
        duration: f64,
        next: std::cell::Cell<f64>,
    },
}

impl Progress {
    fn new(enabled: bool, duration: f64) -> Self {
        if !enabled {
            return Progress::Off;
        }
        if std::io::stderr().is_terminal() {
            let bar = ProgressBar::new((duration * 1000.0).round() as u64);
            bar.set_style(
                ProgressStyle::with_template("{bar:40} {msg} ETA {eta}")
                    .expect("static template")
                    .progress_chars("=> "),
            );
            Progress::Bar(bar)
        } else {
            Progress::Lines {
                duration,
                next: std::cell::Cell::new(0.1 * duration),
            }
        }
    }

    fn update(&self, t: f64, steps: u64, elapsed: f64) {
        let rate = steps as f64 / elapsed.max(1e-9);
        match self {
            Progress::Off => {}
            Progress::Bar(bar) => {
                bar.set_position((t * 1000.0).round() as u64);
                bar.set_message(format!("t = {t:.3} s, {steps} steps, {rate:.0} steps/s"));
            }
            Progress::Lines { duration, next } => {
                if t + 1e-9 >= next.get() || t + 1e-9 >= *duration {
                    let eta = elapsed / t.max(1e-12) * (duration - t).max(0.0);
                    eprintln!(
                        "t = {t:.3} / {duration:.3} s, {steps} steps, {rate:.0} steps/s, ETA {eta:.0} s"
                    );
                    next.set(next.get() + 0.1 * duration);
                }
            }
        }
    }

    fn finish(&self) {
        if let Progress::Bar(bar) = self {
            bar.finish();
        }
    }
}
