//! Runs a simulation to its end: steps to each frame time, writes frames, `walls.json`,
//! `summary.json` and `run.json` after every frame (SPEC sec. 11), checkpoints when asked,
//! resumes from a checkpoint, stops cleanly on SIGINT / SIGTERM or when the run blows up, and
//! shows progress.

pub mod checkpoint;
pub mod summary;

use std::io::IsTerminal;
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;
use std::time::Instant;

use anyhow::{bail, ensure, Context, Result};
use indicatif::{ProgressBar, ProgressStyle};
use rayon::prelude::*;

use crate::output::atomic::write_json;
use crate::output::frames::write_frame;
use crate::output::run_record::{prepare_output_dir, RunRecord, RunStatus};
use crate::output::series::{FrameFormat, FrameSeries, SeriesOptions};
use crate::output::walls::WallsJson;
use crate::scene::Scene;
use crate::sph::params::SolverKind;
use crate::sph::time_step::{lattice_viscous_rate, stable_time_step, viscous_step_bound};
use crate::world::Simulation;
use checkpoint::{read_checkpoint, write_checkpoint, CheckpointHeader};
use summary::{FrameStats, Summary};

pub struct RunOptions {
    pub out_dir: PathBuf,
    pub duration: f64,
    pub frame_rate: f64,
    /// Show progress on stderr (a bar on a terminal, plain lines otherwise).
    pub progress: bool,
    /// The formats beyond PLY, the surface and the up axis (`[output]`).
    pub series: SeriesOptions,
    /// The scene file, recorded in `run.json`.
    pub scene_path: PathBuf,
    /// Replace another run's output in `out_dir` (else that is an error).
    pub overwrite: bool,
    /// Continue the run in `out_dir` from its checkpoint.
    pub resume: bool,
    /// Write a checkpoint every this many frames (0: never).
    pub checkpoint_every: usize,
    /// Set by SIGINT / SIGTERM: the run finishes its current frame and stops, interrupted.
    pub stop: Option<Arc<AtomicBool>>,
}

impl RunOptions {
    /// The scene's own settings into `out_dir`: no progress display, no overwrite, no resume.
    pub fn for_scene(scene: &Scene, out_dir: &Path) -> RunOptions {
        RunOptions {
            out_dir: out_dir.to_path_buf(),
            duration: scene.simulation.duration,
            frame_rate: scene.simulation.frame_rate,
            progress: false,
            series: scene.output.series(),
            scene_path: scene.path.clone(),
            overwrite: false,
            resume: false,
            checkpoint_every: scene.output.checkpoint_every,
            stop: None,
        }
    }
}

/// Everything written per frame: the PLY frame, the other formats, the walls' poses, the
/// frame statistics and the run's record.
struct FrameOutput {
    out_dir: PathBuf,
    ply: bool,
    series: FrameSeries,
    walls_json: WallsJson,
    stats: FrameStats,
    record: RunRecord,
}

impl FrameOutput {
    fn new(sim: &Simulation, opts: &RunOptions) -> Result<FrameOutput> {
        let out_dir = &opts.out_dir;
        if !opts.resume {
            prepare_output_dir(out_dir, opts.overwrite)?;
        }
        let frames_dir = out_dir.join("frames");
        std::fs::create_dir_all(&frames_dir)
            .with_context(|| format!("cannot create {}", frames_dir.display()))?;
        let prm = &sim.solver.params;
        let fluid = (prm.radius, prm.rho0);
        let walls = &sim.solver.walls;
        Ok(FrameOutput {
            out_dir: out_dir.clone(),
            ply: opts.series.formats.contains(&FrameFormat::Ply),
            series: FrameSeries::new(out_dir, walls, opts.series.clone(), fluid)?,
            walls_json: WallsJson::export_meshes(out_dir, walls)?,
            stats: FrameStats::default(),
            record: RunRecord::new(&opts.scene_path),
        })
    }

    /// Writes frame `frame`, then `walls.json`, a provisional `summary.json` and `run.json`,
    /// so that a run cut short after it is complete up to this frame.
    fn write(&mut self, sim: &Simulation, frame: usize, progress: &RunProgress) -> Result<()> {
        let time = sim.solver.time;
        if self.ply {
            let path = self.out_dir.join(format!("frames/frame_{frame:05}.ply"));
            write_frame(&path, &sim.solver.particles, time)?;
        }
        let (particles, walls) = (&sim.solver.particles, &sim.solver.walls);
        self.series.write(frame, time, particles, walls)?;
        self.walls_json.record(frame, time, &sim.solver.walls);
        self.stats.record(sim);
        self.walls_json.write(&self.out_dir)?;
        self.record.last_frame = frame;
        self.finish(sim, progress, RunStatus::Running, None)?;
        Ok(())
    }

