//! The reconstructed wall's density weight at edges, vertices, wedges, a saddle, a thin plate
//! and overlapping or touching solids (of one mesh, of two walls, one of them moving), against
//! rho0 times the kernel's integral over the true solid (the union of the walls' solids) by
//! brute force (issue 14; docs/method.md (M15)-(M17)).
//!
//! The reference casts rays from the particle in 40,000 quasi-uniform directions, intersects
//! each with every triangle (Moller-Trumbore, written here), and integrates r^2 W(r) along the
//! parts of the ray inside the solid in closed form: it shares nothing with the face formulas.
//! The gradient's reference is a central difference of that quadrature (same rays, so their
//! errors cancel). `cargo test --release --test wall_density -- --nocapture` prints the
//! error by distance from the feature for `"exact"`, `"smooth"` and `"nearest"`.

mod common;

use std::f64::consts::PI;

use glam::{DAffine3, DQuat, DVec3, Vec3A};
use polywall::boundary::polygon_wall::density_weights;
use polywall::sph::kernels::DensityKernel;
use polywall::sph::params::{DfsphParams, Params, PressureTerms, WallDensity};
use polywall::wall::exact_solid::ExactSolid;
use polywall::wall::solid_union::{unite, UnionPatch, UnionWall};
use polywall::wall::{DiscreteBoundary, TriMesh, WallKind, DEFAULT_K};

/// Support h (m); r = h / 4, voxels a = h / 2 (the scene defaults at r = 0.02).
const H: f64 = 0.08;
const RHO0: f64 = 1000.0;
/// Issue 14: within 0.5 % of rho0, the gradient within 2 % of its magnitude.
const DENSITY_TOLERANCE: f64 = 0.005;
const GRADIENT_TOLERANCE: f64 = 0.02;

fn params(mode: WallDensity) -> Params {
    Params {
        radius: (H / 4.0) as f32,
        h: H as f32,
        mass: 1.0,
        rho0: RHO0 as f32,
        mu: 0.01,
        sound_speed: 20.0,
        gravity: Vec3A::ZERO,
        cfl: 0.4,
        fixed_dt: None,
        wall_gap: (H / 4.0) as f32,
        artificial_viscosity: 0.02,
        pressure_terms: PressureTerms::Consistent,
        wall_density: mode,
        density_kernel: DensityKernel::Poly6,
        wall_contact: false,
        dfsph: DfsphParams::default(),
    }
}

/// One solid of the reference: a closed mesh, and whether the solid is its outside (a
/// container).
struct Solid<'a> {
    mesh: &'a TriMesh,
    outside: bool,
}

/// Ray parameter of the hit of `o + t d` with triangle `tri` (Moller & Trumbore 1997).
fn ray_hit(o: DVec3, d: DVec3, tri: [DVec3; 3]) -> Option<f64> {
    let (e1, e2) = (tri[1] - tri[0], tri[2] - tri[0]);
    let q = d.cross(e2);
    let det = e1.dot(q);
    if det.abs() < 1e-15 {
        return None;
    }
    let s = o - tri[0];
    let u = s.dot(q) / det;
    let r = s.cross(e1);
    let v = d.dot(r) / det;
    let t = e2.dot(r) / det;
    (u >= 0.0 && v >= 0.0 && u + v <= 1.0 && t > 0.0).then_some(t)
}

fn triangles(mesh: &TriMesh) -> impl Iterator<Item = [DVec3; 3]> + '_ {
    (0..mesh.triangles.len() as u32).map(|t| mesh.corners(t))
}

/// Whether `p` lies in the solid, by the parity of crossings along a fixed oblique ray.
fn in_solid(p: DVec3, solid: &Solid) -> bool {
    let d = DVec3::new(0.2718, 0.5772, 0.6413).normalize();
    let crossings = triangles(solid.mesh)
        .filter(|&t| ray_hit(p, d, t).is_some())
        .count();
    (crossings % 2 == 1) != solid.outside
}

/// int_0^u s^2 W(s) ds for poly6 at h = 1, u clipped to 1.
fn radial(u: f64) -> f64 {
    let u = u.min(1.0);
    let k = 315.0 / (64.0 * PI);
    let u3 = u * u * u;
    k * u3 * (1.0 / 3.0 - u * u * (3.0 / 5.0 - u * u * (3.0 / 7.0 - u * u / 9.0)))
}

