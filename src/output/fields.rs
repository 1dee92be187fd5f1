//! Borrowed views of what the writers write: one frame's particle fields and one triangle
//! mesh. They hold plain slices (the solver's `Particles` vectors fit as they are), so the
//! writers depend on no solver type.

use anyhow::{bail, Result};
use glam::Vec3A;

/// One frame's particles, struct-of-arrays, all slices of the same length.
#[derive(Clone, Copy, Debug)]
pub struct ParticleFields<'a> {
    pub position: &'a [Vec3A],
    pub velocity: &'a [Vec3A],
    pub density: &'a [f32],
    pub pressure: &'a [f32],
    pub id: &'a [u32],
}

impl ParticleFields<'_> {
    pub fn len(&self) -> usize {
        self.position.len()
    }

    pub fn is_empty(&self) -> bool {
        self.position.is_empty()
    }

    /// Fails, naming the field, if a slice's length differs from the positions'.
    pub fn check(&self) -> Result<()> {
        let n = self.position.len();
        for (name, len) in [
            ("velocity", self.velocity.len()),
            ("density", self.density.len()),
            ("pressure", self.pressure.len()),
            ("id", self.id.len()),
        ] {
            if len != n {
                bail!("particle field {name} has {len} values for {n} particles");
            }
        }
        Ok(())
    }
}

/// A triangle mesh: vertices and 0-based counter-clockwise (outward) triangles.
#[derive(Clone, Copy, Debug)]
pub struct MeshRef<'a> {
    pub vertices: &'a [[f64; 3]],
    pub triangles: &'a [[u32; 3]],
}

impl MeshRef<'_> {
    /// Fails if a triangle names a vertex that does not exist.
    pub fn check(&self) -> Result<()> {
        let n = self.vertices.len();
        if let Some((t, tri)) = self
            .triangles
            .iter()
            .enumerate()
            .find(|(_, tri)| tri.iter().any(|&v| v as usize >= n))
        {
            bail!("triangle {t} {tri:?} names a vertex beyond the mesh's {n} vertices");
        }
        Ok(())
    }
}
