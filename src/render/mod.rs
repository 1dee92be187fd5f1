//! PNG pictures of a run (`polywall render`): particles as shaded disks coloured by speed (or,
//! with `--surface`, the fluid's reconstructed surface, [`surface`]), with a colour bar, the
//! walls' meshes (filled, with their creases), the simulated time in a corner.
//!
//! Orthographic camera, fixed for the whole run from the bounds of the walls and of frame 0's
//! particles. Walls come from the run directory: `walls/<i>_<label>.obj` (world space at t = 0)
//! and `walls.json` (each wall's rigid pose per frame). Particles (or surface triangles) and wall
//! triangles are drawn together from far to near (painter's algorithm). Rasterizing is
//! tiny-skia's.

mod canvas;
pub mod plot;
mod surface;
pub mod text;

use std::path::{Path, PathBuf};

use anyhow::{bail, Context, Result};
use glam::{DQuat, DVec3};
use tiny_skia::{Color, Paint, PathBuilder, Pixmap, Stroke, Transform};

use crate::output::frames::{frame_number, read_frame, Frame, FrameParticle};
use crate::output::run_surfaces::run_surface_params;
use crate::output::surface::SurfaceParams;
use crate::output::walls::WallsJson;
use crate::wall::topology::Topology;
use crate::wall::TriMesh;
use canvas::{
    draw_colour_bar, draw_disk, fill, solid, speed_colour, triangle_path, Camera, MARGIN,
};
use surface::SurfaceImage;
use text::draw_text;

/// Viewing direction.
#[derive(Clone, Copy, Debug, PartialEq, Eq, clap::ValueEnum)]
pub enum View {
    /// Looking along +y: x to the right, z up.
    Side,
    /// Looking down -z: x to the right, y up.
    Top,
    /// Looking along (1, 1, -1) from above the -x -y corner.
    Iso,
}

impl View {
    pub fn name(self) -> &'static str {
        match self {
            View::Side => "side",
            View::Top => "top",
            View::Iso => "iso",
        }
    }

    /// Unit (right, up, into the screen) vectors.
    fn basis(self) -> (DVec3, DVec3, DVec3) {
        let (dir, world_up) = match self {
            View::Side => (DVec3::Y, DVec3::Z),
            View::Top => (DVec3::NEG_Z, DVec3::Y),
            View::Iso => (DVec3::new(1.0, 1.0, -1.0).normalize(), DVec3::Z),
        };
        let right = dir.cross(world_up).normalize();
        (right, right.cross(dir), dir)
    }
}

/// How the fluid is drawn.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum FluidStyle {
    /// Each particle as a shaded disk.
    Particles,
    /// The surface reconstructed from the frame's particles (with the parameters of
    /// `polywall surface`), as shaded triangles.
    Surface,
}

/// A run directory opened for rendering: frame files, wall meshes and poses, fixed camera.
pub struct RunImages {
    /// The readable frames as (frame number, file), by increasing number.
    frames: Vec<(usize, PathBuf)>,
    walls: WallsJson,
    meshes: Vec<TriMesh>,
    /// Per wall, per triangle: which of its sides (a b, b c, c a) are creases worth a line
    /// (a flat triangulation's diagonals are not drawn).
    creases: Vec<Vec<[bool; 3]>>,
    radius: f64,
    bounds: (DVec3, DVec3),
    /// Upper end of the colour scale (m/s), the same for every frame of the run.
    max_speed: f32,
    /// The surface's reconstruction parameters where the fluid is drawn as its surface.
    surface: Option<SurfaceParams>,
}

impl RunImages {
    /// Opens a run directory. Frames are `frames/frame_<number>.ply`, ordered by that number
    /// (not by name: frame_100000 follows frame_99999). A frame file that cannot be read (a
    /// run stopped while writing it, say) is left out with a warning on stderr, as is a `.ply`
    /// whose name carries no frame number; the run fails only when no frame is readable.
    /// [`FluidStyle::Surface`] needs the run's `summary.json` too (its particle radius).
    pub fn open(run_dir: &Path, style: FluidStyle) -> Result<RunImages> {
        let frames_dir = run_dir.join("frames");
        let mut frames = list_frames(run_dir, &frames_dir)?;
        let (max_speed, first) = keep_readable_frames(&mut frames);
        let Some(first) = first else {
            bail!("{}: no readable frames", frames_dir.display());
        };
        let (walls, meshes, creases) = load_walls(run_dir)?;
        let surface = match style {
            FluidStyle::Particles => None,
            FluidStyle::Surface => Some(run_surface_params(run_dir)?),
        };
        Ok(RunImages {
            radius: lattice_radius(&first),
            bounds: scene_bounds(&first, &meshes),
            frames,
            walls,
            meshes,
            creases,
            max_speed,
            surface,
        })
    }

