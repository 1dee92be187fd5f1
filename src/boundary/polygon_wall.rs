//! The reconstructed polygon wall (the seed paper; SPEC sec. 3-5): each particle near the wall
//! takes the plane of its nearest voxel (eq. 15) and gets the analytic half-space weights of
//! that plane: density F_rho, pressure (docs/method.md (M1), or SPEC's p F_p n) and viscosity
//! F_v. With `wall_density = "exact"` (the default) the density weight and its gradient are the
//! kernel's integral over the true solid from the faces within h ((M15)-(M16)), over the part of
//! the union of the walls' solids the wall owns ((M17)); with `"smooth"`
//! they are blended over the voxel grid ((M5)-(M6)). For DFSPH a particle within r of the mesh
//! also gets the contact weight of its density constraint ((M18)). A moving wall is queried in
//! its body frame (SPEC sec. 7) and moves the fluid through its velocity at the F_v centroid
//! ((M7)).

use glam::Vec3A;
use rayon::prelude::*;

use super::{BoundaryModel, FluidParticle, GuardPlane, Slip, WallContext};
use crate::motion::WallPose;
use crate::sph::params::{Params, PressureTerms, WallDensity};
use crate::wall::exact_solid::{ExactSolid, Seen};
use crate::wall::reach::ReachMap;
use crate::wall::solid_union::{UnionPatch, WallSolid};
use crate::wall::{weights, DiscreteBoundary, WallKind, WallWeights};

/// What one particle in reach sees of the wall this step. For two-sided shell planes `d >= 0`
/// and `normal` already points to the particle's side; `normal` and `weights.density_grad` are
/// in the world frame.
#[derive(Clone, Copy, Debug)]
struct PlaneSample {
    /// `INFINITY` when no voxel is within reach after all.
    d: f32,
    normal: Vec3A,
    /// The plane fills a concave edge or corner ([`crate::wall::Voxel::fills`]).
    fills: bool,
    /// The nearest plane's weights, or those blended over the voxel grid; 0 out of reach.
    weights: WallWeights,
    /// A moving wall's velocity at the F_v centroid ((M7)); 0 for a static wall.
    wall_velocity: Vec3A,
}

/// What a particle out of every voxel's reach sees: no plane, no weights.
const NO_PLANE: PlaneSample = PlaneSample {
    d: f32::INFINITY,
    normal: Vec3A::ZERO,
    fills: false,
    weights: WallWeights {
        density: 0.0,
        density_grad: Vec3A::ZERO,
        moment: 0.0,
        contact: 0.0,
        contact_grad: Vec3A::ZERO,
    },
    wall_velocity: Vec3A::ZERO,
};

/// Marks a particle in [`PolygonWall::slot`] that is out of every voxel's reach.
const OUT_OF_REACH: u32 = u32::MAX;

/// The per-particle planes of one reconstructed wall, kept for the particles within reach of
/// a voxel only (most particles are not).
pub struct PolygonWall {
    /// Where a particle may be within reach of a voxel.
    reach: ReachMap,
    /// Per particle, the index of its sample in `samples`, or [`OUT_OF_REACH`].
    slot: Vec<u32>,
    /// The particles within reach, in index order, and their samples.
    in_reach: Vec<u32>,
    samples: Vec<PlaneSample>,
    /// The wall moved this step (its samples carry the wall's velocity).
    moving: bool,
    /// The faces of the solid the wall owns, per cell of size h, for `wall_density = "exact"` on
    /// a closed wall (a shell has no solid to integrate).
    exact: Option<ExactSolid>,
    /// A moving wall's faces clipped against the static walls this step ((M17)).
    patch: UnionPatch,
}

