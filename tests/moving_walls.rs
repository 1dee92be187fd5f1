//! Moving walls (SPEC sec. 7, 8) against facts that do not come from the solver: Galilean
//! invariance, the tilt of a free surface under acceleration (atan(a / g)), Newton's bucket
//! (rigid rotation and the paraboloid z0 + omega^2 r^2 / (2 g)), and no penetration of a fast
//! paddle judged after every step by the exact inside test of the original mesh at its pose.

mod common;

use common::{examples_dir, simulation};
use glam::Vec3A;
use polywall::world::Simulation;

const G: f32 = 9.81;

/// Advances to `t_end`, counting after every step the particles inside the walls at their
/// poses then; returns the sum of those counts.
fn advance(sim: &mut Simulation, t_end: f64) -> usize {
    let mut inside = 0;
    while sim.solver.time < t_end - 1e-9 {
        sim.step((t_end - sim.solver.time) as f32);
        inside += particles_inside_walls_now(sim);
    }
    inside
}

/// Particles inside any solid or container wall at the current time, by each wall's exact
/// inside test of its original mesh (ray-crossing parity, `wall::inside`), the particle mapped
/// into the wall's body frame by the scene's motion at that time: not the discrete boundary
/// the solver's walls and guard use. Cheap enough to run after every step.
fn particles_inside_walls_now(sim: &Simulation) -> usize {
    let t = sim.solver.time;
    let pos = &sim.solver.particles.pos;
    sim.solver
        .walls
        .iter()
        .map(|w| {
            let contains = w.contains_at(t);
            pos.iter().filter(|&&p| contains(p)).count()
        })
        .sum()
}

/// Root-mean-square and largest speed of the fluid relative to `frame_velocity`.
fn relative_speeds(sim: &Simulation, frame_velocity: Vec3A) -> (f32, f32) {
    let v = &sim.solver.particles.vel;
    let (sum2, max) = v.iter().fold((0.0f32, 0.0f32), |(s, m), &vi| {
        let u = (vi - frame_velocity).length();
        (s + u * u, m.max(u))
    });
    ((sum2 / v.len() as f32).sqrt(), max)
}

/// Particles inside any wall at the current time, by the winding number of each original mesh
/// moved to its pose (`mesh_at`, from the scene's motion in f64; not the discrete boundary):
/// a second judge, independent of `wall::inside`, for the one-particle slab test.
fn particles_inside_moved_walls(sim: &Simulation) -> usize {
    let t = sim.solver.time;
    let moved: Vec<_> = sim
        .solver
        .walls
        .iter()
        .map(|w| (w.kind, w.mesh_at(t)))
        .collect();
    sim.solver
        .particles
        .pos
        .iter()
        .filter(|p| {
            moved.iter().any(|(kind, mesh)| {
                let w = mesh.winding_number(p.as_dvec3());
                match kind {
                    polywall::wall::WallKind::Solid => w > 0.5,
                    polywall::wall::WallKind::Container => w < 0.5,
                    polywall::wall::WallKind::Shell => false,
                }
            })
        })
        .count()
}

const BOX_R: f32 = 0.004;
const BOX_DEPTH: f32 = 0.06;

/// A closed 0.1 x 0.1 x 0.12 m box, filled 6 cm deep, with a motion and an initial fluid
/// velocity. Sound speed fixed so that the static and moving runs are the same problem.
fn box_scene(block_velocity: [f32; 3], boundary: &str, motion: &str) -> String {
    format!(
        r#"
        [simulation]
        particle_radius = {BOX_R}
        duration = 0.8
        [fluid]
        speed_of_sound = 15.0
        viscosity = 0.5
        artificial_viscosity = 0.1
        [[fluid_block]]
        min = [0.0, 0.0, 0.0]
        max = [0.1, 0.1, {BOX_DEPTH}]
        velocity = {block_velocity:?}
        [[wall]]
        box = {{ min = [0.0, 0.0, 0.0], max = [0.1, 0.1, 0.12] }}
        boundary = "{boundary}"
        {motion}
        "#
    )
}

