//! Newton's bucket (SPEC sec. 7), reduced for CI: water spun up in a rotating container turns
//! rigidly at the container's rate and its free surface is the paraboloid
//! z0 + omega^2 r^2 / (2 g), facts that do not come from the solver; for both pressure solvers.
//! The moving walls' other checks are in tests/moving_walls.rs.

mod common;

use common::{advance, examples_dir, fit_line, simulation_with, surface_points};
use glam::Vec3A;
use polywall::sph::params::SolverKind;

const G: f32 = 9.81;
const BUCKET_R: f32 = 0.002;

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
/// 0.5-1.0 s per solver, and shared by the tests that judge it.
fn bucket(solver: SolverKind) -> &'static Bucket {
    static BUCKETS: [std::sync::OnceLock<Bucket>; 2] = [const { std::sync::OnceLock::new() }; 2];
    BUCKETS[solver as usize].get_or_init(|| measure_bucket(solver))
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

fn measure_bucket(solver: SolverKind) -> Bucket {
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
    let mut sim = simulation_with(&toml, &examples_dir(), solver);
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
        "bucket, {}: water turns at {:.4} omega (rms {:.4} omega R off rigid rotation), {:.4} omega within h of the surface; surface curvature {:.4} of omega^2/(2g) (top particle per column: {:.4}; implied by the measured rotation: {:.4}), rms {:.4} of the rise {rise:.4} m off the fitted paraboloid; {} steps, guard {} plane pushes, {} crossings",
        solver.name(), b.rate, b.off_rigid, b.top_rate, b.curvature, b.top_particle_curvature, b.implied_curvature, b.surface_rms, sim.solver.steps, sim.solver.guard_hits.plane, sim.solver.guard_hits.crossing
    );
    b
}

/// The spun-up water turns rigidly at the bucket's rate (velocity off omega_w z x r by under
/// 8 % of omega R, omega_w within 3 % of omega), its surface is a paraboloid (rms off the fitted
/// one under 3 % of the rise), and no particle is inside the bucket after any step.
fn rigid_rotation_with_a_parabolic_surface(solver: SolverKind) {
    let b = bucket(solver);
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

both_solvers!(
    rigid_rotation_with_a_parabolic_surface,
    newtons_bucket_reaches_rigid_rotation_with_a_parabolic_surface,
    newtons_bucket_reaches_rigid_rotation_with_a_parabolic_surface_dfsph,
);

/// The free surface's curvature is omega^2 / (2 g) within 3 % (issue 14), the surface found
/// where the water's smoothed density is rho0 / 2 ([`surface_height`]). Measured 0.994 (the
/// top particle of every column, the previous measure, reads 0.901 from the same samples;
/// 1.025 at r = 1 mm). The agreement is two departures of about 5 % that cancel at this
/// resolution and viscosity (docs/validation.md, Newton's bucket), each an ignored test below:
/// the water turns faster than the bucket under its sloped surface, so its rotation implies a
/// curvature of 1.045, and the surface falls 4.9 % short of that (2.3 % at r = 1 mm: WCSPH's
/// free-surface layer, thicker where the surface is flat). Over 0.5-2 s the curvature swings
/// between 0.965 and 1.010 (period about 1.1 s); at 0.5 Pa s it reads 0.948.
fn curvature_omega2_over_2g(solver: SolverKind) {
    let c = bucket(solver).curvature;
    assert!((c - 1.0).abs() < 0.03, "curvature {c} of omega^2/(2g)");
}

both_solvers!(
    curvature_omega2_over_2g,
    newtons_bucket_surface_has_the_curvature_omega2_over_2g,
    newtons_bucket_surface_has_the_curvature_omega2_over_2g_dfsph,
);

/// The water under the free surface turns at the bucket's rate (within 2 %), as it must in the
/// steady state of a viscous fluid in a rotating container.
fn water_under_the_surface_turns_at_the_buckets_rate(solver: SolverKind) {
    let r = bucket(solver).top_rate;
    assert!(
        (r - 1.0).abs() < 0.02,
        "water under the surface turns at {r} omega"
    );
}

both_solvers!(
    water_under_the_surface_turns_at_the_buckets_rate,
    #[ignore = "fails: the water within h of the surface turns at 1.052 omega (1.047-1.062 in samples over 0.5-2 s; 1.067 at r = 1 mm): SPEC eq. 7's viscosity, mu sum m (v_j - v_i) / rho_j lap W, is not a central force, and where the neighbourhood is cut by the sloped surface a rigid rotation gets a forward push of 0.7-1.6 m/s^2, growing with the slope (0 in the bulk); see docs/validation.md"]
    newtons_bucket_water_under_the_surface_turns_at_the_buckets_rate,
    #[ignore = "fails with DFSPH: the water within h of the surface turns at 1.047 omega over 0.5-1.0 s (1.046 with the nearest-point contact weight, 1.045 before the contact limit (M20), 1.041 before the wall contact weight (M18)) (the same viscosity as WCSPH's); see docs/validation.md"]
    newtons_bucket_water_under_the_surface_turns_at_the_buckets_rate_dfsph,
);

/// The free surface has the curvature that the water's measured rotation implies (the
/// paraboloid integrated from omega_w(r)^2 r / g, rings 4 mm wide), within 3 %: the steady
/// state of whatever rotation the water has.
fn curvature_its_rotation_implies(solver: SolverKind) {
    let b = bucket(solver);
    let ratio = b.curvature / b.implied_curvature;
    assert!(
        (ratio - 1.0).abs() < 0.03,
        "surface curvature {} of the {} its rotation implies",
        b.curvature,
        b.implied_curvature
    );
}

both_solvers!(
    curvature_its_rotation_implies,
    #[ignore = "fails: 0.951 (surface 0.994, implied 1.045; 0.977 at r = 1 mm): WCSPH's unpressured surface layer is thinner where the surface is steep (top particles at 870 kg/m^3 and no pressure near the axis, 984 kg/m^3 and rho0 g x 1.3 mm at 30 mm), so the isobars 4 and 16 mm deep come 0.48 and 0.64 mm closer to the surface from r = 4 to 32 mm; see docs/validation.md"]
    newtons_bucket_surface_has_the_curvature_its_rotation_implies,
    /// DFSPH passes (0.983: surface 1.003, implied 1.020) since the contact weight comes from
    /// the bucket's faces' integrals; it read 0.963 with the nearest-point form.
    newtons_bucket_surface_has_the_curvature_its_rotation_implies_dfsph,
);