/// The quasi-uniform directions of the reference (a Fibonacci sphere).
fn directions() -> &'static [DVec3] {
    static DIRS: std::sync::OnceLock<Vec<DVec3>> = std::sync::OnceLock::new();
    DIRS.get_or_init(|| {
        let n = 40_000;
        let golden = PI * (3.0 - 5f64.sqrt());
        (0..n)
            .map(|i| {
                let z = 1.0 - (2 * i + 1) as f64 / n as f64;
                let rho = (1.0 - z * z).sqrt();
                let phi = golden * i as f64;
                DVec3::new(rho * phi.cos(), rho * phi.sin(), z)
            })
            .collect()
    })
}

/// rho0 int W over the union of `solids` seen from `p` (outside all of them).
fn reference(p: DVec3, solids: &[Solid]) -> f64 {
    // only triangles that may lie within h
    let near: Vec<Vec<[DVec3; 3]>> = solids
        .iter()
        .map(|s| {
            triangles(s.mesh)
                .filter(|t| {
                    let lo = t[0].min(t[1]).min(t[2]) - H;
                    let hi = t[0].max(t[1]).max(t[2]) + H;
                    p.cmpge(lo).all() && p.cmple(hi).all()
                })
                .collect()
        })
        .collect();
    let dirs = directions();
    let mut sum = 0.0;
    let mut hits: Vec<(f64, usize)> = Vec::new();
    for &d in dirs {
        hits.clear();
        for (k, tris) in near.iter().enumerate() {
            hits.extend(
                tris.iter()
                    .filter_map(|&t| ray_hit(p, d, t))
                    .map(|t| (t / H, k)),
            );
        }
        hits.sort_by(|a, b| a.0.total_cmp(&b.0));
        // membership of each solid's mesh: containers start inside theirs
        let mut inside_mesh: Vec<bool> = solids.iter().map(|s| s.outside).collect();
        let in_union = |m: &[bool]| solids.iter().zip(m).any(|(s, &i)| i != s.outside);
        let mut entered = None;
        for &(t, k) in &hits {
            if t >= 1.0 {
                break;
            }
            let was = in_union(&inside_mesh);
            inside_mesh[k] = !inside_mesh[k];
            match (was, in_union(&inside_mesh)) {
                (false, true) => entered = Some(t),
                (true, false) => sum += radial(t) - radial(entered.take().unwrap_or(0.0)),
                _ => {}
            }
        }
        if let Some(t) = entered {
            sum += radial(1.0) - radial(t);
        }
    }
    RHO0 * sum * 4.0 * PI / dirs.len() as f64
}

/// The reference gradient: central differences of [`reference`].
fn reference_gradient(p: DVec3, solids: &[Solid]) -> DVec3 {
    let e = 0.005 * H;
    DVec3::from_array([DVec3::X, DVec3::Y, DVec3::Z].map(|axis| {
        (reference(p + axis * e, solids) - reference(p - axis * e, solids)) / (2.0 * e)
    }))
}

/// One wall as the simulation builds it, and for a moving wall its pose (body to world) and
/// the patch the pose gives it.
struct Built {
    boundary: DiscreteBoundary,
    exact: ExactSolid,
    pose: Option<DAffine3>,
    patch: UnionPatch,
}

/// One wall of a test: its mesh (body frame), kind, and pose if it moves.
type Posed<'a> = (&'a TriMesh, WallKind, Option<DAffine3>);

/// The walls as the simulation's set-up builds them: united ((M17)), moving ones at their pose.
fn build(walls: &[Posed]) -> Vec<Built> {
    let a = H / 2.0;
    let boundaries: Vec<DiscreteBoundary> = walls
        .iter()
        .map(|&(mesh, kind, _)| {
            DiscreteBoundary::build(mesh, kind, a, DEFAULT_K, H + a, "test").unwrap()
        })
        .collect();
    let united: Vec<Option<UnionWall>> = boundaries
        .iter()
        .zip(walls)
        .map(|(b, w)| {
            Some(UnionWall {
                mesh: b.mesh(),
                moving: w.2.is_some(),
            })
        })
        .collect();
    let solids = unite(&united, H);
    boundaries
        .into_iter()
        .zip(solids)
        .zip(walls)
        .map(|((boundary, solid), w)| {
            let exact = ExactSolid::new(boundary.mesh(), solid, H);
            let mut patch = UnionPatch::default();
            if let Some(pose) = w.2 {
                exact.patch(&pose.inverse(), &mut patch);
            }
            Built {
                boundary,
                exact,
                pose: w.2,
                patch,
            }
        })
        .collect()
}

