//! `polywall bench --time-to-solution`: 1 s of the bench dam break with CFL steps, as
//! SPlisHSPlasH's users run its DFSPH (the peer's `ONLY=tts` runs): wall time, steps, solver
//! iterations and the accuracy reached, so that two codes compare at equal accuracy rather
//! than per step.
//!
//! Accuracy is sampled at 60 Hz without cutting steps to land on the samples (the peer does
//! not cut its steps either): the mean compression is the time average over the samples of
//! the mean max(rho/rho0 - 1, 0), the max density error the largest rho/rho0 - 1 in any sample.

use std::time::Instant;

use anyhow::{ensure, Result};
use glam::Vec3A;
use rand::rngs::StdRng;
use rand::{Rng, SeedableRng};
use serde::Serialize;

use crate::bench::{cpu_seconds, dam_break_scene, load_average};
use crate::run::check_physical;
use crate::scene::Auto;
use crate::sph::kernels::DensityKernel;
use crate::sph::params::SolverKind;
use crate::sph::timings::PhaseTimes;
use crate::world::Simulation;

/// Samples of the accuracy per simulated second.
const SAMPLE_RATE: f64 = 60.0;

pub struct TimeToSolutionOptions {
    /// Wanted particle count; the lattice has the nearest n^3 (27,000: the peer's r = 0.02 m).
    pub particles: usize,
    pub solver: SolverKind,
    /// The density kernel (`[simulation] density_kernel`).
    pub density_kernel: DensityKernel,
    /// `[simulation] density_warm_start` (`None`: the scene default).
    pub density_warm_start: Option<bool>,
    /// Simulated seconds.
    pub duration: f64,
    /// CFL number; `None`: the solver's default (the peer's rule for DFSPH).
    pub cfl: Option<f64>,
    /// DFSPH's `max_density_error` (`None`: the scene default).
    pub max_density_error: Option<f64>,
    /// DFSPH's `peak_density_error` (`None`: the scene default).
    pub peak_density_error: Option<f64>,
    /// DFSPH's `pair_cache_mb` (`None`: the scene default).
    pub pair_cache_mb: Option<f64>,
    /// Moves every start position by a pseudo-random offset of up to [`START_JITTER`] r per
    /// coordinate, from this seed (`None`: the lattice as laid): one draw of an ensemble of
    /// trajectories.
    pub start_jitter_seed: Option<u64>,
}

/// The start jitter's largest offset per coordinate, in r: far below anything the solver
/// resolves, yet enough to draw another trajectory (docs/dfsph.md, "The settled start").
const START_JITTER: f32 = 1e-3;

#[derive(Clone, Debug, Serialize)]
pub struct TimeToSolutionReport {
    pub solver: &'static str,
    pub density_kernel: DensityKernel,
    pub density_warm_start: bool,
    pub start_jitter_seed: Option<u64>,
    /// The step rule's CFL number and DFSPH's stopping tolerances on the mean and the largest
    /// compression, as the run used them.
    pub cfl: f32,
    pub density_tolerance: f64,
    pub peak_density_tolerance: f64,
    pub particles: usize,
    pub particle_radius: f64,
    pub duration: f64,
    pub threads: usize,
    pub wall_seconds: f64,
    pub cpu_seconds: f64,
    pub steps: u64,
    /// Mean iterations per step of DFSPH's constant-density and divergence-free solves (0 for
    /// WCSPH).
    pub mean_density_iterations: f64,
    pub mean_divergence_iterations: f64,
    /// Time average over the samples of the mean max(rho/rho0 - 1, 0).
    pub mean_compression: f64,
    /// Largest rho/rho0 - 1 in any sample.
    pub max_density_error: f64,
    /// Guard corrections (plane pushes and crossings) per particle-step.
    pub guard_per_particle_step: f64,
    /// DFSPH's close pairs separated per particle-step.
    pub close_pairs_per_particle_step: f64,
    /// DFSPH's passes that settled the start lattice (docs/method.md (M24)), within
    /// `wall_seconds`.
    pub start_settling_passes: u32,
    /// Seconds per step in each solver phase.
    pub seconds_per_step_by_phase: PhaseTimes,
    pub load_average: String,
}

/// Mean of max(rho/rho0 - 1, 0) and the largest rho/rho0 - 1 over the particles.
fn compression(sim: &Simulation) -> (f64, f64) {
    let rho0 = sim.solver.params.rho0 as f64;
    let rho = &sim.solver.particles.rho;
    let (sum, max) = rho.iter().fold((0.0, f64::MIN), |(s, m), &r| {
        let e = r as f64 / rho0 - 1.0;
        (s + e.max(0.0), m.max(e))
    });
    (sum / rho.len().max(1) as f64, max)
}

