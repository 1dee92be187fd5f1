//! The frame series a run writes in the formats `[output]` asks for, beside the PLY frames:
//! VTK particles with a `.pvd` collection, posed wall meshes per frame (VTK series and OBJ
//! sequences for moving walls), Houdini bgeo, and reconstructed surfaces.

use std::path::{Path, PathBuf};

use anyhow::{Context, Result};
use serde::{Deserialize, Serialize};

use super::bgeo::write_particles_bgeo;
use super::fields::{MeshRef, ParticleFields};
use super::pose::pose_vertices;
use super::pvd::PvdCollection;
use super::surface::{reconstruct, write_surface, SurfaceFormat, SurfaceParams};
use super::up_axis::UpAxis;
use super::vtk::{write_mesh_vtu, write_particles_vtu};
use super::walls::{file_label, write_obj, Transform};
use crate::boundary::Wall;
use crate::sph::particles::Particles;
use crate::wall::TriMesh;

/// A per-frame file format (`[output] formats`).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum FrameFormat {
    /// Binary PLY point clouds ([`super::frames`]), always Z-up: `render` and `surface` read them.
    Ply,
    /// VTK XML `.vtu` per frame, `particles.pvd`, walls posed per frame.
    Vtk,
    /// Houdini's classic binary geometry, gzip-compressed `.bgeo.gz`.
    Bgeo,
}

/// What `[output]` asks for beyond the PLY frames.
#[derive(Clone, Debug)]
pub struct SeriesOptions {
    pub formats: Vec<FrameFormat>,
    pub surface: bool,
    pub up: UpAxis,
}

/// The entries of a run's `.pvd` collections.
#[derive(Clone, Debug, Default, Serialize, Deserialize)]
pub struct SeriesEntries {
    pub particles: Vec<(f64, String)>,
    pub walls: Vec<Vec<(f64, String)>>,
    pub surface: Option<Vec<(f64, String)>>,
}

/// One wall's posed-mesh series.
struct WallSeries {
    /// File-name stem, `<index>_<label>`.
    stem: String,
    vertices: Vec<[f64; 3]>,
    triangles: Vec<[u32; 3]>,
    moving: bool,
    pvd: PvdCollection,
}

/// The open series of one run.
pub struct FrameSeries {
    out_dir: PathBuf,
    options: SeriesOptions,
    particles_pvd: PvdCollection,
    walls: Vec<WallSeries>,
    surface: Option<(SurfaceParams, PvdCollection)>,
}

impl FrameSeries {
    /// Creates the folders the series need; `radius` and `rho0` set the surface's parameters.
    pub fn new(
        out_dir: &Path,
        walls: &[Wall],
        options: SeriesOptions,
        (radius, rho0): (f32, f32),
    ) -> Result<FrameSeries> {
        for sub in ["frames", "walls", "surface"] {
            let dir = out_dir.join(sub);
            let needed = match sub {
                "surface" => options.surface,
                _ => true,
            };
            if needed {
                std::fs::create_dir_all(&dir)
                    .with_context(|| format!("cannot create {}", dir.display()))?;
            }
        }
        let walls = walls
            .iter()
            .enumerate()
            .map(|(i, w)| WallSeries {
                stem: format!("{i}_{}", file_label(&w.label)),
                vertices: w.mesh.vertices.iter().map(|v| v.to_array()).collect(),
                triangles: w.mesh.triangles.clone(),
                moving: w.is_moving(),
                pvd: PvdCollection::new(
                    out_dir.join(format!("walls_{i}_{}.pvd", file_label(&w.label))),
                ),
            })
            .collect();
        let surface = options.surface.then(|| {
            (
                SurfaceParams::for_particles(radius, rho0),
                PvdCollection::new(out_dir.join("surface.pvd")),
            )
        });
        Ok(FrameSeries {
            out_dir: out_dir.to_path_buf(),
            particles_pvd: PvdCollection::new(out_dir.join("particles.pvd")),
            options,
            walls,
            surface,
        })
    }