/// The density weight and its gradient that `walls` give a particle at `p` under `mode`.
fn ours(walls: &[Built], p: DVec3, mode: WallDensity) -> (f64, DVec3) {
    let prm = params(mode);
    walls.iter().fold((0.0, DVec3::ZERO), |(rho, grad), w| {
        let exact = (mode == WallDensity::Exact).then_some(&w.exact);
        let body = w.pose.map_or(p, |pose| pose.inverse().transform_point3(p));
        match density_weights(&w.boundary, exact, &w.patch, body.as_vec3a(), &prm) {
            Some(x) => {
                let g = x.density_grad.as_dvec3();
                let g = w.pose.map_or(g, |pose| pose.transform_vector3(g));
                (rho + x.density as f64, grad + g)
            }
            None => (rho, grad),
        }
    })
}

/// Lattice sites (spacing `s`, an off-grid offset) within h of `feature` (distance function),
/// in the fluid (outside every solid) and at least r / 2 from every face (the guard keeps
/// particles r from the planes).
fn sites(solids: &[Solid], centre: DVec3, feature: impl Fn(DVec3) -> f64, s: f64) -> Vec<DVec3> {
    let offset = DVec3::new(0.137, 0.291, 0.373) * s;
    let n = (H / s).ceil() as i32;
    let mut out = Vec::new();
    for i in -n..=n {
        for j in -n..=n {
            for k in -n..=n {
                let p = centre + offset + DVec3::new(i as f64, j as f64, k as f64) * s;
                let clear = solids.iter().all(|solid| {
                    !in_solid(p, solid)
                        && triangles(solid.mesh).all(|t| {
                            polywall::wall::geometry::point_triangle_distance_squared(p, &t)
                                >= (H / 8.0).powi(2)
                        })
                });
                if feature(p) < H && clear {
                    out.push(p);
                }
            }
        }
    }
    out
}

/// Largest density error (units of rho0) and gradient error (units of the reference's
/// magnitude) of `mode` over `points`, and the density error by distance bin (quarters of h).
struct Errors {
    density: f64,
    gradient: f64,
    by_distance: [f64; 4],
}

/// The reference density and gradient at each of `points`.
fn references(solids: &[Solid], points: &[DVec3]) -> Vec<(f64, DVec3)> {
    points
        .iter()
        .map(|&p| (reference(p, solids), reference_gradient(p, solids)))
        .collect()
}

fn errors(
    walls: &[Built],
    points: &[DVec3],
    want: &[(f64, DVec3)],
    feature: &dyn Fn(DVec3) -> f64,
    mode: WallDensity,
) -> Errors {
    let mut e = Errors {
        density: 0.0,
        gradient: 0.0,
        by_distance: [0.0; 4],
    };
    for (&p, &(want_rho, want_grad)) in points.iter().zip(want) {
        let (rho, grad) = ours(walls, p, mode);
        let de = (rho - want_rho).abs() / RHO0;
        e.density = e.density.max(de);
        let bin = ((feature(p) / H * 4.0) as usize).min(3);
        e.by_distance[bin] = e.by_distance[bin].max(de);
        // relative to the magnitude, floored at a tenth of a flat wall's at alpha = 1/2
        let scale = want_grad.length().max(0.1 * 1.65 * RHO0 / H);
        e.gradient = e.gradient.max((grad - want_grad).length() / scale);
    }
    e
}

/// Lattice spacing of the sites: r, half the fluid's.
const SPACING: f64 = H / 4.0;

/// Checks "exact" at the sites near one feature and prints all three modes by distance.
fn check(
    name: &str,
    meshes: &[(&TriMesh, WallKind)],
    centre: DVec3,
    feature: impl Fn(DVec3) -> f64,
) {
    check_at(name, meshes, centre, feature, SPACING)
}

fn check_at(
    name: &str,
    meshes: &[(&TriMesh, WallKind)],
    centre: DVec3,
    feature: impl Fn(DVec3) -> f64,
    spacing: f64,
) {
    let walls: Vec<Posed> = meshes.iter().map(|&(m, k)| (m, k, None)).collect();
    check_posed(name, &walls, centre, feature, spacing)
}

/// `mesh` moved by `pose`.
fn moved(mesh: &TriMesh, pose: DAffine3) -> TriMesh {
    TriMesh {
        vertices: mesh
            .vertices
            .iter()
            .map(|&v| pose.transform_point3(v))
            .collect(),
        triangles: mesh.triangles.clone(),
    }
}

