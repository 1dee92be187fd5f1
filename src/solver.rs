//! Weakly compressible SPH with reconstructed polygon walls (SPEC sec. 2, 3, 8).
//!
//! One step: sort particles into the neighbour grid (and reorder every per-particle array along
//! the grid's Z-curve), look up each particle's wall plane, sum densities (fluid + analytic wall
//! weight), evaluate pressure and viscosity forces (fluid + wall), choose the time step, advance
//! with symplectic Euler, and finally apply the no-penetration guard.
//!
//! A moving wall's discrete boundary stays in its body frame (SPEC sec. 7): the query maps each
//! particle into it with the wall's pose at the start of the step, the guard judges the motion
//! relative to the wall (start mapped by the old pose, end by the new one), and the wall's
//! velocity enters the viscosity term and the guard.

use std::time::Instant;

use glam::{Vec3A, Vec4};
use rayon::prelude::*;

use crate::grid::{permute, NeighbourGrid, Neighbourhood, ReachMap};
use crate::kernels::Kernels;
use crate::motion::{Motion, WallPose};
use crate::particle_wall::ParticleWall;
use crate::wall::{weights, DiscreteBoundary, WallWeights};

/// Slip condition of a wall's viscosity term (SPEC sec. 3).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Slip {
    NoSlip,
    /// Only the normal component of the relative velocity is damped.
    FreeSlip,
}

/// Which pair of pressure terms the solver uses.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum PressureTerms {
    /// Energy-consistent terms: the wall term -(p_i/rho_i^2) grad F_rho is the gradient of the
    /// internal energy that the wall weight F_rho adds, and the fluid pairs use the same
    /// symmetric form, -m (p_i/rho_i^2 + p_j/rho_j^2) grad W, with SPEC's spiky gradient
    /// divided by the pair's mean gradient moment (see the density pass), so that a linear
    /// pressure field gives its exact gradient in any packing with a full neighbourhood. The
    /// poly6 gradient would make the pair term exactly the energy's gradient, but it vanishes
    /// as r -> 0: compressed pairs then collapse onto each other (a settled tank of 2,560
    /// particles had 2,296 pairs closer than r and lost 10 % of its volume). The spiky
    /// gradient grows as r -> 0 and a closed box still gains no energy.
    Consistent,
    /// SPEC sec. 2-3 as written: Müller's spiky-gradient pair force and the mirror wall force
    /// p_i F_p(alpha) n. Not the gradient of any energy: next to walls it pumps energy in (a
    /// closed, fluid-filled box heats up even without gravity). Kept for comparison.
    Spec,
}

/// Physical and numerical constants of one simulation.
#[derive(Clone, Debug)]
pub struct Params {
    /// Particle radius r: spacing 2r, support h = 4r, mass rho0 (2r)^3.
    pub radius: f32,
    pub h: f32,
    pub mass: f32,
    pub rho0: f32,
    /// Dynamic viscosity mu (Pa s).
    pub mu: f32,
    /// Speed of sound c of the Tait equation.
    pub sound_speed: f32,
    pub gravity: Vec3A,
    /// CFL number lambda: dt <= lambda h / (c + |v|max).
    pub cfl: f32,
    /// A fixed step replaces the CFL condition when set.
    pub fixed_dt: Option<f32>,
    /// Minimum distance to a wall plane that the guard restores (SPEC sec. 8).
    pub wall_gap: f32,
    /// Monaghan's artificial viscosity alpha (0 = off).
    pub artificial_viscosity: f32,
    pub pressure_terms: PressureTerms,
    /// Wall density blended over the voxel grid ([`crate::wall::DiscreteBoundary::smooth_weights`])
    /// instead of SPEC's nearest-voxel plane alone.
    pub smooth_wall_density: bool,
}

impl Params {
    /// Tait stiffness B = rho0 c^2 / gamma, gamma = 7.
    pub fn tait_b(&self) -> f32 {
        self.rho0 * self.sound_speed * self.sound_speed / TAIT_GAMMA
    }
}

const TAIT_GAMMA: f32 = 7.0;

/// Smallest gradient moment the pair term divides by. A full neighbourhood's moment is 0.947
/// on the rest lattice and stayed within 0.88-1.12 in a settled tank; a free-surface particle's
/// support is cut (0.69 on the lattice's top layer), and dividing by that amplifies the
/// pressure force where the kernel sum has no support: with a floor of 0.5 the shipped
/// hydrostatic tank boiled to 1 m/s rms; with this one it sloshes at 0.15-0.17 m/s over
/// 1.25-2 s (0.12-0.14 with the constant lattice factor).
const MIN_GRADIENT_MOMENT: f32 = 0.85;

