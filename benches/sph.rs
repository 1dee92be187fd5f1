//! Micro-benchmarks of the hot parts of a step: kernels, the neighbour search and the wall
//! lookup, and the inside test. `cargo bench --bench sph`; the whole step is timed by
//! `polywall bench`.

use divan::{black_box, Bencher};
use glam::{DVec3, Vec3A, Vec4};
use polywall::sph::kernels::Kernels;
use polywall::sph::neighbours::{permute, NeighbourGrid, Neighbourhood};
use polywall::wall::inside::InsideTest;
use polywall::wall::{DiscreteBoundary, TriMesh, WallKind};

fn main() {
    divan::main();
}

/// Particle radius of the peer's 27k dam break; spacing 2r, h = 4r.
const R: f32 = 0.02;

/// A cubic lattice of n^3 points at spacing 2r, as the dam break starts.
fn lattice(n: usize) -> Vec<Vec3A> {
    let s = 2.0 * R;
    (0..n * n * n)
        .map(|k| {
            let (i, j, l) = (k % n, (k / n) % n, k / (n * n));
            Vec3A::new(i as f32, j as f32, l as f32) * s + Vec3A::splat(R)
        })
        .collect()
}

#[divan::bench]
fn poly6_over_1000_distances(b: Bencher) {
    let k = Kernels::new(4.0 * R);
    let r2: Vec<f32> = (0..1000).map(|i| (i as f32 * 1e-4 * R).powi(2)).collect();
    b.bench(|| black_box(&r2).iter().map(|&x| k.poly6.w_r2(x)).sum::<f32>());
}

#[divan::bench]
fn force_kernels_x4_over_1000_distances(b: Bencher) {
    let k = Kernels::new(4.0 * R);
    let r: Vec<Vec4> = (0..250)
        .map(|i| Vec4::splat(i as f32 * 3e-4 * R) + Vec4::new(0.0, 1e-5, 2e-5, 3e-5))
        .collect();
    b.bench(|| {
        black_box(&r).iter().fold(Vec4::ZERO, |a, &r| {
            a + k.spiky.magnitude_x4(r) + k.visc.lap_x4(r)
        })
    });
}

/// Sorting 27,000 particles into the grid and reordering their positions.
#[divan::bench]
fn grid_build_and_permute_27k(b: Bencher) {
    let pts = lattice(30);
    let mut grid = NeighbourGrid::new(4.0 * R);
    let mut scratch = Vec::new();
    b.bench_local(|| {
        let mut p = pts.clone();
        grid.build(&p);
        permute(&mut p, &mut scratch, grid.order());
        black_box(p);
    });
}

/// Neighbours within h of every particle of a 27,000-particle lattice (gather per cell, then
/// the distance test), as the force pass does.
#[divan::bench]
fn neighbours_within_h_27k(b: Bencher) {
    let mut pts = lattice(30);
    let h = 4.0 * R;
    let mut grid = NeighbourGrid::new(h);
    grid.build(&pts);
    permute(&mut pts, &mut Vec::new(), grid.order());
    let mut nb = Neighbourhood::default();
    b.bench_local(|| {
        let mut found = 0;
        for i in 0..pts.len() {
            nb.gather(&grid, &pts, i);
            nb.within(pts[i], h * h, i);
            found += nb.hits().len();
        }
        black_box(found)
    });
}

/// Wall lookups in the peer's 4 x 3 x 1.5 m tank at voxel size 2r: near the floor (within
/// reach) and in the middle of the tank (out of reach, the common case in a dam break).
#[divan::bench(args = ["near floor", "mid tank"])]
fn wall_query_1000_points(b: Bencher, region: &str) {
    let mesh = TriMesh::from_box(DVec3::ZERO, DVec3::new(4.0, 1.5, 3.0));
    let a = 2.0 * R as f64;
    let boundary = DiscreteBoundary::build(
        &mesh,
        WallKind::Container,
        a,
        0.5,
        4.0 * R as f64 + a,
        "tank",
    )
    .expect("box wall");
    let z = if region == "near floor" { 0.05 } else { 1.0 };
    let pts: Vec<Vec3A> = (0..1000)
        .map(|i| {
            Vec3A::new(
                0.5 + (i % 40) as f32 * 0.07,
                0.2 + (i / 40) as f32 * 0.04,
                z,
            )
        })
        .collect();
    b.bench(|| {
        black_box(&pts)
            .iter()
            .filter_map(|&p| boundary.query(p))
            .count()
    });
}

/// A closed box with each face split into n x n squares (2 triangles each): 12 n^2 triangles.
fn tessellated_box(n: usize) -> TriMesh {
    let mut mesh = TriMesh {
        vertices: Vec::new(),
        triangles: Vec::new(),
    };
    let mut index = std::collections::HashMap::new();
    for axis in 0..3 {
        let (u, v) = ((axis + 1) % 3, (axis + 2) % 3);
        for side in [0, n] {
            for i in 0..n {
                for j in 0..n {
                    let mut corner = |a: usize, b: usize| {
                        let mut p = [0; 3];
                        (p[axis], p[u], p[v]) = (side, a, b);
                        *index.entry(p).or_insert_with(|| {
                            let x = DVec3::new(p[0] as f64, p[1] as f64, p[2] as f64);
                            mesh.vertices.push(x / n as f64);
                            mesh.vertices.len() as u32 - 1
                        })
                    };
                    let q = [
                        corner(i, j),
                        corner(i + 1, j),
                        corner(i + 1, j + 1),
                        corner(i, j + 1),
                    ];
                    // outward: the +axis side keeps (u, v) order, the -axis side reverses it
                    let tris = if side == n {
                        [[q[0], q[1], q[2]], [q[0], q[2], q[3]]]
                    } else {
                        [[q[0], q[2], q[1]], [q[0], q[3], q[2]]]
                    };
                    mesh.triangles.extend(tris);
                }
            }
        }
    }
    mesh
}

/// Inside/outside of 1,000 points against a 4,800-triangle closed mesh: the generalized winding
/// number (every triangle per point) against the ray test through the footprint grid
/// (`wall::inside`, build included).
#[divan::bench(args = ["winding number", "ray grid"])]
fn inside_test_1000_points_4800_triangles(b: Bencher, method: &str) {
    let mesh = tessellated_box(20);
    let points: Vec<DVec3> = (0..1000u64)
        .map(|k| {
            let f = |s: u64| ((k * s) % 1000) as f64 / 700.0 - 0.2;
            DVec3::new(f(7919), f(104_729), f(1_299_709))
        })
        .collect();
    b.bench(|| match method {
        "winding number" => points
            .iter()
            .filter(|&&p| mesh.winding_number(p) > 0.5)
            .count(),
        _ => {
            let test = InsideTest::new(&mesh);
            points
                .iter()
                .filter(|&&p| test.winding_number(p) > 0)
                .count()
        }
    });
}