/// [`check_at`] for walls that may move: the reference sees each mesh at its pose.
fn check_posed(
    name: &str,
    meshes: &[Posed],
    centre: DVec3,
    feature: impl Fn(DVec3) -> f64,
    spacing: f64,
) {
    let world: Vec<TriMesh> = meshes
        .iter()
        .map(|&(mesh, _, pose)| moved(mesh, pose.unwrap_or(DAffine3::IDENTITY)))
        .collect();
    let solids: Vec<Solid> = world
        .iter()
        .zip(meshes)
        .map(|(mesh, &(_, kind, _))| Solid {
            mesh,
            outside: kind == WallKind::Container,
        })
        .collect();
    check_sites(name, &solids, &build(meshes), centre, feature, spacing)
}

/// One wall of the closed components `parts` joined in one mesh; the reference sees them as
/// separate solids (its crossing parity would take their overlap for outside).
fn check_components(name: &str, parts: &[&TriMesh], centre: DVec3, feature: impl Fn(DVec3) -> f64) {
    let mut joined = TriMesh::default();
    for part in parts {
        let base = joined.vertices.len() as u32;
        joined.vertices.extend(&part.vertices);
        joined
            .triangles
            .extend(part.triangles.iter().map(|t| t.map(|v| v + base)));
    }
    let solids: Vec<Solid> = parts
        .iter()
        .map(|&mesh| Solid {
            mesh,
            outside: false,
        })
        .collect();
    let walls = build(&[(&joined, WallKind::Solid, None)]);
    check_sites(name, &solids, &walls, centre, feature, SPACING)
}

/// Checks "exact" of `walls` against the reference of `solids` at the sites near one feature
/// and prints all three modes by distance.
fn check_sites(
    name: &str,
    solids: &[Solid],
    walls: &[Built],
    centre: DVec3,
    feature: impl Fn(DVec3) -> f64,
    spacing: f64,
) {
    let points = sites(solids, centre, &feature, spacing);
    assert!(points.len() >= 10, "{name}: only {} sites", points.len());
    let show = |e: &Errors| e.by_distance.map(|x| format!("{x:.1e}")).join(" ");
    let want = references(solids, &points);
    let [exact, smooth, nearest] = [
        WallDensity::Exact,
        WallDensity::Smooth,
        WallDensity::Nearest,
    ]
    .map(|mode| errors(walls, &points, &want, &feature, mode));
    println!(
        "{name}: {} sites; max density error / rho0 by distance (0-1/4, -1/2, -3/4, -1 h): exact {} (gradient {:.4}), smooth {} (gradient {:.3}), nearest {} (gradient {:.3})",
        points.len(),
        show(&exact),
        exact.gradient,
        show(&smooth),
        smooth.gradient,
        show(&nearest),
        nearest.gradient
    );
    assert!(
        exact.density <= DENSITY_TOLERANCE,
        "{name}: density off by {:.4} rho0",
        exact.density
    );
    assert!(
        exact.gradient <= GRADIENT_TOLERANCE,
        "{name}: gradient off by {:.4} of its magnitude",
        exact.gradient
    );
}

fn distance_to_point(q: DVec3) -> impl Fn(DVec3) -> f64 {
    move |p| (p - q).length()
}

/// Distance to the line through `q` along `dir`.
fn distance_to_line(q: DVec3, dir: DVec3) -> impl Fn(DVec3) -> f64 {
    let dir = dir.normalize();
    move |p| {
        let v = p - q;
        (v - dir * v.dot(dir)).length()
    }
}

#[test]
fn concave_edge_and_room_corner() {
    let room = TriMesh::from_box(DVec3::ZERO, DVec3::ONE * 0.6);
    let mesh = [(&room, WallKind::Container)];
    check(
        "concave room corner",
        &mesh,
        DVec3::ZERO,
        distance_to_point(DVec3::ZERO),
    );
    let mid = DVec3::new(0.0, 0.3, 0.0);
    check(
        "concave 90 deg edge",
        &mesh,
        mid,
        distance_to_line(mid, DVec3::Y),
    );
}