/// A wall as the solver sees it: its discrete boundary (body frame), slip condition and motion.
pub struct SolverWall {
    pub boundary: DiscreteBoundary,
    pub slip: Slip,
    /// `Some` for the particle-wall baseline (SPEC sec. 9): its boundary particles replace the
    /// analytic weights and the plane push; `boundary` then only serves the exact crossing test.
    pub particles: Option<ParticleWall>,
    pub motion: Motion,
    /// Largest lever arm of a mesh vertex about the motion's pivot: bounds the wall's speed.
    lever_arm: f64,
}

impl SolverWall {
    pub fn new(
        boundary: DiscreteBoundary,
        slip: Slip,
        motion: Motion,
        particles: Option<ParticleWall>,
    ) -> SolverWall {
        let lever_arm = motion.lever_arm(&boundary.mesh().vertices);
        SolverWall {
            boundary,
            slip,
            particles,
            motion,
            lever_arm,
        }
    }

    /// The wall's pose at `time`; `None` for a static wall (its body frame is the world).
    pub fn pose(&self, time: f64) -> Option<WallPose> {
        (!self.motion.is_static()).then(|| WallPose::new(&self.motion.state(time)))
    }

    /// An upper bound of the speed of any point of the wall over [0, until].
    pub fn max_speed(&self, until: f64) -> f64 {
        self.motion.max_speed(self.lever_arm, until)
    }
}

/// Structure of arrays for the fluid particles; all arrays share one ordering, which changes
/// every step (see [`NeighbourGrid`]). `id` keeps each particle's identity across reorders.
#[derive(Default, Clone)]
pub struct Particles {
    pub pos: Vec<Vec3A>,
    pub vel: Vec<Vec3A>,
    pub acc: Vec<Vec3A>,
    pub rho: Vec<f32>,
    pub pressure: Vec<f32>,
    pub id: Vec<u32>,
}

impl Particles {
    pub fn len(&self) -> usize {
        self.pos.len()
    }

    pub fn is_empty(&self) -> bool {
        self.pos.is_empty()
    }

    pub fn push(&mut self, pos: Vec3A, vel: Vec3A, rho0: f32) {
        let id = self.id.len() as u32;
        self.pos.push(pos);
        self.vel.push(vel);
        self.acc.push(Vec3A::ZERO);
        self.rho.push(rho0);
        self.pressure.push(0.0);
        self.id.push(id);
    }

    /// Keeps the particles for which `keep(i)` is true.
    pub fn retain(&mut self, keep: impl Fn(usize) -> bool) {
        let idx: Vec<usize> = (0..self.len()).filter(|&i| keep(i)).collect();
        fn pick<T: Copy>(v: &mut Vec<T>, idx: &[usize]) {
            *v = idx.iter().map(|&i| v[i]).collect();
        }
        pick(&mut self.pos, &idx);
        pick(&mut self.vel, &idx);
        pick(&mut self.acc, &idx);
        pick(&mut self.rho, &idx);
        pick(&mut self.pressure, &idx);
        pick(&mut self.id, &idx);
    }
}

/// Seconds spent per phase, accumulated over steps.
#[derive(Clone, Copy, Debug, Default)]
pub struct PhaseTimes {
    pub neighbour_search: f64,
    pub wall_query: f64,
    pub density: f64,
    pub forces: f64,
    pub integration: f64,
}

impl PhaseTimes {
    pub fn total(&self) -> f64 {
        self.neighbour_search + self.wall_query + self.density + self.forces + self.integration
    }
}

/// Per wall, per particle: the plane seen this step ([`PlaneSample`]); `wall_velocity` (the
/// F_v-weighted mean over the wall's half-space, see [`weights::viscosity_centroid_depth`]) is
/// filled for moving walls only.
#[derive(Default)]
struct WallSamples {
    planes: Vec<PlaneSample>,
    wall_velocity: Vec<Vec3A>,
}

/// What one particle sees of one wall. `d = INFINITY` when out of reach. For two-sided shell
/// planes `d >= 0` and `normal` already point to the particle's side; `normal` and
/// `density_grad` are in the world frame.
#[derive(Clone, Copy, Debug)]
struct PlaneSample {
    d: f32,
    normal: Vec3A,
    /// The plane fills a concave edge or corner ([`crate::wall::Voxel::fills`]).
    fills: bool,
    /// Density weight, its gradient and the wall's share of the gradient moment: the nearest
    /// plane's, or blended over the voxel grid with `smooth_wall_density`
    /// ([`crate::wall::DiscreteBoundary::smooth_weights`]); 0 out of reach.
    weights: WallWeights,
}

