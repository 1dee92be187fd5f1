//! The fluid's surface as a triangle mesh, reconstructed from particle positions with
//! splashsurf (SPH density field on a marching-cubes grid), with the particles' velocity
//! interpolated onto its vertices, written as VTK (`.vtu`), OBJ and PLY.
//!
//! Parameters (see [`SurfaceParams::for_particles`]): splashsurf's particle volume is the cube
//! (2r)^3, which is exactly polywall's lattice spacing 2r, so with polywall's rest density the
//! interior of a settled fluid has splashsurf density ~ rest density. Its compact support
//! radius is taken equal to the solver's support h = 4r (splashsurf's "smoothing length" 2r),
//! so the surface sees the same neighbourhood the solver does: smaller (< 3r) leaves holes and
//! bumps at a free surface where the spacing opens up, larger rounds corners and shrinks thin
//! sheets. See [`SurfaceParams::for_particles`] for the cube size and iso value and the
//! measurements behind them.

use std::path::{Path, PathBuf};

use anyhow::{Context, Result};
use glam::Vec3A;
use splashsurf_lib::io::{obj_format, ply_format};
use splashsurf_lib::mesh::{MeshAttribute, MeshWithData, TriMesh3d};
use splashsurf_lib::nalgebra::Vector3;
use splashsurf_lib::sph_interpolation::SphInterpolator;
use splashsurf_lib::{Parameters, SpatialDecomposition};

use super::fields::MeshRef;
use super::up_axis::UpAxis;
use super::vtk::write_mesh_vtu;

/// Surface reconstruction parameters, in absolute units (metres, kg/m^3).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SurfaceParams {
    pub particle_radius: f32,
    pub rest_density: f32,
    /// Kernel support of the density field (splashsurf's compact support radius).
    pub support_radius: f32,
    /// Edge of the marching-cubes grid cells.
    pub cube_size: f32,
    /// The surface is where the SPH density equals this fraction of `rest_density`.
    pub iso_threshold: f32,
}

impl SurfaceParams {
    /// Defaults for polywall particles of radius `r` (spacing 2r, solver support 4r): support
    /// 4r, cube 0.5r, iso 0.6 (splashsurf's own default threshold).
    ///
    /// Measured on a 20 x 20 x 10 lattice block at spacing 2r (tests/readers.rs), enclosed
    /// volume against count x (2r)^3: iso 0.5 +3.5 %, 0.55 +1.3 %, **0.6 -0.8 %**, 0.65 -2.9 %
    /// (cube 0.5r; 0.75r gives the same volumes within 0.1 % with half the triangles). At 0.6
    /// the flat faces lie 0.15r outside the nominal boundary (r beyond the last particle layer)
    /// and the rounded edges and corners give that back, so the surface holds the fluid's
    /// volume; lower values also swell gaps and glue splashes together, higher ones open holes
    /// in thin sheets. Cube 0.5r (8 cubes across the kernel) keeps corners and thin sheets
    /// smooth; use 0.75r where file size or time matters more (0.1 s vs 0.07 s for 4,000
    /// particles here).
    pub fn for_particles(r: f32, rest_density: f32) -> Self {
        Self {
            particle_radius: r,
            rest_density,
            support_radius: 4.0 * r,
            cube_size: 0.5 * r,
            iso_threshold: 0.6,
        }
    }
}

/// A reconstructed surface: vertices, outward triangles and the velocity at each vertex.
#[derive(Clone, Debug, Default)]
pub struct SurfaceMesh {
    pub vertices: Vec<[f64; 3]>,
    pub triangles: Vec<[u32; 3]>,
    pub velocity: Vec<[f32; 3]>,
}

impl SurfaceMesh {
    pub fn vertex_count(&self) -> usize {
        self.vertices.len()
    }

    pub fn triangle_count(&self) -> usize {
        self.triangles.len()
    }

    pub fn as_mesh_ref(&self) -> MeshRef<'_> {
        MeshRef {
            vertices: &self.vertices,
            triangles: &self.triangles,
        }
    }
}