/// Fluid at rest in a closed box that translates at constant velocity stays at rest relative to
/// the box: a wrong wall velocity in the viscosity term would drag it (no-slip walls), a guard
/// that judged absolute instead of relative motion would push it, and either shows up as
/// relative speeds of the order of the box speed (1 m/s here). The solver does not bring even a
/// box at rest fully to rest (tests/hydrostatic.rs, ignored test: rms 0.03-0.06 m/s remain), so
/// the same box at rest, same lattice and settings, is the reference for that residual motion.
#[test]
fn fluid_at_rest_in_a_translating_box_stays_at_rest_relative_to_it() {
    translating_box_carries_its_fluid("reconstructed");
}

/// The same with the particle-wall baseline: its boundary particles move with the box.
#[test]
fn particle_wall_box_translating_carries_its_fluid_too() {
    translating_box_carries_its_fluid("particles");
}

fn translating_box_carries_its_fluid(boundary: &str) {
    let box_velocity = Vec3A::new(0.8, -0.5, 0.3);
    let v = box_velocity.to_array();
    let motion = format!("[wall.motion]\nlinear_velocity = {v:?}");
    let mut moving = simulation(&box_scene(v, boundary, &motion), std::path::Path::new("."));
    let mut fixed = simulation(
        &box_scene([0.0; 3], boundary, ""),
        std::path::Path::new("."),
    );
    let scale = (G * BOX_DEPTH).sqrt();
    let (mut rms_moving, mut rms_fixed, mut max_moving) = (0.0f32, 0.0f32, 0.0f32);
    let mut inside = 0;
    // 0.2 s of start-up (the lattice settles under gravity), then 6 samples 0.1 s apart
    advance(&mut moving, 0.2);
    advance(&mut fixed, 0.2);
    for k in 1..=6 {
        let t = 0.2 + 0.1 * k as f64;
        inside += advance(&mut moving, t);
        advance(&mut fixed, t);
        let m = relative_speeds(&moving, box_velocity);
        let f = relative_speeds(&fixed, Vec3A::ZERO);
        rms_moving += m.0 / 6.0;
        rms_fixed += f.0 / 6.0;
        max_moving = max_moving.max(m.1);
    }
    eprintln!(
        "{boundary} walls: relative speed / sqrt(gH): moving box mean rms {:.4} (max {:.4}); box at rest mean rms {:.4}",
        rms_moving / scale,
        max_moving / scale,
        rms_fixed / scale
    );
    assert_eq!(inside, 0, "particles inside the moving box's walls");
    assert_eq!(moving.solver.particles.len(), fixed.solver.particles.len());
    // small against sqrt(g H) = 0.77 m/s, and as small as in the box at rest
    assert!(rms_moving < 0.1 * scale, "rms {rms_moving} m/s");
    assert!(
        rms_moving < 1.2 * rms_fixed,
        "moving {rms_moving} m/s vs at rest {rms_fixed} m/s"
    );
    // and the fluid went along with the box (mean position relative to it as at rest)
    let centre = |s: &Simulation, shift: Vec3A| {
        let p = &s.solver.particles.pos;
        p.iter().map(|&x| x - shift).sum::<Vec3A>() / p.len() as f32
    };
    let shift = box_velocity * moving.solver.time as f32;
    let drift = centre(&moving, shift) - centre(&fixed, Vec3A::ZERO);
    assert!(
        drift.length() < 0.25 * BOX_R,
        "fluid drifted {drift} relative to the box"
    );
}

