//! Turns a [`Scene`] into a ready [`Simulation`]: the resolution and parameters, the walls
//! ([`walls`]), the initial fluid lattice, the emitters ([`emitter`]) and the domain, after
//! the scene's size was estimated and checked ([`size`]).

pub mod emitter;
pub mod fluid_mesh;
mod release_memory;
pub mod size;
pub mod walls;

use anyhow::{anyhow, bail, Result};
use glam::{DVec3, Vec3A};

use crate::boundary::{box_corners, Wall};
use crate::pressure::dfsph::Dfsph;
use crate::pressure::wcsph::Wcsph;
use crate::pressure::PressureSolver;
use crate::scene::{Auto, Scene};
use crate::solver::Solver;
use crate::sph::params::{DfsphParams, Params, SolverKind};
use crate::sph::particles::Particles;
use crate::sph::resolution::Resolution;
use emitter::Emitter;
use fluid_mesh::PlacedFluidMesh;

/// Everything needed to run a scene.
pub struct Simulation {
    pub solver: Solver,
    pub resolution: Resolution,
    pub emitters: Vec<Emitter>,
    /// Particles outside this box are removed.
    pub domain: (Vec3A, Vec3A),
    /// Lattice particles dropped at the start because they were inside or too close to a wall.
    pub dropped_at_start: usize,
    /// Particles removed so far because they left `domain`.
    pub removed_outside: usize,
    /// What the set-up corrected and the user should know, one line each.
    pub warnings: Vec<String>,
}

fn v3(a: [f64; 3]) -> DVec3 {
    DVec3::from_array(a)
}

impl Simulation {
    /// The simulation of `scene`, ready for its first step; the memory the set-up used and
    /// freed is given back to the system.
    pub fn from_scene(scene: &Scene) -> Result<Simulation> {
        let simulation = Self::assemble(scene);
        release_memory::release_freed_memory();
        simulation
    }

    fn assemble(scene: &Scene) -> Result<Simulation> {
        let sim = &scene.simulation;
        let res = Resolution::new(sim.particle_radius);
        // Walls first: the fluid lattice is cut against them.
        let mut warnings = Vec::new();
        let placed = walls::place_walls(scene, &res, &mut warnings)?;
        let fluid_meshes = fluid_mesh::place_fluid_meshes(scene)?;
        check_sizes(scene, &res, sim.duration, &placed, &fluid_meshes)?;
        let walls = walls::build_walls(scene, placed, &res)?;
        let wall_gap = match sim.wall_gap {
            Auto::Auto => sim.solver.default_wall_gap() * res.radius,
            Auto::Value(g) => g,
        };
        let mut fluid = StartFluid::new(&walls, wall_gap as f32, scene.fluid.density as f32);
        fill_blocks(scene, &res, &mut fluid)?;
        fluid_mesh::fill_meshes(&fluid_meshes, &res, &mut fluid, &mut warnings)?;
        let StartFluid {
            particles, drops, ..
        } = fluid;
        let bounds = scene_bounds(scene, &walls, &fluid_meshes);
        let domain = match &sim.domain {
            Some(d) => (v3(d.min).as_vec3a(), v3(d.max).as_vec3a()),
            None => {
                let (lo, hi) = bounds;
                let grow = (hi - lo) * 0.5 + DVec3::splat(res.h);
                ((lo - grow).as_vec3a(), (hi + grow).as_vec3a())
            }
        };
        check_fluid_left(
            scene,
            &particles,
            &drops,
            &walls,
            domain,
            wall_gap,
            &mut warnings,
        )?;
        let sound_speed = match scene.fluid.speed_of_sound {
            Auto::Value(c) => c,
            Auto::Auto => auto_sound_speed(scene, &walls, &fluid_meshes, bounds, res.h),
        };
        let params = make_params(scene, &res, sound_speed, wall_gap);
        let pressure_solver: Box<dyn PressureSolver> = match sim.solver {
            SolverKind::Wcsph => Box::new(Wcsph::default()),
            SolverKind::Dfsph => Box::new(Dfsph::default()),
        };
        let emitters: Vec<Emitter> = scene
            .emitter
            .iter()
            .map(|e| Emitter::new(e, &res))
            .collect();
        for (i, e) in emitters.iter().enumerate() {
            e.check_placement(&format!("emitter[{i}]"), &walls, domain)
                .map_err(|e| anyhow!(e))?;
        }
        Ok(Simulation {
            solver: Solver::new(params, particles, walls, pressure_solver),
            resolution: res,
            emitters,
            domain,
            dropped_at_start: drops.by_wall.iter().sum(),
            removed_outside: 0,
            warnings,
        })
    }

