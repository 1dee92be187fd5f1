//! Wall geometry checked against facts independent of the code under test: constructed
//! dihedral angles, Monte Carlo solid angles from the winding number, polygon clipping,
//! brute-force nearest-voxel scans and brute-force segment-triangle tests.

use std::f64::consts::{PI, TAU};
use std::path::{Path, PathBuf};

use glam::{DVec3, IVec3, Vec3A};
use polywall::sph::kernels::DensityKernel;
use polywall::wall::geometry::triangle_box_overlap;
use polywall::wall::planes::{edge_dihedral, edge_plane, vertex_plane, vertex_solid_angle, Plane};
use polywall::wall::topology::Topology;
use polywall::wall::voxelizer::{overlapped_cells, Grid, CELL_WIDENING};
use polywall::wall::{DiscreteBoundary, TriMesh, WallKind};
use rand::rngs::StdRng;
use rand::{Rng, SeedableRng};

// ---------------------------------------------------------------------------------------------
// Helpers

fn random_unit(rng: &mut StdRng) -> DVec3 {
    loop {
        let v = DVec3::new(
            rng.random_range(-1.0..1.0),
            rng.random_range(-1.0..1.0),
            rng.random_range(-1.0..1.0),
        );
        let l2 = v.length_squared();
        if l2 > 1e-4 && l2 <= 1.0 {
            return v / l2.sqrt();
        }
    }
}

fn random_perpendicular(rng: &mut StdRng, axis: DVec3) -> DVec3 {
    loop {
        let v = random_unit(rng);
        let p = v - v.dot(axis) * axis;
        if p.length_squared() > 1e-2 {
            return p.normalize();
        }
    }
}

fn random_in(rng: &mut StdRng, lo: DVec3, hi: DVec3) -> DVec3 {
    DVec3::new(
        rng.random_range(lo.x..=hi.x),
        rng.random_range(lo.y..=hi.y),
        rng.random_range(lo.z..=hi.z),
    )
}

fn edge_between(topology: &Topology, a: u32, b: u32) -> u32 {
    topology
        .edges()
        .iter()
        .position(|e| e.vertices == [a, b] || e.vertices == [b, a])
        .expect("edge exists") as u32
}

/// The seed's mountain: 4 triangles sharing the apex, base 0.44 m x 0.28 m, apex 0.08 m above
/// the base centre, normals up and out. Apex is vertex 4.
fn mountain() -> TriMesh {
    TriMesh {
        vertices: vec![
            DVec3::new(-0.22, -0.14, 0.0),
            DVec3::new(0.22, -0.14, 0.0),
            DVec3::new(0.22, 0.14, 0.0),
            DVec3::new(-0.22, 0.14, 0.0),
            DVec3::new(0.0, 0.0, 0.08),
        ],
        triangles: vec![[0, 1, 4], [1, 2, 4], [2, 3, 4], [3, 0, 4]],
    }
}

/// A subdivided icosahedron projected on a sphere, normals out.
fn icosphere(centre: DVec3, radius: f64, subdivisions: u32) -> TriMesh {
    let t = (1.0 + 5f64.sqrt()) / 2.0;
    let mut vertices: Vec<DVec3> = [
        (-1.0, t, 0.0),
        (1.0, t, 0.0),
        (-1.0, -t, 0.0),
        (1.0, -t, 0.0),
        (0.0, -1.0, t),
        (0.0, 1.0, t),
        (0.0, -1.0, -t),
        (0.0, 1.0, -t),
        (t, 0.0, -1.0),
        (t, 0.0, 1.0),
        (-t, 0.0, -1.0),
        (-t, 0.0, 1.0),
    ]
    .iter()
    .map(|&(x, y, z)| DVec3::new(x, y, z).normalize())
    .collect();
    let mut triangles: Vec<[u32; 3]> = vec![
        [0, 11, 5],
        [0, 5, 1],
        [0, 1, 7],
        [0, 7, 10],
        [0, 10, 11],
        [1, 5, 9],
        [5, 11, 4],
        [11, 10, 2],
        [10, 7, 6],
        [7, 1, 8],
        [3, 9, 4],
        [3, 4, 2],
        [3, 2, 6],
        [3, 6, 8],
        [3, 8, 9],
        [4, 9, 5],
        [2, 4, 11],
        [6, 2, 10],
        [8, 6, 7],
        [9, 8, 1],
    ];
    for _ in 0..subdivisions {
        let mut midpoint = std::collections::HashMap::new();
        let mut split = |a: u32, b: u32, vertices: &mut Vec<DVec3>| {
            *midpoint.entry((a.min(b), a.max(b))).or_insert_with(|| {
                vertices.push(((vertices[a as usize] + vertices[b as usize]) / 2.0).normalize());
                vertices.len() as u32 - 1
            })
        };
        triangles = triangles
            .iter()
            .flat_map(|&[a, b, c]| {
                let ab = split(a, b, &mut vertices);
                let bc = split(b, c, &mut vertices);
                let ca = split(c, a, &mut vertices);
                [[a, ab, ca], [b, bc, ab], [c, ca, bc], [ab, bc, ca]]
            })
            .collect();
    }
    let mesh = TriMesh {
        vertices: vertices.iter().map(|&v| centre + radius * v).collect(),
        triangles,
    };
    assert!((mesh.winding_number(centre) - 1.0).abs() < 1e-9, "outward");
    mesh
}

fn rotated_box(min: DVec3, max: DVec3, rotate_deg: DVec3, translate: DVec3) -> TriMesh {
    let mut mesh = TriMesh::from_box(min, max);
    mesh.transform(1.0, rotate_deg, translate);
    mesh
}

// ---------------------------------------------------------------------------------------------
// 1. Edge planes

/// Two triangles sharing edge P0-P1 whose wall-side dihedral angle is `phi` by construction:
/// face A has normal n_a and runs from the edge along t_a = n_a x e; face B runs along
/// t_b = cos(phi) t_a - sin(phi) n_a, i.e. t_a turned by phi into the wall.
struct EdgePair {
    mesh: TriMesh,
    e: DVec3,
    n_a: DVec3,
    t_a: DVec3,
    t_b: DVec3,
}

fn edge_pair(rng: &mut StdRng, phi: f64) -> EdgePair {
    let e = random_unit(rng);
    let n_a = random_perpendicular(rng, e);
    let t_a = n_a.cross(e);
    let t_b = phi.cos() * t_a - phi.sin() * n_a;
    let p0 = random_in(rng, DVec3::splat(-10.0), DVec3::splat(10.0));
    let p1 = p0 + rng.random_range(0.1..2.0) * e;
    let o_a = p0 + rng.random_range(-1.0..3.0) * e + rng.random_range(0.2..2.0) * t_a;
    let o_b = p0 + rng.random_range(-1.0..3.0) * e + rng.random_range(0.2..2.0) * t_b;
    EdgePair {
        // A = (p0, p1, o_a) has normal e x t_a = n_a; B traverses the edge backwards.
        mesh: TriMesh {
            vertices: vec![p0, p1, o_a, o_b],
            triangles: vec![[0, 1, 2], [1, 0, 3]],
        },
        e,
        n_a,
        t_a,
        t_b,
    }
}

/// In-face distance from the edge at which `plane` meets the face running along `t` from the
/// edge point `p0`: points p0 + s t (plus any multiple of the edge direction).
fn in_face_distance(plane: &Plane, p0: DVec3, t: DVec3) -> f64 {
    (plane.offset - p0.dot(plane.normal)) / t.dot(plane.normal)
}

