//! Turns a [`Scene`] into a ready [`Simulation`]: the resolution and parameters, the walls
//! ([`walls`]), the initial fluid lattice, the emitters ([`emitter`]) and the domain.

pub mod emitter;
pub mod walls;

use anyhow::{bail, Result};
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
    pub fn from_scene(scene: &Scene) -> Result<Simulation> {
        let sim = &scene.simulation;
        let res = Resolution::new(sim.particle_radius, scene.fluid.density);
        // Walls first: the fluid lattice is cut against them.
        let mut warnings = Vec::new();
        let walls = walls::build_walls(scene, &res, &mut warnings)?;
        let wall_gap = match sim.wall_gap {
            // r: particle centres half a spacing from the wall, as in the lattice itself
            Auto::Auto => res.radius,
            Auto::Value(g) => g,
        };
        let (particles, dropped) = fill_blocks(scene, &walls, wall_gap as f32, &res)?;
        let bounds = scene_bounds(scene, &walls);
        let domain = match &sim.domain {
            Some(d) => (v3(d.min).as_vec3a(), v3(d.max).as_vec3a()),
            None => {
                let (lo, hi) = bounds;
                let grow = (hi - lo) * 0.5 + DVec3::splat(res.h);
                ((lo - grow).as_vec3a(), (hi + grow).as_vec3a())
            }
        };
        let sound_speed = match scene.fluid.speed_of_sound {
            Auto::Value(c) => c,
            Auto::Auto => auto_sound_speed(scene, &walls, bounds, res.h),
        };
        let params = Params {
            radius: res.radius as f32,
            h: res.h as f32,
            mass: res.mass as f32,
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
            dfsph: DfsphParams {
                max_density_error: sim.max_density_error as f32,
                max_divergence_error: sim.max_divergence_error as f32,
                min_iterations: sim.min_iterations,
                max_iterations: sim.max_iterations,
                max_time_step: sim.max_time_step as f32,
            },
        };
        let pressure_solver: Box<dyn PressureSolver> = match sim.solver {
            SolverKind::Wcsph => Box::new(Wcsph::default()),
            SolverKind::Dfsph => Box::new(Dfsph::default()),
        };
        let emitters = scene
            .emitter
            .iter()
            .map(|e| Emitter::new(e, &res))
            .collect();
        Ok(Simulation {
            solver: Solver::new(params, particles, walls, pressure_solver),
            resolution: res,
            emitters,
            domain,
            dropped_at_start: dropped,
            removed_outside: 0,
            warnings,
        })
    }

    /// One solver step of at most `max_dt`, then emission and removal of escaped particles.
    /// Returns the step taken.
    pub fn step(&mut self, max_dt: f32) -> f32 {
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

/// The fluid blocks' lattices (centres at min + r + 2r i), less the sites a wall blocks
/// ([`Wall::blocks_start`]); returns the particles and how many sites were dropped.
fn fill_blocks(
    scene: &Scene,
    walls: &[Wall],
    gap: f32,
    res: &Resolution,
) -> Result<(Particles, usize)> {
    let (r, spacing) = (res.radius, res.spacing);
    let rho0 = scene.fluid.density as f32;
    let mut particles = Particles::default();
    let mut dropped = 0;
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
                    let p = p.as_vec3a();
                    if walls.iter().any(|w| w.blocks_start(p, gap)) {
                        dropped += 1;
                        continue;
                    }
                    particles.push(p, v3(b.velocity).as_vec3a(), rho0);
                }
            }
        }
    }
    Ok((particles, dropped))
}

/// Bounds of everything in the scene: walls over their motion, fluid blocks, emitters.
fn scene_bounds(scene: &Scene, walls: &[Wall]) -> (DVec3, DVec3) {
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
    for e in &scene.emitter {
        lo = lo.min(v3(e.position) - e.radius);
        hi = hi.max(v3(e.position) + e.radius);
    }
    (lo, hi)
}

/// docs/method.md (M11): 10x the fastest speed expected: free fall over the scene's height
/// along gravity, initial block velocities, jet speeds and wall speeds (density errors ~1 %).
fn auto_sound_speed(scene: &Scene, walls: &[Wall], (lo, hi): (DVec3, DVec3), h: f64) -> f64 {
    let gravity = v3(scene.simulation.gravity);
    let g = gravity.length();
    let down = if g > 0.0 { gravity / g } else { DVec3::NEG_Z };
    let fluid_top = scene
        .fluid_block
        .iter()
        .flat_map(|b| box_corners(v3(b.min), v3(b.max)))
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
        .fold(0.0, f64::max);
    let v_jet = scene.emitter.iter().map(|e| e.speed).fold(0.0, f64::max);
    let v_wall = walls
        .iter()
        .map(|w| w.max_speed(scene.simulation.duration))
        .fold(0.0, f64::max);
    10.0 * fall.max(v_block).max(v_jet).max(v_wall).max(0.1)
}