    /// The size estimate of `scene` run for `duration` (the `--duration` override, or
    /// `scene.simulation.duration`): loads and places the walls' meshes, allocates nothing
    /// else. [`Simulation::from_scene`] checks the same estimate (at the scene's duration).
    pub fn estimate_size(scene: &Scene, duration: f64) -> Result<size::SizeEstimate> {
        let res = Resolution::new(scene.simulation.particle_radius);
        let placed = walls::place_walls(scene, &res, &mut Vec::new())?;
        let fluid_meshes = fluid_mesh::place_fluid_meshes(scene)?;
        let sizes = wall_sizes(scene, &placed);
        Ok(size::SizeEstimate::new(
            scene,
            &res,
            duration,
            &sizes,
            &mesh_refs(&fluid_meshes),
        ))
    }

    /// Refuses `scene` run for `duration` where its size estimate exceeds a limit of
    /// docs/scene.md ("Size limits") or the available memory; for a `--duration` that differs
    /// from the scene's, which [`Simulation::from_scene`] checks.
    pub fn check_size(scene: &Scene, duration: f64) -> Result<()> {
        let res = Resolution::new(scene.simulation.particle_radius);
        let placed = walls::place_walls(scene, &res, &mut Vec::new())?;
        let fluid_meshes = fluid_mesh::place_fluid_meshes(scene)?;
        check_sizes(scene, &res, duration, &placed, &fluid_meshes)
    }

    /// Whether the run has lost all its fluid: no particle left, some removed for leaving the
    /// domain, and no emitter that will add more (one is due while `time` < its `end`). Returns
    /// the one-line report, None while there is fluid (or more to come). The run loop checks it
    /// after each step (or frame) and stops with it: the rest of such a run is empty frames.
    pub fn fluid_lost(&self) -> Option<String> {
        let t = self.solver.time;
        if !self.solver.particles.is_empty()
            || self.removed_outside == 0
            || self.emitters.iter().any(|e| t < e.end)
        {
            return None;
        }
        let (lo, hi) = self.domain;
        Some(format!(
            "all fluid is gone at t = {t:.4} s: {} particles left simulation.domain ({:?} .. {:?}) \
             and no emitter adds more (a blow-up, or fluid flowing out of an open wall)",
            self.removed_outside,
            lo.to_array(),
            hi.to_array()
        ))
    }

    /// One solver step of at most `max_dt`, then emission and removal of escaped particles,
    /// on one of rayon's threads: called from outside the pool, each of the step's ~40
    /// parallel loops would wake a worker and wait for it (docs/performance.md, "The step
    /// inside the pool"). Returns the step taken.
    pub fn step(&mut self, max_dt: f32) -> f32 {
        rayon::scope(|_| self.step_here(max_dt))
    }

    fn step_here(&mut self, max_dt: f32) -> f32 {
        let dt = self.solver.step(max_dt);
        let t = self.solver.time;
        for e in &mut self.emitters {
            e.emit(&mut self.solver, t, dt);
        }
        let (lo, hi) = self.domain;
        let pos = &self.solver.particles.pos;
        if pos.iter().any(|p| p.cmplt(lo).any() || p.cmpgt(hi).any()) {
            let inside: Vec<bool> = pos
                .iter()
                .map(|p| p.cmpge(lo).all() && p.cmple(hi).all())
                .collect();
            self.solver.particles.retain(|i| inside[i]);
            self.removed_outside += inside.iter().filter(|&&k| !k).count();
        }
        dt
    }
}

/// The solver's constants from the scene, its resolution, the speed of sound and the gap.
fn make_params(scene: &Scene, res: &Resolution, sound_speed: f64, wall_gap: f64) -> Params {
    let sim = &scene.simulation;
    Params {
        radius: res.radius as f32,
        h: res.h as f32,
        mass: res.particle_mass(scene.fluid.density, sim.density_kernel) as f32,
        rho0: scene.fluid.density as f32,
        mu: scene.fluid.viscosity as f32,
        sound_speed: sound_speed as f32,
        gravity: v3(sim.gravity).as_vec3a(),
        cfl: match sim.cfl {
            Auto::Auto => sim.solver.default_cfl(),
            Auto::Value(c) => c,
        } as f32,
        fixed_dt: match sim.time_step {
            Auto::Auto => None,
            Auto::Value(dt) => Some(dt as f32),
        },
        wall_gap: wall_gap as f32,
        artificial_viscosity: scene.fluid.artificial_viscosity as f32,
        pressure_terms: scene.fluid.pressure_terms,
        wall_density: sim.wall_density,
        density_kernel: sim.density_kernel,
        wall_contact: sim.solver == SolverKind::Dfsph,
        dfsph: DfsphParams {
            max_density_error: sim.max_density_error as f32,
            peak_density_error: sim.peak_density_error as f32,
            max_divergence_error: sim.max_divergence_error as f32,
            min_iterations: sim.min_iterations,
            density_warm_start: sim.density_warm_start,
            settle_start: sim.settle_start,
            max_iterations: sim.max_iterations,
            max_time_step: sim.max_time_step as f32,
            pair_cache_bytes: match sim.pair_cache_mb {
                Auto::Auto => None,
                Auto::Value(mb) => Some((mb * (1u64 << 20) as f64) as usize),
            },
        },
    }
}