impl Default for PlaneSample {
    fn default() -> Self {
        PlaneSample {
            d: f32::INFINITY,
            normal: Vec3A::ZERO,
            fills: false,
            weights: WallWeights::default(),
        }
    }
}

pub struct Solver {
    pub params: Params,
    kernels: Kernels,
    pub particles: Particles,
    pub walls: Vec<SolverWall>,
    grid: NeighbourGrid,
    /// Per wall: where a particle may be within reach of a voxel (most are not).
    wall_reach: Vec<ReachMap>,
    samples: Vec<WallSamples>,
    /// Each wall's pose at `time` (None: static), refreshed at the start of every step.
    poses: Vec<Option<WallPose>>,
    /// Per particle: 1 / its gradient moment (see [`Self::compute_density_and_pressure`]).
    gradient_correction: Vec<f32>,
    scratch_v3: Vec<Vec3A>,
    scratch_f: Vec<f32>,
    scratch_u: Vec<u32>,
    /// Positions at the start of the step, for the exact crossing guard.
    old_pos: Vec<Vec3A>,
    pub time: f64,
    pub steps: u64,
    pub timings: PhaseTimes,
    /// Particles the guard had to move this run (plane push or exact crossing).
    pub guard_plane_hits: u64,
    pub guard_crossing_hits: u64,
}

impl Solver {
    pub fn new(params: Params, particles: Particles, walls: Vec<SolverWall>) -> Self {
        let kernels = Kernels::new(params.h);
        let samples = walls.iter().map(|_| WallSamples::default()).collect();
        let poses = walls.iter().map(|w| w.pose(0.0)).collect();
        let wall_reach = walls
            .iter()
            .map(|w| {
                let b = &w.boundary;
                ReachMap::new(b.voxels().iter().map(|v| v.centre), b.reach() as f32)
            })
            .collect();
        Self {
            wall_reach,
            grid: NeighbourGrid::new(params.h),
            params,
            kernels,
            particles,
            walls,
            samples,
            poses,
            gradient_correction: Vec::new(),
            scratch_v3: Vec::new(),
            scratch_f: Vec::new(),
            scratch_u: Vec::new(),
            old_pos: Vec::new(),
            time: 0.0,
            steps: 0,
            timings: PhaseTimes::default(),
            guard_plane_hits: 0,
            guard_crossing_hits: 0,
        }
    }

    /// Advances by one step of at most `max_dt` seconds; returns the step taken.
    pub fn step(&mut self, max_dt: f32) -> f32 {
        let t0 = Instant::now();
        self.sort_particles();
        let t1 = Instant::now();
        let time = self.time;
        for (pose, wall) in self.poses.iter_mut().zip(&self.walls) {
            *pose = wall.pose(time);
        }
        self.query_walls();
        let t2 = Instant::now();
        self.compute_density_and_pressure();
        let t3 = Instant::now();
        self.compute_accelerations();
        let t4 = Instant::now();
        let dt = self.time_step().min(max_dt);
        self.integrate(dt);
        let t5 = Instant::now();
        self.timings.neighbour_search += (t1 - t0).as_secs_f64();
        self.timings.wall_query += (t2 - t1).as_secs_f64();
        self.timings.density += (t3 - t2).as_secs_f64();
        self.timings.forces += (t4 - t3).as_secs_f64();
        self.timings.integration += (t5 - t4).as_secs_f64();
        self.time += dt as f64;
        self.steps += 1;
        dt
    }

    fn sort_particles(&mut self) {
        self.grid.build(&self.particles.pos);
        let order = self.grid.order();
        let p = &mut self.particles;
        permute(&mut p.pos, &mut self.scratch_v3, order);
        permute(&mut p.vel, &mut self.scratch_v3, order);
        permute(&mut p.rho, &mut self.scratch_f, order);
        permute(&mut p.pressure, &mut self.scratch_f, order);
        permute(&mut p.id, &mut self.scratch_u, order);
        // acc is recomputed every step and needs no reorder, only the right length.
        p.acc.resize(p.pos.len(), Vec3A::ZERO);
    }