#[test]
fn convex_edge_and_cube_corner() {
    let cube = TriMesh::from_box(-DVec3::ONE * 0.6, DVec3::ZERO);
    let mesh = [(&cube, WallKind::Solid)];
    check(
        "convex cube corner",
        &mesh,
        DVec3::ZERO,
        distance_to_point(DVec3::ZERO),
    );
    let mid = DVec3::new(0.0, -0.3, 0.0);
    check(
        "convex 90 deg edge",
        &mesh,
        mid,
        distance_to_line(mid, DVec3::Y),
    );
}

/// A prism along y whose cross-section (x, z) has the angle `deg` at the apex edge, the
/// y axis; the other edges 0.5 m away.
fn wedge(deg: f64) -> TriMesh {
    let (half, l) = ((deg / 2.0).to_radians(), 0.5);
    let section = [
        (0.0, 0.0),
        (l * half.cos(), l * half.sin()),
        (l * half.cos(), -l * half.sin()),
    ];
    prism(&section, 0.5)
}

/// The closed prism of the convex polygon `section` in (x, z), y from -half_length to
/// half_length, oriented outward.
fn prism(section: &[(f64, f64)], half_length: f64) -> TriMesh {
    let mut mesh = common::prism(section, -half_length, half_length);
    orient_from(&mut mesh, centroid(section));
    mesh
}

fn centroid(section: &[(f64, f64)]) -> DVec3 {
    let (x, z) = section
        .iter()
        .fold((0.0, 0.0), |(a, b), &(x, z)| (a + x, b + z));
    DVec3::new(x, 0.0, z) / section.len() as f64
}

/// Turns every triangle of a convex (or star-shaped about `interior`) mesh to face away from
/// `interior`.
fn orient_from(mesh: &mut TriMesh, interior: DVec3) {
    for t in 0..mesh.triangles.len() {
        let [a, b, c] = mesh.corners(t as u32);
        if (b - a).cross(c - a).dot(a - interior) < 0.0 {
            mesh.triangles[t].swap(1, 2);
        }
    }
}

#[test]
fn wedges_of_30_60_120_and_150_degrees() {
    for deg in [30.0, 60.0, 120.0, 150.0] {
        let prism = wedge(deg);
        let mid = DVec3::ZERO;
        let apex = distance_to_line(mid, DVec3::Y);
        check(
            &format!("convex {deg} deg wedge"),
            &[(&prism, WallKind::Solid)],
            mid,
            &apex,
        );
        // a narrow valley holds few sites r apart: r / 2 there
        check_at(
            &format!("concave {deg} deg wedge"),
            &[(&prism, WallKind::Container)],
            mid,
            &apex,
            if deg < 90.0 { SPACING / 2.0 } else { SPACING },
        );
    }
}

#[test]
fn the_closed_mountains_apex() {
    // the seed's mountain (examples/mountain/mountain.obj) closed by its base: a pyramid
    let apex = DVec3::new(0.0, 0.0, 0.08);
    let mut mesh = TriMesh {
        vertices: vec![
            DVec3::new(-0.22, -0.14, 0.0),
            DVec3::new(0.22, -0.14, 0.0),
            DVec3::new(0.22, 0.14, 0.0),
            DVec3::new(-0.22, 0.14, 0.0),
            apex,
        ],
        triangles: vec![
            [0, 1, 4],
            [1, 2, 4],
            [2, 3, 4],
            [3, 0, 4],
            [0, 2, 1],
            [0, 3, 2],
        ],
    };
    orient_from(&mut mesh, DVec3::new(0.0, 0.0, 0.02));
    check(
        "mountain apex",
        &[(&mesh, WallKind::Solid)],
        apex,
        distance_to_point(apex),
    );
}