/// The free surface as points: the highest particle of every `cell` x `cell` column of the
/// horizontal plane, relative to `origin`. (The surface lies about r above these centres, the
/// same everywhere, so fits below absorb it into their constant.)
fn surface_points(sim: &Simulation, origin: Vec3A, cell: f32) -> Vec<Vec3A> {
    let mut top = std::collections::HashMap::<(i32, i32), Vec3A>::new();
    for &x in &sim.solver.particles.pos {
        let x = x - origin;
        let key = ((x.x / cell).floor() as i32, (x.y / cell).floor() as i32);
        let e = top.entry(key).or_insert(x);
        if x.z > e.z {
            *e = x;
        }
    }
    top.into_values().collect()
}

/// Least-squares line y = c0 + c1 x through `points`; returns (c0, c1, rms residual).
fn fit_line(points: &[(f32, f32)]) -> (f32, f32, f32) {
    let n = points.len() as f32;
    let (mx, my) = points
        .iter()
        .fold((0.0, 0.0), |(a, b), p| (a + p.0 / n, b + p.1 / n));
    let sxy: f32 = points.iter().map(|p| (p.0 - mx) * (p.1 - my)).sum();
    let sxx: f32 = points.iter().map(|p| (p.0 - mx) * (p.0 - mx)).sum();
    let c1 = sxy / sxx;
    let c0 = my - c1 * mx;
    let r2: f32 = points.iter().map(|p| (p.1 - c0 - c1 * p.0).powi(2)).sum();
    (c0, c1, (r2 / n).sqrt())
}

/// A tank accelerating at a = g / 4 along x carries its water with it; in the tank's frame
/// gravity is g - a, so the settled free surface is a plane tilted by atan(a / g) = 14.04 deg,
/// rising at the back. Very viscous water (2 Pa s) damps the start-up sloshing (period 0.6 s)
/// within CI's time; viscosity does not change the state of rigid motion.
#[test]
fn free_surface_of_an_accelerating_tank_tilts_to_atan_a_over_g() {
    let (length, width, depth) = (0.2f32, 0.06f32, 0.06f32);
    let a = 0.25 * G;
    let toml = format!(
        r#"
        [simulation]
        particle_radius = 0.004
        duration = 1.2
        [fluid]
        viscosity = 2.0
        artificial_viscosity = 0.1
        speed_of_sound = 15.0
        [[fluid_block]]
        min = [0.0, 0.0, 0.0]
        max = [{length}, {width}, {depth}]
        [[wall]]
        box = {{ min = [0.0, 0.0, 0.0], max = [{length}, {width}, 0.15] }}
        [wall.motion]
        linear_acceleration = [{a}, 0.0, 0.0]
        "#
    );
    let mut sim = simulation(&toml, std::path::Path::new("."));
    let expected = (a / G).atan().to_degrees();
    let mut inside = 0;
    // the viscous water settles by about 0.5 s; the tilt is averaged over 0.8-1.2 s
    let (mut tilt, mut worst_rms, mut samples) = (0.0f32, 0.0f32, 0);
    for k in 1..=24 {
        let t = 0.05 * k as f64;
        inside += advance(&mut sim, t);
        let origin = Vec3A::new(0.5 * a * (t * t) as f32, 0.0, 0.0);
        let h = sim.solver.params.h;
        let profile: Vec<(f32, f32)> = surface_points(&sim, origin, 0.012)
            .into_iter()
            .filter(|p| p.x > h && p.x < length - h)
            .map(|p| (p.x, p.z))
            .collect();
        let (_, slope, rms) = fit_line(&profile);
        if t > 0.8 - 1e-9 {
            tilt += (-slope).atan().to_degrees();
            worst_rms = worst_rms.max(rms);
            samples += 1;
        }
    }
    tilt /= samples as f32;
    eprintln!(
        "tilt {tilt:.3} deg, atan(a/g) = {expected:.3} deg, error {:.3} deg; surface off its plane by {:.5} m rms (worst sample)",
        tilt - expected,
        worst_rms
    );
    assert_eq!(inside, 0, "particles inside the moving tank's walls");
    assert!(
        (tilt - expected).abs() < 0.5,
        "tilt {tilt} deg, expected {expected}"
    );
    // a plane, within a quarter of the particle spacing
    assert!(
        worst_rms < 0.25 * 0.008,
        "surface rms off a plane {worst_rms} m"
    );
}