    /// Writes `summary.json` and `run.json` with `status`; returns the summary.
    fn finish(
        &mut self,
        sim: &Simulation,
        progress: &RunProgress,
        status: RunStatus,
        message: Option<String>,
    ) -> Result<Summary> {
        let seconds = progress.start.elapsed().as_secs_f64();
        let summary = Summary::new(sim, &self.stats, seconds, progress.particle_steps, status);
        write_json(&self.out_dir.join("summary.json"), &summary)?;
        self.record.status = status;
        self.record.message = message;
        self.record.write(&self.out_dir)?;
        Ok(summary)
    }

    fn checkpoint(&mut self, sim: &Simulation, frame: usize, progress: &RunProgress) -> Result<()> {
        let solver = &sim.solver;
        let solver_state = solver.carried_state();
        let header = CheckpointHeader {
            frame,
            time: solver.time,
            steps: solver.steps,
            particle_steps: progress.particle_steps,
            guard_hits: solver.guard_hits,
            timings: solver.timings,
            removed_outside: sim.removed_outside,
            next_id: sim.solver.particles.next_id,
            emitters: sim.emitters.iter().map(|e| e.state()).collect(),
            stats: self.stats.clone(),
            wall_frames: self.walls_json.frames.clone(),
            series: self.series.entries(),
            solver_arrays: solver_state.as_ref().map_or(0, |s| s.arrays.len()),
            solver_state,
        };
        write_checkpoint(&self.out_dir.join("checkpoint.bin"), sim, &header)?;
        self.record.checkpoint_frame = Some(frame);
        self.record.write(&self.out_dir)
    }

    /// Restores `sim` and the output's bookkeeping from the checkpoint; returns its frame.
    fn resume(&mut self, sim: &mut Simulation, progress: &mut RunProgress) -> Result<usize> {
        let path = self.out_dir.join("checkpoint.bin");
        let (cp, particles) = read_checkpoint(&path)?;
        ensure!(
            cp.emitters.len() == sim.emitters.len()
                && cp
                    .wall_frames
                    .first()
                    .is_none_or(|f| f.transforms.len() == sim.solver.walls.len()),
            "{}: written for another scene (emitters or walls differ)",
            path.display()
        );
        ensure!(
            cp.solver_state.is_none() || sim.solver.carried_state().is_some(),
            "{}: written for another scene (its pressure solver carried state, this one's none)",
            path.display()
        );
        let solver = &mut sim.solver;
        solver.particles = particles;
        if let Some(state) = cp.solver_state {
            solver.restore_carried_state(state);
        }
        solver.time = cp.time;
        solver.steps = cp.steps;
        solver.guard_hits = cp.guard_hits;
        solver.timings = cp.timings;
        sim.removed_outside = cp.removed_outside;
        for (e, state) in sim.emitters.iter_mut().zip(&cp.emitters) {
            e.restore(state);
        }
        self.stats = cp.stats;
        self.walls_json.frames = cp.wall_frames;
        self.series.resume(cp.series)?;
        self.record.checkpoint_frame = Some(cp.frame);
        progress.particle_steps = cp.particle_steps;
        Ok(cp.frame)
    }
}

/// The run's clock and work done, for the summary.
struct RunProgress {
    start: Instant,
    particle_steps: u64,
}

/// Runs `sim` to `opts.duration`, writing every frame; a run stopped by `opts.stop` returns its
/// summary with status interrupted. An unstable run stops with an error after marking its
/// output failed (the frames written so far stay complete and placeable).
pub fn run(sim: &mut Simulation, opts: &RunOptions) -> Result<Summary> {
    check_fixed_step(sim)?;
    let mut output = FrameOutput::new(sim, opts)?;
    let mut progress = RunProgress {
        start: Instant::now(),
        particle_steps: 0,
    };
    let first = if opts.resume {
        output.resume(sim, &mut progress)? + 1
    } else {
        output.write(sim, 0, &progress)?;
        1
    };
    let display = Progress::new(opts.progress, opts.duration);
    let frame_dt = 1.0 / opts.frame_rate;
    let n_frames = (opts.duration * opts.frame_rate - 1e-9).ceil().max(0.0) as usize;
    for frame in first..=n_frames {
        let t_frame = (frame as f64 * frame_dt).min(opts.duration);
        while sim.solver.time < t_frame - 1e-9 {
            let n = sim.solver.particles.len() as u64;
            let max_dt = (t_frame - sim.solver.time) as f32;
            sim.step(max_dt.max(1e-9));
            progress.particle_steps += n;
            let lost = sim.fluid_lost().map(|why| anyhow::anyhow!(why));
            if let Some(e) = lost.or_else(|| check_physical(sim).err()) {
                output.finish(sim, &progress, RunStatus::Failed, Some(e.to_string()))?;
                return Err(e);
            }
        }
        output.write(sim, frame, &progress)?;
        if opts.checkpoint_every > 0 && frame % opts.checkpoint_every == 0 && frame < n_frames {
            output.checkpoint(sim, frame, &progress)?;
        }
        let elapsed = progress.start.elapsed().as_secs_f64();
        display.update(sim.solver.time, sim.solver.steps, elapsed);
        if opts.stop.as_ref().is_some_and(|s| s.load(Ordering::SeqCst)) && frame < n_frames {
            display.finish();
            return output.finish(sim, &progress, RunStatus::Interrupted, None);
        }
    }
    display.finish();
    output.finish(sim, &progress, RunStatus::Complete, None)
}