#[test]
fn edge_plane_meets_both_faces_at_ka_for_all_dihedral_angles() {
    let mut rng = StdRng::seed_from_u64(11);
    let mut checked_distance = 0;
    for i in 0..3000 {
        let phi = match i % 6 {
            0 => rng.random_range(1e-7..1e-3),
            1 => TAU - rng.random_range(1e-7..1e-3),
            2 => PI + rng.random_range(-1e-3..1e-3),
            _ => rng.random_range(1e-3..TAU - 1e-3),
        };
        let pair = edge_pair(&mut rng, phi);
        let topology = Topology::build(&pair.mesh, "edge pair").unwrap();
        let e = edge_between(&topology, 0, 1);
        let measured = edge_dihedral(&pair.mesh, &topology, e).unwrap();
        assert!(
            (measured - phi).abs() < 1e-9,
            "phi {phi} measured {measured}"
        );

        let ka = rng.random_range(1e-3..1.0);
        let plane = edge_plane(&pair.mesh, &topology, e, ka);
        let p0 = pair.mesh.vertices[0];
        // Parallel to the edge, normal along the bisector of the fluid side.
        assert!(plane.normal.dot(pair.e).abs() < 1e-12);
        let wall_bisector = (0.5 * phi).cos() * pair.t_a - (0.5 * phi).sin() * pair.n_a;
        assert!((plane.normal + wall_bisector).length() < 1e-9, "phi {phi}");
        // Cuts convex edges (the edge is on the fluid side) and fills concave ones.
        let edge_side = plane.signed_distance(p0);
        if phi < PI - 1e-3 {
            assert!(edge_side > 0.0);
        } else if phi > PI + 1e-3 {
            assert!(edge_side < 0.0);
        }
        // Meets each face's half-plane at in-face distance ka (on the face side, s > 0).
        // At phi ~ pi the plane is nearly parallel to the faces and the distance ill-posed.
        if (phi - PI).abs() > 1e-3 {
            for t in [pair.t_a, pair.t_b] {
                let s = in_face_distance(&plane, p0, t);
                assert!(
                    s > 0.0 && (s - ka).abs() < 1e-7 * ka.max(1.0),
                    "phi {phi}: s {s} ka {ka}"
                );
            }
            checked_distance += 1;
        }
    }
    assert!(checked_distance > 2000);
}

#[test]
fn edge_plane_matches_spec_check_values() {
    // 90 deg convex edge along z, wall in x < 0, y < 0: face A in x = 0 (n_A = +x) running
    // along -y, face B in y = 0 (n_B = +y) running along -x.
    let mesh = TriMesh {
        vertices: vec![
            DVec3::ZERO,
            DVec3::Z,
            DVec3::new(0.0, -1.0, 0.0),
            DVec3::new(-1.0, 0.0, 0.5),
        ],
        triangles: vec![[0, 1, 2], [1, 0, 3]],
    };
    assert!((mesh.triangle_normal(0) - DVec3::X).length() < 1e-15);
    assert!((mesh.triangle_normal(1) - DVec3::Y).length() < 1e-15);
    let topology = Topology::build(&mesh, "spec edge").unwrap();
    let e = edge_between(&topology, 0, 1);
    assert!((edge_dihedral(&mesh, &topology, e).unwrap() - PI / 2.0).abs() < 1e-12);
    let plane = edge_plane(&mesh, &topology, e, 1.0);
    assert!((plane.normal - DVec3::new(1.0, 1.0, 0.0) / 2f64.sqrt()).length() < 1e-12);
    assert!((plane.offset + 1.0 / 2f64.sqrt()).abs() < 1e-12);
    let s = in_face_distance(&plane, DVec3::ZERO, DVec3::new(0.0, -1.0, 0.0));
    assert!((s - 1.0).abs() < 1e-12);
}

#[test]
fn flat_edge_plane_is_the_face_plane() {
    let mut rng = StdRng::seed_from_u64(12);
    for _ in 0..200 {
        let pair = edge_pair(&mut rng, PI);
        let topology = Topology::build(&pair.mesh, "flat pair").unwrap();
        let e = edge_between(&topology, 0, 1);
        let plane = edge_plane(&pair.mesh, &topology, e, rng.random_range(0.01..1.0));
        let face_normal = pair.mesh.triangle_normal(0);
        assert!((plane.normal - face_normal).length() < 1e-9);
        assert!((plane.offset - pair.mesh.vertices[0].dot(face_normal)).abs() < 1e-9);
    }
}

#[test]
fn border_edge_plane_is_a_knife_ka_inside_the_face() {
    let mesh = TriMesh {
        vertices: vec![DVec3::ZERO, DVec3::X, DVec3::new(0.3, 1.0, 0.0)],
        triangles: vec![[0, 1, 2]],
    };
    let topology = Topology::build(&mesh, "sheet").unwrap();
    let plane = edge_plane(&mesh, &topology, edge_between(&topology, 0, 1), 0.25);
    // The face lies in y > 0 from this edge: the knife points to -y and sits at y = 0.25.
    assert!((plane.normal + DVec3::Y).length() < 1e-15);
    assert!(plane.signed_distance(DVec3::new(0.5, 0.25, 0.0)).abs() < 1e-15);
}

// ---------------------------------------------------------------------------------------------
// 2. Vertex planes

/// H of a vertex plane: how far the plane lies from the vertex towards the wall.
fn vertex_offset(plane: &Plane, p: DVec3) -> f64 {
    plane.signed_distance(p)
}

#[test]
fn box_corners_match_spec_check_values() {
    let centre = DVec3::splat(0.5);
    for (kind, omega, h, sign) in [
        ("cube corner", PI / 2.0, 0.75, 1.0),
        ("room corner", 3.5 * PI, -0.75, -1.0),
    ] {
        let mut mesh = TriMesh::from_box(DVec3::ZERO, DVec3::ONE);
        if sign < 0.0 {
            mesh.invert();
        }
        let topology = Topology::build(&mesh, kind).unwrap();
        for v in 0..8 {
            let p = mesh.vertices[v as usize];
            let solid_angle = vertex_solid_angle(&mesh, &topology, v).unwrap();
            assert!((solid_angle - omega).abs() < 1e-12, "{kind}: {solid_angle}");
            let plane = vertex_plane(&mesh, &topology, v, 1.0);
            assert!((vertex_offset(&plane, p) - h).abs() < 1e-12, "{kind}");
            let expected = sign * (p - centre).normalize();
            assert!((plane.normal - expected).length() < 1e-12, "{kind}");
        }
    }
}

#[test]
fn mountain_apex_and_ridges_match_spec_check_values() {
    let mesh = mountain();
    let topology = Topology::build(&mesh, "mountain").unwrap();
    let omega = vertex_solid_angle(&mesh, &topology, 4).unwrap();
    assert!((omega - 3.8176).abs() < 1e-4, "{omega}");
    let plane = vertex_plane(&mesh, &topology, 4, 1.0);
    assert!((vertex_offset(&plane, mesh.vertices[4]) - 0.3924).abs() < 1e-4);
    assert!((plane.normal - DVec3::Z).length() < 1e-12);
    for base in 0..4 {
        let ridge = edge_between(&topology, base, 4);
        let phi = edge_dihedral(&mesh, &topology, ridge).unwrap();
        assert!(
            (phi.to_degrees() - 144.68).abs() < 0.01,
            "{}",
            phi.to_degrees()
        );
    }
    // The base corners are border vertices of the open shell.
    assert!(vertex_solid_angle(&mesh, &topology, 0).is_none());
}

/// A fan of `n` triangles around `centre` in the plane with unit normal `normal`, ring at
/// random angles (gaps below pi) and radii.
fn flat_fan(rng: &mut StdRng, centre: DVec3, normal: DVec3, n: usize) -> TriMesh {
    let u = random_perpendicular(rng, normal);
    let w = normal.cross(u);
    let angles = random_ring_angles(rng, n);
    let mut vertices = vec![centre];
    vertices.extend(angles.iter().map(|&a| {
        let r = rng.random_range(0.3..2.0);
        centre + r * (a.cos() * u + a.sin() * w)
    }));
    let n = n as u32;
    TriMesh {
        vertices,
        triangles: (0..n).map(|i| [0, 1 + i, 1 + (i + 1) % n]).collect(),
    }
}

/// `n` increasing angles around the circle with every gap in (0.1, 0.9 pi).
fn random_ring_angles(rng: &mut StdRng, n: usize) -> Vec<f64> {
    loop {
        let weights: Vec<f64> = (0..n).map(|_| rng.random_range(0.2..1.0)).collect();
        let total: f64 = weights.iter().sum();
        let gaps: Vec<f64> = weights.iter().map(|w| w / total * TAU).collect();
        if gaps.iter().all(|&g| g > 0.1 && g < 0.9 * PI) {
            let start = rng.random_range(0.0..TAU);
            return gaps
                .iter()
                .scan(start, |a, g| {
                    let current = *a;
                    *a += g;
                    Some(current)
                })
                .collect();
        }
    }
}

