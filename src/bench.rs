//! `polywall bench`: the dam break of the SPlisHSPlasH reference runs
//! (the peer scripts' `make_scenes.py`), timed after warm-up steps.
//!
//! The peer's tank is 4 x 3 x 1.5 m with y up; here z is up, so the tank is 4 m long (x),
//! 1.5 m deep (y) and 3 m high (z). The fluid is a cube of 1.2 m whose lattice starts 2r from
//! the x = 0 wall and the floor (first centres at 3r, as in the peer) and is centred in y.
//! WCSPH with the peer's stiffness k = 50000 in p = k ((rho/rho0)^7 - 1): our Tait B = rho0 c^2
//! / 7 equals k for c = sqrt(7 k / rho0). Fixed step, r = 0.6 m / n for n^3 particles.
//! With `--solver dfsph` the same tank runs DFSPH at its CFL rule (or the fixed `--dt`).

use std::time::Instant;

use anyhow::{ensure, Result};
use serde::Serialize;

use crate::scene::Scene;
use crate::sph::params::SolverKind;
use crate::sph::timings::PhaseTimes;
use crate::world::Simulation;

/// Edge of the fluid cube (m).
const FLUID_EDGE: f64 = 1.2;
/// The peer's WCSPH stiffness k (Pa).
const STIFFNESS: f64 = 50_000.0;
const RHO0: f64 = 1000.0;
/// The peer's viscosity coefficient, a kinematic viscosity nu (m^2/s: its "Standard" viscosity
/// evaluates nu lap v); polywall's `viscosity` is the dynamic mu = rho0 nu. The peer's scenes
/// have no boundary viscosity, so the tank's walls are free-slip here.
const PEER_NU: f64 = 0.01;

pub struct BenchOptions {
    /// Wanted particle count; the lattice has the nearest n^3.
    pub particles: usize,
    pub steps: usize,
    pub warmup: usize,
    /// Fixed time step; `None` keeps the peer's acoustic Courant number c dt / (2r) = 0.23 of
    /// its 27k case (dt = 0.5 ms at r = 0.02) for WCSPH, and the CFL rule for DFSPH.
    pub dt: Option<f64>,
    pub solver: SolverKind,
    /// DFSPH's `pair_cache_mb` (`None`: the scene default).
    pub pair_cache_mb: Option<f64>,
}

#[derive(Clone, Debug, Serialize)]
pub struct BenchReport {
    pub solver: &'static str,
    pub particles: usize,
    pub particle_radius: f64,
    /// The fixed step, or the mean step of the timed steps at DFSPH's CFL rule.
    pub time_step: f64,
    pub warmup_steps: usize,
    pub steps: usize,
    pub threads: usize,
    /// Particles divided by the median step time (the peer's measure: robust to the odd step
    /// lost to other load on a shared machine).
    pub particle_steps_per_second: f64,
    /// Median and mean wall-clock seconds per timed step.
    pub seconds_per_step: f64,
    pub mean_seconds_per_step: f64,
    /// Process CPU time per timed step, all threads (less sensitive to other load than wall
    /// time at one thread; 10 ms resolution over the whole window).
    pub cpu_seconds_per_step: f64,
    /// Mean seconds per step in each solver phase (timed steps only).
    pub seconds_per_step_by_phase: PhaseTimes,
    /// DFSPH: mean iterations per timed step of the constant-density and of the
    /// divergence-free solve (0 for WCSPH).
    pub density_iterations_per_step: f64,
    pub divergence_iterations_per_step: f64,
    /// Peak resident set (VmHWM) of the process, set-up included.
    pub peak_rss_bytes: u64,
    pub peak_rss_bytes_per_particle: f64,
    /// Peak resident set of the set-up (up to the first step) and of the steps alone, per
    /// particle; the steps' figure is 0 where the kernel cannot reset the peak.
    pub setup_peak_bytes_per_particle: f64,
    pub steps_peak_bytes_per_particle: f64,
    /// Resident set (VmRSS) after the timed steps, per particle.
    pub rss_bytes_per_particle: f64,
    /// Heap bytes per particle after the steps, by owner; the resident set above holds them
    /// and what the allocator kept of freed set-up memory.
    pub bytes_per_particle: MemorySplit,
    /// The same after the timed step whose heap was largest.
    pub peak_bytes_per_particle: MemorySplit,
    /// Wall-clock seconds to build the scene (walls, lattice, solver) before the first step.
    pub setup_seconds: f64,
    pub wall_voxels: usize,
    /// Heap bytes of the walls' discrete boundaries (voxels, planes, lookup tables).
    pub wall_bytes: usize,
    pub wall_bytes_per_voxel: f64,
    /// Distinct patterns the walls' candidate lists share.
    pub wall_candidate_patterns: usize,
    /// /proc/loadavg when the timed steps ended (the machine may be shared).
    pub load_average: String,
}

