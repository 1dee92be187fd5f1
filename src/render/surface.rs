//! The fluid drawn as its surface (`polywall render --surface`): the frame's particles
//! reconstructed into a closed mesh with splashsurf, as `polywall surface` does, each triangle
//! facing the camera filled in the speed colour of its vertices, lit from the upper left.

use anyhow::Result;
use glam::{DVec3, Vec3A};
use tiny_skia::{Color, Pixmap};

use super::canvas::{fill, solid, speed_colour, triangle_path, Camera};
use crate::output::frames::Frame;
use crate::output::surface::{reconstruct, SurfaceMesh, SurfaceParams};

/// A frame's surface with each triangle's unit outward normal.
pub(super) struct SurfaceImage {
    mesh: SurfaceMesh,
    normals: Vec<DVec3>,
}

impl SurfaceImage {
    /// Reconstructs the surface of `frame`'s particles with `params`.
    pub(super) fn of_frame(frame: &Frame, params: &SurfaceParams) -> Result<SurfaceImage> {
        let pos: Vec<Vec3A> = frame.particles.iter().map(|p| Vec3A::from(p.pos)).collect();
        let vel: Vec<Vec3A> = frame.particles.iter().map(|p| Vec3A::from(p.vel)).collect();
        let mesh = reconstruct(&pos, &vel, params)?;
        let normals = (0..mesh.triangles.len())
            .map(|t| {
                let [a, b, c] = corners(&mesh, t);
                (b - a).cross(c - a).normalize_or_zero()
            })
            .collect();
        Ok(SurfaceImage { mesh, normals })
    }

    /// (depth of the centre, triangle) of each triangle facing the camera: the surface is
    /// closed and its normals point out, so the far-facing ones are hidden behind the rest.
    pub(super) fn visible<'a>(
        &'a self,
        camera: &'a Camera,
    ) -> impl Iterator<Item = (f64, usize)> + 'a {
        (0..self.mesh.triangles.len())
            .filter(|&t| self.normals[t].dot(camera.dir) < 0.0)
            .map(|t| {
                let [a, b, c] = corners(&self.mesh, t);
                (camera.depth((a + b + c) / 3.0), t)
            })
    }

    /// Triangle `t`, opaque, in the speed colour of its vertices' mean velocity on the run's
    /// scale `max_speed`, darkened by how far it turns from the light.
    pub(super) fn draw_triangle(
        &self,
        pixmap: &mut Pixmap,
        camera: &Camera,
        t: usize,
        max_speed: f32,
    ) {
        let [i, j, k] = self.mesh.triangles[t].map(|v| v as usize);
        let v = &self.mesh.velocity;
        let mean: [f32; 3] = std::array::from_fn(|c| (v[i][c] + v[j][c] + v[k][c]) / 3.0);
        let speed = (mean[0].powi(2) + mean[1].powi(2) + mean[2].powi(2)).sqrt();
        // a light over the viewer's left shoulder: faces towards it full, away from it dim,
        // none black, so the colour (the speed) still reads in the shadow
        let light = (camera.up * 0.6 - camera.right * 0.4 - camera.dir).normalize();
        let shade = (0.35 + 0.65 * self.normals[t].dot(light).max(0.0)) as f32;
        let rgb = speed_colour(speed / max_speed).map(|c| c * shade);
        let Some(path) = triangle_path(corners(&self.mesh, t).map(|p| camera.project(p))) else {
            return;
        };
        let mut paint =
            solid(Color::from_rgba(rgb[0], rgb[1], rgb[2], 1.0).unwrap_or(Color::BLACK));
        // anti-aliased neighbours would let the background show through every shared edge
        paint.anti_alias = false;
        fill(pixmap, &path, &paint);
    }
}

fn corners(mesh: &SurfaceMesh, t: usize) -> [DVec3; 3] {
    mesh.triangles[t].map(|v| DVec3::from_array(mesh.vertices[v as usize]))
}