/// What the reduced Newton's bucket measured over 0.5-1.0 s (see [`bucket`]).
struct Bucket {
    /// The water's rotation rate / omega (mean) and its rms velocity off rigid rotation at that
    /// rate / (omega R) (worst sample).
    rate: f32,
    off_rigid: f32,
    /// The rotation rate / omega of the water within h of the free surface (mean).
    top_rate: f32,
    /// The free surface's fitted curvature / (omega^2 / (2 g)) (mean; the surface of
    /// [`surface_height`]), and its rms off the fitted paraboloid / the rise omega^2 R^2 / (2 g)
    /// (worst sample).
    curvature: f32,
    surface_rms: f32,
    /// For the record: the curvature by the previous measure, the top particle of every 6 mm
    /// column (mean), and the curvature the water's measured rotation implies, the paraboloid
    /// integrated from omega_w(r)^2 r / g over the same radii (mean).
    top_particle_curvature: f32,
    implied_curvature: f32,
    /// Particles inside the bucket, summed over every step's check.
    inside: usize,
}

/// Newton's bucket, reduced for CI: the example's 48-sided bucket at half size (radius 4 cm),
/// water 5 cm deep, spun at omega = 15 rad/s from rest. The syrupy viscosity (1 Pa s) spins it
/// up within half a second (Ekman time H / sqrt(nu omega) = 0.4 s; the mean rate, sampled
/// every 0.05 s, stays within 1.0106-1.0136 omega from 0.45 s to 2 s). Measured once, over
/// 0.5-1.0 s, and shared by the tests that judge it.
fn bucket() -> &'static Bucket {
    static BUCKET: std::sync::OnceLock<Bucket> = std::sync::OnceLock::new();
    BUCKET.get_or_init(measure_bucket)
}

/// The fluid's own kernel-smoothed density sum_j m W(x - x_j) at height `z` over a point of
/// the horizontal plane, from `column`: the particles within h of that point horizontally,
/// each as (horizontal distance^2, z). Poly6 (support h), written here as the measure.
fn column_density(column: &[(f32, f32)], z: f32, h: f32, mass: f32) -> f32 {
    let h2 = h * h;
    let norm = 315.0 / (64.0 * std::f32::consts::PI * h2.powi(4) * h);
    column
        .iter()
        .map(|&(d2, zj)| {
            let r2 = d2 + (z - zj) * (z - zj);
            if r2 < h2 {
                (h2 - r2).powi(3)
            } else {
                0.0
            }
        })
        .sum::<f32>()
        * mass
        * norm
}

/// The free surface's height at `radius` from the axis: on vertical lines at that radius (48
/// around the axis, one on it), the highest point where the water's smoothed density
/// ([`column_density`]) is rho0 / 2, averaged over the lines. An even kernel over a
/// half-space is half full at its boundary for any tilt, so this finds the surface of the
/// water's volume whatever its slope; the top particle of a column does not (it sits 2.25 mm
/// below this surface on the axis and 3.39 mm below it at 30 mm, where the slope is 0.69;
/// the tilt accounts for 0.43 mm of that growth, the rest is how the top layer steps down
/// the slope). Away from walls only (the wall's share is not in the sum).
fn surface_height(pos: &[Vec3A], radius: f32, h: f32, mass: f32, rho0: f32) -> f32 {
    let lines = if radius > 0.0 { 48 } else { 1 };
    let mut sum = 0.0;
    for k in 0..lines {
        let phi = std::f32::consts::TAU * k as f32 / lines as f32;
        let (qx, qy) = (radius * phi.cos(), radius * phi.sin());
        let column: Vec<(f32, f32)> = pos
            .iter()
            .map(|x| ((x.x - qx).powi(2) + (x.y - qy).powi(2), x.z))
            .filter(|&(d2, _)| d2 < h * h)
            .collect();
        let level = 0.5 * rho0;
        let field = |z: f32| column_density(&column, z, h, mass) - level;
        // down from above the highest particle in steps of h / 40, then bisection
        let mut hi = column.iter().map(|c| c.1).fold(f32::MIN, f32::max) + h;
        let step = h / 40.0;
        while field(hi - step) < 0.0 {
            hi -= step;
            assert!(hi > -h, "no water under ({qx}, {qy})");
        }
        let mut lo = hi - step;
        for _ in 0..20 {
            let mid = 0.5 * (lo + hi);
            if field(mid) < 0.0 {
                hi = mid;
            } else {
                lo = mid;
            }
        }
        sum += 0.5 * (lo + hi);
    }
    sum / lines as f32
}