/// The solid under the height field z = c (x^2 - y^2) on a 9 x 9 grid of step 0.04 m, closed
/// by vertical sides and a bottom at z = -0.3: the vertex at the origin is a saddle.
fn saddle() -> TriMesh {
    let (n, step, c) = (9, 0.04, 10.0);
    let half = (n - 1) as f64 * step / 2.0;
    let height = |x: f64, y: f64| c * (x * x - y * y);
    let mut vertices = Vec::new();
    for j in 0..n {
        for i in 0..n {
            let (x, y) = (i as f64 * step - half, j as f64 * step - half);
            vertices.push(DVec3::new(x, y, height(x, y)));
        }
    }
    let bottom = vertices.len() as u32;
    for j in 0..n {
        for i in 0..n {
            let v = vertices[j * n + i];
            vertices.push(DVec3::new(v.x, v.y, -0.3));
        }
    }
    let id = |i: usize, j: usize| (j * n + i) as u32;
    let mut triangles = Vec::new();
    for j in 0..n - 1 {
        for i in 0..n - 1 {
            let (a, b, c, d) = (id(i, j), id(i + 1, j), id(i + 1, j + 1), id(i, j + 1));
            for layer in [0, bottom] {
                triangles.push([a + layer, b + layer, c + layer]);
                triangles.push([a + layer, c + layer, d + layer]);
            }
        }
    }
    // the sides: each border edge of the grid down to the bottom
    for k in 0..n - 1 {
        for (a, b) in [
            (id(k, 0), id(k + 1, 0)),
            (id(n - 1, k), id(n - 1, k + 1)),
            (id(k, n - 1), id(k + 1, n - 1)),
            (id(0, k), id(0, k + 1)),
        ] {
            triangles.push([a, b, b + bottom]);
            triangles.push([a, b + bottom, a + bottom]);
        }
    }
    let mut mesh = TriMesh {
        vertices,
        triangles,
    };
    // outward: the top and bottom by their z, the sides away from the axis
    for t in 0..mesh.triangles.len() {
        let [a, b, c] = mesh.corners(t as u32);
        let normal = (b - a).cross(c - a);
        let centre = (a + b + c) / 3.0;
        let out = if normal.z.abs() > 1e-9 * normal.length() {
            DVec3::Z * if centre.z < -0.29 { -1.0 } else { 1.0 }
        } else {
            DVec3::new(centre.x, centre.y, 0.0)
        };
        if normal.dot(out) < 0.0 {
            mesh.triangles[t].swap(1, 2);
        }
    }
    mesh
}

#[test]
fn a_saddle_vertex() {
    let mesh = saddle();
    check(
        "saddle vertex",
        &[(&mesh, WallKind::Solid)],
        DVec3::ZERO,
        distance_to_point(DVec3::ZERO),
    );
}

#[test]
fn a_closed_plate_one_voxel_thick() {
    let a = H / 2.0;
    let plate = TriMesh::from_box(DVec3::new(-0.3, -0.3, 0.0), DVec3::new(0.3, 0.3, a));
    let mesh = [(&plate, WallKind::Solid)];
    let mid = DVec3::new(0.0, 0.0, 0.5 * a);
    check("plate one voxel thick", &mesh, mid, |p: DVec3| {
        (p.z - 0.5 * a).abs() - 0.5 * a
    });
    // and its edge, where both faces and the rim meet
    let rim = DVec3::new(0.3, 0.0, 0.5 * a);
    check("plate rim", &mesh, rim, distance_to_line(rim, DVec3::Y));
}

/// Two walls 1 mm apart: a piston's face parallel to a tank's wall (issue 14: a 20.9 % error
/// where each wall's plane counted the other's solid).
#[test]
fn a_piston_face_one_millimetre_from_a_tank_wall() {
    let tank = TriMesh::from_box(DVec3::ZERO, DVec3::new(0.6, 0.4, 0.4));
    // the piston spans the tank 1 mm off its y = 0 wall and floor; its face at x = 0.3
    let piston = TriMesh::from_box(DVec3::new(0.1, 0.001, 0.001), DVec3::new(0.3, 0.399, 0.399));
    let meshes = [(&tank, WallKind::Container), (&piston, WallKind::Solid)];
    let corner = DVec3::new(0.3, 0.0, 0.2);
    check(
        "piston face 1 mm from a tank wall",
        &meshes,
        corner,
        distance_to_line(corner, DVec3::Z),
    );
}

/// Two boxes that overlap in one mesh: the union is the solid, and each box's faces inside the
/// other are not walls (the face sum without (M17) counted the overlap twice: 0.117 rho0 off).
#[test]
fn two_overlapping_boxes() {
    let low = TriMesh::from_box(DVec3::new(-0.3, -0.3, -0.3), DVec3::new(0.05, 0.3, 0.0));
    let high = TriMesh::from_box(DVec3::new(-0.05, -0.3, -0.3), DVec3::new(0.3, 0.3, 0.002));
    let step = DVec3::new(-0.05, 0.0, 0.002);
    check_components(
        "two overlapping boxes (2 mm step)",
        &[&low, &high],
        step,
        distance_to_line(step, DVec3::Y),
    );
}

