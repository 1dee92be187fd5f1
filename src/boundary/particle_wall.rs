//! The particle-wall baseline (SPEC sec. 9; Akinci et al. 2012, "Versatile rigid-fluid coupling
//! for incompressible SPH"): the wall mesh is sampled with boundary particles at spacing about r,
//! each boundary particle b gets the volume V_b = 1 / sum_k W_bk over the wall's own boundary
//! particles (so psi_b = rho0 V_b), and fluid particle i gains
//!
//! - density      rho0 sum_b V_b W_ib                       (Akinci eq. 4-5),
//! - pressure     the same pair term as the fluid with the boundary particle at the mirror state
//!   (p_b = p_i, rho_b = rho0), so for `PressureTerms::Consistent` the gradient of the density
//!   term above: -(p_i / rho_i^2) rho0 sum_b V_b grad W_ib (Akinci eq. 10),
//! - friction     the fluid's viscosity term with v_b = 0: mu sum_b V_b (0 - v_i) / rho_i lap W_ib,
//!   plus the fluid's artificial viscosity on approaching pairs, which is Akinci's friction
//!   term (eq. 11-13: Pi_ib from alpha h c / rho); without it impacts on a particle wall are
//!   elastic, as its pressure force is conservative (normal components only on free-slip
//!   walls, along the sampled triangle's normal).
//!
//! The kernels are the fluid's; the boundary particles never move, so their neighbour grid is
//! built once: a hash of cells of size h holding index ranges of the cell-sorted particles.

use glam::{DVec3, IVec3, Vec3A};
use rustc_hash::FxHashMap;

use super::{BoundaryModel, FluidParticle, GuardPlane, Slip, WallContext};
use crate::motion::WallPose;
use crate::sph::kernels::{DensityKernel, Kernels};
use crate::sph::params::{Params, PressureTerms};
use crate::wall::{DiscreteBoundary, TriMesh};

/// Boundary particles of one wall with their volumes and a static neighbour grid.
pub struct ParticleWall {
    /// Positions, sorted by grid cell.
    pos: Vec<Vec3A>,
    /// Unit normal of the triangle each particle was sampled on (for free slip).
    normal: Vec<Vec3A>,
    /// Akinci's volume V_b = 1 / sum_k W_bk.
    volume: Vec<f32>,
    cell_size: f32,
    /// Cell -> `start..end` range into the sorted arrays.
    cells: FxHashMap<IVec3, (u32, u32)>,
    /// [`rest_distance`] of the fluid lattice: closer start sites are dropped.
    rest_distance: f32,
    /// The density kernel of the volumes, the density and its gradient.
    kernel: DensityKernel,
}

impl ParticleWall {
    /// Samples every triangle of `mesh` at spacing at most `spacing` (rows parallel to its
    /// longest edge, plus its three edges), drops samples closer than half a spacing to an
    /// earlier one (shared edges and vertices are sampled by every triangle touching them), and
    /// computes the volumes with the density kernel `kernel` of support `kernels`' h, which its
    /// density and gradient then use too (the solver's, (M19)). `spacing` is the
    /// fluid's particle radius r (Akinci et al. 2012: boundary particles at half the fluid's
    /// spacing 2r), so the fluid lattice's rest distance is taken at spacing 2r, h = 4r.
    pub fn sample(
        mesh: &TriMesh,
        spacing: f64,
        kernels: &Kernels,
        kernel: DensityKernel,
    ) -> ParticleWall {
        let min_gap = 0.5 * spacing;
        let mut kept = Dedup::new(min_gap);
        let mut pos = Vec::new();
        let mut normal = Vec::new();
        for t in 0..mesh.triangles.len() as u32 {
            let n = mesh.triangle_normal(t).as_vec3a();
            for p in triangle_samples(&mesh.corners(t), spacing) {
                if kept.insert(p) {
                    pos.push(p.as_vec3a());
                    normal.push(n);
                }
            }
        }
        let h = kernels.h;
        let cell_of = |p: Vec3A| (p / h).floor().as_ivec3();
        let mut order: Vec<u32> = (0..pos.len() as u32).collect();
        order.sort_by_key(|&i| {
            let c = cell_of(pos[i as usize]);
            (c.z, c.y, c.x)
        });
        let pos: Vec<Vec3A> = order.iter().map(|&i| pos[i as usize]).collect();
        let normal: Vec<Vec3A> = order.iter().map(|&i| normal[i as usize]).collect();
        let mut cells: FxHashMap<IVec3, (u32, u32)> = FxHashMap::default();
        for (i, &p) in pos.iter().enumerate() {
            let range = cells.entry(cell_of(p)).or_insert((i as u32, i as u32));
            range.1 = i as u32 + 1;
        }
        let mut wall = ParticleWall {
            volume: vec![0.0; pos.len()],
            pos,
            normal,
            cell_size: h,
            cells,
            rest_distance: rest_distance(2.0 * spacing, 4.0 * spacing) as f32,
            kernel,
        };
        wall.volume = wall
            .pos
            .iter()
            .map(|&p| {
                let mut sum = 0.0;
                wall.for_each_near(p, |k| {
                    sum += kernels.density_w_r2(kernel, (wall.pos[k] - p).length_squared())
                });
                1.0 / sum // includes W(0) of the particle itself, so never zero
            })
            .collect();
        wall
    }

