//! The seed paper's Fig. 8 (SPEC sec. 10): water dropped on the apex of a 4-triangle mountain,
//! with both wall models. Pictures at 0.68 s and 0.83 s (side and top); measured at those times:
//! the fraction of the water still on the slopes, its mean speed down the slope, and at the end
//! how the water that left the roof splits between the four faces (by the face each particle
//! was last over), against where a vertical drop of the block lands: the block's footprint
//! divided by the ridges (a symmetric drop must split symmetrically, + and - faces alike).

use std::fmt::Write as _;
use std::path::Path;

use anyhow::Result;
use glam::DVec3;

use super::{set_boundary, shipped_scene, simulate, table};
use crate::boundary::BoundaryMethod;
use crate::output::frames::Frame;
use crate::render::{render_run, stack_images, FrameSelection, View};
use crate::scene::Scene;
use crate::sph::params::SolverKind;
use crate::sph::resolution::Resolution;

const SCENE: &str = include_str!("../../examples/mountain/scene.toml");
const MESH: &str = include_str!("../../examples/mountain/mountain.obj");

/// Half footprint (x, y) and apex height of the mountain (examples/mountain/mountain.obj).
const HALF_X: f64 = 0.22;
const HALF_Y: f64 = 0.14;
const APEX: f64 = 0.08;
/// The paper's picture times.
pub const TIMES: [f64; 2] = [0.68, 0.83];
const FRAME_RATE: f64 = 100.0;

/// The four faces: +x, -x, +y, -y.
pub const FACES: [&str; 4] = ["+x", "-x", "+y", "-y"];

/// Height of the roof at (x, y) inside the footprint: each face holds the apex and one base edge.
fn roof(x: f64, y: f64) -> f64 {
    APEX * (1.0 - (x.abs() / HALF_X).max(y.abs() / HALF_Y))
}

/// The face whose sector of the footprint (x, y) is in.
fn face_of(x: f64, y: f64) -> usize {
    if x.abs() / HALF_X >= y.abs() / HALF_Y {
        if x >= 0.0 {
            0
        } else {
            1
        }
    } else if y >= 0.0 {
        2
    } else {
        3
    }
}

fn downhill(face: usize) -> DVec3 {
    match face {
        0 => DVec3::new(HALF_X, 0.0, -APEX),
        1 => DVec3::new(-HALF_X, 0.0, -APEX),
        2 => DVec3::new(0.0, HALF_Y, -APEX),
        _ => DVec3::new(0.0, -HALF_Y, -APEX),
    }
    .normalize()
}

/// Share of the roof's area per face.
pub fn area_shares() -> [f64; 4] {
    let ax = HALF_Y * (HALF_X * HALF_X + APEX * APEX).sqrt(); // 0.5 * base 2 HALF_Y * slant
    let ay = HALF_X * (HALF_Y * HALF_Y + APEX * APEX).sqrt();
    let total = 2.0 * (ax + ay);
    [ax / total, ax / total, ay / total, ay / total]
}

/// What a mountain run measured.
pub struct MountainResult {
    pub model: BoundaryMethod,
    pub particles: usize,
    /// At each of `TIMES`: (fraction on the slopes, mean speed down the slope of those, m/s).
    pub on_slopes: Vec<(f64, f64)>,
    /// At the end, of the water that has left the roof: the share per face it left over.
    pub split: [f64; 4],
    /// The expected split of a symmetric vertical drop: the share of the initial particles
    /// over each face's sector of the footprint (where each would land falling straight down).
    pub landing: [f64; 4],
    /// Fraction of all particles that have been on the roof and left it by the end.
    pub left_roof: f64,
    pub guard_crossings: u64,
    pub inside_walls: usize,
}

/// Water on the roof: over the footprint, above the roof and within `band` of it.
fn on_slopes(f: &Frame, band: f64) -> (f64, f64) {
    let mut count = 0usize;
    let mut speed = 0.0;
    for p in &f.particles {
        let [x, y, z] = p.pos.map(f64::from);
        if x.abs() < HALF_X && y.abs() < HALF_Y {
            let above = z - roof(x, y);
            if above > 0.0 && above < band {
                count += 1;
                speed += DVec3::from_array(p.vel.map(f64::from)).dot(downhill(face_of(x, y)));
            }
        }
    }
    (
        count as f64 / f.particles.len().max(1) as f64,
        if count > 0 { speed / count as f64 } else { 0.0 },
    )
}

/// The shipped mountain scene with one wall model, `radius` and `duration`, frames every 10 ms.
pub fn scene(model: BoundaryMethod, radius: f64, duration: f64, dir: &Path) -> Result<Scene> {
    std::fs::create_dir_all(dir)?;
    std::fs::write(dir.join("mountain.obj"), MESH)?;
    let mut scene = shipped_scene(SCENE, dir)?;
    scene.simulation.particle_radius = radius;
    scene.simulation.duration = duration;
    scene.simulation.frame_rate = FRAME_RATE;
    set_boundary(&mut scene, model);
    Ok(scene)
}