    /// The walls' boundary model, or "mixed".
    fn wall_models(&self) -> &str {
        let mut models = self.walls.walls.iter().map(|w| w.boundary.as_str());
        let first = models.next().unwrap_or("none");
        if models.all(|m| m == first) {
            first
        } else {
            "mixed"
        }
    }

    pub fn frame_count(&self) -> usize {
        self.frames.len()
    }

    /// The numbers of the readable frames, in increasing order.
    pub fn frame_numbers(&self) -> Vec<usize> {
        self.frames.iter().map(|&(n, _)| n).collect()
    }

    /// Renders frame number `number` (as in `frame_<number>.ply`) seen from `view` into `path`.
    pub fn render(&self, number: usize, view: View, path: &Path) -> Result<()> {
        let Ok(k) = self.frames.binary_search_by_key(&number, |&(n, _)| n) else {
            let (lo, hi) = (self.frames[0].0, self.frames[self.frames.len() - 1].0);
            bail!(
                "no frame {number} (the run has {} readable frames, numbered {lo} to {hi})",
                self.frames.len()
            );
        };
        let frame = read_frame(&self.frames[k].1)?;
        let pixmap = self.draw(&frame, number, view)?;
        pixmap
            .save_png(path)
            .with_context(|| format!("cannot write {}", path.display()))
    }

    /// Wall `w`'s pose at frame number `number`: the walls.json record with that frame index
    /// (identity if there is none).
    fn pose(&self, number: usize, w: usize) -> (DQuat, DVec3) {
        let record = self.walls.frames.iter().find(|f| f.frame == number);
        record
            .and_then(|f| f.transforms.get(w))
            .map_or((DQuat::IDENTITY, DVec3::ZERO), |t| {
                (
                    DQuat::from_array(t.rotation).normalize(),
                    DVec3::from_array(t.translation),
                )
            })
    }

    /// The picture of `frame` (number `number`) from `view`: walls and the fluid (particles or
    /// surface triangles) far to near, then the label and the colour bar on top.
    fn draw(&self, frame: &Frame, number: usize, view: View) -> Result<Pixmap> {
        let camera = Camera::fit(self.bounds, view);
        let mut pixmap = Pixmap::new(camera.width, camera.height).context("image too large")?;
        pixmap.fill(Color::from_rgba8(250, 250, 252, 255));
        let surface = match &self.surface {
            Some(params) => Some(SurfaceImage::of_frame(frame, params)?),
            None => None,
        };
        let (items, placed) = self.depth_sorted(frame, surface.as_ref(), number, &camera);
        let px_radius = (self.radius * camera.scale).max(1.0) as f32;
        let edge_paint = solid(Color::from_rgba8(70, 70, 80, 200));
        let edge = Stroke {
            width: 1.0,
            ..Stroke::default()
        };
        for (_, item) in items {
            match item {
                Item::Particle(i) => {
                    self.draw_particle(&mut pixmap, &camera, &frame.particles[i], px_radius)
                }
                Item::Triangle(w, t) => {
                    placed[w].draw_triangle(&mut pixmap, &camera, t, &edge_paint, &edge)
                }
                Item::Surface(t) => {
                    if let Some(s) = &surface {
                        s.draw_triangle(&mut pixmap, &camera, t, self.max_speed);
                    }
                }
            }
        }
        self.draw_legend(&mut pixmap, frame, view);
        Ok(pixmap)
    }

