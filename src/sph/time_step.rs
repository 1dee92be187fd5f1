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
