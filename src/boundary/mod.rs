//! Boundary models: how a wall enters the fluid's density, pressure force and friction, and
//! what the no-penetration guard checks against (SPEC sec. 3, 8, 9).
//!
//! One [`Wall`] type holds everything about one wall that the set-up, the solver, the export
//! and the summary share: its mesh as written in the scene, its discrete boundary (body frame),
//! its motion, an exact inside test and its [`BoundaryModel`]. The solver asks the model, never
//! which model it is:
//! - [`polygon_wall::PolygonWall`]: the reconstructed polygon wall of the seed paper (analytic
//!   weights of the nearest voxel's plane, or blended over the voxel grid);
//! - [`particle_wall::ParticleWall`]: the boundary-particle baseline of Akinci et al. 2012.
//!
//! The guard ([`guard`]) backs both with the exact segment test against the mesh.

pub mod guard;
pub mod particle_wall;
pub mod polygon_wall;

use glam::{DVec3, Vec3A};
use serde::Deserialize;

use crate::motion::{Motion, WallPose};
use crate::sph::kernels::Kernels;
use crate::sph::params::Params;
use crate::wall::inside::InsideTest;
use crate::wall::{DiscreteBoundary, TriMesh, WallKind};

/// Slip condition of a wall's viscosity term (SPEC sec. 3).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default, Deserialize)]
pub enum Slip {
    #[default]
    #[serde(rename = "no-slip")]
    NoSlip,
    /// Only the normal component of the relative velocity is damped.
    #[serde(rename = "free-slip")]
    FreeSlip,
}

/// Which boundary model a wall uses (`[[wall]] boundary`).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum BoundaryMethod {
    /// The reconstructed polygon wall ([`polygon_wall`]).
    #[default]
    Reconstructed,
    /// Boundary particles, Akinci et al. 2012 ([`particle_wall`]).
    Particles,
}

impl BoundaryMethod {
    pub const BOTH: [BoundaryMethod; 2] =
        [BoundaryMethod::Reconstructed, BoundaryMethod::Particles];

    /// The scene-file name of the method.
    pub fn name(self) -> &'static str {
        match self {
            BoundaryMethod::Reconstructed => "reconstructed",
            BoundaryMethod::Particles => "particles",
        }
    }
}

/// One fluid particle's state as a boundary model sees it (world frame).
#[derive(Clone, Copy, Debug)]
pub struct FluidParticle {
    pub x: Vec3A,
    pub v: Vec3A,
    pub p: f32,
    pub rho: f32,
}

/// What a boundary model needs besides the particle: the wall's pose this step (`None`: static,
/// body frame = world), its slip condition and the simulation's constants.
#[derive(Clone, Copy)]
pub struct WallContext<'a> {
    pub pose: Option<&'a WallPose>,
    pub slip: Slip,
    pub params: &'a Params,
    pub kernels: &'a Kernels,
}

/// The wall plane a particle saw at the start of the step, for the guard (SPEC sec. 8).
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum GuardPlane {
    /// A plane at signed distance `d` (world-frame `normal`); `fills` marks a concave feature's
    /// plane in front of the faces ([`crate::wall::Voxel::fills`]).
    Seen { d: f32, normal: Vec3A, fills: bool },
    /// The model has planes, but none within reach: the mesh is more than h away.
    OutOfReach,
    /// The model has no planes (boundary particles): only the crossing test protects.
    NoPlanes,
}

/// A boundary model: one implementation per paper, each in its own file.
pub trait BoundaryModel: Send + Sync {
    /// Once per step, after the particles were sorted: what each particle (world positions
    /// `pos`) sees of the wall.
    fn sample(
        &mut self,
        boundary: &DiscreteBoundary,
        pos: &[Vec3A],
        pose: Option<&WallPose>,
        params: &Params,
    );

    /// Adds the wall's density at particle `i` (world position `x`) to `rho` and its share of
    /// the gradient moment (docs/method.md (M3)) to `moment`.
    fn add_density(&self, i: usize, x: Vec3A, ctx: &WallContext, rho: &mut f32, moment: &mut f32);

    /// For DFSPH: the gradient with respect to x_i of the density the wall adds at particle `i`
    /// (world position `x`, world frame), and that gradient dotted with the wall's velocity
    /// there, so that the wall's share of Drho_i/Dt is `grad . v_i - grad_dot_v_wall` (0 for
    /// a static wall). WCSPH does not call it.
    fn density_gradient(&self, i: usize, x: Vec3A, ctx: &WallContext) -> (Vec3A, f32);

    /// For DFSPH: what the wall's contact weight (docs/method.md (M18)) adds to particle `i`'s
    /// density constraint (the reported density leaves it out), its gradient (world frame,
    /// also part of [`BoundaryModel::density_gradient`]'s) and that gradient dotted with the
    /// wall's velocity, for the contact limit (M20). Zeros for a wall without one.
    fn contact(&self, _i: usize) -> (f32, Vec3A, f32) {
        (0.0, Vec3A::ZERO, 0.0)
    }

    /// Adds the wall's pressure and friction accelerations of particle `i` to `a`.
    fn add_acceleration(&self, i: usize, fluid: &FluidParticle, ctx: &WallContext, a: &mut Vec3A);

    /// The plane particle `i` saw this step, for the guard.
    fn guard_plane(&self, i: usize) -> GuardPlane;