    /// One depth-sorted list (far to near) of the frame's particles (or, given its surface,
    /// of the surface triangles facing the camera) and of the wall triangles the camera sees,
    /// with each wall placed at its pose for frame `number`.
    fn depth_sorted(
        &self,
        frame: &Frame,
        surface: Option<&SurfaceImage>,
        number: usize,
        camera: &Camera,
    ) -> (Vec<(f64, Item)>, Vec<PlacedWall<'_>>) {
        let mut items: Vec<(f64, Item)> = match surface {
            Some(s) => s
                .visible(camera)
                .map(|(depth, t)| (depth, Item::Surface(t)))
                .collect(),
            None => frame
                .particles
                .iter()
                .enumerate()
                .map(|(i, p)| {
                    let x = DVec3::from_array(p.pos.map(f64::from));
                    (camera.depth(x), Item::Particle(i))
                })
                .collect(),
        };
        let mut placed = Vec::new();
        let mut backdrop = Vec::new();
        for (w, mesh) in self.meshes.iter().enumerate() {
            let (rot, shift) = self.pose(number, w);
            let vertices: Vec<DVec3> = mesh.vertices.iter().map(|&v| rot * v + shift).collect();
            let kind = self.walls.walls[w].kind.as_str();
            for (t, tri) in mesh.triangles.iter().enumerate() {
                let c = tri.map(|k| vertices[k as usize]);
                let n = (c[1] - c[0]).cross(c[2] - c[0]).normalize_or_zero();
                let facing = n.dot(camera.dir);
                // A container shows its far inside faces, a solid its near faces, a shell all.
                let visible = match kind {
                    "container" => facing > 0.0,
                    "solid" => facing < 0.0,
                    _ => true,
                };
                let centre = (c[0] + c[1] + c[2]) / 3.0;
                let item = (camera.depth(centre), Item::Triangle(placed.len(), t));
                // a container's far faces lie behind all the fluid inside it: drawn first, or a
                // large face sorted by its centre would veil the fluid's far parts
                match kind {
                    "container" if visible => backdrop.push(item),
                    _ if visible => items.push(item),
                    _ => {}
                }
            }
            placed.push(PlacedWall {
                vertices,
                mesh,
                creases: &self.creases[w],
            });
        }
        for list in [&mut backdrop, &mut items] {
            list.sort_by(|a, b| b.0.total_cmp(&a.0));
        }
        backdrop.extend(items);
        (backdrop, placed)
    }

    /// A particle as a shaded disk coloured by its speed on the run's scale.
    fn draw_particle(
        &self,
        pixmap: &mut Pixmap,
        camera: &Camera,
        p: &FrameParticle,
        px_radius: f32,
    ) {
        let speed = DVec3::from_array(p.vel.map(f64::from)).length() as f32;
        let (x, y) = camera.project(DVec3::from_array(p.pos.map(f64::from)));
        draw_disk(
            pixmap,
            x,
            y,
            px_radius,
            speed_colour(speed / self.max_speed),
        );
    }

    /// The time label in the top left corner and the colour bar on the right.
    fn draw_legend(&self, pixmap: &mut Pixmap, frame: &Frame, view: View) {
        let ink = Color::from_rgba8(20, 20, 30, 255);
        // the surface picture names what it draws instead of a particle count it does not show
        let fluid = match self.surface {
            Some(_) => "surface".to_string(),
            None => format!("{} particles", frame.particles.len()),
        };
        let label = format!(
            "t = {:.3} s  {}  {fluid}  walls: {}",
            frame.time,
            view.name(),
            self.wall_models()
        );
        draw_text(pixmap, MARGIN * 0.5, MARGIN * 0.5, 2.0, &label, ink);
        draw_colour_bar(pixmap, self.max_speed, ink);
    }
}

/// A wall at one frame's pose: its moved vertices, its mesh and its creases.
struct PlacedWall<'a> {
    vertices: Vec<DVec3>,
    mesh: &'a TriMesh,
    creases: &'a [[bool; 3]],
}

impl PlacedWall<'_> {
    /// Triangle `t`, filled translucent grey shaded by how squarely it faces the camera, with
    /// lines along its sides that are creases.
    fn draw_triangle(
        &self,
        pixmap: &mut Pixmap,
        camera: &Camera,
        t: usize,
        edge_paint: &Paint,
        edge: &Stroke,
    ) {
        let c = self.mesh.triangles[t].map(|k| self.vertices[k as usize]);
        let corners = c.map(|v| camera.project(v));
        let n = (c[1] - c[0]).cross(c[2] - c[0]).normalize_or_zero();
        let shade = 0.55 + 0.45 * n.dot(camera.dir).abs();
        let grey = (200.0 * shade) as u8;
        let mut lines = PathBuilder::new();
        for k in (0..3).filter(|&k| self.creases[t][k]) {
            let ((x0, y0), (x1, y1)) = (corners[k], corners[(k + 1) % 3]);
            lines.move_to(x0, y0);
            lines.line_to(x1, y1);
        }
        if let Some(path) = triangle_path(corners) {
            let paint = solid(Color::from_rgba8(grey, grey, grey.saturating_add(12), 110));
            fill(pixmap, &path, &paint);
        }
        if let Some(path) = lines.finish() {
            pixmap.stroke_path(&path, edge_paint, edge, Transform::identity(), None);
        }
    }
}