    /// Nearest-voxel plane per particle and wall (eq. 15); shell planes are turned towards the
    /// particle's side. A moving wall is queried in its body frame and the plane's normal turned
    /// back into the world; its velocity is taken at the particle's foot point. With
    /// `smooth_wall_density`, also the wall weights blended over the voxel grid.
    fn query_walls(&mut self) {
        let n = self.particles.len();
        let (h, rho0, smooth) = (
            self.params.h,
            self.params.rho0,
            self.params.smooth_wall_density,
        );
        let pos = &self.particles.pos;
        let walls = self.walls.iter().zip(&self.wall_reach);
        for (((wall, reach), s), pose) in walls.zip(self.samples.iter_mut()).zip(&self.poses) {
            s.planes.resize(n, PlaneSample::default());
            if wall.particles.is_some() {
                // no plane: no analytic weight, no plane push
                s.planes.fill(PlaneSample::default());
                s.wall_velocity.clear();
                continue;
            }
            // p in the body frame; most particles are out of every voxel's reach
            let sample = |p: Vec3A| {
                let Some(w) = reach.may_reach(p).then(|| wall.boundary.query(p)).flatten() else {
                    return PlaneSample::default();
                };
                let (d, normal, fills) = if w.two_sided && w.d < 0.0 {
                    (-w.d, -w.normal, false)
                } else {
                    (w.d, w.normal, w.fills)
                };
                let weights = smooth
                    .then(|| wall.boundary.smooth_weights(p, h, rho0))
                    .flatten()
                    .unwrap_or_else(|| WallWeights::of_plane(d, normal, h, rho0)); // eq. 8-10
                PlaneSample {
                    d,
                    normal,
                    fills,
                    weights,
                }
            };
            let Some(pose) = pose else {
                s.wall_velocity.clear();
                s.planes
                    .par_iter_mut()
                    .zip(pos.par_iter())
                    .with_min_len(512)
                    .for_each(|(plane, &p)| *plane = sample(p));
                continue;
            };
            s.wall_velocity.resize(n, Vec3A::ZERO);
            s.planes
                .par_iter_mut()
                .zip(s.wall_velocity.par_iter_mut())
                .zip(pos.par_iter())
                .with_min_len(512)
                .for_each(|((plane, vw), &p)| {
                    *plane = sample(pose.to_body(p));
                    plane.normal = pose.rotate(plane.normal);
                    plane.weights.density_grad = pose.rotate(plane.weights.density_grad);
                    if plane.d.is_finite() {
                        // at the F_v-weighted centroid of the wall half-space: exact for
                        // rigid motion (the foot point would under-count rotation)
                        let depth = h * weights::viscosity_centroid_depth(plane.d / h);
                        *vw = pose.velocity_at(p - plane.normal * depth);
                    }
                });
        }
    }

    fn compute_density_and_pressure(&mut self) {
        let (k, prm) = (&self.kernels, &self.params);
        let (mass, rho0, b) = (prm.mass, prm.rho0, prm.tait_b());
        // only the consistent pair term is corrected by the moment
        let corrected = prm.pressure_terms == PressureTerms::Consistent;
        let pos = &self.particles.pos;
        let grid = &self.grid;
        let samples = &self.samples;
        let walls = &self.walls;
        let poses = &self.poses;
        self.gradient_correction.resize(pos.len(), 1.0);
        self.particles
            .rho
            .par_iter_mut()
            .zip(self.particles.pressure.par_iter_mut())
            .zip(self.gradient_correction.par_iter_mut())
            .enumerate()
            .with_min_len(256)
            .for_each_init(Neighbourhood::default, |nb, (i, ((rho, p), corr))| {
                let xi = pos[i];
                nb.gather(grid, pos, i);
                // The isotropic gradient moment: sum_j V_j |grad W| r / 3 with V_j = m / rho_i,
                // plus the walls' share. It is the factor by which the pair term turns a linear
                // pressure field into a force: 1 in the continuum, 0.947 on the rest lattice,
                // less in a looser packing. The pair term divides by it (down to
                // [`MIN_GRADIENT_MOMENT`]).
                let mut r = mass * nb.sum(xi, |r2| k.poly6.w_r2(r2));
                // a second pass: fused into the first, the loops no longer vectorize
                let fluid_moment = if corrected {
                    nb.sum(xi, |r2| k.spiky.moment_r2(r2))
                } else {
                    0.0
                };
                let mut wall_moment = 0.0;
                for ws in samples {
                    r += ws.planes[i].weights.density;
                    wall_moment += ws.planes[i].weights.moment;
                }
                for (wall, pose) in walls.iter().zip(poses) {
                    if let Some(pw) = &wall.particles {
                        // boundary particles stay in the body frame, like the voxels
                        let x_body = pose.map_or(xi, |p| p.to_body(xi));
                        r += pw.density(x_body, k, rho0);
                        wall_moment += pw.gradient_moment(x_body, k);
                    }
                }
                let moment = mass / r * fluid_moment + wall_moment;
                *corr = 1.0 / moment.max(MIN_GRADIENT_MOMENT);
                *rho = r;
                // Tait equation, negative pressure clamped (no tensile instability).
                *p = (b * ((r / rho0).powi(7) - 1.0)).max(0.0);
            });
    }