    pub fn len(&self) -> usize {
        self.pos.len()
    }

    pub fn is_empty(&self) -> bool {
        self.pos.is_empty()
    }

    pub fn positions(&self) -> &[Vec3A] {
        &self.pos
    }

    pub fn volumes(&self) -> &[f32] {
        &self.volume
    }

    /// Calls `f(b)` for every boundary particle in the 27 cells around `p` (a superset of those
    /// within h).
    #[inline]
    fn for_each_near(&self, p: Vec3A, mut f: impl FnMut(usize)) {
        let c = (p / self.cell_size).floor().as_ivec3();
        for z in -1..=1 {
            for y in -1..=1 {
                for x in -1..=1 {
                    if let Some(&(s, e)) = self.cells.get(&(c + IVec3::new(x, y, z))) {
                        (s as usize..e as usize).for_each(&mut f);
                    }
                }
            }
        }
    }

    /// Density the wall adds at `x`: rho0 sum_b V_b W(x - x_b).
    pub fn density(&self, x: Vec3A, kernels: &Kernels, rho0: f32) -> f32 {
        rho0 * self.volume_sum(x, |r2| kernels.density_w_r2(self.kernel, r2))
    }

    /// The wall's share of the gradient moment at `x` (see the solver's density pass):
    /// sum_b V_b |grad W_spiky|(r) r / 3, as for a fluid neighbour.
    pub fn gradient_moment(&self, x: Vec3A, kernels: &Kernels) -> f32 {
        self.volume_sum(x, |r2| {
            let r = r2.sqrt();
            kernels.spiky.magnitude(r) * r / 3.0
        })
    }

    /// Gradient at `x` of [`Self::density`]: -rho0 sum_b V_b g(r) (x - x_b), with the poly6
    /// gradient grad W = -g(r) r_vec (Akinci's psi_b = rho0 V_b times grad W).
    pub fn density_gradient(&self, x: Vec3A, kernels: &Kernels, rho0: f32) -> Vec3A {
        let mut g = Vec3A::ZERO;
        self.for_each_near(x, |b| {
            let r_vec = x - self.pos[b];
            let r2 = r_vec.length_squared();
            g -= r_vec * (self.volume[b] * kernels.density_grad_over_r(self.kernel, r2));
        });
        g * rho0
    }

    /// sum_b V_b f(|x - x_b|^2) over the boundary particles near `x`; `f` must vanish beyond h.
    fn volume_sum(&self, x: Vec3A, f: impl Fn(f32) -> f32) -> f32 {
        let mut sum = 0.0;
        self.for_each_near(x, |b| {
            sum += self.volume[b] * f((x - self.pos[b]).length_squared())
        });
        sum
    }