/// The `.ply` files of `frames_dir` named `frame_<number>.ply`, by increasing number; others
/// are skipped with a warning. Fails when there is no such directory or no such file.
fn list_frames(run_dir: &Path, frames_dir: &Path) -> Result<Vec<(usize, PathBuf)>> {
    let mut frames: Vec<(usize, PathBuf)> = Vec::new();
    let entries = std::fs::read_dir(frames_dir)
        .with_context(|| format!("{}: not a run directory", run_dir.display()))?;
    for path in entries.filter_map(|e| e.ok().map(|e| e.path())) {
        if path.extension().is_none_or(|e| e != "ply") {
            continue;
        }
        match frame_number(&path) {
            Some(n) => frames.push((n, path)),
            None => eprintln!(
                "warning: skipping {}: not named frame_<number>.ply",
                path.display()
            ),
        }
    }
    frames.sort();
    if frames.is_empty() {
        bail!("{}: no frames", frames_dir.display());
    }
    Ok(frames)
}

/// Reads every frame once (for the colour scale, and so that a bad one is found now), drops
/// the unreadable ones with a warning, and returns the colour scale's upper end and the first
/// readable frame.
fn keep_readable_frames(frames: &mut Vec<(usize, PathBuf)>) -> (f32, Option<Frame>) {
    let mut max_speed = 1e-3f32;
    let mut first = None;
    frames.retain(|(_, path)| match read_frame(path) {
        Ok(frame) => {
            max_speed = max_speed.max(speed_percentile(&frame, 0.99));
            first.get_or_insert(frame);
            true
        }
        Err(e) => {
            let causes: Vec<String> = e.chain().map(|c| c.to_string()).collect();
            eprintln!(
                "warning: skipping {}: {}",
                path.display(),
                causes.join(": ")
            );
            false
        }
    });
    (max_speed, first)
}

/// Per wall, per triangle: which of its sides are creases.
type Creases = Vec<Vec<[bool; 3]>>;

/// The run's walls.json, each wall's t = 0 mesh, and the creases of each mesh.
fn load_walls(run_dir: &Path) -> Result<(WallsJson, Vec<TriMesh>, Creases)> {
    let json_path = run_dir.join("walls.json");
    let walls: WallsJson = serde_json::from_str(
        &std::fs::read_to_string(&json_path)
            .with_context(|| format!("cannot read {}", json_path.display()))?,
    )
    .with_context(|| format!("{}: not a walls.json", json_path.display()))?;
    let meshes = walls
        .walls
        .iter()
        .map(|w| TriMesh::load(&run_dir.join(&w.mesh)).map_err(anyhow::Error::from))
        .collect::<Result<Vec<_>>>()?;
    let creases = meshes
        .iter()
        .zip(&walls.walls)
        .map(|(m, w)| {
            let topology = Topology::build(m, &w.mesh)?;
            Ok((0..m.triangles.len() as u32)
                .map(|t| topology.triangle_edges(t).map(|e| topology.is_crease(m, e)))
                .collect())
        })
        .collect::<Result<Vec<_>>>()?;
    Ok((walls, meshes, creases))
}

/// Bounds of frame 0's particles and of the walls' meshes (the camera's fixed framing).
fn scene_bounds(first: &Frame, meshes: &[TriMesh]) -> (DVec3, DVec3) {
    let mut lo = DVec3::INFINITY;
    let mut hi = DVec3::NEG_INFINITY;
    for p in &first.particles {
        let x = DVec3::from_array(p.pos.map(f64::from));
        lo = lo.min(x);
        hi = hi.max(x);
    }
    for m in meshes {
        let (a, b) = m.bounds();
        lo = lo.min(a);
        hi = hi.max(b);
    }
    (lo, hi)
}

enum Item {
    Particle(usize),
    /// (placed wall, triangle)
    Triangle(usize, usize),
    /// A triangle of the fluid's surface.
    Surface(usize),
}