#[test]
fn flat_vertices_give_the_face_plane() {
    let mut rng = StdRng::seed_from_u64(21);
    for n in 3..=12 {
        for _ in 0..10 {
            let normal = random_unit(&mut rng);
            let centre = random_in(&mut rng, DVec3::splat(-5.0), DVec3::splat(5.0));
            let mesh = flat_fan(&mut rng, centre, normal, n);
            let topology = Topology::build(&mesh, "flat fan").unwrap();
            let omega = vertex_solid_angle(&mesh, &topology, 0).unwrap();
            assert!((omega - TAU).abs() < 1e-9);
            let plane = vertex_plane(&mesh, &topology, 0, 0.7);
            assert!(vertex_offset(&plane, centre).abs() < 1e-9);
            assert!((plane.normal - normal).length() < 1e-9);
        }
    }
    // An interior vertex of a triangulated grid (6 triangles, unequal corner angles).
    let mut vertices = Vec::new();
    for j in 0..3 {
        for i in 0..3 {
            vertices.push(DVec3::new(i as f64, j as f64 * 0.7, 0.0));
        }
    }
    let mut triangles = Vec::new();
    for j in 0..2u32 {
        for i in 0..2u32 {
            let v = j * 3 + i;
            triangles.push([v, v + 1, v + 4]);
            triangles.push([v, v + 4, v + 3]);
        }
    }
    let mesh = TriMesh {
        vertices,
        triangles,
    };
    let topology = Topology::build(&mesh, "grid").unwrap();
    assert_eq!(topology.fan(4).triangles.len(), 6);
    let plane = vertex_plane(&mesh, &topology, 4, 1.0);
    assert!(vertex_offset(&plane, mesh.vertices[4]).abs() < 1e-12);
    assert!((plane.normal - DVec3::Z).length() < 1e-12);
}

/// A closed solid whose apex (vertex 0) has the given ring: apex at the origin, ring vertex j
/// at angle a_j, radius r_j, height z_j; closed by a fan to a vertex far below. Then moved
/// rigidly to a random place.
fn apex_solid(rng: &mut StdRng, heights: &[f64]) -> TriMesh {
    let n = heights.len();
    let angles = random_ring_angles(rng, n);
    let mut vertices = vec![DVec3::ZERO];
    for (a, &z) in angles.iter().zip(heights) {
        let r = rng.random_range(0.5..1.5);
        vertices.push(DVec3::new(r * a.cos(), r * a.sin(), z));
    }
    vertices.push(DVec3::new(0.0, 0.0, -10.0));
    let n = n as u32;
    let bottom = n + 1;
    let mut triangles = Vec::new();
    for i in 0..n {
        let (a, b) = (1 + i, 1 + (i + 1) % n);
        triangles.push([0, a, b]);
        triangles.push([bottom, b, a]);
    }
    let mut mesh = TriMesh {
        vertices,
        triangles,
    };
    let rotation = DVec3::new(
        rng.random_range(0.0..360.0),
        rng.random_range(0.0..360.0),
        rng.random_range(0.0..360.0),
    );
    mesh.transform(
        1.0,
        rotation,
        random_in(rng, DVec3::splat(-3.0), DVec3::splat(3.0)),
    );
    mesh
}

#[test]
fn vertex_solid_angle_matches_monte_carlo_winding_number() {
    let mut rng = StdRng::seed_from_u64(22);
    let samples = 20_000;
    for case in 0..24 {
        let n = rng.random_range(3..=9);
        let heights: Vec<f64> = (0..n)
            .map(|j| {
                let h = rng.random_range(0.05..1.0);
                match case % 3 {
                    0 => -h, // peak: convex-ish
                    1 => h,  // pit: concave
                    _ => {
                        if j % 2 == 0 {
                            h
                        } else {
                            -h
                        }
                    } // saddle
                }
            })
            .collect();
        let mesh = apex_solid(&mut rng, &heights);
        let topology = Topology::build(&mesh, "apex solid").unwrap();
        assert!(topology.is_closed());
        let apex = mesh.vertices[0];
        assert!((mesh.winding_number(apex + DVec3::new(1e-3, 0.0, 0.0)) - 0.5).abs() > 0.4);

        let omega = vertex_solid_angle(&mesh, &topology, 0).unwrap();
        let eps = 1e-4;
        let inside = (0..samples)
            .filter(|_| mesh.winding_number(apex + eps * random_unit(&mut rng)) > 0.5)
            .count();
        let fraction = inside as f64 / samples as f64;
        let estimate = 4.0 * PI * fraction;
        let p = omega / (4.0 * PI);
        let sigma = 4.0 * PI * (p * (1.0 - p) / samples as f64).sqrt();
        assert!(
            (estimate - omega).abs() <= 4.0 * sigma + 1e-9,
            "case {case}: Omega {omega}, Monte Carlo {estimate} +- {sigma}"
        );
        // H follows Omega: positive on tips (Omega < 2 pi), negative in pits.
        let plane = vertex_plane(&mesh, &topology, 0, 1.0);
        assert!((vertex_offset(&plane, apex) - (1.0 - omega / TAU)).abs() < 1e-9);
    }
}

// ---------------------------------------------------------------------------------------------
// 3. Voxelizer overlap test

/// Sutherland-Hodgman: the part of `polygon` inside the closed box [lo, hi].
fn clip_to_box(polygon: &[DVec3], lo: DVec3, hi: DVec3) -> Vec<DVec3> {
    let mut poly = polygon.to_vec();
    for axis in 0..3 {
        for (bound, keep_above) in [(lo[axis], true), (hi[axis], false)] {
            let inside = |p: DVec3| {
                if keep_above {
                    p[axis] >= bound
                } else {
                    p[axis] <= bound
                }
            };
            let mut out = Vec::new();
            for i in 0..poly.len() {
                let (p, q) = (poly[i], poly[(i + 1) % poly.len()]);
                if inside(p) {
                    out.push(p);
                }
                if inside(p) != inside(q) {
                    let t = (bound - p[axis]) / (q[axis] - p[axis]);
                    out.push(p + t * (q - p));
                }
            }
            poly = out;
            if poly.is_empty() {
                return poly;
            }
        }
    }
    poly
}

fn random_triangle(rng: &mut StdRng, kind: usize) -> [DVec3; 3] {
    let base = random_in(rng, DVec3::splat(-3.0), DVec3::splat(3.0));
    let size = match kind {
        3 => 1e-6,
        _ => rng.random_range(0.05..3.0),
    };
    let mut tri = [0; 3].map(|_| base + size * random_in(rng, DVec3::splat(-1.0), DVec3::ONE));
    match kind {
        // Axis-aligned: one coordinate constant, sometimes exactly on a cell face.
        1 => {
            let axis = rng.random_range(0..3);
            let value = if rng.random_bool(0.5) {
                rng.random_range(-3..3) as f64
            } else {
                base[axis]
            };
            for p in &mut tri {
                p[axis] = value;
            }
        }
        // Sliver: third vertex a hair off the first edge.
        2 => {
            let off = random_unit(rng) * 1e-7;
            tri[2] = tri[0] + rng.random_range(0.0..1.0) * (tri[1] - tri[0]) + off;
        }
        _ => {}
    }
    tri
}

