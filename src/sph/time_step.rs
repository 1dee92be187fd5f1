//! The time-step limits of docs/method.md (M8): CFL with the fastest particle or wall point,
//! the force limit and the viscous limit (SPEC sec. 2); DFSPH's rule and its landing on
//! frames, (M21).

use rayon::prelude::*;

use super::kernels::ViscosityLaplacian;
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
/// `previous_dt` the last step) and `wall_speed`, at most `params.dfsph.max_time_step` and
/// [`viscous_step_bound`] of `viscous_rate` (docs/method.md (M22)); `params.fixed_dt` when set. SPlisHSPlasH writes it cflFactor 0.4 2r / v_max, so its
/// default cflFactor 0.5 is cfl = 0.2 here.
pub fn cfl_time_step(
    params: &Params,
    particles: &Particles,
    wall_speed: f32,
    previous_dt: f32,
    viscous_rate: f32,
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
    (params.cfl * 2.0 * params.radius / vmax)
        .min(params.dfsph.max_time_step)
        .min(viscous_step_bound(viscous_rate))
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

/// SPEC eq. 7's coupling sum of a particle on the rest lattice (spacing 2r, every neighbour at
/// rho0): sum_j mu m lap W(r_ij) / rho0^2, the rate [`viscous_step_bound`] takes before any
/// packing exists (a fixed DFSPH step is checked against it). A denser packing sums more.
pub fn lattice_viscous_rate(params: &Params) -> f32 {
    let (s, h) = (2.0 * params.radius, params.h);
    let lap = ViscosityLaplacian::new(h);
    let n = (h / s).ceil() as i32;
    let mut sum = 0.0;
    for x in -n..=n {
        for y in -n..=n {
            for z in -n..=n {
                if (x, y, z) != (0, 0, 0) {
                    let r = s * ((x * x + y * y + z * z) as f32).sqrt();
                    sum += lap.lap(r);
                }
            }
        }
    }
    params.mu * params.mass * sum / (params.rho0 * params.rho0)
}

/// The step of a rule `rule` that must end by `max_dt` (a frame; docs/method.md (M21)): when
/// the frame is at most [`EQUAL_STEPS_WITHIN`] rules away, the interval split into the fewest
/// equal steps no longer than the rule (within [`LANDING_SLACK`], so that a rule that divides
/// the interval keeps its length), else the rule. Every step before a frame is then as long
/// as the others: none is cut short, and DFSPH's density solve, which corrects the error a
/// step starts with within the step's time, gives each the impulse of its length.
pub fn landing_step(rule: f32, max_dt: f32) -> f32 {
    let steps = (max_dt / (rule * (1.0 + LANDING_SLACK))).ceil().max(1.0);
    if steps > EQUAL_STEPS_WITHIN {
        rule
    } else {
        max_dt / steps
    }
}

/// How much longer than its rule a step may be to land on a frame: the f32 rounding of whole
/// steps leaves about 1e-9 s, which must not cost a step.
const LANDING_SLACK: f32 = 1e-4;

/// Whether a step of `dt` is what the rounding of f32 steps in f64 time leaves before a frame
/// (shorter than [`LANDING_SLACK`] rules) rather than a step of the run.
pub fn is_rounding_remainder(rule: f32, dt: f32) -> bool {
    dt < rule * LANDING_SLACK
}

/// The farthest frame, in rules, that the steps reach in equal lengths: the step changes by at
/// most a rule / 64 where a run starts dividing (a frame rate that slow, or a run's end).
const EQUAL_STEPS_WITHIN: f32 = 64.0;

#[cfg(test)]
mod tests {
    use super::*;

    /// (M22) on the rest lattice is 0.297 (2r)^2 / nu, the Gershgorin bound that
    /// docs/figures/viscous_step_lattice.py computes independently, with the lattice's mass
    /// rho0 (2r)^3 / S (M9).
    #[test]
    fn the_lattice_viscous_bound_is_the_figure_scripts() {
        let mut params = crate::sph::params::test_params(0.04);
        let s = 2.0 * params.radius;
        params.mass = params.rho0 * s * s * s / 1.0098;
        params.mu = 20.0;
        let nu = params.mu / params.rho0;
        let bound = viscous_step_bound(lattice_viscous_rate(&params)) * nu / (s * s);
        assert!((bound - 0.297).abs() < 0.002, "{bound} (2r)^2 / nu");
    }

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

    /// (M21): a frame interval that is a whole number of rules takes that many steps of the
    /// rule; any other takes one step more than whole rules fill, all of one length (within
    /// f32 rounding), none longer than the rule by more than the slack.
    #[test]
    fn frames_are_reached_in_equal_steps() {
        let twenty = steps_to(0.05, 0.005);
        assert_eq!(twenty.len(), 10);
        assert!(twenty.iter().all(|&dt| (dt / 0.005 - 1.0).abs() < 1e-6));
        assert_eq!(steps_to(0.1, 0.001).len(), 100);
        for frame in [
            0.05,
            1.0 / 30.0,
            1.0 / 19.9,
            1.0 / 60.0,
            1.0 / 15.0,
            0.0501,
            0.0549,
        ] {
            for rule in [0.005f32, 0.0043, 0.002] {
                let steps = steps_to(frame, rule);
                let whole = (frame / rule as f64 * (1.0 - 1e-4)).ceil() as usize;
                assert_eq!(steps.len(), whole, "{frame} s at {rule}");
                let shortest = steps.iter().copied().fold(f32::MAX, f32::min);
                let longest = steps.iter().copied().fold(0.0, f32::max);
                assert!(longest - shortest <= 1e-6 * longest, "{frame} s at {rule}");
                assert!(
                    longest <= rule * (1.0 + LANDING_SLACK),
                    "{frame} s at {rule}"
                );
            }
        }
    }

    /// A frame farther than [`EQUAL_STEPS_WITHIN`] rules is approached at the rule itself, so a
    /// run without frames (`max_dt` far away) steps at its rule.
    #[test]
    fn a_far_frame_leaves_the_rule() {
        assert_eq!(landing_step(0.0031, 1.0), 0.0031);
        assert_eq!(landing_step(0.0031, f32::MAX), 0.0031);
    }
}