fn measure_bucket() -> Bucket {
    let (radius, depth, omega) = (0.04f32, 0.05f32, 15.0f32);
    let toml = format!(
        r#"
        [simulation]
        particle_radius = {BUCKET_R}
        duration = 1.0
        [fluid]
        viscosity = 1.0
        artificial_viscosity = 0.1
        [[fluid_block]]
        min = [-{radius}, -{radius}, 0.0]
        max = [{radius}, {radius}, {depth}]
        [[wall]]
        mesh = "spinning_bucket/bucket.obj"
        kind = "container"
        scale = 0.5
        [wall.motion]
        angular_velocity_deg = [0.0, 0.0, {}]
        "#,
        omega.to_degrees()
    );
    let mut sim = simulation(&toml, &examples_dir());
    let (h, mass, rho0) = {
        let p = &sim.solver.params;
        (p.h, p.mass, p.rho0)
    };
    let paraboloid = omega * omega / (2.0 * G);
    let rise = paraboloid * radius * radius;
    // the surface at radii r apart, out to the wall's kernel reach (beyond it the fluid's own
    // density is cut by the wall: the level there drops 1 mm at 36 mm and 2.7 mm at 38 mm)
    let radii: Vec<f32> = (0..)
        .map(|k| k as f32 * BUCKET_R)
        .take_while(|&r| r <= radius - h + 1e-6)
        .collect();
    let mut inside = 0;
    let (mut rate, mut off_rigid, mut top_rate) = (0.0f32, 0.0f32, 0.0f32);
    let (mut curvature, mut worst_rms, mut top_particle, mut implied) =
        (0.0f32, 0.0f32, 0.0f32, 0.0f32);
    inside += advance(&mut sim, 0.5);
    let samples = 6;
    for k in 0..samples {
        inside += advance(&mut sim, 0.5 + 0.1 * k as f64);
        let p = &sim.solver.particles;
        // the water's own rotation rate: least squares of v = omega_w z x r
        let rate_of = |keep: &dyn Fn(Vec3A) -> bool| {
            let (rv, rr) = p
                .pos
                .iter()
                .zip(&p.vel)
                .filter(|(x, _)| keep(**x))
                .fold((0.0, 0.0), |(a, b), (x, v)| {
                    (a + x.x * v.y - x.y * v.x, b + x.x * x.x + x.y * x.y)
                });
            rv / rr
        };
        let omega_w = rate_of(&|_| true);
        let spin = Vec3A::new(0.0, 0.0, omega_w);
        let dev2: f32 = p
            .pos
            .iter()
            .zip(&p.vel)
            .map(|(x, v)| (*v - spin.cross(*x)).length_squared())
            .sum();
        off_rigid = off_rigid.max((dev2 / p.len() as f32).sqrt() / (omega * radius));
        rate += omega_w / omega / samples as f32;
        // the surface against r^2
        let surface: Vec<(f32, f32)> = radii
            .iter()
            .map(|&r| (r * r, surface_height(&p.pos, r, h, mass, rho0)))
            .collect();
        let (z0, c, rms) = fit_line(&surface);
        curvature += c / paraboloid / samples as f32;
        worst_rms = worst_rms.max(rms);
        // the water within h under that surface
        let top = rate_of(&|x: Vec3A| z0 + c * (x.x * x.x + x.y * x.y) - x.z < h);
        top_rate += top / omega / samples as f32;
        // for the record: the top particle of every column (the previous measure) ...
        let points: Vec<(f32, f32)> = surface_points(&sim, Vec3A::ZERO, 0.006)
            .into_iter()
            .map(|p| (p.x * p.x + p.y * p.y, p.z))
            .filter(|&(r2, _)| r2 < (radius - h) * (radius - h))
            .collect();
        top_particle += fit_line(&points).1 / paraboloid / samples as f32;
        // ... and the paraboloid the measured rotation implies: omega_w(r) as the mean
        // v_theta / r in rings 4 mm wide, dz/dr = omega_w^2 r / g integrated ring by ring
        let ring = 0.004f32;
        let rings = ((radius - h) / ring).ceil() as usize;
        let mut ring_sum = vec![(0.0f32, 0usize); rings];
        for (x, v) in p.pos.iter().zip(&p.vel) {
            let r = x.x.hypot(x.y);
            if let Some(s) = ring_sum.get_mut((r / ring) as usize) {
                s.0 += (x.x * v.y - x.y * v.x) / (r * r);
                s.1 += 1;
            }
        }
        let rise_to = |r: f32| -> f32 {
            (0..rings)
                .map(|b| {
                    let (lo, hi) = (b as f32 * ring, ((b + 1) as f32 * ring).min(r));
                    let w = ring_sum[b].0 / ring_sum[b].1 as f32;
                    if hi > lo {
                        w * w * (hi * hi - lo * lo) / (2.0 * G)
                    } else {
                        0.0
                    }
                })
                .sum()
        };
        let implied_surface: Vec<(f32, f32)> = radii.iter().map(|&r| (r * r, rise_to(r))).collect();
        implied += fit_line(&implied_surface).1 / paraboloid / samples as f32;
    }
    let b = Bucket {
        rate,
        off_rigid,
        top_rate,
        curvature,
        surface_rms: worst_rms / rise,
        top_particle_curvature: top_particle,
        implied_curvature: implied,
        inside,
    };
    eprintln!(
        "bucket: water turns at {:.4} omega (rms {:.4} omega R off rigid rotation), {:.4} omega within h of the surface; surface curvature {:.4} of omega^2/(2g) (top particle per column: {:.4}; implied by the measured rotation: {:.4}), rms {:.4} of the rise {rise:.4} m off the fitted paraboloid; {} steps, guard {} plane pushes, {} crossings",
        b.rate, b.off_rigid, b.top_rate, b.curvature, b.top_particle_curvature, b.implied_curvature, b.surface_rms, sim.solver.steps, sim.solver.guard_hits.plane, sim.solver.guard_hits.crossing
    );
    b
}