/// A box wall standing through a tank's floor: the part below the floor lies in the tank's
/// solid, which the box's faces alone counted again (M17).
#[test]
fn a_box_wall_through_a_tank_floor() {
    let tank = TriMesh::from_box(DVec3::ZERO, DVec3::new(0.6, 0.4, 0.4));
    let post = TriMesh::from_box(DVec3::new(0.2, 0.1, -0.1), DVec3::new(0.32, 0.3, 0.15));
    let meshes = [(&tank, WallKind::Container), (&post, WallKind::Solid)];
    let edge = DVec3::new(0.2, 0.2, 0.0);
    check(
        "box wall through a tank floor, edge",
        &meshes,
        edge,
        distance_to_line(edge, DVec3::Y),
    );
    let corner = DVec3::new(0.2, 0.1, 0.0);
    check(
        "box wall through a tank floor, corner",
        &meshes,
        corner,
        distance_to_point(corner),
    );
}

/// The wave tank's piston (examples/wave_tank): a moving box through both side walls and the
/// floor of a tank, its top flush with the tank's ceiling, clipped at its pose in its body
/// frame (M17); at the pose of the keyframes (moved along x) and turned 5 deg about y.
#[test]
fn a_moving_piston_through_a_tank_wall_and_floor() {
    let tank = TriMesh::from_box(DVec3::ZERO, DVec3::new(0.6, 0.4, 0.4));
    let piston = TriMesh::from_box(DVec3::new(0.2, -0.05, -0.05), DVec3::new(0.28, 0.45, 0.4));
    let shift = DAffine3::from_translation(DVec3::new(0.03, 0.0, 0.0));
    let centre = DVec3::new(0.24, 0.2, 0.175);
    let turn = DAffine3::from_translation(centre)
        * DAffine3::from_quat(DQuat::from_rotation_y(5f64.to_radians()))
        * DAffine3::from_translation(-centre);
    for (name, pose) in [("moved", shift), ("turned", turn)] {
        let walls = [
            (&tank, WallKind::Container, None),
            (&piston, WallKind::Solid, Some(pose)),
        ];
        // where its face meets the side wall and the floor, and the ceiling
        let corner = pose.transform_point3(DVec3::new(0.28, 0.0, 0.0));
        // the fluid's octant there holds few sites r apart: r / 2
        check_posed(
            &format!("piston {name}, at the side wall and floor"),
            &walls,
            corner,
            distance_to_point(corner),
            SPACING / 2.0,
        );
        let top = pose.transform_point3(DVec3::new(0.28, 0.2, 0.4));
        check_posed(
            &format!("piston {name}, at the ceiling"),
            &walls,
            top,
            distance_to_line(top, DVec3::Y),
            SPACING,
        );
    }
}

/// Coincident faces keep exactly one of each pair (M17): in one mesh, two boxes touching face
/// to face (both faces go) and two overlapping with flush tops (one top stays); across walls, a
/// box standing on a tank's floor and one flush with its wall (inside the tank's solid), both
/// static and moving (at rest).
#[test]
fn touching_and_flush_solids() {
    let block =
        |x0: f64, x1: f64| TriMesh::from_box(DVec3::new(x0, -0.3, -0.3), DVec3::new(x1, 0.3, 0.0));
    for (name, a, b) in [
        ("touching", block(-0.3, 0.0), block(0.0, 0.3)),
        ("flush", block(-0.3, 0.05), block(-0.05, 0.3)),
    ] {
        let seam = DVec3::ZERO;
        check_components(
            &format!("two boxes in one mesh, {name}"),
            &[&a, &b],
            seam,
            distance_to_line(seam, DVec3::Y),
        );
    }
    let tank = TriMesh::from_box(DVec3::ZERO, DVec3::new(0.6, 0.4, 0.4));
    let standing = TriMesh::from_box(DVec3::new(0.2, 0.1, 0.0), DVec3::new(0.3, 0.3, 0.1));
    let flush = TriMesh::from_box(DVec3::new(0.4, -0.1, 0.1), DVec3::new(0.5, 0.0, 0.3));
    for pose in [None, Some(DAffine3::IDENTITY)] {
        let moving = if pose.is_some() { "moving" } else { "static" };
        for (name, solid, feature) in [
            (
                "a box standing on the floor",
                &standing,
                DVec3::new(0.2, 0.2, 0.0),
            ),
            (
                "a box flush with the wall",
                &flush,
                DVec3::new(0.45, 0.0, 0.2),
            ),
        ] {
            check_posed(
                &format!("{name}, {moving}"),
                &[
                    (&tank, WallKind::Container, None),
                    (solid, WallKind::Solid, pose),
                ],
                feature,
                distance_to_point(feature),
                SPACING,
            );
        }
    }
}