/// Runs the mountain with one wall model and pressure solver into `dir` and measures it;
/// `times` may be cut short by `duration`.
pub fn measure(
    model: BoundaryMethod,
    solver: SolverKind,
    radius: f64,
    duration: f64,
    dir: &Path,
) -> Result<MountainResult> {
    let mut scene = scene(model, radius, duration, dir)?;
    scene.simulation.solver = solver;
    let res = simulate(&scene, dir)?;
    let frame_at =
        |t: f64| &res.frames[((t * FRAME_RATE).round() as usize).min(res.frames.len() - 1)];
    let band = 2.0 * Resolution::new(radius).h; // two kernel radii
    let on = TIMES
        .iter()
        .filter(|&&t| t <= duration + 1e-9)
        .map(|&t| on_slopes(frame_at(t), band))
        .collect();
    // The face each particle was last over while on the roof; counted once it is off the roof.
    let mut last_face = vec![None; res.frames[0].particles.len()];
    for f in &res.frames {
        for p in &f.particles {
            let [x, y, z] = p.pos.map(f64::from);
            let above = z - roof(x, y);
            if x.abs() < HALF_X && y.abs() < HALF_Y && above > 0.0 && above < band {
                last_face[p.id as usize] = Some(face_of(x, y));
            }
        }
    }
    let last = res.frames.last().expect("frame 0 exists");
    let mut split = [0.0; 4];
    for p in &last.particles {
        let [x, y, z] = p.pos.map(f64::from);
        let on_roof = x.abs() < HALF_X && y.abs() < HALF_Y && z > roof(x, y);
        if let (false, Some(face)) = (on_roof, last_face[p.id as usize]) {
            split[face] += 1.0;
        }
    }
    let left: f64 = split.iter().sum();
    // A vertical drop lands on the face under it: the share of the initial particles over each
    // face's sector of the footprint.
    let mut under = [0.0; 4];
    for p in &res.frames[0].particles {
        under[face_of(p.pos[0] as f64, p.pos[1] as f64)] += 1.0;
    }
    let n0 = res.frames[0].particles.len().max(1) as f64;
    Ok(MountainResult {
        model,
        particles: res.summary.particles,
        on_slopes: on,
        split: split.map(|s| s / left.max(1.0)),
        landing: under.map(|u| u / n0),
        left_roof: left / n0,
        guard_crossings: res.summary.guard_crossing_corrections,
        inside_walls: res.summary.particles_inside_walls,
    })
}

pub fn report(out: &Path) -> Result<String> {
    let radius = 0.002;
    let duration = 0.9;
    let mut results = Vec::new();
    for model in BoundaryMethod::BOTH {
        let dir = out.join(model.name());
        results.push(measure(
            model,
            SolverKind::default(),
            radius,
            duration,
            &dir,
        )?);
    }
    let mut md = String::new();
    let _ = writeln!(md, "# Mountain (the seed paper's Fig. 8)\n");
    let _ = writeln!(md, "A 6 cm water cube (r = {radius} m) dropped 1 cm above the apex of the 4-triangle roof (0.44 x 0.28 x 0.08 m, an open shell), a box tank below. \"On the slopes\": over the footprint, above the roof and within 2h of it; speed: mean velocity component down the face each particle is over. Split: at {duration} s, the water that has left the roof, by the face it was last over; expected: the block's footprint divided by the ridges (where a vertical drop lands).\n");
    md += &slopes_table(&results);
    let _ = writeln!(md, "\nSplit of the water that left the roof, by face:\n");
    md += &split_table(&results);
    let _ = writeln!(md);
    md += &figures(out, &results)?;
    Ok(md)
}

/// Per model and picture time: the fraction of the water on the slopes and its speed down them.
fn slopes_table(results: &[MountainResult]) -> String {
    let mut rows = Vec::new();
    for r in results {
        for (k, &(frac, speed)) in r.on_slopes.iter().enumerate() {
            rows.push(vec![
                r.model.name().to_string(),
                format!("{}", TIMES[k]),
                format!("{:.1} %", 100.0 * frac),
                format!("{speed:.3}"),
            ]);
        }
    }
    table(
        &[
            "wall",
            "t (s)",
            "on the slopes",
            "mean speed down the slope (m/s)",
        ],
        &rows,
    )
}

/// The split by face of the water that left the roof, per model, under the roof's area shares
/// and the expected split of a vertical drop.
fn split_table(results: &[MountainResult]) -> String {
    let pct = |v: &[f64; 4]| v.map(|s| format!("{:.1} %", 100.0 * s));
    let mut rows = Vec::new();
    for (label, v) in [
        ("roof area", area_shares()),
        ("drop footprint (expected)", results[0].landing),
    ] {
        let mut r = vec![label.to_string()];
        r.extend(pct(&v));
        r.extend(["".into(), "".into(), "".into(), "".into()]);
        rows.push(r);
    }
    for r in results {
        let mut row = vec![r.model.name().to_string()];
        row.extend(pct(&r.split));
        row.push(format!("{:.1} %", 100.0 * r.left_roof));
        row.push(r.particles.to_string());
        row.push(r.guard_crossings.to_string());
        row.push(r.inside_walls.to_string());
        rows.push(row);
    }
    let mut header = vec![""];
    header.extend(FACES);
    header.extend([
        "left the roof",
        "particles",
        "guard crossings",
        "inside walls",
    ]);
    table(&header, &rows)
}

