//! The scene's `[[wall]]` entries turned into [`Wall`]s: mesh loaded and placed, kind decided,
//! discrete boundary built, boundary model chosen.

use anyhow::Result;
use glam::DVec3;

use crate::boundary::particle_wall::ParticleWall;
use crate::boundary::polygon_wall::PolygonWall;
use crate::boundary::{BoundaryMethod, BoundaryModel, Wall};
use crate::motion::{rotation_from_deg, Keyframe, Motion};
use crate::scene::{Auto, KindSpec, MotionSpec, Scene, WallSpec};
use crate::sph::kernels::Kernels;
use crate::sph::resolution::Resolution;
use crate::wall::topology::Topology;
use crate::wall::{DiscreteBoundary, TriMesh, WallKind};

fn v3(a: [f64; 3]) -> DVec3 {
    DVec3::from_array(a)
}

/// Every wall of `scene`, in order; `warnings` collects what the user should know (one line
/// each, naming the file).
pub fn build_walls(
    scene: &Scene,
    res: &Resolution,
    warnings: &mut Vec<String>,
) -> Result<Vec<Wall>> {
    scene
        .wall
        .iter()
        .enumerate()
        .map(|(i, w)| build_wall(scene, i, w, res, warnings))
        .collect()
}

fn build_wall(
    scene: &Scene,
    i: usize,
    w: &WallSpec,
    res: &Resolution,
    warnings: &mut Vec<String>,
) -> Result<Wall> {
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
    let a = match w.voxel_size {
        Auto::Auto => res.spacing,
        Auto::Value(a) => a,
    };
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
    let boundary = DiscreteBoundary::build(&mesh, kind, a, w.k, res.h + a, &label)?;
    let model: Box<dyn BoundaryModel> = match w.boundary {
        BoundaryMethod::Reconstructed => Box::new(PolygonWall::new(&boundary)),
        // Boundary particles at spacing r, half the fluid's (Akinci et al. 2012).
        BoundaryMethod::Particles => Box::new(ParticleWall::sample(
            &mesh,
            res.radius,
            &Kernels::new(res.h as f32),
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