    /// Acceleration the wall gives a fluid particle at `x` with velocity `v`, pressure `p` and
    /// density `rho` (pressure and friction, see the module comment).
    pub fn acceleration(
        &self,
        fluid: &FluidParticle,
        params: &Params,
        kernels: &Kernels,
        slip: Slip,
    ) -> Vec3A {
        let FluidParticle { x, v, p, rho } = *fluid;
        let h2 = params.h * params.h;
        let consistent = params.pressure_terms == PressureTerms::Consistent;
        let av = params.artificial_viscosity;
        let mut a = Vec3A::ZERO;
        self.for_each_near(x, |b| {
            let r_vec = x - self.pos[b];
            let r2 = r_vec.length_squared();
            if r2 >= h2 {
                return;
            }
            let r = r2.sqrt().max(1e-9);
            let vol = self.volume[b];
            a += r_vec
                * if consistent {
                    // -(p_i/rho_i^2) m_b grad W, m_b = rho0 V_b, grad W = -g(r) r_vec, W the
                    // volumes' kernel
                    p / (rho * rho)
                        * params.rho0
                        * vol
                        * kernels.density_grad_over_r(self.kernel, r2)
                } else {
                    // eq. 6 with p_b = p_i, rho_b = rho0: -(p_i V_b / rho_i) grad W_spiky
                    p * vol / rho * kernels.spiky.magnitude(r) / r
                };
            let nb = self.normal[b];
            let tangential_too = slip == Slip::NoSlip;
            let rel = if tangential_too { v } else { nb * v.dot(nb) };
            a -= rel * (params.mu * vol / rho * kernels.visc.lap(r));
            // Akinci's friction: the fluid's own artificial viscosity on approaching pairs,
            // with m_b = rho0 V_b and rho_b = rho0 (normal part only on free-slip walls).
            let approach = v.dot(r_vec);
            if av > 0.0 && approach < 0.0 {
                let mu_ib = params.h * approach / (r2 + 0.01 * h2);
                let pi_ib = -av * params.sound_speed * mu_ib / (0.5 * (rho + params.rho0));
                let f = r_vec * (params.rho0 * vol * pi_ib * kernels.spiky.magnitude(r) / r);
                a += if tangential_too { f } else { nb * f.dot(nb) };
            }
        });
        a
    }
}

impl BoundaryModel for ParticleWall {
    /// Boundary particles never move in the body frame: nothing to sample.
    fn sample(&mut self, _: &DiscreteBoundary, _: &[Vec3A], _: Option<&WallPose>, _: &Params) {}

    /// Boundary particles stay in the body frame, like the voxels.
    fn add_density(&self, _i: usize, x: Vec3A, ctx: &WallContext, rho: &mut f32, moment: &mut f32) {
        let x_body = ctx.pose.map_or(x, |p| p.to_body(x));
        *rho += self.density(x_body, ctx.kernels, ctx.params.rho0);
        *moment += self.gradient_moment(x_body, ctx.kernels);
    }

    /// In the body frame, rotated back; a moving wall's velocity taken at x_i (rigid motion:
    /// it differs from the boundary particles' own by at most omega h).
    fn density_gradient(&self, _i: usize, x: Vec3A, ctx: &WallContext) -> (Vec3A, f32) {
        let (k, rho0) = (ctx.kernels, ctx.params.rho0);
        match ctx.pose {
            None => (self.density_gradient(x, k, rho0), 0.0),
            Some(pose) => {
                let grad = pose.rotate(self.density_gradient(pose.to_body(x), k, rho0));
                (grad, grad.dot(pose.velocity_at(x)))
            }
        }
    }

    fn add_acceleration(&self, _i: usize, fluid: &FluidParticle, ctx: &WallContext, a: &mut Vec3A) {
        let (prm, k) = (ctx.params, ctx.kernels);
        *a += match ctx.pose {
            None => self.acceleration(fluid, prm, k, ctx.slip),
            // In the body frame, with the velocity relative to the wall's own at x_i (rigid
            // motion: it differs from the boundary particles' by at most omega h).
            Some(pose) => {
                let body = FluidParticle {
                    x: pose.to_body(fluid.x),
                    v: pose.unrotate(fluid.v - pose.velocity_at(fluid.x)),
                    ..*fluid
                };
                pose.rotate(self.acceleration(&body, prm, k, ctx.slip))
            }
        };
    }

