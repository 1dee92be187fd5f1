//! The `polywall` command line.

use std::path::PathBuf;
use std::process::ExitCode;

use std::sync::atomic::AtomicBool;
use std::sync::Arc;

use anyhow::{Context, Result};
use clap::{Parser, Subcommand};
use signal_hook::consts::{SIGINT, SIGTERM};
use signal_hook::flag;

use polywall::bench::{run_bench, BenchOptions, BenchReport};
use polywall::experiment::{run_experiment, Experiment};
use polywall::output::run_record::RunStatus;
use polywall::output::run_surfaces::{surface_run, SurfaceSelection};
use polywall::output::up_axis::UpAxis;
use polywall::render::{render_run_as, FluidStyle, FrameSelection, View};
use polywall::run::{run, RunOptions};
use polywall::scene::Scene;
use polywall::sph::kernels::DensityKernel;
use polywall::sph::params::SolverKind;
use polywall::time_to_solution::{
    run_time_to_solution, TimeToSolutionOptions, TimeToSolutionReport,
};
use polywall::world::Simulation;

#[derive(Parser)]
#[command(
    name = "polywall",
    version,
    about = "SPH fluids with reconstructed polygon walls"
)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(clap::Args)]
struct RunArgs {
    /// Scene file (.toml, or .json with the same structure).
    scene: PathBuf,
    /// Output directory (default: the scene's [output] dir, relative to the scene file).
    #[arg(long)]
    out: Option<PathBuf>,
    /// Simulated seconds (overrides [simulation] duration).
    #[arg(long)]
    duration: Option<f64>,
    /// Worker threads, 0 = all cores (overrides [simulation] threads).
    #[arg(long)]
    threads: Option<usize>,
    /// No progress display.
    #[arg(long)]
    quiet: bool,
    /// Replace another run's output in the output directory.
    #[arg(long, conflicts_with = "resume")]
    overwrite: bool,
    /// Continue the interrupted run in the output directory from its last checkpoint.
    #[arg(long)]
    resume: bool,
}

#[derive(Subcommand)]
enum Command {
    /// Simulate a scene: writes DIR/frames/frame_NNNNN.ply (and the other formats of
    /// [output]), DIR/walls.json, DIR/summary.json and DIR/run.json.
    Run(RunArgs),
    /// Time the peer's dam break (tank 4 x 3 x 1.5 m, WCSPH at a fixed dt or DFSPH) after
    /// warm-up steps, or with --time-to-solution run it for --duration seconds with CFL steps.
    Bench {
        /// Fluid particles (the nearest cube n^3; 27,000 is the peer's r = 0.02 m case).
        #[arg(long, default_value_t = 27_000)]
        particles: usize,
        /// Timed steps.
        #[arg(long, default_value_t = 100)]
        steps: usize,
        /// Untimed steps before the timed ones.
        #[arg(long, default_value_t = 50)]
        warmup: usize,
        /// Fixed time step in seconds (default: 0.5 ms x r / 0.02 m).
        #[arg(long)]
        dt: Option<f64>,
        /// Worker threads, 0 = all cores.
        #[arg(long, default_value_t = 0)]
        threads: usize,
        /// Print the report as one JSON object.
        #[arg(long)]
        json: bool,
        /// The pressure solver: wcsph (fixed step) or dfsph (its CFL rule unless --dt is
        /// given). Default: wcsph, with --time-to-solution dfsph.
        #[arg(long, value_enum)]
        solver: Option<SolverKind>,
        /// DFSPH: most MiB its cache of neighbour pairs takes ([simulation] pair_cache_mb).
        #[arg(long)]
        pair_cache_mb: Option<f64>,
        /// Run --duration simulated seconds with CFL steps and report wall time, steps, solver
        /// iterations, mean compression and max density error (--steps, --warmup, --dt unused).
        #[arg(long)]
        time_to_solution: bool,
        /// With --time-to-solution: simulated seconds.
        #[arg(long, default_value_t = 1.0)]
        duration: f64,
        /// With --time-to-solution: CFL number (default: the solver's, docs/scene.md).
        #[arg(long)]
        cfl: Option<f64>,
        /// With --time-to-solution: the density kernel ([simulation] density_kernel; default
        /// poly6).
        #[arg(long, value_enum, requires = "time_to_solution")]
        density_kernel: Option<DensityKernel>,
        /// With --time-to-solution: whether DFSPH's density solve is warm-started ([simulation]
        /// density_warm_start; default true).
        #[arg(long, requires = "time_to_solution")]
        density_warm_start: Option<bool>,
        /// With --time-to-solution: DFSPH's stopping tolerance on the mean compression, a
        /// fraction ([simulation] max_density_error; default 0.0005 = 0.05 %).
        #[arg(long, requires = "time_to_solution")]
        max_density_error: Option<f64>,
        /// With --time-to-solution: DFSPH's stopping tolerance on the largest compression, a
        /// fraction ([simulation] peak_density_error; default 0.01 = 1 %).
        #[arg(long, requires = "time_to_solution")]
        peak_density_error: Option<f64>,
        /// With --time-to-solution: moves every start position by a pseudo-random offset of
        /// up to r / 1000 per coordinate from this seed, one draw of an ensemble of
        /// trajectories (the largest density error follows the trajectory).
        #[arg(long, requires = "time_to_solution")]
        start_jitter_seed: Option<u64>,
    },
    /// Draw PNG pictures of a run's frames: DIR/render/<view>_NNNNN.png (default: the last frame).
    Render {
        /// A run's output directory (with frames/, walls/ and walls.json).
        run_dir: PathBuf,
        /// The frame to draw.
        #[arg(long, conflicts_with = "all")]
        frame: Option<usize>,
        /// Draw every frame.
        #[arg(long)]
        all: bool,
        #[arg(long, value_enum, default_value = "side")]
        view: View,
        /// Where the PNGs go (default: RUN_DIR/render).
        #[arg(long)]
        out: Option<PathBuf>,
        /// Draw the fluid's surface (reconstructed from each frame's particles as `polywall
        /// surface` does) instead of the particles: <view>_surface_NNNNN.png.
        #[arg(long)]
        surface: bool,
    },
    /// Reconstruct the fluid's surface from a run's PLY frames (splashsurf), with the velocity
    /// on its vertices: DIR/surface_NNNNN.{vtu,obj,ply} and DIR/surface.pvd.
    Surface {
        /// A run's output directory (with frames/ and summary.json).
        run_dir: PathBuf,
        /// The frame to rebuild (default: the last).
        #[arg(long, conflicts_with = "all")]
        frame: Option<usize>,
        /// Rebuild every frame.
        #[arg(long)]
        all: bool,
        /// Up axis of the files written: z (as simulated) or y (Blender, Houdini).
        #[arg(long, default_value = "z")]
        up: UpAxis,
        /// Where the meshes go (default: RUN_DIR/surface).
        #[arg(long)]
        out: Option<PathBuf>,
    },
    /// Run an experiment with both wall models and write OUT/report.md with tables and figures.
    Experiment {
        #[arg(value_enum)]
        name: Experiment,
        /// Output directory (default: experiments/<name>).
        #[arg(long)]
        out: Option<PathBuf>,
    },
}