/// Speeds above this many times the speed of sound mean the run has blown up: weakly
/// compressible SPH resolves no flow faster than c, and the auto c is 10x the fastest speed the
/// scene can produce.
const MAX_SPEED_OVER_SOUND_SPEED: f32 = 2.0;

/// Densities above this many times the rest density are no liquid.
const MAX_DENSITY_OVER_REST: f32 = 2.0;

/// A blown-up simulation stops with a clear message (time, what, where), not garbage frames.
pub(crate) fn check_physical(sim: &Simulation) -> Result<()> {
    let (p, prm) = (&sim.solver.particles, &sim.solver.params);
    let v_max = MAX_SPEED_OVER_SOUND_SPEED * prm.sound_speed;
    let rho_max = MAX_DENSITY_OVER_REST * prm.rho0;
    let bad = (0..p.len()).into_par_iter().find_first(|&i| {
        let (x, v) = (p.pos[i], p.vel[i]);
        // NaN fails every comparison: written so that it counts as unphysical
        let physical = v.length() <= v_max && p.rho[i] <= rho_max;
        !x.is_finite() || !physical
    });
    let Some(i) = bad else {
        return Ok(());
    };
    let (x, v, rho) = (p.pos[i], p.vel[i], p.rho[i]);
    bail!(
        "the simulation became unstable at t = {:.5} s (step {}): particle {} at ({:.4}, {:.4}, {:.4}) m \
         moves at {:.3e} m/s with density {:.4e} kg/m^3 (limits: {v_max:.1} m/s = {MAX_SPEED_OVER_SOUND_SPEED} x \
         the speed of sound, {rho_max:.0} kg/m^3); {}",
        sim.solver.time,
        sim.solver.steps,
        p.id[i],
        x.x,
        x.y,
        x.z,
        v.length(),
        rho,
        sim.solver.unstable_run_advice(),
    )
}

/// A fixed `time_step` must be below the stable limits: for WCSPH those of docs/method.md (M8)
/// at CFL number 1, h / (c + fastest start or wall speed) and the viscous limit; for DFSPH,
/// whose pressure is implicit, the viscous bound (M22) on the rest lattice (the sound speed
/// does not bound its step).
fn check_fixed_step(sim: &Simulation) -> Result<()> {
    let solver = &sim.solver;
    let Some(dt) = solver.params.fixed_dt else {
        return Ok(());
    };
    let (limit, bound) = if solver.pressure_solver_name() == SolverKind::Dfsph.name() {
        (
            viscous_step_bound(lattice_viscous_rate(&solver.params)),
            "DFSPH's viscous bound 1 / sum_j mu m lap W / rho0^2 on the rest lattice, \
             docs/method.md (M22)"
                .to_string(),
        )
    } else {
        let mut limits = solver.params.clone();
        (limits.fixed_dt, limits.cfl) = (None, 1.0);
        let wall_speed = solver
            .walls
            .iter()
            .map(|w| w.max_speed(f64::INFINITY) as f32)
            .fold(0.0, f32::max);
        (
            stable_time_step(&limits, &solver.particles, wall_speed),
            format!(
                "h / (c + v_max) with h = {} m, c = {} m/s, or the viscous limit 0.125 h^2 \
                 rho0 / mu",
                solver.params.h, solver.params.sound_speed
            ),
        )
    };
    ensure!(
        dt <= limit,
        "simulation.time_step = {dt} s is above the stable limit {limit:.3e} s ({bound}); use a \
         smaller time_step or \"auto\""
    );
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