/// Lattice sites of the fluid blocks and meshes and where they went.
struct Drops {
    /// Sites of all blocks' lattices and of all meshes' insides.
    sites: usize,
    /// Sites dropped by each wall (the first that blocks a site counts it).
    by_wall: Vec<usize>,
}

/// The start fluid while it is filled: each lattice site is cut against the walls, once, the
/// same way for blocks and meshes.
struct StartFluid<'a> {
    walls: &'a [Wall],
    /// The walls' start gap (half of `wall_gap`, see [`Wall::blocks_start`]).
    gap: f32,
    rho0: f32,
    particles: Particles,
    drops: Drops,
}

impl<'a> StartFluid<'a> {
    fn new(walls: &'a [Wall], gap: f32, rho0: f32) -> Self {
        StartFluid {
            walls,
            gap,
            rho0,
            particles: Particles::default(),
            drops: Drops {
                sites: 0,
                by_wall: vec![0; walls.len()],
            },
        }
    }

    /// Adds a particle at site `p` with velocity `v` unless a wall blocks the site
    /// ([`Wall::blocks_start`]); returns that wall's index, which is counted as its drop.
    fn add(&mut self, p: DVec3, v: DVec3) -> Option<usize> {
        let p = p.as_vec3a();
        self.drops.sites += 1;
        match self.walls.iter().position(|w| w.blocks_start(p, self.gap)) {
            Some(j) => {
                self.drops.by_wall[j] += 1;
                Some(j)
            }
            None => {
                self.particles.push(p, v.as_vec3a(), self.rho0);
                None
            }
        }
    }
}

/// The fluid blocks' lattices (centres at min + r + 2r i) into `fluid`.
fn fill_blocks(scene: &Scene, res: &Resolution, fluid: &mut StartFluid) -> Result<()> {
    let (r, spacing) = (res.radius, res.spacing);
    for b in &scene.fluid_block {
        let (lo, hi) = (v3(b.min), v3(b.max));
        let n = ((hi - lo) / spacing + 1e-6).floor().as_uvec3();
        if n.x == 0 || n.y == 0 || n.z == 0 {
            bail!(
                "a fluid_block ({:?} .. {:?}) is thinner than one particle spacing 2r = {spacing}",
                b.min,
                b.max
            );
        }
        for k in 0..n.z {
            for j in 0..n.y {
                for i in 0..n.x {
                    let p =
                        lo + DVec3::splat(r) + DVec3::new(i as f64, j as f64, k as f64) * spacing;
                    fluid.add(p, v3(b.velocity));
                }
            }
        }
    }
    Ok(())
}

/// `wall[i] (label)`, or the label alone where it already starts with `wall[i]` (box walls).
fn wall_name(i: usize, label: &str) -> String {
    let key = format!("wall[{i}]");
    if label.starts_with(&key) {
        label.to_string()
    } else {
        format!("{key} ({label})")
    }
}

/// Refuses a run that would start without fluid: every lattice site dropped by the walls or
/// outside the domain, and no emitter to bring more. The error says how many sites there
/// were and who took them; a partial loss to the domain is a warning.
fn check_fluid_left(
    scene: &Scene,
    particles: &Particles,
    drops: &Drops,
    walls: &[Wall],
    (lo, hi): (Vec3A, Vec3A),
    wall_gap: f64,
    warnings: &mut Vec<String>,
) -> Result<()> {
    let outside = particles
        .pos
        .iter()
        .filter(|p| p.cmplt(lo).any() || p.cmpgt(hi).any())
        .count();
    let domain = format!(
        "simulation.domain ({:?} .. {:?})",
        lo.to_array(),
        hi.to_array()
    );
    if particles.len() > outside {
        if outside > 0 {
            warnings.push(format!(
                "{outside} of the {} fluid particles start outside {domain}; they are removed \
                 at the first step",
                particles.len()
            ));
        }
        return Ok(());
    }
    let mut why: Vec<String> = drops
        .by_wall
        .iter()
        .zip(walls)
        .enumerate()
        .filter(|(_, (&n, _))| n > 0)
        .map(|(j, (&n, w))| format!("{n} by {}", wall_name(j, &w.label)))
        .collect();
    if outside > 0 {
        why.push(format!("{outside} lie outside {domain}"));
    }
    let message = format!(
        "of the {} lattice sites of the fluid blocks and meshes, none is left: {} (a wall drops a site \
         inside its material or within its start gap, half of simulation.wall_gap = {wall_gap} m, \
         2.3 r for boundary = \"particles\"); move the blocks into the fluid's side of the walls \
         and the domain",
        drops.sites,
        why.join(", ")
    );
    if !scene.emitter.is_empty() {
        // the jets bring the fluid
        if drops.sites > 0 {
            warnings.push(message);
        }
        return Ok(());
    }
    bail!("no fluid to simulate: {message}")
}