/// `--solver`: a pressure solver by its scene-file name.
fn main() -> ExitCode {
    match real_main() {
        Ok(code) => code,
        Err(e) => {
            // One line: the chain of causes, outermost first.
            let msg: Vec<String> = e.chain().map(|c| c.to_string()).collect();
            eprintln!("error: {}", msg.join(": "));
            ExitCode::FAILURE
        }
    }
}

/// A benchmark's report as one JSON object or as lines for the terminal.
fn print_report<R: serde::Serialize>(report: &R, json: bool, print: fn(&R)) -> Result<ExitCode> {
    if json {
        println!("{}", serde_json::to_string(report)?);
    } else {
        print(report);
    }
    Ok(ExitCode::SUCCESS)
}

fn real_main() -> Result<ExitCode> {
    match Cli::parse().command {
        Command::Run(args) => run_scene(&args),
        Command::Bench {
            particles,
            steps,
            warmup,
            dt,
            threads,
            json,
            solver,
            pair_cache_mb,
            time_to_solution,
            duration,
            cfl,
            density_kernel,
            density_warm_start,
            max_density_error,
            peak_density_error,
            start_jitter_seed,
        } => {
            init_threads(threads)?;
            if time_to_solution {
                let options = TimeToSolutionOptions {
                    particles,
                    solver: solver.unwrap_or(SolverKind::Dfsph),
                    density_kernel: density_kernel.unwrap_or_default(),
                    density_warm_start,
                    duration,
                    cfl,
                    max_density_error,
                    peak_density_error,
                    pair_cache_mb,
                    start_jitter_seed,
                };
                let report = run_time_to_solution(&options)?;
                return print_report(&report, json, TimeToSolutionReport::print);
            }
            let report = run_bench(&BenchOptions {
                particles,
                steps,
                warmup,
                dt,
                solver: solver.unwrap_or(SolverKind::Wcsph),
                pair_cache_mb,
            })?;
            print_report(&report, json, BenchReport::print)
        }
        Command::Render {
            run_dir,
            frame,
            all,
            view,
            out,
            surface,
        } => {
            let selection = match (frame, all) {
                (Some(n), _) => FrameSelection::One(n),
                (None, true) => FrameSelection::All,
                (None, false) => FrameSelection::Last,
            };
            let out = out.unwrap_or_else(|| run_dir.join("render"));
            let style = if surface {
                FluidStyle::Surface
            } else {
                FluidStyle::Particles
            };
            let written = render_run_as(&run_dir, selection, view, style, &out)?;
            println!("{} image(s) in {}", written.len(), out.display());
            Ok(ExitCode::SUCCESS)
        }
        Command::Surface {
            run_dir,
            frame,
            all,
            up,
            out,
        } => {
            let out = out.unwrap_or_else(|| run_dir.join("surface"));
            let selection = SurfaceSelection { frame, all };
            for s in surface_run(&run_dir, &selection, &out, up)? {
                let files: Vec<String> = s.files.iter().map(|f| f.display().to_string()).collect();
                println!(
                    "frame {} (t = {:.4} s): {} vertices, {} triangles -> {}",
                    s.frame,
                    s.time,
                    s.vertices,
                    s.triangles,
                    files.join(", ")
                );
            }
            Ok(ExitCode::SUCCESS)
        }
        Command::Experiment { name, out } => {
            let out = out.unwrap_or_else(|| {
                let value = clap::ValueEnum::to_possible_value(&name).expect("no skipped variants");
                PathBuf::from("experiments").join(value.get_name())
            });
            let report = run_experiment(name, &out)?;
            println!("report: {}", report.display());
            Ok(ExitCode::SUCCESS)
        }
    }
}

