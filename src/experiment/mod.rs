//! `polywall experiment NAME`: the seed paper's claims measured with both wall models on shipped
//! scenes, written up as `OUT/report.md` with tables and PNG figures (SPEC sec. 10).
//!
//! - `inclined_plane`: centre-of-mass acceleration on a free-slip ramp against g sin(theta).
//! - `mountain`: the paper's Fig. 8 scene: pictures, fluid left on the slopes, split by face.
//! - `hydrostatic`: density error against distance from the wall in a tank at rest.
//!
//! Every run goes through the normal `run` path (frames, walls.json, summary.json in its own
//! sub-directory), so each can be re-rendered or inspected afterwards.

pub mod hydrostatic;
pub mod inclined_plane;
pub mod mountain;

use std::fmt::Write as _;
use std::path::{Path, PathBuf};

use anyhow::{Context, Result};

use crate::boundary::BoundaryMethod;
use crate::output::frames::{read_frame, Frame};
use crate::run::summary::Summary;
use crate::run::{run, RunOptions};
use crate::scene::Scene;
use crate::world::Simulation;

#[derive(Clone, Copy, Debug, PartialEq, Eq, clap::ValueEnum)]
pub enum Experiment {
    InclinedPlane,
    Mountain,
    Hydrostatic,
}

/// Sets every wall of `scene` to the boundary model `method` (the two models compared).
pub fn set_boundary(scene: &mut Scene, method: BoundaryMethod) {
    for w in &mut scene.wall {
        w.boundary = method;
    }
}

/// A scene shipped in `examples/`, compiled in so that experiments run from any directory.
pub fn shipped_scene(toml: &str, base_dir: &Path) -> Result<Scene> {
    let mut scene = Scene::from_toml(toml).map_err(|e| anyhow::anyhow!("shipped scene: {e}"))?;
    scene.base_dir = base_dir.to_path_buf();
    scene
        .validate()
        .map_err(|e| anyhow::anyhow!("shipped scene: {e}"))?;
    Ok(scene)
}

/// A finished run: its summary and every frame.
pub struct RunResult {
    pub dir: PathBuf,
    pub summary: Summary,
    pub frames: Vec<Frame>,
}

/// Runs `scene` for its duration into `dir` (quietly) and reads its frames back.
pub fn simulate(scene: &Scene, dir: &Path) -> Result<RunResult> {
    let mut sim = Simulation::from_scene(scene)?;
    // an experiment owns its run directories: a rerun replaces them
    let opts = RunOptions {
        overwrite: true,
        ..RunOptions::for_scene(scene, dir)
    };

    let summary = run(&mut sim, &opts).with_context(|| format!("run in {}", dir.display()))?;
    let frames = (0..summary.frames)
        .map(|f| read_frame(&dir.join(format!("frames/frame_{f:05}.ply"))))
        .collect::<Result<Vec<_>>>()?;
    Ok(RunResult {
        dir: dir.to_path_buf(),
        summary,
        frames,
    })
}

/// Runs experiment `which` into `out_dir`, writing `report.md` there; returns its path.
pub fn run_experiment(which: Experiment, out_dir: &Path) -> Result<PathBuf> {
    std::fs::create_dir_all(out_dir)
        .with_context(|| format!("cannot create {}", out_dir.display()))?;
    let report = match which {
        Experiment::InclinedPlane => inclined_plane::report(out_dir)?,
        Experiment::Mountain => mountain::report(out_dir)?,
        Experiment::Hydrostatic => hydrostatic::report(out_dir)?,
    };
    let path = out_dir.join("report.md");
    std::fs::write(&path, report).with_context(|| format!("cannot write {}", path.display()))?;
    Ok(path)
}

/// A Markdown table from a header and rows of cells.
pub fn table(header: &[&str], rows: &[Vec<String>]) -> String {
    let mut s = String::new();
    let _ = writeln!(s, "| {} |", header.join(" | "));
    let _ = writeln!(s, "|{}", " --- |".repeat(header.len()));
    for r in rows {
        let _ = writeln!(s, "| {} |", r.join(" | "));
    }
    s
}

/// Least-squares slope of y over x.
pub fn fit_slope(points: &[(f64, f64)]) -> f64 {
    let n = points.len() as f64;
    let (mx, my) = points
        .iter()
        .fold((0.0, 0.0), |(a, b), &(x, y)| (a + x / n, b + y / n));
    let (sxy, sxx) = points.iter().fold((0.0, 0.0), |(a, b), &(x, y)| {
        (a + (x - mx) * (y - my), b + (x - mx) * (x - mx))
    });
    sxy / sxx
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn slope_of_a_line_is_recovered() {
        let pts: Vec<(f64, f64)> = (0..10)
            .map(|i| (i as f64 * 0.1, 3.0 * i as f64 * 0.1 - 1.0))
            .collect();
        assert!((fit_slope(&pts) - 3.0).abs() < 1e-12);
    }
}