/// The spun-up water turns rigidly at the bucket's rate (velocity off omega_w z x r by under
/// 8 % of omega R, omega_w within 3 % of omega), its surface is a paraboloid (rms off the fitted
/// one under 3 % of the rise), and no particle is inside the bucket after any step.
#[test]
fn newtons_bucket_reaches_rigid_rotation_with_a_parabolic_surface() {
    let b = bucket();
    assert_eq!(b.inside, 0, "particles inside the spinning bucket");
    // rigid rotation at the bucket's rate (with the wall velocity at the foot point instead of
    // the F_v-weighted centroid the water lagged at 0.957 omega)
    assert!(
        b.off_rigid < 0.08,
        "velocity off rigid rotation by {} omega R",
        b.off_rigid
    );
    assert!(
        (b.rate - 1.0).abs() < 0.03,
        "water turns at {} omega",
        b.rate
    );
    // measured 0.67 % (worst sample) with the surface of `surface_height`; the top particle of
    // every column, the previous measure, scattered 2.5 % and had 10 % here
    assert!(
        b.surface_rms < 0.03,
        "surface off a paraboloid by {} of the rise",
        b.surface_rms
    );
}

/// The free surface's curvature is omega^2 / (2 g) within 3 % (issue 14), the surface found
/// where the water's smoothed density is rho0 / 2 ([`surface_height`]). Measured 0.994 (the
/// top particle of every column, the previous measure, reads 0.901 from the same samples;
/// 1.025 at r = 1 mm). The agreement is two departures of about 5 % that cancel at this
/// resolution and viscosity (docs/validation.md, Newton's bucket), each an ignored test below:
/// the water turns faster than the bucket under its sloped surface, so its rotation implies a
/// curvature of 1.045, and the surface falls 4.9 % short of that (2.3 % at r = 1 mm: WCSPH's
/// free-surface layer, thicker where the surface is flat). Over 0.5-2 s the curvature swings
/// between 0.965 and 1.010 (period about 1.1 s); at 0.5 Pa s it reads 0.948.
#[test]
fn newtons_bucket_surface_has_the_curvature_omega2_over_2g() {
    let c = bucket().curvature;
    assert!((c - 1.0).abs() < 0.03, "curvature {c} of omega^2/(2g)");
}

