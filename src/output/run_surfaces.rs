//! `polywall surface`: the fluid's surface rebuilt after a run from its PLY frames, with the
//! particle radius and rest density its `summary.json` records.

use std::path::{Path, PathBuf};

use anyhow::{bail, Context, Result};
use glam::Vec3A;

use super::frames::{numbered_frames, read_frame};
use super::pvd::PvdCollection;
use super::surface::{reconstruct, write_surface, SurfaceFormat, SurfaceParams};
use super::up_axis::UpAxis;

/// Which frames to rebuild: `Some(n)` frame n, `None` with `all` every frame, else the last.
pub struct SurfaceSelection {
    pub frame: Option<usize>,
    pub all: bool,
}

/// One surface written: frame number, time, counts and files.
pub struct SurfaceWritten {
    pub frame: usize,
    pub time: f64,
    pub vertices: usize,
    pub triangles: usize,
    pub files: Vec<PathBuf>,
}

/// Reconstructs the selected frames of `run_dir` into `out_dir` (`surface_NNNNN.{vtu,obj,ply}`
/// and `surface.pvd`).
pub fn surface_run(
    run_dir: &Path,
    selection: &SurfaceSelection,
    out_dir: &Path,
    up: UpAxis,
) -> Result<Vec<SurfaceWritten>> {
    let params = run_surface_params(run_dir)?;
    let frames = numbered_frames(&run_dir.join("frames"))?;
    let chosen: Vec<&(usize, PathBuf)> = match selection {
        SurfaceSelection { frame: Some(n), .. } => frames.iter().filter(|f| f.0 == *n).collect(),
        SurfaceSelection { all: true, .. } => frames.iter().collect(),
        _ => frames.last().into_iter().collect(),
    };
    if chosen.is_empty() {
        bail!("{}: no such frame", run_dir.join("frames").display());
    }
    std::fs::create_dir_all(out_dir)
        .with_context(|| format!("cannot create {}", out_dir.display()))?;
    let mut pvd = PvdCollection::new(out_dir.join("surface.pvd"));
    let formats = [SurfaceFormat::Vtu, SurfaceFormat::Obj, SurfaceFormat::Ply];
    let mut written = Vec::new();
    for (n, path) in chosen {
        let frame = read_frame(path)?;
        let pos: Vec<Vec3A> = frame.particles.iter().map(|p| Vec3A::from(p.pos)).collect();
        let vel: Vec<Vec3A> = frame.particles.iter().map(|p| Vec3A::from(p.vel)).collect();
        let mesh = reconstruct(&pos, &vel, &params)?;
        let stem = format!("surface_{n:05}");
        let files = write_surface(&out_dir.join(&stem), &mesh, &formats, up)?;
        pvd.push(frame.time, &format!("{stem}.vtu"))?;
        written.push(SurfaceWritten {
            frame: *n,
            time: frame.time,
            vertices: mesh.vertex_count(),
            triangles: mesh.triangle_count(),
            files,
        });
    }
    Ok(written)
}

/// The surface parameters of the run in `run_dir`, from the particle radius and rest density
/// its `summary.json` records (`polywall surface` and `polywall render --surface` share them).
pub fn run_surface_params(run_dir: &Path) -> Result<SurfaceParams> {
    let summary_path = run_dir.join("summary.json");
    let text = std::fs::read_to_string(&summary_path).with_context(|| {
        format!(
            "cannot read {} (the run's particle radius)",
            summary_path.display()
        )
    })?;
    let summary: serde_json::Value = serde_json::from_str(&text)
        .with_context(|| format!("{}: not JSON", summary_path.display()))?;
    let number = |key: &str| {
        summary[key].as_f64().with_context(|| {
            format!(
                "{}: no {key} (written by polywall 0.2 and later)",
                summary_path.display()
            )
        })
    };
    Ok(SurfaceParams::for_particles(
        number("particle_radius")? as f32,
        number("rest_density")? as f32,
    ))
}