/// Renders the pictures and returns their Markdown: the paper's Fig. 8 side by side (both
/// models at 0.68 s from the side, stacked), then each model at each picture time, side and top.
fn figures(out: &Path, results: &[MountainResult]) -> Result<String> {
    let mut md = String::new();
    let mut fig = Vec::new();
    for r in results {
        let dir = out.join(r.model.name());
        let n = (TIMES[0] * FRAME_RATE).round() as usize;
        fig.extend(render_run(
            &dir,
            FrameSelection::One(n),
            View::Side,
            &dir.join("render"),
        )?);
    }
    stack_images(&fig, &out.join("fig8_side.png"))?;
    let _ = writeln!(
        md,
        "![reconstructed (top) and particle walls (bottom) at {} s](fig8_side.png)\n",
        TIMES[0]
    );
    for r in results {
        let dir = out.join(r.model.name());
        for t in TIMES {
            for view in [View::Side, View::Top] {
                let n = (t * FRAME_RATE).round() as usize;
                let img = render_run(&dir, FrameSelection::One(n), view, &dir.join("render"))?;
                if let Some(p) = img.first().and_then(|p| p.strip_prefix(out).ok()) {
                    let _ = writeln!(
                        md,
                        "![{} {} s {}]({})",
                        r.model.name(),
                        t,
                        view.name(),
                        p.display()
                    );
                }
            }
        }
    }
    Ok(md)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::wall::TriMesh;

    /// The face of the shipped mesh a triangle belongs to, from its normal's horizontal part
    /// (the +x face leans towards +x), in the order of `FACES`.
    fn face_of_normal(n: DVec3) -> usize {
        if n.x.abs() > n.y.abs() {
            if n.x > 0.0 {
                0
            } else {
                1
            }
        } else if n.y > 0.0 {
            2
        } else {
            3
        }
    }

    /// The height at (x, y) of the triangle whose footprint holds (x, y), with that triangle;
    /// `None` where none does.
    fn mesh_height(mesh: &TriMesh, x: f64, y: f64) -> Option<(f64, u32)> {
        (0..mesh.triangles.len() as u32).find_map(|t| {
            let [a, b, c] = mesh.corners(t);
            let det = (b.x - a.x) * (c.y - a.y) - (c.x - a.x) * (b.y - a.y);
            let u = ((x - a.x) * (c.y - a.y) - (c.x - a.x) * (y - a.y)) / det;
            let v = ((b.x - a.x) * (y - a.y) - (x - a.x) * (b.y - a.y)) / det;
            (u >= 0.0 && v >= 0.0 && u + v <= 1.0)
                .then_some((a.z + u * (b.z - a.z) + v * (c.z - a.z), t))
        })
    }

    /// The analytic roof that the measurements use against the shipped mesh
    /// (examples/mountain/mountain.obj, read from disk): over a grid of the footprint, the
    /// height of the mesh triangle above each point is `roof(x, y)` and that triangle is the
    /// face `face_of` names; each face's share of the mesh's triangle area is `area_shares`.
    /// The loader reads coordinates as f32 (a relative 6e-8), hence 1e-6 tolerances.
    #[test]
    fn roof_matches_the_mesh() {
        let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("examples/mountain/mountain.obj");
        let mesh = TriMesh::load(&path).unwrap();
        let n = 40;
        let mut per_face = [0usize; 4];
        for i in 0..n {
            for j in 0..n {
                // cell centres of an n x n grid: none on a ridge (|x| / HALF_X = |y| / HALF_Y)
                let x = HALF_X * (2.0 * (i as f64 + 0.5) / n as f64 - 1.0);
                let y = HALF_Y * (2.0 * (j as f64 + 0.37) / n as f64 - 1.0);
                let (z, t) = mesh_height(&mesh, x, y)
                    .unwrap_or_else(|| panic!("no mesh triangle over ({x}, {y})"));
                assert!(
                    (z - roof(x, y)).abs() < 1e-6 * APEX,
                    "({x}, {y}): mesh {z} vs roof {}",
                    roof(x, y)
                );
                let face = face_of_normal(mesh.triangle_normal(t));
                assert_eq!(face_of(x, y), face, "({x}, {y})");
                per_face[face] += 1;
            }
        }
        assert!(per_face.iter().all(|&c| c > 0), "{per_face:?}");
        let mut area = [0.0; 4];
        for t in 0..mesh.triangles.len() as u32 {
            let [a, b, c] = mesh.corners(t);
            area[face_of_normal(mesh.triangle_normal(t))] += 0.5 * (b - a).cross(c - a).length();
        }
        let total: f64 = area.iter().sum();
        for (k, (share, want)) in area
            .map(|a| a / total)
            .iter()
            .zip(area_shares())
            .enumerate()
        {
            assert!(
                (share - want).abs() < 1e-6,
                "{}: mesh area share {share} vs {want}",
                FACES[k]
            );
        }
    }
}