#[test]
fn triangle_box_overlap_agrees_with_polygon_clipping() {
    let mut rng = StdRng::seed_from_u64(31);
    let (mut overlapping, mut separate) = (0, 0);
    // Per triangle kind: triangles lying on a cell face (kind 1) are ambiguous by design;
    // the exact touching cases are checked in `triangles_on_cell_faces_touch_both_cells`.
    let mut ambiguous = [0; 4];
    for i in 0..1500 {
        let tri = random_triangle(&mut rng, i % 4);
        let a = [1.0, 0.37, 0.5][i % 3];
        let grid = Grid { cell_size: a };
        let lo = (tri[0].min(tri[1]).min(tri[2]) / a).floor().as_ivec3() - 1;
        let hi = (tri[0].max(tri[1]).max(tri[2]) / a).floor().as_ivec3() + 1;
        let mut voxelizer_cells = Vec::new();
        for z in lo.z..=hi.z {
            for y in lo.y..=hi.y {
                for x in lo.x..=hi.x {
                    let cell = IVec3::new(x, y, z);
                    let min = cell.as_dvec3() * a;
                    let max = min + a;
                    let sat = triangle_box_overlap(&tri, (min + max) / 2.0, DVec3::splat(a / 2.0));
                    let widened = a / 2.0 + CELL_WIDENING * a;
                    if triangle_box_overlap(&tri, (min + max) / 2.0, DVec3::splat(widened)) {
                        voxelizer_cells.push(cell);
                    }
                    // Decide independently, leaving out triangles within a hair of the box.
                    let margin = 1e-9 * a;
                    if !clip_to_box(&tri, min + margin, max - margin).is_empty() {
                        assert!(sat, "triangle {tri:?} overlaps cell {cell:?}");
                        overlapping += 1;
                    } else if clip_to_box(&tri, min - margin, max + margin).is_empty() {
                        assert!(!sat, "triangle {tri:?} misses cell {cell:?}");
                        separate += 1;
                    } else {
                        ambiguous[i % 4] += 1;
                    }
                }
            }
        }
        // The voxelizer's column walk finds exactly the cells a scan of the bounding box finds
        // (with the voxelizer's widened cells).
        let mut walked = overlapped_cells(&tri, grid);
        walked.sort_by_key(|c| (c.z, c.y, c.x));
        assert_eq!(walked, voxelizer_cells, "triangle {tri:?}");
    }
    assert!(
        overlapping > 10_000 && separate > 100_000,
        "{overlapping} {separate}"
    );
    let unclear = ambiguous[0] + ambiguous[2] + ambiguous[3];
    assert!(unclear < overlapping / 100, "{overlapping} {ambiguous:?}");
}

#[test]
fn triangles_on_cell_faces_touch_both_cells() {
    let half = DVec3::splat(0.5);
    // In the plane z = 1 (the face between cells z = 0 and z = 1), dyadic coordinates: exact.
    let tri = [
        DVec3::new(0.25, 0.25, 1.0),
        DVec3::new(0.75, 0.25, 1.0),
        DVec3::new(0.5, 0.75, 1.0),
    ];
    assert!(triangle_box_overlap(&tri, DVec3::splat(0.5), half));
    assert!(triangle_box_overlap(&tri, DVec3::new(0.5, 0.5, 1.5), half));
    let lifted = tri.map(|p| p + DVec3::new(0.0, 0.0, 2f64.powi(-30)));
    assert!(!triangle_box_overlap(&lifted, DVec3::splat(0.5), half));
    // Touching a cell corner with one vertex only.
    let corner = [
        DVec3::ONE,
        DVec3::new(2.0, 1.0, 1.5),
        DVec3::new(1.5, 2.0, 1.0),
    ];
    assert!(triangle_box_overlap(&corner, DVec3::splat(0.5), half));
    let shifted = corner.map(|p| p + DVec3::splat(2f64.powi(-30)));
    assert!(!triangle_box_overlap(&shifted, DVec3::splat(0.5), half));
}

// ---------------------------------------------------------------------------------------------
// Voxel planes, end to end

fn point_segment_distance(x: DVec3, p: DVec3, q: DVec3) -> f64 {
    let t = ((x - p).dot(q - p) / (q - p).length_squared()).clamp(0.0, 1.0);
    x.distance(p + t * (q - p))
}

#[test]
fn container_box_voxels_carry_the_plane_of_their_nearest_feature() {
    // Off the lattice, so no feature lies on a cell face.
    let (lo, hi) = (
        DVec3::new(0.013, 0.021, 0.005),
        DVec3::new(0.413, 0.321, 0.165),
    );
    let mesh = TriMesh::from_box(lo, hi);
    let (a, k) = (0.02, 0.5);
    let ka = k * a;
    let boundary =
        DiscreteBoundary::build(&mesh, WallKind::Container, a, k, 3.0 * a, "box").unwrap();
    let mut edges: Vec<[DVec3; 2]> = Vec::new();
    for tri in &mesh.triangles {
        for j in 0..3 {
            let (p, q) = (
                mesh.vertices[tri[j] as usize],
                mesh.vertices[tri[(j + 1) % 3] as usize],
            );
            if !edges.iter().any(|e| *e == [p, q] || *e == [q, p]) {
                edges.push([p, q]);
            }
        }
    }
    assert_eq!(edges.len(), 18);
    // The face diagonals are not features: a voxel holding only a diagonal is a face voxel, and
    // one holding a diagonal and a box edge carries the box edge's plane.
    edges.retain(|[p, q]| (0..3).filter(|&i| p[i] != q[i]).count() == 1);
    assert_eq!(edges.len(), 12);
    // Unit normal pointing into the box, along the given axes, at a point `p` on its surface.
    let inward = |p: DVec3, axes: [bool; 3]| {
        let mut n = DVec3::ZERO;
        for i in 0..3 {
            if axes[i] {
                n[i] = if p[i] == lo[i] { 1.0 } else { -1.0 };
            }
        }
        n.normalize()
    };
    let mut kinds = [0; 3];
    for voxel in boundary.voxels() {
        let centre = voxel.centre().as_dvec3();
        let (min, max) = (
            voxel.cell(a).as_dvec3() * a,
            (voxel.cell(a) + 1).as_dvec3() * a,
        );
        let inside = |p: DVec3| p.cmpge(min).all() && p.cmple(max).all();
        // (kind, feature point P, inward normal n, H): the plane lies H from P towards the
        // wall, so d_j = (r_j - P) . n + H.
        let (kind, point, normal, offset) =
            if let Some(&p) = mesh.vertices.iter().find(|&&p| inside(p)) {
                // Room corner: Omega = 7 pi / 2, H = -0.75 k a.
                (2, p, inward(p, [true; 3]), -0.75 * ka)
            } else if let Some(&[p, q]) = edges
                .iter()
                .filter(|[p, q]| !clip_to_box(&[*p, *q], min, max).is_empty())
                .min_by(|x, y| {
                    point_segment_distance(centre, x[0], x[1])
                        .total_cmp(&point_segment_distance(centre, y[0], y[1]))
                })
            {
                // Box edge, concave (phi = 3 pi / 2): plane ka cos(3 pi / 4) into the wall.
                let varies = [0, 1, 2].map(|i| p[i] != q[i]);
                (1, p, inward(p, varies.map(|v| !v)), -ka / 2f64.sqrt())
            } else {
                // Face: the one box face within half a cell of the centre.
                let (axis, bound) = (0..3)
                    .flat_map(|i| [(i, lo[i]), (i, hi[i])])
                    .find(|&(i, bound)| (centre[i] - bound).abs() <= 0.5 * a)
                    .unwrap();
                let mut point = centre;
                point[axis] = bound;
                let mut axes = [false; 3];
                axes[axis] = true;
                (0, point, inward(point, axes), 0.0)
            };
        kinds[kind] += 1;
        let expected_kind = match voxel.feature() {
            polywall::wall::Feature::Face(_) => 0,
            polywall::wall::Feature::Edge(_) => 1,
            polywall::wall::Feature::Vertex(_) => 2,
        };
        assert_eq!(expected_kind, kind, "cell {:?}", voxel.cell(a));
        assert!(
            (voxel.normal().as_dvec3() - normal).length() < 1e-6,
            "cell {:?}",
            voxel.cell(a)
        );
        let d = (centre - point).dot(normal) + offset;
        assert!(
            (voxel.d as f64 - d).abs() < 1e-6,
            "cell {:?}: {} vs {d}",
            voxel.cell(a),
            voxel.d
        );
        assert!(!voxel.two_sided());
    }
    assert!(
        kinds[0] > 500 && kinds[1] > 100 && kinds[2] == 8,
        "{kinds:?}"
    );
}