    fn compute_accelerations(&mut self) {
        let (k, prm) = (&self.kernels, &self.params);
        let (mass, mu, h, g) = (prm.mass, prm.mu, prm.h, prm.gravity);
        let (consistent, av, c) = (
            prm.pressure_terms == PressureTerms::Consistent,
            prm.artificial_viscosity,
            prm.sound_speed,
        );
        let h2 = h * h;
        let corr = &self.gradient_correction;
        let Particles {
            pos,
            vel,
            rho,
            pressure: pr,
            acc,
            ..
        } = &mut self.particles;
        let (pos, vel, rho, pr) = (&*pos, &*vel, &*rho, &*pr);
        let grid = &self.grid;
        let walls = &self.walls;
        let samples = &self.samples;
        let poses = &self.poses;
        acc.par_iter_mut()
            .enumerate()
            .with_min_len(256)
            .for_each_init(Neighbourhood::default, |nb, (i, acc)| {
                let (xi, vi, pi, rho_i) = (pos[i], vel[i], pr[i], rho[i]);
                let half_corr_i = 0.5 * corr[i];
                let pi_over_rho2 = pi / (rho_i * rho_i);
                // accumulated as accelerations
                let mut a = Vec3A::ZERO;
                nb.gather(grid, pos, i);
                nb.within(xi, h2, i);
                let hits = nb.hits();
                // four neighbours at a time (SSE lanes); padding entries contribute zero
                let (vix, viy, viz) = (Vec4::splat(vi.x), Vec4::splat(vi.y), Vec4::splat(vi.z));
                let (mut ax, mut ay, mut az) = (Vec4::ZERO, Vec4::ZERO, Vec4::ZERO);
                for q in hits.chunks_exact(4) {
                    let slot = [0, 1, 2, 3].map(|l| q[l] as usize);
                    let j = slot.map(|s| nb.index()[s] as usize);
                    let vj = j.map(|j| vel[j]);
                    let rho_j = Vec4::from_array(j.map(|j| rho[j]));
                    let p_j = Vec4::from_array(j.map(|j| pr[j]));
                    let corr_j = Vec4::from_array(j.map(|j| corr[j]));
                    let dx = Vec4::splat(xi.x) - Vec4::from_array(slot.map(|s| nb.x()[s]));
                    let dy = Vec4::splat(xi.y) - Vec4::from_array(slot.map(|s| nb.y()[s]));
                    let dz = Vec4::splat(xi.z) - Vec4::from_array(slot.map(|s| nb.z()[s]));
                    let r2 = dx * dx + dy * dy + dz * dz;
                    let r = r2.sqrt().max(Vec4::splat(1e-9));
                    let vx = vix - Vec4::from_array(vj.map(|v| v.x));
                    let vy = viy - Vec4::from_array(vj.map(|v| v.y));
                    let vz = viz - Vec4::from_array(vj.map(|v| v.z));
                    // one division per term family (divisions dominate the lane arithmetic)
                    let inv_rho_j = Vec4::ONE / rho_j;
                    let pressure = if consistent {
                        // -m (p_i/rho_i^2 + p_j/rho_j^2) grad W_spiky, corrected by the pair's
                        // mean inverse moment (symmetric: momentum is conserved)
                        let pj = p_j * inv_rho_j * inv_rho_j;
                        let c_ij = half_corr_i + 0.5 * corr_j;
                        mass * c_ij * (pi_over_rho2 + pj) * k.spiky.magnitude_x4(r) / r
                    } else {
                        // eq. 6: -sum m (p_i + p_j) / (2 rho_j) grad W_spiky, divided by rho_i
                        let w = (0.5 * mass / rho_i) * (pi + p_j) * inv_rho_j;
                        w * k.spiky.magnitude_x4(r) / r
                    };
                    // eq. 7: mu sum m (v_j - v_i) / rho_j lap W, divided by rho_i
                    let visc = (mu * mass / rho_i) * inv_rho_j * k.visc.lap_x4(r);
                    let mut along = pressure;
                    if av > 0.0 {
                        // Monaghan's artificial viscosity on approaching pairs only:
                        // m Pi_ij |grad W| / r, Pi_ij = -alpha c mu_ij / rho_ij,
                        // mu_ij = h (v_ij . r_ij) / (r^2 + 0.01 h^2), rho_ij = (rho_i + rho_j) / 2
                        let approach = vx * dx + vy * dy + vz * dz;
                        let num = (-mass * av * c * h) * approach * k.spiky.magnitude_x4(r);
                        let den = (r2 + 0.01 * h2) * (0.5 * (rho_i + rho_j)) * r;
                        let art = num / den;
                        along += Vec4::select(approach.cmplt(Vec4::ZERO), art, Vec4::ZERO);
                    }
                    ax += dx * along - vx * visc;
                    ay += dy * along - vy * visc;
                    az += dz * along - vz * visc;
                }
                a += Vec3A::new(ax.element_sum(), ay.element_sum(), az.element_sum());
                for ((wall, ws), pose) in walls.iter().zip(samples).zip(poses) {
                    if let Some(pw) = &wall.particles {
                        a += match pose {
                            None => pw.acceleration((xi, vi, pi, rho_i), prm, k, wall.slip),
                            // In the body frame, with the velocity relative to the wall's own
                            // at x_i (rigid motion: it differs from the boundary particles' by
                            // at most omega h).
                            Some(pose) => {
                                let v_rel = pose.unrotate(vi - pose.velocity_at(xi));
                                let fluid = (pose.to_body(xi), v_rel, pi, rho_i);
                                pose.rotate(pw.acceleration(fluid, prm, k, wall.slip))
                            }
                        };
                    }
                    let plane = &ws.planes[i];
                    let d = plane.d;
                    if d >= h {
                        continue;
                    }
                    let (alpha, n) = (d / h, plane.normal);
                    a += if consistent {
                        plane.weights.density_grad * -pi_over_rho2
                    } else {
                        n * (pi * weights::pressure(alpha, h) / rho_i)
                    };
                    // v_wall - v_i (v_wall = 0 for a static wall)
                    let rel = ws.wall_velocity.get(i).map_or(-vi, |&vw| vw - vi);
                    let rel = match wall.slip {
                        Slip::NoSlip => rel,
                        Slip::FreeSlip => n * rel.dot(n),
                    };
                    a += rel * (weights::viscosity(alpha, mu, h) / rho_i); // eq. 11-13
                }
                *acc = a + g;
            });
    }

