//! Physical and numerical constants of one simulation, and the method choices a scene makes.

use glam::Vec3A;
use serde::Deserialize;

use super::kernels::DensityKernel;

/// Which pair of pressure terms the solver uses (`[fluid] pressure_terms`).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum PressureTerms {
    /// Energy-consistent terms: the wall term of docs/method.md (M1) and the symmetric pair
    /// term (M2) with SPEC's spiky gradient, divided by the pair's gradient moment (M3).
    #[default]
    Consistent,
    /// SPEC sec. 2-3 as written: Müller's spiky-gradient pair force and the mirror wall force
    /// p_i F_p(alpha) n. Not the gradient of any energy: next to walls it pumps energy in.
    Spec,
}

/// How a particle samples a reconstructed wall's density weight (`[simulation] wall_density`).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum WallDensity {
    /// The kernel integrated over the true solid from the faces within h (docs/method.md
    /// (M15)-(M16)): exact at edges, vertices and thin plates; a shell wall falls back to
    /// `Smooth`.
    #[default]
    Exact,
    /// Blended over the voxel grid (docs/method.md (M5)-(M6)): continuous across plane switches.
    Smooth,
    /// SPEC sec. 4.3: the nearest voxel's plane alone.
    Nearest,
}

/// Which pressure solver runs the step (`[simulation] solver`).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default, Deserialize, clap::ValueEnum)]
#[serde(rename_all = "lowercase")]
pub enum SolverKind {
    /// Weakly compressible SPH with the Tait equation ([`crate::pressure::wcsph`]).
    #[default]
    #[value(help = "weakly compressible SPH, Tait equation")]
    Wcsph,
    /// Divergence-free SPH, Bender & Koschier 2015/2017 ([`crate::pressure::dfsph`]).
    #[value(help = "divergence-free SPH, Bender & Koschier 2015/2017")]
    Dfsph,
}

impl SolverKind {
    /// The scene-file name of the solver.
    pub fn name(self) -> &'static str {
        match self {
            SolverKind::Wcsph => "wcsph",
            SolverKind::Dfsph => "dfsph",
        }
    }

    /// The default CFL number of the solver's step rule: WCSPH's (M8) lambda, or DFSPH's
    /// dt = cfl 2r / v_max with SPlisHSPlasH's cflFactor 0.5 times its fixed 0.4.
    pub fn default_cfl(self) -> f64 {
        match self {
            SolverKind::Wcsph => 0.4,
            SolverKind::Dfsph => 0.2,
        }
    }

    /// The default guard gap, in r: WCSPH's wall layer sits at r, half a lattice spacing, as
    /// in the lattice itself; DFSPH's wall contact weight ((M18)) holds its layer near r, and
    /// its guard at r / 2 stays a fallback.
    pub fn default_wall_gap(self) -> f64 {
        match self {
            SolverKind::Wcsph => 1.0,
            SolverKind::Dfsph => 0.5,
        }
    }
}

/// DFSPH's stopping rules, step cap and pair cache (`[simulation]` keys of the same names;
/// the cache's in MiB).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct DfsphParams {
    /// Stop the constant-density solve when the mean predicted compression (rho* - rho0)/rho0
    /// is below this (a fraction: 0.0005 = 0.05 %).
    pub max_density_error: f32,
    /// Nor stop it while any particle's predicted compression is above this (a fraction:
    /// 0.01 = 1 %).
    pub peak_density_error: f32,
    /// Stop the divergence-free solve when the mean rate of compression dt (Drho/Dt)/rho0 is
    /// below this (a fraction per step).
    pub max_divergence_error: f32,
    /// Iterations the constant-density solve always makes.
    pub min_iterations: u32,
    /// Whether the constant-density solve is warm-started (docs/method.md (M23)).
    pub density_warm_start: bool,
    /// Whether the start lattice is settled before the first step (docs/method.md (M24)).
    pub settle_start: bool,
    /// Iterations after which either solve stops.
    pub max_iterations: u32,
    /// Upper bound of the CFL step (s).
    pub max_time_step: f32,
    /// Most bytes the cache of neighbour pairs may take ([`crate::sph::pairs`]); the pairs
    /// beyond it are found again in every pass over them. `None`: the automatic budget,
    /// [`crate::sph::pairs::auto_budget`].
    pub pair_cache_bytes: Option<usize>,
}

impl Default for DfsphParams {
    fn default() -> Self {
        DfsphParams {
            max_density_error: 0.0005,
            peak_density_error: 0.01,
            max_divergence_error: 0.001,
            min_iterations: 2,
            density_warm_start: true,
            settle_start: false,
            max_iterations: 100,
            max_time_step: 0.005,
            pair_cache_bytes: None,
        }
    }
}

/// Physical and numerical constants of one simulation.
#[derive(Clone, Debug)]
pub struct Params {
    /// Particle radius r: spacing 2r, support h = 4r, mass of docs/method.md (M9).
    pub radius: f32,
    pub h: f32,
    pub mass: f32,
    pub rho0: f32,
    /// Dynamic viscosity mu (Pa s).
    pub mu: f32,
    /// Speed of sound c of the Tait equation.
    pub sound_speed: f32,
    pub gravity: Vec3A,
    /// CFL number: lambda of docs/method.md (M8) for WCSPH, the factor of 2r / v_max for DFSPH.
    pub cfl: f32,
    /// A fixed step replaces the limits of (M8) when set.
    pub fixed_dt: Option<f32>,
    /// Minimum distance to a wall plane that the guard restores (SPEC sec. 8, (M14)).
    pub wall_gap: f32,
    /// Monaghan's artificial viscosity alpha of (M10) (0 = off).
    pub artificial_viscosity: f32,
    pub pressure_terms: PressureTerms,
    pub wall_density: WallDensity,
    /// The kernel of the density sums and the walls' density weights.
    pub density_kernel: DensityKernel,
    /// A reconstructed wall adds its contact weight to the density (docs/method.md (M18)); set
    /// for DFSPH, whose density constraint needs it to hold the wall layer.
    pub wall_contact: bool,
    /// DFSPH's stopping rules and step cap (unused by WCSPH).
    pub dfsph: DfsphParams,
}

/// Parameters for unit tests: water with SPEC's h = 4r, no gravity.
#[cfg(test)]
pub(crate) fn test_params(h: f32) -> Params {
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
        wall_density: WallDensity::Exact,
        density_kernel: DensityKernel::Poly6,
        wall_contact: false,
        dfsph: DfsphParams::default(),
    }
}
