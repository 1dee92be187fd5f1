//! The SPH core, independent of walls: kernels, neighbour search, the particle arrays, the
//! resolution and parameters of a simulation, the equation of state, the time-step limits and
//! the phase timings (SPEC sec. 2; docs/method.md).

pub mod eos;
pub mod kernels;
pub mod neighbours;
pub mod ordered_sum;
mod pair_block;
pub mod pairs;
pub mod params;
pub mod particles;
pub mod resolution;
pub mod time_step;
pub mod timings;
