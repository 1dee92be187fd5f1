//! Turns a [`Scene`] into a ready [`Solver`]: particle parameters, wall meshes and their discrete
//! boundaries, the initial fluid lattice, emitters and the simulation domain.

use anyhow::{bail, Result};
use glam::{DVec3, Vec3A};

use crate::kernels::Kernels;
use crate::motion::{rotation_from_deg, Keyframe, Motion};
use crate::particle_wall::ParticleWall;
use crate::scene::{
    Auto, BoundarySpec, KindSpec, MotionSpec, PressureTermsSpec, Scene, SlipSpec, WallDensitySpec,
};
use crate::solver::{Params, Particles, PressureTerms, Slip, Solver, SolverWall};
use crate::wall::inside::InsideTest;
use crate::wall::{DiscreteBoundary, TriMesh, WallKind};

/// A wall as loaded: the world-space mesh at t = 0 (as written in the scene, before any
/// inversion and before any motion), what the solver made of it, and how it moves. Tests and
/// renders use `mesh`, moved by `motion`, as the independent reference.
#[derive(Clone, Debug)]
pub struct WallInfo {
    pub label: String,
    pub mesh: TriMesh,
    pub kind: WallKind,
    /// The particle-wall baseline (`boundary = "particles"`) rather than the reconstructed wall.
    pub particle_boundary: bool,
    pub motion: Motion,
    /// Exact inside test of `mesh` (body frame), for dropping lattice particles and for the
    /// independent count of particles inside walls.
    pub inside: InsideTest,
}

/// A round jet of fresh particles (SPEC sec. 11 `[[emitter]]`).
#[derive(Clone, Debug)]
pub struct Emitter {
    pub position: Vec3A,
    pub direction: Vec3A,
    pub speed: f32,
    pub start: f64,
    pub end: f64,
    /// Lattice points of the jet's disk (spacing 2r), relative to `position`.
    disk: Vec<Vec3A>,
    /// Distance the last emitted layer has travelled since it was emitted.
    travelled: f32,
}

impl Emitter {
    /// Emits the layers due after a step of `dt` ending at `time`.
    pub fn emit(&mut self, solver: &mut Solver, time: f64, dt: f32) -> usize {
        if time < self.start || time - dt as f64 >= self.end {
            return 0;
        }
        let spacing = 2.0 * solver.params.radius;
        self.travelled += self.speed * dt;
        let mut emitted = 0;
        while self.travelled >= spacing {
            self.travelled -= spacing;
            // the layer has already moved `travelled` since it should have been emitted
            let base = self.position + self.direction * self.travelled;
            for &q in &self.disk {
                solver.add_particle(base + q, self.direction * self.speed);
            }
            emitted += self.disk.len();
        }
        emitted
    }
}

/// Everything needed to run a scene.
pub struct Simulation {
    pub solver: Solver,
    pub emitters: Vec<Emitter>,
    pub walls: Vec<WallInfo>,
    /// Particles outside this box are removed.
    pub domain: (Vec3A, Vec3A),
    /// Lattice particles dropped at the start because they were inside or too close to a wall.
    pub dropped_at_start: usize,
    /// Particles removed so far because they left `domain`.
    pub removed_outside: usize,
}

fn v3(a: [f64; 3]) -> DVec3 {
    DVec3::from_array(a)
}

fn v3a(a: [f64; 3]) -> Vec3A {
    Vec3A::new(a[0] as f32, a[1] as f32, a[2] as f32)
}