/// `polywall run`: loads, checks and simulates a scene, with a line before and after; exits
/// 130 when SIGINT or SIGTERM stopped it (after its current frame).
fn run_scene(args: &RunArgs) -> Result<ExitCode> {
    let mut scene = Scene::load(&args.scene)?;
    if let Some(d) = args.duration {
        anyhow::ensure!(
            d.is_finite() && d >= 0.0,
            "--duration must be a number >= 0, got {d}"
        );
        // the size checks, the auto domain and the walls' sweep follow the run's duration
        scene.simulation.duration = d;
    }
    init_threads(args.threads.unwrap_or(scene.simulation.threads))?;
    let out_dir = args
        .out
        .clone()
        .unwrap_or_else(|| scene.resolve(&scene.output.dir));
    let mut sim = Simulation::from_scene(&scene)?;
    let stop = Arc::new(AtomicBool::new(false));
    for signal in [SIGINT, SIGTERM] {
        // a second signal ends the process at once
        flag::register_conditional_shutdown(signal, 130, Arc::clone(&stop))?;
        flag::register(signal, Arc::clone(&stop))?;
    }
    let opts = RunOptions {
        duration: args.duration.unwrap_or(scene.simulation.duration),
        progress: !args.quiet,
        overwrite: args.overwrite,
        resume: args.resume,
        stop: Some(stop),
        ..RunOptions::for_scene(&scene, &out_dir)
    };
    for w in &sim.warnings {
        eprintln!("warning: {w}");
    }
    if !args.quiet {
        eprintln!(
            "{} particles ({} dropped inside or against walls), h = {} m, c = {:.1} m/s, {} wall(s), {} thread(s)",
            sim.solver.particles.len(),
            sim.dropped_at_start,
            sim.solver.params.h,
            sim.solver.params.sound_speed,
            sim.solver.walls.len(),
            rayon::current_num_threads()
        );
    }
    let summary = run(&mut sim, &opts)?;
    println!(
        "{} steps, {:.3} s simulated in {:.1} s ({:.3e} particle-steps/s); max density error {:.2} %, mean {:.3} %; {} particles inside walls; output in {}",
        summary.steps,
        summary.simulated_time,
        summary.wall_seconds,
        summary.particle_steps_per_second,
        100.0 * summary.max_density_error,
        100.0 * summary.mean_density_error,
        summary.particles_inside_walls,
        out_dir.display()
    );
    if summary.status == RunStatus::Interrupted {
        eprintln!(
            "interrupted at t = {:.4} s; continue with --resume (from the last checkpoint)",
            summary.simulated_time
        );
        return Ok(ExitCode::from(130));
    }
    Ok(ExitCode::SUCCESS)
}

/// Starts the worker pool: 0 = all cores; more threads than cores only add contention
/// (`--threads 10000` did not finish a 0.05 s run in 30 s), so they are clamped, with a note.
fn init_threads(threads: usize) -> Result<()> {
    let cores = std::thread::available_parallelism().map_or(1, |n| n.get());
    let threads = if threads > cores {
        eprintln!("note: {threads} threads requested, {cores} available; using {cores}");
        cores
    } else {
        threads
    };
    rayon::ThreadPoolBuilder::new()
        .num_threads(threads)
        .build_global()
        .context("cannot start the thread pool")
}