    /// What the `.pvd` collections list so far (kept in checkpoints).
    pub fn entries(&self) -> SeriesEntries {
        SeriesEntries {
            particles: self.particles_pvd.entries().to_vec(),
            walls: self
                .walls
                .iter()
                .map(|w| w.pvd.entries().to_vec())
                .collect(),
            surface: self.surface.as_ref().map(|(_, pvd)| pvd.entries().to_vec()),
        }
    }

    /// Continues the collections of a resumed run from `entries`.
    pub fn resume(&mut self, entries: SeriesEntries) -> Result<()> {
        let reopen = |pvd: &mut PvdCollection, e: Vec<(f64, String)>| -> Result<()> {
            *pvd = PvdCollection::resume(pvd.path().to_path_buf(), e)?;
            Ok(())
        };
        reopen(&mut self.particles_pvd, entries.particles)?;
        for (w, e) in self.walls.iter_mut().zip(entries.walls) {
            reopen(&mut w.pvd, e)?;
        }
        if let (Some((_, pvd)), Some(e)) = (&mut self.surface, entries.surface) {
            reopen(pvd, e)?;
        }
        Ok(())
    }

    /// Writes frame `frame` at `time` in every requested format except PLY.
    pub fn write(
        &mut self,
        frame: usize,
        time: f64,
        particles: &Particles,
        walls: &[Wall],
    ) -> Result<()> {
        let fields = ParticleFields {
            position: &particles.pos,
            velocity: &particles.vel,
            density: &particles.rho,
            pressure: &particles.pressure,
            id: &particles.id,
        };
        let up = self.options.up;
        if self.options.formats.contains(&FrameFormat::Vtk) {
            let name = format!("frames/frame_{frame:05}.vtu");
            write_particles_vtu(&self.out_dir.join(&name), &fields, up)?;
            self.particles_pvd.push(time, &name)?;
            self.write_walls(frame, time, walls)?;
        }
        if self.options.formats.contains(&FrameFormat::Bgeo) {
            let path = self
                .out_dir
                .join(format!("frames/frame_{frame:05}.bgeo.gz"));
            write_particles_bgeo(&path, &fields, up)?;
        }
        if let Some((params, pvd)) = &mut self.surface {
            let mesh = reconstruct(&particles.pos, &particles.vel, params)?;
            let stem = format!("surface/surface_{frame:05}");
            let formats = [SurfaceFormat::Vtu, SurfaceFormat::Obj, SurfaceFormat::Ply];
            write_surface(&self.out_dir.join(&stem), &mesh, &formats, up)?;
            pvd.push(time, &format!("{stem}.vtu"))?;
        }
        Ok(())
    }

    /// Each wall posed at `time`: a VTK file per frame and an OBJ sequence for a moving wall,
    /// one VTK file at frame 0 for a static one.
    fn write_walls(&mut self, frame: usize, time: f64, walls: &[Wall]) -> Result<()> {
        let up = self.options.up;
        for (series, wall) in self.walls.iter_mut().zip(walls) {
            if !series.moving && frame > 0 {
                continue;
            }
            let t = Transform::at(wall, time);
            let posed = pose_vertices(&series.vertices, t.translation, t.rotation);
            let stem = format!("walls/{}_{frame:05}", series.stem);
            let mesh = MeshRef {
                vertices: &posed,
                triangles: &series.triangles,
            };
            write_mesh_vtu(&self.out_dir.join(format!("{stem}.vtu")), &mesh, &[], up)?;
            series.pvd.push(time, &format!("{stem}.vtu"))?;
            if series.moving {
                let obj = TriMesh {
                    vertices: posed.iter().map(|&v| up.map(v).into()).collect(),
                    triangles: series.triangles.clone(),
                };
                write_obj(&self.out_dir.join(format!("{stem}.obj")), &obj)?;
            }
        }
        Ok(())
    }
}