    /// Whether a start lattice site `p` (body frame) is too close to the wall to keep
    /// (`gap`: the guard's gap).
    fn blocks_start(&self, boundary: &DiscreteBoundary, p: Vec3A, gap: f32) -> bool;

    /// Heap bytes of the model's own data (per-particle samples, boundary particles).
    fn heap_bytes(&self) -> usize;
}

/// A wall of the scene.
pub struct Wall {
    pub label: String,
    /// The world-space mesh at t = 0, as written in the scene (before any inversion and before
    /// any motion). Tests and renders use it, moved by `motion`, as the independent reference.
    pub mesh: TriMesh,
    pub kind: WallKind,
    pub slip: Slip,
    pub motion: Motion,
    pub method: BoundaryMethod,
    /// The discrete boundary in the wall's body frame (the world frame at t = 0).
    pub boundary: DiscreteBoundary,
    /// Exact inside test of `mesh` (body frame), for dropping lattice particles and for the
    /// independent count of particles inside walls.
    pub inside: InsideTest,
    pub model: Box<dyn BoundaryModel>,
    /// Largest lever arm of a mesh vertex about the motion's pivot: bounds the wall's speed.
    lever_arm: f64,
}

impl Wall {
    /// A wall whose `model` was built for `boundary`.
    pub fn new(
        label: String,
        mesh: TriMesh,
        boundary: DiscreteBoundary,
        slip: Slip,
        motion: Motion,
        method: BoundaryMethod,
        model: Box<dyn BoundaryModel>,
    ) -> Wall {
        let lever_arm = motion.lever_arm(&boundary.mesh().vertices);
        Wall {
            label,
            inside: InsideTest::new(&mesh),
            kind: boundary.kind(),
            mesh,
            slip,
            motion,
            method,
            boundary,
            model,
            lever_arm,
        }
    }

    /// Whether the wall moves during the run.
    pub fn is_moving(&self) -> bool {
        !self.motion.is_static()
    }

    /// The wall's pose at `time`; `None` for a static wall (its body frame is the world).
    pub fn pose(&self, time: f64) -> Option<WallPose> {
        self.is_moving()
            .then(|| WallPose::new(&self.motion.state(time)))
    }

    /// An upper bound of the speed of any point of the wall over [0, until].
    pub fn max_speed(&self, until: f64) -> f64 {
        self.motion.max_speed(self.lever_arm, until)
    }

    /// The mesh moved to its pose at `time` (for independent checks and renders).
    pub fn mesh_at(&self, time: f64) -> TriMesh {
        let s = self.motion.state(time);
        let (r, t) = (s.rotation, s.translation());
        TriMesh {
            vertices: self.mesh.vertices.iter().map(|&v| r * v + t).collect(),
            triangles: self.mesh.triangles.clone(),
        }
    }

    /// Bounds of the mesh over its motion from t = 0 until it stops or `duration` ends, from
    /// its bounding box's corners at 64 sampled poses (the auto domain is grown well beyond).
    pub fn swept_bounds(&self, duration: f64) -> (DVec3, DVec3) {
        let (lo, hi) = self.mesh.bounds();
        if !self.is_moving() {
            return (lo, hi);
        }
        let until = self.motion.end_time().min(duration).max(0.0);
        (0..=64)
            .map(|k| self.motion.state(until * k as f64 / 64.0))
            .flat_map(|s| box_corners(lo, hi).map(move |c| s.rotation * c + s.translation()))
            .fold((lo, hi), |(a, b), p| (a.min(p), b.max(p)))
    }

    /// The inside test at `time` for world positions: the wall's pose is evaluated once, and each
    /// point mapped into the body frame (the winding number of the original mesh there).
    pub fn contains_at(&self, time: f64) -> impl Fn(Vec3A) -> bool + Sync + '_ {
        let pose = self.is_moving().then(|| {
            let s = self.motion.state(time);
            (s.rotation.inverse(), s.translation())
        });
        move |p: Vec3A| match pose {
            None => self.contains(p),
            Some((inverse, t)) => self.contains((inverse * (p.as_dvec3() - t)).as_vec3a()),
        }
    }

    /// Whether `p` (body frame) is inside the wall material, by the ray-crossing parity of the
    /// original mesh (`wall::inside`): independent of the discrete boundary and of the
    /// triangles' orientation, so the summary and the tests can use it as the judge. A shell
    /// has no inside.
    pub fn contains(&self, p: Vec3A) -> bool {
        let inside_mesh = self.inside.inside_by_parity(p.as_dvec3());
        match self.kind {
            WallKind::Solid => inside_mesh,
            WallKind::Container => !inside_mesh,
            WallKind::Shell => false,
        }
    }

    /// Whether a start lattice site `p` (world, t = 0) must be dropped: inside the wall, or
    /// closer to it than its model allows.
    pub fn blocks_start(&self, p: Vec3A, gap: f32) -> bool {
        let body = self.pose(0.0).map_or(p, |pose| pose.to_body(p));
        self.model.blocks_start(&self.boundary, body, gap) || self.contains(body)
    }
}

/// The 8 corners of the box [lo, hi].
pub fn box_corners(lo: DVec3, hi: DVec3) -> impl Iterator<Item = DVec3> {
    (0..8).map(move |c| {
        DVec3::new(
            if c & 1 == 0 { lo.x } else { hi.x },
            if c & 2 == 0 { lo.y } else { hi.y },
            if c & 4 == 0 { lo.z } else { hi.z },
        )
    })
}