/// The speed below which a fraction `q` of the frame's particles are.
fn speed_percentile(frame: &Frame, q: f64) -> f32 {
    let mut s: Vec<f32> = frame
        .particles
        .iter()
        .map(|p| (p.vel[0].powi(2) + p.vel[1].powi(2) + p.vel[2].powi(2)).sqrt())
        .collect();
    if s.is_empty() {
        return 0.0;
    }
    s.sort_by(f32::total_cmp);
    s[((s.len() - 1) as f64 * q) as usize]
}

/// Particle radius r from frame 0, a lattice of spacing 2r: half the median distance to the
/// nearest neighbour (of up to 200 particles, against all).
fn lattice_radius(frame: &Frame) -> f64 {
    let p: Vec<DVec3> = frame
        .particles
        .iter()
        .map(|p| DVec3::from_array(p.pos.map(f64::from)))
        .collect();
    let stride = (p.len() / 200).max(1);
    let mut nearest: Vec<f64> = (0..p.len())
        .step_by(stride)
        .map(|i| {
            (0..p.len())
                .filter(|&j| j != i)
                .map(|j| p[i].distance(p[j]))
                .fold(f64::MAX, f64::min)
        })
        .filter(|d| d.is_finite() && *d < f64::MAX)
        .collect();
    if nearest.is_empty() {
        return 0.005;
    }
    nearest.sort_by(f64::total_cmp);
    0.5 * nearest[nearest.len() / 2]
}

/// Which frames to render, by frame number (the N of `frame_N.ply`).
pub enum FrameSelection {
    One(usize),
    /// The readable frame with the highest number.
    Last,
    /// Every readable frame.
    All,
}

/// Renders the selected frames of `run_dir` into `out_dir` as `<view>_NNNNN.png`, NNNNN the
/// frame number (at least 5 digits), the fluid as particles; returns the files written.
/// Unreadable frames are skipped with a warning (see [`RunImages::open`]).
pub fn render_run(
    run_dir: &Path,
    selection: FrameSelection,
    view: View,
    out_dir: &Path,
) -> Result<Vec<PathBuf>> {
    render_run_as(run_dir, selection, view, FluidStyle::Particles, out_dir)
}

/// [`render_run`] with the fluid drawn in `style`; surface pictures are named
/// `<view>_surface_NNNNN.png`, so that they sit beside the particle pictures.
pub fn render_run_as(
    run_dir: &Path,
    selection: FrameSelection,
    view: View,
    style: FluidStyle,
    out_dir: &Path,
) -> Result<Vec<PathBuf>> {
    let run = RunImages::open(run_dir, style)?;
    std::fs::create_dir_all(out_dir)
        .with_context(|| format!("cannot create {}", out_dir.display()))?;
    let numbers = run.frame_numbers();
    let frames: Vec<usize> = match selection {
        FrameSelection::One(n) => vec![n],
        FrameSelection::Last => numbers.last().copied().into_iter().collect(),
        FrameSelection::All => numbers,
    };
    frames
        .into_iter()
        .map(|n| {
            let kind = match style {
                FluidStyle::Particles => "",
                FluidStyle::Surface => "_surface",
            };
            let path = out_dir.join(format!("{}{kind}_{n:05}.png", view.name()));
            run.render(n, view, &path)?;
            Ok(path)
        })
        .collect()
}

/// Stacks PNG images top to bottom into one (for side-by-side comparisons in reports).
pub fn stack_images(parts: &[PathBuf], out: &Path) -> Result<()> {
    let images = parts
        .iter()
        .map(|p| Pixmap::load_png(p).with_context(|| format!("cannot read {}", p.display())))
        .collect::<Result<Vec<_>>>()?;
    let width = images.iter().map(Pixmap::width).max().unwrap_or(1);
    let height = images.iter().map(Pixmap::height).sum::<u32>().max(1);
    let mut canvas = Pixmap::new(width, height).context("image too large")?;
    let mut y = 0;
    for img in &images {
        canvas.draw_pixmap(
            0,
            y as i32,
            img.as_ref(),
            &tiny_skia::PixmapPaint::default(),
            Transform::identity(),
            None,
        );
        y += img.height();
    }
    canvas
        .save_png(out)
        .with_context(|| format!("cannot write {}", out.display()))
}
