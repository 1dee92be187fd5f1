//! Runs a simulation to its end: steps to each frame time, writes frames and `summary.json`
//! (SPEC sec. 11), and shows progress.

use std::io::IsTerminal;
use std::path::{Path, PathBuf};
use std::time::Instant;

use anyhow::{Context, Result};
use indicatif::{ProgressBar, ProgressStyle};
use rayon::prelude::*;

use crate::output::frames::write_frame;
use crate::output::series::{FrameFormat, FrameSeries, SeriesOptions};
use crate::output::summary::{FrameStats, Summary};
use crate::output::walls::WallsJson;
use crate::world::Simulation;

pub struct RunOptions {
    pub out_dir: PathBuf,
    pub duration: f64,
    pub frame_rate: f64,
    /// Show progress on stderr (a bar on a terminal, plain lines otherwise).
    pub progress: bool,
    /// The formats beyond PLY, the surface and the up axis (`[output]`).
    pub series: SeriesOptions,
}

/// Everything written per frame: the PLY frame, the other formats, the walls' poses and the
/// frame statistics.
struct FrameOutput {
    frames_dir: PathBuf,
    ply: bool,
    series: FrameSeries,
    walls_json: WallsJson,
    stats: FrameStats,
}

impl FrameOutput {
    fn new(sim: &Simulation, out_dir: &Path, series: &SeriesOptions) -> Result<FrameOutput> {
        let frames_dir = out_dir.join("frames");
        std::fs::create_dir_all(&frames_dir)
            .with_context(|| format!("cannot create {}", frames_dir.display()))?;
        let prm = &sim.solver.params;
        let fluid = (prm.radius, prm.rho0);
        Ok(FrameOutput {
            frames_dir,
            ply: series.formats.contains(&FrameFormat::Ply),
            series: FrameSeries::new(out_dir, &sim.solver.walls, series.clone(), fluid)?,
            walls_json: WallsJson::export_meshes(out_dir, &sim.solver.walls)?,
            stats: FrameStats::default(),
        })
    }

    fn write(&mut self, sim: &Simulation, frame: usize) -> Result<()> {
        let time = sim.solver.time;
        if self.ply {
            let path = self.frames_dir.join(format!("frame_{frame:05}.ply"));
            write_frame(&path, &sim.solver.particles, time)?;
        }
        let (particles, walls) = (&sim.solver.particles, &sim.solver.walls);
        self.series.write(frame, time, particles, walls)?;
        self.walls_json.record(frame, time, &sim.solver.walls);
        self.stats.record(sim);
        Ok(())
    }
}

pub fn run(sim: &mut Simulation, opts: &RunOptions) -> Result<Summary> {
    let start = Instant::now();
    let mut output = FrameOutput::new(sim, &opts.out_dir, &opts.series)?;
    let mut particle_steps = 0u64;
    output.write(sim, 0)?;
    let progress = Progress::new(opts.progress, opts.duration);
    let frame_dt = 1.0 / opts.frame_rate;
    let n_frames = (opts.duration * opts.frame_rate - 1e-9).ceil().max(0.0) as usize;
    for frame in 1..=n_frames {
        let t_frame = (frame as f64 * frame_dt).min(opts.duration);
        while sim.solver.time < t_frame - 1e-9 {
            let n = sim.solver.particles.len() as u64;
            let max_dt = (t_frame - sim.solver.time) as f32;
            sim.step(max_dt.max(1e-9));
            particle_steps += n;
            if let Err(e) = check_finite(sim) {
                // the frames written so far stay placeable
                output.walls_json.write(&opts.out_dir)?;
                return Err(e);
            }
        }
        output.write(sim, frame)?;
        let elapsed = start.elapsed().as_secs_f64();
        progress.update(sim.solver.time, sim.solver.steps, elapsed);
    }
    progress.finish();
    output.walls_json.write(&opts.out_dir)?;
    let summary = Summary::new(
        sim,
        &output.stats,
        start.elapsed().as_secs_f64(),
        particle_steps,
    );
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