/// Heap bytes per fluid particle of what a running simulation holds.
#[derive(Clone, Copy, Debug, Default, Serialize)]
pub struct MemorySplit {
    /// The particle arrays (position, velocity, acceleration, density, pressure, id).
    pub particles: f64,
    /// The neighbour grid's cell tables and sort order.
    pub neighbour_grid: f64,
    /// The walls' discrete boundaries.
    pub walls: f64,
    /// The step buffers: the grid's cells and reorder scratch, the pressure solver's and the
    /// boundary models' per-particle arrays; the pair cache included.
    pub solver_buffers: f64,
    /// Of the solver buffers, DFSPH's cache of neighbour pairs.
    pub pair_cache: f64,
}

impl MemorySplit {
    fn total(&self) -> f64 {
        self.particles + self.neighbour_grid + self.walls + self.solver_buffers
    }
}

/// The dam-break scene with `n^3` fluid particles at spacing `FLUID_EDGE / n`, run by `solver`
/// at the fixed step `dt` (`None`: the solver's own rule).
pub fn dam_break_scene(
    n: usize,
    dt: Option<f64>,
    solver: SolverKind,
    pair_cache_mb: Option<f64>,
) -> Result<Scene> {
    let r = FLUID_EDGE / (2.0 * n as f64);
    let c = (7.0 * STIFFNESS / RHO0).sqrt();
    let (x0, z0) = (2.0 * r, 2.0 * r);
    let y0 = 0.5 * (1.5 - FLUID_EDGE);
    let e = FLUID_EDGE;
    let time_step = dt.map_or("\"auto\"".to_string(), |dt| format!("{dt:e}"));
    let solver = solver.name();
    let mu = RHO0 * PEER_NU;
    let cache = pair_cache_mb.map_or(String::new(), |mb| format!("pair_cache_mb = {mb:e}\n"));
    let text = format!(
        "[simulation]\nparticle_radius = {r:e}\ntime_step = {time_step}\nsolver = \"{solver}\"\n\
         gravity = [0.0, 0.0, -9.81]\n{cache}[fluid]\ndensity = {RHO0:e}\nviscosity = {mu:e}\nspeed_of_sound = {c:e}\n\
         [[fluid_block]]\nmin = [{x0:e}, {y0:e}, {z0:e}]\nmax = [{:e}, {:e}, {:e}]\n\
         [[wall]]\nbox = {{ min = [0.0, 0.0, 0.0], max = [4.0, 1.5, 3.0] }}\nslip = \"free-slip\"\n",
        x0 + e,
        y0 + e,
        z0 + e
    );
    Scene::from_toml(&text).map_err(|e| anyhow::anyhow!("bench scene: {e}"))
}

/// A `Vm...:` line of /proc/self/status in bytes (0 where unavailable).
fn status_bytes(key: &str) -> u64 {
    let status = std::fs::read_to_string("/proc/self/status").unwrap_or_default();
    status
        .lines()
        .find_map(|l| l.strip_prefix(key))
        .and_then(|v| v.trim().trim_end_matches("kB").trim().parse::<u64>().ok())
        .map_or(0, |kb| kb * 1024)
}

/// Resets the peak resident set to the current one (`echo 5 > /proc/self/clear_refs`);
/// false where the kernel does not allow it.
fn reset_peak_rss() -> bool {
    std::fs::write("/proc/self/clear_refs", "5").is_ok()
}