// ---------------------------------------------------------------------------------------------
// 4. Nearest-voxel lookup

fn brute_force_nearest(boundary: &DiscreteBoundary, p: Vec3A) -> Option<(u32, f32)> {
    let (mut best, mut best_d2) = (u32::MAX, f32::INFINITY);
    for (j, v) in boundary.voxels().iter().enumerate() {
        let d2 = p.distance_squared(v.centre());
        if d2 < best_d2 {
            best = j as u32;
            best_d2 = d2;
        }
    }
    let reach = boundary.reach() as f32;
    (best_d2 <= reach * reach).then_some((best, best_d2))
}

fn test_boundaries() -> Vec<(&'static str, DiscreteBoundary)> {
    vec![
        (
            "aligned box container",
            DiscreteBoundary::build(
                &TriMesh::from_box(DVec3::ZERO, DVec3::new(0.4, 0.3, 0.16)),
                WallKind::Container,
                0.02,
                0.5,
                0.06,
                "box",
            )
            .unwrap(),
        ),
        (
            "rotated box container",
            DiscreteBoundary::build(
                &rotated_box(
                    DVec3::new(-0.2, -0.15, -0.08),
                    DVec3::new(0.2, 0.15, 0.08),
                    DVec3::new(10.0, 20.0, 30.0),
                    DVec3::new(0.011, -0.007, 0.003),
                ),
                WallKind::Container,
                0.02,
                0.5,
                0.06,
                "rotated box",
            )
            .unwrap(),
        ),
        (
            "sphere solid",
            DiscreteBoundary::build(
                &icosphere(DVec3::new(0.013, -0.021, 0.007), 0.1, 2),
                WallKind::Solid,
                0.01,
                0.5,
                0.03,
                "sphere",
            )
            .unwrap(),
        ),
        (
            "mountain shell",
            DiscreteBoundary::build(&mountain(), WallKind::Shell, 0.01, 0.5, 0.03, "mountain")
                .unwrap(),
        ),
    ]
}

#[test]
fn nearest_voxel_lookup_agrees_with_brute_force() {
    let mut rng = StdRng::seed_from_u64(41);
    for (name, boundary) in test_boundaries() {
        let (lo, hi) = boundary.mesh().bounds();
        let reach = boundary.reach();
        let a = boundary.voxel_size();
        let (mut inside_reach, mut outside_reach) = (0, 0);
        for i in 0..12_000 {
            let p = match i % 6 {
                // Around the mesh.
                0 | 1 => random_in(&mut rng, lo - 2.0 * reach, hi + 2.0 * reach).as_vec3a(),
                // Right at reach from a voxel centre.
                2 => {
                    let v = boundary.voxels()[rng.random_range(0..boundary.voxel_count())];
                    v.centre() + (random_unit(&mut rng) * reach).as_vec3a()
                }
                // On lattice points (cell corners, edge and face midpoints): many ties.
                3 => {
                    let q = random_in(&mut rng, lo - reach, hi + reach) / (0.5 * a);
                    (q.round() * 0.5 * a).as_vec3a()
                }
                // Close to the mesh.
                4 => {
                    let v = boundary.voxels()[rng.random_range(0..boundary.voxel_count())];
                    v.centre() + (random_unit(&mut rng) * rng.random_range(0.0..a)).as_vec3a()
                }
                // Far away.
                _ => (random_unit(&mut rng) * rng.random_range(1.0..1e4)).as_vec3a(),
            };
            let expected = brute_force_nearest(&boundary, p);
            let found = boundary
                .nearest_voxel(p)
                .map(|n| (n.voxel, n.distance_squared));
            assert_eq!(found, expected, "{name}: point {p:?}");
            match expected {
                Some((j, _)) => {
                    inside_reach += 1;
                    let v = boundary.voxels()[j as usize];
                    let sample = boundary.query(p).unwrap();
                    assert_eq!(sample.d, (p - v.centre()).dot(v.normal()) + v.d);
                    assert_eq!(sample.normal, v.normal());
                    assert_eq!(sample.two_sided, v.two_sided());
                }
                None => {
                    outside_reach += 1;
                    assert!(boundary.query(p).is_none());
                }
            }
        }
        assert!(inside_reach > 5000 && outside_reach > 2000, "{name}");
    }
}

// ---------------------------------------------------------------------------------------------
// 5. Segment crossings

/// A segment-triangle hit decided by signed volumes, with a margin: `Some(Ok(t))` a clear hit,
/// `Some(Err(()))` too close to an edge, a vertex or the segment's ends to call, `None` a
/// clear miss.
fn brute_force_hit(
    a: DVec3,
    b: DVec3,
    tri: &[DVec3; 3],
    two_sided: bool,
) -> Option<Result<f64, ()>> {
    let volume = |p: DVec3, q: DVec3, r: DVec3, s: DVec3| (q - p).cross(r - p).dot(s - p);
    let scale = |p: DVec3, q: DVec3, r: DVec3, s: DVec3| {
        (q - p).length() * (r - p).length() * (s - p).length()
    };
    let eps = 1e-9;
    let [v0, v1, v2] = *tri;
    let (va, vb) = (volume(v0, v1, v2, a), volume(v0, v1, v2, b));
    let (sa, sb) = (scale(v0, v1, v2, a), scale(v0, v1, v2, b));
    let sides = [(v0, v1), (v1, v2), (v2, v0)].map(|(p, q)| {
        let s = volume(a, b, p, q);
        (s, scale(a, b, p, q))
    });
    let clear = |(s, sc): (f64, f64)| s.abs() > eps * sc;
    let same_side = |x: f64, y: f64| x.signum() == y.signum();
    let ends_apart = !same_side(va, vb);
    let through = sides.iter().all(|s| same_side(s.0, sides[0].0));
    let ends_clear = va.abs() > eps * sa && vb.abs() > eps * sb;
    let sides_clear = sides.iter().all(|&s| clear(s));
    if ends_clear && sides_clear {
        // one-sided walls are entered only from the front (the side the normal points to)
        (ends_apart && through && (two_sided || va > 0.0)).then(|| Ok(va / (va - vb)))
    } else if (ends_clear && !ends_apart) || (sides_clear && !through) {
        None
    } else {
        Some(Err(()))
    }
}