pub fn run_time_to_solution(opts: &TimeToSolutionOptions) -> Result<TimeToSolutionReport> {
    ensure!(opts.particles > 0, "--particles must be at least 1");
    ensure!(
        opts.duration.is_finite() && opts.duration > 0.0,
        "--duration must be a positive number of seconds"
    );
    let n = (opts.particles as f64).cbrt().round().max(1.0) as usize;
    let mut scene = dam_break_scene(n, None, opts.solver, opts.pair_cache_mb)?;
    let sim_section = &mut scene.simulation;
    sim_section.duration = opts.duration;
    sim_section.density_kernel = opts.density_kernel;
    if let Some(warm) = opts.density_warm_start {
        sim_section.density_warm_start = warm;
    }
    if let Some(cfl) = opts.cfl {
        sim_section.cfl = Auto::Value(cfl);
    }
    if let Some(tolerance) = opts.max_density_error {
        sim_section.max_density_error = tolerance;
    }
    if let Some(tolerance) = opts.peak_density_error {
        sim_section.peak_density_error = tolerance;
    }
    scene.validate().map_err(anyhow::Error::msg)?;
    let mut sim = Simulation::from_scene(&scene)?;
    if let Some(seed) = opts.start_jitter_seed {
        let mut rng = StdRng::seed_from_u64(seed);
        let reach = START_JITTER * sim.solver.params.radius;
        for x in &mut sim.solver.particles.pos {
            *x += Vec3A::from_array([(); 3].map(|_| rng.random_range(-reach..=reach)));
        }
    }
    let particle_radius = scene.simulation.particle_radius;
    let (cpu_start, start) = (cpu_seconds(), Instant::now());
    let (mut samples, mut sum_mean, mut max_error) = (0u64, 0.0, f64::MIN);
    let (mut next_sample, mut particle_steps) = (0.0f64, 0u64);
    while sim.solver.time < opts.duration - 1e-9 {
        particle_steps += sim.solver.particles.len() as u64;
        sim.step((opts.duration - sim.solver.time) as f32);
        if sim.solver.time >= next_sample - 1e-9 {
            // a blown-up run would crawl on at CFL steps of its fastest particle
            check_physical(&sim)?;
            let (mean, max) = compression(&sim);
            sum_mean += mean;
            max_error = max_error.max(max);
            samples += 1;
            next_sample += 1.0 / SAMPLE_RATE;
        }
    }
    let wall_seconds = start.elapsed().as_secs_f64();
    let steps = sim.solver.steps;
    let per_step = |total: u64| total as f64 / steps.max(1) as f64;
    let stats = sim.solver.solve_stats().unwrap_or_default();
    let guard = sim.solver.guard_hits;
    Ok(TimeToSolutionReport {
        solver: sim.solver.pressure_solver_name(),
        density_kernel: opts.density_kernel,
        density_warm_start: scene.simulation.density_warm_start,
        start_jitter_seed: opts.start_jitter_seed,
        cfl: sim.solver.params.cfl,
        density_tolerance: scene.simulation.max_density_error,
        peak_density_tolerance: scene.simulation.peak_density_error,
        particles: sim.solver.particles.len(),
        particle_radius,
        duration: opts.duration,
        threads: rayon::current_num_threads(),
        wall_seconds,
        cpu_seconds: cpu_seconds() - cpu_start,
        steps,
        mean_density_iterations: per_step(stats.density_iterations),
        mean_divergence_iterations: per_step(stats.divergence_iterations),
        mean_compression: sum_mean / samples.max(1) as f64,
        max_density_error: max_error.max(0.0),
        guard_per_particle_step: (guard.plane + guard.crossing) as f64
            / particle_steps.max(1) as f64,
        close_pairs_per_particle_step: stats.close_pairs as f64 / particle_steps.max(1) as f64,
        start_settling_passes: stats.settling_passes,
        seconds_per_step_by_phase: sim.solver.timings.per_step(steps.max(1) as usize),
        load_average: load_average(),
    })
}

impl TimeToSolutionReport {
    /// Human-readable lines for the terminal.
    pub fn print(&self) {
        println!(
            "dam break, time to solution: {} particles, r = {:.4} m, {} ({} density kernel{}{}), cfl {}, {:.2} s simulated, {} threads",
            self.particles,
            self.particle_radius,
            self.solver,
            self.density_kernel.name(),
            if self.density_warm_start { "" } else { ", density solve from zero" },
            if self.solver == "dfsph" {
                format!(
                    ", tolerance {:.3} % (peak {:.2} %)",
                    100.0 * self.density_tolerance,
                    100.0 * self.peak_density_tolerance
                )
            } else {
                String::new()
            },
            self.cfl,
            self.duration,
            self.threads
        );
        println!(
            "{:.1} s wall ({:.1} s CPU), {} steps ({} passes settling the start before them), mean iterations {:.2} (density) / {:.2} (divergence)",
            self.wall_seconds,
            self.cpu_seconds,
            self.steps,
            self.start_settling_passes,
            self.mean_density_iterations,
            self.mean_divergence_iterations
        );
        println!(
            "mean compression {:.4} %, max density error {:.2} %, guard {:.2e} and close pairs {:.2e} per particle-step; load {}",
            100.0 * self.mean_compression,
            100.0 * self.max_density_error,
            self.guard_per_particle_step,
            self.close_pairs_per_particle_step,
            self.load_average
        );
        if let Some(stages) = &self.seconds_per_step_by_phase.dfsph {
            stages.report_lines().iter().for_each(|l| println!("{l}"));
        }
    }
}
