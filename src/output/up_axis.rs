//! Which axis points up in the written files. polywall simulates with Z up; Blender imports and
//! Houdini works with Y up, so every writer takes an [`UpAxis`] and maps positions and vectors
//! with the same proper rotation before writing.

use std::ops::Neg;
use std::str::FromStr;

/// The up axis of written files. `Z` writes the simulation's coordinates unchanged; `Y` applies
/// (x, y, z) -> (x, z, -y), a rotation by -90 deg about x (determinant +1, so handedness,
/// triangle orientation and outward normals are kept) that takes +Z to +Y.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum UpAxis {
    #[default]
    Z,
    Y,
}

impl UpAxis {
    /// Maps one position or vector (velocities, normals: all transform alike under a rotation).
    #[inline]
    pub fn map<T: Copy + Neg<Output = T>>(self, [x, y, z]: [T; 3]) -> [T; 3] {
        match self {
            UpAxis::Z => [x, y, z],
            UpAxis::Y => [x, z, -y],
        }
    }

    /// The inverse of [`UpAxis::map`]: file coordinates back to the simulation's.
    #[inline]
    pub fn unmap<T: Copy + Neg<Output = T>>(self, [x, y, z]: [T; 3]) -> [T; 3] {
        match self {
            UpAxis::Z => [x, y, z],
            UpAxis::Y => [x, -z, y],
        }
    }

    /// Maps a slice of glam vectors to arrays.
    pub fn map_all(self, v: &[glam::Vec3A]) -> Vec<[f32; 3]> {
        v.iter().map(|p| self.map(p.to_array())).collect()
    }
}

impl FromStr for UpAxis {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, Self::Err> {
        match s.trim().to_ascii_lowercase().as_str() {
            "z" => Ok(UpAxis::Z),
            "y" => Ok(UpAxis::Y),
            other => Err(format!("up axis must be \"z\" or \"y\", not {other:?}")),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn y_up_is_a_proper_rotation_taking_z_to_y() {
        let up = UpAxis::Y;
        assert_eq!(up.map([0.0, 0.0, 1.0]), [0.0, 1.0, -0.0]);
        let (ex, ey, ez) = (
            up.map([1.0, 0.0, 0.0]),
            up.map([0.0, 1.0, 0.0]),
            up.map([0.0f64, 0.0, 1.0]),
        );
        // columns of the matrix: det = ex . (ey x ez) = +1
        let cross = [
            ey[1] * ez[2] - ey[2] * ez[1],
            ey[2] * ez[0] - ey[0] * ez[2],
            ey[0] * ez[1] - ey[1] * ez[0],
        ];
        let det = ex[0] * cross[0] + ex[1] * cross[1] + ex[2] * cross[2];
        assert_eq!(det, 1.0);
        for v in [[1.0f32, 2.0, 3.0], [-0.5, 4.0, 0.25]] {
            assert_eq!(up.unmap(up.map(v)), v);
            assert_eq!(UpAxis::Z.map(v), v);
        }
        assert_eq!(up.map([1.0f32, 2.0, 3.0]), [1.0, 3.0, -2.0]);
    }

    #[test]
    fn parses_scene_values() {
        assert_eq!("y".parse::<UpAxis>().unwrap(), UpAxis::Y);
        assert_eq!(" Z ".parse::<UpAxis>().unwrap(), UpAxis::Z);
        assert!("x".parse::<UpAxis>().is_err());
    }
}