#[test]
fn first_crossing_agrees_with_brute_force_over_all_triangles() {
    let mut rng = StdRng::seed_from_u64(51);
    for (name, boundary) in test_boundaries() {
        let mesh = boundary.mesh();
        let two_sided = boundary.kind() == WallKind::Shell;
        let (lo, hi) = mesh.bounds();
        let diagonal = (hi - lo).length();
        let (mut hits, mut misses, mut skipped) = (0, 0, 0);
        for i in 0..4000 {
            let (a, b) = if i % 3 == 2 {
                // From a lattice point along a lattice diagonal: through cell edges and corners.
                let a_cell = boundary.voxel_size();
                let start = (random_in(&mut rng, lo, hi) / a_cell).round() * a_cell;
                let steps = [
                    DVec3::new(1.0, 1.0, 0.0),
                    DVec3::new(1.0, 0.0, -1.0),
                    DVec3::new(0.0, -1.0, 1.0),
                    DVec3::new(1.0, 1.0, 1.0),
                    DVec3::new(-1.0, 1.0, -1.0),
                    DVec3::new(2.0, 1.0, 0.0),
                ];
                let step = steps[rng.random_range(0..steps.len())] * a_cell;
                (start, start + step * rng.random_range(1..12) as f64)
            } else if i % 3 == 0 {
                // Through a random point of a random triangle.
                let t = rng.random_range(0..mesh.triangles.len() as u32);
                let [p, q, r] = mesh.corners(t);
                let (u, v) = (rng.random_range(0.0..1.0), rng.random_range(0.0..1.0));
                let (u, v) = if u + v > 1.0 {
                    (1.0 - u, 1.0 - v)
                } else {
                    (u, v)
                };
                let x = p + u * (q - p) + v * (r - p);
                let d = random_unit(&mut rng) * diagonal * 10f64.powf(rng.random_range(-4.0..0.3));
                let s = rng.random_range(0.0..1.0);
                (x - s * d, x + (1.0 - s) * d)
            } else {
                let a = random_in(&mut rng, lo - 0.2 * diagonal, hi + 0.2 * diagonal);
                let d = random_unit(&mut rng) * diagonal * 10f64.powf(rng.random_range(-3.0..0.3));
                (a, a + d)
            };
            let (a, b) = (a.as_vec3a(), b.as_vec3a());
            let (a64, b64) = (a.as_dvec3(), b.as_dvec3());
            let mut first: Option<(f64, u32)> = None;
            let mut unclear = Vec::new();
            for t in 0..mesh.triangles.len() as u32 {
                match brute_force_hit(a64, b64, &mesh.corners(t), two_sided) {
                    Some(Ok(s)) if first.is_none_or(|(f, _)| s < f) => first = Some((s, t)),
                    Some(Err(())) => unclear.push(t),
                    _ => {}
                }
            }
            // Skip segments whose answer hinges on a hair (grazing an edge, ending on a face),
            // or whose first two hits are too close to tell apart in f32.
            let found = boundary.first_crossing(a, b);
            if !unclear.is_empty() {
                skipped += 1;
                continue;
            }
            match first {
                None => {
                    assert!(found.is_none(), "{name}: {a:?} -> {b:?} found {found:?}");
                    misses += 1;
                }
                Some((t, triangle)) => {
                    let close_second = (0..mesh.triangles.len() as u32).any(|u| {
                        u != triangle
                            && matches!(brute_force_hit(a64, b64, &mesh.corners(u), two_sided),
                                Some(Ok(s)) if (s - t).abs() < 1e-5)
                    });
                    if close_second {
                        skipped += 1;
                        continue;
                    }
                    let found = found.unwrap_or_else(|| panic!("{name}: {a:?} -> {b:?} missed"));
                    assert!(
                        (found.t as f64 - t).abs() < 1e-6,
                        "{name}: t {} vs {t}",
                        found.t
                    );
                    let n = mesh.triangle_normal(triangle);
                    let towards_a = if n.dot(a64 - (a64 + t * (b64 - a64))) >= 0.0 {
                        n
                    } else {
                        -n
                    };
                    assert!(
                        (found.normal.as_dvec3() - towards_a).length() < 1e-6,
                        "{name}"
                    );
                    hits += 1;
                }
            }
        }
        // Enough of both outcomes to mean something (one-sided walls are hit only from the
        // front). Only the lattice-aligned box skips many: its faces lie in lattice planes.
        assert!(
            hits > 800 && misses > 1000 && skipped < 400,
            "{name}: {hits} {misses} {skipped}"
        );
    }
}

// ---------------------------------------------------------------------------------------------
// 6. Bad meshes and file formats

struct TempDir(PathBuf);