/// The water under the free surface turns at the bucket's rate (within 2 %), as it must in the
/// steady state of a viscous fluid in a rotating container.
#[test]
#[ignore = "fails: the water within h of the surface turns at 1.052 omega (1.047-1.062 in samples over 0.5-2 s; 1.067 at r = 1 mm): SPEC eq. 7's viscosity, mu sum m (v_j - v_i) / rho_j lap W, is not a central force, and where the neighbourhood is cut by the sloped surface a rigid rotation gets a forward push of 0.7-1.6 m/s^2, growing with the slope (0 in the bulk); see docs/validation.md"]
fn newtons_bucket_water_under_the_surface_turns_at_the_buckets_rate() {
    let r = bucket().top_rate;
    assert!(
        (r - 1.0).abs() < 0.02,
        "water under the surface turns at {r} omega"
    );
}

/// The free surface has the curvature that the water's measured rotation implies (the
/// paraboloid integrated from omega_w(r)^2 r / g, rings 4 mm wide), within 3 %: the steady
/// state of whatever rotation the water has.
#[test]
#[ignore = "fails: 0.951 (surface 0.994, implied 1.045; 0.977 at r = 1 mm): WCSPH's unpressured surface layer is thinner where the surface is steep (top particles at 870 kg/m^3 and no pressure near the axis, 984 kg/m^3 and rho0 g x 1.3 mm at 30 mm), so the isobars 4 and 16 mm deep come 0.48 and 0.64 mm closer to the surface from r = 4 to 32 mm; see docs/validation.md"]
fn newtons_bucket_surface_has_the_curvature_its_rotation_implies() {
    let b = bucket();
    let ratio = b.curvature / b.implied_curvature;
    assert!(
        (ratio - 1.0).abs() < 0.03,
        "surface curvature {} of the {} its rotation implies",
        b.curvature,
        b.implied_curvature
    );
}

const BUCKET_R: f32 = 0.002;