/// (M18), DFSPH's wall contact weight, against its definition: 0.4 rho0 times the integrals
/// of w(t) = (1 - t / r) / (pi r t) over the room's faces within r (a polar midpoint
/// quadrature around the particle's foot point on each face, here; (1 - d / r)^2 on a lone
/// face) combined in quadrature, as planes at right angles or facing each other combine,
/// nothing where no face is within r; the density weight is the same with or without it, and
/// the gradient is the central difference of density plus contact. At a room's floor, along
/// its concave edge and in its corner.
#[test]
fn the_contact_weight_is_its_definition_near_faces_edges_and_corners() {
    let room = TriMesh::from_box(DVec3::ZERO, DVec3::ONE * 0.6);
    let walls = build(&[(&room, WallKind::Container, None)]);
    let r = H / 4.0;
    let with = Params {
        wall_contact: true,
        ..params(WallDensity::Exact)
    };
    let weight = |p: DVec3, prm: &Params| {
        let w = &walls[0];
        density_weights(&w.boundary, Some(&w.exact), &w.patch, p.as_vec3a(), prm).map_or(
            (0.0, 0.0, DVec3::ZERO),
            |x| {
                (
                    x.density as f64,
                    x.contact as f64,
                    x.density_grad.as_dvec3(),
                )
            },
        )
    };
    let dist = |p: DVec3| {
        triangles(&room)
            .map(|t| polywall::wall::geometry::point_triangle_distance_squared(p, &t))
            .fold(f64::MAX, f64::min)
            .sqrt()
    };
    // the room's six faces, each a square [0, 0.6]^2 in the plane x_k = c
    let side = 0.6;
    let integral = |p: DVec3| {
        // polar about the foot point: rho d rho / t stays bounded where t is small
        let n = 800;
        let mut squares = 0.0;
        for k in 0..3 {
            let (a, b) = ((k + 1) % 3, (k + 2) % 3);
            for c in [0.0, side] {
                let s = p[k] - c;
                if s.abs() >= r {
                    continue;
                }
                let disc = (r * r - s * s).sqrt();
                let mut sum = 0.0;
                let (d_rho, d_theta) = (disc / n as f64, std::f64::consts::TAU / n as f64);
                for i in 0..n {
                    let theta = (i as f64 + 0.5) * d_theta;
                    for j in 0..n {
                        let rho = (j as f64 + 0.5) * d_rho;
                        let u = p[a] + rho * theta.cos();
                        let v = p[b] + rho * theta.sin();
                        if !(0.0..side).contains(&u) || !(0.0..side).contains(&v) {
                            continue;
                        }
                        let t = (s * s + rho * rho).sqrt() / r;
                        sum += (1.0 - t) / (std::f64::consts::PI * t) * rho * d_rho * d_theta
                            / (r * r);
                    }
                }
                squares += sum * sum;
            }
        }
        squares.sqrt()
    };
    let mut checked = 0;
    for base in [
        DVec3::new(0.3, 0.3, 0.0),
        DVec3::new(0.0, 0.3, 0.0),
        DVec3::ZERO,
    ] {
        for k in 1..=12 {
            let p = base + DVec3::new(0.3, 0.5, 0.8).normalize() * (k as f64 * 0.12 * r);
            let (density, contact, grad) = weight(p, &with);
            let (without, none, _) = weight(p, &params(WallDensity::Exact));
            assert_eq!((density, none), (without, 0.0));
            let d = dist(p);
            let expected = 0.4 * RHO0 * integral(p);
            assert!(
                (contact - expected).abs() < 1e-3 * RHO0 * 0.4,
                "at {p} (distance {:.3} r): contact {contact} against {expected}",
                d / r
            );
            let total = |q: DVec3| {
                let (density, contact, _) = weight(q, &with);
                density + contact
            };
            let e = 1e-3 * r;
            let fd = DVec3::from_array(
                [DVec3::X, DVec3::Y, DVec3::Z]
                    .map(|u| (total(p + u * e) - total(p - u * e)) / (2.0 * e)),
            );
            let scale = fd.length().max(RHO0 / H);
            assert!(
                (grad - fd).length() < 0.02 * scale,
                "at {p} (distance {:.3} r): gradient {grad} against {fd}",
                d / r
            );
            checked += usize::from(d < r);
        }
    }
    assert!(checked >= 15, "only {checked} points within r");
}
