//! `summary.json` (SPEC sec. 11): what a run did, with its density errors, the independent count
//! of particles inside walls and the guard's statistics.

use rayon::prelude::*;
use serde::{Deserialize, Serialize};

use crate::output::run_record::RunStatus;
use crate::sph::ordered_sum::ordered_sum;
use crate::sph::timings::PhaseTimes;
use crate::world::Simulation;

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
    /// running (provisional, written after every frame), complete, interrupted or failed.
    pub status: RunStatus,
    pub particles: usize,
    pub steps: u64,
    pub simulated_time: f64,
    pub wall_seconds: f64,
    pub particle_steps_per_second: f64,
    pub max_density_error: f64,
    pub mean_density_error: f64,
    /// Largest number of particles found inside a solid or container wall in any frame, by the
    /// ray-crossing parity of the original mesh (along a ray, `wall::inside`).
    pub particles_inside_walls: usize,
    pub frames: usize,
    pub particles_dropped_at_start: usize,
    pub particles_removed_outside_domain: usize,
    /// Pushes back to `wall_gap` (from the local plane or from the mesh itself).
    pub guard_plane_corrections: u64,
    /// Motions stopped by the exact segment test against the mesh.
    pub guard_crossing_corrections: u64,
    /// Both kinds of guard correction per particle-step: how often the fallback acted.
    pub guard_corrections_per_particle_step: f64,
    /// `wcsph` or `dfsph`.
    pub pressure_solver: String,
    /// DFSPH: mean iterations per step of the constant-density and the divergence-free solve
    /// (absent for WCSPH).
    pub mean_density_iterations: Option<f64>,
    pub mean_divergence_iterations: Option<f64>,
    /// DFSPH: close pairs separated per particle-step (docs/dfsph.md, "Close pairs").
    pub close_pairs_per_particle_step: Option<f64>,
    /// DFSPH: passes that settled the start lattice before the first step, and their seconds
    /// (docs/method.md (M24); 0 with `settle_start = false`).
    pub start_settling_passes: Option<u32>,
    pub start_settling_seconds: Option<f64>,
    pub speed_of_sound: f64,
    /// Particle radius r and rest density rho0, so that `polywall surface` can rebuild the
    /// run's surfaces without its scene.
    pub particle_radius: f64,
    pub rest_density: f64,
    pub seconds_per_phase: PhaseTimes,
    pub walls: Vec<WallSummary>,
}

/// Statistics gathered at each written frame (kept in checkpoints).
#[derive(Clone, Debug, Default, Serialize, Deserialize)]
pub struct FrameStats {
    frames: usize,
    sum_mean_error: f64,
    max_error: f64,
    max_inside: usize,
}

impl FrameStats {
    pub fn record(&mut self, sim: &Simulation) {
        let rho0 = sim.solver.params.rho0 as f64;
        let rho = sim.solver.densities();
        if !rho.is_empty() {
            let compression = |&r: &f32| (r as f64 / rho0 - 1.0).max(0.0);
            let sum = ordered_sum(rho, compression);
            let max = rho.par_iter().map(compression).reduce(|| 0.0, f64::max);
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
        .solver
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

impl Summary {
    /// The summary of `sim` after its run: `stats` of the written frames, the run's wall-clock
    /// seconds and the particle-steps it took.
    pub fn new(
        sim: &Simulation,
        stats: &FrameStats,
        wall_seconds: f64,
        particle_steps: u64,
        status: RunStatus,
    ) -> Self {
        let solver = &sim.solver;
        let guard = solver.guard_hits.plane + solver.guard_hits.crossing;
        let per_step = |total: u64| total as f64 / solver.steps.max(1) as f64;
        let solve = solver.solve_stats();
        Summary {
            status,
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
            guard_plane_corrections: solver.guard_hits.plane,
            guard_crossing_corrections: solver.guard_hits.crossing,
            guard_corrections_per_particle_step: guard as f64 / particle_steps.max(1) as f64,
            pressure_solver: solver.pressure_solver_name().to_string(),
            mean_density_iterations: solve.map(|s| per_step(s.density_iterations)),
            mean_divergence_iterations: solve.map(|s| per_step(s.divergence_iterations)),
            close_pairs_per_particle_step: solve
                .map(|s| s.close_pairs as f64 / particle_steps.max(1) as f64),
            start_settling_passes: solve.map(|s| s.settling_passes),
            start_settling_seconds: solve.map(|s| s.settling_seconds),
            speed_of_sound: solver.params.sound_speed as f64,
            particle_radius: sim.resolution.radius,
            rest_density: solver.params.rho0 as f64,
            seconds_per_phase: solver.timings,
            walls: solver
                .walls
                .iter()
                .map(|w| WallSummary {
                    label: w.label.clone(),
                    kind: format!("{:?}", w.kind).to_lowercase(),
                    voxels: w.boundary.voxel_count(),
                })
                .collect(),
        }
    }
}