impl PolygonWall {
    /// The model of `boundary` for kernel support `h`; `solid`: the part of the union of the
    /// walls' solids it owns ([`crate::wall::solid_union::unite`]).
    pub fn new(
        boundary: &DiscreteBoundary,
        h: f64,
        density: WallDensity,
        solid: WallSolid,
    ) -> PolygonWall {
        let exact = density == WallDensity::Exact && boundary.kind() != WallKind::Shell;
        PolygonWall {
            reach: ReachMap::new(
                boundary.voxels().iter().map(|v| v.centre()),
                boundary.reach() as f32,
            ),
            slot: Vec::new(),
            in_reach: Vec::new(),
            samples: Vec::new(),
            moving: false,
            exact: exact.then(|| ExactSolid::new(boundary.mesh(), solid, h)),
            patch: UnionPatch::default(),
        }
    }

    /// `grad` . the wall's velocity at particle `i`'s sample (0 for a static wall).
    fn along_wall_velocity(&self, i: usize, grad: Vec3A) -> f32 {
        if self.moving {
            grad.dot(self.plane(i).wall_velocity)
        } else {
            0.0
        }
    }

    /// Particle `i`'s sample ([`NO_PLANE`] out of reach).
    fn plane(&self, i: usize) -> &PlaneSample {
        match self.slot[i] {
            OUT_OF_REACH => &NO_PLANE,
            k => &self.samples[k as usize],
        }
    }
}

/// (M15)-(M17): the density weight and its gradient of the wall's solid near `p` (body frame);
/// the gradient moment from the voxel blend ((M5), exact on faces).
fn exact_weights(
    exact: &ExactSolid,
    patch: &UnionPatch,
    boundary: &DiscreteBoundary,
    p: Vec3A,
    params: &Params,
) -> WallWeights {
    let (h, rho0, kernel) = (params.h, params.rho0, params.density_kernel);
    match exact.seen(boundary.mesh(), patch, p, h, kernel) {
        Seen::Nothing => WallWeights::default(),
        Seen::Plane { d, normal } => {
            WallWeights::of_plane(d as f32, normal.as_vec3a(), h, rho0, kernel) // exact here
        }
        Seen::Solid(solid) => {
            let moment = boundary
                .smooth_weights(p, h, rho0, kernel)
                .map_or(0.0, |blend| blend.moment);
            WallWeights {
                density: rho0 * solid.fraction as f32,
                density_grad: solid.gradient.as_vec3a() * rho0,
                moment,
                contact: 0.0,
                contact_grad: Vec3A::ZERO,
            }
        }
    }
}

/// The density weights a particle at `p` (body frame) takes from a reconstructed wall, as the
/// density pass and the pressure force use them, with `exact` as [`PolygonWall::new`] builds it
/// (for `"exact"` on a closed wall, else `None`) and this step's `patch` (a moving wall's,
/// [`ExactSolid::patch`]; empty otherwise). `None` out of reach.
pub fn density_weights(
    boundary: &DiscreteBoundary,
    exact: Option<&ExactSolid>,
    patch: &UnionPatch,
    p: Vec3A,
    params: &Params,
) -> Option<WallWeights> {
    let sample = sample_plane(boundary, exact, patch, p, params);
    sample.d.is_finite().then_some(sample.weights)
}

/// The plane and weights seen from `p` (body frame); shell planes turned to `p`'s side.
fn sample_plane(
    boundary: &DiscreteBoundary,
    exact: Option<&ExactSolid>,
    patch: &UnionPatch,
    p: Vec3A,
    params: &Params,
) -> PlaneSample {
    let Some(w) = boundary.query(p) else {
        return NO_PLANE;
    };
    let (d, normal, fills) = if w.two_sided && w.d < 0.0 {
        (-w.d, -w.normal, false)
    } else {
        (w.d, w.normal, w.fills)
    };
    let (h, rho0, kernel) = (params.h, params.rho0, params.density_kernel);
    let mut weights = match (exact, params.wall_density) {
        (Some(exact), _) => Some(exact_weights(exact, patch, boundary, p, params)),
        (None, WallDensity::Nearest) => None,
        (None, _) => boundary.smooth_weights(p, h, rho0, kernel),
    }
    .unwrap_or_else(|| WallWeights::of_plane(d, normal, h, rho0, kernel)); // SPEC eq. 8-10
    if params.wall_contact && d < params.radius + boundary.voxel_size() as f32 {
        add_contact_weight(&mut weights, boundary, exact, p, params);
    }
    PlaneSample {
        d,
        normal,
        fills,
        weights,
        wall_velocity: Vec3A::ZERO,
    }
}

