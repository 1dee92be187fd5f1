//! The time-step limits of docs/method.md (M8): CFL with the fastest particle or wall point,
//! the force limit and the viscous limit (SPEC sec. 2); DFSPH's rule and its landing on
//! frames, (M21).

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

/// The longest step at which explicit viscous terms stay stable, `rate` the largest over the
/// particles of the sum of its coupling coefficients c_ij (a_i = sum_j c_ij (v_j - v_i), c
/// symmetric): forward Euler on dv/dt = -L v, L the coefficients' graph Laplacian, is stable
/// for dt lambda_max(L) <= 2, and Gershgorin bounds lambda_max(L) by 2 rate. (M8)'s
/// 0.125 h^2 rho0 / mu is the rest lattice's own boundary (0.511 (2r)^2 / nu by its Fourier
/// modes), without margin for a denser packing; this bound is about 0.6 of it there.
pub fn viscous_step_bound(rate: f32) -> f32 {
    1.0 / rate.max(1e-12)
}

/// The step of a rule `rule` that must end by `max_dt` (a frame; docs/method.md (M21)):
/// `max_dt` when it is within [`LANDING_SLACK`] of the rule, so that steps of a rule that
/// divides the frame interval land on the frame instead of leaving the remainder of their
/// rounding (about 1e-9 s before each frame at the 5 ms cap); half of `max_dt` when a whole
/// step would leave less than rule / [`MAX_CUT_RATIO`]; else the rule.
pub fn landing_step(rule: f32, max_dt: f32) -> f32 {
    if max_dt <= rule * (1.0 + LANDING_SLACK) {
        max_dt
    } else if max_dt < rule * (1.0 + 1.0 / MAX_CUT_RATIO) {
        0.5 * max_dt
    } else {
        rule
    }
}

/// How much longer than its rule a step may be to land on a frame.
const LANDING_SLACK: f32 = 1e-4;

/// The time the density solve of a step of `dt` runs at, `rule` the step's rule (docs/method.md
/// (M21)): rule^2 / dt, so that a step cut short to land on a frame gives the fluid the
/// pressure impulse of its own length, at most [`MAX_CUT_RATIO`] rules; the rule itself for a
/// step within [`LANDING_SLACK`] of it (a whole step that lands on the frame).
pub fn density_solve_time(rule: f32, dt: f32) -> f32 {
    if dt >= rule * (1.0 - LANDING_SLACK) {
        rule
    } else {
        rule * (rule / dt).min(MAX_CUT_RATIO)
    }
}

/// The largest rule / dt that (M21) follows: a shorter cut solves at this many rules, where
/// the solve's tolerance still ends it in a few iterations.
const MAX_CUT_RATIO: f32 = 8.0;

#[cfg(test)]
mod tests {
    use super::*;

    /// Steps of `rule` from 0 to `frame` as `polywall run` takes them (f32 steps, f64 time,
    /// done within 1e-9 s): the steps' lengths.
    fn steps_to(frame: f64, rule: f32) -> Vec<f32> {
        let (mut t, mut steps) = (0.0f64, Vec::new());
        while t < frame - 1e-9 {
            let dt = landing_step(rule, ((frame - t) as f32).max(1e-9));
            t += dt as f64;
            steps.push(dt);
        }
        steps
    }

    /// (M21): a frame interval that is a whole number of rules takes that many steps; any other
    /// ends with no step shorter than an eighth of the rule; none is longer than the rule by
    /// more than the slack.
    #[test]
    fn frames_are_landed_without_slivers() {
        assert_eq!(steps_to(0.05, 0.005).len(), 10);
        assert_eq!(steps_to(0.1, 0.001).len(), 100);
        for frame in [0.05, 1.0 / 30.0, 1.0 / 19.9, 1.0 / 60.0, 0.0501, 0.0549] {
            for rule in [0.005f32, 0.0043, 0.001, 0.0001] {
                let steps = steps_to(frame, rule);
                let shortest = steps.iter().copied().fold(f32::MAX, f32::min);
                let longest = steps.iter().copied().fold(0.0, f32::max);
                assert!(
                    shortest >= rule / MAX_CUT_RATIO,
                    "{frame} s at {rule}: {shortest}"
                );
                assert!(
                    longest <= rule * (1.0 + LANDING_SLACK),
                    "{frame} s at {rule}"
                );
            }
        }
    }

    /// (M21): a step of the rule, or within the slack of it, solves at the rule exactly (so
    /// that it is unchanged); a cut to a fraction k of it at rule / k, down to an eighth.
    #[test]
    fn the_density_solve_time_scales_the_cut() {
        assert_eq!(density_solve_time(0.005, 0.005), 0.005);
        assert_eq!(density_solve_time(0.005, 0.005 * (1.0 - 1e-6)), 0.005);
        assert!((density_solve_time(0.005, 0.0025) - 0.01).abs() < 1e-9);
        assert_eq!(density_solve_time(0.005, 1e-9), 0.005 * MAX_CUT_RATIO);
    }
}