/// Reconstructs the surface around `positions` and interpolates `velocities` (same length)
/// onto its vertices (SPH with Shepard normalisation, so the truncated kernel at the surface
/// does not scale velocities down). No particles gives an empty mesh.
pub fn reconstruct(
    positions: &[Vec3A],
    velocities: &[Vec3A],
    params: &SurfaceParams,
) -> Result<SurfaceMesh> {
    anyhow::ensure!(
        positions.len() == velocities.len(),
        "{} velocities for {} particles",
        velocities.len(),
        positions.len()
    );
    if positions.is_empty() {
        return Ok(SurfaceMesh::default());
    }
    let pos: Vec<Vector3<f32>> = positions
        .iter()
        .map(|p| Vector3::new(p.x, p.y, p.z))
        .collect();
    let mut sp = Parameters::new(
        params.particle_radius,
        params.support_radius,
        params.cube_size,
    );
    sp.rest_density = params.rest_density;
    sp.iso_surface_threshold = params.iso_threshold;
    // the caller's rayon pool decides the threads; the subdomain decomposition is splashsurf's
    // default and fast for any size
    sp.spatial_decomposition = SpatialDecomposition::default();
    let recon = splashsurf_lib::reconstruct_surface::<i64, f32>(&pos, &sp)
        .map_err(|e| anyhow::anyhow!("surface reconstruction failed: {e}"))?;

    let densities = match recon.particle_densities {
        Some(d) if d.len() == pos.len() => d,
        _ => vec![params.rest_density; pos.len()],
    };
    let mass = params.rest_density * (2.0 * params.particle_radius).powi(3);
    let interpolator = SphInterpolator::new(&pos, &densities, mass, params.support_radius);
    let vel: Vec<Vector3<f32>> = velocities
        .iter()
        .map(|v| Vector3::new(v.x, v.y, v.z))
        .collect();
    let mesh = recon.mesh;
    let vertex_velocity = interpolator.interpolate_vector_quantity(&vel, &mesh.vertices, true);

    let triangles = mesh
        .triangles
        .iter()
        .map(|t| t.map(|v| u32::try_from(v).expect("surface meshes stay below 2^32 vertices")))
        .collect();
    Ok(SurfaceMesh {
        vertices: mesh
            .vertices
            .iter()
            .map(|v| [v.x as f64, v.y as f64, v.z as f64])
            .collect(),
        triangles,
        velocity: vertex_velocity.iter().map(|v| [v.x, v.y, v.z]).collect(),
    })
}

/// The files a surface can be written as.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum SurfaceFormat {
    /// VTK XML UnstructuredGrid with VTK_TRIANGLE cells and point data `velocity`.
    Vtu,
    /// Wavefront OBJ: vertices and faces only (OBJ has no per-vertex data).
    Obj,
    /// Binary PLY with `velocity_x velocity_y velocity_z` per vertex.
    Ply,
}

impl SurfaceFormat {
    pub fn extension(self) -> &'static str {
        match self {
            SurfaceFormat::Vtu => "vtu",
            SurfaceFormat::Obj => "obj",
            SurfaceFormat::Ply => "ply",
        }
    }
}

/// Writes `surface` as `stem.<ext>` for each format (the stem's folder must exist) and returns
/// the paths written.
pub fn write_surface(
    stem: &Path,
    surface: &SurfaceMesh,
    formats: &[SurfaceFormat],
    up: UpAxis,
) -> Result<Vec<PathBuf>> {
    let mut written = Vec::new();
    for &format in formats {
        let path = stem.with_extension(format.extension());
        match format {
            SurfaceFormat::Vtu => write_mesh_vtu(
                &path,
                &surface.as_mesh_ref(),
                &[("velocity", &surface.velocity)],
                up,
            )?,
            SurfaceFormat::Obj | SurfaceFormat::Ply => {
                let mesh = TriMesh3d {
                    vertices: surface
                        .vertices
                        .iter()
                        .map(|&v| {
                            let [x, y, z] = up.map(v);
                            Vector3::new(x as f32, y as f32, z as f32)
                        })
                        .collect(),
                    triangles: surface
                        .triangles
                        .iter()
                        .map(|t| t.map(|v| v as usize))
                        .collect(),
                };
                let mut data = MeshWithData::new(mesh);
                if format == SurfaceFormat::Ply {
                    let v: Vec<Vector3<f32>> = surface
                        .velocity
                        .iter()
                        .map(|&v| Vector3::from(up.map(v)))
                        .collect();
                    data = data.with_point_data(MeshAttribute::new_real_vector3("velocity", v));
                    ply_format::mesh_to_ply(&data, &path)
                } else {
                    obj_format::mesh_to_obj(&data, &path)
                }
                .with_context(|| format!("cannot write {}", path.display()))?;
            }
        }
        written.push(path);
    }
    Ok(written)
}
