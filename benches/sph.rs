//! Micro-benchmarks of the hot parts of a step: kernels, the neighbour search and the wall
//! lookup. `cargo bench --bench sph`; the whole step is timed by `polywall bench`.

use divan::{black_box, Bencher};
use glam::{DVec3, Vec3A, Vec4};
use polywall::grid::{permute, NeighbourGrid, Neighbourhood};
use polywall::kernels::Kernels;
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
            a + k.poly6.grad_over_r_x4(r * r) + k.spiky.magnitude_x4(r) + k.visc.lap_x4(r)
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