/// CPU seconds (user + system) this process has used, from /proc/self/stat (0 where
/// unavailable). Clock ticks are 1/100 s on Linux.
pub(crate) fn cpu_seconds() -> f64 {
    let stat = std::fs::read_to_string("/proc/self/stat").unwrap_or_default();
    // fields after the parenthesised command name; utime and stime are fields 14 and 15
    let after = stat.rsplit_once(')').map_or("", |(_, rest)| rest);
    let ticks: Vec<f64> = after
        .split_whitespace()
        .skip(11)
        .take(2)
        .filter_map(|t| t.parse().ok())
        .collect();
    ticks.iter().sum::<f64>() / 100.0
}

/// /proc/loadavg (the machine may be shared); empty where unavailable.
pub(crate) fn load_average() -> String {
    std::fs::read_to_string("/proc/loadavg")
        .unwrap_or_default()
        .trim()
        .to_string()
}

pub fn run_bench(opts: &BenchOptions) -> Result<BenchReport> {
    ensure!(opts.particles > 0, "--particles must be at least 1");
    ensure!(opts.steps > 0, "--steps must be at least 1");
    let n = (opts.particles as f64).cbrt().round().max(1.0) as usize;
    let r = FLUID_EDGE / (2.0 * n as f64);
    let dt = match opts.solver {
        SolverKind::Wcsph => Some(opts.dt.unwrap_or(0.0005 * r / 0.02)),
        SolverKind::Dfsph => opts.dt,
    };
    ensure!(
        dt.is_none_or(|dt| dt.is_finite() && dt > 0.0),
        "--dt must be a positive number"
    );
    let setup_start = Instant::now();
    let scene = dam_break_scene(n, dt, opts.solver, opts.pair_cache_mb)?;
    let mut sim = Simulation::from_scene(&scene)?;
    let setup_seconds = setup_start.elapsed().as_secs_f64();
    let setup_peak = status_bytes("VmHWM:");
    let steps_peak_known = reset_peak_rss();
    for _ in 0..opts.warmup {
        sim.step(f32::MAX);
    }
    sim.solver.timings = PhaseTimes::default();
    let stats_before = sim.solver.solve_stats().unwrap_or_default();
    let particles = sim.solver.particles.len();
    let per_particle = |bytes: usize| bytes as f64 / particles.max(1) as f64;
    let split = |sim: &Simulation| {
        let solver = &sim.solver;
        let wall_bytes: usize = solver.walls.iter().map(|w| w.boundary.heap_bytes()).sum();
        MemorySplit {
            particles: per_particle(solver.particles.heap_bytes()),
            neighbour_grid: per_particle(solver.grid_bytes()),
            walls: per_particle(wall_bytes),
            solver_buffers: per_particle(solver.buffer_bytes()),
            pair_cache: per_particle(solver.pair_cache_bytes()),
        }
    };
    let mut peak_split = MemorySplit::default();
    let mut simulated = 0.0;
    let mut step_seconds = Vec::with_capacity(opts.steps);
    let cpu_start = cpu_seconds();
    for _ in 0..opts.steps {
        let start = Instant::now();
        simulated += sim.step(f32::MAX) as f64;
        step_seconds.push(start.elapsed().as_secs_f64());
        let now = split(&sim);
        if now.total() > peak_split.total() {
            peak_split = now;
        }
    }
    let stats = sim.solver.solve_stats().unwrap_or_default();
    let per_step = |after: u64, before: u64| (after - before) as f64 / opts.steps as f64;
    let cpu_per_step = (cpu_seconds() - cpu_start) / opts.steps as f64;
    let mean = step_seconds.iter().sum::<f64>() / opts.steps as f64;
    step_seconds.sort_by(f64::total_cmp);
    let median = step_seconds[opts.steps / 2];
    let steps_peak = if steps_peak_known {
        status_bytes("VmHWM:")
    } else {
        0
    };
    let peak = setup_peak.max(steps_peak).max(status_bytes("VmHWM:"));
    let resident = status_bytes("VmRSS:");
    let walls = &sim.solver.walls;
    let wall_bytes: usize = walls.iter().map(|w| w.boundary.heap_bytes()).sum();
    let wall_voxels: usize = walls.iter().map(|w| w.boundary.voxel_count()).sum();
    let per_byte = |bytes: u64| per_particle(bytes as usize);
    Ok(BenchReport {
        solver: opts.solver.name(),
        particles,
        particle_radius: r,
        time_step: simulated / opts.steps as f64,
        warmup_steps: opts.warmup,
        steps: opts.steps,
        threads: rayon::current_num_threads(),
        particle_steps_per_second: particles as f64 / median,
        seconds_per_step: median,
        mean_seconds_per_step: mean,
        cpu_seconds_per_step: cpu_per_step,
        seconds_per_step_by_phase: sim.solver.timings.per_step(opts.steps),
        density_iterations_per_step: per_step(
            stats.density_iterations,
            stats_before.density_iterations,
        ),
        divergence_iterations_per_step: per_step(
            stats.divergence_iterations,
            stats_before.divergence_iterations,
        ),
        peak_rss_bytes: peak,
        peak_rss_bytes_per_particle: per_byte(peak),
        setup_peak_bytes_per_particle: per_byte(setup_peak),
        steps_peak_bytes_per_particle: per_byte(steps_peak),
        rss_bytes_per_particle: per_byte(resident),
        bytes_per_particle: split(&sim),
        peak_bytes_per_particle: peak_split,
        setup_seconds,
        wall_voxels,
        wall_bytes,
        wall_bytes_per_voxel: wall_bytes as f64 / wall_voxels.max(1) as f64,
        wall_candidate_patterns: walls.iter().map(|w| w.boundary.candidate_patterns()).sum(),
        load_average: load_average(),
    })
}