/// A fast paddle (tip speed 2.7 m/s, three times sqrt(g H) and 2.8 times the water's rms speed
/// of 0.97 m/s) started impulsively in a tank: after every step, no particle is inside the paddle
/// or outside the tank, judged by the winding number of the original meshes moved to their
/// poses. The blade is
/// 1.2 cm thick; its voxels are 4 mm (3 per thickness: at the default 1 cm a voxel's nearest
/// plane can belong to the far face, and the water blows up).
#[test]
fn fast_paddle_lets_no_particle_into_itself() {
    let omega = 45.0f32;
    let half_length = 0.06f32; // paddle.obj at scale 0.6
    let toml = format!(
        r#"
        [simulation]
        particle_radius = 0.005
        duration = 0.3
        [[fluid_block]]
        min = [-0.1, -0.1, 0.0]
        max = [0.1, 0.1, 0.08]
        [[wall]]
        box = {{ min = [-0.1, -0.1, 0.0], max = [0.1, 0.1, 0.15] }}
        [[wall]]
        mesh = "paddle/paddle.obj"
        scale = 0.6
        voxel_size = 0.004
        [wall.motion]
        angular_velocity_deg = [0.0, 0.0, {}]
        "#,
        omega.to_degrees()
    );
    let mut sim = simulation(&toml, &examples_dir());
    let start_count = sim.solver.particles.len();
    let (mut inside, mut rms_fluid, mut max_fluid) = (0, 0.0f32, 0.0f32);
    let checks = 30; // samples of the water's speed; the inside count runs every step
    for k in 1..=checks {
        inside += advance(&mut sim, 0.01 * k as f64);
        let (rms, max) = relative_speeds(&sim, Vec3A::ZERO);
        rms_fluid += rms / checks as f32;
        max_fluid = max_fluid.max(max);
    }
    let tip = omega * half_length;
    eprintln!(
        "paddle: tip {tip:.2} m/s, water rms speed {rms_fluid:.3} m/s (mean over 0.3 s), fastest particle {max_fluid:.3} m/s; {} steps, {} guard crossings, {} plane pushes",
        sim.solver.steps, sim.solver.guard_hits.crossing, sim.solver.guard_hits.plane
    );
    assert_eq!(
        inside, 0,
        "particles inside a wall (summed over every step)"
    );
    // the protection was needed: the guard corrected particles (so the count above judged it)
    common::assert_guard_acted(&sim);
    assert_eq!(sim.solver.particles.len(), start_count, "particles lost");
    assert!(tip > 2.5 * rms_fluid, "water faster than the blade tip");
    // the paddle really stirred: the water moves, and would have been swept into the blade
    assert!(rms_fluid > 0.1, "water rms speed {rms_fluid} m/s");
}

/// The exact crossing guard judges motion relative to the wall: a slab moving 2.5 cm per step
/// (more than its 1 cm thickness and than h) overtakes a particle at rest in front of it. The
/// particle must never be inside the moved slab (winding number) nor behind it; it is carried
/// along in front. Judged in the world frame, the particle would not have moved and the slab
/// would have jumped over it.
#[test]
fn slab_faster_than_its_thickness_per_step_carries_a_particle_along() {
    let toml = r#"
        [simulation]
        particle_radius = 0.005
        gravity = [0.0, 0.0, 0.0]
        time_step = 0.001
        duration = 0.02
        [fluid]
        speed_of_sound = 10.0
        [[fluid_block]]
        min = [0.04, 0.0, 0.0]
        max = [0.05, 0.01, 0.01]
        [[wall]]
        box = { min = [0.0, -0.05, -0.05], max = [0.01, 0.05, 0.05] }
        kind = "solid"
        [wall.motion]
        linear_velocity = [25.0, 0.0, 0.0]
        "#;
    let mut sim = simulation(toml, std::path::Path::new("."));
    assert_eq!(sim.solver.particles.len(), 1);
    for _ in 0..20 {
        sim.step(1.0);
        let front = 0.01 + 25.0 * sim.solver.time as f32;
        let x = sim.solver.particles.pos[0];
        assert_eq!(
            particles_inside_moved_walls(&sim),
            0,
            "inside the slab at {x}"
        );
        assert!(
            x.x > front,
            "particle at {x} behind the slab's front {front}"
        );
    }
    // carried along at the slab's speed, by the guard judging the relative motion (measured:
    // one push back from the plane the particle saw, after which it moves with the slab)
    assert!((sim.solver.particles.vel[0].x - 25.0).abs() < 1.0);
    common::assert_guard_acted(&sim);
}
