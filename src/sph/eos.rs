//! The Tait equation of state of weakly compressible SPH (SPEC sec. 2).

/// Exponent gamma of the Tait equation.
pub const TAIT_GAMMA: f32 = 7.0;

/// Tait stiffness B = rho0 c^2 / gamma.
pub fn tait_stiffness(rho0: f32, sound_speed: f32) -> f32 {
    rho0 * sound_speed * sound_speed / TAIT_GAMMA
}

/// p = B ((rho / rho0)^7 - 1), negative pressure clamped to 0 (no tensile instability).
#[inline(always)]
pub fn tait_pressure(rho: f32, rho0: f32, stiffness: f32) -> f32 {
    (stiffness * ((rho / rho0).powi(7) - 1.0)).max(0.0)
}