    /// CFL, force and viscous limits (SPEC sec. 2), or the fixed step.
    pub fn time_step(&self) -> f32 {
        let prm = &self.params;
        if let Some(dt) = prm.fixed_dt {
            return dt;
        }
        let (vmax2, amax2) = self
            .particles
            .vel
            .par_iter()
            .zip(self.particles.acc.par_iter())
            .map(|(v, a)| (v.length_squared(), a.length_squared()))
            .reduce(|| (0.0, 0.0), |a, b| (a.0.max(b.0), a.1.max(b.1)));
        // a moving wall's points count among the speeds: relative motion must stay resolved
        let wall_speed = self
            .walls
            .iter()
            .map(|w| w.max_speed(self.time) as f32)
            .fold(0.0, f32::max);
        let cfl = prm.cfl * prm.h / (prm.sound_speed + vmax2.sqrt().max(wall_speed));
        let force = 0.25 * (prm.h / amax2.sqrt().max(1e-12)).sqrt();
        let viscous = 0.125 * prm.h * prm.h * prm.rho0 / prm.mu.max(1e-12);
        cfl.min(force).min(viscous)
    }

    /// Symplectic Euler, then the no-penetration guard of SPEC sec. 8.
    fn integrate(&mut self, dt: f32) {
        let part = &mut self.particles;
        self.old_pos.clear();
        self.old_pos.extend_from_slice(&part.pos);
        part.vel
            .par_iter_mut()
            .zip(part.pos.par_iter_mut())
            .zip(part.acc.par_iter())
            .with_min_len(1024)
            .for_each(|((v, x), a)| {
                *v += *a * dt;
                *x += *v * dt;
            });
        let new_poses: Vec<Option<WallPose>> = self
            .walls
            .iter()
            .map(|w| w.pose(self.time + dt as f64))
            .collect();
        let (plane_hits, crossing_hits) = self.guard(&new_poses);
        self.guard_plane_hits += plane_hits;
        self.guard_crossing_hits += crossing_hits;
    }

