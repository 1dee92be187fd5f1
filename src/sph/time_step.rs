//! The time-step limits of docs/method.md (M8): CFL with the fastest particle or wall point,
//! the force limit and the viscous limit (SPEC sec. 2).

use rayon::prelude::*;

use super::params::Params;
use super::particles::Particles;

/// The largest stable step for `particles` whose accelerations are current, with `wall_speed`
/// an upper bound of every wall point's speed; `params.fixed_dt` when set.
pub fn stable_time_step(params: &Params, particles: &Particles, wall_speed: f32) -> f32 {
    if let Some(dt) = params.fixed_dt {
        return dt;
    }
    let (vmax2, amax2) = particles
        .vel
        .par_iter()
        .zip(particles.acc.par_iter())
        .map(|(v, a)| (v.length_squared(), a.length_squared()))
        .reduce(|| (0.0, 0.0), |a, b| (a.0.max(b.0), a.1.max(b.1)));
    // a moving wall's points count among the speeds: relative motion must stay resolved
    let cfl = params.cfl * params.h / (params.sound_speed + vmax2.sqrt().max(wall_speed));
    let force = 0.25 * (params.h / amax2.sqrt().max(1e-12)).sqrt();
    let viscous = 0.125 * params.h * params.h * params.rho0 / params.mu.max(1e-12);
    cfl.min(force).min(viscous)
}

/// DFSPH's step (SPlisHSPlasH's CFL rule): dt = cfl 2r / v_max with v_max the largest of
/// |v + a dt_prev| over the particles (`a` the non-pressure acceleration of this step,
/// `previous_dt` the last step) and `wall_speed`, at most `params.dfsph.max_time_step`;
/// `params.fixed_dt` when set. SPlisHSPlasH writes it cflFactor 0.4 2r / v_max, so its
/// default cflFactor 0.5 is cfl = 0.2 here.
pub fn cfl_time_step(
    params: &Params,
    particles: &Particles,
    wall_speed: f32,
    previous_dt: f32,
) -> f32 {
    if let Some(dt) = params.fixed_dt {
        return dt;
    }
    let vmax2 = particles
        .vel
        .par_iter()
        .zip(particles.acc.par_iter())
        .map(|(v, a)| (*v + *a * previous_dt).length_squared())
        .reduce(|| 0.0, f32::max);
    let vmax = vmax2.sqrt().max(wall_speed).max(1e-9);
    (params.cfl * 2.0 * params.radius / vmax).min(params.dfsph.max_time_step)
}