impl Simulation {
    pub fn from_scene(scene: &Scene) -> Result<Simulation> {
        let sim = &scene.simulation;
        let r = sim.particle_radius;
        let spacing = 2.0 * r;
        let h = 4.0 * r;
        let rho0 = scene.fluid.density;

        // Walls first: the fluid lattice is cut against them.
        let mut walls = Vec::new();
        let mut solver_walls = Vec::new();
        for (i, w) in scene.wall.iter().enumerate() {
            let (mut mesh, label, default_kind) = match (&w.mesh, &w.box_) {
                (Some(path), _) => {
                    let full = scene.resolve(path);
                    let mesh = TriMesh::load(&full)?;
                    (mesh, full.display().to_string(), None)
                }
                (None, Some(b)) => (
                    TriMesh::from_box(v3(b.min), v3(b.max)),
                    format!("wall[{i}] box"),
                    Some(WallKind::Container),
                ),
                (None, None) => unreachable!("validated"),
            };
            mesh.transform(w.scale, v3(w.rotate_deg), v3(w.translate));
            let a = match w.voxel_size {
                Auto::Auto => spacing,
                Auto::Value(a) => a,
            };
            let kind = match w.kind {
                KindSpec::Solid => WallKind::Solid,
                KindSpec::Container => WallKind::Container,
                KindSpec::Shell => WallKind::Shell,
                KindSpec::Auto => default_kind.unwrap_or(if mesh_is_closed(&mesh) {
                    WallKind::Solid
                } else {
                    WallKind::Shell
                }),
            };
            let boundary = DiscreteBoundary::build(&mesh, kind, a, w.k, h + a, &label)?;
            let slip = match w.slip {
                SlipSpec::NoSlip => Slip::NoSlip,
                SlipSpec::FreeSlip => Slip::FreeSlip,
            };
            // Boundary particles at spacing r, half the fluid's (Akinci et al. 2012).
            let particles = (w.boundary == BoundarySpec::Particles)
                .then(|| ParticleWall::sample(&mesh, r, &Kernels::new(h as f32)));
            let motion = w.motion.as_ref().map_or(Motion::Static, make_motion);
            solver_walls.push(SolverWall::new(boundary, slip, motion.clone(), particles));
            walls.push(WallInfo {
                label,
                inside: InsideTest::new(&mesh),
                mesh,
                kind,
                particle_boundary: w.boundary == BoundarySpec::Particles,
                motion,
            });
        }

        // Fluid lattice: centres at min + r + 2r i, filling each block.
        let wall_gap = match sim.wall_gap {
            // r: particle centres half a spacing from the wall, as in the lattice itself
            Auto::Auto => r,
            Auto::Value(g) => g,
        };
        let mut particles = Particles::default();
        let mut dropped = 0;
        let rest_distance = crate::particle_wall::rest_distance(spacing, h) as f32;
        for b in &scene.fluid_block {
            let (lo, hi) = (v3(b.min), v3(b.max));
            let n = ((hi - lo) / spacing + 1e-6).floor().as_uvec3();
            if n.x == 0 || n.y == 0 || n.z == 0 {
                bail!("a fluid_block ({:?} .. {:?}) is thinner than one particle spacing 2r = {spacing}", b.min, b.max);
            }
            for k in 0..n.z {
                for j in 0..n.y {
                    for i in 0..n.x {
                        let p = lo
                            + DVec3::splat(r)
                            + DVec3::new(i as f64, j as f64, k as f64) * spacing;
                        let p = p.as_vec3a();
                        let blocked = solver_walls.iter().zip(&walls).any(|(w, info)| {
                            let body = w.pose(0.0).map_or(p, |pose| pose.to_body(p));
                            too_close(w, info, body, wall_gap as f32, rest_distance)
                        });
                        if blocked {
                            dropped += 1;
                            continue;
                        }
                        particles.push(p, v3a(b.velocity), rho0 as f32);
                    }
                }
            }
        }

        let gravity = v3(sim.gravity);
        let emitters: Vec<Emitter> = scene.emitter.iter().map(|e| make_emitter(e, r)).collect();

        // Scene bounds: walls, fluid, emitters.
        let mut lo = DVec3::splat(f64::MAX);
        let mut hi = DVec3::splat(f64::MIN);
        for w in &walls {
            let (a, b) = w.swept_bounds(sim.duration);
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
        let domain = match &sim.domain {
            Some(d) => (v3a(d.min), v3a(d.max)),
            None => {
                let grow = (hi - lo) * 0.5 + DVec3::splat(h);
                ((lo - grow).as_vec3a(), (hi + grow).as_vec3a())
            }
        };

        let sound_speed = match scene.fluid.speed_of_sound {
            Auto::Value(c) => c,
            Auto::Auto => {
                // 10x the fastest speed expected: free fall over the scene's height along
                // gravity, initial block velocities, jet speeds (keeps density errors ~1 %).
                let g = gravity.length();
                let down = if g > 0.0 { gravity / g } else { DVec3::NEG_Z };
                let fluid_top = scene
                    .fluid_block
                    .iter()
                    .flat_map(|b| corners(v3(b.min), v3(b.max)))
                    .chain(scene.emitter.iter().map(|e| v3(e.position)))
                    .map(|p| -p.dot(down))
                    .fold(f64::MIN, f64::max);
                let bottom = corners(lo, hi)
                    .map(|p| -p.dot(down))
                    .fold(f64::MAX, f64::min);
                let fall = (2.0 * g * (fluid_top - bottom).max(h)).sqrt();
                let v_block = scene
                    .fluid_block
                    .iter()
                    .map(|b| v3(b.velocity).length())
                    .fold(0.0, f64::max);
                let v_jet = scene.emitter.iter().map(|e| e.speed).fold(0.0, f64::max);
                let v_wall = solver_walls
                    .iter()
                    .map(|w| w.max_speed(sim.duration))
                    .fold(0.0, f64::max);
                10.0 * fall.max(v_block).max(v_jet).max(v_wall).max(0.1)
            }
        };

        let params = Params {
            radius: r as f32,
            h: h as f32,
            mass: (rho0 * spacing.powi(3) / lattice_density_sum(spacing, h)) as f32,
            rho0: rho0 as f32,
            mu: scene.fluid.viscosity as f32,
            sound_speed: sound_speed as f32,
            gravity: gravity.as_vec3a(),
            cfl: sim.cfl as f32,
            fixed_dt: match sim.time_step {
                Auto::Auto => None,
                Auto::Value(dt) => Some(dt as f32),
            },
            wall_gap: wall_gap as f32,
            artificial_viscosity: scene.fluid.artificial_viscosity as f32,
            pressure_terms: match scene.fluid.pressure_terms {
                PressureTermsSpec::Consistent => PressureTerms::Consistent,
                PressureTermsSpec::Spec => PressureTerms::Spec,
            },
            smooth_wall_density: sim.wall_density == WallDensitySpec::Smooth,
        };
        Ok(Simulation {
            solver: Solver::new(params, particles, solver_walls),
            emitters,
            walls,
            domain,
            dropped_at_start: dropped,
            removed_outside: 0,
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

/// Sum over a cubic lattice of spacing `s` of poly6 W(r_ij) s^3: the density of a lattice
/// particle per unit of rho0 if each particle had mass rho0 s^3. With h = 2s it is 1.0098, and
/// the Tait equation turns that 1 % into 7 % of B: a lattice at rest would start far from
/// equilibrium. So the mass is rho0 s^3 divided by this sum (SPEC's rho0 (2r)^3 up to 1 %).
pub fn lattice_density_sum(s: f64, h: f64) -> f64 {
    let kernel = crate::kernels::Poly6::new(h as f32);
    sum_over_lattice(s, h, |x| kernel.w_r2(x.length_squared() as f32) as f64) * s.powi(3)
}

/// Sum of `term` over the points of a cubic lattice of spacing `s` (one of them at the origin)
/// out to h on each axis: every point a kernel of support h can reach.
fn sum_over_lattice(s: f64, h: f64, term: impl Fn(DVec3) -> f64) -> f64 {
    let n = (h / s).ceil() as i32;
    let mut sum = 0.0;
    for i in -n..=n {
        for j in -n..=n {
            for k in -n..=n {
                sum += term(DVec3::new(i as f64, j as f64, k as f64) * s);
            }
        }
    }
    sum
}

fn corners(lo: DVec3, hi: DVec3) -> impl Iterator<Item = DVec3> {
    (0..8).map(move |c| {
        DVec3::new(
            if c & 1 == 0 { lo.x } else { hi.x },
            if c & 2 == 0 { lo.y } else { hi.y },
            if c & 4 == 0 { lo.z } else { hi.z },
        )
    })
}

fn mesh_is_closed(mesh: &TriMesh) -> bool {
    crate::wall::topology::Topology::build(mesh, "")
        .map(|t| t.is_closed())
        .unwrap_or(false)
}

fn make_motion(m: &MotionSpec) -> Motion {
    let pivot = v3(m.pivot);
    if m.keyframes.is_empty() {
        return Motion::Steady {
            linear_velocity: v3(m.linear_velocity),
            linear_acceleration: v3(m.linear_acceleration),
            angular_velocity: v3(m.angular_velocity_deg) * std::f64::consts::PI / 180.0,
            pivot,
            start: m.start.unwrap_or(0.0),
            end: m.end.unwrap_or(f64::INFINITY),
        };
    }
    let keys = m
        .keyframes
        .iter()
        .map(|k| Keyframe {
            t: k.t,
            translate: v3(k.translate),
            rotation: rotation_from_deg(v3(k.rotate_deg)),
        })
        .collect();
    Motion::Keyframes { pivot, keys }
}

/// A start position (body frame) inside a wall, or closer to its plane than half the guard's
/// gap (for a particle wall: than its rest distance), is dropped.
fn too_close(w: &SolverWall, info: &WallInfo, p: Vec3A, gap: f32, rest_distance: f32) -> bool {
    let near = w.boundary.query(p).is_some_and(|s| {
        let d = if s.two_sided { s.d.abs() } else { s.d };
        // half the gap: a lattice laid against a wall starts r from it (the guard's first step
        // moves particles a little closer than the gap)
        let min = if w.particles.is_some() {
            rest_distance
        } else {
            0.5 * gap
        };
        if s.fills && w.particles.is_none() {
            // a plane filling a concave edge or corner lies in front of the faces (0.71 r
            // from a lattice at a 90 deg valley with k = 0.5, closer with larger k): the guard
            // keeps the gap from the faces there, so the start does too
            w.boundary.surface_near(p, min).is_some()
        } else {
            d < min
        }
    });
    near || info.contains(p)
}

impl WallInfo {
    /// Whether the wall moves during the run.
    pub fn is_moving(&self) -> bool {
        !self.motion.is_static()
    }

    /// The rigid transform from the wall's t = 0 world-space mesh to its pose at `time`.
    pub fn transform_at(&self, time: f64) -> crate::wall_export::Transform {
        let s = self.motion.state(time);
        crate::wall_export::Transform {
            translation: s.translation().to_array(),
            rotation: s.rotation.to_array(),
        }
    }

    /// The mesh moved to its pose at `time` (for independent checks and renders).
    pub fn mesh_at(&self, time: f64) -> TriMesh {
        let s = self.motion.state(time);
        let (r, t) = (s.rotation, s.translation());
        TriMesh {
            vertices: self.mesh.vertices.iter().map(|&v| r * v + t).collect(),
            triangles: self.mesh.triangles.clone(),
        }
    }

    /// Bounds of the mesh over its motion from t = 0 until it stops or `duration` ends, from
    /// its bounding box's corners at 64 sampled poses (the auto domain is grown well beyond).
    fn swept_bounds(&self, duration: f64) -> (DVec3, DVec3) {
        let (lo, hi) = self.mesh.bounds();
        if !self.is_moving() {
            return (lo, hi);
        }
        let until = self.motion.end_time().min(duration).max(0.0);
        (0..=64)
            .map(|k| self.motion.state(until * k as f64 / 64.0))
            .flat_map(|s| corners(lo, hi).map(move |c| s.rotation * c + s.translation()))
            .fold((lo, hi), |(a, b), p| (a.min(p), b.max(p)))
    }

    /// The inside test at `time` for world positions: the wall's pose is evaluated once, and each
    /// point mapped into the body frame (the winding number of the original mesh there).
    pub fn contains_at(&self, time: f64) -> impl Fn(Vec3A) -> bool + Sync + '_ {
        let pose = self.is_moving().then(|| {
            let s = self.motion.state(time);
            (s.rotation.inverse(), s.translation())
        });
        move |p: Vec3A| match pose {
            None => self.contains(p),
            Some((inverse, t)) => self.contains((inverse * (p.as_dvec3() - t)).as_vec3a()),
        }
    }

    /// Whether `p` (body frame) is inside the wall material, by the winding number of the
    /// original mesh along a ray (`wall::inside`): independent of the discrete boundary, so
    /// tests can use it as the judge. A shell has no inside.
    pub fn contains(&self, p: Vec3A) -> bool {
        let w = self.inside.winding_number(p.as_dvec3());
        match self.kind {
            WallKind::Solid => w > 0,
            WallKind::Container => w <= 0,
            WallKind::Shell => false,
        }
    }
}

fn make_emitter(e: &crate::scene::Emitter, r: f64) -> Emitter {
    let dir = v3(e.direction).normalize();
    let u = dir.any_orthonormal_vector();
    let w = dir.cross(u);
    let spacing = 2.0 * r;
    let n = (e.radius / spacing).floor() as i64;
    let mut disk = Vec::new();
    for i in -n..=n {
        for j in -n..=n {
            let q = u * (i as f64 * spacing) + w * (j as f64 * spacing);
            if q.length() <= e.radius {
                disk.push(q.as_vec3a());
            }
        }
    }
    Emitter {
        position: v3a(e.position),
        direction: dir.as_vec3a(),
        speed: e.speed as f32,
        start: e.start,
        end: e.end,
        disk,
        travelled: 0.0,
    }
}