    /// Wall weights are soft: a particle that came closer than `wall_gap` to the wall plane it
    /// saw at the start of the step (so on the side it came from) is put back to that distance and
    /// loses its velocity into the wall; where that plane fills a concave edge or corner, the gap
    /// is kept from the mesh's faces instead (the plane lies in front of them). Then the motion
    /// segment of every particle near a wall is checked against the original mesh, and a
    /// particle whose segment crosses a triangle is stopped just before it: since particles
    /// start outside, none can end inside. Returns how many particles each of the two
    /// corrections moved.
    ///
    /// Everything is judged in each wall's body frame, so for a moving wall it is the motion
    /// relative to the wall: the segment runs from the old position mapped by the old pose
    /// (`poses`) to the new position mapped by `new_poses`, and the velocity removed is the one
    /// into the wall relative to the wall's own velocity there.
    fn guard(&mut self, new_poses: &[Option<WallPose>]) -> (u64, u64) {
        let gap = self.params.wall_gap;
        let h = self.params.h;
        let part = &mut self.particles;
        let old = &self.old_pos;
        let walls = &self.walls;
        let samples = &self.samples;
        let frames: Vec<Option<(WallPose, WallPose)>> = self
            .poses
            .iter()
            .zip(new_poses)
            .map(|(a, b)| a.zip(*b))
            .collect();
        part.pos
            .par_iter_mut()
            .zip(part.vel.par_iter_mut())
            .enumerate()
            .with_min_len(512)
            .map(|(i, (x, v))| {
                let mut hits = (0u64, 0u64);
                for ((wall, ws), frame) in walls.iter().zip(samples).zip(&frames) {
                    let (start, mut end) = match frame {
                        Some((before, after)) => (before.to_body(old[i]), after.to_body(*x)),
                        None => (old[i], *x),
                    };
                    // body-frame normal -> world, and the wall's velocity at a body-frame point
                    let world_normal = |n: Vec3A| frame.map_or(n, |(_, after)| after.rotate(n));
                    let stop = |v: &mut Vec3A, n: Vec3A, at: Vec3A| {
                        let v_wall = frame.map_or(Vec3A::ZERO, |(_, after)| {
                            after.velocity_at(after.to_world(at))
                        });
                        remove_velocity_into(v, world_normal(n), v_wall);
                    };
                    let hits_before = hits;
                    let plane = &ws.planes[i];
                    let d_old = plane.d;
                    if d_old.is_finite() {
                        let n =
                            frame.map_or(plane.normal, |(before, _)| before.unrotate(plane.normal));
                        let d = d_old + (end - start).dot(n);
                        let mut pushes = 0; // directions pushed so far
                                            // (a hair of slack so particles resting at the gap are not re-pushed)
                                            // A plane that fills a concave edge or corner lies in front of the
                                            // faces: a lattice sits 0.71 r from it at a 90 deg edge (k = 0.5), so
                                            // holding the gap from it would pin the edge column off its place. The
                                            // mesh check below keeps the gap from each face there instead.
                        if d < gap * 0.999 && !plane.fills {
                            end += n * (gap - d);
                            stop(v, n, end);
                            hits.0 += 1;
                            pushes = 1;
                        }
                        // The plane is exact on faces only; near edges and vertices keep the
                        // same gap from the mesh itself, or a particle could settle where the
                        // next voxel's plane puts it deep inside the wall's density well.
                        // One push per face of a concave corner; a particle that would need a
                        // third stays where it started instead: projecting it onto the corner
                        // would put every such particle on the same point, where they would
                        // stay merged for good (nothing separates two identical particles).
                        for _ in 0..3 {
                            let Some((dist, away)) = wall.boundary.surface_near(end, gap * 0.999)
                            else {
                                break;
                            };
                            end = if pushes < 2 {
                                end + away * (gap - dist)
                            } else {
                                start
                            };
                            stop(v, away, end);
                            hits.0 += 1;
                            if pushes == 2 {
                                break;
                            }
                            pushes += 1;
                        }
                    } else if wall.particles.is_none() && (end - start).length_squared() < h * h {
                        // No voxel within h + a at the start: the mesh is more than h away.
                        // (Particle walls have no planes: their crossing test always runs.)
                        continue;
                    }
                    if let Some(c) = wall.boundary.first_crossing(start, end) {
                        // Stop at the hit, lifted off the surface by a hair so that rounding
                        // cannot creep onto it; if that still enters the wall (a concave
                        // corner), stop short on the segment, or stay where it was (outside).
                        let seg = end - start;
                        let lifted = start + seg * c.t + c.normal * (1e-4 * gap);
                        let short = start + seg * (c.t * 0.999);
                        end = [lifted, short]
                            .into_iter()
                            .find(|&y| wall.boundary.first_crossing(start, y).is_none())
                            .unwrap_or(start);
                        stop(v, c.normal, end);
                        hits.1 += 1;
                    }
                    if hits != hits_before {
                        *x = frame.map_or(end, |(_, after)| after.to_world(end));
                    }
                }
                hits
            })
            .reduce(|| (0, 0), |a, b| (a.0 + b.0, a.1 + b.1))
    }