/// (M18), DFSPH's wall contact weight: within the lattice's wall distance r of the mesh, a
/// particle's density constraint gains C = [`CONTACT_STIFFNESS`] rho0 times the contact
/// weight of the surface near it, its planes' integrals combined ([`ExactSolid::contact`];
/// (1 - d / r)^2 at distance d from a plane), and its gradient, so that a wall layer pressed
/// toward the wall gains density and the density solve holds it (the exact (M15) weight
/// alone stays flat along the normal, docs/dfsph.md); the reported density leaves C out. Zero at r, where a lattice laid against
/// the wall sits, so a start lattice is constrained as it was without it. A wall without an
/// exact solid (a shell, `wall_density` other than `"exact"`) takes (1 - d / r)^2 of the
/// distance d to the nearest surface point, whose reach a voxel finer than r cuts to the voxel
/// ([`DiscreteBoundary::surface_near`] looks within one).
fn add_contact_weight(
    weights: &mut WallWeights,
    boundary: &DiscreteBoundary,
    exact: Option<&ExactSolid>,
    p: Vec3A,
    params: &Params,
) {
    let (weight, grad) = match exact {
        Some(exact) => {
            let contact = exact.contact(boundary.mesh(), p, params.radius as f64);
            (contact.weight as f32, contact.gradient.as_vec3a())
        }
        None => {
            let reach = params.radius.min(boundary.voxel_size() as f32);
            let Some((dist, away)) = boundary.surface_near(p, reach) else {
                return;
            };
            let u = 1.0 - dist / reach;
            (u * u, -away * (2.0 * u / reach))
        }
    };
    let c = CONTACT_STIFFNESS * params.rho0;
    weights.contact = c * weight;
    weights.contact_grad = grad * c;
    weights.density_grad += weights.contact_grad;
}

/// C's value at the wall, in rho0: stiff enough that a tank's wall layer stays off the guard's
/// gap, soft enough that a piston's start does not fling the water (docs/dfsph.md, "The wall
/// contact weight").
const CONTACT_STIFFNESS: f32 = 0.4;

/// (M20) C at 0.6 r, the most DFSPH's density solve lets a particle's predicted C reach even
/// where the fluid around it is too sparse for the density constraint to act (a free surface
/// meeting a wall), so that the solve, not the guard at r / 2, keeps it off the wall.
pub const CONTACT_LIMIT: f32 = CONTACT_STIFFNESS * (1.0 - 0.6) * (1.0 - 0.6);

impl BoundaryModel for PolygonWall {
    fn sample(
        &mut self,
        boundary: &DiscreteBoundary,
        pos: &[Vec3A],
        pose: Option<&WallPose>,
        params: &Params,
    ) {
        if let (Some(exact), Some(pose)) = (&self.exact, pose) {
            exact.patch(&pose.body_from_world(), &mut self.patch); // (M17)
        }
        let (reach, exact, patch) = (&self.reach, self.exact.as_ref(), &self.patch);
        let body = |p: Vec3A| pose.map_or(p, |pose| pose.to_body(p));
        self.slot.resize(pos.len(), OUT_OF_REACH);
        self.slot
            .par_iter_mut()
            .zip(pos.par_iter())
            .with_min_len(512)
            .for_each(|(slot, &p)| {
                *slot = if reach.may_reach(body(p)) {
                    0
                } else {
                    OUT_OF_REACH
                }
            });
        self.in_reach.clear();
        for (i, slot) in self.slot.iter_mut().enumerate() {
            if *slot != OUT_OF_REACH {
                *slot = self.in_reach.len() as u32;
                self.in_reach.push(i as u32);
            }
        }
        self.moving = pose.is_some();
        let h = params.h;
        let sample = |i: &u32| {
            let p = pos[*i as usize];
            let Some(pose) = pose else {
                return sample_plane(boundary, exact, patch, p, params);
            };
            let mut plane = sample_plane(boundary, exact, patch, pose.to_body(p), params);
            plane.normal = pose.rotate(plane.normal);
            plane.weights.density_grad = pose.rotate(plane.weights.density_grad);
            plane.weights.contact_grad = pose.rotate(plane.weights.contact_grad);
            if plane.d.is_finite() {
                // (M7): at the F_v-weighted centroid of the wall half-space
                let depth = h * weights::viscosity_centroid_depth(plane.d / h);
                plane.wall_velocity = pose.velocity_at(p - plane.normal * depth);
            }
            plane
        };
        self.samples.clear();
        self.samples
            .par_extend(self.in_reach.par_iter().with_min_len(64).map(sample));
    }