    fn guard_plane(&self, _i: usize) -> GuardPlane {
        GuardPlane::NoPlanes
    }

    /// Closer to the wall's plane than the lattice's [`rest_distance`].
    fn blocks_start(&self, boundary: &DiscreteBoundary, p: Vec3A, _gap: f32) -> bool {
        boundary.query(p).is_some_and(|s| {
            let d = if s.two_sided { s.d.abs() } else { s.d };
            d < self.rest_distance
        })
    }

    fn heap_bytes(&self) -> usize {
        let entry = std::mem::size_of::<(IVec3, (u32, u32))>() + 1;
        (self.pos.capacity() + self.normal.capacity()) * std::mem::size_of::<Vec3A>()
            + self.volume.capacity() * 4
            + self.cells.capacity() * entry
    }
}

/// Distance from a flat particle wall at which the first layer of a cubic fluid lattice of
/// spacing `s` is at rest density. The wall's density there, rho0 (1 - (d/h)^2)^4 (the poly6
/// integral over a plane at distance d over that at 0, which Akinci's volumes normalise to rho0),
/// must replace the lattice layers missing behind the wall. With h = 2s that is d = 2.3 r: a
/// lattice laid r from a particle wall starts 30 % compressed (the Tait pressure then blows the
/// fluid apart), so the lattice keeps this distance from particle walls.
pub fn rest_distance(s: f64, h: f64) -> f64 {
    let kernel = crate::sph::kernels::Poly6::new(h as f32);
    let n = (h / s).ceil() as i32;
    let layer = |k: i32| -> f64 {
        let mut sum = 0.0;
        for i in -n..=n {
            for j in -n..=n {
                let r2 = ((i * i + j * j + k * k) as f64) * s * s;
                sum += kernel.w_r2(r2 as f32) as f64;
            }
        }
        sum
    };
    let total: f64 = (-n..=n).map(layer).sum();
    let missing: f64 = (-n..0).map(layer).sum::<f64>() / total;
    h * (1.0 - missing.powf(0.25)).sqrt()
}

/// Points on a triangle at spacing at most `s`: rows parallel to the longest edge (the first row
/// is that edge, the last the opposite corner), then the other two edges.
fn triangle_samples(tri: &[DVec3; 3], s: f64) -> Vec<DVec3> {
    let longest = (0..3)
        .max_by(|&i, &j| {
            let len = |k: usize| tri[k].distance_squared(tri[(k + 1) % 3]);
            len(i).total_cmp(&len(j))
        })
        .unwrap_or(0);
    let (a, b, apex) = (tri[longest], tri[(longest + 1) % 3], tri[(longest + 2) % 3]);
    let base_dir = (b - a).normalize_or_zero();
    let height = ((apex - a) - base_dir * (apex - a).dot(base_dir)).length();
    let rows = (height / s).ceil().max(1.0) as usize;
    let mut out = Vec::new();
    for k in 0..=rows {
        let f = k as f64 / rows as f64;
        out.extend(segment_samples(a.lerp(apex, f), b.lerp(apex, f), s));
    }
    out.extend(segment_samples(b, apex, s));
    out.extend(segment_samples(apex, a, s));
    out
}

/// Both end points and evenly spaced points between, at most `s` apart.
fn segment_samples(p: DVec3, q: DVec3, s: f64) -> impl Iterator<Item = DVec3> {
    let n = (p.distance(q) / s).ceil().max(1.0) as usize;
    (0..=n).map(move |j| p.lerp(q, j as f64 / n as f64))
}

/// Accepts points that are at least `min_gap` from every point accepted before.
struct Dedup {
    min_gap: f64,
    cells: FxHashMap<IVec3, Vec<DVec3>>,
}