impl BenchReport {
    /// Human-readable lines for the terminal.
    pub fn print(&self) {
        let p = &self.seconds_per_step_by_phase;
        let total = self.mean_seconds_per_step;
        println!(
            "dam break ({}): {} particles, r = {:.6} m, dt = {:.6} s, {} threads, {} warm-up + {} timed steps",
            self.solver, self.particles, self.particle_radius, self.time_step, self.threads, self.warmup_steps, self.steps
        );
        println!(
            "{:.3e} particle-steps/s; per step {:.3} ms median, {:.3} ms mean, {:.3} ms CPU:",
            self.particle_steps_per_second,
            1e3 * self.seconds_per_step,
            1e3 * total,
            1e3 * self.cpu_seconds_per_step
        );
        for (name, s) in [
            ("neighbour search", p.neighbour_search),
            ("wall query", p.wall_query),
            ("density", p.density),
            ("forces", p.forces),
            ("integration", p.integration),
        ] {
            println!(
                "  {name:<17} {:8.3} ms  {:5.1} %",
                1e3 * s,
                100.0 * s / total
            );
        }
        if self.solver == SolverKind::Dfsph.name() {
            println!(
                "iterations per step: density {:.2}, divergence {:.2}",
                self.density_iterations_per_step, self.divergence_iterations_per_step
            );
        }
        if let Some(stages) = &p.dfsph {
            stages.report_lines().iter().for_each(|l| println!("  {l}"));
        }
        println!(
            "peak RSS {:.1} MB = {:.0} bytes per particle (set-up {:.0}, steps {:.0}), {:.0} after the steps; load {}",
            self.peak_rss_bytes as f64 / 1e6,
            self.peak_rss_bytes_per_particle,
            self.setup_peak_bytes_per_particle,
            self.steps_peak_bytes_per_particle,
            self.rss_bytes_per_particle,
            self.load_average
        );
        for (when, m) in [
            ("after the steps", &self.bytes_per_particle),
            ("at the largest step", &self.peak_bytes_per_particle),
        ] {
            println!(
                "heap bytes per particle {when}: {:.0} = particles {:.0} + neighbour grid {:.0} + walls {:.0} + solver buffers {:.0} (pair cache {:.0})",
                m.total(),
                m.particles,
                m.neighbour_grid,
                m.walls,
                m.solver_buffers,
                m.pair_cache
            );
        }
        println!(
            "walls: {} voxels, {:.1} MB = {:.0} bytes per voxel, {} candidate-list patterns",
            self.wall_voxels,
            self.wall_bytes as f64 / 1e6,
            self.wall_bytes_per_voxel,
            self.wall_candidate_patterns
        );
    }
}
