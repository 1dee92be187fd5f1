//! Wall meshes posed at a frame: the rigid transform of `walls.json` (x' = R x + T, R the unit
//! quaternion [qx, qy, qz, qw]) applied to the t = 0 mesh, for the per-frame wall series.

/// Applies x' = R x + T to every vertex; `rotation` = [qx, qy, qz, qw], normalised here.
pub fn pose_vertices(
    vertices: &[[f64; 3]],
    translation: [f64; 3],
    rotation: [f64; 4],
) -> Vec<[f64; 3]> {
    let q = glam::DQuat::from_array(rotation).normalize();
    let t = glam::DVec3::from_array(translation);
    vertices
        .iter()
        .map(|&v| (q * glam::DVec3::from_array(v) + t).to_array())
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn quarter_turn_about_z_then_shift() {
        let h = std::f64::consts::FRAC_1_SQRT_2;
        let p = pose_vertices(&[[1.0, 0.0, 0.0]], [0.0, 0.0, 2.0], [0.0, 0.0, h, h]);
        let e = [0.0, 1.0, 2.0];
        for k in 0..3 {
            assert!((p[0][k] - e[k]).abs() < 1e-12, "{p:?}");
        }
    }
}