impl Dedup {
    fn new(min_gap: f64) -> Self {
        Self {
            min_gap,
            cells: FxHashMap::default(),
        }
    }

    fn insert(&mut self, p: DVec3) -> bool {
        let c = (p / self.min_gap).floor().as_ivec3();
        let g2 = self.min_gap * self.min_gap;
        for z in -1..=1 {
            for y in -1..=1 {
                for x in -1..=1 {
                    let near = self.cells.get(&(c + IVec3::new(x, y, z)));
                    if near.is_some_and(|v| v.iter().any(|q| q.distance_squared(p) < g2)) {
                        return false;
                    }
                }
            }
        }
        self.cells.entry(c).or_default().push(p);
        true
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn fluid(x: Vec3A, v: Vec3A, p: f32, rho: f32) -> FluidParticle {
        FluidParticle { x, v, p, rho }
    }

    fn square(side: f64) -> TriMesh {
        TriMesh {
            vertices: vec![
                DVec3::new(0.0, 0.0, 0.0),
                DVec3::new(side, 0.0, 0.0),
                DVec3::new(side, side, 0.0),
                DVec3::new(0.0, side, 0.0),
            ],
            triangles: vec![[0, 1, 2], [0, 2, 3]],
        }
    }

    /// Samples cover the triangle: every point of it is within one spacing of a sample, no two
    /// samples are closer than half a spacing, and the count matches area / spacing^2.
    #[test]
    fn sampling_covers_the_mesh_evenly() {
        let (side, s) = (0.1, 0.005);
        let k = Kernels::new(4.0 * s as f32);
        let wall = ParticleWall::sample(&square(side), s, &k, DensityKernel::Poly6);
        let pos = wall.positions();
        for i in 0..=40 {
            for j in 0..=40 {
                let q = Vec3A::new(i as f32 / 40.0, j as f32 / 40.0, 0.0) * side as f32;
                let nearest = pos.iter().map(|p| p.distance(q)).fold(f32::MAX, f32::min);
                assert!(
                    nearest <= s as f32,
                    "{q} is {nearest} from the nearest sample"
                );
            }
        }
        let closest = (0..pos.len())
            .flat_map(|i| (0..i).map(move |j| (i, j)))
            .map(|(i, j)| pos[i].distance(pos[j]))
            .fold(f32::MAX, f32::min);
        assert!(closest >= 0.5 * s as f32 - 1e-6, "{closest}");
        // a square lattice of spacing s has (side / s + 1)^2 points; rows along the diagonal are
        // a little denser
        let lattice = (side / s + 1.0).powi(2);
        let ratio = pos.len() as f64 / lattice;
        assert!((0.9..1.6).contains(&ratio), "{} samples", pos.len());
    }

    /// Akinci's volume makes the wall's own density sum rho0 at each boundary particle, and
    /// far from the border of a flat sheet the volumes equal the inverse lattice sum.
    #[test]
    fn volumes_give_rest_density_on_the_sheet() {
        let (side, s) = (0.2, 0.005);
        let k = Kernels::new(4.0 * s as f32);
        let wall = ParticleWall::sample(&square(side), s, &k, DensityKernel::Poly6);
        let h = k.h;
        let interior = |p: Vec3A| p.x.min(p.y).min(side as f32 - p.x.max(p.y)) > h;
        let mut worst = 0.0f32;
        for &p in wall.positions().iter().filter(|&&p| interior(p)) {
            worst = worst.max((wall.density(p, &k, 1000.0) / 1000.0 - 1.0).abs());
        }
        println!("largest deviation from rho0 on the sheet: {worst}");
        assert!(worst < 0.01, "{worst}");
    }

    /// Density next to a large sheet falls off with the distance as the sheet's own kernel sum
    /// does: zero beyond h, and at d = h/2 the ratio to the on-sheet value is the ratio of the
    /// poly6 integrals over a plane, (1 - (d/h)^2)^4.
    #[test]
    fn density_next_to_a_sheet_follows_the_plane_integral() {
        let (side, s) = (0.2, 0.0025);
        let h = 4.0 * s as f32;
        let k = Kernels::new(h);
        let wall = ParticleWall::sample(&square(side), s, &k, DensityKernel::Poly6);
        let centre = Vec3A::new(0.1, 0.1, 0.0);
        let on = wall.density(centre, &k, 1000.0);
        let half = wall.density(centre + Vec3A::Z * (0.5 * h), &k, 1000.0);
        let expected = (1.0f32 - 0.25).powi(4);
        assert!((half / on - expected).abs() < 0.01, "{}", half / on);
        assert_eq!(
            wall.density(centre + Vec3A::Z * (1.01 * h), &k, 1000.0),
            0.0
        );
    }

    /// The first layer of a half lattice laid `rest_distance` above a large particle sheet is at
    /// rho0, by direct summation of the fluid and wall densities (mass from the lattice sum).
    #[test]
    fn half_lattice_at_the_rest_distance_is_at_rest_density() {
        let r = 0.0025;
        let (s, h) = (2.0 * r, 4.0 * r);
        let k = Kernels::new(h as f32);
        let wall = ParticleWall::sample(&square(0.2), r, &k, DensityKernel::Poly6);
        let d = rest_distance(s, h);
        assert!((d / r - 2.3).abs() < 0.1, "{}", d / r);
        let mass = 1000.0 * s.powi(3)
            / crate::sph::resolution::lattice_density_sum(s, h, DensityKernel::Poly6);
        let x = DVec3::new(0.1, 0.1, d);
        let mut fluid = 0.0;
        for i in -3..=3 {
            for j in -3..=3 {
                for l in 0..=3 {
                    let q = x + DVec3::new(i as f64, j as f64, l as f64) * s;
                    fluid += k.poly6.w_r2(x.distance_squared(q) as f32) as f64;
                }
            }
        }
        let rho = mass * fluid + wall.density(x.as_vec3a(), &k, 1000.0) as f64;
        assert!((rho / 1000.0 - 1.0).abs() < 0.01, "{rho}");
    }

    /// Over a large sheet the pressure acceleration is the gradient of the wall density
    /// rho0 (1 - (d/h)^2)^4: -(p/rho^2) dF/dd along the normal, no tangential part; and on a
    /// free-slip sheet a particle sliding along it feels no tangential force at all.
    #[test]
    fn pressure_is_the_density_gradient_and_free_slip_has_no_drag() {
        let s = 0.0025;
        let h = 4.0 * s as f32;
        let k = Kernels::new(h);
        let wall = ParticleWall::sample(&square(0.2), s, &k, DensityKernel::Poly6);
        let prm = crate::sph::params::test_params(h);
        let d = 0.5 * h;
        let x = Vec3A::new(0.1, 0.1, d);
        let (p, rho) = (2000.0, 1000.0);
        let a = wall.acceleration(&fluid(x, Vec3A::ZERO, p, rho), &prm, &k, Slip::NoSlip);
        let q = 1.0 - (d / h).powi(2);
        let expected = p / (rho * rho) * 1000.0 * 8.0 * d / (h * h) * q.powi(3);
        assert!((a.z / expected - 1.0).abs() < 0.01, "{} vs {expected}", a.z);
        assert!(a.x.abs().max(a.y.abs()) < 1e-3 * a.z, "{a}");
        let sliding = Vec3A::new(0.5, 0.2, -0.1);
        let free = wall.acceleration(&fluid(x, sliding, 0.0, rho), &prm, &k, Slip::FreeSlip);
        assert!(free.x.abs().max(free.y.abs()) < 1e-6, "{free}");
        assert!(free.z > 0.0, "approaching: pushed back, {free}");
        let stuck = wall.acceleration(&fluid(x, sliding, 0.0, rho), &prm, &k, Slip::NoSlip);
        assert!(
            stuck.x < 0.0 && stuck.y < 0.0,
            "no-slip friction opposes sliding: {stuck}"
        );
    }
}