impl TempDir {
    fn new(name: &str) -> TempDir {
        let dir = std::env::temp_dir().join(format!("polywall-{name}-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        TempDir(dir)
    }

    fn write(&self, file: &str, contents: &[u8]) -> PathBuf {
        let path = self.0.join(file);
        std::fs::write(&path, contents).unwrap();
        path
    }
}

impl Drop for TempDir {
    fn drop(&mut self) {
        let _ = std::fs::remove_dir_all(&self.0);
    }
}

/// The error building a shell wall from the file, as text.
fn shell_error(path: &Path) -> String {
    let label = path.display().to_string();
    match TriMesh::load(path)
        .and_then(|m| DiscreteBoundary::build(&m, WallKind::Shell, 0.1, 0.5, 0.3, &label))
    {
        Ok(_) => panic!("{label} was accepted"),
        Err(e) => e.to_string(),
    }
}

const TETRA_VERTICES: &str = "v 0 0 0\nv 1 0 0\nv 0 1 0\nv 0 0 1\nv 0 -1 0\n";

#[test]
fn bad_meshes_are_rejected_naming_file_and_element() {
    let dir = TempDir::new("bad-meshes");
    let cases: [(&str, String, &[&str]); 8] = [
        (
            "nonmanifold.obj",
            format!("{TETRA_VERTICES}f 1 2 3\nf 2 1 4\nf 2 1 5\n"),
            &["edge (0, 1)", "3 triangles", "non-manifold"],
        ),
        (
            "flipped.obj",
            format!("{TETRA_VERTICES}f 1 2 3\nf 1 2 4\n"),
            &[
                "triangles 0 and 1",
                "edge (0, 1)",
                "inconsistent orientation",
            ],
        ),
        (
            "degenerate.obj",
            "v 0 0 0\nv 1 0 0\nv 0 1 0\nv 2 0 0\nf 1 2 3\nf 1 2 4\n".into(),
            &["triangle 1", "degenerate", "zero area"],
        ),
        (
            "repeated.obj",
            "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\nf 1 1 2\n".into(),
            &["triangle 1", "degenerate", "repeated"],
        ),
        (
            "nan.obj",
            "v 0 0 0\nv 1 0 0\nv nan 1 0\nf 1 2 3\n".into(),
            &["vertex 2", "NaN"],
        ),
        (
            "empty.obj",
            "v 0 0 0\nv 1 0 0\nv 0 1 0\n".into(),
            &["no triangles"],
        ),
        (
            "bowtie.obj",
            "v 0 0 0\nv 1 0 0\nv 0 1 0\nv -1 0 0\nv 0 -1 0\nf 1 2 3\nf 1 4 5\n".into(),
            &["vertex 0", "non-manifold"],
        ),
        (
            "range.ply",
            "ply\nformat ascii 1.0\nelement vertex 3\nproperty float x\nproperty float y\n\
             property float z\nelement face 1\nproperty list uchar int vertex_indices\n\
             end_header\n0 0 0\n1 0 0\n0 1 0\n3 0 1 9\n"
                .into(),
            &["triangle 0", "vertex 9", "out of range"],
        ),
    ];
    for (file, contents, expected) in cases {
        let path = dir.write(file, contents.as_bytes());
        let message = shell_error(&path);
        assert!(
            message.starts_with(&path.display().to_string()),
            "{message}"
        );
        for part in expected {
            assert!(message.contains(part), "{file}: {message:?} lacks {part:?}");
        }
    }

    let missing = dir.0.join("missing.stl");
    let message = TriMesh::load(&missing).unwrap_err().to_string();
    assert!(message.contains(&missing.display().to_string()) && message.contains("cannot read"));
    let unknown = dir.write("mesh.off", b"OFF\n");
    assert!(TriMesh::load(&unknown)
        .unwrap_err()
        .to_string()
        .contains("unsupported format"));

    // An open mesh cannot be a solid; k must be below 1.
    let open = mountain();
    let message = DiscreteBoundary::build(&open, WallKind::Solid, 0.01, 0.5, 0.03, "mountain.obj")
        .unwrap_err()
        .to_string();
    assert!(
        message.starts_with("mountain.obj: mesh is open"),
        "{message}"
    );
    let cube = TriMesh::from_box(DVec3::ZERO, DVec3::ONE);
    let message = DiscreteBoundary::build(&cube, WallKind::Solid, 0.1, 1.0, 0.3, "box wall")
        .unwrap_err()
        .to_string();
    assert!(message.starts_with("box wall: k = 1"), "{message}");
}

/// Triangles as sets of corner positions, each rotated to start at its smallest corner.
fn canonical_triangles(mesh: &TriMesh) -> Vec<[[i64; 3]; 3]> {
    let mut triangles: Vec<_> = (0..mesh.triangles.len() as u32)
        .map(|t| {
            let corners = mesh
                .corners(t)
                .map(|p| (p * 1e6).round().as_i64vec3().to_array());
            let first = (0..3).min_by_key(|&i| corners[i]).unwrap();
            [0, 1, 2].map(|i| corners[(first + i) % 3])
        })
        .collect();
    triangles.sort();
    triangles
}

#[test]
fn obj_stl_and_ply_cubes_load_to_the_same_closed_mesh() {
    let dir = TempDir::new("formats");
    let reference = TriMesh::from_box(DVec3::new(-0.5, 0.0, 0.25), DVec3::new(1.5, 1.0, 2.0));
    // from_box's quads, as polygons: (a, b, c), (a, c, d) is also how OBJ and PLY split them.
    let quads = [
        [0, 4, 6, 2],
        [1, 3, 7, 5],
        [0, 1, 5, 4],
        [2, 6, 7, 3],
        [0, 2, 3, 1],
        [4, 5, 7, 6],
    ];
    let mut obj = String::new();
    let mut ply = String::from(
        "ply\nformat ascii 1.0\nelement vertex 8\nproperty float x\nproperty float y\n\
         property float z\nelement face 6\nproperty list uchar int vertex_indices\nend_header\n",
    );
    for v in &reference.vertices {
        obj += &format!("v {} {} {}\n", v.x, v.y, v.z);
        ply += &format!("{} {} {}\n", v.x, v.y, v.z);
    }
    for q in quads {
        obj += &format!("f {} {} {} {}\n", q[0] + 1, q[1] + 1, q[2] + 1, q[3] + 1);
        ply += &format!("4 {} {} {} {}\n", q[0], q[1], q[2], q[3]);
    }
    let stl_triangles: Vec<stl_io::Triangle> = (0..12)
        .map(|t| stl_io::Triangle {
            normal: stl_io::Normal::new(reference.triangle_normal(t).as_vec3().to_array()),
            vertices: reference
                .corners(t)
                .map(|p| stl_io::Vertex::new(p.as_vec3().to_array())),
        })
        .collect();
    let mut stl = Vec::new();
    stl_io::write_stl(&mut stl, stl_triangles.iter()).unwrap();

    let expected = canonical_triangles(&reference);
    for path in [
        dir.write("cube.OBJ", obj.as_bytes()),
        dir.write("cube.stl", &stl),
        dir.write("cube.ply", ply.as_bytes()),
    ] {
        let mesh = TriMesh::load(&path).unwrap();
        assert_eq!(mesh.triangles.len(), 12, "{path:?}");
        assert_eq!(mesh.vertices.len(), 8, "{path:?}");
        assert!(Topology::build(&mesh, "cube").unwrap().is_closed());
        assert_eq!(canonical_triangles(&mesh), expected, "{path:?}");
    }
}

/// Midpoint subdivision, sharing each edge's midpoint between its two triangles.
fn subdivided(mesh: &TriMesh) -> TriMesh {
    let mut vertices = mesh.vertices.clone();
    let mut midpoints = std::collections::HashMap::new();
    let mut midpoint = |a: u32, b: u32| {
        *midpoints.entry((a.min(b), a.max(b))).or_insert_with(|| {
            vertices.push(0.5 * (mesh.vertices[a as usize] + mesh.vertices[b as usize]));
            vertices.len() as u32 - 1
        })
    };
    let mut triangles = Vec::new();
    for &[a, b, c] in &mesh.triangles {
        let (ab, bc, ca) = (midpoint(a, b), midpoint(b, c), midpoint(c, a));
        triangles.extend([[a, ab, ca], [ab, b, bc], [ca, bc, c], [ab, bc, ca]]);
    }
    TriMesh {
        vertices,
        triangles,
    }
}

/// Vertices inside flat faces or on straight creases, and triangulation diagonals, are not
/// features: with a finely triangulated box, vertex planes appear only at the 8 corners, edge
/// planes only on the 12 box edges, and every voxel on a box edge (away from corners) carries
/// an edge plane.
#[test]
fn only_real_corners_and_creases_are_voxel_features() {
    let (lo, hi) = (
        DVec3::new(0.013, 0.021, 0.005),
        DVec3::new(0.213, 0.181, 0.145),
    );
    let mesh = subdivided(&subdivided(&TriMesh::from_box(lo, hi)));
    let a = 0.02;
    let boundary =
        DiscreteBoundary::build(&mesh, WallKind::Container, a, 0.5, 3.0 * a, "box").unwrap();
    let topology = boundary.topology();
    let on_bounds = |p: DVec3| {
        (0..3)
            .filter(|&i| (p[i] - lo[i]).abs() < 1e-12 || (p[i] - hi[i]).abs() < 1e-12)
            .count()
    };
    let mut edge_voxels = 0;
    for voxel in boundary.voxels() {
        let (min, max) = (
            voxel.cell(a).as_dvec3() * a,
            (voxel.cell(a) + 1).as_dvec3() * a,
        );
        // The box edges and corners this cell holds, from the box itself.
        let corner_inside = (0..8).any(|c| {
            let p = DVec3::new(
                if c & 1 == 0 { lo.x } else { hi.x },
                if c & 2 == 0 { lo.y } else { hi.y },
                if c & 4 == 0 { lo.z } else { hi.z },
            );
            p.cmpge(min).all() && p.cmple(max).all()
        });
        let holds_box_edge = (0..3).any(|axis| {
            let (u, v) = ((axis + 1) % 3, (axis + 2) % 3);
            [lo[u], hi[u]].iter().any(|&pu| {
                [lo[v], hi[v]].iter().any(|&pv| {
                    (min[u]..=max[u]).contains(&pu)
                        && (min[v]..=max[v]).contains(&pv)
                        && min[axis] <= hi[axis]
                        && max[axis] >= lo[axis]
                })
            })
        });
        match voxel.feature() {
            polywall::wall::Feature::Vertex(v) => {
                assert_eq!(
                    on_bounds(mesh.vertices[v as usize]),
                    3,
                    "cell {:?}",
                    voxel.cell(a)
                )
            }
            polywall::wall::Feature::Edge(e) => {
                edge_voxels += 1;
                let [p, q] = topology.edges()[e as usize]
                    .vertices
                    .map(|v| mesh.vertices[v as usize]);
                assert!(
                    on_bounds(p) >= 2 && on_bounds(q) >= 2,
                    "cell {:?}: edge {p} {q} is not on a box edge",
                    voxel.cell(a)
                );
                assert!(!corner_inside, "cell {:?}", voxel.cell(a));
            }
            polywall::wall::Feature::Face(_) => assert!(
                !holds_box_edge && !corner_inside,
                "cell {:?} holds a box edge or corner but carries a face plane",
                voxel.cell(a)
            ),
        }
    }
    assert!(edge_voxels > 50, "{edge_voxels}");
}

/// The footprint-grid ray test agrees with the generalized winding number, including rays that
/// run exactly through the mesh's edges and vertices (lattice points over a subdivided box, whose
/// vertices and diagonals sit on the same lattice) and random points about a sphere and a
/// rotated box.
#[test]
fn ray_inside_test_agrees_with_the_winding_number() {
    use polywall::wall::inside::InsideTest;
    let mut rng = StdRng::seed_from_u64(11);
    let (lo, hi) = (DVec3::ZERO, DVec3::new(1.0, 1.0, 1.0));
    let lattice_box = subdivided(&subdivided(&TriMesh::from_box(lo, hi)));
    let sphere = icosphere(DVec3::new(0.3, -0.2, 0.1), 0.7, 3);
    let tilted = rotated_box(
        DVec3::new(-0.4, -0.3, -0.2),
        DVec3::new(0.5, 0.2, 0.3),
        DVec3::new(20.0, 35.0, 50.0),
        DVec3::new(0.1, 0.0, -0.1),
    );
    let mut degenerate = 0;
    for (mesh, lattice) in [(&lattice_box, true), (&sphere, false), (&tilted, false)] {
        let test = InsideTest::new(mesh);
        let points: Vec<DVec3> = if lattice {
            // x, y on the quarter lattice of the box's vertices (rays through vertices and
            // along edges and diagonals), z off the faces
            let steps = [-0.25, 0.0, 0.125, 0.25, 0.375, 0.5, 0.75, 1.0, 1.25];
            let zs = [-0.3, 0.1, 0.3, 0.6, 0.9, 1.4];
            let mut p = Vec::new();
            for &x in &steps {
                for &y in &steps {
                    for &z in &zs {
                        p.push(DVec3::new(x, y, z));
                    }
                }
            }
            p
        } else {
            (0..3000)
                .map(|_| random_in(&mut rng, DVec3::splat(-1.2), DVec3::splat(1.2)))
                .collect()
        };
        for p in points {
            let on_box_face = |i: usize| {
                (p[i] == 0.0 || p[i] == 1.0) && (0..3).all(|k| (0.0..=1.0).contains(&p[k]))
            };
            let reference = mesh.winding_number(p);
            if (lattice && (on_box_face(0) || on_box_face(1)))
                || (reference - reference.round()).abs() > 1e-6
            {
                continue; // on the surface: either answer is right
            }
            if lattice && (p.x.fract() * 8.0).fract() == 0.0 && (0.0..=1.0).contains(&p.x) {
                degenerate += 1;
            }
            assert_eq!(
                test.winding_number(p),
                reference.round() as i32,
                "point {p} (winding number {reference})"
            );
        }
    }
    assert!(degenerate > 100, "{degenerate}");
}

/// A box's edges and corners are valleys and pits seen from inside (container): their planes
/// lie in front of the faces, into the fluid (SPEC sec. 5), and are flagged `fills`; seen from
/// outside (solid) they are ridges and tips whose planes cut into the wall, and faces never
/// fill. Judged by the definition: the sign of the feature point's distance to the plane.
#[test]
fn concave_feature_planes_fill_and_convex_ones_cut() {
    use polywall::wall::Feature;
    let (lo, hi) = (
        DVec3::new(0.013, 0.021, 0.005),
        DVec3::new(0.413, 0.321, 0.165),
    );
    let mesh = TriMesh::from_box(lo, hi);
    for (kind, concave) in [(WallKind::Container, true), (WallKind::Solid, false)] {
        let boundary = DiscreteBoundary::build(&mesh, kind, 0.02, 0.5, 0.06, "box").unwrap();
        let mut counts = [0usize; 3];
        for voxel in boundary.voxels() {
            let (slot, want) = match voxel.feature() {
                Feature::Face(_) => (0, false),
                Feature::Edge(_) => (1, concave),
                Feature::Vertex(_) => (2, concave),
            };
            counts[slot] += 1;
            assert_eq!(voxel.fills(), want, "{kind:?} {:?}", voxel.feature());
        }
        assert!(counts.iter().all(|&c| c > 0), "{counts:?}");
    }
}

/// A box tank (a = 0.02 m, k = 0.5, h = 2a) as the solver builds it, its walls on voxel faces
/// (`offset` 0) or through voxel centres (`offset` a/2).
fn tank_boundary(offset: f64) -> DiscreteBoundary {
    let lo = DVec3::splat(offset);
    let mesh = TriMesh::from_box(lo, lo + DVec3::new(0.32, 0.32, 0.3));
    DiscreteBoundary::build(&mesh, WallKind::Container, 0.02, 0.5, 0.06, "tank").unwrap()
}

/// Along a face, the blended wall weights are SPEC's one-plane weights of the nearest voxel.
#[test]
fn smooth_wall_weights_are_the_face_planes_along_a_face() {
    use polywall::wall::weights;
    const REL: f32 = 1e-5;
    let (h, rho0) = (0.04f32, 1000.0f32);
    let mut rng = StdRng::seed_from_u64(11);
    for offset in [0.0, 0.01] {
        let boundary = tank_boundary(offset);
        for _ in 0..200 {
            // over the floor's middle, up to h above it
            let o = offset as f32;
            let p = Vec3A::new(
                o + rng.random_range(0.1..0.22),
                o + rng.random_range(0.1..0.22),
                o + rng.random_range(0.001..0.04),
            );
            let plane = boundary.query(p).unwrap();
            let smooth = boundary
                .smooth_weights(p, h, rho0, DensityKernel::Poly6)
                .unwrap();
            let alpha = plane.d / h;
            // Relative checks: the weights vanish like (1 - alpha)^4..5 and about 1 in 20 of
            // these points has alpha > 0.95, where an absolute tolerance passes anything. The
            // blend differs from one plane by f32 rounding only: measured 4.5e-7 at most.
            let close =
                |got: f32, want: f32, floor: f32| (got - want).abs() <= REL * want.abs() + floor;
            let density = weights::density(alpha, rho0);
            assert!(
                close(smooth.density, density, 1e-12 * rho0),
                "{p} (alpha {alpha}): density {} vs {density}",
                smooth.density
            );
            let grad = plane.normal * (weights::density_slope(alpha, rho0) / h);
            assert!(
                (smooth.density_grad - grad).length() <= REL * grad.length() + 1e-12 * rho0 / h,
                "{p} (alpha {alpha}): gradient {} vs {grad}",
                smooth.density_grad
            );
            let moment = weights::gradient_moment(alpha);
            assert!(
                close(smooth.moment, moment, 1e-12),
                "{p} (alpha {alpha}): moment {} vs {moment}",
                smooth.moment
            );
        }
    }
}

/// Next to a 90 degree valley, where the nearest voxel switches from the edge plane to a face
/// plane, the nearest voxel's density jumps; the blended density changes smoothly, and its
/// gradient (which the pressure force uses) is the derivative of the density itself.
#[test]
fn smooth_wall_density_is_continuous_across_plane_switches() {
    use polywall::wall::weights;
    let (h, rho0) = (0.04f32, 1000.0f32);
    for offset in [0.0f32, 0.01] {
        let boundary = tank_boundary(offset as f64);
        // r = 0.01 from the x = offset wall, mid-height, y from the y wall outwards
        let at = |y: f32| Vec3A::new(offset + 0.01, offset + y, offset + 0.15);
        // the density's own slope is at most about rho0 / h per unit length: 0.25 kg/m^3 a step
        let step = 1e-5f32;
        let (mut nearest_jump, mut smooth_jump) = (0.0f32, 0.0f32);
        let mut y = 0.005;
        while y < 0.07 {
            let (p, q) = (at(y), at(y + step));
            let one_plane = |x: Vec3A| {
                let s = boundary.query(x).unwrap();
                weights::density(s.d / h, rho0)
            };
            let smooth = |x: Vec3A| {
                boundary
                    .smooth_weights(x, h, rho0, DensityKernel::Poly6)
                    .unwrap()
                    .density
            };
            nearest_jump = nearest_jump.max((one_plane(q) - one_plane(p)).abs());
            smooth_jump = smooth_jump.max((smooth(q) - smooth(p)).abs());
            y += step;
        }
        println!("offset {offset}: largest change over 0.01 mm: nearest voxel {nearest_jump:.2}, blended {smooth_jump:.3} kg/m^3");
        assert!(
            nearest_jump > 0.03 * rho0,
            "the nearest-voxel rule should jump here"
        );
        assert!(
            smooth_jump < 0.001 * rho0,
            "blended density jumps by {smooth_jump}"
        );
    }
    // the gradient against central differences, at random points near the tank's floor corner
    let boundary = tank_boundary(0.0);
    let mut rng = StdRng::seed_from_u64(5);
    let e = 1e-5f32;
    for _ in 0..300 {
        let p = Vec3A::new(
            rng.random_range(0.008..0.07),
            rng.random_range(0.008..0.07),
            rng.random_range(0.008..0.07),
        );
        // the blend is trilinear between voxel centres: its gradient steps where p crosses
        // a plane of centres, so central differences straddling one are skipped
        let to_centres = (p / 0.02 - 0.5).fract().abs();
        if to_centres.min_element() < 1e-3 || to_centres.max_element() > 1.0 - 1e-3 {
            continue;
        }
        let w = boundary
            .smooth_weights(p, h, rho0, DensityKernel::Poly6)
            .unwrap();
        let rho = |x: Vec3A| {
            boundary
                .smooth_weights(x, h, rho0, DensityKernel::Poly6)
                .unwrap()
                .density
        };
        let fd = Vec3A::new(
            rho(p + Vec3A::X * e) - rho(p - Vec3A::X * e),
            rho(p + Vec3A::Y * e) - rho(p - Vec3A::Y * e),
            rho(p + Vec3A::Z * e) - rho(p - Vec3A::Z * e),
        ) / (2.0 * e);
        assert!(
            (fd - w.density_grad).length() < 0.01 * w.density_grad.length().max(rho0 / h),
            "{p}: finite differences {fd} vs {}",
            w.density_grad
        );
    }
}