/// Estimates the scene's size from its numbers and placed meshes ([`size`]) and refuses it,
/// before anything big is allocated, when it is above a limit or the available memory.
fn check_sizes(
    scene: &Scene,
    res: &Resolution,
    duration: f64,
    placed: &[walls::PlacedWall],
    fluid_meshes: &[PlacedFluidMesh],
) -> Result<()> {
    let sizes = wall_sizes(scene, placed);
    size::SizeEstimate::new(scene, res, duration, &sizes, &mesh_refs(fluid_meshes))
        .check(scene, &sizes, size::available_memory())
        .map_err(|e| anyhow!(e))
}

/// The placed fluid meshes' geometry, as the size estimate takes it.
fn mesh_refs(fluid_meshes: &[PlacedFluidMesh]) -> Vec<&crate::wall::TriMesh> {
    fluid_meshes.iter().map(|m| &m.mesh).collect()
}

/// What the size estimate needs of each placed wall.
fn wall_sizes<'a>(scene: &Scene, placed: &'a [walls::PlacedWall]) -> Vec<size::WallSize<'a>> {
    placed
        .iter()
        .zip(&scene.wall)
        .enumerate()
        .map(|(index, (p, w))| size::WallSize {
            index,
            label: &p.label,
            mesh: &p.mesh,
            voxel_size: p.voxel_size,
            particles: w.boundary == crate::boundary::BoundaryMethod::Particles,
        })
        .collect()
}

/// Bounds of everything in the scene: walls over their motion, fluid blocks and meshes, emitters.
fn scene_bounds(scene: &Scene, walls: &[Wall], fluid_meshes: &[PlacedFluidMesh]) -> (DVec3, DVec3) {
    let mut lo = DVec3::splat(f64::MAX);
    let mut hi = DVec3::splat(f64::MIN);
    for w in walls {
        let (a, b) = w.swept_bounds(scene.simulation.duration);
        lo = lo.min(a);
        hi = hi.max(b);
    }
    for b in &scene.fluid_block {
        lo = lo.min(v3(b.min));
        hi = hi.max(v3(b.max));
    }
    for m in fluid_meshes {
        let (a, b) = m.mesh.bounds();
        lo = lo.min(a);
        hi = hi.max(b);
    }
    for e in &scene.emitter {
        lo = lo.min(v3(e.position) - e.radius);
        hi = hi.max(v3(e.position) + e.radius);
    }
    (lo, hi)
}

/// docs/method.md (M11): 10x the fastest speed expected: free fall over the scene's height
/// along gravity, initial block and mesh velocities, jet speeds and wall speeds (density
/// errors ~1 %).
fn auto_sound_speed(
    scene: &Scene,
    walls: &[Wall],
    fluid_meshes: &[PlacedFluidMesh],
    (lo, hi): (DVec3, DVec3),
    h: f64,
) -> f64 {
    let gravity = v3(scene.simulation.gravity);
    let g = gravity.length();
    let down = if g > 0.0 { gravity / g } else { DVec3::NEG_Z };
    let fluid_top = scene
        .fluid_block
        .iter()
        .flat_map(|b| box_corners(v3(b.min), v3(b.max)))
        .chain(
            fluid_meshes
                .iter()
                .flat_map(|m| m.mesh.vertices.iter().copied()),
        )
        .chain(scene.emitter.iter().map(|e| v3(e.position)))
        .map(|p| -p.dot(down))
        .fold(f64::MIN, f64::max);
    let bottom = box_corners(lo, hi)
        .map(|p| -p.dot(down))
        .fold(f64::MAX, f64::min);
    let fall = (2.0 * g * (fluid_top - bottom).max(h)).sqrt();
    let v_block = scene
        .fluid_block
        .iter()
        .map(|b| v3(b.velocity).length())
        .chain(fluid_meshes.iter().map(|m| m.velocity.length()))
        .fold(0.0, f64::max);
    let v_jet = scene.emitter.iter().map(|e| e.speed).fold(0.0, f64::max);
    let v_wall = walls
        .iter()
        .map(|w| w.max_speed(scene.simulation.duration))
        .fold(0.0, f64::max);
    10.0 * fall.max(v_block).max(v_jet).max(v_wall).max(0.1)
}
