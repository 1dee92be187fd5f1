//! The scene's `[[wall]]` entries turned into [`Wall`]s: mesh loaded and placed, kind decided,
//! discrete boundary built, the walls' solids united for the exact density, boundary model
//! chosen.

use anyhow::Result;
use glam::DVec3;

use crate::boundary::particle_wall::ParticleWall;
use crate::boundary::polygon_wall::PolygonWall;
use crate::boundary::{BoundaryMethod, BoundaryModel, Wall};
use crate::motion::{rotation_from_deg, Keyframe, Motion};
use crate::scene::{KindSpec, MotionSpec, Scene, SimulationSpec, WallSpec};
use crate::sph::kernels::Kernels;
use crate::sph::params::WallDensity;
use crate::sph::resolution::Resolution;
use crate::wall::solid_union::{unite, UnionWall, WallSolid};
use crate::wall::topology::Topology;
use crate::wall::{DiscreteBoundary, TriMesh, WallKind};

use super::size::voxel_size;

fn v3(a: [f64; 3]) -> DVec3 {
    DVec3::from_array(a)
}

/// A wall's mesh loaded and placed in the world (t = 0), its kind decided: all the size
/// estimate needs, before the discrete boundary is built.
pub struct PlacedWall {
    pub label: String,
    pub mesh: TriMesh,
    pub kind: WallKind,
    /// Voxel size a of the discrete boundary.
    pub voxel_size: f64,
}

/// Every wall of `scene`, in order, loaded and placed; `warnings` collects what the user should
/// know (one line each, naming the file).
pub fn place_walls(
    scene: &Scene,
    res: &Resolution,
    warnings: &mut Vec<String>,
) -> Result<Vec<PlacedWall>> {
    scene
        .wall
        .iter()
        .enumerate()
        .map(|(i, w)| place_wall(scene, i, w, res, warnings))
        .collect()
}

/// The walls of `placed` (from [`place_walls`] of the same scene) with their discrete
/// boundaries and boundary models.
pub fn build_walls(scene: &Scene, placed: Vec<PlacedWall>, res: &Resolution) -> Result<Vec<Wall>> {
    let sim = &scene.simulation;
    let boundaries = scene
        .wall
        .iter()
        .zip(&placed)
        .map(|(w, p)| {
            let a = p.voxel_size;
            DiscreteBoundary::build(&p.mesh, p.kind, a, w.k, res.h + a, &p.label)
        })
        .collect::<Result<Vec<_>, _>>()?;
    // (M17): the exact density of the reconstructed closed walls integrates their union
    let united: Vec<Option<UnionWall>> = scene
        .wall
        .iter()
        .zip(&boundaries)
        .map(|(w, b)| {
            let joins = w.boundary == BoundaryMethod::Reconstructed
                && sim.wall_density == WallDensity::Exact
                && b.kind() != WallKind::Shell;
            joins.then(|| UnionWall {
                mesh: b.mesh(),
                moving: w.motion.is_some(),
            })
        })
        .collect();
    let solids = unite(&united, res.h);
    scene
        .wall
        .iter()
        .zip(placed)
        .zip(boundaries.into_iter().zip(solids))
        .map(|((w, p), (b, solid))| build_wall(w, p, b, solid, res, sim))
        .collect()
}

fn place_wall(
    scene: &Scene,
    i: usize,
    w: &WallSpec,
    res: &Resolution,
    warnings: &mut Vec<String>,
) -> Result<PlacedWall> {
    let (mut mesh, label, default_kind) = match (&w.mesh, &w.box_) {
        (Some(path), _) => {
            let full = scene.resolve(path);
            let mut mesh = TriMesh::load(&full)?;
            // Mirrored CAD and STL exports come inside out: the kind decides the fluid's side
            // only once the normals point out of the enclosed volume.
            if mesh.orient_outward() {
                warnings.push(format!(
                    "{}: closed mesh was inside out (negative signed volume); flipped every \
                     triangle so its normals point out",
                    full.display()
                ));
            }
            (mesh, full.display().to_string(), None)
        }
        (None, Some(b)) => (
            TriMesh::from_box(v3(b.min), v3(b.max)),
            format!("wall[{i}] box"),
            Some(WallKind::Container),
        ),
        (None, None) => unreachable!("validated"),
    };
    mesh.transform(w.scale, v3(w.rotate_deg), v3(w.translate));
    let kind = match w.kind {
        KindSpec::Solid => WallKind::Solid,
        KindSpec::Container => WallKind::Container,
        KindSpec::Shell => WallKind::Shell,
        KindSpec::Auto => default_kind.unwrap_or(if mesh_is_closed(&mesh) {
            WallKind::Solid
        } else {
            WallKind::Shell
        }),
    };
    Ok(PlacedWall {
        label,
        mesh,
        kind,
        voxel_size: voxel_size(w.voxel_size, res),
    })
}

fn build_wall(
    w: &WallSpec,
    placed: PlacedWall,
    boundary: DiscreteBoundary,
    solid: WallSolid,
    res: &Resolution,
    sim: &SimulationSpec,
) -> Result<Wall> {
    let PlacedWall { label, mesh, .. } = placed;
    let model: Box<dyn BoundaryModel> = match w.boundary {
        BoundaryMethod::Reconstructed => {
            Box::new(PolygonWall::new(&boundary, res.h, sim.wall_density, solid))
        }
        // Boundary particles at spacing r, half the fluid's (Akinci et al. 2012).
        BoundaryMethod::Particles => Box::new(ParticleWall::sample(
            &mesh,
            res.radius,
            &Kernels::new(res.h as f32),
            sim.density_kernel,
        )),
    };
    let motion = w.motion.as_ref().map_or(Motion::Static, make_motion);
    Ok(Wall::new(
        label, mesh, boundary, w.slip, motion, w.boundary, model,
    ))
}

fn mesh_is_closed(mesh: &TriMesh) -> bool {
    Topology::build(mesh, "")
        .map(|t| t.is_closed())
        .unwrap_or(false)
}

fn make_motion(m: &MotionSpec) -> Motion {
    let pivot = v3(m.pivot);
    if let Some(o) = &m.oscillation {
        return Motion::Oscillation {
            axis: v3(o.axis).normalize(),
            amplitude: if o.rotation {
                o.amplitude.to_radians()
            } else {
                o.amplitude
            },
            frequency: o.frequency,
            phase: o.phase_deg.to_radians(),
            rotation: o.rotation,
            pivot,
        };
    }
    if m.keyframes.is_empty() {
        return Motion::Steady {
            linear_velocity: v3(m.linear_velocity),
            linear_acceleration: v3(m.linear_acceleration),
            angular_velocity: v3(m.angular_velocity_deg) * std::f64::consts::PI / 180.0,
            pivot,
            start: m.start.unwrap_or(0.0),
            end: m.end.unwrap_or(f64::INFINITY),
        };
    }
    let keys = m
        .keyframes
        .iter()
        .map(|k| Keyframe {
            t: k.t,
            translate: v3(k.translate),
            rotation: rotation_from_deg(v3(k.rotate_deg)),
        })
        .collect();
    Motion::Keyframes { pivot, keys }
}
