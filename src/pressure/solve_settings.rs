//! What one of DFSPH's two solves iterates with ([`super::dfsph`]): its source's scale, its
//! warm start's cap (none for a cold start), the stored sum's scale, its stopping tolerances
//! and least iterations.

use crate::sph::params::Params;

/// Largest warm-start value of the density solve's dt sum beta, times rho0 (SPlisHSPlasH's
/// 0.00025 in its units), and of the divergence solve's sum beta, times rho0 (its 0.5).
const WARM_LIMIT_DENSITY: f32 = 2.5e-4;
const WARM_LIMIT_DIVERGENCE: f32 = 0.5;

/// Which of the two solves runs.
#[derive(Clone, Copy, PartialEq)]
pub enum Solve {
    Divergence,
    Density,
}

/// What one solve iterates with: the factor from the source to beta, the warm start's cap
/// (`None`: the solve starts cold), the stopping tolerances on the mean source and on the
/// largest (`None`: the mean alone), the least iterations, and the factor the step's sum of
/// beta is stored with (free of dt: sum beta for the divergence solve, dt sum beta for
/// density).
pub struct SolveSettings {
    pub scale: f32,
    pub warm_limit: Option<f32>,
    pub tolerance: f64,
    pub peak_tolerance: Option<f32>,
    pub min_iterations: u32,
    pub stored_scale: f32,
}

impl SolveSettings {
    pub fn of(solve: Solve, prm: &Params, dt: f32) -> SolveSettings {
        let rho0 = prm.rho0;
        match solve {
            Solve::Divergence => SolveSettings {
                scale: 1.0,
                warm_limit: Some(WARM_LIMIT_DIVERGENCE / rho0),
                tolerance: (prm.dfsph.max_divergence_error * rho0 / dt) as f64,
                peak_tolerance: None,
                min_iterations: 1,
                stored_scale: 1.0,
            },
            Solve::Density => SolveSettings {
                scale: 1.0 / dt,
                // (M23): warm, SPlisHSPlasH's rule, unless `density_warm_start = false`
                warm_limit: prm
                    .dfsph
                    .density_warm_start
                    .then_some(WARM_LIMIT_DENSITY / rho0),
                tolerance: (prm.dfsph.max_density_error * rho0) as f64,
                // a mean of 0.05 % leaves a landing column's middle 2 % compressed (157k dam
                // break, docs/dfsph.md, session 20)
                peak_tolerance: Some(prm.dfsph.peak_density_error * rho0),
                min_iterations: prm.dfsph.min_iterations,
                stored_scale: dt,
            },
        }
    }
}