    fn add_density(
        &self,
        i: usize,
        _x: Vec3A,
        _ctx: &WallContext,
        rho: &mut f32,
        moment: &mut f32,
    ) {
        let w = &self.plane(i).weights;
        *rho += w.density;
        *moment += w.moment;
    }

    fn contact(&self, i: usize) -> (f32, Vec3A, f32) {
        let weights = &self.plane(i).weights;
        let grad = weights.contact_grad;
        (weights.contact, grad, self.along_wall_velocity(i, grad))
    }

    /// The density weight's gradient (the blended (M6) or the one plane's, with (M18)'s), and
    /// the wall's velocity at the F_v centroid ((M7)) for a moving wall.
    fn density_gradient(&self, i: usize, _x: Vec3A, _ctx: &WallContext) -> (Vec3A, f32) {
        let grad = self.plane(i).weights.density_grad;
        (grad, self.along_wall_velocity(i, grad))
    }

    fn add_acceleration(&self, i: usize, fluid: &FluidParticle, ctx: &WallContext, a: &mut Vec3A) {
        let plane = self.plane(i);
        let prm = ctx.params;
        let (h, mu) = (prm.h, prm.mu);
        let d = plane.d;
        if d >= h {
            return;
        }
        let FluidParticle { v, p, rho, .. } = *fluid;
        let (alpha, n) = (d / h, plane.normal);
        *a += match prm.pressure_terms {
            PressureTerms::Consistent => plane.weights.density_grad * -(p / (rho * rho)), // (M1)
            PressureTerms::Spec => n * (p * weights::pressure(alpha, h) / rho),
        };
        // v_wall - v_i (v_wall = 0 for a static wall)
        let rel = if self.moving {
            plane.wall_velocity - v
        } else {
            -v
        };
        let rel = match ctx.slip {
            Slip::NoSlip => rel,
            Slip::FreeSlip => n * rel.dot(n),
        };
        *a += rel * (weights::viscosity(alpha, mu, h) / rho); // SPEC eq. 11-13
    }

    fn guard_plane(&self, i: usize) -> GuardPlane {
        let plane = self.plane(i);
        if plane.d.is_finite() {
            GuardPlane::Seen {
                d: plane.d,
                normal: plane.normal,
                fills: plane.fills,
            }
        } else {
            GuardPlane::OutOfReach
        }
    }

    /// Closer than half the gap to the plane: a lattice laid against a wall starts r from it,
    /// and the guard's first step moves particles a little closer than the gap.
    fn blocks_start(&self, boundary: &DiscreteBoundary, p: Vec3A, gap: f32) -> bool {
        let min = 0.5 * gap;
        boundary.query(p).is_some_and(|s| {
            if s.fills {
                // a plane filling a concave edge or corner lies in front of the faces (M14):
                // the guard keeps the gap from the faces there, so the start does too
                boundary.surface_near(p, min).is_some()
            } else {
                let d = if s.two_sided { s.d.abs() } else { s.d };
                d < min
            }
        })
    }

    fn heap_bytes(&self) -> usize {
        self.samples.capacity() * std::mem::size_of::<PlaneSample>()
            + (self.slot.capacity() + self.in_reach.capacity()) * std::mem::size_of::<u32>()
            + self.exact.as_ref().map_or(0, ExactSolid::heap_bytes)
            + self.patch.heap_bytes()
            + self.reach.heap_bytes()
    }
}