    /// Density of every particle from the last step (for statistics).
    pub fn densities(&self) -> &[f32] {
        &self.particles.rho
    }

    /// Adds particles (emitters); they take part from the next step on.
    pub fn add_particle(&mut self, pos: Vec3A, vel: Vec3A) {
        let rho0 = self.params.rho0;
        self.particles.push(pos, vel, rho0);
    }
}

/// Removes the part of `v` that points into a wall whose fluid-side normal is `n`, relative to
/// the wall's velocity `v_wall` there (SPEC sec. 8).
fn remove_velocity_into(v: &mut Vec3A, n: Vec3A, v_wall: Vec3A) {
    let vn = (*v - v_wall).dot(n);
    if vn < 0.0 {
        *v -= n * vn;
    }
}

#[cfg(test)]
pub(crate) mod tests {
    use super::*;

    /// Parameters for unit tests: water with SPEC's h = 4r, no gravity.
    pub(crate) fn params(h: f32) -> Params {
        Params {
            radius: 0.25 * h,
            h,
            mass: 1.0,
            rho0: 1000.0,
            mu: 0.01,
            sound_speed: 20.0,
            gravity: Vec3A::ZERO,
            cfl: 0.4,
            fixed_dt: None,
            wall_gap: 0.25 * h,
            artificial_viscosity: 0.02,
            pressure_terms: PressureTerms::Consistent,
            smooth_wall_density: true,
        }
    }

    /// Pressure acceleration of the centre particle of a cubic lattice of spacing `s` (7^3
    /// particles, mass rho0 (2r)^3 / `lattice_density_sum`) carrying a linear pressure field,
    /// and that particle's density.
    fn centre_acceleration(s: f32, grad_p: Vec3A) -> (Vec3A, f32) {
        let h = 0.04;
        let mut prm = params(h);
        let s0 = 0.5 * h;
        prm.mass = (1000.0 * (s0 as f64).powi(3)
            / crate::setup::lattice_density_sum(s0 as f64, h as f64)) as f32;
        (prm.mu, prm.artificial_viscosity) = (0.0, 0.0);
        let mut particles = Particles::default();
        for i in -3..=3 {
            for j in -3..=3 {
                for k in -3..=3 {
                    let x = Vec3A::new(i as f32, j as f32, k as f32) * s;
                    particles.push(x, Vec3A::ZERO, 1000.0);
                }
            }
        }
        let mut solver = Solver::new(prm, particles, Vec::new());
        solver.sort_particles();
        solver.query_walls();
        solver.compute_density_and_pressure();
        let p = &mut solver.particles;
        for (pr, x) in p.pressure.iter_mut().zip(&p.pos) {
            *pr = 5000.0 + grad_p.dot(*x);
        }
        solver.compute_accelerations();
        let p = &solver.particles;
        let centre = p.pos.iter().position(|x| x.length() < 1e-6).unwrap();
        (p.acc[centre], p.rho[centre])
    }

    /// The symmetric pair term, divided by the particle's gradient moment, turns a linear
    /// pressure field into exactly -grad p / rho on the rest lattice (where SPEC's spiky
    /// gradient alone falls 5.3 % short) and on a lattice compressed or stretched by 3 %.
    #[test]
    fn pair_term_gives_the_exact_gradient_of_a_linear_pressure() {
        let grad_p = Vec3A::new(300.0, -2000.0, -9810.0);
        for s in [0.02, 0.0194, 0.0206] {
            let (acc, rho) = centre_acceleration(s, grad_p);
            let want = -grad_p / rho;
            assert!(
                (acc - want).length() < 1e-4 * want.length(),
                "spacing {s}: {acc} vs {want}"
            );
        }
    }
}
